//! Expression outputs (`{"type": "expression", "value": ...}`): functions of a state's other
//! outputs, their first values (`NAME_0`), the parameter and the constants, in `values` and
//! `rates` of every step and in both models.

#[path = "common/shipped.rs"]
mod shipped;

use serde_json::json;
use shipped::shipped;
use stimshell::shell::V3;
use stimshell::study::{self, runner};

fn run(d: &serde_json::Value, tag: &str) -> runner::RunSummary {
    let loaded = study::parse(&d.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-derived-{tag}-{}", std::process::id()));
    runner::run(&loaded, &dir, &mut |_| {}).unwrap()
}

/// On the roof: the energy per load factor and the deflection from the start, against the same
/// arithmetic on the recorded outputs at every step (to round-off), and the rate of the ratio
/// against the chain rule on the outputs' own rates (both central differences along the
/// tangent, O(h²) with h = 1e-4 ds: measured agreement 9.5e-10 relative at worst, asserted 1e-8).
#[test]
fn expressions_of_outputs_follow_their_values_and_rates() {
    let mut d = shipped("panel_snap_through.json");
    let outputs = d["outputs"].as_array_mut().unwrap();
    let names: Vec<String> = outputs.iter().map(|o| o["name"].as_str().unwrap().to_string()).collect();
    assert!(names.contains(&"w_center".to_string()) && names.contains(&"strain_energy".to_string()), "{names:?}");
    outputs.push(json!({"name": "energy_per_load", "type": "expression", "value": "strain_energy / p"}));
    outputs.push(json!({"name": "sag", "type": "expression", "value": "w_center - w_center_0 + scale"}));
    d["constants"] = json!({"scale": 0.5});
    d["continuation"]["max_steps"] = json!(6);
    let s = run(&d, "roof");
    let w0 = s.steps[0].values["w_center"];
    let mut checked = 0;
    for r in s.steps.iter().filter(|r| r.parameter != 0.0) {
        let (v, p) = (&r.values, r.parameter);
        let ratio = v["strain_energy"] / p;
        assert!((v["energy_per_load"] - ratio).abs() <= 1e-14 * ratio.abs(), "step {}", r.step);
        assert_eq!(v["sag"], v["w_center"] - w0 + 0.5);
        let (rates, Some(dp)) = (&r.rates, r.dp_ds) else { continue };
        if rates.is_empty() {
            continue;
        }
        let chain = rates["strain_energy"] / p - v["strain_energy"] * dp / (p * p);
        let got = rates["energy_per_load"];
        assert!((got - chain).abs() <= 1e-8 * chain.abs().max(1e-300), "step {}: {got} vs {chain}", r.step);
        assert!((rates["sag"] - rates["w_center"]).abs() <= 1e-8 * rates["w_center"].abs(), "step {}", r.step);
        checked += 1;
    }
    assert!(checked >= 4, "{checked} steps with rates");
}

/// The model of revolution evaluates them alike: the annulus' bending energy over t³ (its
/// bending stiffness scale) against the arithmetic on its recorded outputs.
#[test]
fn the_model_of_revolution_evaluates_expressions() {
    let mut d = shipped("annulus_critical_thickness.json");
    d["model"] = json!("axisymmetric");
    d["outputs"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "b3", "type": "expression", "value": "bending_energy / p^3"}));
    let s = run(&d, "rev");
    assert!(s.steps.len() > 3);
    for r in &s.steps {
        let want = r.values["bending_energy"] / r.parameter.powi(3);
        assert!((r.values["b3"] - want).abs() <= 1e-14 * want.abs(), "step {}: {} vs {want}", r.step, r.values["b3"]);
    }
}

