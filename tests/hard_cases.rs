//! Three hard cases, each against an independent reference: a very thin panel (R/t = 10⁴) curled
//! isometrically by a hoop natural curvature (exact stress-free cylinder), an axially compressed
//! cylinder whose buckling eigenvalues cluster (classical N_c, THEORY §6), and the pinched cylinder
//! over rigid diaphragms (Sze, Liu & Lo 2004; small-load response of Lindberg et al. 1969).
//! Each prints what it measured.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use stimshell::results::{EventRecord, StepRecord};
use stimshell::study;
use stimshell::study::runner::{self, RunSummary};

#[path = "common/converged.rs"]
mod converged;

fn doc(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies").join(name);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("stimshell-hard-{tag}-{}", std::process::id()))
}

fn run(d: &Value, tag: &str) -> RunSummary {
    let loaded = study::parse(&d.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    runner::run(&loaded, &dir(tag), &mut |_| {}).unwrap()
}

/// Every step converged by the residual test: none accepted at round-off.
fn assert_converged_by_residual(s: &RunSummary, tolerance: f64) {
    let round_off = converged::assert_converged(&s.steps, tolerance);
    assert_eq!(round_off, 0, "steps accepted at round-off");
}

fn step_at<'a>(s: &'a RunSummary, kind: &str, p: f64) -> &'a StepRecord {
    s.steps.iter().find(|r| r.kind == kind && r.parameter == p).unwrap_or_else(|| panic!("no {kind} step at p = {p}"))
}

/// The stress-free cylinder of hoop curvature κ = 1/R − k (R = 1) with the panel's arc length
/// α = π/2: mean curvature (k − 1)/2 and the chord between the straight free edges.
fn curled_panel(k: f64) -> (f64, f64) {
    let alpha = std::f64::consts::FRAC_PI_2;
    let kappa = 1.0 - k;
    let chord = if kappa.abs() < 1e-12 { alpha } else { 2.0 * (0.5 * kappa * alpha).sin() / kappa };
    ((k - 1.0) / 2.0, chord)
}

#[test]
fn very_thin_panel_r_over_t_1e4_curls_into_the_stress_free_cylinder() {
    let mut d = doc("thin_panel_hoop_curvature.json");
    let tol = d["solver"]["tolerance"].as_f64().unwrap();
    println!("thin panel R/t = 1e4: hoop elements  equations  |dH/H| at kR = 0.5, 1.5  |dchord/chord|  wall s");
    let mut errors = Vec::new();
    for n in [32, 64, 128] {
        d["discretization"]["elements"] = json!([2, n]);
        let s = run(&d, &format!("thin{n}"));
        assert_eq!(s.status, "completed");
        assert_converged_by_residual(&s, tol);
        let last = s.steps.last().unwrap();
        assert_eq!((last.kind.as_str(), last.parameter), ("bound", 1.5), "the path reaches its end");
        // The exact path is stable and monotone: a resolved mesh shows no critical point (8 hoop
        // elements lock and show a spurious fold at kR = 1.42 and bifurcations).
        assert!(s.events.iter().all(|e| e.kind == "turning_point"), "{:?}", s.events);
        assert!(s.steps.iter().all(|r| r.negative_eigenvalues == Some(0)));
        let mut worst: f64 = 0.0;
        let mut line = String::new();
        for (kind, k) in [("target", 0.5), ("bound", 1.5)] {
            let r = step_at(&s, kind, k);
            let (h, chord) = curled_panel(k);
            let eh = (r.values["mean_curvature"] - h).abs() / h.abs();
            let ec = (r.values["chord"] - chord).abs() / chord;
            line += &format!("  {eh:.2e}  {ec:.2e}");
            worst = worst.max(eh).max(ec);
        }
        // Flat at kR = 1 (a straight arc is in the space): exact to round-off on every mesh.
        let flat = step_at(&s, "target", 1.0);
        assert!(flat.values["mean_curvature"].abs() < 1e-9, "H at kR = 1: {}", flat.values["mean_curvature"]);
        println!("{n:>8}  {:>9} {line}  {:.2}", s.timing.equations, s.timing.total_s);
        errors.push(worst);
    }
    // Measured: 1.4e-4, 2.3e-6, 3.3e-8: locking-limited, then about 2^6 per halving of h.
    assert!(errors[2] < 3e-7, "128 hoop elements: {errors:?}");
    assert!(errors[0] > 30.0 * errors[1] && errors[1] > 30.0 * errors[2], "convergence {errors:?}");
}

fn e_c() -> f64 {
    // e_c = N_c/(E t) = t/(R √(3(1 − ν²))), t = 0.01, R = 1, ν = 0.3.
    0.01 / (3.0f64 * (1.0 - 0.09)).sqrt()
}

