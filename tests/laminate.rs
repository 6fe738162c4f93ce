//! Laminated sections (THEORY §8) against classical lamination theory: the closed-form A, B, D
//! of cross-ply and angle-ply lay-ups (the textbook transformed moduli Q̄), the stress of a
//! physical strain on a skew parametrization, a bilayer's natural curvature against Timoshenko,
//! a free bilayer of plies rolled into its stress-free arc, and simply supported cross-ply
//! plates against the Navier series.

use nalgebra::{Matrix2, Matrix3, Vector3};
use std::f64::consts::PI;
use stimshell::shell::laminate::{Laminate, Ply};
use stimshell::shell::stimulus::Direction;
use stimshell::shell::{Forms, SurfaceFrame, V3};
use stimshell::study::expr::PointVars;
use stimshell::study::{self, runner};

/// Position variables of a point (the laminates here read none).
fn here() -> PointVars {
    PointVars::new([0.0; 3], [0.0; 2])
}

fn flat_frame(a1: V3, a2: V3) -> Forms {
    Forms::new(SurfaceFrame { a: [a1, a2], da: [V3::zeros(); 3] }).unwrap()
}

/// A ply of the classic graphite/epoxy-like ratios E₁/E₂ = 25, G₁₂/E₂ = 0.5, ν₁₂ = 0.25.
fn ply(thickness: f64, angle_deg: f64) -> Ply {
    Ply {
        thickness,
        young: [25.0, 1.0],
        shear: 0.5,
        poisson: 0.25,
        angle: angle_deg.to_radians(),
        expansion: [0.0, 0.0],
        curvature: [0.0, 0.0],
    }
}

/// Transformed reduced stiffness Q̄ of a ply at angle θ in its laminate axes (Jones, Mechanics
/// of Composite Materials, eq. 2.85), Voigt `[11, 22, 12]` with engineering shear.
fn q_bar(p: &Ply) -> Matrix3<f64> {
    let [e1, e2] = p.young;
    let nu21 = p.poisson * e2 / e1;
    let d = 1.0 - p.poisson * nu21;
    let (q11, q22, q12, q66) = (e1 / d, e2 / d, p.poisson * e2 / d, p.shear);
    let (s, c) = p.angle.sin_cos();
    let (c2, s2) = (c * c, s * s);
    let b11 = q11 * c2 * c2 + 2.0 * (q12 + 2.0 * q66) * s2 * c2 + q22 * s2 * s2;
    let b12 = (q11 + q22 - 4.0 * q66) * s2 * c2 + q12 * (s2 * s2 + c2 * c2);
    let b22 = q11 * s2 * s2 + 2.0 * (q12 + 2.0 * q66) * s2 * c2 + q22 * c2 * c2;
    let b16 = (q11 - q12 - 2.0 * q66) * s * c2 * c + (q12 - q22 + 2.0 * q66) * s2 * s * c;
    let b26 = (q11 - q12 - 2.0 * q66) * s2 * s * c + (q12 - q22 + 2.0 * q66) * s * c2 * c;
    let b66 = (q11 + q22 - 2.0 * q12 - 2.0 * q66) * s2 * c2 + q66 * (s2 * s2 + c2 * c2);
    Matrix3::new(b11, b12, b16, b12, b22, b26, b16, b26, b66)
}

/// Closed-form A, B, D about the mid-plane from the plies' Q̄ and heights.
fn abd(plies: &[Ply]) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let t: f64 = plies.iter().map(|p| p.thickness).sum();
    let (mut a, mut b, mut d, mut z) = (Matrix3::zeros(), Matrix3::zeros(), Matrix3::zeros(), -0.5 * t);
    for p in plies {
        let (z0, z1) = (z, z + p.thickness);
        let q = q_bar(p);
        a += q * (z1 - z0);
        b += q * ((z1 * z1 - z0 * z0) / 2.0);
        d += q * ((z1.powi(3) - z0.powi(3)) / 3.0);
        z = z1;
    }
    (a, b, d)
}

