//! The figure kinds: what each shows, built from result.json / bench.json into [`Figure`]s.

use super::data::{BenchNewton, BenchRow, Branch, ResultFile, Step};
use super::figure::{Curve, Figure, Marker, Shape, Stroke};
use super::labels;
use super::style::{colour, INK, REFERENCE};
use super::PlotError;
use crate::study::expr::ParameterExpr;
use crate::study::PlotSpec;

/// Quantities every step may carry besides its `values` (usable as --x / --y of a diagram).
pub const STEP_QUANTITIES: [&str; 5] =
    ["parameter", "energy", "stretching_energy", "bending_energy", "negative_eigenvalues"];

/// The energies of an energy figure, J.
pub const ENERGIES: [&str; 3] = ["energy", "stretching_energy", "bending_energy"];

/// Samples of an analytic reference curve over its range.
const REFERENCE_SAMPLES: usize = 200;

/// Legend text of a branch: `branch 0`, `branch 1 (from B2)`.
fn branch_legend(r: &ResultFile, b: &Branch) -> String {
    match b.parent_event.and_then(|e| r.events.get(e).map(|ev| (e, ev))) {
        Some((e, ev)) => format!("branch {} (from {})", b.id, event_tag(&ev.kind, e)),
        None => format!("branch {}", b.id),
    }
}

/// Short tag of event `i`: `F3` (fold), `B3` (bifurcation), `M3` (Maxwell).
pub fn event_tag(kind: &str, i: usize) -> String {
    let c = kind.chars().next().map_or('E', |c| c.to_ascii_uppercase());
    format!("{c}{i}")
}

/// Consecutive steps of equal stability, each run sharing its first point with the previous
/// run's last, so that a solid and a dashed stretch meet without a gap. Steps without
/// stability output count as stable (solid).
fn stability_runs(steps: &[Step]) -> Vec<(bool, Vec<&Step>)> {
    let mut runs: Vec<(bool, Vec<&Step>)> = Vec::new();
    for s in steps {
        let stable = s.stable.unwrap_or(true);
        match runs.last_mut() {
            Some((st, run)) if *st == stable => run.push(s),
            Some((_, run)) => {
                let joint = *run.last().expect("runs are never empty");
                runs.push((stable, vec![joint, s]));
            }
            None => runs.push((stable, vec![s])),
        }
    }
    runs
}

/// Curves of one quantity `y(step)` against `x` along every branch: stable solid, unstable
/// dashed, branch colours; a black dashed legend entry "unstable" when anything is unstable.
fn branch_curves(r: &ResultFile, x: &str, y: &dyn Fn(&Step) -> Option<f64>) -> Vec<Curve> {
    let mut curves = Vec::new();
    for b in &r.branches {
        let legend = Some(branch_legend(r, b));
        let mut runs = stability_runs(&b.steps);
        // Solid runs first, so the branch's legend entry shows a solid line.
        runs.sort_by_key(|(stable, _)| !*stable);
        for (stable, run) in runs {
            let points = run.iter().map(|s| (s.quantity(x).unwrap_or(f64::NAN), y(s).unwrap_or(f64::NAN))).collect();
            let stroke = if stable { Stroke::Solid } else { Stroke::Dashed };
            curves.push(Curve { points, colour: colour(b.id), stroke, legend: legend.clone() });
        }
    }
    if curves.iter().any(|c| c.stroke == Stroke::Dashed) {
        curves.push(Curve { points: Vec::new(), colour: INK, stroke: Stroke::Dashed, legend: Some("unstable".into()) });
    }
    curves
}

/// Target steps (hollow circles in the branch colour) and located events (black, tagged).
fn event_markers(r: &ResultFile, x: &str, y: &str) -> Vec<Marker> {
    let mut out = Vec::new();
    for b in &r.branches {
        for s in b.steps.iter().filter(|s| s.kind == "target") {
            if let (Some(px), Some(py)) = (s.quantity(x), s.quantity(y)) {
                out.push(Marker {
                    at: (px, py),
                    shape: Shape::Ring,
                    colour: colour(b.id),
                    text: None,
                    legend: Some("target".into()),
                });
            }
        }
    }
    // A turning point belongs on the diagrams of its own output (against the parameter or as x).
    let shown = |e: &crate::results::plot::data::Event| e.output.as_deref().is_none_or(|o| o == y || o == x);
    for (i, e) in r.events.iter().enumerate().filter(|(_, e)| shown(e)) {
        if let (Some(px), Some(py)) = (e.quantity(x), e.quantity(y)) {
            out.push(Marker {
                at: (px, py),
                shape: Shape::of_kind(&e.kind),
                colour: INK,
                text: Some(event_tag(&e.kind, i)),
                legend: Some(e.kind.clone()),
            });
        }
    }
    out
}

