//! The exact parameter rate `∂R/∂p` of a stimulus or material parameter (per-point rates of the
//! section and natural data from [`point_rates`], contracted by the kernel in the assembly pass)
//! against the independent reference: a central difference of the residual assembled from full
//! configurations at p ± H (THEORY §4), element by element and on the equations, at random
//! states; and the partial reconfiguration ([`Parts`]) against the full one.
//!
//! Tolerances come from the measured errors printed by the tests (see each constant).

use rand::{rngs::StdRng, Rng, SeedableRng};
use stimshell::model::{point_rates, EnergyParts, Parts, PointRates, ShellModel};
use stimshell::shell::Order;
use stimshell::study::{self, Study};

/// A study around a curved panel with a load and supports that do not depend on the parameter.
struct Case {
    name: &'static str,
    json: serde_json::Value,
    pointer: &'static str,
    p: f64,
}

const PANEL: &str = r#"{"type": "cylindrical_panel", "radius": 2.0, "length": 3.0, "angle_deg": 100.0}"#;

fn case(name: &'static str, material: &str, stimulus: &str, pointer: &'static str, p: f64) -> Case {
    case_with(name, material, stimulus, "", "", pointer, p)
}

/// [`case`] with further supports and loads (JSON list items, each with a leading comma).
fn case_with(
    name: &'static str,
    material: &str,
    stimulus: &str,
    supports: &str,
    loads: &str,
    pointer: &'static str,
    p: f64,
) -> Case {
    let text = format!(
        r#"{{"name": "rate", "geometry": {PANEL}, "discretization": {{"degree": 3, "elements": [4, 4]}},
            "material": {material}, "constants": {{"k": 0.4}}, "stimulus": {stimulus},
            "points": {{"p": {{"uv": [0.37, 0.61]}}, "c": {{"uv": [1.0, 1.0]}}}},
            "supports": [{{"type": "pinned", "at": "v0"}}, {{"type": "symmetry", "at": "u0", "normal": "x"}} {supports}],
            "loads": [{{"type": "surface_load", "traction": [0.0, 0.0, -2.0]}}, {{"type": "point_force", "at": "p", "force": [0.0, 1.0, -3.0]}} {loads}],
            "parameter": {{"name": "p", "path": "{pointer}", "start": {p}, "end": {end}, "steps": 1}},
            "outputs": [] }}"#,
        end = 1.1 * p
    );
    let loaded = study::parse(&text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
    Case { name, json: loaded.json, pointer, p }
}

const HOMOGENEOUS: &str = r#"{"young": 1000.0, "poisson": 0.3, "thickness": 0.05}"#;
const BILAYER: &str = r#"{"poisson": 0.3, "layers": [{"thickness": 0.03, "young": 1500.0, "expansion": [0.01, -0.02]},
    {"thickness": 0.02, "young": 1000.0, "expansion": [0.06, 0.03]}]}"#;
const ISOTROPIC: &str =
    r#"{"type": "isotropic", "stretch": "1.03 + 0.01*x", "curvature": "k*(1 + 0.2*z)", "density_ratio": "growth"}"#;

