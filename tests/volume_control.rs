//! Volume control (`{"type": "volume", "ratio"}` on the model of revolution): the enclosed
//! volume prescribed as the stepped parameter, the pressure its Lagrange multiplier. The
//! bordered Jacobian against central differences, its constrained inertia against the dense
//! eigenvalues of the second variation on the constraint's tangent space, the inflated sphere
//! against its closed-form pressure, and the deflated sphere's first bifurcation against the
//! pressure-controlled one.

#[path = "common/shipped.rs"]
mod shipped;

use nalgebra::{DMatrix, DVector};
use serde_json::{json, Value};
use shipped::shipped;
use std::f64::consts::PI;
use stimshell::geometry::curve::PlaneCurve;
use stimshell::model::axisymmetric::ends::End;
use stimshell::model::axisymmetric::fourier::Family;
use stimshell::model::axisymmetric::problem::{Binding, RevolutionProblem};
use stimshell::model::axisymmetric::{RevolutionModel, VolumeTarget};
use stimshell::path::problem::Problem;
use stimshell::shell::material::SectionModel;
use stimshell::study::{self, runner};

/// A closed unit sphere (E = 1 Pa, ν = 0.3, t = 0.01) of `per_span` cubic elements per 90°,
/// holding `ratio` times its volume, the multiplier's unknown scaled by `scale` (N/m³).
fn held_sphere(per_span: usize, ratio: f64, scale: f64) -> RevolutionProblem {
    let meridian = PlaneCurve::unit_arc(0.0, PI).affine(|q| [q[1], q[0]]);
    let section = SectionModel::stacked(0.3, &[(0.01, 1.0, [0.0; 2])]);
    let mut m = RevolutionModel::new(&meridian, 3, per_span, &section, [End::Pole, End::Pole]).unwrap();
    m.volume = Some(VolumeTarget { volume: ratio * 4.0 * PI / 3.0, z0: 0.0, scale });
    RevolutionProblem::new(m, Binding::Data(Box::new(|_, _| Ok(()))), 4, 1.0).unwrap()
}

/// A state of the bordered problem: a smooth non-uniform axisymmetric field (size 0.02) and the
/// multiplier's unknown `mu`.
fn state(pr: &RevolutionProblem, mu: f64) -> Vec<f64> {
    let d = pr.model.discrete(Family::Axisymmetric).unwrap();
    let field: Vec<f64> =
        pr.model.curve.pts.iter().flat_map(|p| [0.02 * p[0] * p[1], 0.01 * (3.0 * p[1]).sin()]).collect();
    let mut u: Vec<f64> = (0..d.n_equations)
        .map(|k| {
            let mut e = vec![0.0; d.n_equations];
            e[k] = 1.0;
            field[d.expand(&e).iter().position(|x| *x == 1.0).expect("a free coefficient")]
        })
        .collect();
    u.push(mu);
    u
}

/// The bordered tangent's product against the central difference of the residual (the
/// multiplier's column and the constraint's row included), at a deformed state with a
/// multiplier: the symmetric pressure stiffness and the multiplier's column `−∮δx·a₃ dA` are
/// the residual's derivative after exact integration only (the difference is a divergence on
/// the closed surface), so the mismatch is a quadrature error: measured 4.1e-5, 1.9e-7, 7.1e-9
/// at 2, 4, 8 elements per span (rate 6.2 over the two halvings), bound 10× at 8. A solve
/// inverts the product to round-off (measured 3e-14; bound 1e-12).
#[test]
fn the_bordered_tangent_is_the_residuals_derivative_and_its_solve_inverts_it() {
    let mut rows = Vec::new();
    for per in [2, 4, 8] {
        rows.push(tangent_errors(per));
    }
    eprintln!("bordered tangent (FD, solve) at 2, 4, 8 per span: {rows:?}");
    assert!(rows[2].0 < 7e-8, "{rows:?}");
    assert!((rows[0].0 / rows[2].0).log2() / 2.0 > 5.0, "rate {rows:?}");
    assert!(rows.iter().all(|r| r.1 < 1e-12), "{rows:?}");
}

