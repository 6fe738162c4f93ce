//! Element-by-element finite-difference checks on real discretizations: energy → residual →
//! tangent at random states, for the bare shell, each stimulus, density ratios and each load
//! type (THEORY §4). Tolerance as in `shell_kernel_fd.rs`: central differences with h = 1e-6
//! relative to the state scale have O(h²) truncation and O(ε/h) round-off, ~1e-10 relative;
//! 1e-6 (THEORY's figure) leaves ample margin while a wrong term gives O(1e-2..1).

use rand::{rngs::StdRng, Rng, SeedableRng};
use stimshell::model::{EnergyParts, ShellModel};
use stimshell::shell::Order;
use stimshell::study;

fn model(geometry: &str, extra: &str) -> ShellModel {
    model_e(geometry, extra, 1000.0)
}

/// With a tiny Young's modulus the load terms dominate the element vectors, so the check sees them.
fn model_e(geometry: &str, extra: &str, young: f64) -> ShellModel {
    let text = format!(
        r#"{{"name": "fd", "geometry": {geometry}, "discretization": {{"degree": 3, "elements": [4, 4]}},
            "material": {{"young": {young}, "poisson": 0.3, "thickness": 0.05}},
            "points": {{"p": {{"uv": [0.37, 0.61]}}}},
            "parameter": {{"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}},
            "outputs": [] {extra} }}"#
    );
    let loaded = study::parse(&text, "test").unwrap_or_else(|e| panic!("{e}"));
    ShellModel::new(&loaded.study, 0.8, None).unwrap()
}

/// Max relative errors (residual vs FD energy, tangent vs FD residual) over elements.
fn check(m: &ShellModel, seed: u64, amp: f64, check_energy: bool) -> (f64, f64) {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = 3 * m.mesh.n_functions();
    let u: Vec<f64> = (0..n).map(|_| rng.random_range(-amp..amp)).collect();
    let (mut er, mut ek) = (0.0f64, 0.0f64);
    let h = 1e-6;
    for e in [0, 5, 10, 15] {
        let f = m.mesh.elements[e].functions.clone();
        let eval = |u: &[f64], o| {
            let mut en = EnergyParts::default();
            let (r, k) = m.element(e, u, o, &mut en).unwrap();
            (en.total(), r, k)
        };
        let (_, r, k) = eval(&u, Order::Tangent);
        let nd = r.len();
        let rmax = r.iter().fold(1e-300f64, |a, x| a.max(x.abs()));
        // A dead load has no stiffness: scale tangent errors by |R|/|u| as well as by max|K|.
        let kmax = k.iter().fold(rmax / amp, |a, x| a.max(x.abs()));
        for s in 0..nd {
            let g = 3 * f[s / 3] + s % 3;
            let (mut up, mut um) = (u.clone(), u.clone());
            up[g] += h;
            um[g] -= h;
            let (ep, rp, _) = eval(&up, Order::Residual);
            let (em, rm, _) = eval(&um, Order::Residual);
            if check_energy {
                er = er.max(((ep - em) / (2.0 * h) - r[s]).abs() / rmax);
            }
            for q in 0..nd {
                ek = ek.max(((rp[q] - rm[q]) / (2.0 * h) - k[q * nd + s]).abs() / kmax);
            }
        }
    }
    (er, ek)
}

const PANEL: &str = r#"{"type": "cylindrical_panel", "radius": 2.0, "length": 3.0, "angle_deg": 100.0}"#;
const CAP: &str = r#"{"type": "spherical_zone", "radius": 1.5, "polar_min_deg": 20.0, "polar_max_deg": 80.0}"#;
/// Both poles C¹ (`geometry::pole`): elements 0 and 5 touch the rows the pole at u = 0
/// replaces, 10 and 15 those of the pole at u = 1.
const SPHERE: &str = r#"{"type": "spherical_cap", "radius": 1.5, "polar_angle_deg": 180.0}"#;

fn assert_fd(name: &str, m: &ShellModel, energy: bool) {
    for seed in 0..3 {
        let (er, ek) = check(m, seed, 0.05, energy);
        eprintln!("{name} seed {seed}: residual {er:.2e}, tangent {ek:.2e}");
        assert!(er < 1e-6 && ek < 1e-6, "{name} seed {seed}: residual err {er:e}, tangent err {ek:e}");
    }
}

