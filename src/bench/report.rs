//! Observed convergence rates and the Markdown tables of `OUT/bench.md`.

use super::{NewtonRow, Report, Row};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Observed rate of one quantity between two successive meshes of a problem and degree.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Rate {
    /// Problem.
    pub problem: String,
    /// Degree.
    pub degree: usize,
    /// Quantity.
    pub quantity: String,
    /// Coarser and finer mesh (elements along u).
    pub meshes: [usize; 2],
    /// ln(|e_coarse| / |e_fine|) / ln(h_coarse / h_fine) with e the error against the reference.
    pub against_reference: Option<f64>,
    /// The same from the differences of three successive values (no reference needed):
    /// ln(|v₁ − v₀| / |v₂ − v₁|) / ln(h₀/h₁) for meshes refined by equal ratios; reported on the
    /// pair (v₁, v₂).
    pub from_differences: Option<f64>,
    /// What theory expects (see docs/benchmarks.md).
    pub theory: f64,
}

/// Rates of every problem, degree and quantity, meshes ordered by elements along u.
pub fn rates(rows: &[Row]) -> Vec<Rate> {
    let mut groups: Vec<(String, usize)> = rows.iter().map(|r| (r.problem.clone(), r.degree)).collect();
    groups.dedup();
    groups.sort();
    groups.dedup();
    let mut out = Vec::new();
    for (problem, degree) in groups {
        let mut g: Vec<&Row> = rows.iter().filter(|r| r.problem == problem && r.degree == degree).collect();
        g.sort_by_key(|r| r.elements[0]);
        let nq = g.first().map_or(0, |r| r.quantities.len());
        for q in 0..nq {
            for k in 1..g.len() {
                let (a, b) = (&g[k - 1], &g[k]);
                let ratio = b.elements[0] as f64 / a.elements[0] as f64;
                let err = |r: &Row| r.quantities.get(q).and_then(|x| x.relative_error).map(f64::abs);
                let against_reference = match (err(a), err(b)) {
                    (Some(ea), Some(eb)) if ea > 0.0 && eb > 0.0 => Some((ea / eb).ln() / ratio.ln()),
                    _ => None,
                };
                let from_differences = (k >= 2).then(|| &g[k - 2]).and_then(|z| {
                    let r0 = a.elements[0] as f64 / z.elements[0] as f64;
                    let v = |r: &Row| r.quantities.get(q).map_or(f64::NAN, |x| x.value);
                    let (d0, d1) = ((v(a) - v(z)).abs(), (v(b) - v(a)).abs());
                    ((r0 - ratio).abs() < 1e-9 && d0 > 0.0 && d1 > 0.0).then(|| (d0 / d1).ln() / ratio.ln())
                });
                out.push(Rate {
                    problem: problem.clone(),
                    degree,
                    quantity: a.quantities[q].name.clone(),
                    meshes: [a.elements[0], b.elements[0]],
                    against_reference,
                    from_differences,
                    theory: a.quantities[q].theory_rate,
                });
            }
        }
    }
    out
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.filter(|v| v.is_finite()).map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// The Markdown report: machine, study runs, rates, Newton series, factorization options and
/// the targets of issue #10 checked against the numbers.
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    let m = &r.machine;
    let _ = writeln!(s, "Produced by `{}` ({:?} plan, {:.0} s).\n", r.command, r.plan, r.wall_s);
    let _ = writeln!(
        s,
        "Machine: {} logical CPUs (`nproc`), {}, {:.1} GB memory, {}; rayon threads {}; stimshell {}.\n",
        m.nproc, m.cpu, m.memory_gb, m.kernel, m.rayon_threads, m.version
    );
    s.push_str("### Study runs\n\n");
    s.push_str("Times in s (wall unless CPU); `it` Newton iterations; `f/it`, `r/it` factorizations and residual evaluations (R alone) per iteration; `path f/it`, `path r/it` the factorizations and residual evaluations less those of the located events per iteration; `ms/it` CPU per iteration; `other` = wall − the phases (model build, step control, bookkeeping).\n\n");
    s.push_str("| case | unknowns | wall | CPU | assembly | symbolic | numeric | solves | eigen | output | other | it | f/it | path f/it | r/it | path r/it | ms/it | peak MB | est. MB | values (relative error) |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
    for w in &r.rows {
        let values: Vec<String> = w
            .quantities
            .iter()
            .map(|q| match q.relative_error {
                Some(e) => format!("{} = {:.7} ({e:+.2e})", q.name, q.value),
                None => format!("{} = {:.7}", q.name, q.value),
            })
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} | {:.0} | {} |",
            w.case,
            w.equations,
            w.wall_s,
            w.cpu_s,
            w.assembly_s,
            w.symbolic_s,
            w.factorization_s,
            w.solve_s,
            w.eigen_s,
            w.output_s,
            w.other_s,
            w.newton_iterations,
            w.factorizations_per_iteration,
            w.path_factorizations_per_iteration,
            w.residuals_per_iteration,
            w.path_residuals_per_iteration,
            w.cpu_ms_per_iteration,
            w.peak_mb,
            w.estimate_mb,
            values.join("; ")
        );
    }
    s.push_str("\n### Observed convergence rates\n\n");
    s.push_str("Between successive meshes (h ∝ 1/elements): against the reference, and from the differences of three successive values (no reference; equal refinement ratios only).\n\n");
    s.push_str("| problem | p | quantity | meshes | rate vs reference | rate from differences | theory |\n|---|---:|---|---|---:|---:|---:|\n");
    for q in &r.rates {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} → {} | {} | {} | {} |",
            q.problem,
            q.degree,
            q.quantity,
            q.meshes[0],
            q.meshes[1],
            opt(q.against_reference, 2),
            opt(q.from_differences, 2),
            q.theory
        );
    }
    s.push_str("\n### One Newton iteration (Scordelis–Lo roof, u = 0)\n\n");
    s.push_str(
        "Default solver (AMD, `Parallelism::Auto`); phases shorter than 0.3 s are the fastest of 3. Times in s.\n\n",
    );
    s.push_str("| case | unknowns | tangent nnz | factor nnz | assembly | assembly CPU | symbolic | numeric | solve | assembly / numeric | peak MB |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for n in &r.newton {
        let d = &n.default;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.4} | {:.3} | {:.4} | {:.4} | {:.4} | {:.2} | {:.0} |",
            n.case,
            n.equations,
            n.tangent_nnz,
            d.factor_nnz,
            n.assembly_s,
            n.assembly_cpu_s,
            d.symbolic_s,
            d.numeric_s,
            d.solve_s,
            n.assembly_s / d.numeric_s,
            n.peak_mb
        );
    }
    s.push_str("\n### LDLᵀ options (same matrices)\n\n");
    s.push_str("Numeric factorization with AMD on one thread and on rayon's pool, and with nested dissection on the control net (one thread); `bitwise` tells whether the one-thread and threaded solutions agree in every bit.\n\n");
    s.push_str("| case | unknowns | AMD nnz | AMD numeric 1 thread | AMD numeric threads | speed-up | bitwise | max rel. diff | ND nnz | ND symbolic | ND numeric | ND / AMD numeric |\n|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n");
    for n in &r.newton {
        let nd = n.nd_seq.as_ref();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.4} | {:.4} | {:.2} | {} | {:.1e} | {} | {} | {} | {} |",
            n.case,
            n.equations,
            n.amd_seq.factor_nnz,
            n.amd_seq.numeric_s,
            n.amd_par.numeric_s,
            n.amd_seq.numeric_s / n.amd_par.numeric_s,
            if n.par_bitwise_equal { "yes" } else { "no" },
            n.par_max_relative_difference,
            nd.map_or("–".into(), |f| f.factor_nnz.to_string()),
            nd.map_or("–".into(), |f| format!("{:.4}", f.symbolic_s)),
            nd.map_or("–".into(), |f| format!("{:.4}", f.numeric_s)),
            nd.map_or("–".into(), |f| format!("{:.2}", f.numeric_s / n.amd_seq.numeric_s)),
        );
    }
    if !r.failures.is_empty() {
        s.push_str("\n### Failed cases\n\n");
        for f in &r.failures {
            let _ = writeln!(s, "- `{}`: {}", f.case, f.error);
        }
    }
    s.push_str("\n### Targets (issue #10)\n\n");
    for line in targets(&r.rows, &r.newton) {
        let _ = writeln!(s, "- {line}");
    }
    s
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**not met**"
    }
}