/// Donnell's critical N/N_c of the mode cos(mπx/L) cos(nθ) of a cylinder with R = 1, t = 0.01,
/// ν = 0.3, under membrane prebuckling: (k⁴/(α²α_c²) + α²α_c²/k⁴)/2, k² = α² + n², α_c⁴ = Et/(DR²).
fn donnell(m: usize, n: usize, l: f64) -> f64 {
    let d: f64 = 1e-6 / (12.0 * (1.0 - 0.09));
    let ac2 = (0.01 / d).sqrt();
    let a = m as f64 * std::f64::consts::PI / l;
    let k2 = a * a + (n * n) as f64;
    let x = k2 * k2 / (a * a * ac2);
    0.5 * (x + 1.0 / x)
}

fn critical_events(s: &RunSummary) -> Vec<&EventRecord> {
    s.events.iter().filter(|e| e.kind == "bifurcation" || e.kind == "fold").collect()
}

#[test]
fn axially_compressed_cylinder_with_clustered_buckling_modes() {
    let d = doc("cylinder_axial_compression.json");
    let s = run(&d, "cyl96");
    assert_eq!(s.status, "completed");
    assert_converged_by_residual(&s, 1e-9);
    // Linear buckling about the unloaded state of the same mesh (about the study's own start,
    // 0.985 e_c, src/path/buckling.rs assembles K₀ at u = 0 instead of at the start's equilibrium
    // and reports 0.98773: see the report).
    let mut unloaded = d.clone();
    unloaded["parameter"]["start"] = 0.0.into();
    unloaded["continuation"] = json!({"max_steps": 1});
    unloaded["stability"]["eigenvalues"] = json!(0);
    unloaded["stability"]["linear_buckling"] = json!(2);
    let _ = run(&unloaded, "cyl96-lb");
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(dir("cyl96-lb").join("result.json")).unwrap()).unwrap();
    let lb = r["linear_buckling"]["critical_parameters"][0].as_f64().unwrap() / e_c();
    let crit = critical_events(&s);
    println!("cylinder 8x96: events (p/e_c, multiplicity, counts):");
    for e in &crit {
        println!("  {} {:.7} {:?} {:?}", e.kind, e.parameter / e_c(), e.multiplicity, e.negative_eigenvalues);
    }
    assert!(crit.len() >= 3 && crit.iter().all(|e| e.kind == "bifurcation"), "{crit:?}");

    // (a) The first critical load against the classical value. With symmetry ends the modes are
    // Fourier modes of an infinite cylinder; what separates the located value from N_c is the
    // discrete Koiter circle (Donnell's minimum over the admissible (m, n) of L = 0.5 is
    // 1.0017 N_c) and Donnell's shallow-shell approximation against the Kirchhoff–Love shell,
    // of order 2/(k²R²) = 1.7 % for the first mode (m, n) = (1, 9) (k²R² = (π/L)² + 81 = 120).
    let first = crit[0].parameter / e_c();
    let min_donnell = (1..6).flat_map(|m| (0..20).map(move |n| donnell(m, n, 0.5))).fold(f64::INFINITY, f64::min);
    println!("  first critical {first:.6} N_c (linear buckling {lb:.6}), Donnell's discrete minimum {min_donnell:.5}, (1, 9): {:.5}", donnell(1, 9, 0.5));
    assert!((min_donnell - 1.0017).abs() < 1e-4);
    assert!((first - 1.0).abs() < 0.02, "first critical load {first} N_c");
    // The located point and the linear buckling estimate of the same mesh agree (measured 1.8e-5).
    assert!((first - lb).abs() < 1e-4 * first, "located {first} vs linear buckling {lb}");
    // A degenerate pair (cos 9θ, sin 9θ) crosses at once.
    assert_eq!(crit[0].multiplicity, Some(2));

    // Mesh convergence: 8x64 lies 1.4e-3 above 8x96 (measured).
    let mut coarse = d.clone();
    coarse["discretization"]["elements"] = json!([8, 64]);
    coarse["stability"]["eigenvalues"] = json!(0);
    let c = run(&coarse, "cyl64");
    assert_eq!(c.status, "completed");
    let first64 = critical_events(&c)[0].parameter / e_c();
    println!("  8x64: first critical {first64:.6} N_c");
    assert!(first64 > first && first64 - first < 5e-3, "8x64 {first64} vs 8x96 {first}");

    // (b) Past the first crossing, the recorded eigenvalues nearest zero show as many negative
    // ones as the LDLᵀ inertia counts, unless all of those recorded are negative.
    let start = crit[0].step;
    for r in s.steps.iter().filter(|r| r.step >= start) {
        let w = r.lowest_eigenvalues.as_ref().unwrap_or_else(|| panic!("step {}: {:?}", r.step, r.eigen_error));
        let negative = w.iter().filter(|x| **x < 0.0).count();
        let inertia = r.negative_eigenvalues.unwrap();
        if negative < w.len() {
            assert_eq!(negative, inertia, "step {} at e/e_c = {}: {w:?}", r.step, r.parameter / e_c());
        } else {
            assert!(inertia >= w.len(), "step {}", r.step);
        }
    }

    // (c) The located points are consistent: counts differ by the multiplicity, chain from the
    // start's count to the last step's, and the steps on either side of each event agree.
    let mut before = s.steps[0].negative_eigenvalues.unwrap();
    for e in &crit {
        let [b, a] = e.negative_eigenvalues.unwrap();
        assert_eq!(b, before, "chain at {e:?}");
        assert_eq!(a.abs_diff(b), e.multiplicity.unwrap(), "{e:?}");
        // The path steps on either side (an adjacent record may be the next located point, which
        // the chain checks).
        let located = |k: &str| k == "bifurcation" || k == "fold";
        // The located state's own count is one side's (two crossings merged into one event
        // would leave a count in between, as 3 inside a [2, 4] event).
        if let Some(n) = s.steps[e.step].negative_eigenvalues {
            assert!(n == b || n == a, "event record's count {n} outside {e:?}");
        }
        let (prev, next) = (&s.steps[e.step - 1], &s.steps[e.step + 1]);
        if !located(&prev.kind) {
            assert_eq!(prev.negative_eigenvalues, Some(b), "step before {e:?}");
        }
        if !located(&next.kind) {
            assert_eq!(next.negative_eigenvalues, Some(a), "step after {e:?}");
        }
        before = a;
    }
    assert_eq!(s.steps.last().unwrap().negative_eigenvalues, Some(before));
}

