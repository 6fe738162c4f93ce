//! Study files: strict parsing, errors that name the field path and the reason.

use stimshell::study;

const GOOD: &str = r#"{
  "name": "ok",
  "geometry": {"type": "rectangle", "lx": 1.0, "ly": 1.0},
  "discretization": {"degree": 3, "elements": [2, 2]},
  "material": {"young": 1.0, "poisson": 0.3, "thickness": 0.01},
  "points": {"c": {"uv": [0.0, 0.0]}},
  "supports": [{"type": "clamped", "at": "u0"}],
  "loads": [{"type": "point_force", "at": "c", "force": [0, 0, 1]}],
  "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 2},
  "outputs": [{"name": "w", "type": "displacement", "at": "c", "component": "z"}]
}"#;

/// The GOOD study with one JSON pointer replaced (or removed when `value` is None).
fn variant(pointer: &str, value: Option<serde_json::Value>) -> String {
    let mut doc: serde_json::Value = serde_json::from_str(GOOD).unwrap();
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    let p = if parent.is_empty() { &mut doc } else { doc.pointer_mut(parent).unwrap() };
    match (p, value) {
        (serde_json::Value::Object(m), Some(v)) => {
            m.insert(key.to_string(), v);
        }
        (serde_json::Value::Object(m), None) => {
            m.remove(key);
        }
        (serde_json::Value::Array(a), Some(v)) => a[key.parse::<usize>().unwrap()] = v,
        _ => panic!("bad pointer"),
    }
    doc.to_string()
}

/// Parses and expects an error at `path` whose message contains `needle`.
fn expect_error(text: &str, path: &str, needle: &str) {
    let err = study::parse(text, "t").expect_err("should be rejected");
    assert!(
        err.errors.iter().any(|e| e.path == path && e.message.contains(needle)),
        "expected error at {path} containing {needle:?}, got:\n{err}"
    );
}

#[test]
fn a_good_study_parses() {
    let l = study::parse(GOOD, "t").unwrap();
    assert_eq!(l.study.name, "ok");
    assert_eq!(l.study.solver.max_iterations, 30);
}

#[test]
fn unknown_fields_are_errors_with_their_path() {
    expect_error(&variant("/material/youngs", Some(1.0.into())), "/material/youngs", "unknown field `youngs`");
    expect_error(&variant("/geometry/radius", Some(1.0.into())), "/geometry/radius", "unknown field `radius`");
    expect_error(&variant("/bogus", Some(1.0.into())), "/bogus", "unknown field `bogus`");
    expect_error(&variant("/supports/0/extra", Some(1.0.into())), "/supports/0/extra", "unknown field `extra`");
    let out = variant("/outputs/0", Some(serde_json::json!({"name": "w", "type": "mean_curvature", "at": "c"})));
    expect_error(&out, "/outputs/0/at", "unknown field `at`");
}

#[test]
fn type_errors_name_the_field() {
    expect_error(&variant("/material/poisson", Some("high".into())), "/material/poisson", "must be a number");
    expect_error(&variant("/discretization/elements", Some(serde_json::json!([2]))), "/discretization/elements", "");
    expect_error(&variant("/name", None), "", "missing field `name`");
}

#[test]
fn ranges_are_checked_with_the_reason() {
    expect_error(&variant("/material/poisson", Some(0.7.into())), "/material/poisson", "(-1, 0.5]");
    expect_error(&variant("/material/thickness", Some((-0.1).into())), "/material/thickness", "positive");
    expect_error(&variant("/discretization/degree", Some(1.into())), "/discretization/degree", "C¹");
    expect_error(&variant("/parameter/steps", Some(0.into())), "/parameter/steps", "1 to 100000");
    expect_error(&variant("/solver", Some(serde_json::json!({"tolerance": 0.5}))), "/solver/tolerance", "(0, 1e-2]");
    let pt = variant("/points/c", Some(serde_json::json!({"uv": [1.5, 0.0]})));
    expect_error(&pt, "/points/c/uv/0", "[0, 1]");
}

