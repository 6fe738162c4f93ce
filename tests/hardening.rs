//! Hardening against careless use: thread counts, runaway stepping, parameters leaving their
//! range, absurd moduli, non-finite states, and edge moments through several turns.

#[path = "common/shipped.rs"]
mod shipped;
use serde_json::Value;
use shipped::shipped;
use std::path::{Path, PathBuf};
use std::process::Command;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stimshell"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stimshell-hard-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, doc: &Value) -> PathBuf {
    let p = dir.join("study.json");
    std::fs::write(&p, doc.to_string()).unwrap();
    p
}

fn result(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap()
}

/// The snapping roof gives bitwise the same steps with one and two threads: assembly sums in a
/// fixed order whatever the thread count.
#[test]
fn one_and_two_threads_give_bitwise_equal_steps() {
    let base = tmp("threads");
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/panel_snap_back.json");
    let mut lines = Vec::new();
    for threads in ["1", "2"] {
        let out = base.join(format!("t{threads}"));
        let o = exe()
            .env("RAYON_NUM_THREADS", threads)
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .arg(&study)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        lines.push(std::fs::read(out.join("steps.jsonl")).unwrap());
        assert!(result(&out)["events"].as_array().unwrap().iter().any(|e| e["kind"] == "fold"), "a snapping path");
    }
    assert!(lines[0] == lines[1], "steps.jsonl differs between 1 and 2 threads");
}

/// The cantilever rolled by an end moment through two full turns: the total energy follows the
/// inextensible closed form Π = −M²L/(2EI) continuously (an angle measured by atan2 would jump by
/// 2πM·b at every half turn); measured: 8.8e-4 relative at worst on 32 elements (stretching).
#[test]
fn edge_moment_energy_is_continuous_through_two_full_turns() {
    let dir = tmp("turns");
    let mut doc = shipped("cantilever_moment.json");
    doc["parameter"]["end"] = 2.0.into();
    doc["parameter"]["steps"] = 40.into();
    doc["parameter"]["targets"] = serde_json::json!([0.5, 1.0, 1.5]);
    doc["stability"] = serde_json::json!({"eigenvalues": 0});
    let study = write(&dir, &doc);
    let out = dir.join("run");
    let o = exe().args(["run", "--quiet", "--out"]).arg(&out).arg(&study).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = result(&out);
    let steps = r["branches"][0]["steps"].as_array().unwrap();
    // The shipped model is half the width b = 1 (a symmetry plane on the centre line): EI and the
    // total moment are those of the half.
    let b = doc["geometry"]["ly"].as_f64().unwrap();
    let (ei, l, m_max) = (100.0 * b, 12.0, 2.0 * std::f64::consts::PI * 100.0 / 12.0 * b);
    let mut worst: f64 = 0.0;
    for s in steps {
        let p = s["parameter"].as_f64().unwrap();
        if p < 0.05 {
            continue;
        }
        let m = p * m_max;
        let exact = -m * m * l / (2.0 * ei);
        let rel = (s["energy"].as_f64().unwrap() - exact).abs() / exact.abs();
        worst = worst.max(rel);
    }
    println!("two turns: {} steps, worst relative energy error {worst:.2e}", steps.len());
    assert_eq!(steps.last().unwrap()["parameter"], 2.0);
    assert!(worst < 2e-3, "energy off the closed form by {worst:e}");
}

