//! Rigid-body and patch tests: states the discretization represents exactly must give the
//! exact energy and residual (to round-off), on flat and curved patches.

use nalgebra::{Rotation3, Vector3};
use stimshell::model::ShellModel;
use stimshell::shell::Order;
use stimshell::study;
use stimshell::study::runner;

fn build(geometry: &str, extra: &str, elements: [usize; 2]) -> ShellModel {
    let text = format!(
        r#"{{"name": "patch", "geometry": {geometry}, "discretization": {{"degree": 3, "elements": [{}, {}]}},
            "material": {{"young": 2.0e5, "poisson": 0.3, "thickness": 0.02}},
            "parameter": {{"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}},
            "outputs": [] {extra} }}"#,
        elements[0], elements[1]
    );
    let loaded = study::parse(&text, "test").unwrap_or_else(|e| panic!("{e}"));
    ShellModel::new(&loaded.study, 1.0, None).unwrap()
}

/// A doubly curved quadratic patch from a control net, with uneven weights.
const NET: &str = r#"{"type": "control_net", "degree": [2, 2], "knots": [[0,0,0,1,1,1],[0,0,0,1,1,1]],
    "points": [[0,0,0],[0.5,-0.1,0.2],[1,0,0.1],[0,0.5,0.3],[0.5,0.5,0.6],[1.1,0.5,0.2],[0,1,0],[0.6,1,0.25],[1,1.1,0.05]],
    "weights": [1,0.8,1,0.9,0.72,0.9,1,0.8,1]}"#;
const OPEN_GEOMETRIES: [&str; 5] = [
    r#"{"type": "rectangle", "lx": 1.0, "ly": 0.7}"#,
    r#"{"type": "cylindrical_panel", "radius": 1.0, "length": 1.5, "angle_deg": 80.0}"#,
    r#"{"type": "annulus", "inner": 0.3, "outer": 1.0, "angle_deg": 75.0}"#,
    r#"{"type": "barrel_lobe", "radius": 1.0, "length": 2.0, "bulge": 0.3, "angle_deg": 60.0}"#,
    NET,
];

/// Full DOFs of a rigid motion x ↦ Q x + c applied to the isoparametric control net.
fn rigid(m: &ShellModel) -> Vec<f64> {
    let net = m.mesh.isoparametric_net().expect("isoparametric field");
    let q = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8)), 1.1);
    let c = Vector3::new(0.4, -1.2, 2.0);
    net.iter()
        .flat_map(|p| {
            let d = q * p + c - p;
            [d[0], d[1], d[2]]
        })
        .collect()
}

/// Residual of a unit-scale deformation, to measure residuals against.
fn residual_scale(m: &ShellModel) -> f64 {
    let n = m.n_equations();
    let u: Vec<f64> = (0..n).map(|i| 1e-2 * ((i * 7919 % 13) as f64 / 13.0 - 0.5)).collect();
    let a = m.assemble(&u, Order::Residual).unwrap();
    a.residual.iter().fold(0.0f64, |x, r| x.max(r.abs()))
}

#[test]
fn rigid_body_motions_give_zero_strain_energy_and_residual_on_open_patches() {
    for g in OPEN_GEOMETRIES {
        let m = build(g, "", [3, 4]);
        let a = m.assemble(&rigid(&m), Order::Residual).unwrap();
        let rmax = a.residual.iter().fold(0.0f64, |x, r| x.max(r.abs()));
        let scale = residual_scale(&m);
        eprintln!("{g:.40}: energy {:.2e}, |R|max/scale {:.2e}", a.energy.strain.total(), rmax / scale);
        assert!(rmax < 1e-10 * scale, "{g}: rigid motion residual {rmax:e} vs scale {scale:e}");
        assert!(a.energy.strain.total() < 1e-18 * scale, "{g}: energy {}", a.energy.strain.total());
    }
}