#[test]
fn pinched_cylinder_over_rigid_diaphragms() {
    let d = doc("pinched_cylinder_diaphragms.json");
    // Small-load response against w_A = 164.24 P/(E t) (Lindberg et al.; MacNeal–Harder), by a
    // linear solve on two meshes of the quarter model.
    println!("pinched cylinder, linear: quarter elements  w_A E t/P  error");
    let mut errors = Vec::new();
    for n in [16, 24] {
        let mut lin = d.clone();
        lin["discretization"]["elements"] = json!([n, 2 * n]);
        lin["solver"] = json!({"linear": true});
        lin["parameter"]["end"] = 1.0.into();
        lin["parameter"]["steps"] = 1.into();
        lin["stability"] = json!({"eigenvalues": 0});
        let s = run(&lin, &format!("pinch-lin{n}"));
        assert_eq!(s.status, "completed");
        let w = s.steps.last().unwrap().values["w_A"] * 30000.0 / 1000.0;
        let err = (w - 164.24) / 164.24;
        println!("{n:>8}x{:<3}  {w:.3}  {err:+.2e}", 2 * n);
        errors.push(err);
    }
    // Measured −1.7e-2 and −3.8e-3 (and −1.0e-3 on 32x64): converging from below at ~h⁴.
    assert!(errors[1] < 0.0 && errors[1].abs() < 8e-3, "{errors:?}");
    assert!(errors[0].abs() > 3.0 * errors[1].abs(), "{errors:?}");

    // The whole nonlinear path to P = 12000 on the coarse quarter mesh 8x16 (about 60 s; the
    // shipped 16x32 takes 270 s): a sawtooth of local snaps under the load, 18 folds and 20
    // bifurcations, each recorded once.
    let mut nl = d.clone();
    nl["discretization"]["elements"] = json!([8, 16]);
    let s = run(&nl, "pinch-nl");
    assert_eq!(s.status, "completed");
    assert_converged_by_residual(&s, 1e-9);
    let last = s.steps.last().unwrap();
    assert_eq!((last.kind.as_str(), last.parameter), ("bound", 12.0), "the path reaches its end");
    let folds: Vec<&EventRecord> = s.events.iter().filter(|e| e.kind == "fold").collect();
    println!(
        "pinched cylinder, nonlinear to P = 12000: {} steps, {} folds, {:.1} s",
        s.steps.len(),
        folds.len(),
        s.timing.total_s
    );
    for e in critical_events(&s) {
        println!(
            "  {} P = {:.2} w_A = {:.4} {:?}",
            e.kind,
            1000.0 * e.parameter,
            e.values["w_A"],
            e.negative_eigenvalues
        );
    }
    // The first snap: a load maximum, then a minimum below it; and many more after it.
    assert!(folds.len() >= 10, "{folds:?}");
    assert!(folds[1].parameter < folds[0].parameter);
    // Every fold appears once: no two on a branch at the same point (1e-6 relative in P and in
    // every output).
    for (i, a) in folds.iter().enumerate() {
        for b in &folds[i + 1..] {
            let same = |x: f64, y: f64| (x - y).abs() <= 1e-6 * x.abs().max(y.abs()).max(1e-300);
            let repeated = a.branch == b.branch
                && same(a.parameter, b.parameter)
                && a.values.iter().all(|(k, x)| same(*x, b.values[k]));
            assert!(!repeated, "fold repeated: {a:?} and {b:?}");
        }
    }
    // Counts chain through the located points.
    let mut before = s.steps[0].negative_eigenvalues.unwrap();
    for e in critical_events(&s) {
        let [b, a] = e.negative_eigenvalues.unwrap();
        assert_eq!(b, before, "{e:?}");
        before = a;
    }
}