#[test]
fn bare_shell_on_curved_patches() {
    assert_fd("panel", &model(PANEL, ""), true);
    assert_fd("zone (closed, periodic seam)", &model(CAP, ""), true);
    let sphere = model(SPHERE, "");
    for e in [0, 5, 10, 15] {
        assert!(sphere.mesh.elements[e].functions.len() < 16, "element {e} has pole functions");
    }
    assert_fd("closed sphere (C¹ poles)", &sphere, true);
    // The element's share of the enclosed volume is not its pressure load's potential (that is
    // the closed surface's only): tangent against residual, as for the panel's pressure.
    let pressure = r#", "loads": [{"type": "pressure", "value": 2.5}]"#;
    assert_fd("closed sphere under pressure", &model_e(SPHERE, pressure, 1e-3), false);
}

#[test]
fn stimulus_terms() {
    let iso = r#", "stimulus": {"type": "isotropic", "stretch": "1 + 0.05*x*y", "curvature": "0.3 + 0.2*z", "density_ratio": "growth"}"#;
    assert_fd("isotropic", &model(PANEL, iso), true);
    let ortho = r#", "stimulus": {"type": "orthotropic", "direction": [1.0, 0.3, 0.0], "stretch": [1.04, "0.98 + 0.01*y"], "curvature": [0.5, -0.2], "density_ratio": 1.2}"#;
    assert_fd("orthotropic", &model(CAP, ortho), true);
}

#[test]
fn load_terms() {
    let dead = r#", "loads": [{"type": "surface_load", "traction": [0.1, -0.3, -1.0]}, {"type": "edge_force", "at": "u1", "force": [0.2, 0.5, -0.4]}]"#;
    assert_fd("dead loads", &model_e(PANEL, dead, 1e-6), true);
    let moment = r#", "loads": [{"type": "edge_moment", "at": "u1", "moment": 0.7, "axis": [0.0, 0.6, -0.8]}, {"type": "edge_moment", "at": "v0", "moment": -0.4, "axis": [1.0, 0.0, 0.0]}]"#;
    assert_fd("edge moments", &model_e(PANEL, moment, 1e-6), true);
    // Follower pressure is not conservative on an open patch: only residual → tangent.
    let pressure = r#", "loads": [{"type": "pressure", "value": 2.5}]"#;
    assert_fd("pressure", &model_e(CAP, pressure, 1e-6), false);
}

/// The assembled system on the equations (with ties from symmetry, prescribed displacements,
/// point forces): residual = ∂Π/∂q and tangent = ∂R/∂q by finite differences.
#[test]
fn assembled_system_with_supports_and_point_forces() {
    let text = r#"{"name": "fd-global", "geometry": {"type": "cylindrical_panel", "radius": 2.0, "length": 3.0, "angle_deg": 70.0},
        "discretization": {"degree": 2, "elements": [3, 3]},
        "material": {"young": 1000.0, "poisson": 0.3, "thickness": 0.1},
        "stimulus": {"type": "isotropic", "stretch": 1.02, "curvature": 0.1},
        "points": {"p": {"uv": [0.37, 0.61]}, "c": {"uv": [1.0, 1.0]}},
        "supports": [{"type": "symmetry", "at": "u0", "normal": "x"}, {"type": "pinned", "at": "v0"},
                     {"type": "displacement", "at": "c", "component": "z", "value": 0.05},
                     {"type": "spring", "at": "p", "stiffness": 30.0, "components": ["x", "z"]}],
        "loads": [{"type": "point_force", "at": "p", "force": [0.3, -0.2, 2.0]}, {"type": "surface_load", "traction": [0.0, 0.0, -1.0]},
                  {"type": "edge_moment", "at": "u1", "moment": 0.5, "axis": [0.0, 1.0, 0.0]}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}, "outputs": []}"#;
    let loaded = study::parse(text, "test").unwrap();
    let m = ShellModel::new(&loaded.study, 0.7, None).unwrap();
    let n = m.n_equations();
    assert!(n < 3 * m.mesh.n_functions(), "supports must remove DOFs");
    let mut rng = StdRng::seed_from_u64(11);
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.05..0.05)).collect();
    let a = m.assemble(&q, Order::Tangent).unwrap();
    let k = m.pattern.to_dense(a.tangent.as_ref().unwrap());
    let h = 1e-6;
    let rmax = a.residual.iter().fold(0.0f64, |x, r| x.max(r.abs()));
    let kmax = k.iter().flatten().fold(0.0f64, |x, r| x.max(r.abs()));
    let (mut er, mut ek) = (0.0f64, 0.0f64);
    for s in 0..n {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[s] += h;
        qm[s] -= h;
        let (ap, am) = (m.assemble(&qp, Order::Residual).unwrap(), m.assemble(&qm, Order::Residual).unwrap());
        er = er.max(((ap.energy.total() - am.energy.total()) / (2.0 * h) - a.residual[s]).abs() / rmax);
        for r in 0..n {
            ek = ek.max(((ap.residual[r] - am.residual[r]) / (2.0 * h) - k[r][s]).abs() / kmax);
        }
    }
    eprintln!("assembled: residual {er:.2e}, tangent {ek:.2e} over {n} equations");
    assert!(er < 1e-6 && ek < 1e-6, "residual {er:e}, tangent {ek:e}");
}