/// Analytic reference curves of the study's `plot` section for output `y` (against the parameter).
fn references(r: &ResultFile, y: &str) -> Result<Vec<Curve>, PlotError> {
    let Some(section) = r.study.get("plot").filter(|v| !v.is_null()) else { return Ok(Vec::new()) };
    let spec: PlotSpec = serde_json::from_value(section.clone())
        .map_err(|e| PlotError::Input(format!("result.json /study/plot: {e}")))?;
    let constants = serde_json::from_value(r.study["constants"].clone()).unwrap_or_default();
    let alias = r.parameter_path().strip_prefix("/constants/");
    let p = &r.study["parameter"];
    let (start, end) = (p["start"].as_f64().unwrap_or(0.0), p["end"].as_f64().unwrap_or(1.0));
    let mut out = Vec::new();
    for (i, rf) in spec.references.iter().enumerate().filter(|(_, rf)| rf.y == y) {
        let f = ParameterExpr::compile(&rf.expression, alias, &constants)
            .map_err(|e| PlotError::Input(format!("result.json /study/plot/references/{i}/expression: {e}")))?;
        let [a, b] = rf.range.unwrap_or([start.min(end), start.max(end)]);
        let points = (0..=REFERENCE_SAMPLES)
            .map(|k| a + (b - a) * k as f64 / REFERENCE_SAMPLES as f64)
            .map(|p| (p, f.eval(p)))
            .collect();
        out.push(Curve { points, colour: REFERENCE, stroke: Stroke::Reference, legend: Some(rf.label.clone()) });
    }
    Ok(out)
}

/// Names a diagram axis may use: the outputs, then the step quantities present.
pub fn available(r: &ResultFile) -> Vec<String> {
    let mut names = r.value_names();
    let steps = || r.branches.iter().flat_map(|b| b.steps.iter());
    for q in STEP_QUANTITIES {
        if !names.iter().any(|n| n == q) && steps().any(|s| s.quantity(q).is_some()) {
            names.push(q.to_string());
        }
    }
    names
}

/// Rejects a name that no step carries, listing those that exist.
pub fn check_name(r: &ResultFile, name: &str, what: &str) -> Result<(), PlotError> {
    let names = available(r);
    if names.iter().any(|n| n == name) {
        Ok(())
    } else {
        Err(PlotError::Input(format!("unknown {what} `{name}`; available: {}", names.join(", "))))
    }
}

/// Bifurcation diagram of `y` against `x` (default: the parameter): every branch, stable solid,
/// unstable dashed, targets and events marked, analytic references of the study.
pub fn diagram(r: &ResultFile, x: &str, y: &str) -> Result<Figure, PlotError> {
    let mut curves = branch_curves(r, x, &|s| s.quantity(y));
    // References go on top: thin grey stays visible where the computed curve matches it.
    if x == "parameter" {
        curves.extend(references(r, y)?);
    }
    Ok(Figure {
        xlabel: labels::quantity_label(r, x),
        ylabel: labels::quantity_label(r, y),
        curves,
        markers: event_markers(r, x, y),
        ..Figure::default()
    })
}

/// Eigenvalue traces: each of the lowest eigenvalues of (K_T, M) against `x` per branch, with
/// the zero line (a trace crossing it is a loss of stability).
pub fn eigenvalues(r: &ResultFile, x: &str) -> Result<Figure, PlotError> {
    let k = r
        .branches
        .iter()
        .flat_map(|b| &b.steps)
        .filter_map(|s| s.lowest_eigenvalues.as_ref().map(Vec::len))
        .max()
        .unwrap_or(0);
    if k == 0 {
        return Err(PlotError::Input(
            "result.json has no lowest_eigenvalues (the study's stability.eigenvalues is 0?)".into(),
        ));
    }
    let mut curves = Vec::new();
    for j in 0..k {
        curves.extend(branch_curves(r, x, &|s: &Step| s.lowest_eigenvalues.as_ref().and_then(|v| v.get(j).copied())));
    }
    Ok(Figure {
        xlabel: labels::quantity_label(r, x),
        ylabel: labels::EIGENVALUE_LABEL.into(),
        hlines: vec![0.0],
        curves,
        ..Figure::default()
    })
}

/// Critical curve: the first critical value of the stepped parameter against the second study
/// number, error points skipped; markers by the kind of critical point.
pub fn critical(r: &ResultFile) -> Result<Figure, PlotError> {
    let cc = r.critical_curve.as_ref().ok_or_else(|| {
        PlotError::Input("result.json has no critical_curve (the study has no `critical_curve` section)".into())
    })?;
    let ok: Vec<_> = cc
        .points
        .iter()
        .filter_map(|p| p.critical.filter(|c| p.error.is_none() && c.is_finite()).map(|c| (p.value, c, p)))
        .collect();
    if ok.is_empty() {
        let why = cc.points.iter().find_map(|p| p.error.clone()).unwrap_or_else(|| "no points".into());
        return Err(PlotError::Input(format!("the critical curve has no critical points ({why})")));
    }
    let curve = Curve {
        points: ok.iter().map(|(v, c, _)| (*v, *c)).collect(),
        colour: colour(0),
        stroke: Stroke::Solid,
        legend: Some("first critical point".into()),
    };
    let markers = ok
        .iter()
        .map(|(v, c, p)| {
            let kind = p.kind.clone().unwrap_or_else(|| "critical".into());
            Marker { at: (*v, *c), shape: Shape::of_kind(&kind), colour: INK, text: None, legend: Some(kind) }
        })
        .collect();
    let ylabel = format!("critical {}", labels::parameter_label(r));
    Ok(Figure {
        xlabel: labels::path_label(&r.study, &cc.path),
        ylabel,
        curves: vec![curve],
        markers,
        ..Figure::default()
    })
}