#[test]
fn references_between_sections_are_checked() {
    expect_error(&variant("/supports/0/at", Some("u7".into())), "/supports/0/at", "neither an edge");
    let interior: serde_json::Value =
        serde_json::from_str(&variant("/points/c", Some(serde_json::json!({"uv": [0.5, 0.5]})))).unwrap();
    let mut doc = interior;
    // Zero held anywhere (tests/point_supports.rs); a prescribed value needs a corner.
    doc["supports"][0] = serde_json::json!({"type": "fixed", "at": "c", "components": ["z"]});
    study::parse(&doc.to_string(), "t").expect("fixed at an interior point");
    doc["supports"][0] = serde_json::json!({"type": "displacement", "at": "c", "component": "z", "value": 0.1});
    expect_error(&doc.to_string(), "/supports/0/at", "corners");
    expect_error(&variant("/outputs/0/at", Some("nowhere".into())), "/outputs/0/at", "unknown point");
    let mut cyl: serde_json::Value = serde_json::from_str(&variant(
        "/geometry",
        Some(serde_json::json!({"type": "cylinder", "radius": 1.0, "length": 2.0})),
    ))
    .unwrap();
    cyl["supports"][0]["at"] = "v0".into();
    expect_error(&cyl.to_string(), "/supports/0/at", "closed");
}

#[test]
fn parameter_paths() {
    let mut thickness: serde_json::Value =
        serde_json::from_str(&variant("/parameter/path", Some("/material/thickness".into()))).unwrap();
    thickness["parameter"]["start"] = 0.01.into();
    thickness["parameter"]["end"] = 0.02.into();
    assert!(study::parse(&thickness.to_string(), "t").is_ok());
    expect_error(&variant("/parameter/path", Some("/material/nothing".into())), "/parameter/path", "JSON pointer");
    expect_error(&variant("/parameter/path", Some("/geometry/lx".into())), "/parameter/path", "cannot be stepped");
    expect_error(&variant("/parameter/path", Some("/name".into())), "/parameter/path", "not a number");
}

#[test]
fn expressions_are_compiled_and_unknown_variables_named() {
    let stim = |c: &str| variant("/stimulus", Some(serde_json::json!({"type": "isotropic", "curvature": c})));
    assert!(study::parse(&stim("0.5*(1 + x^2) - sin(theta)"), "t").is_ok());
    expect_error(&stim("2*kappa"), "/stimulus/curvature", "unknown variable `kappa`");
    expect_error(&stim("2*(x"), "/stimulus/curvature", "cannot parse");
    // `e` is Euler's number inside expressions: a constant named so would be shadowed silently.
    let shadow = variant("/constants", Some(serde_json::json!({"e": 0.1})));
    expect_error(&shadow, "/constants/e", "built-in");
}

/// The GOOD study with several pointers replaced.
fn edited(edits: &[(&str, serde_json::Value)]) -> String {
    let mut doc: serde_json::Value = serde_json::from_str(GOOD).unwrap();
    for (p, v) in edits {
        let (parent, key) = p.rsplit_once('/').unwrap();
        doc.pointer_mut(parent).unwrap()[key] = v.clone();
    }
    doc.to_string()
}

