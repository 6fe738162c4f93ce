//! The benchmark cases: reference studies at a degree and a mesh, run whole through
//! [`crate::study::runner::run`], and what each is compared with.

use super::measure;
use crate::study;
use crate::study::runner::{self, RunSummary};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `studies/scordelis_lo.json`.
pub const SCORDELIS: &str = include_str!("../../studies/scordelis_lo.json");

/// j₁,₁², the clamped plate's axisymmetric buckling coefficient N_c R²/D (THEORY §6 rounds it
/// to 14.682).
pub const CLAMPED_K: f64 = 14.681_970_642_123_892;

/// One compared quantity of a case.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Quantity {
    /// Name (`w_mid_free_edge`, `P_max`, …).
    pub name: String,
    /// Computed value (NaN when the run did not produce it).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub value: f64,
    /// Reference value, when there is one.
    pub reference: Option<f64>,
    /// (value − reference)/reference.
    pub relative_error: Option<f64>,
    /// The rate theory expects for this quantity at the case's degree (see docs/benchmarks.md).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub theory_rate: f64,
}

/// One study run: sizes, times, counts, memory, errors.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Row {
    /// Problem name.
    pub problem: String,
    /// Case name (`scordelis_lo/p3/16x16`), the argument of `stimshell bench --one`.
    pub case: String,
    /// B-spline degree.
    pub degree: usize,
    /// Elements per direction.
    pub elements: [usize; 2],
    /// Unknowns.
    pub equations: usize,
    /// Wall time of the whole run (model build to result.json), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub wall_s: f64,
    /// CPU time of the whole run (user + system, every thread; 10 ms resolution), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub cpu_s: f64,
    /// Time in residual and tangent assembly, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub assembly_s: f64,
    /// Symbolic analysis, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub symbolic_s: f64,
    /// Numeric factorizations, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub factorization_s: f64,
    /// Triangular solves, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub solve_s: f64,
    /// Eigen solves, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub eigen_s: f64,
    /// Writing results, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub output_s: f64,
    /// The rest of the wall time (model build, step control, bookkeeping), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub other_s: f64,
    /// Newton iterations (sum over the recorded steps).
    pub newton_iterations: usize,
    /// Numeric factorizations.
    pub factorizations: usize,
    /// Factorizations served from one already done at the same state.
    pub factorizations_reused: usize,
    /// Residual evaluations (R alone).
    pub residual_evaluations: usize,
    /// Tangent assemblies (R and K together).
    pub tangent_assemblies: usize,
    /// Solves (right-hand sides).
    pub solves: usize,
    /// Eigen solves.
    pub eigen_solves: usize,
    /// Recorded steps.
    pub steps: usize,
    /// Factorizations spent locating events (the sum of their `factorizations`).
    #[serde(default)]
    pub event_factorizations: usize,
    /// Factorizations per Newton iteration (all of the run's).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub factorizations_per_iteration: f64,
    /// Factorizations per Newton iteration on the path: the run's less its events'.
    #[serde(default = "super::measure::nan", deserialize_with = "super::measure::nan_if_null")]
    pub path_factorizations_per_iteration: f64,
    /// Residual evaluations per Newton iteration (all of the run's).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub residuals_per_iteration: f64,
    /// Residual evaluations spent locating events (the sum of their `residual_evaluations`).
    #[serde(default)]
    pub event_residuals: usize,
    /// Residual evaluations per Newton iteration on the path: the run's less its events'.
    #[serde(default = "super::measure::nan", deserialize_with = "super::measure::nan_if_null")]
    pub path_residuals_per_iteration: f64,
    /// CPU time per Newton iteration, ms (whole run's CPU over its iterations).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub cpu_ms_per_iteration: f64,
    /// Stored tangent entries (lower triangle).
    pub tangent_nnz: usize,
    /// Non-zeros of the factor.
    pub factor_nnz: usize,
    /// Peak resident memory of the process that ran only this case, MB.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub peak_mb: f64,
    /// Admission's memory estimate of the study, MB.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub estimate_mb: f64,
    /// Run status.
    pub status: String,
    /// Compared quantities.
    pub quantities: Vec<Quantity>,
    /// The first quantity's value (for `stimshell plot --kind bench`).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub value: f64,
    /// The first quantity's reference (NaN: none).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub reference: f64,
    /// The largest |relative error| of the quantities with a reference, with its sign.
    pub relative_error: Option<f64>,
}

/// What a problem reads from its run, with the rate theory expects at degree p.
type Read = fn(&RunSummary) -> Vec<f64>;