/// An expression reads only measured outputs, their first values, p and the constants.
#[test]
fn expression_variables_are_checked() {
    let with = |value: &str| {
        let mut d = shipped("panel_snap_through.json");
        let o = d["outputs"].as_array_mut().unwrap();
        o.push(json!({"name": "a", "type": "expression", "value": "w_center * 2"}));
        o.push(json!({"name": "b", "type": "expression", "value": value}));
        let n = o.len() - 1;
        let err = study::parse(&d.to_string(), "v").expect_err("rejected");
        let path = format!("/outputs/{n}/value");
        assert!(err.errors.iter().any(|e| e.path == path && e.message.contains("unknown variable")), "{err}");
    };
    with("a + 1");
    with("height");
    with("w_center_1");
}

/// The cantilever strip rolled by an end moment M = p·2πEI/L into an arc of angle φ = 2πp
/// (exact elastica): the chord from root to tip turns by φ/2 = πp about the moment's axis, and
/// the tip section's chord across the width (along the axis) does not turn. At the targets
/// p = 0.25, 0.5, 0.75 on the shipped 32×1 mesh the chord is +2.9e-5, +1.1e-4, +2.6e-4 above πp,
/// converged (16 and 64 elements: +2.8e-5…+2.6e-4, within 4e-5 of it): the Koiter strip's own
/// deviation from the inextensible elastica, growing as p². Asserted 1e-3.
#[test]
fn a_rolled_strip_turns_its_chord_by_half_the_arc() {
    let mut d = shipped("cantilever_moment.json");
    d["points"]["root"] = json!({"uv": [0.0, 0.0]});
    d["points"]["edge"] = json!({"uv": [1.0, 1.0]});
    let o = d["outputs"].as_array_mut().unwrap();
    o.push(json!({"name": "chord", "type": "section_rotation", "between": ["root", "tip"], "axis": [0.0, -1.0, 0.0]}));
    o.push(json!({"name": "across", "type": "section_rotation", "between": ["tip", "edge"], "axis": [1.0, 0.0, 0.0]}));
    o.push(json!({"name": "chord_over_pi", "type": "expression", "value": "chord / PI"}));
    let s = run(&d, "strip");
    for r in s.steps.iter().filter(|r| r.kind == "target") {
        let p = r.parameter;
        assert!((r.values["chord_over_pi"] / p - 1.0).abs() < 1e-3, "p = {p}: {}", r.values["chord_over_pi"]);
        assert!(r.values["across"].abs() < 1e-9, "p = {p}: {}", r.values["across"]);
    }
    assert_eq!(s.steps.iter().filter(|r| r.kind == "target").count(), 3);
}

/// Reactions are the residual at the held DOFs, so they balance the loads exactly (the
/// internal forces of a discrete shell sum to zero along any translation, by the partition of
/// unity): on the Scordelis–Lo roof each diaphragm carries half the self-weight, 90 N/m² on the
/// area R·θ·L (the quadrature integrates it to 1e-13), and the axial corner nothing. Measured
/// 2.9e-13 relative (the solve's round-off); asserted at 1e-11. The linear study's reaction is
/// that of the linear residual R(0) + K₀u (the nonlinear one at the linear solution is 85 %
/// larger here).
#[test]
fn reactions_balance_the_roofs_self_weight() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/scordelis_lo.json");
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    doc["discretization"]["elements"] = serde_json::json!([8, 8]);
    doc["outputs"] = serde_json::json!([
        {"name": "rz0", "type": "reaction", "at": "u0", "component": "z"},
        {"name": "rz1", "type": "reaction", "at": "u1", "direction": [0.0, 0.0, 1.0]},
        {"name": "ry0", "type": "reaction", "at": "u0", "component": "y"},
        {"name": "rx_corner", "type": "reaction", "at": "corner", "component": "x"}
    ]);
    let loaded = stimshell::study::parse(&doc.to_string(), "roof").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-reactions-{}", std::process::id()));
    let s = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let v = &s.steps.last().unwrap().values;
    let weight = 90.0 * 25.0 * 80f64.to_radians() * 50.0;
    for name in ["rz0", "rz1"] {
        let err = (v[name] - weight / 2.0).abs() / weight;
        assert!(err < 1e-11, "{name} = {} vs {} ({err:e})", v[name], weight / 2.0);
    }
    // No horizontal load: the y reactions of one diaphragm cancel by symmetry; nothing axial.
    assert!(v["ry0"].abs() < 1e-11 * weight && v["rx_corner"].abs() < 1e-11 * weight, "{v:?}");
}

