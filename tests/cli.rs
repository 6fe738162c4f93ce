//! The `stimshell` binary: check and run, the result-file contract and streaming.

use std::path::PathBuf;
use std::process::Command;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stimshell"))
}

fn studies() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("studies")
}

fn tmp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("stimshell-cli-{tag}-{}", std::process::id()))
}

#[test]
fn check_accepts_every_shipped_study() {
    for entry in std::fs::read_dir(studies()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let out = exe().arg("check").arg(&path).output().unwrap();
            assert!(out.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&out.stderr));
        }
    }
}

#[test]
fn check_rejects_a_bad_study_naming_the_field() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(studies().join("scordelis_lo.json"))
        .unwrap()
        .replace("\"poisson\": 0.0", "\"poisson\": 0.9");
    let path = dir.join("bad.json");
    std::fs::write(&path, text).unwrap();
    let out = exe().arg("check").arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/material/poisson") && err.contains("(-1, 0.5]"), "{err}");
}

#[test]
fn run_writes_the_result_contract_and_streams_every_step() {
    let dir = tmp("run");
    let out = exe()
        .args(["run", "--quiet", "--out"])
        .arg(&dir)
        .arg(studies().join("cantilever_moment.json"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    for key in ["stimshell_version", "study", "branches", "events", "timing"] {
        assert!(r.get(key).is_some(), "result.json lacks {key}");
    }
    let steps = r["branches"][0]["steps"].as_array().unwrap();
    assert_eq!(r["branches"][0]["id"], 0);
    assert!(steps.len() >= 21, "continuation steps: {}", steps.len());
    assert_eq!(steps.last().unwrap()["parameter"], 1.0);
    assert_eq!(steps.last().unwrap()["kind"], "bound");
    for s in steps {
        for key in ["parameter", "values", "newton_iterations", "residual_norm"] {
            assert!(s.get(key).is_some(), "step lacks {key}");
        }
        assert!(s["values"]["u_tip"].is_number() && s["values"]["w_tip"].is_number());
    }
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("steps.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), steps.len());
    assert_eq!(lines[7]["parameter"], steps[7]["parameter"]);
    assert_eq!(lines[7]["values"], steps[7]["values"]);
}

#[test]
fn a_run_that_cannot_continue_keeps_its_steps_and_says_why() {
    // One Newton iteration and no step cuts: the first large rotation step cannot converge.
    let dir = tmp("stop");
    std::fs::create_dir_all(&dir).unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(studies().join("cantilever_moment.json")).unwrap()).unwrap();
    doc["solver"] = serde_json::json!({"max_iterations": 2, "max_step_cuts": 0, "method": "stepping"});
    let path = dir.join("stop.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = exe().args(["run", "--quiet", "--out"]).arg(&dir).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    assert!(r["status"].as_str().unwrap().starts_with("stopped: Newton did not converge"), "{}", r["status"]);
    let n = std::fs::read_to_string(dir.join("steps.jsonl")).unwrap().lines().count();
    assert_eq!(n, r["branches"][0]["steps"].as_array().unwrap().len());
    assert!(n >= 1);
}

#[test]
fn a_continuation_that_runs_out_of_steps_says_so() {
    let dir = tmp("maxsteps");
    std::fs::create_dir_all(&dir).unwrap();
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(studies().join("cantilever_moment.json")).unwrap()).unwrap();
    doc["continuation"] = serde_json::json!({"max_steps": 3});
    let path = dir.join("short.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = exe().args(["run", "--quiet", "--out"]).arg(&dir).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let status = r["status"].as_str().unwrap();
    let last = r["branches"][0]["steps"].as_array().unwrap().last().unwrap().clone();
    // Where (branch, step, parameter), why, and what to try.
    let where_ = format!("stopped: branch 0 after step {} (p = {})", last["step"], last["parameter"]);
    assert!(status.starts_with(&where_), "{status} does not start with {where_}");
    assert!(
        status.contains("maximum number of steps (3)") && status.contains("raise /continuation/max_steps"),
        "{status}"
    );
    assert!(r["branches"][0]["steps"].as_array().unwrap().len() >= 4);
    // The same text is the last line the run prints, also with --quiet.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().last(), Some(status), "{stderr}");
}

#[test]
fn bench_reports_speed_against_error() {
    let dir = tmp("bench");
    let out = exe().args(["bench", "--quick", "--out"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    let rows = report["rows"].as_array().unwrap();
    for r in rows {
        assert!(r["equations"].as_u64().unwrap() > 0 && r["wall_s"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["peak_mb"].as_f64().unwrap() > 0.0, "{r}");
    }
    // Errors against the references (Scordelis-Lo 0.3006; disc j11^2) fall under refinement.
    for problem in ["scordelis_lo", "clamped_disc"] {
        let e: Vec<f64> = rows
            .iter()
            .filter(|r| r["problem"] == problem)
            .map(|r| r["relative_error"].as_f64().unwrap().abs())
            .collect();
        assert_eq!(e.len(), 2, "two meshes of {problem}");
        assert!(e[0] < 0.1 && e[1] < e[0], "{problem}: {e:?}");
    }
    assert!(!report["newton"].as_array().unwrap().is_empty());
    assert!(dir.join("bench.md").exists() && dir.join("plots").join("bench.png").exists());
}
