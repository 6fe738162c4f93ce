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