fn rel(a: &Matrix3<f64>, b: &Matrix3<f64>, scale: f64) -> f64 {
    (a - b).abs().max() / scale
}

/// On an orthonormal frame (A₁ = e_x along the material direction) the section equals the
/// closed-form A, B, D for [0/90] (B₁₁ = −B₂₂ ≠ 0), [0/90/0] (B = 0), [+30/−30] (B₁₆ ≠ 0) and
/// [+30/−30/−30/+30] (B = 0, D₁₆ ≠ 0), to round-off (measured ≤ 4e-16 relative; bound 1e-14).
#[test]
fn abd_of_cross_and_angle_plies_match_classical_lamination_theory() {
    let forms = flat_frame(V3::x(), V3::y());
    let lay_ups: [&[(f64, f64)]; 4] = [
        &[(0.5, 0.0), (0.5, 90.0)],
        &[(0.25, 0.0), (0.5, 90.0), (0.25, 0.0)],
        &[(0.5, 30.0), (0.5, -30.0)],
        &[(0.25, 30.0), (0.25, -30.0), (0.25, -30.0), (0.25, 30.0)],
    ];
    for lay in lay_ups {
        let plies: Vec<Ply> = lay.iter().map(|&(t, a)| ply(t, a)).collect();
        let lam = Laminate { plies: plies.clone(), direction: Direction::Parameter(0) };
        let s = lam.section(&forms, &here()).unwrap();
        let (a, b, d) = abd(&plies);
        let scale = a.abs().max();
        assert!(rel(&s.membrane, &a, scale) < 1e-14, "{lay:?}: A {} vs {a}", s.membrane);
        assert!(rel(&s.coupling(), &b, scale) < 1e-14, "{lay:?}: B {} vs {b}", s.coupling());
        assert!(rel(&s.bending, &d, scale) < 1e-14, "{lay:?}: D {} vs {d}", s.bending);
    }
    // The lay-ups' signatures, so that a transposed angle or a flipped stack would show.
    let s = Laminate { plies: vec![ply(0.5, 0.0), ply(0.5, 90.0)], direction: Direction::Parameter(0) }
        .section(&forms, &here())
        .unwrap();
    let b11 = (q_bar(&ply(1.0, 90.0))[(0, 0)] - q_bar(&ply(1.0, 0.0))[(0, 0)]) / 8.0;
    assert!((s.coupling()[(0, 0)] - b11).abs() < 1e-14 * b11.abs() && b11 < 0.0);
    assert!((s.coupling()[(1, 1)] + b11).abs() < 1e-14 * b11.abs());
}

/// On a skew, stretched parametrization (A₁ = 2 e_x, A₂ = 0.5 e_x + 1.5 e_y) and a material
/// direction given as a vector, the stress of a physical strain E (Cartesian) is Q̄ E in the
/// laminate axes: `n^αβ A_α ⊗ A_β = A E`, tensorially, for every ply angle.
#[test]
fn section_on_a_skew_parametrization_gives_the_physical_stress() {
    let (a1, a2) = (V3::new(2.0, 0.0, 0.0), V3::new(0.5, 1.5, 0.0));
    let forms = flat_frame(a1, a2);
    let dir = V3::new(1.0, 1.0, 0.0).normalize();
    let plies = vec![ply(0.3, 15.0), ply(0.2, -60.0), ply(0.5, 90.0)];
    let lam = Laminate { plies: plies.clone(), direction: Direction::Vector(dir) };
    let s = lam.section(&forms, &here()).unwrap();
    // Closed form in the orthonormal laminate axes (dir, e_z × dir).
    let (a, _, _) = abd(&plies);
    let e2 = V3::z().cross(&dir);
    let phys = Matrix2::new(0.013, -0.004, -0.004, 0.007); // in (dir, e2) axes
    let t = |v: &V3| Vector3::new(v.dot(&dir), v.dot(&e2), 0.0);
    let (t1, t2) = (t(&a1), t(&a2));
    let cov = |x: &Vector3<f64>, y: &Vector3<f64>| {
        x[0] * (phys[(0, 0)] * y[0] + phys[(0, 1)] * y[1]) + x[1] * (phys[(1, 0)] * y[0] + phys[(1, 1)] * y[1])
    };
    let eps = Vector3::new(cov(&t1, &t1), cov(&t2, &t2), 2.0 * cov(&t1, &t2));
    let n = s.membrane * eps;
    // Cartesian (laminate-axes) stress from n^αβ A_α ⊗ A_β.
    let sig = |i: usize, j: usize| n[0] * t1[i] * t1[j] + n[1] * t2[i] * t2[j] + n[2] * (t1[i] * t2[j] + t2[i] * t1[j]);
    let want = a * Vector3::new(phys[(0, 0)], phys[(1, 1)], 2.0 * phys[(0, 1)]);
    let got = Vector3::new(sig(0, 0), sig(1, 1), sig(0, 1));
    assert!((got - want).abs().max() < 1e-14 * want.abs().max(), "stress {got} vs {want}");
}