/// The largest FD mismatch of the bordered tangent's columns and of a solve's inverse.
fn tangent_errors(per: usize) -> (f64, f64) {
    let mut pr = held_sphere(per, 0.9, 0.01);
    let u = state(&pr, -0.003);
    let n = pr.dim();
    let f = pr.factorize(&u, 0.0).unwrap();
    let (mut worst, mut inverse) = (0.0f64, 0.0f64);
    for k in [0, 3, n / 2, n - 2, n - 1] {
        let mut x = vec![0.0; n];
        x[k] = 1.0;
        let mut kx = vec![0.0; n];
        assert!(pr.apply_tangent(&x, &mut kx));
        let h = 1e-6;
        let shifted = |s: f64| u.iter().zip(&x).map(|(a, b)| a + s * b).collect::<Vec<f64>>();
        let (rp, rm) = (pr.residual(&shifted(h), 0.0).unwrap(), pr.residual(&shifted(-h), 0.0).unwrap());
        let scale = kx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = (0..n).map(|i| ((rp[i] - rm[i]) / (2.0 * h) - kx[i]).abs()).fold(0.0, f64::max) / scale;
        worst = worst.max(err);
        pr.factorize(&u, 0.0).unwrap();
        let mut y = kx.clone();
        pr.solve(&f, &mut y);
        inverse = inverse.max(y.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
    }
    (worst, inverse)
}

/// A clamped shallow cap (R = 1, 10°, t = 0.004: λ = 5.0, an axisymmetric snap under
/// pressure) of `elements` meridian elements, under `loads` with `parameter`, outputs p, V.
fn cap(loads: Value, parameter: Value, elements: usize) -> study::LoadedStudy {
    let mut d = shipped("sphere_external_pressure.json");
    let z0 = 10f64.to_radians().cos();
    d["geometry"] = json!({"type": "spherical_cap", "radius": 1.0, "polar_angle_deg": 10.0});
    d["material"]["thickness"] = json!(0.004);
    d["supports"] = json!([{"type": "clamped", "at": "u1"}]);
    d["discretization"]["elements"] = json!([elements, 16]);
    d["loads"] = loads;
    d["parameter"] = parameter;
    d["stability"] = json!({"eigenvalues": 0});
    d["outputs"] = json!([{"name": "p", "type": "pressure"}, {"name": "V", "type": "volume", "origin": [0, 0, z0]}]);
    study::parse(&d.to_string(), "cap").unwrap_or_else(|e| panic!("{e}"))
}

/// The volume-controlled cap from its study at V/V₀ = `ratio` (the cones' apex on the base
/// plane).
fn held_cap(ratio: f64) -> study::LoadedStudy {
    let z0 = 10f64.to_radians().cos();
    let loads = json!([{"type": "volume", "ratio": 1.0, "origin": [0, 0, z0]}]);
    cap(loads, json!({"name": "V/V0", "path": "/loads/0/ratio", "start": ratio, "end": 0.3, "steps": 10}), 32)
}

/// The reported inertia is that of the second variation on the constraint's tangent space
/// `cᵀδq = 0`: against the dense eigenvalues of `ZᵀAZ` (Z an orthonormal basis of c's
/// complement) built from the tangent's products, on the cap's volume-controlled path from
/// V₀ past its pressure maximum (the pressure-controlled fold, V/V₀ ≈ 0.858), where A alone
/// has the snapping mode's negative eigenvalue and the constrained operator none. Counts exact.
#[test]
fn the_constrained_inertia_counts_the_second_variation_on_the_constraint() {
    let (mut pr, _) = runner::revolution::translate(&held_cap(1.0)).unwrap();
    let n = pr.dim();
    let mut u = vec![0.0; n];
    let mut counts = Vec::new();
    for k in 1..=10 {
        let ratio = 1.0 - 0.02 * k as f64;
        u = newton(&mut pr, u, ratio);
        let f = pr.factorize(&u, ratio).unwrap();
        let column = |k: usize| {
            let mut x = vec![0.0; n];
            x[k] = 1.0;
            let mut y = vec![0.0; n];
            assert!(pr.apply_tangent(&x, &mut y));
            y
        };
        let full = DMatrix::from_columns(&(0..n).map(|k| DVector::from_vec(column(k))).collect::<Vec<_>>());
        let a = full.view((0, 0), (n - 1, n - 1)).into_owned();
        let c = -full.view((0, n - 1), (n - 1, 1)).into_owned();
        // The complement of c: the last n − 2 columns of a full QR's Q.
        let mut basis = DMatrix::<f64>::identity(n - 1, n - 1);
        basis.set_column(0, &(c.column(0) / c.norm()));
        let z = basis.qr().q().columns(1, n - 2).into_owned();
        let negative = (z.transpose() * &a * &z).symmetric_eigen().eigenvalues.iter().filter(|v| **v < 0.0).count();
        let unconstrained = a.symmetric_eigen().eigenvalues.iter().filter(|v| **v < 0.0).count();
        counts.push((ratio, negative, unconstrained));
        assert_eq!(f.inertia.negative, negative, "V/V₀ = {ratio}: reported {} vs dense {negative}", f.inertia.negative);
        assert_eq!(f.inertia.positive, n - 2 - negative, "V/V₀ = {ratio}");
    }
    eprintln!("(V/V₀, constrained, unconstrained): {counts:?}");
    assert!(counts.iter().all(|c| c.1 == 0), "stable under volume control: {counts:?}");
    assert!(counts.iter().any(|c| c.2 == 1), "past the pressure maximum A has the snapping mode: {counts:?}");
}

/// Newton on the problem at parameter `p` from `u`.
fn newton(pr: &mut RevolutionProblem, mut u: Vec<f64>, p: f64) -> Vec<f64> {
    for _ in 0..30 {
        let r = pr.residual(&u, p).unwrap();
        if r.iter().map(|x| x * x).sum::<f64>().sqrt() < 1e-16 {
            return u;
        }
        let f = pr.factorize(&u, p).unwrap();
        let mut du = r;
        pr.solve(&f, &mut du);
        u.iter_mut().zip(&du).for_each(|(x, d)| *x -= d);
    }
    u
}

/// The cap under pressure control snaps at a fold and bifurcates twice (n = 1) on its way
/// through; under volume control the same states are regular and the path passes the
/// pressure maximum stably, meeting the two bifurcations at the same pressures and volumes:
/// measured 4.0e-8 and 1.0e-9 relative in p (located to the drivers' tolerance in each run);
/// bound 4e-7.
#[test]
fn a_held_cap_meets_the_pressure_controlled_bifurcations() {
    let run = |loaded: &study::LoadedStudy, tag: &str| -> Value {
        let dir = std::env::temp_dir().join(format!("stimshell-held-cap-{tag}-{}", std::process::id()));
        runner::run(loaded, &dir, &mut |_| {}).unwrap();
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap()
    };
    let pressure = cap(
        json!([{"type": "pressure", "value": -1.0}]),
        json!({"name": "p", "path": "load_factor", "start": 0.0, "end": 1.3e-5, "steps": 10}),
        32,
    );
    let controlled = run(&pressure, "p");
    let held = run(&held_cap(1.0), "v");
    let bifurcations = |r: &Value| -> Vec<(f64, f64)> {
        let events = r["events"].as_array().unwrap().iter().filter(|e| e["kind"] == "bifurcation");
        events.map(|e| (e["values"]["p"].as_f64().unwrap(), e["values"]["V"].as_f64().unwrap())).collect()
    };
    let (a, b) = (bifurcations(&controlled), bifurcations(&held));
    assert!(a.len() >= 2 && b.len() >= 2, "{a:?} {b:?}");
    for ((pa, va), (pb, vb)) in a.iter().zip(&b).take(2) {
        assert!((pb / pa - 1.0).abs() < 4e-7 && (vb / va - 1.0).abs() < 4e-7, "p {pa:e} vs {pb:e}, V {va:e} vs {vb:e}");
    }
    let folds = held["events"].as_array().unwrap().iter().filter(|e| e["kind"] == "fold").count();
    assert_eq!(folds, 0, "no fold under volume control");
}

/// The sphere study on `elements` under `loads`, stepping `parameter`, outputs p and V.
fn sphere(loads: Value, parameter: Value, elements: [usize; 2]) -> (runner::RunSummary, Value) {
    let mut d = shipped("sphere_external_pressure.json");
    d["discretization"]["elements"] = json!(elements);
    d["loads"] = loads;
    d["parameter"] = parameter;
    d["stability"] = json!({"eigenvalues": 0});
    d["outputs"] = json!([{"name": "p", "type": "pressure"}, {"name": "V", "type": "volume"}]);
    let loaded = study::parse(&d.to_string(), "held").unwrap_or_else(|e| panic!("{e}"));
    let tag = format!("{}-{}", d["parameter"]["end"], elements[0]);
    let dir = std::env::temp_dir().join(format!("stimshell-held-{tag}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let result = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    (s, result)
}

/// The sphere under volume control from V/V₀ = 1 to `end` in `steps`.
fn sphere_held(end: f64, steps: usize, elements: [usize; 2]) -> (runner::RunSummary, Value) {
    let parameter = json!({"name": "V/V0", "path": "/loads/0/ratio", "start": 1.0, "end": end, "steps": steps});
    sphere(json!([{"type": "volume", "ratio": 1.0}]), parameter, elements)
}

/// The inflated sphere: the isoparametric field u = (λ − 1)X is in the discrete space, so the
/// pressure at V = λ³V₀ is the exact Koiter value
/// `p = Et/(1−ν) [(λ² − 1)λ − t²(1 − λ)/6] / λ²` (R = 1; membrane plus the bending of the
/// curvature change) up to the Newton tolerance: measured 9.2e-10, 9e-16 and 1.2e-13 relative at
/// V/V₀ = 1.05, 1.15, 1.3 (λ to 1.091); bound 1e-8. The volume is held to 4.7e-12 (bound 1e-10).
#[test]
fn an_inflated_sphere_follows_its_closed_form_pressure() {
    let (s, _) = sphere_held(1.3, 6, [32, 16]);
    let (young, t, nu) = (1.0, 0.01, 0.3);
    assert!(s.steps.len() >= 3, "{} steps", s.steps.len());
    for st in &s.steps[1..] {
        let ratio = st.parameter;
        let lambda = ratio.cbrt();
        let exact = young * t / (1.0 - nu) * ((lambda * lambda - 1.0) * lambda - t * t * (1.0 - lambda) / 6.0)
            / (lambda * lambda);
        let (p, v) = (st.values["p"], st.values["V"]);
        assert!((p / exact - 1.0).abs() < 1e-8, "V/V₀ = {ratio}: p = {p:e}, exact {exact:e}");
        assert!((v / (ratio * 4.0 * PI / 3.0) - 1.0).abs() < 1e-10, "V/V₀ = {ratio}: V = {v}");
        assert_eq!(st.negative_eigenvalues, Some(0));
    }
}

/// Deflating the sphere: the prebuckling states are those of pressure control, so its
/// bifurcations (families n = 4, 3, 2, 1, 0 of the critical harmonic degree, 96 meridian
/// elements, waves to n = 4) come at the pressures of the pressure-controlled run's: measured
/// at most 5.3e-9 relative apart (each located to its run's tolerance); bound 5e-8. No count
/// before the first (the multiplier's extra negative eigenvalue of the bordered matrix is
/// taken out).
#[test]
fn a_deflated_sphere_bifurcates_where_the_pressure_controlled_one_does() {
    let (s, held) = sphere_held(0.98741, 4, [96, 4]);
    let parameter = json!({"name": "p", "path": "load_factor", "start": 0.0, "end": 1.20425e-4, "steps": 10});
    let (_, controlled) = sphere(json!([{"type": "pressure", "value": -1.0}]), parameter, [96, 4]);
    let events = |r: &Value| -> Vec<(String, f64)> {
        let list = r["events"].as_array().unwrap().iter().take(5);
        list.map(|e| (e["family"].as_str().unwrap().to_string(), e["values"]["p"].as_f64().unwrap())).collect()
    };
    let (a, b) = (events(&held), events(&controlled));
    assert_eq!(a.len(), 5, "{a:?}");
    for ((fa, pa), (fb, pb)) in a.iter().zip(&b) {
        assert_eq!(fa, fb);
        assert!((pa / pb - 1.0).abs() < 5e-8, "{fa}: {pa:e} vs {pb:e}");
    }
    let first = held["events"][0]["parameter"].as_f64().unwrap();
    assert!(s.steps.iter().filter(|st| st.parameter > first).all(|st| st.negative_eigenvalues == Some(0)));
}

/// Volume control is refused where it cannot be exact: on the patch model, beside a pressure
/// load, with an end that moves, with a linear-buckling estimate (about the unconstrained
/// tangent).
#[test]
fn volume_control_is_refused_where_it_is_not_exact() {
    let mut d = shipped("sphere_external_pressure.json");
    d["loads"] = json!([{"type": "volume", "ratio": 0.9}, {"type": "pressure", "value": 1.0}]);
    let e = study::parse(&d.to_string(), "t").expect_err("pressure beside volume");
    assert!(e.errors.iter().any(|e| e.path == "/loads/0/type" && e.message.contains("multiplier")), "{e}");
    d["loads"] = json!([{"type": "volume", "ratio": f64::NAN}]);
    let e = study::parse(&d.to_string().replace("null", "\"x\""), "t").expect_err("not a number");
    assert!(e.errors.iter().any(|e| e.path.starts_with("/loads/0")), "{e}");
    d["loads"] = json!([{"type": "volume", "ratio": 0.9}]);
    d["model"] = json!("patch");
    d["discretization"]["elements"] = json!([8, 16]);
    let loaded = study::parse(&d.to_string(), "t").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-held-patch-{}", std::process::id()));
    let err = runner::run(&loaded, &dir, &mut |_| {}).expect_err("the patch model refuses it");
    assert!(err.to_string().contains("model of revolution"), "{err}");
    let mut cap = shipped("sphere_external_pressure.json");
    cap["geometry"]["polar_angle_deg"] = json!(90.0);
    cap["loads"] = json!([{"type": "volume", "ratio": 0.9}]);
    cap["supports"] = json!([{"type": "free", "at": "u1"}]);
    cap["stability"] = json!({"eigenvalues": 0});
    let loaded = study::parse(&cap.to_string(), "t").unwrap();
    let err = runner::run(&loaded, &dir, &mut |_| {}).expect_err("a free end moves");
    assert!(err.to_string().contains("ends that do not move"), "{err}");
    let mut d = shipped("sphere_external_pressure.json");
    d["loads"] = json!([{"type": "volume", "ratio": 0.9}]);
    let loaded = study::parse(&d.to_string(), "t").unwrap();
    let err = runner::run(&loaded, &dir, &mut |_| {}).expect_err("linear buckling about the unconstrained tangent");
    assert!(err.to_string().contains("/stability/linear_buckling"), "{err}");
}

/// The recorder's spectrum at a state the path has just factorized comes from that
/// factorization (no second assembly); it must be the one from a fresh assembly: the held
/// sphere under volume control (the bordered inverse) and the same sphere under pressure
/// alone, each at a deformed state, once right after factorizing it and once after
/// factorizing another state: the same inertia and nearest eigenvalues to the bit (the same
/// operations on the same matrix, in the path's solver or the spectrum's own).
#[test]
fn the_spectrum_from_the_held_factorization_is_a_fresh_ones() {
    for volume in [true, false] {
        let mut pr = held_sphere(4, 0.95, 1.0);
        if !volume {
            pr.model.volume = None;
        }
        let mut u = state(&pr, 0.003);
        if !volume {
            u.pop();
        }
        pr.factorize(&u, 0.0).unwrap();
        let held = pr.spectrum(&u, 0.0).unwrap();
        let other: Vec<f64> = u.iter().map(|x| 0.5 * x).collect();
        pr.factorize(&other, 0.0).unwrap();
        let fresh = pr.spectrum(&u, 0.0).unwrap();
        assert_eq!(held.len(), fresh.len());
        for ((fh, nh, wh), (ff, nf, wf)) in held.iter().zip(&fresh) {
            assert_eq!((fh, nh), (ff, nf), "volume control {volume}");
            assert_eq!(wh.to_bits(), wf.to_bits(), "volume control {volume}: {wh} against {wf}");
        }
        assert!(held[0].1.is_some(), "the axisymmetric family is counted");
    }
}
