//! Full natural forms and fibre families (stimuli `tensor` and `fibres`, directions at an angle
//! to the parameter lines): a natural twist k̄₁₂ rolls a narrow strip into a helicoid, a natural
//! shear twists a cylinder by the membrane solution γL/R, a single fibre family at a helix angle
//! twists it by its shear, and a balanced ±φ pair does not.

use serde_json::{json, Value};
use stimshell::model::ShellModel;
use stimshell::shell::V3;
use stimshell::study::{self, runner};

fn run(doc: &Value) -> runner::RunSummary {
    let loaded = study::parse(&doc.to_string(), "t").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-natural-{}-{}", doc["name"], std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    s
}

/// A strip (L = 1, w = 0.01, t = 0.001) with the natural twist k̄₁₂ = τ = 1/m: the inextensible
/// narrow strip's minimizer is the helicoid of twist τ (b₁₂ = τ for a section turning
/// right-handed about +x), so the tip section turns by τL = 1 rad. It is pinned at x = 0 (a
/// clamp would hold the slope w,x = τy the twist needs) and held against turning about y by a
/// z-spring on the centre line, which the helicoid does not move. The helicoid's metric is not
/// flat, so it stretches: the twist falls short by 2.1e-4 relative, uniformly along the strip,
/// the same on 16 and 32 elements and 16× larger at w = 0.02 (the w⁴ of that stretching, not the
/// mesh); asserted at 2e-3.
#[test]
fn a_natural_twist_rolls_a_strip_into_a_helicoid() {
    let s = run(&json!({
        "name": "twisted_strip",
        "geometry": {"type": "rectangle", "lx": 1.0, "ly": 0.01},
        "discretization": {"degree": 3, "elements": [16, 1]},
        "material": {"young": 1.0e6, "poisson": 0.3, "thickness": 0.001},
        "constants": {"tau": 0.0},
        "stimulus": {"type": "tensor", "curvature": [0.0, 0.0, "tau"]},
        "points": {"a": {"uv": [1.0, 0.0]}, "b": {"uv": [1.0, 1.0]}, "tip": {"uv": [1.0, 0.5]}},
        "supports": [
            {"type": "pinned", "at": "u0"},
            {"type": "spring", "at": "tip", "stiffness": 1.0, "components": ["z"]}
        ],
        "parameter": {"name": "tau", "path": "/constants/tau", "start": 0.0, "end": 1.0, "steps": 4},
        "outputs": [{"name": "turn", "type": "section_rotation", "between": ["a", "b"], "axis": [1.0, 0.0, 0.0]}]
    }));
    let turn = s.steps.last().unwrap().values["turn"];
    assert!((turn - 1.0).abs() < 2e-3, "tip section turned by {turn} rad, helicoid τL = 1");
}

/// A cylinder (R = 1, L = 2, t = 0.01, axis x) pinned at x = 0 with the `stimulus` given; the
/// rotation (rad, about +x) of a chord of its free end and the sign `s` that turns a frame
/// shear into a rotation: `d₂ = a₃ × d₁` is `s e_φ` (e_φ right-handed about +x).
fn twisted_cylinder(name: &str, stimulus: Value) -> (f64, f64) {
    let doc = json!({
        "name": name,
        "geometry": {"type": "cylinder", "radius": 1.0, "length": 2.0},
        "discretization": {"degree": 3, "elements": [8, 16]},
        "material": {"young": 1.0e6, "poisson": 0.3, "thickness": 0.01},
        "constants": {"g": 0.0},
        "stimulus": stimulus,
        "points": {"a": {"uv": [1.0, 0.0]}, "b": {"uv": [1.0, 0.25]}},
        "supports": [{"type": "pinned", "at": "u0"}],
        "parameter": {"name": "g", "path": "/constants/g", "start": 0.0, "end": 1.0, "steps": 2},
        "outputs": [{"name": "turn", "type": "section_rotation", "between": ["a", "b"], "axis": [1.0, 0.0, 0.0]}]
    });
    let loaded = study::parse(&doc.to_string(), "t").unwrap();
    let m = ShellModel::new(&loaded.study, 1.0, None).unwrap();
    let p = &m.mesh.points[0];
    let radial = V3::new(0.0, p.x[1], p.x[2]).normalize();
    let e_phi = V3::x().cross(&radial);
    let d1 = p.reference.frame.a[0].normalize();
    let sign = p.reference.normal.cross(&d1).dot(&e_phi).signum();
    (run(&doc).steps.last().unwrap().values["turn"], sign)
}

/// A uniform natural shear ā₁₂ = γ between the axis and the hoop direction is compatible with a
/// twist of rate γ/R: the free end turns by γL/R (γ = 1e-3, 2e-3 rad). The twisted cylinder
/// bends (b₁₂ = γ/R against b̄₁₂ = 0) and stretches at O(γ²): measured 4.4e-7 relative; asserted
/// at 4e-6.
#[test]
fn a_natural_shear_twists_a_cylinder_by_the_membrane_solution() {
    let gamma = 1e-3;
    let (turn, sign) = twisted_cylinder(
        "sheared_cylinder",
        json!({"type": "tensor", "direction": "u", "metric": [1.0, 1.0, "0.001*g"]}),
    );
    let want = sign * gamma * 2.0 / 1.0;
    let dev = (turn - want).abs() / want.abs();
    assert!(dev < 4e-6, "end turned by {turn}, membrane solution {want} ({dev:e})");
}

/// One fibre family at 30° to the axis with natural stretch λ̄ = 1.001 has the frame shear
/// ā₁₂ = (λ̄² − 1) cos 30° sin 30° (and axial and hoop strains, which a cylinder takes without
/// twist), so its end turns by ā₁₂ L/R; the balanced pair ±30° turns it by nothing but round-off
/// (measured exactly 0, by the mirror symmetry of the pair, against 1.7e-3 rad for one family).
/// One family: measured 4.9e-4 relative (the bending of its hoop strain against b̄ = B);
/// asserted at 5e-3.
#[test]
fn a_fibre_family_at_a_helix_angle_twists_and_a_balanced_pair_does_not() {
    let fam = |deg: f64| json!({"direction": {"from": "u", "angle_deg": deg}, "stretch": "1 + 0.001*g"});
    let (one, sign) = twisted_cylinder("one_family", json!({"type": "fibres", "families": [fam(30.0)]}));
    let lam: f64 = 1.001;
    let shear = (lam * lam - 1.0) * 30f64.to_radians().cos() * 30f64.to_radians().sin();
    let want = sign * shear * 2.0;
    let dev = (one - want).abs() / want.abs();
    assert!(dev < 5e-3, "one family: end turned by {one}, membrane solution {want} ({dev:e})");
    let (pair, _) = twisted_cylinder("balanced", json!({"type": "fibres", "families": [fam(30.0), fam(-30.0)]}));
    assert!(pair.abs() < 1e-6 * want.abs(), "a balanced pair turned the end by {pair}");
}