/// The parameters studies bind (grep '"path"' studies/*.json): natural curvature, natural
/// stretch, a stimulus constant, a multilayer's swelling amount, thickness, Young's modulus, a
/// layer's thickness, a voltage.
fn cases() -> Vec<Case> {
    vec![
        case(
            "natural curvature",
            HOMOGENEOUS,
            r#"{"type": "isotropic", "stretch": 1.03, "curvature": 0.4}"#,
            "/stimulus/curvature",
            0.4,
        ),
        case(
            "natural stretch (growth density)",
            HOMOGENEOUS,
            r#"{"type": "isotropic", "stretch": 1.03, "curvature": 0.4, "density_ratio": "growth"}"#,
            "/stimulus/stretch",
            1.03,
        ),
        case(
            "orthotropic stretch",
            HOMOGENEOUS,
            r#"{"type": "orthotropic", "direction": [1.0, 0.3, 0.0], "stretch": [1.04, 0.97], "curvature": [0.5, -0.2]}"#,
            "/stimulus/stretch/1",
            0.97,
        ),
        case("stimulus constant (field)", HOMOGENEOUS, ISOTROPIC, "/constants/k", 0.4),
        case(
            "bilayer amount",
            BILAYER,
            r#"{"type": "layers", "direction": "u", "amount": 0.6}"#,
            "/stimulus/amount",
            0.6,
        ),
        case("thickness", HOMOGENEOUS, ISOTROPIC, "/material/thickness", 0.05),
        case("Young's modulus", HOMOGENEOUS, ISOTROPIC, "/material/young", 1000.0),
        case(
            "layer thickness",
            BILAYER,
            r#"{"type": "layers", "direction": "u", "amount": 0.6}"#,
            "/material/layers/1/thickness",
            0.02,
        ),
        case(
            "voltage",
            HOMOGENEOUS,
            r#"{"type": "dielectric", "voltage": 300.0, "permittivity": 1e-5}"#,
            "/stimulus/voltage",
            300.0,
        ),
    ]
}

fn at(c: &Case, p: f64) -> Study {
    study::with_value(&c.json, c.pointer, p).unwrap_or_else(|e| panic!("{} at {p}: {e:?}", c.name))
}

fn build(c: &Case, p: f64) -> ShellModel {
    ShellModel::new(&at(c, p), 0.8, None).unwrap()
}

/// The step of the point rates: the runner's choice, 1e-6 relative.
fn rates_of(m: &ShellModel, c: &Case) -> PointRates {
    let h = 1e-6 * c.p.abs();
    let (mut minus, mut plus) = (m.config.clone(), m.config.clone());
    let parts = Parts::for_pointer(c.pointer);
    minus.update(&m.mesh, &at(c, c.p - h), parts).unwrap();
    plus.update(&m.mesh, &at(c, c.p + h), parts).unwrap();
    point_rates(&minus, &plus, h).unwrap_or_else(|| panic!("{}: the parameter changes only point data", c.name))
}

/// Random full DOFs of 2 % of the panel's size (realistic displacements of a curved panel).
fn random_state(m: &ShellModel, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..3 * m.mesh.n_functions()).map(|_| rng.random_range(-0.05..0.05)).collect()
}