/// Series name of a bench row: its problem, and its degree when known (`scordelis_lo p3`).
fn bench_series(r: &BenchRow) -> String {
    match r.degree {
        Some(p) => format!("{} p{p}", r.problem),
        None => r.problem.clone(),
    }
}

/// Speed against error: |relative error| against wall time (`x = "wall_s"`), CPU time
/// (`"cpu_s"`) or unknowns (`"equations"`), log-log, one series per problem and degree.
pub fn bench(rows: &[BenchRow], x: &str) -> Result<Figure, PlotError> {
    let xof = |r: &BenchRow| match x {
        "equations" => r.equations as f64,
        "cpu_s" => r.cpu_s.unwrap_or(f64::NAN),
        _ => r.wall_s,
    };
    let xlabel = match x {
        "wall_s" => "wall time (s)",
        "cpu_s" => "CPU time (s)",
        "equations" => "unknowns",
        _ => return Err(PlotError::Input(format!("unknown bench x `{x}`; available: wall_s, cpu_s, equations"))),
    };
    let mut series: Vec<String> = Vec::new();
    for r in rows {
        if !series.contains(&bench_series(r)) {
            series.push(bench_series(r));
        }
    }
    if series.is_empty() {
        return Err(PlotError::Input("bench.json has no rows".into()));
    }
    let curves = series
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let points = rows
                .iter()
                .filter(|r| bench_series(r) == *p)
                .map(|r| (xof(r), r.relative_error.map_or(f64::NAN, f64::abs)))
                .collect();
            Curve { points, colour: colour(i), stroke: Stroke::Points, legend: Some(p.to_string()) }
        })
        .collect();
    Ok(Figure { xlabel: xlabel.into(), ylabel: "|relative error|".into(), log: true, curves, ..Figure::default() })
}

/// A phase of a bench figure: its name and its time in a row, s.
type Phase<R> = (&'static str, fn(&R) -> f64);

/// One Newton iteration's phases (tangent assembly, symbolic analysis, numeric factorization,
/// solve) against unknowns, log-log, one series per phase and degree.
pub fn bench_scaling(rows: &[BenchNewton]) -> Result<Figure, PlotError> {
    if rows.is_empty() {
        return Err(PlotError::Input("bench.json has no Newton-iteration rows".into()));
    }
    let mut degrees: Vec<usize> = rows.iter().map(|r| r.degree).collect();
    degrees.sort_unstable();
    degrees.dedup();
    let phases: [Phase<BenchNewton>; 4] = [
        ("assembly", |r| r.assembly_s),
        ("symbolic", |r| r.default.symbolic_s),
        ("numeric", |r| r.default.numeric_s),
        ("solve", |r| r.default.solve_s),
    ];
    let mut curves = Vec::new();
    for (k, (name, f)) in phases.iter().enumerate() {
        for (d, p) in degrees.iter().enumerate() {
            let mut points: Vec<(f64, f64)> =
                rows.iter().filter(|r| r.degree == *p).map(|r| (r.equations as f64, f(r))).collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Degrees of one phase share its colour; the second degree is dashed.
            let stroke = if d == 0 { Stroke::Points } else { Stroke::Dashed };
            curves.push(Curve { points, colour: colour(k), stroke, legend: Some(format!("{name} p{p}")) });
        }
    }
    Ok(Figure { xlabel: "unknowns".into(), ylabel: "time (s)".into(), log: true, curves, ..Figure::default() })
}

/// Share of each phase of the wall time of `problem`'s study runs against unknowns, log-log.
pub fn bench_phases(rows: &[BenchRow], problem: &str) -> Result<Figure, PlotError> {
    let mut mine: Vec<&BenchRow> = rows.iter().filter(|r| r.problem == problem).collect();
    if mine.is_empty() {
        return Err(PlotError::Input(format!("bench.json has no rows of problem `{problem}`")));
    }
    mine.sort_by_key(|r| r.equations);
    let phases: [Phase<BenchRow>; 6] = [
        ("assembly", |r| r.assembly_s),
        ("factorization", |r| r.symbolic_s + r.factorization_s),
        ("solves", |r| r.solve_s),
        ("eigen", |r| r.eigen_s),
        ("output", |r| r.output_s),
        ("other", |r| r.other_s),
    ];
    let curves = phases
        .iter()
        .enumerate()
        .map(|(k, (name, f))| Curve {
            points: mine.iter().map(|r| (r.equations as f64, f(r) / r.wall_s)).collect(),
            colour: colour(k),
            stroke: Stroke::Points,
            legend: Some(name.to_string()),
        })
        .collect();
    Ok(Figure {
        xlabel: format!("unknowns ({problem})"),
        ylabel: "share of wall time".into(),
        log: true,
        curves,
        ..Figure::default()
    })
}