#[test]
fn uniform_dilation_with_matching_natural_forms_is_stress_free_on_curved_patches() {
    // x = λ X has ε = ½(λ²−1)A and κ = (1−λ)B: constant membrane and bending states that the
    // natural forms ā = λ²A, b̄ = λB (THEORY §2, k̄ = 0) make stress-free.
    let lam = 1.07;
    let stim = format!(r#", "stimulus": {{"type": "isotropic", "stretch": {lam}, "curvature": 0.0}}"#);
    for g in OPEN_GEOMETRIES {
        let m = build(g, &stim, [3, 2]);
        let net = m.mesh.isoparametric_net().unwrap();
        let u: Vec<f64> =
            net.iter().flat_map(|p| [(lam - 1.0) * p[0], (lam - 1.0) * p[1], (lam - 1.0) * p[2]]).collect();
        let a = m.assemble(&u, Order::Residual).unwrap();
        let rmax = a.residual.iter().fold(0.0f64, |x, r| x.max(r.abs()));
        let scale = residual_scale(&m);
        eprintln!("{g:.40}: energy {:.2e}, |R|max/scale {:.2e}", a.energy.strain.total(), rmax / scale);
        assert!(rmax < 1e-10 * scale, "{g}: dilated state residual {rmax:e} vs {scale:e}");
        let a0 = m.assemble(&vec![0.0; u.len()], Order::Residual).unwrap();
        assert!(
            a.energy.strain.total() < 1e-14 * a0.energy.strain.total(),
            "{g}: energy {} vs undeformed {}",
            a.energy.strain.total(),
            a0.energy.strain.total()
        );
    }
}

fn run(text: &str) -> Vec<stimshell::results::StepRecord> {
    let loaded = study::parse(text, "test").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-patch-{}-{}", loaded.study.name, std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    s.steps
}

#[test]
fn membrane_patch_test_uniform_tension_matches_saint_venant_kirchhoff_exactly() {
    // Strip clamped in x at u0 (symmetry plane x = 0), pulled by a dead force N per length at u1;
    // ν = 0, so the exact state is a uniform stretch λ with N = E t λ (λ² − 1)/2 (first
    // Piola–Kirchhoff = F S), which the field represents exactly.
    let (e, t, l, n) = (1.0e3, 0.1, 2.0, 15.0);
    let text = format!(
        r#"{{"name": "tension", "geometry": {{"type": "rectangle", "lx": {l}, "ly": 1.0}},
        "discretization": {{"degree": 2, "elements": [3, 2]}},
        "material": {{"young": {e}, "poisson": 0.0, "thickness": {t}}},
        "points": {{"tip": {{"uv": [1.0, 0.5]}}, "c": {{"uv": [0.0, 0.0]}}}},
        "supports": [{{"type": "symmetry", "at": "u0", "normal": "x"}}, {{"type": "fixed", "at": "c", "components": ["y", "z"]}},
                     {{"type": "fixed", "at": "u0", "components": ["z"]}}],
        "loads": [{{"type": "edge_force", "at": "u1", "force": [{n}, 0.0, 0.0]}}],
        "parameter": {{"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 2}},
        "solver": {{"tolerance": 1e-12}},
        "outputs": [{{"name": "u", "type": "displacement", "at": "tip", "component": "x"}}]}}"#
    );
    let steps = run(&text);
    let u = steps.last().unwrap().values["u"];
    // Newton on f(λ) = E t λ(λ²−1)/2 − N.
    let mut lam = 1.0;
    for _ in 0..50 {
        lam -= (e * t * lam * (lam * lam - 1.0) / 2.0 - n) / (e * t * (3.0 * lam * lam - 1.0) / 2.0);
    }
    let exact = (lam - 1.0) * l;
    eprintln!("tension: u = {u}, exact {exact}");
    assert!((u - exact).abs() < 1e-9 * exact, "u = {u}, exact {exact}");
}

#[test]
fn bending_patch_test_linear_edge_moment_gives_exact_parabola() {
    // Linear analysis of a clamped strip (ν = 0) under an edge moment m per width: w = m x²/(2D),
    // D = E t³/12, a quadratic the degree-2 field represents exactly.
    let (e, t, l, mm) = (1.0e4, 0.05, 1.5, 0.02);
    let text = format!(
        r#"{{"name": "bending", "geometry": {{"type": "rectangle", "lx": {l}, "ly": 0.5}},
        "discretization": {{"degree": 2, "elements": [3, 1]}},
        "material": {{"young": {e}, "poisson": 0.0, "thickness": {t}}},
        "points": {{"tip": {{"uv": [1.0, 0.5]}}, "mid": {{"uv": [0.5, 0.5]}}}},
        "supports": [{{"type": "clamped", "at": "u0"}}],
        "loads": [{{"type": "edge_moment", "at": "u1", "moment": {mm}, "axis": [0.0, -1.0, 0.0]}}],
        "parameter": {{"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}},
        "solver": {{"linear": true}},
        "outputs": [{{"name": "w", "type": "displacement", "at": "tip", "component": "z"}},
                    {{"name": "w_mid", "type": "displacement", "at": "mid", "component": "z"}}]}}"#
    );
    let steps = run(&text);
    let v = &steps.last().unwrap().values;
    let d = e * t * t * t / 12.0;
    for (name, x) in [("w", l), ("w_mid", 0.5 * l)] {
        let exact = mm * x * x / (2.0 * d);
        eprintln!("{name}: {} exact {exact}", v[name]);
        assert!((v[name] - exact).abs() < 1e-9 * exact, "{name} = {}, exact {exact}", v[name]);
    }
}
