//! `stimshell check`'s admission: everything `run` would reject at build time is found before
//! any solve, with a field path: rigid-body motions (against the null space of the stiffness
//! itself), folded control nets, stimulus fields that are not finite, conflicting supports,
//! element counts, memory; and whatever admission accepts really builds (mutations of the
//! shipped studies).

use nalgebra::{DMatrix, SymmetricEigen};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;
use stimshell::model::ShellModel;
use stimshell::shell::Order;
use stimshell::study::admission::{self, AdmitOptions};
use stimshell::study::{self, LoadedStudy};

fn studies() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("studies")
}

/// A 1 × 1 plate of degree 2 with the given supports and points (corners a, b, c, d).
fn plate(supports: Value, elements: [usize; 2]) -> Value {
    json!({
        "name": "plate",
        "geometry": {"type": "rectangle", "lx": 1.0, "ly": 1.0},
        "discretization": {"degree": 2, "elements": elements},
        "material": {"young": 1.0, "poisson": 0.3, "thickness": 0.01},
        "points": {"a": {"uv": [0.0, 0.0]}, "b": {"uv": [1.0, 0.0]}, "c": {"uv": [0.0, 1.0]}, "d": {"uv": [1.0, 1.0]},
                   "mid": {"uv": [0.5, 0.5]}},
        "supports": supports,
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "outputs": []
    })
}

fn load(doc: &Value) -> LoadedStudy {
    study::parse(&doc.to_string(), "test").unwrap_or_else(|e| panic!("{e}"))
}

fn model(l: &LoadedStudy) -> ShellModel {
    ShellModel::new(&l.study, 1.0, None).unwrap()
}

/// Independent reference: the dimension of the null space of the stiffness at u = 0 (dense
/// eigenvalues below 1e-9 of the largest).
fn stiffness_null_space(m: &ShellModel) -> usize {
    let a = m.assemble(&vec![0.0; m.n_equations()], Order::Tangent).unwrap();
    let dense = m.pattern.to_dense(a.tangent.as_ref().unwrap());
    let n = dense.len();
    let k = DMatrix::from_fn(n, n, |i, j| dense[i][j]);
    let eig = SymmetricEigen::new(k);
    let max = eig.eigenvalues.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    eig.eigenvalues.iter().filter(|l| l.abs() <= 1e-9 * max).count()
}

/// Rigid modes by admission and by the stiffness's null space, for one support set.
fn counts(supports: Value) -> (usize, usize, Vec<String>) {
    let l = load(&plate(supports, [2, 2]));
    let m = model(&l);
    let r = admission::rigid_body_modes(&m, &l.study);
    assert!(r.exact, "a rectangle's field is isoparametric");
    (r.count, stiffness_null_space(&m), r.free)
}

#[test]
fn rigid_modes_match_the_null_space_of_the_stiffness() {
    let (free, null, names) = counts(json!([]));
    assert_eq!((free, null), (6, 6), "free plate: {names:?}");
    let (clamped, null, _) = counts(json!([{"type": "clamped", "at": "u0"}]));
    assert_eq!((clamped, null), (0, 0));
    let corners: Vec<Value> =
        ["a", "b", "c", "d"].iter().map(|p| json!({"type": "fixed", "at": p, "components": ["z"]})).collect();
    let (four, null, names) = counts(Value::Array(corners));
    assert_eq!((four, null), (3, 3), "{names:?}");
    assert!(names.contains(&"translation along x".to_string()), "{names:?}");
    assert!(names.contains(&"translation along y".to_string()), "{names:?}");
    // The plate's centre (0.5, 0.5, 0) is on the free rotation's axis.
    assert!(names.contains(&"rotation about z through (0.5, 0.5, 0)".to_string()), "{names:?}");
    // One pinned corner: three rotations about it.
    let (pinned, null, names) = counts(json!([{"type": "fixed", "at": "a", "components": ["x", "y", "z"]}]));
    assert_eq!((pinned, null), (3, 3));
    assert!(names.iter().all(|n| n.starts_with("rotation") && n.ends_with("through (0, 0, 0)")), "{names:?}");
}

