//! Counts of work (exact, unlike times): a linear solve is one assembly, one factorization and
//! one solve; a path's events are located within the budget of factorizations; the
//! eigenvalues from the factorization the path reuses equal those of a fresh one.

use stimshell::model::problem::ShellProblem;
use stimshell::path::problem::Problem;
use stimshell::study::runner::{self, RunSummary};
use stimshell::{path::stability, study};

fn run(name: &str) -> RunSummary {
    let loaded = study::load(std::path::Path::new(&format!("studies/{name}.json"))).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-counts-{name}-{}", std::process::id()));
    runner::run(&loaded, &dir, &mut |_| {}).unwrap()
}

#[test]
fn a_linear_solve_is_one_assembly_one_factorization_one_solve() {
    let loaded = study::load(std::path::Path::new("studies/scordelis_lo.json")).unwrap();
    let mut json = loaded.json.clone();
    json["stability"] = serde_json::json!({"eigenvalues": 0});
    let loaded = study::parse(&json.to_string(), "scordelis_no_eigen").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-counts-linear-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let t = &s.timing;
    assert_eq!((t.tangent_assemblies, t.factorizations, t.solves), (1, 1, 1), "{t:?}");
    // R(0, 0) for the effective load comes with the reference tangent's pass, and the load
    // vector without the kernel: one residual, at the solution for the report.
    assert!(t.residual_evaluations <= 1, "{t:?}");
    assert_eq!(t.rates_differenced, 0, "{t:?}");
}

/// The snap-through roof (two folds, two bifurcations): every event within 15 factorizations
/// (the budget; measured 4, 7, 13, 4) and the path, less its events, within 1.2 per
/// Newton iteration (the budget; measured 82 for 94 iterations: per step Newton at the
/// predictor, a chord to the tolerance on its factorization, the converged point's tangent and
/// the count in the step's middle), and so are the path's residuals within 1.5. A fold's
/// augmented Newton makes one residual pass per iteration (the one-sided difference for g_u; R
/// comes with the tangent's pass): at most its factorizations (measured 3 for 4 on both).
#[test]
fn snap_through_events_cost_at_most_fifteen_factorizations() {
    let s = run("panel_snap_through");
    let critical: Vec<_> = s.events.iter().filter(|e| e.kind == "fold" || e.kind == "bifurcation").collect();
    assert_eq!(critical.len(), 4);
    for e in &critical {
        let f = e.factorizations.expect("located events record their cost");
        assert!(f <= 15, "{} at p = {} took {f} factorizations", e.kind, e.parameter);
    }
    let iterations: usize = s.steps.iter().map(|r| r.newton_iterations).sum();
    let located: usize = critical.iter().filter_map(|e| e.factorizations).sum();
    let t = &s.timing;
    let path = t.factorizations - located;
    assert!((path as f64) <= 1.2 * iterations as f64, "{path} factorizations for {iterations} Newton iterations");
    for e in critical.iter().filter(|e| e.kind == "fold") {
        let (f, r) = (e.factorizations.unwrap(), e.residual_evaluations.unwrap());
        assert!(r <= f, "fold at p = {}: {r} residuals for {f} factorizations", e.parameter);
    }
    // Residuals (R alone) on the path, less the events' (measured 100 of 131 for 94 iterations;
    // the events' 3, 12, 13, 3; one per step's middle, whose count's pass gives the residual of
    // its first chord iterate): within the 1.5 per iteration, and so is the whole run's
    // (the secant's iterates start from the path's departure from the step's interpolation at the
    // iterates before, their load scale interpolated: 152 before).
    let located_r: usize = critical.iter().map(|e| e.residual_evaluations.expect("located events record it")).sum();
    let path_r = t.residual_evaluations - located_r;
    assert!((path_r as f64) <= 1.5 * iterations as f64, "{path_r} residuals for {iterations} Newton iterations");
    let all_r = t.residual_evaluations;
    assert!((all_r as f64) <= 1.5 * iterations as f64, "{all_r} residuals in the run for {iterations} iterations");
    // The load factor's rate is the load vector: no residual differences anywhere.
    assert_eq!(t.rates_differenced, 0);
}

/// The free annulus (`studies/annulus_critical_thickness.json`: its rigid motions held by springs
/// of 10⁻⁹, eigenvalues far nearer zero than the crossing one) buckles at the critical thickness of
/// the model of revolution on the same meridian mesh (`"model": "axisymmetric"`, 8 elements:
/// 0.02862836485, −2.11e-5 from the converged value; measured 7.7e-9 apart): the secant on the test
/// function locates it (before, its Euclidean border overlapped the rigid motions, g kept its sign
/// and bisection took 23 factorizations), and its path stops at the bound without locating the
/// crossings past it (before, 65 factorizations were spent there): measured 8 for the event and 20
/// for the run, 123 before.
#[test]
fn a_crossing_next_to_weakly_held_rigid_motions_costs_its_budget_and_nothing_past_the_bound() {
    let s = run("annulus_critical_thickness");
    let bifurcations: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation").collect();
    assert_eq!(bifurcations.len(), 1, "{:?}", s.events);
    let e = bifurcations[0];
    let revolution = 0.02862836485;
    assert!((e.parameter - revolution).abs() / revolution < 5e-8, "t_c = {}", e.parameter);
    assert_eq!(e.located_by, Some(stimshell::path::continuation::Location::TestFunction), "{e:?}");
    assert!(e.factorizations.unwrap() <= 15, "{e:?}");
    assert!(s.timing.factorizations <= 25, "{:?}", s.timing);
}

