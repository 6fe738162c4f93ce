//! Where the follower pressure's symmetric load stiffness is exact. The tangent carries
//! ½(K + Kᵀ) of the pressure's load stiffness; checked against the finite-difference Jacobian of
//! the residual at a deformed state: on a cap clamped at its edge (and a pole at its crown) the
//! tangent is the Jacobian, on a panel with free straight edges it is only the Jacobian's
//! symmetric part (the boundary term p(δu × Δu)·τ of a free edge), and the run says so.

use rand::{rngs::StdRng, Rng, SeedableRng};
use serde_json::{json, Value};
use stimshell::model::{pressure_stiffness_note, ShellModel};
use stimshell::shell::Order;
use stimshell::study;

fn model(doc: &Value) -> (ShellModel, stimshell::study::Study) {
    let loaded = study::parse(&doc.to_string(), "t").unwrap_or_else(|e| panic!("{e}"));
    (ShellModel::new(&loaded.study, 1.0, None).unwrap(), loaded.study)
}

/// Seven Gauss points per direction integrate the pressure's terms (degree 8 in each direction
/// here) nearly exactly: with the default p + 1 = 4 the Jacobian of the integrated residual is
/// unsymmetric by the quadrature's error, 5e-7 of |J| on the held cap and panel below.
fn study(geometry: Value, supports: Value) -> Value {
    let quadrature = 7;
    json!({
        "name": "pressure",
        "geometry": geometry,
        "discretization": {"degree": 3, "elements": [4, 8], "quadrature": quadrature},
        "material": {"young": 1.0e3, "poisson": 0.3, "thickness": 0.01},
        "supports": supports,
        "loads": [{"type": "pressure", "value": 2.0}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "outputs": []
    })
}

/// Largest |K − J| and |K − ½(J + Jᵀ)| relative to the largest |J| at a random state (central
/// differences of the residual, h = 1e-6), and the largest |J − Jᵀ| relative likewise.
fn tangent_against_jacobian(m: &ShellModel, seed: u64) -> (f64, f64, f64) {
    let n = m.n_equations();
    let mut rng = StdRng::seed_from_u64(seed);
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.01..0.01)).collect();
    let a = m.assemble(&q, Order::Tangent).unwrap();
    let k = m.pattern.to_dense(a.tangent.as_ref().unwrap());
    let h = 1e-6;
    let mut j = vec![vec![0.0; n]; n]; // j[row][col]
    for c in 0..n {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[c] += h;
        qm[c] -= h;
        let (rp, rm) =
            (m.assemble(&qp, Order::Residual).unwrap().residual, m.assemble(&qm, Order::Residual).unwrap().residual);
        (0..n).for_each(|r| j[r][c] = (rp[r] - rm[r]) / (2.0 * h));
    }
    let scale = j.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    let (mut full, mut sym, mut skew) = (0.0f64, 0.0f64, 0.0f64);
    for r in 0..n {
        for c in 0..n {
            full = full.max((k[r][c] - j[r][c]).abs());
            sym = sym.max((k[r][c] - 0.5 * (j[r][c] + j[c][r])).abs());
            skew = skew.max((j[r][c] - j[c][r]).abs());
        }
    }
    (full / scale, sym / scale, skew / scale)
}

/// A spherical cap (pole at the crown, clamped edge) and a panel pinned on all four edges: the
/// pressure is conservative, the tangent is the Jacobian. Measured |K − J| 3.1e-11 and 4.1e-11
/// of |J| (the differences' and the quadrature's errors); asserted at 4e-10; no note.
#[test]
fn on_held_shells_the_tangent_is_the_jacobian() {
    let cap = study(
        json!({"type": "spherical_cap", "radius": 1.0, "polar_angle_deg": 40.0}),
        json!([{"type": "clamped", "at": "u1"}]),
    );
    let panel = study(
        json!({"type": "cylindrical_panel", "radius": 1.0, "length": 1.0, "angle_deg": 60.0}),
        json!(["u0", "u1", "v0", "v1"].map(|e| json!({"type": "pinned", "at": e}))),
    );
    for doc in [cap, panel] {
        let (m, s) = model(&doc);
        let (full, _, skew) = tangent_against_jacobian(&m, 1);
        assert!(full < 4e-10 && skew < 4e-10, "{}: K − J {full:e}, J − Jᵀ {skew:e}", doc["geometry"]["type"]);
        assert!(pressure_stiffness_note(&m.mesh, &s).is_none());
    }
}