#[test]
fn every_bad_variant_names_its_path_and_what_is_accepted() {
    use serde_json::json;
    let moment = json!({"type": "edge_moment", "at": "u1", "moment": 1.0, "axis": [0, 0, 0]});
    let cases: Vec<(String, &str, &str)> = vec![
        (
            variant("/solver", Some(json!({"method": "foo"}))),
            "/solver/method",
            "must be one of \"continuation\", \"stepping\", got \"foo\"",
        ),
        (variant("/discretization/degree", Some(7.into())), "/discretization/degree", "must be 2 to 5"),
        (variant("/discretization/degree", Some((-1).into())), "/discretization/degree", "an integer 2 to 5"),
        (variant("/discretization/degree", Some(2.5.into())), "/discretization/degree", "an integer 2 to 5"),
        (variant("/discretization/elements", Some(json!([0, 2]))), "/discretization/elements/0", "1 to 4096"),
        (variant("/discretization/elements", Some(json!([2]))), "/discretization/elements", "a list of 2 elements"),
        (variant("/discretization/quadrature", Some(11.into())), "/discretization/quadrature", "1 to 10"),
        (variant("/parameter/steps", Some((-3).into())), "/parameter/steps", "an integer 1 to 100000"),
        (variant("/solver", Some(json!({"max_step_cuts": 41}))), "/solver/max_step_cuts", "0 to 40"),
        (variant("/solver", Some(json!({"max_iterations": 0}))), "/solver/max_iterations", "1 or more"),
        (variant("/stability", Some(json!({"eigenvalues": 51}))), "/stability/eigenvalues", "0 to 50"),
        (variant("/stability", Some(json!({"linear_buckling": 99}))), "/stability/linear_buckling", "0 to 50"),
        (variant("/material/poisson", Some(true.into())), "/material/poisson", "must be a number, got boolean"),
        (variant("/material/young", Some(0.into())), "/material/young", "positive finite number"),
        (variant("/geometry/type", Some("blob".into())), "/geometry/type", "\"rectangle\", \"cylindrical_panel\""),
        (variant("/geometry/type", None), "/geometry", "the geometry type, one of \"rectangle\""),
        (
            variant("/geometry", Some(json!([1, 2]))),
            "/geometry",
            "must be an object {\"type\": ..., ...} with `type` one of",
        ),
        (variant("/supports/0/type", Some("glue".into())), "/supports/0/type", "\"clamped\", \"pinned\", \"fixed\""),
        (
            variant("/supports/0", Some(json!({"type": "fixed", "at": "u0", "components": ["w"]}))),
            "/supports/0/components/0",
            "must be one of \"x\", \"y\", \"z\", got \"w\"",
        ),
        (variant("/supports/0/at", Some("c".into())), "/supports/0/at", "must be an edge (u0, u1, v0, v1)"),
        (variant("/loads/0/type", Some("push".into())), "/loads/0/type", "\"point_force\", \"surface_load\""),
        (variant("/loads/0/at", Some("u0".into())), "/loads/0/at", "must be a named point"),
        (variant("/loads/0/force", Some(json!([0, 0]))), "/loads/0/force", "a list of 3 elements"),
        (variant("/loads/0", Some(moment)), "/loads/0/axis", "non-zero vector [x, y, z]"),
        (variant("/outputs/0/type", Some("speed".into())), "/outputs/0/type", "\"displacement\", \"position\""),
        (variant("/outputs/0/name", Some(3.into())), "/outputs/0/name", "must be a string, got 3"),
        (
            variant(
                "/outputs/0",
                Some(json!({"name": "w", "type": "displacement", "at": "c", "direction": [0, 0, 0]})),
            ),
            "/outputs/0/direction",
            "non-zero vector [x, y, z]",
        ),
        (variant("/outputs/0/at", Some("nowhere".into())), "/outputs/0/at", "defined: c"),
        (
            variant("/stimulus", Some(json!({"type": "isotropic", "curvature": true}))),
            "/stimulus/curvature",
            "must be a number or an expression string, got true",
        ),
        (
            variant("/stimulus", Some(json!({"type": "orthotropic", "direction": [1, 2]}))),
            "/stimulus/direction",
            "must be \"u\", \"v\", a vector [x, y, z] of numbers or {\"from\"",
        ),
        (
            variant("/stimulus", Some(json!({"type": "orthotropic", "direction": "w"}))),
            "/stimulus/direction",
            "must be \"u\", \"v\", a vector [x, y, z] of numbers or {\"from\"",
        ),
        (
            variant("/stimulus", Some(json!({"type": "orthotropic", "direction": [0, 0, 0]}))),
            "/stimulus/direction",
            "non-zero vector [x, y, z]",
        ),
        (
            variant("/stimulus", Some(json!({"type": "isotropic", "density_ratio": [1]}))),
            "/stimulus/density_ratio",
            "must be \"one\", \"growth\", a number or an expression string",
        ),
        (
            variant("/stimulus", Some(json!({"type": "isotropic", "curvature": "1/0"}))),
            "/stimulus/curvature",
            "expression \"1/0\" is not a finite number",
        ),
        (
            variant("/parameter/path", Some("/geometry/lx".into())),
            "/parameter/path",
            "\"load_factor\" or a JSON pointer",
        ),
        (variant("/parameter/min", Some(0.5.into())), "/parameter/min", "must contain start and end"),
        (variant("/points/c/uv", Some(json!([0.0, -1.0]))), "/points/c/uv/1", "[0, 1]"),
        (variant("/constants", Some(json!({"2k": 1.0}))), "/constants/2k", "identifier"),
        (variant("/material/layers", Some(json!([]))), "/material", "either `young` and `thickness`"),
        (
            variant("/critical_curve", Some(json!({"path": "/geometry/lx", "values": [1]}))),
            "/critical_curve/path",
            "JSON pointer to a number",
        ),
        (variant("/continuation", Some(json!({"ds": -1}))), "/continuation/ds", "positive finite number"),
        (variant("/continuation", Some(json!({"max_steps": 0}))), "/continuation/max_steps", "1 or more"),
    ];
    for (text, path, needle) in &cases {
        expect_error(text, path, needle);
    }
}