/// The path's work per recorded step of the counted nonlinear runs, largest over the runs (no
/// target: a step needs its converged point's factorization however few its Newton iterations,
/// so where steps take 0–1 iterations the per-iteration ratios above divide per-step costs by
/// almost nothing). None without such runs.
fn per_step(rows: &[Row]) -> Option<String> {
    let counted: Vec<&Row> = rows
        .iter()
        .filter(|r| r.problem != "scordelis_lo" && r.steps > 0 && r.path_factorizations_per_iteration.is_finite())
        .collect();
    let per = |r: &Row, all: usize, events: usize| all.saturating_sub(events) as f64 / r.steps as f64;
    let worst = |f: &dyn Fn(&Row) -> f64| {
        counted.iter().copied().max_by(|a, b| f(a).total_cmp(&f(b))).map(|r| (f(r), r.case.clone()))
    };
    let (f, fc) = worst(&|r| per(r, r.factorizations, r.event_factorizations))?;
    let (e, ec) = worst(&|r| per(r, r.residual_evaluations, r.event_residuals))?;
    Some(format!(
        "Per recorded step on the path (no target; a step's converged point is factorized for its tangent, inertia and eigenvalues however few its iterations, and its middle counted): largest {f:.2} factorizations (`{fc}`), {e:.2} residual evaluations (`{ec}`)."
    ))
}