#[test]
fn springs_hold_rigid_motions_like_the_3_2_1_rule() {
    let spring = |at: &str, c: &[&str]| json!({"type": "spring", "at": at, "stiffness": 1e-3, "components": c});
    let (held, null, names) =
        counts(json!([spring("a", &["x", "y", "z"]), spring("b", &["y", "z"]), spring("c", &["z"])]));
    assert_eq!((held, null), (0, 0), "{names:?}");
    // Springs at interior points too (any named point)...
    let (mid, null, _) =
        counts(json!([spring("mid", &["x", "y", "z"]), spring("b", &["y", "z"]), spring("d", &["z"])]));
    assert_eq!((mid, null), (0, 0));
    // ... but three points on one line (mid, b, c on x + y = 1) leave the rotation about it.
    let (line, null, names) =
        counts(json!([spring("mid", &["x", "y", "z"]), spring("b", &["y", "z"]), spring("c", &["z"])]));
    assert_eq!((line, null), (1, 1));
    assert_eq!(names, ["rotation about (0.7071, -0.7071, 0) through (0.5, 0.5, 0)"]);
    let (z_only, null, names) = counts(json!([spring("a", &["z"]), spring("b", &["z"]), spring("c", &["z"])]));
    assert_eq!((z_only, null), (3, 3), "{names:?}");
}

#[test]
fn the_shipped_plate_supports_leave_no_rigid_motion() {
    // plate_natural_curvature.json holds its free quarter plate by two symmetry planes and the
    // centre's z (it has no springs): no rigid motion is left.
    let l = study::load(&studies().join("plate_natural_curvature.json")).unwrap();
    let m = ShellModel::new(&l.study, 1.0, None).unwrap();
    assert_eq!(admission::rigid_body_modes(&m, &l.study).count, 0);
    let a = admission::admit(&l).unwrap();
    assert_eq!(a.rigid_body_modes, 0);
    // Without its supports, the same free plate has six.
    let mut free = l.json.clone();
    free["supports"] = json!([]);
    let lf = load(&free);
    assert_eq!(admission::rigid_body_modes(&model(&lf), &lf.study).count, 6);
}

#[test]
fn closed_surfaces_count_rigid_modes_with_the_approximated_rotations() {
    let mut doc = plate(json!([]), [2, 4]);
    doc["geometry"] = json!({"type": "cylinder", "radius": 1.0, "length": 2.0});
    doc["points"] = json!({});
    let l = load(&doc);
    let r = admission::rigid_body_modes(&model(&l), &l.study);
    assert!(!r.exact);
    assert_eq!(r.count, 6, "{:?}", r.free);
    doc["supports"] = json!([{"type": "clamped", "at": "u0"}]);
    let l = load(&doc);
    assert_eq!(admission::rigid_body_modes(&model(&l), &l.study).count, 0);
    // Symmetry plane x = 0 at u0 holds the translation along x and the rotations about y and
    // z; the translations in the plane and the rotation about the axis are left.
    doc["supports"] = json!([{"type": "symmetry", "at": "u0", "normal": "x"}]);
    let l = load(&doc);
    let r = admission::rigid_body_modes(&model(&l), &l.study);
    assert_eq!(r.free, ["translation along y", "translation along z", "rotation about x through (0, 0, 0)"]);
}

/// Admission's errors as "path: message" lines.
fn refusal(doc: &Value) -> Vec<(String, String)> {
    let l = load(doc);
    let e = admission::admit(&l).expect_err("admission should refuse");
    e.errors.into_iter().map(|e| (e.path, e.message)).collect()
}

fn assert_refused(doc: &Value, path: &str, needle: &str) {
    let errors = refusal(doc);
    assert!(errors.iter().any(|(p, m)| p == path && m.contains(needle)), "expected {path}: …{needle}…, got {errors:?}");
}

#[test]
fn an_unconstrained_study_is_refused_naming_the_free_motions() {
    assert_refused(&plate(json!([]), [2, 2]), "/supports", "6 rigid-body motion(s) free");
    let corners: Vec<Value> =
        ["a", "b", "c", "d"].iter().map(|p| json!({"type": "fixed", "at": p, "components": ["z"]})).collect();
    let errors = refusal(&plate(Value::Array(corners), [2, 2]));
    let (_, m) = &errors[0];
    assert!(m.contains("translation along x, translation along y, rotation about z") && m.contains("spring"), "{m}");
}

/// A planar degree-1 control net on the unit square with points in the given order.
fn net(points: Value) -> Value {
    let mut doc = plate(json!([{"type": "clamped", "at": "u0"}]), [2, 2]);
    doc["geometry"] =
        json!({"type": "control_net", "degree": [1, 1], "knots": [[0, 0, 1, 1], [0, 0, 1, 1]], "points": points});
    doc
}

