//! Supports that hold exactly what they say. Point supports anywhere (`fixed` at a named point
//! off the control points): the held combination `Σ N_I(u, v) d_I,c = 0` eliminates one DOF
//! (`shell::dofs::Link`), checked against the second model a study could use before, stiff
//! springs at the same points, and the exact relation between the two. A clamp on an edge whose
//! normal turns (a cylinder's rim) holds the rotation only, checked against the model of
//! revolution's exact clamp.

use serde_json::{json, Value};
use stimshell::study::{self, runner};

/// A square plate (1 m, t = 1 cm, E = 1 MPa, ν = 0.3) under a uniform load of 1 N/m² (−z),
/// resting on four interior points (0.3/0.7, 0.3/0.7) that `held` holds, linear or not; the
/// values of its outputs at the end.
fn plate(held: Value, linear: bool, tag: &str) -> std::collections::BTreeMap<String, f64> {
    let fixed = held[0]["type"] == "fixed";
    let mut d = plate_study(held, linear);
    if fixed {
        // The reactions of the point supports (springs have none).
        let outputs = d["outputs"].as_array_mut().unwrap();
        outputs.push(json!({"name": "R_a", "type": "reaction", "at": "a", "component": "z"}));
        outputs.push(json!({"name": "R_c", "type": "reaction", "at": "c", "component": "z"}));
        outputs.push(json!({"name": "Rx_a", "type": "reaction", "at": "a", "component": "x"}));
    }
    let loaded = study::parse(&d.to_string(), "points").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-points-{tag}-{}", std::process::id()));
    runner::run(&loaded, &dir, &mut |_| {}).unwrap().steps.last().unwrap().values.clone()
}

/// The study of [`plate`].
fn plate_study(held: Value, linear: bool) -> Value {
    json!({
        "name": "plate_on_points",
        "geometry": {"type": "rectangle", "lx": 1.0, "ly": 1.0},
        "discretization": {"degree": 3, "elements": [8, 8]},
        "material": {"young": 1e6, "poisson": 0.3, "thickness": 0.01},
        "points": {"a": {"uv": [0.3, 0.3]}, "b": {"uv": [0.7, 0.3]}, "c": {"uv": [0.7, 0.7]},
                   "d": {"uv": [0.3, 0.7]}, "m": {"uv": [0.5, 0.5]}},
        "supports": held,
        "loads": [{"type": "surface_load", "traction": [0.0, 0.0, -1.0]}],
        "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": if linear { 1.0 } else { 300.0 }, "steps": if linear { 1 } else { 6 }},
        "solver": {"method": "stepping", "linear": linear},
        "stability": {"eigenvalues": 0},
        "outputs": [
            {"name": "w_m", "type": "displacement", "at": "m", "component": "z"},
            {"name": "w_a", "type": "displacement", "at": "a", "component": "z"},
            {"name": "w_c", "type": "displacement", "at": "c", "component": "z"},
            {"name": "u_a", "type": "displacement", "at": "a", "component": "x"},
            {"name": "v_b", "type": "displacement", "at": "b", "component": "y"}
        ]
    })
}

/// Which components each of the four points holds (statically determinate in the plane).
const HOLDS: [(&str, &[&str]); 4] = [("a", &["x", "y", "z"]), ("b", &["y", "z"]), ("c", &["z"]), ("d", &["z"])];

fn fixed() -> Value {
    HOLDS.iter().map(|(at, c)| json!({"type": "fixed", "at": at, "components": c})).collect()
}

fn springs(k: f64) -> Value {
    HOLDS.iter().map(|(at, c)| json!({"type": "spring", "at": at, "stiffness": k, "components": c})).collect()
}

