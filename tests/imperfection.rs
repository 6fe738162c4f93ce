//! Geometric imperfections (`imperfection` in a study): the reference surface moved by a field
//! of the displacement's spline space. Checked against closed forms: a field the space holds is
//! projected exactly, a mode file of equal displacements is a rigid translation (partition of
//! unity), and a sinusoidal imperfection of a compressed strip is amplified by the beam-column
//! factor λ/(1 − λ), λ = P/P_cr.

use serde_json::{json, Value};
use stimshell::model::ShellModel;
use stimshell::study::{self, runner};

fn plate(imperfection: serde_json::Value) -> serde_json::Value {
    json!({
        "name": "imperfect_plate",
        "geometry": {"type": "rectangle", "lx": 2.0, "ly": 1.0},
        "discretization": {"degree": 3, "elements": [4, 3]},
        "material": {"young": 1.0e6, "poisson": 0.3, "thickness": 0.01},
        "imperfection": imperfection,
        "supports": [{"type": "clamped", "at": "u0"}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "outputs": []
    })
}

fn model(doc: &serde_json::Value) -> ShellModel {
    let loaded = study::parse(&doc.to_string(), "t").unwrap_or_else(|e| panic!("{e}"));
    ShellModel::new(&loaded.study, 1.0, None).unwrap_or_else(|e| panic!("{e}"))
}

/// `a x² y` lies in the cubic field space, so its L²-projection is exact: the imperfect plate is
/// z = a x² y at every Gauss point, with the area element √(1 + z,x² + z,y²) dx dy and the
/// curvature B₁₁ = z,xx / √(…) (arc-length parameters scaled by lx, ly), to the round-off of the
/// mass-matrix solve: measured 1.9e-13, asserted at 2e-12.
#[test]
fn a_field_in_the_spline_space_is_imposed_exactly() {
    let a = 0.05;
    let m = model(&plate(json!({"type": "normal", "shape": "x^2*y", "amplitude": a})));
    let mut worst = 0.0f64;
    for p in &m.mesh.points {
        let (x, y) = (p.x[0], p.x[1]);
        let (zx, zy, zxx) = (2.0 * a * x * y, a * x * x, 2.0 * a * y);
        let root = (1.0 + zx * zx + zy * zy).sqrt();
        let area = p.param_weight * 2.0 * 1.0 * root;
        let b11 = 2.0 * 2.0 * zxx / root; // d²/du² = lx² d²/dx²
        worst = worst
            .max((p.x[2] - a * x * x * y).abs())
            .max((p.area - area).abs() / area)
            .max((p.reference.curvature[0] - b11).abs());
    }
    assert!(worst < 2e-12, "worst deviation {worst:e}");
    // The positions the model reports (outputs, pictures) include it too.
    let at = m.reference_position([0.3, 0.8]);
    assert!((at[2] - a * at[0] * at[0] * at[1]).abs() < 1e-14, "{at}");
}

/// A mode file of equal control-point displacements is, by the partition of unity, a rigid
/// translation by `amplitude` along that displacement: positions shift, the forms do not.
#[test]
fn a_mode_of_equal_displacements_translates_the_surface() {
    let perfect = model(&plate(serde_json::Value::Null));
    let n = perfect.mesh.n_functions();
    let dir = std::env::temp_dir().join(format!("stimshell-imperfection-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("mode.json");
    let rows: Vec<[f64; 3]> = vec![[0.0, 0.6, -0.8]; n];
    std::fs::write(&file, json!({"displacements": rows}).to_string()).unwrap();
    let shifted = model(&plate(json!({"type": "mode", "file": file.to_str().unwrap(), "amplitude": 0.02})));
    for (p, q) in perfect.mesh.points.iter().zip(&shifted.mesh.points) {
        let d = q.x - p.x;
        assert!((d - stimshell::shell::V3::new(0.0, 0.012, -0.016)).norm() < 1e-15, "shift {d}");
        assert!((q.reference.metric - p.reference.metric).norm() < 1e-14);
        assert!((q.reference.curvature - p.reference.curvature).norm() < 1e-14);
    }
    // A mode of another discretization is refused at the file, before any work.
    std::fs::write(&file, json!({"displacements": vec![[0.0, 0.0, 1.0]; n - 1]}).to_string()).unwrap();
    let loaded = study::parse(
        &plate(json!({"type": "mode", "file": file.to_str().unwrap(), "amplitude": 0.02})).to_string(),
        "t",
    )
    .unwrap();
    let err = study::admission::admit(&loaded).expect_err("a mode of another mesh");
    assert!(
        err.errors.iter().any(|e| e.path == "/imperfection/file" && e.message.contains("field functions")),
        "{err}"
    );
}

/// Young's modulus (Pa), thickness (m) and Euler's load P_cr = π²Et³/12 (N per unit width) of
/// the pinned strips below (L = 1, width 0.1, ν = 0: a beam).
const STRIP_E: f64 = 1.0e6;
const STRIP_T: f64 = 0.01;

fn strip_pcr() -> f64 {
    std::f64::consts::PI.powi(2) * STRIP_E * STRIP_T.powi(3) / 12.0
}

/// The pinned strip with `imperfection`, compressed by the load factor times P_cr up to `end`
/// (hitting λ = 0.25, 0.5, 0.75), with `buckling` linear-buckling multipliers reported.
fn strip(imperfection: Value, end: f64, buckling: usize) -> Value {
    json!({
        "name": "strip",
        "geometry": {"type": "rectangle", "lx": 1.0, "ly": 0.1},
        "discretization": {"degree": 3, "elements": [16, 1]},
        "material": {"young": STRIP_E, "poisson": 0.0, "thickness": STRIP_T},
        "constants": {"pi": std::f64::consts::PI},
        "imperfection": imperfection,
        "points": {"mid": {"uv": [0.5, 0.5]}, "corner": {"uv": [0.0, 0.0]}},
        "supports": [
            {"type": "fixed", "at": "u0", "components": ["x", "z"]},
            {"type": "fixed", "at": "u1", "components": ["z"]},
            {"type": "fixed", "at": "corner", "components": ["y"]}
        ],
        "loads": [{"type": "edge_force", "at": "u1", "force": [-strip_pcr(), 0.0, 0.0]}],
        "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": end, "steps": 3,
                      "targets": [0.25, 0.5, 0.75]},
        "stability": {"linear_buckling": buckling},
        "outputs": [{"name": "w_mid", "type": "displacement", "at": "mid", "component": "z"}]
    })
}

/// Runs a strip study into a directory tagged `tag`.
fn run_strip(doc: &Value, tag: &str) -> (runner::RunSummary, std::path::PathBuf) {
    let loaded = study::parse(&doc.to_string(), "strip").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-strip-{tag}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    (s, dir)
}

/// At λ = 0.25, 0.5, 0.75 the midspan deflection added to the imperfection's `a0` is
/// a0 λ/(1 − λ) up to 3 ε_cr λ/(1 − λ) (ε_cr = P_cr/(Et), the extensible column's deviation).
fn assert_amplified(s: &runner::RunSummary, a0: f64) {
    let eps_cr = strip_pcr() / (STRIP_E * STRIP_T);
    for target in [0.25, 0.5, 0.75] {
        let step = s.steps.iter().find(|st| (st.parameter - target).abs() < 1e-12).expect("the target is hit");
        let want = a0 * target / (1.0 - target);
        let got = step.values["w_mid"];
        let dev = (got - want).abs() / want.abs();
        let bound = 3.0 * eps_cr * target / (1.0 - target);
        assert!(dev < bound, "λ {target}: w {got} vs {want} (deviation {dev:e}, bound {bound:e})");
    }
}

/// A pinned strip (L = 1, t = 0.01, ν = 0: a beam, P_cr = π²Et³/12 per width) with the
/// imperfection w₀ = a sin(πx), a = 1e-4, compressed by P: beam-column theory gives the added
/// deflection a λ/(1 − λ) at mid-span, λ = P/P_cr. The relative deviation at λ = 0.25, 0.5,
/// 0.75 is the inextensible theory's: it equals ε_cr λ/(1 − λ) with ε_cr = P_cr/(Et) = 8.2e-5 to
/// within 2 % (2.7e-5, 8.2e-5, 2.5e-4), the same on 16 and 32 cubic elements (so not the mesh or
/// the projection of the sine); asserted at 3 ε_cr λ/(1 − λ).
#[test]
fn a_sinusoidal_imperfection_is_amplified_by_the_beam_column_factor() {
    let a = 1.0e-4;
    let (s, _) = run_strip(&strip(json!({"type": "normal", "shape": "sin(pi*x)", "amplitude": a}), 0.75, 0), "sine");
    assert_amplified(&s, a);
}

/// The strip's linear-buckling mode, written by a run (`modes/buckling_1.json`), as the
/// imperfection of a second run: the first multiplier is Euler's load (P_cr = π²Et³/12 per
/// width: measured 2.1e-6 above it on 16 elements, 3.2e-7 on 32; asserted at 2.1e-5),
/// and its imperfection — the sine the mode is, of midspan amplitude a₀ read from the imperfect
/// model — is amplified by λ/(1 − λ) with the same extensibility deviation as the projected
/// sine's (asserted at 3 ε_cr λ/(1 − λ)).
#[test]
fn a_linear_buckling_mode_is_an_imperfection() {
    let a = 1.0e-4;
    let (_, dir) = run_strip(&strip(Value::Null, 0.25, 1), "perfect");
    let result: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let lb = &result["linear_buckling"];
    let lambda = lb["critical_parameters"][0].as_f64().unwrap();
    assert!((lambda - 1.0).abs() < 2.1e-5, "first multiplier {lambda} vs Euler's 1");
    let file = dir.join(lb["mode_files"][0].as_str().unwrap());
    let imperfect = strip(json!({"type": "mode", "file": file.to_str().unwrap(), "amplitude": a}), 0.75, 0);
    let a0 = model(&imperfect).reference_position([0.5, 0.5])[2];
    assert!(a0.abs() > 0.9 * a && a0.abs() <= a * (1.0 + 1e-12), "midspan imperfection {a0} of the largest {a}");
    let (s, _) = run_strip(&imperfect, "mode");
    assert_amplified(&s, a0);
}