#[test]
fn a_folded_control_net_is_refused() {
    // Bow tie: the top edge runs backwards, so the Jacobian 1 − 2v changes sign at v = 1/2.
    let bow_tie = net(json!([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]));
    assert_refused(&bow_tie, "/geometry", "folded (normal flips) at (u, v) = ");
    let square = net(json!([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]));
    assert!(admission::admit(&load(&square)).is_ok());
    // A fold line through the middle of an element (1 element: the centre itself is degenerate).
    // (Degree 3: its 4 Gauss points per direction miss v = 1/2, where the mesh itself would
    // refuse the degenerate point.)
    let mut one = bow_tie.clone();
    one["discretization"] = json!({"degree": 3, "elements": [1, 1]});
    assert_refused(&one, "/geometry", "folded");
}

#[test]
fn control_net_errors_name_their_field() {
    let mut short = net(json!([[0, 0, 0], [1, 0, 0], [0, 1, 0]]));
    let e = study::parse(&short.to_string(), "t").unwrap_err();
    assert!(e.errors.iter().any(|e| e.path == "/geometry/points" && e.message.contains("2·2 = 4")), "{e}");
    short["geometry"]["points"] = json!([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]);
    short["geometry"]["knots"][1] = json!([0, 1, 1, 1]);
    let e = study::parse(&short.to_string(), "t").unwrap_err();
    assert!(e.errors.iter().any(|e| e.path == "/geometry/knots/1" && e.message.contains("p + 1 times")), "{e}");
    short["geometry"]["knots"][1] = json!([0, 0, 1, 1]);
    short["geometry"]["weights"] = json!([1, 1, -1, 1]);
    let e = study::parse(&short.to_string(), "t").unwrap_err();
    assert!(e.errors.iter().any(|e| e.path == "/geometry/weights/2" && e.message.contains("positive")), "{e}");
}

#[test]
fn element_counts_must_fit_the_geometry_spans() {
    let mut doc = plate(json!([{"type": "clamped", "at": "u0"}]), [2, 6]);
    doc["geometry"] = json!({"type": "cylinder", "radius": 1.0, "length": 2.0});
    doc["points"] = json!({});
    assert_refused(&doc, "/discretization/elements/1", "multiple of the geometry's 4 knot span(s)");
}

/// The clamped plate with a stimulus and optionally a stepped constant k.
fn stimulated(stimulus: Value, k: Option<(f64, f64)>) -> Value {
    let mut doc = plate(json!([{"type": "clamped", "at": "u0"}]), [2, 2]);
    doc["stimulus"] = stimulus;
    if let Some((start, end)) = k {
        doc["constants"] = json!({"k": start});
        doc["parameter"] = json!({"name": "k", "path": "/constants/k", "start": start, "end": end, "steps": 2});
    }
    doc
}

#[test]
fn stimulus_fields_must_be_finite_at_every_gauss_point() {
    let curvature = |c: &str| json!({"type": "isotropic", "curvature": c});
    assert_refused(&stimulated(curvature("sqrt(x - 0.5)"), None), "/stimulus/curvature", "not finite at (u, v) = (0.");
    // 1/(x − 0.5) is finite at the Gauss points (none lies on x = 0.5) and admitted.
    assert!(admission::admit(&load(&stimulated(curvature("1/(x - 0.5)"), None))).is_ok());
    // Fine at the start, not at the end of the parameter range.
    assert_refused(
        &stimulated(curvature("sqrt(k - x)"), Some((2.0, 0.5))),
        "/stimulus/curvature",
        "(with /constants/k = 0.5, the parameter's end)",
    );
    let stretch = json!({"type": "isotropic", "stretch": "1 - 2*x"});
    assert_refused(&stimulated(stretch, None), "/stimulus/stretch", "must be positive (a natural stretch)");
}

#[test]
fn constant_expressions_that_are_not_finite_are_validation_errors() {
    for text in ["1/0", "sqrt(-1)", "ln(0)*0"] {
        let doc = stimulated(json!({"type": "isotropic", "curvature": text}), None);
        let e = study::parse(&doc.to_string(), "t").unwrap_err();
        assert!(
            e.errors.iter().any(|e| e.path == "/stimulus/curvature" && e.message.contains(&format!("\"{text}\""))),
            "{text}: {e}"
        );
    }
    // The same through the stepped constant: fine at the start, refused at the end.
    let doc = stimulated(json!({"type": "isotropic", "curvature": "sqrt(k)"}), Some((1.0, -1.0)));
    let e = study::parse(&doc.to_string(), "t").unwrap_err();
    assert!(
        e.errors.iter().any(|e| e.path == "/parameter/end"
            && e.message.contains("makes /stimulus/curvature invalid")
            && e.message.contains("\"sqrt(k)\"")),
        "{e}"
    );
}