#[test]
fn duplicate_keys_and_non_objects_are_refused() {
    let dup = GOOD.replace("\"poisson\": 0.3", "\"poisson\": 0.3, \"poisson\": 0.7");
    expect_error(&dup, "/material/poisson", "duplicate key `poisson`");
    let deep = GOOD.replace("\"force\": [0, 0, 1]", "\"force\": [0, 0, 1], \"at\": \"c\"");
    expect_error(&deep, "/loads/0/at", "duplicate key `at`");
    for doc in ["[1, 2]", "3", "\"study\"", "null"] {
        expect_error(doc, "", "not a study: the document must be a JSON object");
    }
    expect_error("{\"name\": ", "", "not valid JSON");
}

#[test]
fn parameter_values_are_validated_at_their_pointer() {
    use serde_json::json;
    let thickness = |start: f64, end: f64| {
        edited(&[
            ("/parameter/path", json!("/material/thickness")),
            ("/parameter/start", json!(start)),
            ("/parameter/end", json!(end)),
        ])
    };
    assert!(study::parse(&thickness(0.1, 0.01), "t").is_ok());
    expect_error(
        &thickness(0.1, -0.05),
        "/parameter/end",
        "-0.05 puts /material/thickness outside its range: must be a positive finite number",
    );
    let poisson = edited(&[
        ("/parameter/path", json!("/material/poisson")),
        ("/parameter/start", json!(0.3)),
        ("/parameter/end", json!(0.6)),
    ]);
    expect_error(&poisson, "/parameter/end", "0.6 puts /material/poisson outside its range: must be in (-1, 0.5]");
    let targets = edited(&[
        ("/parameter/path", json!("/material/poisson")),
        ("/parameter/start", json!(0.0)),
        ("/parameter/end", json!(0.4)),
        ("/parameter/max", json!(0.5)),
    ]);
    let mut t: serde_json::Value = serde_json::from_str(&targets).unwrap();
    t["parameter"]["targets"] = json!([0.2, -1.5]);
    expect_error(&t.to_string(), "/parameter/targets/1", "-1.5 puts /material/poisson outside its range");
    t["parameter"]["targets"] = json!([0.2]);
    t["parameter"]["min"] = json!(-2.0);
    expect_error(&t.to_string(), "/parameter/min", "-2 puts /material/poisson outside its range");
    // The critical curve's values at its own pointer.
    let mut cc: serde_json::Value = serde_json::from_str(GOOD).unwrap();
    cc["critical_curve"] = json!({"path": "/material/thickness", "values": [0.01, 0.0]});
    expect_error(&cc.to_string(), "/critical_curve/values/1", "0 puts /material/thickness outside its range");
}

