//! The reference studies in `studies/` against their independent references (THEORY §6):
//! Scordelis–Lo roof (0.3006), the cantilever rolled up by an end moment (exact elastica), and
//! the free plate under natural curvature (H/k̄ → (1+ν)/2). Each prints its convergence table.

use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;
use stimshell::study::{self, runner};

fn load_json(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies").join(name);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[path = "common/converged.rs"]
mod converged;

/// Parameter → outputs of every accepted step.
type Steps = Vec<(f64, BTreeMap<String, f64>)>;

/// Runs a study document; returns its [`Steps`] and summary.
fn run(doc: &Value, tag: &str) -> (Steps, runner::RunSummary) {
    let loaded = study::parse(&doc.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-ref-{tag}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed", "{tag}");
    // A linear analysis records the residual of its linear system.
    converged::assert_converged(&s.steps, loaded.study.solver.tolerance);
    (s.steps.iter().map(|r| (r.parameter, r.values.clone())).collect(), s)
}

#[test]
fn scordelis_lo_roof_converges_to_the_kirchhoff_love_reference() {
    let reference = 0.3006;
    let mut doc = load_json("scordelis_lo.json");
    println!("Scordelis-Lo roof, degree 3: elements  equations  w_mid_free_edge  error  wall s");
    let mut errors = Vec::new();
    for n in [4, 8, 16, 24] {
        doc["discretization"]["elements"] = serde_json::json!([n, n]);
        let (steps, s) = run(&doc, &format!("sl{n}"));
        let w = steps.last().unwrap().1["w_mid_free_edge"];
        let err = (w - reference) / reference;
        println!("{n:>8}x{n:<3} {:>9}  {w:.6}  {:+.3e}  {:.3}", s.timing.equations, err, s.timing.total_s);
        errors.push(err.abs());
    }
    // The reference has four digits (±5e-5 absolute ~ 1.7e-4 relative); 16×16 and finer sit
    // within 1e-3 of it while 4×4 is 7 % off: the 0.5 % bound holds from 8×8 on.
    assert!(errors[2] < 5e-3 && errors[3] < 5e-3, "errors {errors:?}");
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "not converging monotonically: {errors:?}");
}

fn elastica(m_over_mmax: f64) -> (f64, f64) {
    // κ = M/EI with M = (M/Mmax)·2πEI/L.
    let l = 12.0;
    let k = m_over_mmax * 2.0 * std::f64::consts::PI / l;
    (-(l - (k * l).sin() / k), (1.0 - (k * l).cos()) / k)
}

#[test]
fn cantilever_end_moment_matches_the_exact_elastica() {
    let mut doc = load_json("cantilever_moment.json");
    println!("Cantilever end moment: elements  max |tip error|/L at M/Mmax = 0.25, 0.5, 1");
    let mut last = Vec::new();
    for n in [8, 16, 32] {
        doc["discretization"]["elements"] = serde_json::json!([n, 1]);
        let (steps, _) = run(&doc, &format!("cm{n}"));
        let mut errs = Vec::new();
        for target in [0.25, 0.5, 1.0] {
            let (_, v) = steps.iter().find(|(p, _)| (p - target).abs() < 1e-12).expect("target step");
            let (u, w) = elastica(target);
            errs.push(((v["u_tip"] - u).abs().max((v["w_tip"] - w).abs())) / 12.0);
        }
        println!("{n:>8}  {:.2e} {:.2e} {:.2e}", errs[0], errs[1], errs[2]);
        last = errs;
    }
    // THEORY's criterion: tip displacements within 1 % (of the length; at the full circle the
    // exact tip displacement is (−L, 0)). 32 elements give ~5e-4.
    assert!(last.iter().all(|e| *e < 1e-2), "tip errors {last:?}");
}

#[test]
fn free_plate_under_natural_curvature_approaches_three_quarters_mean_curvature() {
    let mut doc = load_json("plate_natural_curvature.json");
    println!("Free plate, natural curvature k (t = 1e-3, nu = 0.5): elements  H/k at k = 1, 2");
    let mut ratios = Vec::new();
    for n in [8, 16] {
        doc["discretization"]["elements"] = serde_json::json!([n, n]);
        let (steps, _) = run(&doc, &format!("pl{n}"));
        let at = |k: f64| steps.iter().find(|(p, _)| (p - k).abs() < 1e-12).unwrap().1["mean_curvature"] / k;
        println!("{n:>8}  {:.4} {:.4}", at(1.0), at(2.0));
        ratios.push(at(2.0));
    }
    // Bending-dominated (k L²/t = 2000): H/k within 2 % of (1+ν)/2 = 0.75 (the ±1 % anisotropy
    // moves the thin limit to 0.7525 and the finite k L²/t adds ~0.004), and the two meshes agree.
    let r = *ratios.last().unwrap();
    assert!((r - 0.75).abs() < 0.02 * 0.75, "H/k = {r}");
    assert!((ratios[0] - ratios[1]).abs() < 5e-3, "mesh dependence {ratios:?}");
}

/// The shipped complete sphere under external pressure on the model of revolution: the first
/// crossing of its path is the degenerate harmonic degree's (families n = 15 … 18, each a
/// cos/sin pair), 0.526 % under Zoelly's p_c (within the 1 % at R/t = 100), at the
/// pressure the families' inertia gives by bisection on another mesh
/// (`complete_sphere_buckles_at_the_classical_pressure`, 1.204093e-4; measured 3e-8 apart,
/// asserted to that bisection's resolution, 1e-6).
#[test]
fn complete_sphere_under_external_pressure_buckles_at_the_classical_pressure() {
    let mut doc = load_json("sphere_external_pressure.json");
    doc["parameter"]["end"] = 1.20410e-4.into();
    doc["stability"]["linear_buckling"] = 0.into();
    let (_, s) = run(&doc, "sphere");
    let classical = 2.0 * 1e-4 / (3.0f64 * 0.91).sqrt();
    let first = s.events.iter().find(|e| e.kind == "bifurcation").expect("a crossing");
    let (p, family) = (first.parameter, first.family.clone().unwrap());
    println!("sphere: first crossing p = {p:.7e} ({family}), {:+.3e} against Zoelly", p / classical - 1.0);
    assert!((p / classical - 1.0).abs() < 0.01, "p_c {p}");
    assert!((p / 1.204093e-4 - 1.0).abs() < 1e-6, "p_c {p}");
    assert!(["n=15", "n=16", "n=17", "n=18"].contains(&family.as_str()), "{family}");
    assert_eq!(first.multiplicity, Some(2));
}

/// The same complete sphere in the 2-D patch model (C¹ poles, the azimuth as the closed
/// parameter), its rigid motions held by weak springs: the first crossing is a cos/sin pair,
/// within the 1 % of Zoelly's p_c and converging to the model of revolution's
/// 1.204093e-4 from above: +0.418 %, +0.036 %, +0.0071 % on 32×64, 48×96, 64×128 (46 s, 119 s,
/// 249 s to just past the first crossings; run here on 32×64 to just past the first). The difference to the model of revolution is asserted to 1.5
/// times the measured one on this mesh, its sign (a conforming discretization is too stiff),
/// and the distance to Zoelly's to the 1 % (measured −0.11 %).
#[test]
fn complete_sphere_in_the_patch_model_converges_to_the_model_of_revolution() {
    let mut doc = load_json("sphere_external_pressure.json");
    let spring = |at: &str, c: &[&str]| json!({"type": "spring", "at": at, "stiffness": 1e-9, "components": c});
    doc["model"] = "patch".into();
    doc["discretization"]["elements"] = json!([32, 64]);
    doc["points"]["south"] = json!({"uv": [1.0, 0.0]});
    doc["supports"] =
        json!([spring("north", &["x", "y", "z"]), spring("south", &["x", "y"]), spring("equator", &["y"])]);
    doc["parameter"]["end"] = 1.20925e-4.into();
    doc["parameter"]["steps"] = 8.into();
    doc["continuation"] = json!({"max_steps": 30});
    doc["stability"] = json!({"eigenvalues": 0});
    let (_, s) = run(&doc, "sphere-patch");
    let classical = 2.0 * 1e-4 / (3.0f64 * 0.91).sqrt();
    let first = s.events.iter().find(|e| e.kind == "bifurcation").expect("a crossing");
    let p = first.parameter;
    let d = p / 1.204093e-4 - 1.0;
    println!("sphere, patch 32x64: first crossing p = {p:.7e}, {:+.3e} against Zoelly, {d:+.3e} against the model of revolution", p / classical - 1.0);
    assert!((p / classical - 1.0).abs() < 0.01, "p_c {p}");
    assert!(d > 0.0 && d < 1.5 * 4.18e-3, "p_c {p}: {d:+e} from the model of revolution");
    assert_eq!(first.multiplicity, Some(2));
    // The weak springs' rigid motions are eigenvalues as near zero as the critical one's
    // (k/‖u‖²_M ≈ 1e-10 against |ω| ≲ 1e-10 at the located point): the eigen solves leave them
    // out (`path::problem::Deflation`), so the written mode is a buckling mode of harmonic
    // degree ≥ 2, without translation. Reference: its translation content
    // |∫ φ dA| / (A ∫|φ|² dA)^½ (0.65 before the deflation: the mode was the springs' motion).
    let loaded = study::parse(&doc.to_string(), "sphere-patch").unwrap();
    let model = stimshell::model::ShellModel::new(&loaded.study, 1.0, None).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-ref-sphere-patch-{}", std::process::id()));
    let mode: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(first.mode.as_ref().unwrap())).unwrap()).unwrap();
    let phi: Vec<f64> = mode["displacements"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|d| d.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect();
    let (mut mean, mut square, mut area) = ([0.0f64; 3], 0.0, 0.0);
    for (e, el) in model.mesh.elements.iter().enumerate() {
        for qi in el.points.clone() {
            let b = model.mesh.point_basis(e, qi);
            let w = model.mesh.points[qi].area;
            let v: Vec<f64> =
                (0..3).map(|c| el.functions.iter().zip(&b.n).map(|(f, n)| n * phi[3 * f + c]).sum()).collect();
            (0..3).for_each(|c| mean[c] += w * v[c]);
            square += w * v.iter().map(|x| x * x).sum::<f64>();
            area += w;
        }
    }
    let translation = mean.iter().map(|m| m * m).sum::<f64>().sqrt() / (area * square).sqrt();
    let rigid = mode["rigid_motion"].as_f64().unwrap();
    println!("sphere, patch 32x64: the mode's translation content {translation:.2e}, rigid motion {rigid}");
    assert!(translation < 1e-8 && rigid < 1e-8, "translation {translation}, rigid {rigid}");
}