#[test]
fn conflicting_supports_are_refused() {
    let disp = |at: &str, v: f64| json!({"type": "displacement", "at": at, "component": "z", "value": v});
    // Two values for the same DOFs (in either order).
    assert_refused(&plate(json!([disp("u0", 0.1), disp("u0", 0.2)]), [2, 2]), "/supports/1", "another value");
    // A displacement on DOFs a clamped edge holds, listed before the clamp (DofMap alone lets
    // the clamp lose silently in this order).
    assert_refused(
        &plate(json!([disp("u0", 0.1), {"type": "clamped", "at": "u0"}]), [2, 2]),
        "/supports/0",
        "/supports/1 already holds at 0",
    );
    // Prescribing the held value is consistent.
    assert!(admission::admit(&load(&plate(json!([disp("u0", 0.0), {"type": "clamped", "at": "u0"}]), [2, 2]))).is_ok());
    // A corner displacement on a symmetry edge ties row 0 to row 1: the tie would break.
    let sym = plate(
        json!([{"type": "symmetry", "at": "u0", "normal": "x"}, {"type": "symmetry", "at": "v0", "normal": "y"},
               disp("a", 0.1)]),
        [2, 2],
    );
    assert_refused(&sym, "/supports/2", "the tie would be broken");
}

#[test]
fn an_overflowing_study_is_refused() {
    let mut doc = stimulated(json!({"type": "isotropic", "curvature": 1e200}), None);
    doc["material"]["young"] = json!(1e200);
    assert_refused(&doc, "/stimulus", "overflow");
}

#[test]
fn a_study_too_large_for_memory_is_refused_quickly() {
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(studies().join("scordelis_lo.json")).unwrap()).unwrap();
    doc["discretization"]["elements"] = json!([4096, 4096]);
    let l = load(&doc);
    let t = Instant::now();
    let e = admission::admit(&l).unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 1.0, "took {:?}", t.elapsed());
    let m = &e.errors[0];
    assert_eq!(m.path, "/discretization/elements");
    assert!(m.message.contains("GB") && m.message.contains("50405403 unknowns"), "{}", m.message);
    let est = admission::memory_estimate(&l.study);
    assert!(est.gb() > 1000.0, "{est:?}");
    // The shipped study itself is admitted, with its real unknown count.
    let normal = study::load(&studies().join("scordelis_lo.json")).unwrap();
    let a = admission::admit_with(&normal, AdmitOptions::default()).unwrap();
    assert_eq!(a.unknowns, 1006);
    assert!(a.memory.gb() < 0.1, "{:?}", a.memory);
}

#[test]
fn factor_estimate_is_calibrated() {
    // Degree 3, clamped plates: 32 × 32 elements (3 570 unknowns, AMD) and 64 × 64 (13 199,
    // numbered by nested dissection): the estimated factor against the one the run factorizes
    // (measured ratios 0.955 and 1.010); the estimate claims a factor 2.2 at most over the
    // calibrated meshes.
    for n in [32, 64] {
        let mut doc = plate(json!([{"type": "clamped", "at": "u0"}]), [n, n]);
        doc["discretization"]["degree"] = json!(3);
        let l = load(&doc);
        let m = model(&l);
        let measured = m.tangent_solver().unwrap().factor_nnz() as f64;
        let est = admission::memory_estimate(&l.study);
        let ratio = measured / est.factor_nnz as f64;
        println!("{n}²: factor_nnz measured {measured:.3e}, estimated {:.3e}, ratio {ratio:.3}", est.factor_nnz as f64);
        assert!((1.0 / 2.2..2.2).contains(&ratio), "ratio {ratio}");
        let tangent = m.pattern.nnz() as f64 / est.tangent_nnz as f64;
        assert!((0.5..1.5).contains(&tangent), "tangent ratio {tangent}");
    }
}

// ---- mutations of the shipped studies ----------------------------------------------------