#[test]
fn with_value_validates_the_substituted_study() {
    let l = study::parse(GOOD, "t").unwrap();
    let ok = study::with_value(&l.json, "/material/thickness", 0.02).unwrap();
    assert_eq!(ok.material.thickness, Some(0.02));
    let e = study::with_value(&l.json, "/material/thickness", -0.05).unwrap_err();
    assert_eq!(e.path, "/material/thickness");
    assert!(
        e.message.contains("-0.05 puts /material/thickness outside its range: must be a positive finite number"),
        "{e:?}"
    );
    let e = study::with_value(&l.json, "/material/poisson", 0.6).unwrap_err();
    assert!(e.message.contains("(-1, 0.5]"), "{e:?}");
    let e = study::with_value(&l.json, "/material/young", f64::NAN).unwrap_err();
    assert_eq!(e.path, "/material/young");
    let e = study::with_value(&l.json, "/material/nothing", 1.0).unwrap_err();
    assert_eq!(e.path, "/parameter/path");
}

#[test]
fn plies_are_checked_ply_by_ply_and_exclude_the_other_section_kinds() {
    let ply =
        serde_json::json!({"thickness": 0.01, "young_1": 25.0, "young_2": 1.0, "shear_12": 0.5, "poisson_12": 0.25});
    let laminate = serde_json::json!({"plies": [ply.clone(), ply.clone()]});
    let good = variant("/material", Some(laminate.clone()));
    study::parse(&good, "t").expect("a laminate parses");
    let mut with_poisson = laminate.clone();
    with_poisson["poisson"] = 0.3.into();
    expect_error(&variant("/material", Some(with_poisson)), "/material/poisson", "not with `plies`");
    let mut bad = laminate.clone();
    bad["plies"][1]["poisson_12"] = 5.5.into(); // √(E₁/E₂) = 5
    expect_error(&variant("/material", Some(bad)), "/material/plies/1/poisson_12", "ν₁₂ν₂₁ < 1");
    let mut bad = laminate.clone();
    bad["plies"][0]["shear_12"] = (-1.0).into();
    expect_error(&variant("/material", Some(bad)), "/material/plies/0/shear_12", "");
    let mut bad = laminate.clone();
    bad["plies"][0]["angle"] = 30.0.into();
    expect_error(&variant("/material", Some(bad)), "/material/plies/0/angle", "unknown field `angle`");
    let mut bad = laminate.clone();
    bad["direction"] = serde_json::json!([0.0, 0.0, 1.0]);
    // A direction normal to the flat plate parses, but admission (before any work) finds that
    // it has no tangential part.
    let loaded = study::parse(&variant("/material", Some(bad)), "t").unwrap();
    let err = study::admission::admit(&loaded).expect_err("admission rejects it");
    assert!(
        err.errors.iter().any(|e| e.path == "/material/direction" && e.message.contains("no tangential part")),
        "{err}"
    );
    let homogeneous = serde_json::json!({"young": 1.0, "poisson": 0.3, "thickness": 0.01, "direction": "u"});
    expect_error(&variant("/material", Some(homogeneous)), "/material/direction", "only with `plies`");
    let no_poisson = serde_json::json!({"young": 1.0, "thickness": 0.01});
    expect_error(&variant("/material", Some(no_poisson)), "/material/poisson", "missing");
}