/// Isotropic plies of common ν (a bilayer as a laminate about its mid-plane, B ≠ 0) have the
/// natural curvature of Timoshenko's formula (THEORY §3) and the mid-plane natural strain
/// `ē − z_n κ̄` (ē the modulus-weighted expansion at the neutral plane z_n), to round-off.
#[test]
fn bilayer_of_plies_has_timoshenkos_curvature() {
    let forms = flat_frame(V3::x(), V3::y());
    for (m, n, x1, x2) in [(1.0, 1.0, 0.0, 0.02), (0.4, 3.0, 0.01, -0.02), (2.5, 0.2, -0.005, 0.03)] {
        let (t2, e2, nu) = (0.01, 1.0, 0.3);
        let (t1, e1) = (m * t2, n * e2);
        let iso = |t, e, x| Ply {
            thickness: t,
            young: [e, e],
            shear: e / (2.0 * (1.0 + nu)),
            poisson: nu,
            angle: 0.0,
            expansion: [x, x],
            curvature: [0.0, 0.0],
        };
        let lam = Laminate { plies: vec![iso(t1, e1, x1), iso(t2, e2, x2)], direction: Direction::Parameter(0) };
        let nat = lam.natural(&forms, &here(), 1.0).unwrap();
        let t = t1 + t2;
        let de = x2 - x1;
        let k =
            -6.0 * de * (1.0 + m).powi(2) / (t * (3.0 * (1.0 + m).powi(2) + (1.0 + m * n) * (m * m + 1.0 / (m * n))));
        // κ̄ = B − b̄ = −k̄ on a flat reference, equal in both directions (isotropic expansion).
        for kap in [nat.bending[0], nat.bending[1]] {
            assert!((kap + k).abs() < 1e-12 * k.abs(), "m {m} n {n}: κ̄ {kap} vs {}", -k);
        }
        let mean = (e1 * t1 * x1 + e2 * t2 * x2) / (e1 * t1 + e2 * t2);
        let zn = (e1 * t1 * (t1 / 2.0) + e2 * t2 * (t1 + t2 / 2.0)) / (e1 * t1 + e2 * t2) - t / 2.0;
        let mid = mean - zn * (-k);
        assert!((nat.strain[0] - mid).abs() < 1e-12 * mean.abs().max(1e-3), "ε̄ {} vs {mid}", nat.strain[0]);
        assert!(nat.bending[2].abs() < 1e-12 * k.abs() && nat.strain[2].abs() < 1e-15);
    }
}