/// Every JSON pointer of `v` with its value.
fn leaves(v: &Value, at: String, out: &mut Vec<(String, Value)>) {
    out.push((at.clone(), v.clone()));
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| leaves(x, format!("{at}/{k}"), out)),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| leaves(x, format!("{at}/{i}"), out)),
        _ => {}
    }
}

/// `doc` with `pointer` set to `value` (removed when None).
fn mutated(doc: &Value, pointer: &str, value: Option<Value>) -> Value {
    let mut d = doc.clone();
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    match (d.pointer_mut(parent).unwrap(), value) {
        (Value::Object(m), Some(v)) => {
            m.insert(key.to_string(), v);
        }
        (Value::Object(m), None) => {
            m.remove(key);
        }
        (Value::Array(a), Some(v)) => a[key.parse::<usize>().unwrap()] = v,
        (Value::Array(a), None) => {
            a.remove(key.parse::<usize>().unwrap());
        }
        _ => {}
    }
    d
}

/// The deterministic mutations of one study: numbers set to 0, negated, made huge or turned
/// into the string "NaN"; fields and list entries removed; element counts changed; each
/// support removed.
fn mutations(doc: &Value) -> Vec<Value> {
    let mut all = Vec::new();
    leaves(doc, String::new(), &mut all);
    let mut out = Vec::new();
    for (p, v) in all.iter().filter(|(p, _)| !p.is_empty() && !p.starts_with("/description")) {
        if let Some(x) = v.as_f64() {
            for new in [json!(0), json!(-x - 1.0), json!(1e300), json!("NaN"), json!(x * 1.5)] {
                out.push(mutated(doc, p, Some(new)));
            }
        }
        if p.matches('/').count() <= 2 {
            out.push(mutated(doc, p, None));
        }
    }
    for e in [[1, 1], [3, 5], [5, 4], [2, 2]] {
        out.push(mutated(doc, "/discretization/elements", Some(json!(e))));
    }
    let supports = doc["supports"].as_array().map_or(0, Vec::len);
    for k in 0..supports {
        out.push(mutated(doc, &format!("/supports/{k}"), None));
    }
    out
}

#[test]
fn whatever_admission_accepts_builds() {
    let (mut accepted, mut rejected_parse, mut rejected_admission) = (0, 0, 0);
    let mut by_section = std::collections::BTreeMap::<String, usize>::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(studies()).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in files.iter().filter(|f| f.extension().is_some_and(|e| e == "json")) {
        let doc: Value = serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
        for m in mutations(&doc) {
            // Keep the mutated models small: more than 40 elements per direction is skipped.
            if m["discretization"]["elements"].as_array().is_some_and(|e| e.iter().any(|n| n.as_f64() > Some(40.0))) {
                continue;
            }
            let Ok(l) = study::parse(&m.to_string(), "mutation") else {
                rejected_parse += 1;
                continue;
            };
            match admission::admit(&l) {
                Err(e) => {
                    assert!(e.errors.iter().all(|e| e.path.is_empty() || e.path.starts_with('/')), "{e}");
                    let section = e.errors[0].path.split('/').nth(1).unwrap_or("").to_string();
                    *by_section.entry(section).or_default() += 1;
                    rejected_admission += 1;
                }
                Ok(a) => {
                    accepted += 1;
                    let p = &l.study.parameter;
                    let (s, lf) = if p.path == "load_factor" {
                        (l.study.clone(), p.start)
                    } else {
                        (study::with_value(&l.json, &p.path, p.start).unwrap(), 1.0)
                    };
                    let stepped = p.path.strip_prefix("/supports/").and_then(|r| r.split('/').next()?.parse().ok());
                    let model = ShellModel::new(&s, lf, stepped)
                        .unwrap_or_else(|e| panic!("{}: admitted but does not build: {e}\n{m}", f.display()));
                    assert_eq!(model.n_equations(), a.unknowns);
                    let r = model.assemble(&vec![0.0; model.n_equations()], Order::Residual).unwrap();
                    assert!(
                        r.residual.iter().all(|x| x.is_finite()),
                        "{}: admitted, residual not finite\n{m}",
                        f.display()
                    );
                }
            }
        }
    }
    let total = accepted + rejected_parse + rejected_admission;
    println!("mutations: {total}: {accepted} accepted, {rejected_parse} rejected by validation, {rejected_admission} by admission ({by_section:?})");
    assert!(total >= 300, "only {total} mutations");
    assert!(accepted > 50 && rejected_parse > 50 && rejected_admission > 0);
}