/// The held components are zero at the points (measured ≤ 1e-19 m against a deflection of
/// 1e-2 m; bound 1e-15). By symmetry each point carries a quarter of the 1 N load whatever its
/// stiffness, so springs of stiffness k (N/m) let the plate sink rigidly by 0.25/k and
/// `w(k) + 0.25/k` is the point-supported deflection exactly in the linear analysis: measured
/// 6.7e-13 and 3.5e-11 relative apart for k = 1e6 and 1e8 (the springs' solve loses digits in
/// proportion to k); bounds 10×.
#[test]
fn a_linear_plate_on_points_is_the_limit_of_stiff_springs() {
    let held = plate(fixed(), true, "fixed");
    for name in ["w_a", "w_c", "u_a", "v_b"] {
        assert!(held[name].abs() < 1e-15, "{name} = {:e}", held[name]);
    }
    assert!(held["w_m"].abs() > 1e-3, "the plate deflects: {:e}", held["w_m"]);
    // Each point carries a quarter of the 1 N load (symmetry and equilibrium; the points'
    // functions overlap, so the forces come from one least-squares solve): measured 1.8e-14 and
    // 5.0e-14 relative; bound 1e-13 (2×: round-off of the residual's sums).
    for name in ["R_a", "R_c"] {
        assert!((held[name] / 0.25 - 1.0).abs() < 1e-13, "{name} = {}", held[name]);
    }
    assert!(held["Rx_a"].abs() < 1e-13, "Rx_a = {:e}", held["Rx_a"]);
    for (k, bound) in [(1e6, 7e-12), (1e8, 4e-10)] {
        let sprung = plate(springs(k), true, &format!("spring{k}"));
        let shifted = sprung["w_m"] + 0.25 / k;
        let gap = (shifted / held["w_m"] - 1.0).abs();
        eprintln!("k = {k:e}: w_m {:e} + 0.25/k vs {:e}: {gap:.1e}", sprung["w_m"], held["w_m"]);
        assert!(gap < bound, "k = {k:e}: {shifted:e} vs {:e}", held["w_m"]);
    }
}

/// Nonlinear (300 N/m², a deflection of five thicknesses): the point supports still hold
/// exactly, and since a rigid translation changes nothing in the shell's response, the springs'
/// plate (each carrying 75 N by symmetry) is the point-supported one sunk by 75/k: measured
/// `w(k) + 75/k` 1.1e-16 and 5.6e-16 relative apart for k = 1e6 and 1e8 (Newton ends both at
/// round-off); bounds 2e-15, 6e-15. Without the shift the gaps are 1.5e-3 and 1.5e-5.
#[test]
fn a_nonlinear_plate_on_points_is_the_limit_of_stiff_springs() {
    let held = plate(fixed(), false, "fixed-nl");
    for name in ["w_a", "w_c"] {
        assert!(held[name].abs() < 1e-14, "{name} = {:e}", held[name]);
    }
    assert!(held["w_m"].abs() > 0.04, "a nonlinear deflection: {:e}", held["w_m"]);
    // A quarter of the 300 N each, to Newton's tolerance (measured 7.4e-12 relative; bound 7e-11).
    for name in ["R_a", "R_c"] {
        assert!((held[name] / 75.0 - 1.0).abs() < 7e-11, "{name} = {}", held[name]);
    }
    for (k, bound) in [(1e6, 2e-15), (1e8, 6e-15)] {
        let sprung = plate(springs(k), false, &format!("spring-nl{k}"));
        let gap = ((sprung["w_m"] + 75.0 / k) / held["w_m"] - 1.0).abs();
        eprintln!("nonlinear k = {k:e}: gap {gap:.1e}");
        assert!(gap < bound, "k = {k:e}: {gap:e}");
    }
}