/// n identical plies, each with its own natural curvature k along the fibre (an orthotropic ply
/// at 30°): the best linear fit of the saw-tooth eigenstrain −(z − z_k)k is the curvature k/n²
/// (1 for one ply, ¼ for two), along the same fibre frame, with no mid-plane strain — against
/// the closed form, to round-off (measured ≤ 2e-15 relative; asserted at 1e-13).
#[test]
fn plies_natural_curvatures_add_as_a_saw_tooth() {
    let forms = flat_frame(V3::x(), V3::y());
    let k = 2.0;
    for n in 1..=4 {
        let one = Ply { curvature: [k, 0.0], ..ply(0.01, 30.0) };
        let lam = Laminate { plies: vec![one; n], direction: Direction::Parameter(0) };
        let nat = lam.natural(&forms, &here(), 1.0).unwrap();
        let want = k / (n * n) as f64;
        // κ̄ = −k̄ d⊗d with d at 30°: [c², s², 2cs] in strain Voigt form.
        let (s, c) = 30f64.to_radians().sin_cos();
        let expect = Vector3::new(c * c, s * s, 2.0 * c * s) * (-want);
        assert!((nat.bending - expect).abs().max() < 1e-13 * want, "n = {n}: κ̄ {} vs {expect}", nat.bending);
        assert!(nat.strain.abs().max() < 1e-13 * want * 0.01, "n = {n}: ε̄ {}", nat.strain);
    }
}

fn run_inline(name: &str, json: &str) -> runner::RunSummary {
    let loaded = study::parse(json, name).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-{name}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    s
}

/// A free strip of two isotropic plies (E ratio 3, ν = 0, so the directions decouple) whose top
/// ply expands along the strip rolls into the stress-free arc of its laminate natural forms,
/// `ā₁₁ = 1 + 2ε̄`, `b̄₁₁ = −κ̄` with (ε̄, κ̄) from Timoshenko and the neutral plane: mean
/// curvature `H = −κ̄/(2(1+2ε̄))` and the tip deflection of that arc. The error is the cubic
/// splines' approximation of a circle: with 16 elements H is off by 4.4e-7 (relative), the tip by
/// 5.6e-8 m and the energy is 2.2e-9 J (of a bending-energy scale 1e-2 J); 32 elements give
/// 2.5e-8, 4.1e-9, 1.2e-10 (order 4). Asserted at about 10× the 16-element errors.
#[test]
fn free_bilayer_of_plies_rolls_into_its_stress_free_arc() {
    let s = run_inline(
        "plies_strip",
        r#"{
      "name": "plies_strip",
      "geometry": {"type": "rectangle", "lx": 1.0, "ly": 0.1},
      "discretization": {"degree": 3, "elements": [16, 1]},
      "material": {"plies": [
        {"thickness": 0.004, "young_1": 3.0e6, "young_2": 3.0e6, "shear_12": 1.5e6, "poisson_12": 0.0},
        {"thickness": 0.006, "young_1": 1.0e6, "young_2": 1.0e6, "shear_12": 0.5e6, "poisson_12": 0.0,
         "expansion": [0.01, 0.0]}
      ]},
      "stimulus": {"type": "layers", "amount": 0.0},
      "points": {"tip": {"uv": [1.0, 0.5]}},
      "supports": [{"type": "clamped", "at": "u0"}],
      "parameter": {"name": "swelling", "path": "/stimulus/amount", "start": 0.0, "end": 1.0, "steps": 4},
      "outputs": [
        {"name": "mean_curvature", "type": "mean_curvature"},
        {"name": "strain_energy", "type": "strain_energy"},
        {"name": "w_tip", "type": "displacement", "at": "tip", "component": "z"}
      ]
    }"#,
    );
    let last = s.steps.last().unwrap();
    let (t1, t2, e1, e2, x2): (f64, f64, f64, f64, f64) = (0.004, 0.006, 3.0, 1.0, 0.01);
    let (m, n, t) = (t1 / t2, e1 / e2, t1 + t2);
    let k = -6.0 * x2 * (1.0 + m).powi(2) / (t * (3.0 * (1.0 + m).powi(2) + (1.0 + m * n) * (m * m + 1.0 / (m * n))));
    let mean = e2 * t2 * x2 / (e1 * t1 + e2 * t2);
    let zn = (e1 * t1 * (t1 / 2.0) + e2 * t2 * (t1 + t2 / 2.0)) / (e1 * t1 + e2 * t2) - t / 2.0;
    let (kap, eps) = (-k, mean + zn * k);
    let h = -kap / (2.0 * (1.0 + 2.0 * eps));
    let (curv, len) = (2.0 * h, (1.0 + 2.0 * eps).sqrt());
    let w = (1.0 - (curv * len).cos()) / curv;
    let got_h = last.values["mean_curvature"];
    assert!((got_h - h).abs() < 4e-6 * h.abs(), "H = {got_h} vs {h}");
    assert!((last.values["w_tip"] - w).abs() < 5e-7, "w_tip = {} vs {w}", last.values["w_tip"]);
    assert!(last.values["strain_energy"] < 2e-8, "energy {}", last.values["strain_energy"]);
}