/// A cylindrical panel with its curved edges pinned and its straight edges free: the Jacobian
/// is not symmetric there (|J − Jᵀ| 1.5e-2 of |J|), the tangent is its symmetric part (measured
/// 5.9e-11; asserted at 6e-10), and the run notes the free edges.
#[test]
fn with_free_edges_the_tangent_is_the_jacobians_symmetric_part() {
    let geometry = json!({"type": "cylindrical_panel", "radius": 1.0, "length": 1.0, "angle_deg": 60.0});
    let doc = study(geometry, json!([{"type": "pinned", "at": "u0"}, {"type": "pinned", "at": "u1"}]));
    let (m, s) = model(&doc);
    let (full, sym, skew) = tangent_against_jacobian(&m, 2);
    assert!(sym < 6e-10, "K − ½(J + Jᵀ) {sym:e}");
    assert!(skew > 1e-3 && full > 1e-3, "the free edges make J unsymmetric: J − Jᵀ {skew:e}, K − J {full:e}");
    let note = pressure_stiffness_note(&m.mesh, &s).expect("a note on the free edges");
    assert!(note.contains("v0, v1") && note.starts_with("/loads/0"), "{note}");
}

/// Closed by the cones from a point (`closed_by`), the pressure on the free-edged panel is the
/// derivative of p times that enclosed volume: conservative, its tangent the Jacobian (measured
/// 3e-11; asserted at 4e-10), and no note.
#[test]
fn closed_by_cones_the_pressure_is_conservative_on_an_open_shell() {
    let geometry = json!({"type": "cylindrical_panel", "radius": 1.0, "length": 1.0, "angle_deg": 60.0});
    let mut doc = study(geometry, json!([{"type": "pinned", "at": "u0"}, {"type": "pinned", "at": "u1"}]));
    doc["loads"][0]["closed_by"] = json!([0.5, 0.0, 0.0]);
    let (m, s) = model(&doc);
    let (full, _, skew) = tangent_against_jacobian(&m, 3);
    assert!(full < 4e-10 && skew < 4e-10, "K − J {full:e}, J − Jᵀ {skew:e}");
    assert!(pressure_stiffness_note(&m.mesh, &s).is_none());
}

/// A hemisphere on rollers (its rim held in z only, normal to the rim's plane) under internal
/// pressure: the rim's free displacements lie in its plane, so the surface pressure alone is
/// conservative there (its tangent the Jacobian, no note) and so is the pressure closed by the
/// cone from the base circle's centre — the flat base disc, whose pull the rollers take
/// (measured |K − J| 3.6e-11 of |J| with 7 Gauss points; asserted at 1e-10). Both give the
/// linear shell the state of a pressurized sphere away from the rim (rollers let the rim expand
/// and turn; the sphere's uniform bending strain w/R² leaves a boundary layer of width √(Rt) at
/// the free rim): the pole and the 45° parallel move radially by Koiter's
/// w = pR²(1 − ν)/(2Et) / (1 + t²/(12R²)) (the membrane value less the bending term).
/// Measured 2.9e-6 at the pole and 2.4e-5 on the parallel (8 × 16 cubic elements, both with and
/// without the closure); asserted at 3e-5 and 2.5e-4.
#[test]
fn a_hemisphere_on_rollers_takes_the_spheres_membrane_state() {
    let (r, t, e, nu, p) = (1.0, 0.01, 1.0e6, 0.3, 10.0);
    let doc = |closed_by: Value, quadrature: usize, linear: bool| {
        json!({
            "name": "dome",
            "geometry": {"type": "hemisphere", "radius": r},
            "discretization": {"degree": 3, "elements": [8, 16], "quadrature": quadrature},
            "material": {"young": e, "poisson": nu, "thickness": t},
            "points": {"a": {"uv": [1.0, 0.0]}, "c": {"uv": [0.5, 0.25]}, "d": {"uv": [0.5, 0.75]},
                       "pole": {"uv": [0.0, 0.0]}},
            "supports": [
                {"type": "fixed", "at": "u0", "components": ["x", "y"]},
                {"type": "fixed", "at": "u1", "components": ["z"]},
                {"type": "spring", "at": "a", "stiffness": 100.0, "components": ["y"]}
            ],
            "loads": [{"type": "pressure", "value": p, "closed_by": closed_by}],
            "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
            "solver": {"linear": linear},
            "outputs": [
                {"name": "w_pole", "type": "displacement", "at": "pole", "component": "z"},
                {"name": "chord", "type": "distance", "between": ["c", "d"]}
            ]
        })
    };
    let w = p * r * r * (1.0 - nu) / (2.0 * e * t) / (1.0 + t * t / (12.0 * r * r));
    let half = std::f64::consts::FRAC_1_SQRT_2; // the 45° parallel's chord is 2R sin 45°
    for closed_by in [json!([0.0, 0.0, 0.0]), Value::Null] {
        // The nonlinear tangent (a linear study's leaves the load stiffness out by design).
        let (m, s) = model(&doc(closed_by.clone(), 7, false));
        let (full, _, skew) = tangent_against_jacobian(&m, 4);
        assert!(full < 1e-10 && skew < 1e-10, "{closed_by}: K − J {full:e}, J − Jᵀ {skew:e}");
        assert!(pressure_stiffness_note(&m.mesh, &s).is_none());
        let loaded = study::parse(&doc(closed_by.clone(), 4, true).to_string(), "dome").unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-dome-{}", std::process::id()));
        let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        assert_eq!(run.status, "completed");
        let v = &run.steps.last().unwrap().values;
        let (dp, dd) = ((v["w_pole"] - w).abs() / w, (v["chord"] - 2.0 * (r + w) * half).abs() / (2.0 * w * half));
        assert!(dp < 3e-5 && dd < 2.5e-4, "{closed_by}: pole {dp:e}, chord {dd:e}");
    }
}