/// Two point supports whose functions are the same ones (2 cm apart on a 12.5 cm mesh): the
/// second's combination, written in the equations, contains the first's eliminated DOF through
/// its link, and the first's link takes the second's eliminated equation (back substitution).
/// Every point stays held (measured ≤ 4e-19 m against a deflection of 8e-3 m; bound 1e-15) and
/// the five reactions, from one least-squares solve over their overlapping functions, balance
/// the 1 N load (measured 9.5e-15; bound 1e-13).
#[test]
fn neighbouring_point_supports_both_hold() {
    let mut d = plate_study(fixed(), true);
    d["points"]["e"] = json!({"uv": [0.32, 0.3]});
    d["supports"].as_array_mut().unwrap().push(json!({"type": "fixed", "at": "e", "components": ["z"]}));
    let outputs = d["outputs"].as_array_mut().unwrap();
    outputs.push(json!({"name": "w_e", "type": "displacement", "at": "e", "component": "z"}));
    for p in ["a", "b", "c", "d", "e"] {
        outputs.push(json!({"name": format!("R_{p}"), "type": "reaction", "at": p, "component": "z"}));
    }
    let loaded = study::parse(&d.to_string(), "points").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-points-pair-{}", std::process::id()));
    let v = runner::run(&loaded, &dir, &mut |_| {}).unwrap().steps.last().unwrap().values.clone();
    for name in ["w_a", "w_e", "w_c"] {
        assert!(v[name].abs() < 1e-15, "{name} = {:e}", v[name]);
    }
    assert!(v["w_m"].abs() > 1e-3, "{:e}", v["w_m"]);
    let total: f64 = ["a", "b", "c", "d", "e"].iter().map(|p| v[&format!("R_{p}")]).sum();
    assert!((total - 1.0).abs() < 1e-13, "Σ R = {total}");
}

/// A prescribed displacement still needs a control point at the point; clamped, pinned and
/// symmetry supports act on edges; admission counts the rigid motions point supports leave
/// with their combinations (three z-points and one point held in x, y leave the rotation
/// about z through it).
#[test]
fn point_supports_off_the_control_points_hold_zero_only() {
    let mut d: Value =
        serde_json::from_str(&std::fs::read_to_string("studies/plate_natural_curvature.json").unwrap()).unwrap();
    d["points"]["inner"] = json!({"uv": [0.4, 0.6]});
    d["supports"][2] = json!({"type": "displacement", "at": "inner", "component": "z", "value": 0.01});
    let e = study::parse(&d.to_string(), "t").expect_err("a prescribed displacement off a corner");
    assert!(e.errors.iter().any(|e| e.path == "/supports/2/at" && e.message.contains("fixed")), "{e}");
    d["supports"][2] = json!({"type": "pinned", "at": "inner"});
    let e = study::parse(&d.to_string(), "t").expect_err("pinned at a point");
    assert!(e.errors.iter().any(|e| e.path == "/supports/2/at" && e.message.contains("edge")), "{e}");
    d["supports"][2] = json!({"type": "fixed", "at": "inner", "components": ["z"]});
    study::parse(&d.to_string(), "t").expect("fixed at an interior point");
    let mut free = HOLDS.map(|(at, c)| json!({"type": "fixed", "at": at, "components": c}));
    free[1] = json!({"type": "fixed", "at": "b", "components": ["z"]});
    let mut p = plate_study(json!(free), true);
    p["supports"].as_array_mut().unwrap().truncate(3);
    let loaded = study::parse(&p.to_string(), "t").unwrap();
    let err = study::admission::admit(&loaded).expect_err("the rotation about z is free");
    assert!(err.errors.iter().any(|e| e.path == "/supports" && e.message.contains("rotation about z")), "{err}");
}

/// A cylinder (R = 1, L = 2, t = 0.01, E = 1, ν = 0.3) clamped at both rims under a pressure of
/// 1e-5 Pa, linear, on `model` with `[axial, circumferential]` elements: the radial
/// displacement near the rim (2 % and 5 % of the length in) and at mid-length, and the axial
/// displacement at 5 %.
fn clamped_cylinder(model: &str, elements: [usize; 2]) -> [f64; 4] {
    let mut outputs: Vec<Value> = ["near", "b", "mid"]
        .iter()
        .map(|p| json!({"name": p, "type": "displacement", "at": p, "component": "z"}))
        .collect();
    outputs.push(json!({"name": "axial", "type": "displacement", "at": "b", "component": "x"}));
    let d = json!({
        "name": "clamped_cylinder", "model": model,
        "geometry": {"type": "cylinder", "radius": 1.0, "length": 2.0},
        "discretization": {"degree": 3, "elements": elements},
        "material": {"young": 1.0, "poisson": 0.3, "thickness": 0.01},
        "points": {"near": {"uv": [0.02, 0.0]}, "b": {"uv": [0.05, 0.0]}, "mid": {"uv": [0.5, 0.0]}},
        "supports": [{"type": "clamped", "at": "u0"}, {"type": "clamped", "at": "u1"}],
        "loads": [{"type": "pressure", "value": 1e-5}],
        "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "solver": {"method": "stepping", "linear": true},
        "stability": {"eigenvalues": 0},
        "outputs": outputs
    });
    let loaded = study::parse(&d.to_string(), "cylinder").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-clamp-{model}-{}-{}", elements[1], std::process::id()));
    let v = runner::run(&loaded, &dir, &mut |_| {}).unwrap().steps.last().unwrap().values.clone();
    ["near", "b", "mid", "axial"].map(|p| v[p])
}