/// Navier series for the centre deflection of a square plate (side a) of cross-ply plies under
/// a uniform load q, simply supported with the tangential displacement held and the normal one
/// free on every edge ("SS-1": w = 0, u_t = 0, N_n = 0, M_n = 0). With u = U cos αx sin βy,
/// v = V sin αx cos βy, w = W sin αx sin βy (α = mπ/a, β = nπ/a) the CLT equilibrium
/// equations give for each odd (m, n)
///
/// ```text
/// [A₁₁α² + A₆₆β²   (A₁₂+A₆₆)αβ     −B₁₁α³] [U]   [0      ]
/// [(A₁₂+A₆₆)αβ     A₆₆α² + A₂₂β²   −B₂₂β³] [V] = [0      ]
/// [−B₁₁α³          −B₂₂β³          D̂    ] [W]   [16q/π²mn]
/// ```
///
/// with `D̂ = D₁₁α⁴ + 2(D₁₂+2D₆₆)α²β² + D₂₂β⁴` (exact for cross-plies: no 16/26 terms).
fn navier_centre(plies: &[Ply], a: f64, q: f64) -> f64 {
    let (aa, bb, dd) = abd(plies);
    let mut w = 0.0;
    for m in (1..200).step_by(2) {
        for n in (1..200).step_by(2) {
            let (al, be) = (m as f64 * PI / a, n as f64 * PI / a);
            let k = Matrix3::new(
                aa[(0, 0)] * al * al + aa[(2, 2)] * be * be,
                (aa[(0, 1)] + aa[(2, 2)]) * al * be,
                -bb[(0, 0)] * al.powi(3),
                (aa[(0, 1)] + aa[(2, 2)]) * al * be,
                aa[(2, 2)] * al * al + aa[(1, 1)] * be * be,
                -bb[(1, 1)] * be.powi(3),
                -bb[(0, 0)] * al.powi(3),
                -bb[(1, 1)] * be.powi(3),
                dd[(0, 0)] * al.powi(4)
                    + 2.0 * (dd[(0, 1)] + 2.0 * dd[(2, 2)]) * al * al * be * be
                    + dd[(1, 1)] * be.powi(4),
            );
            let qmn = 16.0 * q / (PI * PI * m as f64 * n as f64);
            let x = k.lu().solve(&Vector3::new(0.0, 0.0, qmn)).unwrap();
            w += x[2] * ((m as f64) * PI / 2.0).sin() * ((n as f64) * PI / 2.0).sin();
        }
    }
    w
}

