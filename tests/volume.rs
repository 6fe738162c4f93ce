//! The `volume` output, ⅓∮(x − x₀)·a₃ dA over the current surface: a closed sphere's volume,
//! a cap's above its base plane, and the volume of a pressurized sphere against its uniform
//! membrane contraction, in both models.

#[path = "common/shipped.rs"]
mod shipped;

use serde_json::json;
use shipped::shipped;
use std::f64::consts::PI;
use stimshell::study::{self, runner};

/// The sphere study (R = 1, t = 0.01, E = 1, ν = 0.3) on `model` and `elements`, under the
/// external pressure `p_end` (one step), with the volume about `origin` as an output.
fn sphere(model: &str, elements: [usize; 2], polar_deg: f64, p_end: f64, origin: [f64; 3]) -> runner::RunSummary {
    let mut d = shipped("sphere_external_pressure.json");
    d["model"] = json!(model);
    d["geometry"]["polar_angle_deg"] = json!(polar_deg);
    d["discretization"]["elements"] = json!(elements);
    d["parameter"]["end"] = json!(p_end);
    d["parameter"]["steps"] = json!(1);
    d["solver"] = json!({"method": "stepping"});
    d["stability"] = json!({"eigenvalues": 0});
    d["outputs"].as_array_mut().unwrap().push(json!({"name": "V", "type": "volume", "origin": origin}));
    if polar_deg < 180.0 {
        d["supports"] = json!([{"type": "clamped", "at": "u1"}]);
    }
    let loaded = study::parse(&d.to_string(), "volume").unwrap_or_else(|e| panic!("{e}"));
    let tag = format!("{model}-{}-{}-{polar_deg}-{p_end}", elements[0], elements[1]);
    let dir = std::env::temp_dir().join(format!("stimshell-volume-{tag}-{}", std::process::id()));
    runner::run(&loaded, &dir, &mut |_| {}).unwrap()
}

/// The exact NURBS sphere: only quadrature errs, measured +5.4e-11 on 8×16 patch elements and
/// +1.7e-13 on 16 meridian elements (both models) and 16×32, about an origin off the centre.
#[test]
fn a_closed_sphere_encloses_four_thirds_pi() {
    for (model, elements, tol) in
        [("axisymmetric", [16, 32], 2e-12), ("patch", [8, 16], 5e-10), ("patch", [16, 32], 2e-12)]
    {
        let s = sphere(model, elements, 180.0, 1e-9, [0.3, -0.2, 0.1]);
        let v = s.steps[0].values["V"];
        let error = v / (4.0 * PI / 3.0) - 1.0;
        assert!(error.abs() < tol, "{model} {elements:?}: V = {v} ({error:+.2e})");
    }
}

/// Under external pressure p the closed sphere contracts uniformly by w = pR²(1 − ν)/(2Et)
/// (membrane solution). On the model of revolution (which holds its rigid motion at the south
/// pole, so the equator moves radially by the contraction alone) its volume against
/// 4π(R − w)³/3 from the equator's displacement (measured −3.1e-11), and that displacement
/// against w (p = 1e-5, a twelfth of the buckling pressure: w/R = 3.5e-4, and the linear
/// membrane solution is off by O(w/R); measured −1.8e-4). The patch model's volume against the
/// model of revolution's (its equator point also translates with its supports; measured 2.8e-9).
#[test]
fn a_pressurized_sphere_loses_the_volume_of_its_contraction() {
    let w = 1e-5 * 0.7 / (2.0 * 0.01);
    let end = |model: &str| sphere(model, [16, 32], 180.0, 1e-5, [0.0, 0.0, 0.0]).steps.pop().unwrap();
    let rev = end("axisymmetric");
    let (v, radial) = (rev.values["V"], rev.values["w_equator"]);
    let uniform = 4.0 * PI / 3.0 * (1.0 + radial).powi(3);
    assert!((v / uniform - 1.0).abs() < 3e-10, "{v} vs {uniform}");
    assert!((-radial / w - 1.0).abs() < 2e-3, "{radial} vs {w}");
    let patch = end("patch").values["V"];
    assert!((patch / v - 1.0).abs() < 3e-8, "patch {patch} vs revolution {v}");
}

/// A 60° cap (height h = R/2) with the origin on its base plane: πh²(3R − h)/3 (measured
/// +2e-16 and +8.7e-15).
#[test]
fn a_cap_encloses_its_segment_above_the_base_plane() {
    let exact = PI * 0.25 * 2.5 / 3.0;
    for (model, elements) in [("axisymmetric", [16, 32]), ("patch", [16, 32])] {
        let s = sphere(model, elements, 60.0, 1e-9, [0.0, 0.0, 0.5]);
        let v = s.steps[0].values["V"];
        assert!((v / exact - 1.0).abs() < 2e-12, "{model}: {v} vs {exact}");
    }
}