#[test]
fn a_surface_material_takes_two_dimensional_moduli_only() {
    let surface = serde_json::json!({"surface": {"bending": 1.0, "gaussian": 2.0, "area": 10.0, "shear": 3.0}});
    study::parse(&variant("/material", Some(surface.clone())), "t").expect("a surface material parses");
    let mut bad = surface.clone();
    bad["thickness"] = 0.01.into();
    expect_error(&variant("/material", Some(bad)), "/material/thickness", "not with `surface`");
    let mut bad = surface.clone();
    bad["surface"]["bending"] = 0.0.into();
    expect_error(&variant("/material", Some(bad)), "/material/surface/bending", "positive");
    let mut bad = surface.clone();
    bad["surface"]["young"] = 5.0.into();
    expect_error(&variant("/material", Some(bad)), "/material/surface/area", "one pair");
    let young = serde_json::json!({"surface": {"bending": 1.0, "young": 10.0, "poisson": 1.0}});
    expect_error(&variant("/material", Some(young)), "/material/surface/poisson", "(-1, 1)");
    let mut bad = surface.clone();
    bad["surface"]["spontaneous_curvature"] = 1.0.into();
    bad["surface"]["sphere_curvature"] = 1.0.into();
    expect_error(&variant("/material", Some(bad)), "/material/surface/sphere_curvature", "not both");
    // A stimulus's natural curvature has no Koiter bending to act on.
    let mut doc: serde_json::Value = serde_json::from_str(&variant("/material", Some(surface))).unwrap();
    doc["stimulus"] = serde_json::json!({"type": "isotropic", "stretch": 1.1, "curvature": 0.5});
    expect_error(&doc.to_string(), "/stimulus/curvature", "spontaneous_curvature");
    doc["stimulus"]["curvature"] = 0.0.into();
    study::parse(&doc.to_string(), "t").expect("growth of a surface material parses");
}

#[test]
fn reactions_need_an_edge_or_a_corner_and_one_direction() {
    let out = |v: serde_json::Value| variant("/outputs/0", Some(v));
    study::parse(&out(serde_json::json!({"name": "r", "type": "reaction", "at": "u0", "component": "z"})), "t")
        .expect("an edge's reaction");
    study::parse(&out(serde_json::json!({"name": "r", "type": "reaction", "at": "c", "direction": [0, 0, 1]})), "t")
        .expect("a corner's reaction");
    let mut doc: serde_json::Value = serde_json::from_str(GOOD).unwrap();
    doc["points"]["m"] = serde_json::json!({"uv": [0.5, 0.5]});
    doc["outputs"][0] = serde_json::json!({"name": "r", "type": "reaction", "at": "m", "component": "z"});
    expect_error(&doc.to_string(), "/outputs/0/at", "needs a patch corner");
    let both =
        out(serde_json::json!({"name": "r", "type": "reaction", "at": "u1", "component": "z", "direction": [0, 0, 1]}));
    expect_error(&both, "/outputs/0", "exactly one of");
    expect_error(
        &out(serde_json::json!({"name": "r", "type": "reaction", "at": "nowhere", "component": "z"})),
        "/outputs/0/at",
        "unknown point",
    );
}

#[test]
fn fibre_and_tensor_stimuli_are_checked_at_their_fields() {
    let stim = |v: serde_json::Value| variant("/stimulus", Some(v));
    let fam = serde_json::json!({"direction": {"from": "u", "angle_deg": "30 + 10*v"}, "stretch": 1.01});
    study::parse(&stim(serde_json::json!({"type": "fibres", "families": [fam]})), "t").expect("a helix family");
    expect_error(&stim(serde_json::json!({"type": "fibres", "families": []})), "/stimulus/families", "at least one");
    let bad_from = serde_json::json!({"direction": {"from": "w", "angle_deg": 30}, "stretch": 1.01});
    expect_error(
        &stim(serde_json::json!({"type": "fibres", "families": [bad_from]})),
        "/stimulus/families/0/direction",
        "from",
    );
    let bad_angle = serde_json::json!({"direction": {"from": "u", "angle_deg": "nope*2"}, "stretch": 1.01});
    expect_error(
        &stim(serde_json::json!({"type": "fibres", "families": [bad_angle]})),
        "/stimulus/families/0/direction/angle_deg",
        "unknown variable",
    );
    // A metric that is not positive definite is found at admission, before any work.
    let loaded = study::parse(&stim(serde_json::json!({"type": "tensor", "metric": [1.0, 1.0, 1.5]})), "t").unwrap();
    let err = study::admission::admit(&loaded).expect_err("an indefinite natural metric");
    assert!(err.errors.iter().any(|e| e.path == "/stimulus" && e.message.contains("not positive definite")), "{err}");
}