/// A compared quantity: name, reference (None: none), the rate theory expects at degree p.
pub type Compared = (&'static str, Option<f64>, fn(usize) -> f64);

/// A reference study, how it is run and what its runs are compared with.
pub struct Problem {
    /// Name (the first part of a case name).
    pub name: &'static str,
    /// The study file's text.
    pub study: &'static str,
    /// `stability` replacing the study's (None: as shipped).
    pub stability: Option<&'static str>,
    /// Compared quantities: name, reference, theory rate at degree p.
    pub quantities: Vec<Compared>,
    /// Values of the quantities from a run.
    pub read: Read,
    /// Run on the model of revolution instead of the patch (`"model": "axisymmetric"`), as a
    /// whole run like the patch model's.
    pub revolution: bool,
}

/// Rate of a point displacement: the L² rate of a fourth-order problem with C^{p−1} degree-p
/// splines, min(p + 1, 2(p − 1)) (energy-norm rate p − 1, Aubin–Nitsche).
fn point_rate(p: usize) -> f64 {
    ((p + 1) as f64).min(2.0 * (p as f64 - 1.0))
}

/// Rate of energies and of critical and limit loads: twice the energy-norm rate, 2(p − 1).
fn energy_rate(p: usize) -> f64 {
    2.0 * (p as f64 - 1.0)
}

/// Rate of the limit loads of a roof under a point force: the deflection under a point load is
/// only in H^{3−ε} (w ~ r² ln r), so the energy-norm error is O(h^{1−ε}) whatever the degree and
/// energy-like quantities converge like h^{min(2(p−1), 2)}.
fn point_load_rate(p: usize) -> f64 {
    energy_rate(p).min(2.0)
}

fn scordelis(s: &RunSummary) -> Vec<f64> {
    let last = s.steps.last();
    ["w_mid_free_edge", "strain_energy"]
        .iter()
        .map(|k| last.and_then(|r| r.values.get(*k).copied()).unwrap_or(f64::NAN))
        .collect()
}

/// The load at the first two folds of the main path (kN): the load maximum and minimum.
fn snap(s: &RunSummary) -> Vec<f64> {
    let folds: Vec<f64> = s.events.iter().filter(|e| e.kind == "fold" && e.branch == 0).map(|e| e.parameter).collect();
    vec![folds.first().copied().unwrap_or(f64::NAN), folds.get(1).copied().unwrap_or(f64::NAN)]
}

fn first_bifurcation(s: &RunSummary) -> f64 {
    s.events.iter().find(|e| e.kind == "bifurcation").map_or(f64::NAN, |e| e.parameter)
}

fn disc(s: &RunSummary) -> Vec<f64> {
    // N_c R²/D with N = E t e/(1 − ν) (study: E = 1, t = 0.01, ν = 0.3, R = 1).
    let d = 1e-6 / (12.0 * (1.0 - 0.09));
    vec![0.01 * first_bifurcation(s) / 0.7 / d]
}

fn bifurcation_parameter(s: &RunSummary) -> Vec<f64> {
    vec![first_bifurcation(s)]
}

/// V_c = (t²/R) √(k E / (9 ε)) of `studies/dielectric_film.json` (THEORY §6).
fn dielectric_reference() -> f64 {
    let (t, r, e, eps): (f64, f64, f64, f64) = (0.01, 1.0, 1.0e6, 3.5416e-11);
    t * t / r * (CLAMPED_K * e / (9.0 * eps)).sqrt()
}

/// Limit loads of the snap-through roof (kN), computed here: Sze, Liu & Lo (2004) publish the
/// load–deflection curve, not its limit loads, so the reference is this code's degree-4 run on
/// 32×32 elements (`stimshell bench --cases panel_snap_through/p4/32x32`), which differs from
/// the 24×24 one by 5.7e-6 (P_max) and 3.8e-5 (P_min) relative: errors below those are not
/// resolved by it.
pub const SNAP_REFERENCE: [f64; 2] = [2.225_359_816, 0.510_862_858];

/// The problems, by name.
pub fn problems() -> Vec<Problem> {
    vec![
        Problem {
            name: "scordelis_lo",
            study: SCORDELIS,
            stability: Some(r#"{"eigenvalues": 0}"#),
            quantities: vec![("w_mid_free_edge", Some(0.3006), point_rate), ("strain_energy", None, energy_rate)],
            read: scordelis,
            revolution: false,
        },
        Problem {
            name: "panel_snap_through",
            study: include_str!("../../studies/panel_snap_through.json"),
            stability: None,
            quantities: vec![
                ("P_max", Some(SNAP_REFERENCE[0]), point_load_rate),
                ("P_min", Some(SNAP_REFERENCE[1]), point_load_rate),
            ],
            read: snap,
            revolution: false,
        },
        Problem {
            name: "clamped_disc",
            study: include_str!("../../studies/clamped_disc_compression.json"),
            stability: Some(r#"{"eigenvalues": 0}"#),
            quantities: vec![("k_c", Some(CLAMPED_K), energy_rate)],
            read: disc,
            revolution: false,
        },
        Problem {
            name: "dielectric_film",
            study: include_str!("../../studies/dielectric_film.json"),
            stability: Some(r#"{"eigenvalues": 0}"#),
            quantities: vec![("V_c", Some(dielectric_reference()), energy_rate)],
            read: bifurcation_parameter,
            revolution: false,
        },
        Problem {
            name: "dielectric_film_revolution",
            study: include_str!("../../studies/dielectric_film.json"),
            stability: None,
            quantities: vec![("V_c", Some(dielectric_reference()), energy_rate)],
            read: bifurcation_parameter,
            revolution: true,
        },
        Problem {
            name: "annulus",
            study: include_str!("../../studies/annulus_critical_thickness.json"),
            stability: None,
            quantities: vec![("t_c", Some(ANNULUS_REFERENCE), energy_rate)],
            read: bifurcation_parameter,
            revolution: false,
        },
        Problem {
            name: "annulus_revolution",
            study: include_str!("../../studies/annulus_critical_thickness.json"),
            stability: None,
            quantities: vec![("t_c", Some(ANNULUS_REFERENCE), energy_rate)],
            read: bifurcation_parameter,
            revolution: true,
        },
    ]
}

/// Critical thickness of `studies/annulus_critical_thickness.json`: the model of revolution's
/// on 64 cubic elements (`stimshell bench --cases annulus_revolution/p3/64x32`), which differs
/// from 32 elements by 8e-8 relative; the patch model converges to it (tests/revolution.rs).
pub const ANNULUS_REFERENCE: f64 = 0.028_628_969_8;

/// The study of `problem` at degree `p` on `elements`.
pub fn study_at(problem: &Problem, p: usize, elements: [usize; 2]) -> Result<study::LoadedStudy, String> {
    let mut json: serde_json::Value = serde_json::from_str(problem.study).map_err(|e| e.to_string())?;
    json["discretization"] = serde_json::json!({"degree": p, "elements": elements});
    if problem.revolution {
        json["model"] = "axisymmetric".into();
    }
    if let Some(s) = problem.stability {
        json["stability"] = serde_json::from_str(s).map_err(|e| e.to_string())?;
    }
    study::parse(&json.to_string(), problem.name).map_err(|e| e.to_string())
}

/// Runs `problem` at degree `p` on `elements` in `dir` (emptied first).
pub fn run(case: &str, problem: &Problem, p: usize, elements: [usize; 2], dir: &Path) -> Result<Row, String> {
    let loaded = study_at(problem, p, elements)?;
    let estimate = crate::study::admission::memory_estimate(&loaded.study);
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let (s, wall_s, cpu_s) = measure::timed(|| runner::run(&loaded, dir, &mut |_| {}));
    let s = s.map_err(|e| format!("{case}: {e}"))?;
    let values = (problem.read)(&s);
    let quantities: Vec<Quantity> = problem
        .quantities
        .iter()
        .zip(&values)
        .map(|(&(name, reference, rate), &value)| {
            let reference = reference.filter(|r| r.is_finite());
            let relative_error = reference.map(|r| (value - r) / r).filter(|e| e.is_finite());
            Quantity { name: name.into(), value, reference, relative_error, theory_rate: rate(p) }
        })
        .collect();
    let relative_error = quantities.iter().filter_map(|q| q.relative_error).fold(None, |m: Option<f64>, e| match m {
        Some(m) if m.abs() >= e.abs() => Some(m),
        _ => Some(e),
    });
    let t = &s.timing;
    let iterations: usize = s.steps.iter().map(|r| r.newton_iterations).sum();
    let per = |x: usize| if iterations > 0 { x as f64 / iterations as f64 } else { f64::NAN };
    let located: usize = s.events.iter().filter_map(|e| e.factorizations).sum();
    let located_r: usize = s.events.iter().filter_map(|e| e.residual_evaluations).sum();
    let phases = t.assembly_s + t.symbolic_s + t.factorization_s + t.solve_s + t.eigen_s + t.output_s;
    Ok(Row {
        problem: problem.name.into(),
        case: case.into(),
        degree: p,
        elements,
        equations: t.equations,
        wall_s,
        cpu_s,
        assembly_s: t.assembly_s,
        symbolic_s: t.symbolic_s,
        factorization_s: t.factorization_s,
        solve_s: t.solve_s,
        eigen_s: t.eigen_s,
        output_s: t.output_s,
        other_s: (wall_s - phases).max(0.0),
        newton_iterations: iterations,
        factorizations: t.factorizations,
        factorizations_reused: t.factorizations_reused,
        residual_evaluations: t.residual_evaluations,
        tangent_assemblies: t.tangent_assemblies,
        solves: t.solves,
        eigen_solves: t.eigen_solves,
        steps: s.steps.len(),
        event_factorizations: located,
        factorizations_per_iteration: per(t.factorizations),
        path_factorizations_per_iteration: per(t.factorizations.saturating_sub(located)),
        residuals_per_iteration: per(t.residual_evaluations),
        event_residuals: located_r,
        path_residuals_per_iteration: per(t.residual_evaluations.saturating_sub(located_r)),
        cpu_ms_per_iteration: if iterations > 0 { 1e3 * cpu_s / iterations as f64 } else { f64::NAN },
        tangent_nnz: t.tangent_nnz,
        factor_nnz: t.factor_nnz,
        peak_mb: measure::peak_rss_mb().unwrap_or(f64::NAN),
        estimate_mb: estimate.bytes as f64 / 1e6,
        status: s.status.clone(),
        value: quantities.first().map_or(f64::NAN, |q| q.value),
        reference: quantities.first().and_then(|q| q.reference).unwrap_or(f64::NAN),
        relative_error,
        quantities,
    })
}