/// The assembly scatters only the upper triangle of a local tangent and symmetrizes only where a
/// follower pressure adds its non-symmetric load stiffness: the shell kernel's tangent (with
/// stimulus and density ratio), the springs' and the dead loads' must be exactly symmetric,
/// bit for bit, at random states.
#[test]
fn local_tangents_without_pressure_are_exactly_symmetric() {
    let extra = r#", "stimulus": {"type": "isotropic", "stretch": "1 + 0.05*x*y", "curvature": "0.3 + 0.2*z", "density_ratio": "growth"},
        "supports": [{"type": "spring", "at": "p", "stiffness": 30.0, "components": ["x", "y", "z"]}],
        "loads": [{"type": "surface_load", "traction": [0.1, -0.3, -1.0]}, {"type": "edge_force", "at": "u1", "force": [0.2, 0.5, -0.4]}]"#;
    for (name, geometry) in [("panel", PANEL), ("zone", CAP)] {
        let m = model(geometry, extra);
        let mut rng = StdRng::seed_from_u64(5);
        let u: Vec<f64> = (0..3 * m.mesh.n_functions()).map(|_| rng.random_range(-0.05..0.05)).collect();
        for e in 0..m.mesh.elements.len() {
            let (_, k) = m.element(e, &u, Order::Tangent, &mut EnergyParts::default()).unwrap();
            let nd = (k.len() as f64).sqrt() as usize;
            for r in 0..nd {
                for s in r + 1..nd {
                    assert!(k[r * nd + s] == k[s * nd + r], "{name} element {e}: K[{r}][{s}] != K[{s}][{r}]");
                }
            }
        }
    }
}

/// The mass matrix's diagonal computed alone (the eigenvalue scale of a run that never builds
/// the matrix) against the assembled matrix's diagonal, on an open panel and on a closed zone
/// with the fewest elements around that a periodic cubic field allows (4) and with 8. The same
/// sums in the same order: equal bit for bit.
#[test]
fn mass_diagonal_equals_the_assembled_diagonal() {
    let zone = |elements: &str| {
        let text = format!(
            r#"{{"name": "mass", "geometry": {CAP}, "discretization": {{"degree": 3, "elements": {elements}}},
                "material": {{"young": 1000.0, "poisson": 0.3, "thickness": 0.05}},
                "parameter": {{"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1}},
                "outputs": [] }}"#
        );
        ShellModel::new(&study::parse(&text, "test").unwrap_or_else(|e| panic!("{e}")).study, 1.0, None).unwrap()
    };
    for (name, m) in [("panel", model(PANEL, "")), ("zone", zone("[3, 4]")), ("zone", zone("[5, 8]"))] {
        let full = m.pattern.diagonal(&m.mass_matrix());
        let alone = m.mass_diagonal();
        assert!(full.iter().all(|x| *x > 0.0), "{name}: a Gram matrix has a positive diagonal");
        assert_eq!(full, alone, "{name}");
    }
    // Point supports off the control points (two on the same functions): the linked elements'
    // share is the diagonal of TᵀMT; the same sums in another order (measured 6.8e-17 of the
    // largest entry; bound 1e-14).
    let text = r#"{"name": "mass", "geometry": {"type": "rectangle", "lx": 1.0, "ly": 1.0},
        "discretization": {"degree": 3, "elements": [6, 6]},
        "material": {"young": 1000.0, "poisson": 0.3, "thickness": 0.05},
        "points": {"a": {"uv": [0.3, 0.4]}, "b": {"uv": [0.33, 0.4]}},
        "supports": [{"type": "fixed", "at": "a", "components": ["x", "y", "z"]},
                     {"type": "fixed", "at": "b", "components": ["z"]}, {"type": "pinned", "at": "u1"}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "outputs": [] }"#;
    let m = ShellModel::new(&study::parse(text, "test").unwrap_or_else(|e| panic!("{e}")).study, 1.0, None).unwrap();
    assert_eq!(m.config.dofs.links.len(), 4);
    let (full, alone) = (m.pattern.diagonal(&m.mass_matrix()), m.mass_diagonal());
    let scale = full.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let worst = full.iter().zip(&alone).fold(0.0f64, |w, (a, b)| w.max((a - b).abs())) / scale;
    eprintln!("linked mass diagonal: {worst:e}");
    assert!(worst < 1e-14, "linked: {worst:e}");
}