#[test]
fn slit_annuli_off_crown_panels_and_sphere_patches_parse_and_are_checked() {
    let geo = |v: serde_json::Value| variant("/geometry", Some(v));
    for g in [
        serde_json::json!({"type": "annulus", "inner": 0.2, "outer": 1.0, "angle_deg": 360.0, "slit": true}),
        serde_json::json!({"type": "cylindrical_panel", "radius": 1.0, "length": 2.0, "angle_deg": 60.0, "from_deg": 10.0}),
        serde_json::json!({"type": "spherical_patch", "radius": 1.0, "polar_deg": [20.0, 80.0], "azimuth_deg": [0.0, 90.0]}),
    ] {
        study::parse(&geo(g.clone()), "t").unwrap_or_else(|e| panic!("{g}: {e}"));
    }
    expect_error(
        &geo(serde_json::json!({"type": "annulus", "inner": 0.2, "outer": 1.0, "angle_deg": 270.0, "slit": true})),
        "/geometry/slit",
        "only at angle_deg = 360",
    );
    expect_error(
        &geo(
            serde_json::json!({"type": "spherical_patch", "radius": 1.0, "polar_deg": [80.0, 20.0], "azimuth_deg": [0.0, 90.0]}),
        ),
        "/geometry/polar_deg",
        "polar_deg[0] < polar_deg[1]",
    );
    expect_error(
        &geo(
            serde_json::json!({"type": "spherical_patch", "radius": 1.0, "polar_deg": [0.0, 20.0], "azimuth_deg": [0.0, 400.0]}),
        ),
        "/geometry/azimuth_deg",
        "azimuth_deg[0] + 360",
    );
}