/// Each target of issue #10 against the measured numbers (or "not measured").
pub fn targets(rows: &[Row], newton: &[NewtonRow]) -> Vec<String> {
    let mut t = Vec::new();
    let runs = rows.iter().filter(|r| r.problem != "scordelis_lo" && r.newton_iterations > 0);
    // The model of revolution's runs do not count their factorizations (NaN): not compared.
    let (nonlinear, uncounted): (Vec<&Row>, Vec<&Row>) =
        runs.partition(|r| r.path_factorizations_per_iteration.is_finite());
    if nonlinear.is_empty() {
        t.push("Factorizations and residual evaluations per Newton iteration: not measured (no nonlinear run).".into());
    } else {
        let worst = |f: fn(&Row) -> f64| {
            nonlinear.iter().copied().max_by(|a, b| f(a).total_cmp(&f(b))).map(|r| (f(r), r.case.clone()))
        };
        let (f, fc) = worst(|r| r.path_factorizations_per_iteration).expect("non-empty");
        let (e, ec) = worst(|r| r.residuals_per_iteration).expect("non-empty");
        let (pe, pec) = worst(|r| r.path_residuals_per_iteration).expect("non-empty");
        let events = nonlinear.iter().map(|r| r.event_factorizations).max().unwrap_or(0);
        t.push(format!(
            "≤ 1.2 factorizations per Newton iteration on the path (the run's less its events'): {} (largest {f:.2}, `{fc}`); ≤ 1.5 residual evaluations (R alone; a tangent's pass gives R too) per iteration: {} counting the whole run (largest {e:.2}, `{ec}`), {} on the path (largest {pe:.2}, `{pec}`), over the {} nonlinear runs{}; events: see their `factorizations` and `residual_evaluations` (largest factorization sum over one run {events}).",
            verdict(f <= 1.2),
            verdict(e <= 1.5),
            verdict(pe <= 1.5),
            nonlinear.len(),
            if uncounted.is_empty() {
                String::new()
            } else {
                format!(" ({} runs of the model of revolution, which does not count its work per phase, left out)", uncounted.len())
            }
        ));
    }
    if let Some(line) = per_step(rows) {
        t.push(line);
    }
    match rows.iter().find(|r| r.case == "panel_snap_through/p3/8x8") {
        Some(r) => t.push(format!(
            "Roof 8×8 cubic, whole path ≤ 0.5 s CPU: {} ({:.2} s CPU, {:.2} s wall); ≤ 6 ms per Newton iteration: {} ({:.2} ms CPU over {} iterations).",
            verdict(r.cpu_s <= 0.5),
            r.cpu_s,
            r.wall_s,
            verdict(r.cpu_ms_per_iteration <= 6.0),
            r.cpu_ms_per_iteration,
            r.newton_iterations
        )),
        None => t.push("Roof 8×8 cubic whole path: not measured (case panel_snap_through/p3/8x8 missing).".into()),
    }
    match rows.iter().find(|r| r.case == "scordelis_lo/p3/128x128") {
        Some(r) => t.push(format!(
            "Scordelis–Lo 128², p = 3, linear ≤ 4 s: {} ({:.2} s wall, {:.2} s CPU); ≤ 600 MB peak: {} ({:.0} MB).",
            verdict(r.wall_s <= 4.0),
            r.wall_s,
            r.cpu_s,
            verdict(r.peak_mb <= 600.0),
            r.peak_mb
        )),
        None => t.push("Scordelis–Lo 128², p = 3: not measured (run the full plan).".into()),
    }
    let band: Vec<&NewtonRow> = newton.iter().filter(|n| (10_000..=100_000).contains(&n.equations)).collect();
    if band.is_empty() {
        t.push("Tangent assembly ≤ numeric factorization from 10⁴ to 10⁵ unknowns: not measured.".into());
    } else {
        let parts: Vec<String> = band
            .iter()
            .map(|n| {
                format!(
                    "{} unknowns (p = {}): {:.3} s vs {:.3} s",
                    n.equations, n.degree, n.assembly_s, n.default.numeric_s
                )
            })
            .collect();
        let ok = band.iter().all(|n| n.assembly_s <= n.default.numeric_s);
        t.push(format!(
            "Tangent assembly ≤ numeric factorization from 10⁴ to 10⁵ unknowns: {} ({}).",
            verdict(ok),
            parts.join("; ")
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run without per-phase counts (NaN, the model of revolution's) is not the "largest".
    #[test]
    fn uncounted_runs_are_left_out_of_the_targets() {
        let run = |case: &str, f: f64| Row {
            case: case.into(),
            problem: case.split('/').next().unwrap().into(),
            newton_iterations: 4,
            path_factorizations_per_iteration: f,
            residuals_per_iteration: f,
            path_residuals_per_iteration: f,
            ..Default::default()
        };
        let rows = [run("clamped_disc/p3/8x16", 4.0), run("clamped_disc_revolution/p3/8x16", f64::NAN)];
        let line = &targets(&rows, &[])[0];
        assert!(line.contains("largest 4.00, `clamped_disc/p3/8x16`"), "{line}");
        assert!(line.contains("over the 1 nonlinear runs (1 runs of the model of revolution"), "{line}");
    }

    /// The path's work per step leaves the events' out: the shipped disc's 15 factorizations and
    /// 20 residuals over 5 recorded steps, its event 5 and 6 (benchmarks.md), are 2 and 2.8.
    #[test]
    fn per_step_work_leaves_the_events_out() {
        let disc = Row {
            case: "clamped_disc/p3/8x16".into(),
            problem: "clamped_disc".into(),
            newton_iterations: 2,
            steps: 5,
            factorizations: 15,
            event_factorizations: 5,
            residual_evaluations: 20,
            event_residuals: 6,
            path_factorizations_per_iteration: 5.0,
            ..Default::default()
        };
        let line = per_step(&[disc]).expect("a counted run");
        assert!(line.contains("largest 2.00 factorizations (`clamped_disc/p3/8x16`), 2.80 residual"), "{line}");
    }
}