/// Closed by its edges (`closed_by: "edges"`: each edge's cone from its current centroid, which
/// moves with it), the pressure on the free-edged panel is conservative too: its tangent is
/// the Jacobian (measured 7.6e-11 of |J| with 7 Gauss points; asserted at 8e-10), no note.
#[test]
fn closed_by_its_edges_the_pressure_is_conservative_on_an_open_shell() {
    let geometry = json!({"type": "cylindrical_panel", "radius": 1.0, "length": 1.0, "angle_deg": 60.0});
    let mut doc = study(geometry, json!([{"type": "pinned", "at": "u0"}, {"type": "pinned", "at": "u1"}]));
    doc["loads"][0]["closed_by"] = json!("edges");
    let (m, s) = model(&doc);
    let (full, _, skew) = tangent_against_jacobian(&m, 5);
    assert!(full < 8e-10 && skew < 8e-10, "K − J {full:e}, J − Jᵀ {skew:e}");
    assert!(pressure_stiffness_note(&m.mesh, &s).is_none());
}

/// Turgor in a tube with a free end, closed by its edges: half of a capped tube of length 4
/// (a symmetry plane at x = 0, whose flat closing disc pushes only on the plane), its free end
/// pulled by the cap's force pπR² through the cone from the end's centroid. The linear shell
/// takes the closed-end membrane state N_x = pR/2, N_θ = pR away from the end: the diameter at
/// the middle grows by 2R ε_θ, ε_θ = pR(1 − ν/2)/(Et), and the end moves by about L ε_x,
/// ε_x = pR(½ − ν)/(Et). Springs hold the rigid motions where that state does not move (the end
/// points at θ = −π in y and at −π/2 in z). Measured on 16 × 16 cubic elements: the end's axial
/// motion 1.2e-5 and the diameter 2.5e-5 from the membrane values (the end's bending boundary
/// layer and Koiter's bending term); asserted at 1.2e-4 and 2.5e-4. Without the closure the
/// end would move by −L ν pR/(Et), the other way.
#[test]
fn turgor_in_a_free_tube_closed_by_its_edges_is_the_capped_membrane_state() {
    let (r, l, t, e, nu, p) = (1.0, 2.0, 0.01, 1.0e6, 0.3, 10.0);
    let spring = |at: &str, c: Value| json!({"type": "spring", "at": at, "stiffness": 1e-2 * e * t, "components": c});
    let doc = json!({
        "name": "tube",
        "geometry": {"type": "cylinder", "radius": r, "length": l},
        "discretization": {"degree": 3, "elements": [16, 16]},
        "material": {"young": e, "poisson": nu, "thickness": t},
        "points": {"a": {"uv": [1.0, 0.0]}, "c": {"uv": [1.0, 0.25]}, "m": {"uv": [0.5, 0.0]}, "n": {"uv": [0.5, 0.5]}},
        "supports": [{"type": "symmetry", "at": "u0", "normal": "x"}, spring("a", json!(["y"])), spring("c", json!(["z"]))],
        "loads": [{"type": "pressure", "value": p, "closed_by": "edges"}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "solver": {"linear": true},
        "outputs": [
            {"name": "ux", "type": "displacement", "at": "a", "component": "x"},
            {"name": "diameter", "type": "distance", "between": ["m", "n"]}
        ]
    });
    let loaded = study::parse(&doc.to_string(), "tube").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-free-tube-{}", std::process::id()));
    let s = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    let v = &s.steps.last().unwrap().values;
    let (ex, eh) = (p * r * (0.5 - nu) / (e * t), p * r * (1.0 - nu / 2.0) / (e * t));
    let (dx, dd) = ((v["ux"] - l * ex).abs() / (l * ex), (v["diameter"] - 2.0 * r * (1.0 + eh)).abs() / (2.0 * r * eh));
    assert!(dx < 1.2e-4 && dd < 2.5e-4, "axial {dx:e}, diameter {dd:e}");
}