/// A clamped strip bent far (tip rotation about 50°) by a dead tip force: the clamp's reaction
/// is minus the applied force in every component along the whole nonlinear path, to the
/// solver's tolerance (measured ≤ 4.1e-11 relative over the steps; asserted at 4e-10). Its
/// moment about the clamp's centre balances the force at the tip edge's current centre (ν = 0
/// and a uniform edge load keep the tip edge straight, so its mean point is its midpoint):
/// M = −(x_tip − x₀) × F, measured ≤ 6.1e-10 relative; asserted at 6e-9.
#[test]
fn a_clamps_reaction_balances_a_large_deflection_tip_force() {
    let f = 2.0; // N/m on the 0.1 m tip edge: 0.2 N
    let doc = serde_json::json!({
        "name": "strip",
        "geometry": {"type": "rectangle", "lx": 1.0, "ly": 0.1},
        "discretization": {"degree": 3, "elements": [16, 1]},
        "material": {"young": 1.0e7, "poisson": 0.0, "thickness": 0.01},
        "supports": [{"type": "clamped", "at": "u0"}],
        "loads": [{"type": "edge_force", "at": "u1", "force": [0.0, 0.3 * f, f]}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 4},
        "points": {"tip": {"uv": [1.0, 0.5]}},
        "outputs": [
            {"name": "my", "type": "reaction_moment", "at": "u0", "about": [0.0, 0.05, 0.0], "axis": [0.0, 1.0, 0.0]},
            {"name": "mz", "type": "reaction_moment", "at": "u0", "about": [0.0, 0.05, 0.0], "axis": [0.0, 0.0, 1.0]},
            {"name": "tx", "type": "position", "at": "tip", "component": "x"},
            {"name": "ty", "type": "position", "at": "tip", "component": "y"},
            {"name": "tz", "type": "position", "at": "tip", "component": "z"},
            {"name": "rx", "type": "reaction", "at": "u0", "component": "x"},
            {"name": "ry", "type": "reaction", "at": "u0", "component": "y"},
            {"name": "rz", "type": "reaction", "at": "u0", "component": "z"},
            {"name": "w", "type": "displacement", "at": "tip", "component": "z"}
        ]
    });
    let loaded = stimshell::study::parse(&doc.to_string(), "strip").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-clamp-reaction-{}", std::process::id()));
    let s = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let last = &s.steps.last().unwrap().values;
    assert!(last["w"] > 0.5, "the tip deflects far: w = {}", last["w"]);
    for st in &s.steps {
        let lf = st.parameter;
        let want = [0.0, -0.3 * f * 0.1 * lf, -f * 0.1 * lf];
        for (k, name) in ["rx", "ry", "rz"].iter().enumerate() {
            let err = (st.values[*name] - want[k]).abs() / (f * 0.1);
            assert!(err < 4e-10, "λ {lf}: {name} = {} vs {}", st.values[*name], want[k]);
        }
        let arm = V3::new(st.values["tx"], st.values["ty"] - 0.05, st.values["tz"]);
        let force = V3::new(0.0, 0.3 * f * 0.1 * lf, f * 0.1 * lf);
        let want = -arm.cross(&force);
        let scale = 0.1 * f; // N·m: the tip force times the strip's length
        for (name, k) in [("my", 1), ("mz", 2)] {
            let err = (st.values[name] - want[k]).abs() / scale;
            assert!(err < 6e-9, "λ {lf}: {name} = {} vs {}", st.values[name], want[k]);
        }
    }
}