/// Numbers with an exponent are literals in expressions (exmex's default pattern stopped at the
/// `e`): each evaluates to the value Rust parses from the same text.
#[test]
fn expressions_take_numbers_with_exponents() {
    use stimshell::study::expr::{Field, PointVars};
    let at = PointVars::new([2.0, 0.0, 0.0], [0.0, 0.0]);
    for (text, want) in [
        ("1e-3*x", 2e-3),
        ("2.5E6 + x", 2.5e6 + 2.0),
        ("x*1.5e+2", 300.0),
        (".5e1 - x", 3.0),
        ("3. * x", 6.0),
        ("sin(x) * 1e0", 2f64.sin()),
    ] {
        let f =
            Field::compile(&study::FieldSpec::Expr(text.into()), &Default::default()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(f.eval(&at).unwrap(), want, "{text}");
    }
    // The stimulus of the natural-shear test, as a user writes it.
    let g = serde_json::json!({"type": "tensor", "metric": [1.0, 1.0, "1e-3*lf"]});
    let mut doc: serde_json::Value = serde_json::from_str(&variant("/stimulus", Some(g))).unwrap();
    doc["constants"] = serde_json::json!({"lf": 1.0});
    study::parse(&doc.to_string(), "t").expect("1e-3 parses");
}

#[test]
fn pressures_closed_by_different_points_are_refused_before_any_work() {
    let loads = serde_json::json!([
        {"type": "pressure", "value": 1.0, "closed_by": [0.0, 0.0, 0.0]},
        {"type": "pressure", "value": 2.0, "closed_by": [1.0, 0.0, 0.0]}
    ]);
    let loaded = study::parse(&variant("/loads", Some(loads)), "t").unwrap();
    let err = study::admission::admit(&loaded).expect_err("two closures");
    assert!(err.errors.iter().any(|e| e.path == "/loads/1/closed_by" && e.message.contains("same point")), "{err}");
    let bad = serde_json::json!([{"type": "pressure", "value": 1.0, "closed_by": [0.0, "x", 0.0]}]);
    let text = variant("/loads", Some(bad));
    assert!(study::parse(&text, "t").is_err(), "a closure point of numbers");
}

/// The stepped pointer bound once (`study::BoundStudy`): for every pointer a shipped study steps
/// and the other typed fields, the study set by the typed setter is the one read again from the
/// JSON with the value put in (`study::with_value`, the reference), at values inside and
/// outside the field's range (the same error, at the same field, with the same message).
#[test]
fn a_bound_pointer_gives_the_study_read_again_with_the_value() {
    let base =
        |edits: &[(&str, serde_json::Value)]| -> serde_json::Value { serde_json::from_str(&edited(edits)).unwrap() };
    let cases: Vec<(serde_json::Value, &str, Vec<f64>)> = vec![
        (base(&[]), "/material/thickness", vec![0.02, 0.5, -0.01, 0.0]),
        (base(&[]), "/material/young", vec![3.0, -1.0]),
        (base(&[]), "/material/poisson", vec![0.1, 0.49, 0.7]),
        (
            base(&[
                ("/constants", serde_json::json!({"k": 0.4})),
                ("/stimulus", serde_json::json!({"type": "isotropic", "curvature": "k*x"})),
            ]),
            "/constants/k",
            vec![1.5, -2.0],
        ),
        (
            base(&[("/stimulus", serde_json::json!({"type": "isotropic", "curvature": 0.3}))]),
            "/stimulus/curvature",
            vec![1.2],
        ),
        (
            base(&[("/stimulus", serde_json::json!({"type": "isotropic", "stretch": 1.1}))]),
            "/stimulus/stretch",
            vec![1.05, -1.0],
        ),
        (
            base(&[("/stimulus", serde_json::json!({"type": "dielectric", "voltage": 0.0, "permittivity": 3.5e-11}))]),
            "/stimulus/voltage",
            vec![2.0e4],
        ),
        (
            base(&[(
                "/loads",
                serde_json::json!([{"type": "point_force", "at": "c", "force": [0, 0, 1]}, {"type": "pressure", "value": 1.0}]),
            )]),
            "/loads/1/value",
            vec![-3.0],
        ),
    ];
    for (json, pointer, values) in cases {
        let loaded = study::parse(&json.to_string(), "bound").unwrap_or_else(|e| panic!("{pointer}: {e}"));
        let bound = study::BoundStudy::new(&loaded.json, &loaded.study, pointer);
        assert!(bound.is_typed(), "{pointer} has a typed setter");
        for v in values {
            let reference = study::with_value(&loaded.json, pointer, v);
            match (bound.at(v), reference) {
                (Ok(a), Ok(b)) => {
                    assert_eq!(serde_json::to_value(&a).unwrap(), serde_json::to_value(&b).unwrap(), "{pointer} = {v}")
                }
                (Err(a), Err(b)) => assert_eq!((a.path, a.message), (b.path, b.message), "{pointer} = {v}"),
                (a, b) => panic!("{pointer} = {v}: bound {:?}, read again {:?}", a.is_ok(), b.is_ok()),
            }
        }
    }
    // A pointer without a typed setter reads the study again.
    let loaded = study::parse(GOOD, "bound").unwrap();
    assert!(!study::BoundStudy::new(&loaded.json, &loaded.study, "/loads/0/force/2").is_typed());
}