/// The patch model's clamped rim (each second-row function's normal displacement held at its
/// Greville point, the hoop and axial stretch free) against the model of revolution's exact
/// clamp, on the same 32 axial elements: the radial displacements differ by the patch's
/// circumferential discretization alone, the same 2.1e-6 relative at the rim's boundary layer
/// (2 % and 5 % in) as at mid-length with 32 circumferential elements (3.4e-5 with 16, rate 4),
/// and the axial displacement by 3.7e-11; bounds 10×, and a rim error within 10 % of the
/// mid-length one. (Holding the whole second row, as before on such rims, was 11 % off in the
/// axial displacement and 8e-4 at mid-length on this mesh, 3.1 % and 2e-4 on 128 elements.)
#[test]
fn a_clamped_cylinder_rim_holds_the_rotation_only() {
    let exact = clamped_cylinder("axisymmetric", [32, 16]);
    let patch = clamped_cylinder("patch", [32, 32]);
    let gaps: Vec<f64> = patch.iter().zip(&exact).map(|(a, b)| (a / b - 1.0).abs()).collect();
    eprintln!("clamped cylinder, patch 32×32 against revolution: {gaps:?}");
    assert!(gaps[..3].iter().all(|g| *g < 2.1e-5), "{gaps:?}");
    assert!(gaps[0] < 1.1 * gaps[2] && gaps[1] < 1.1 * gaps[2], "the rim adds its own error: {gaps:?}");
    assert!(gaps[3] < 4e-10, "axial {gaps:?}");
}

/// A point support in a symmetry-reduced model (a quarter plate on symmetry planes, held at one
/// interior point, nonlinear under 100 N/m²): the stability classes' DOF maps carry the link
/// too (their patterns, tangents and Gram matrices), the point stays held, and it carries the
/// quarter's whole load, 25 N (measured 1.1e-14 relative; bound 1e-12).
#[test]
fn a_point_support_holds_in_every_symmetry_class() {
    let d = json!({
        "name": "quarter_on_a_point",
        "geometry": {"type": "rectangle", "lx": 0.5, "ly": 0.5},
        "discretization": {"degree": 3, "elements": [8, 8]},
        "material": {"young": 1e6, "poisson": 0.3, "thickness": 0.01},
        "points": {"p": {"uv": [0.6, 0.6]}},
        "supports": [
            {"type": "symmetry", "at": "u0", "normal": "x"},
            {"type": "symmetry", "at": "v0", "normal": "y"},
            {"type": "fixed", "at": "p", "components": ["z"]}
        ],
        "loads": [{"type": "surface_load", "traction": [0.0, 0.0, -1.0]}],
        "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 100.0, "steps": 4},
        "stability": {"eigenvalues": 2},
        "outputs": [
            {"name": "w_p", "type": "displacement", "at": "p", "component": "z"},
            {"name": "R_p", "type": "reaction", "at": "p", "component": "z"}
        ]
    });
    let loaded = study::parse(&d.to_string(), "quarter").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-points-quarter-{}", std::process::id()));
    let run = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let last = run.steps.last().unwrap();
    assert!(last.values["w_p"].abs() < 1e-15, "{:e}", last.values["w_p"]);
    assert!((last.values["R_p"] / 25.0 - 1.0).abs() < 1e-12, "{}", last.values["R_p"]);
    let families = last.families.as_ref().expect("the symmetry classes are counted");
    assert_eq!(families.len(), 4, "{families:?}");
    assert!(families.values().all(|n| *n == 0), "{families:?}");
}