fn table(errs: &[f64]) -> String {
    errs.iter().map(|e| format!("{e:8.1e}")).collect::<Vec<_>>().join(" ")
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Max over elements of ‖exact − difference‖∞ / ‖exact‖∞ for the reference step `step` (relative
/// to p), at the full DOFs `u`; `models` are (p − H, p + H).
fn element_error(m: &ShellModel, c: &Case, rates: &PointRates, u: &[f64], step: f64) -> f64 {
    let hh = step * c.p.abs();
    let (mm, mp) = (build(c, c.p - hh), build(c, c.p + hh));
    let mut worst = 0.0f64;
    for e in 0..m.mesh.elements.len() {
        let exact = m.element_rate(e, u, rates).unwrap();
        let r = |model: &ShellModel| model.element(e, u, Order::Residual, &mut EnergyParts::default()).unwrap().0;
        let (rm, rp) = (r(&mm), r(&mp));
        let scale = max_abs(&exact);
        assert!(scale > 0.0, "{}: element {e} has a zero rate", c.name);
        let err = exact.iter().zip(rm.iter().zip(&rp)).map(|(x, (a, b))| (x - (b - a) / (2.0 * hh)).abs());
        worst = worst.max(err.fold(0.0, f64::max) / scale);
    }
    worst
}

/// Reference steps H / p: the difference's truncation O(H²) falls by 100 per decade until its
/// round-off O(ε|R|/(H |∂R/∂p|)) takes over. The last, 1e-6, is the step of the residual
/// difference the exact rate replaces (printed for comparison, not the reference).
const STEPS: [f64; 5] = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6];

/// Measured (3 seeds, 9 parameters, 4×4 cubic elements, point rates from h = 1e-6 p): against the
/// best reference step the largest error is 5.0e-9 (bilayer amount; the floor of the point rates
/// themselves, ε|A|/h from the natural strains `½(ā − A)` of a metric |A| ≈ 10); a residual linear
/// in p (curvature, Young's modulus) gives 5e-11..1e-10 at every H, the others fall as H²
/// (stretch: 2e-4, 2e-6, 2e-8, 2.5e-10 for H/p = 1e-2..1e-5). The bound is 4× the largest.
const RATE_TOLERANCE: f64 = 2e-8;

/// Steps of the reference used for the assertions (all but the last of [`STEPS`]).
const REFERENCE_STEPS: usize = 4;

#[test]
fn element_rates_match_residual_differences() {
    for c in cases() {
        let m = build(&c, c.p);
        let rates = rates_of(&m, &c);
        for seed in 0..3 {
            let u = random_state(&m, seed);
            let errs: Vec<f64> = STEPS.iter().map(|s| element_error(&m, &c, &rates, &u, *s)).collect();
            eprintln!("{:34} seed {seed}: error at H/p = 1e-2..1e-6: {}", c.name, table(&errs));
            let best = errs[..REFERENCE_STEPS].iter().copied().fold(f64::INFINITY, f64::min);
            assert!(best < RATE_TOLERANCE, "{} seed {seed}: best error {best:e}", c.name);
            // Where the difference has a visible truncation error it must fall as H²: the
            // comparison is with a derivative, not with another difference of the same step.
            if errs[0] > 1e3 * best {
                let ratio = errs[0] / errs[1];
                assert!(ratio > 50.0 && ratio < 200.0, "{} seed {seed}: error ratio per decade {ratio}", c.name);
            }
        }
    }
}

/// The assembled rate on the equations (supports, load terms that do not depend on p) against the
/// difference of assembled residuals, in the same pass as residual and tangent (which must be
/// unchanged by the request).
#[test]
fn assembled_rate_matches_residual_difference() {
    for c in cases() {
        let m = build(&c, c.p);
        let rates = rates_of(&m, &c);
        let n = m.n_equations();
        let mut rng = StdRng::seed_from_u64(7);
        let q: Vec<f64> = (0..n).map(|_| rng.random_range(-0.05..0.05)).collect();
        let with = m.assemble_with_rate(&q, Order::Tangent, Some(&rates)).unwrap();
        let without = m.assemble(&q, Order::Tangent).unwrap();
        assert_eq!(with.residual, without.residual, "{}", c.name);
        assert_eq!(
            m.pattern.to_dense(with.tangent.as_ref().unwrap()),
            m.pattern.to_dense(without.tangent.as_ref().unwrap())
        );
        assert!(
            without.rate.is_none() && m.assemble_with_rate(&q, Order::Energy, Some(&rates)).unwrap().rate.is_none()
        );
        let rate = with.rate.unwrap();
        let residual_only = m.assemble_with_rate(&q, Order::Residual, Some(&rates)).unwrap().rate.unwrap();
        assert_eq!(rate, residual_only, "{}: the rate depends on the order", c.name);
        let errs: Vec<f64> = STEPS
            .iter()
            .map(|s| {
                let hh = s * c.p.abs();
                let (rm, rp) = (
                    build(&c, c.p - hh).assemble(&q, Order::Residual),
                    build(&c, c.p + hh).assemble(&q, Order::Residual),
                );
                let (rm, rp) = (rm.unwrap().residual, rp.unwrap().residual);
                let d = rate.iter().zip(rm.iter().zip(&rp)).map(|(x, (a, b))| (x - (b - a) / (2.0 * hh)).abs());
                d.fold(0.0, f64::max) / max_abs(&rate)
            })
            .collect();
        eprintln!("{:34} assembled: error at H/p = 1e-2..1e-6: {}", c.name, table(&errs));
        let best = errs[..REFERENCE_STEPS].iter().copied().fold(f64::INFINITY, f64::min);
        assert!(best < RATE_TOLERANCE, "{}: best error {best:e}", c.name);
    }
}

/// Parameters that move loads or supports have rates the point data do not carry: no point rates.
#[test]
fn point_rates_refuse_load_and_support_parameters() {
    let c = cases().remove(0);
    let m = build(&c, c.p);
    let other = |pointer: &str, v: f64| {
        let s = study::with_value(&c.json, pointer, v).unwrap();
        let mut cfg = m.config.clone();
        cfg.update(&m.mesh, &s, Parts::ALL).unwrap();
        cfg
    };
    assert!(point_rates(&m.config, &m.config, 1e-6).is_some());
    assert!(point_rates(&m.config, &other("/loads/0/traction/2", -2.1), 1e-6).is_none());
    assert!(point_rates(&m.config, &other("/loads/1/force/1", 1.1), 1e-6).is_none());
    let mut lf = m.config.clone();
    lf.load_factor = 0.9;
    assert!(point_rates(&m.config, &lf, 1e-6).is_none());
}

/// The study of [`cases`] with a prescribed displacement, a spring and a follower pressure, for
/// load and support parameters.
fn supported(pointer: &'static str, p: f64) -> Case {
    let supports = r#", {"type": "displacement", "at": "c", "component": "z", "value": 0.05},
        {"type": "spring", "at": "p", "stiffness": 30.0, "components": ["x", "z"]}"#;
    let loads = r#", {"type": "pressure", "value": 1.5}"#;
    case_with("supports", HOMOGENEOUS, ISOTROPIC, supports, loads, pointer, p)
}

/// Rebuilding only the [`Parts`] a field feeds gives the configuration a full rebuild gives:
/// the same point data, loads and supports, hence the same assembled residual and tangent.
#[test]
fn partial_reconfiguration_equals_full() {
    let mut all = cases();
    all.extend([
        supported("/loads/0/traction/2", -2.0),
        supported("/loads/2/value", 1.5),
        supported("/supports/2/value", 0.05),
    ]);
    for c in all {
        let parts = Parts::for_pointer(c.pointer);
        assert_ne!(parts, Parts::ALL, "{}", c.pointer);
        let p1 = 1.07 * c.p;
        let mut m = build(&c, c.p);
        m.reconfigure_parts(&at(&c, p1), parts).unwrap();
        let full = build(&c, p1);
        let q: Vec<f64> = {
            let mut rng = StdRng::seed_from_u64(3);
            (0..m.n_equations()).map(|_| rng.random_range(-0.05..0.05)).collect()
        };
        let (a, b) = (m.assemble(&q, Order::Tangent).unwrap(), full.assemble(&q, Order::Tangent).unwrap());
        assert_eq!(a.residual, b.residual, "{}: residual", c.pointer);
        assert_eq!(a.energy, b.energy, "{}: energy", c.pointer);
        assert_eq!(m.pattern.to_dense(a.tangent.as_ref().unwrap()), full.pattern.to_dense(b.tangent.as_ref().unwrap()));
        // The parameter did change the residual: the partial update is not vacuous.
        let before = build(&c, c.p).assemble(&q, Order::Residual).unwrap().residual;
        assert_ne!(before, a.residual, "{}: the parameter changes nothing", c.pointer);
        eprintln!("{:30} {parts:?}: partial = full", c.pointer);
    }
}

/// Residual, tangent and rate are bitwise the same for one and three threads (the assembly adds
/// the element contributions in a fixed order), over more than one wave of elements.
#[test]
fn assembly_with_rate_is_deterministic_across_thread_counts() {
    let mut c = case("threads", HOMOGENEOUS, ISOTROPIC, "/material/thickness", 0.05);
    c.json["discretization"]["elements"] = serde_json::json!([20, 20]);
    let m = build(&c, c.p);
    assert!(m.mesh.elements.len() > stimshell::model::WAVE);
    let rates = rates_of(&m, &c);
    let mut rng = StdRng::seed_from_u64(9);
    let q: Vec<f64> = (0..m.n_equations()).map(|_| rng.random_range(-0.05..0.05)).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let a = pool.install(|| m.assemble_with_rate(&q, Order::Tangent, Some(&rates)).unwrap());
        (a.residual, a.rate.unwrap(), m.pattern.to_dense(a.tangent.as_ref().unwrap()), a.energy)
    };
    assert!(run(1) == run(3), "the assembly depends on the thread count");
}