/// A modulus of 1e-200 Pa (valid, if absurd): the eigen-solve is scaled, so LAPACK inside ARPACK
/// gets no out-of-range arguments and the run records finite eigenvalues and its result.json.
#[test]
fn a_tiny_modulus_runs_with_finite_eigenvalues_and_a_result_file() {
    let dir = tmp("tiny");
    let mut doc = shipped("scordelis_lo.json");
    let e = doc["material"]["young"].as_f64().unwrap();
    doc["material"]["young"] = 1e-200.into();
    // The same displacements need loads scaled like the modulus.
    doc["loads"][0]["traction"][2] = (doc["loads"][0]["traction"][2].as_f64().unwrap() * 1e-200 / e).into();
    doc["discretization"]["elements"] = serde_json::json!([8, 8]);
    let study = write(&dir, &doc);
    let out = dir.join("run");
    let o = exe().args(["run", "--quiet", "--out"]).arg(&out).arg(&study).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = result(&out);
    for s in r["branches"][0]["steps"].as_array().unwrap() {
        let w = s["lowest_eigenvalues"].as_array().unwrap_or_else(|| panic!("no eigenvalues: {s}"));
        assert!(w.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)), "{s}");
    }
}

/// `shape` and `vtk` refuse a state that is not finite (exit 2, naming the step) instead of
/// drawing an empty picture.
#[test]
fn post_processing_refuses_non_finite_states() {
    let dir = tmp("nan");
    let study = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/bilayer_strip.json");
    let out = dir.join("run");
    assert!(exe().args(["run", "--quiet", "--out"]).arg(&out).arg(&study).status().unwrap().success());
    // Overwrite the first unknown of the last state record with NaN and fix its checksum.
    let (file, _) = stimshell::results::states::StateFile::open(&out.join("states.bin")).unwrap();
    let last = file.len() - 1;
    let mut state = file.read(last).unwrap();
    state.u[0] = f64::NAN;
    let bytes = std::fs::read(out.join("states.bin")).unwrap();
    std::fs::write(out.join("states.bin"), &bytes[..file.end_of(last - 1) as usize]).unwrap();
    stimshell::results::states::StateWriter::append(&out.join("states.bin")).unwrap().push(&state).unwrap();
    for cmd in [vec!["shape", "--steps", "last"], vec!["vtk"]] {
        let o = exe().arg(cmd[0]).arg(&out).args(&cmd[1..]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("step {last} is not finite")), "{cmd:?}: {err}");
    }
}

/// Linear stepping toward a singular value: a parameter outside its field's range is refused
/// before any work, and a run that cannot advance the parameter ends with an error instead of
/// writing the same step forever.
#[test]
fn stepping_toward_a_singular_value_stops() {
    let dir = tmp("singular");
    let mut doc = shipped("scordelis_lo.json");
    doc["parameter"] =
        serde_json::json!({"name": "nu", "path": "/material/poisson", "start": 0.0, "end": 1.5, "steps": 10});
    let study = write(&dir, &doc);
    let o = exe().args(["run", "--quiet", "--out"]).arg(dir.join("run")).arg(&study).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/parameter/end") && err.contains("/material/poisson"), "{err}");
    assert!(!dir.join("run/steps.jsonl").exists(), "no work before the refusal");
}

/// Continuation up to the edge of a field's range (ν to 0.5): the corrector's trial points past
/// it are inadmissible and cut the step, the bound is hit exactly, and no recorded state lies
/// outside the range.
#[test]
fn continuation_stays_inside_the_parameter_range() {
    let dir = tmp("range");
    let mut doc = shipped("scordelis_lo.json");
    doc["solver"] = serde_json::json!({});
    doc["discretization"]["elements"] = serde_json::json!([4, 4]);
    doc["parameter"] =
        serde_json::json!({"name": "nu", "path": "/material/poisson", "start": 0.3, "end": 0.5, "steps": 2});
    doc["continuation"] = serde_json::json!({"ds": 0.3});
    let study = write(&dir, &doc);
    let out = dir.join("run");
    let o = exe().args(["run", "--quiet", "--out"]).arg(&out).arg(&study).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let steps = result(&out)["branches"][0]["steps"].as_array().unwrap().clone();
    assert!(steps.iter().all(|s| s["parameter"].as_f64().unwrap() <= 0.5));
    assert_eq!(steps.last().unwrap()["parameter"], 0.5);
    assert_eq!(steps.last().unwrap()["kind"], "bound");
}