fn plate_study(plies: &[(f64, f64)], elements: usize) -> String {
    let ply = |&(t, angle): &(f64, f64)| {
        format!(
            r#"{{"thickness": {t}, "young_1": 25.0e9, "young_2": 1.0e9, "shear_12": 0.5e9, "poisson_12": 0.25, "angle_deg": {angle}}}"#
        )
    };
    let plies: Vec<String> = plies.iter().map(ply).collect();
    format!(
        r#"{{
      "name": "cross_ply_plate",
      "geometry": {{"type": "rectangle", "lx": 1.0, "ly": 1.0}},
      "discretization": {{"degree": 3, "elements": [{elements}, {elements}]}},
      "material": {{"plies": [{}]}},
      "points": {{"centre": {{"uv": [0.5, 0.5]}}}},
      "supports": [
        {{"type": "fixed", "at": "u0", "components": ["y", "z"]}},
        {{"type": "fixed", "at": "u1", "components": ["y", "z"]}},
        {{"type": "fixed", "at": "v0", "components": ["x", "z"]}},
        {{"type": "fixed", "at": "v1", "components": ["x", "z"]}}
      ],
      "loads": [{{"type": "surface_load", "traction": [0.0, 0.0, 1000.0]}}],
      "parameter": {{"name": "load_factor", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}},
      "solver": {{"linear": true}},
      "outputs": [{{"name": "w", "type": "displacement", "at": "centre", "component": "z"}}]
    }}"#,
        plies.join(", ")
    )
}

/// Simply supported square cross-ply plates under a uniform load: the symmetric [0/90/0]
/// (B = 0) and the antisymmetric [0/90] (B₁₁ = −B₂₂ ≠ 0) against the Navier series. Relative
/// errors of the centre deflection with cubic elements: [0/90/0] 8² 2.3e-5, 16² 1.7e-6; [0/90]
/// 8² 4.8e-5, 16² 2.9e-6 (order 4, so discretization, not the series); asserted on 16² at
/// 1.5e-5 and 2.5e-5.
#[test]
fn simply_supported_cross_ply_plates_match_the_navier_series() {
    for (lay, bound) in
        [(&[(0.0025, 0.0), (0.005, 90.0), (0.0025, 0.0)][..], 1.5e-5), (&[(0.005, 0.0), (0.005, 90.0)][..], 2.5e-5)]
    {
        let plies: Vec<Ply> =
            lay.iter().map(|&(t, a)| Ply { young: [25.0e9, 1.0e9], shear: 0.5e9, ..ply(t, a) }).collect();
        let want = navier_centre(&plies, 1.0, 1000.0);
        for elements in [8, 16] {
            let s = run_inline("cross_ply_plate", &plate_study(lay, elements));
            let got = s.steps.last().unwrap().values["w"];
            let err = (got - want).abs() / want.abs();
            eprintln!("{lay:?} {elements}²: w {got:.6e} vs Navier {want:.6e}, error {err:.1e}");
            if elements == 16 {
                assert!(err < bound, "{lay:?}: w {got} vs {want} (error {err:e})");
            }
        }
    }
}

/// The hinged roof (`panel_snap_through`) with its section given as three isotropic plies — the
/// middle one at 37°, which an isotropic ply must not notice — is the homogeneous roof: its
/// folds and bifurcations through the snap agree with the homogeneous study's. Measured ≤ 2.3e-13
/// relative over the four events; asserted at 1e-12.
#[test]
fn isotropic_plies_snap_like_the_homogeneous_roof() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/panel_snap_through.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let homogeneous = run_inline("roof_homogeneous", &text);
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (e, nu): (f64, f64) = (3102.75, 0.3);
    let ply = |angle: f64| {
        serde_json::json!({"thickness": 12.7 / 3.0, "young_1": e, "young_2": e, "shear_12": e / (2.0 * (1.0 + nu)),
                            "poisson_12": nu, "angle_deg": angle})
    };
    doc["material"] = serde_json::json!({"plies": [ply(0.0), ply(37.0), ply(0.0)]});
    let plies = run_inline("roof_plies", &doc.to_string());
    let kinds = |s: &runner::RunSummary| s.events.iter().map(|e| e.kind.clone()).collect::<Vec<_>>();
    assert_eq!(kinds(&plies), kinds(&homogeneous));
    assert!(homogeneous.events.len() >= 4, "the roof's two folds and two bifurcations");
    for (a, b) in plies.events.iter().zip(&homogeneous.events) {
        let rel = (a.parameter - b.parameter).abs() / b.parameter.abs();
        assert!(rel < 1e-12, "{}: {} vs {} ({rel:e})", a.kind, a.parameter, b.parameter);
    }
}