/// The same annulus on the model of revolution (`"model": "axisymmetric"`, its springs dropped:
/// the model removes rigid motions itself): the crossing within the budget at the same
/// thickness, every ∂R/∂p exact from the thickness's section rates (none differenced), and no
/// tangent pass without a factorization of its own (the reference tangent of the spectral scale
/// aside): a pass at a state makes the axisymmetric family's factorization or, for the side
/// families (one kernel pass for all), one factorization per family counted there.
#[test]
fn the_annulus_of_revolution_locates_within_budget_with_exact_rates() {
    let loaded = study::load(std::path::Path::new("studies/annulus_critical_thickness.json")).unwrap();
    let mut json = loaded.json.clone();
    json["model"] = serde_json::json!("axisymmetric");
    json["supports"] = serde_json::json!([]);
    let loaded = study::parse(&json.to_string(), "annulus_revolution").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-counts-annulus-revolution-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let e = s.events.iter().find(|e| e.kind == "bifurcation").expect("the annulus buckles");
    assert!((e.parameter - 0.02862836485).abs() / 0.02862836485 < 5e-8, "t_c = {}", e.parameter);
    assert!(e.factorizations.unwrap() <= 15, "{e:?}");
    assert_eq!(s.timing.rates_differenced, 0, "{:?}", s.timing);
    assert!(s.timing.rates_exact > 0 && s.timing.tangent_assemblies <= s.timing.factorizations + 1, "{:?}", s.timing);
}

/// The clamped disc's bifurcation (a stimulus parameter, its rate exact from the point data)
/// within budget.
#[test]
fn disc_bifurcation_costs_at_most_fifteen_factorizations() {
    let s = run("clamped_disc_compression");
    let e = s.events.iter().find(|e| e.kind == "bifurcation").expect("the disc buckles");
    assert!(e.factorizations.unwrap() <= 15, "{e:?}");
    assert_eq!(s.timing.rates_differenced, 0);
}

/// For a stimulus parameter the exact ∂R/∂p comes with passes that are made anyway: the
/// effective load R(0, p) and its rate in one residual pass, and the rate at a factorized
/// state from the tangent's pass, so asking for it there costs no assembly.
#[test]
fn a_stimulus_rate_rides_on_the_residual_and_tangent_passes() {
    let loaded = study::load(std::path::Path::new("studies/clamped_disc_compression.json")).unwrap();
    let mut pr = ShellProblem::new(&loaded).unwrap();
    let p = 0.5 * loaded.study.parameter.end;
    let (r0, t0) = (pr.residual_evaluations(), pr.costs().tangent_assemblies);
    pr.residual_scale(p).unwrap();
    assert_eq!(pr.residual_evaluations() - r0, 1, "R(0, p) and its rate: one pass");
    let u: Vec<f64> = (0..pr.dim()).map(|i| 1e-9 * ((i % 7) as f64 - 3.0)).collect();
    pr.factorize(&u, p).unwrap();
    let r1 = pr.residual_evaluations();
    let rate = pr.parameter_derivative(&u, p).unwrap();
    assert_eq!(pr.residual_evaluations(), r1, "the rate at a factorized state is the tangent pass's");
    assert_eq!(pr.costs().tangent_assemblies - t0, 1);
    // The same rate as a pass of its own (a fresh problem, no factorization there).
    let mut fresh = ShellProblem::new(&loaded).unwrap();
    assert_eq!(fresh.parameter_derivative(&u, p).unwrap(), rate);
}

/// The shift-invert eigenvalues served from the factorization held since the tangent (no new
/// factorization) equal those of a problem that factorizes afresh at the same state.
#[test]
fn reused_factorization_gives_the_eigenvalues_of_a_fresh_one() {
    let loaded = study::load(std::path::Path::new("studies/panel_snap_through.json")).unwrap();
    let mut pr = ShellProblem::new(&loaded).unwrap();
    // A loaded state: a few Newton steps at load factor 1.
    let zero = vec![0.0; pr.dim()];
    let ns = stimshell::path::solver::NewtonSettings { tolerance: 1e-10, max_iterations: 25 };
    let u = stimshell::path::solver::newton(&mut pr, &zero, 1.0, ns, false).unwrap().u;
    pr.factorize(&u, 1.0).unwrap();
    let before = pr.factorizations();
    let reused = stability::lowest_eigenvalues(&mut pr, &u, 1.0, 4, None).unwrap();
    assert_eq!(pr.factorizations(), before, "the eigen solve factorized again");
    let mut fresh = ShellProblem::new(&loaded).unwrap();
    let again = stability::lowest_eigenvalues(&mut fresh, &u, 1.0, 4, None).unwrap();
    assert_eq!(fresh.factorizations(), 1);
    for (a, b) in reused.values.iter().zip(&again.values) {
        // ARPACK's tolerance is 1e-10 relative.
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{a} vs {b}");
    }
}

/// A reference state without stiffness (Young's modulus 0, which validation refuses, set after
/// it) gives the eigenvalues no scale: building the problem is an error, not a scale of 1.
#[test]
fn a_reference_state_without_stiffness_is_an_error() {
    let mut loaded = study::load(std::path::Path::new("studies/panel_snap_through.json")).unwrap();
    loaded.study.material.young = Some(0.0);
    let model = stimshell::model::ShellModel::new(&loaded.study, 0.0, None).unwrap();
    let err = ShellProblem::with_model(&loaded, model).err().expect("no scale, no problem");
    assert!(err.to_string().contains("no scale"), "{err}");
}
