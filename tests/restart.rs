//! Crashes and restarts: a run killed at any point (SIGKILL) and restarted from its directory
//! produces the same `result.json` as an uninterrupted run — steps, events (folds,
//! bifurcations, turning points, Maxwell points), switched branches and mode files — a torn last
//! line or record is tolerated, a directory of another study or mesh is refused, and a
//! directory is used by one run at a time.

#[path = "common/shipped.rs"]
mod shipped;
use serde_json::Value;
use shipped::shipped;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stimshell"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stimshell-restart-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The snap-through roof on a coarse mesh with branch switching: two folds, two bifurcations,
/// the asymmetric branches that join them, turning points and a Maxwell point, in a few seconds.
fn roof() -> Value {
    let mut d = shipped("panel_snap_through.json");
    d["discretization"]["elements"] = serde_json::json!([4, 4]);
    d["continuation"] = serde_json::json!({"ds_max": 1.0, "branch_depth": 1, "max_steps": 40});
    d
}

fn write_study(dir: &Path, doc: &Value) -> PathBuf {
    let p = dir.join("study.json");
    std::fs::write(&p, doc.to_string()).unwrap();
    p
}

fn run(study: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    exe().args(["run", "--quiet", "--out"]).arg(out).arg(study).args(extra).output().unwrap()
}

fn result(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap()
}

/// Equal JSON up to 1e-10 relative in numbers, ignoring the costs and the run's notes.
fn assert_same(a: &Value, b: &Value, at: &str) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys = |m: &serde_json::Map<String, Value>| {
                m.keys().filter(|k| !["timing", "warnings"].contains(&k.as_str())).cloned().collect::<Vec<_>>()
            };
            assert_eq!(keys(x), keys(y), "keys at {at}");
            for k in keys(x) {
                assert_same(&x[&k], &y[&k], &format!("{at}/{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "length at {at}");
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                assert_same(p, q, &format!("{at}/{i}"));
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-10 * x.abs().max(y.abs()), "{at}: {x} vs {y}");
        }
        _ => assert_eq!(a, b, "at {at}"),
    }
}

/// The mode files of a run directory, by name, parsed.
fn modes(dir: &Path) -> Vec<(String, Value)> {
    let mut out: Vec<(String, Value)> = std::fs::read_dir(dir.join("modes"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().extension().is_some_and(|x| x == "json"))
                .map(|e| {
                    let v = serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap()).unwrap();
                    (e.file_name().to_string_lossy().into_owned(), v)
                })
                .collect()
        })
        .unwrap_or_default();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn assert_same_run(reference: &Path, restarted: &Path) {
    assert_same(&result(reference), &result(restarted), "result.json");
    let (a, b) = (modes(reference), modes(restarted));
    assert_eq!(a.iter().map(|m| &m.0).collect::<Vec<_>>(), b.iter().map(|m| &m.0).collect::<Vec<_>>());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_same(x, y, name);
    }
}

#[test]
fn a_run_killed_anywhere_and_restarted_equals_the_uninterrupted_run() {
    let base = tmp("kill");
    let study = write_study(&base, &roof());
    let reference = base.join("reference");
    let t0 = Instant::now();
    let out = run(&study, &reference, &[]);
    let wall = t0.elapsed();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = result(&reference);
    let kinds: Vec<&str> = r["events"].as_array().unwrap().iter().map(|e| e["kind"].as_str().unwrap()).collect();
    for k in ["fold", "bifurcation", "maxwell", "turning_point"] {
        assert!(kinds.contains(&k), "the reference run should have a {k}: {kinds:?}");
    }
    assert!(r["branches"].as_array().unwrap().len() >= 3, "switched branches");
    // Kill points spread over the run (the machine's speed varies, so they land at different
    // steps from run to run; each is a valid crash).
    let mut killed = 0;
    for (i, frac) in [0.12, 0.31, 0.5, 0.69, 0.88].iter().enumerate() {
        let dir = base.join(format!("killed{i}"));
        let mut child = exe()
            .args(["run", "--quiet", "--out"])
            .arg(&dir)
            .arg(&study)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(wall.mul_f64(*frac));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if dir.join("result.json").exists() {
            continue; // finished before the kill on a fast machine: nothing to restart
        }
        killed += 1;
        let again = run(&study, &dir, &["--restart", dir.to_str().unwrap()]);
        assert!(again.status.success(), "restart {i}: {}", String::from_utf8_lossy(&again.stderr));
        assert_same_run(&reference, &dir);
    }
    assert!(killed >= 3, "only {killed} of 5 runs were killed before they finished");
}

#[test]
fn a_torn_last_line_and_record_are_ignored_and_the_restart_recomputes_them() {
    let base = tmp("torn");
    let study = write_study(&base, &roof());
    let (reference, dir) = (base.join("reference"), base.join("torn"));
    assert!(run(&study, &reference, &[]).status.success());
    assert!(run(&study, &dir, &[]).status.success());
    // A crash in the middle of writing step 20: half its line and half its state record.
    let steps = std::fs::read_to_string(dir.join("steps.jsonl")).unwrap();
    let lines: Vec<&str> = steps.split_inclusive('\n').collect();
    let head: String = lines[..20].concat();
    std::fs::write(dir.join("steps.jsonl"), format!("{head}{}", &lines[20][..lines[20].len() / 2])).unwrap();
    let (states, _) = stimshell::results::states::StateFile::open(&dir.join("states.bin")).unwrap();
    let cut = (states.end_of(19) + states.end_of(20)) / 2;
    std::fs::OpenOptions::new().write(true).open(dir.join("states.bin")).unwrap().set_len(cut).unwrap();
    std::fs::remove_file(dir.join("result.json")).unwrap();
    // Post-processing reads the complete records and warns.
    let vtk = exe().arg("vtk").arg(&dir).output().unwrap();
    assert!(vtk.status.success(), "{}", String::from_utf8_lossy(&vtk.stderr));
    assert!(String::from_utf8_lossy(&vtk.stderr).contains("incomplete"), "{}", String::from_utf8_lossy(&vtk.stderr));
    let step_files = std::fs::read_dir(dir.join("vtk"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().starts_with("step_"))
        .count();
    assert_eq!(step_files, 20, "steps 0..=19 are complete");
    let again = run(&study, &dir, &["--restart", dir.to_str().unwrap()]);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert_same_run(&reference, &dir);
}

#[test]
fn a_restart_from_a_chosen_step_into_another_directory_equals_the_uninterrupted_run() {
    let base = tmp("from");
    let study = write_study(&base, &roof());
    let (reference, copy) = (base.join("reference"), base.join("copy"));
    assert!(run(&study, &reference, &[]).status.success());
    let r = result(&reference);
    // A located fold is inside a step: the restart moves back to the path state before it.
    let fold = r["events"].as_array().unwrap().iter().find(|e| e["kind"] == "fold").unwrap()["step"].as_u64().unwrap();
    let out = run(&study, &copy, &["--restart", reference.to_str().unwrap(), "--from-step", &fold.to_string()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&reference, &copy);
    let notes = result(&copy)["warnings"].to_string();
    assert!(notes.contains(&format!("step {fold} is a located point inside a step")), "{notes}");
    // The source directory is untouched.
    assert_same(&result(&reference), &r, "reference after");
}

#[test]
fn a_restart_refuses_a_directory_of_another_study_or_mesh() {
    let base = tmp("other");
    let study = write_study(&base, &roof());
    let dir = base.join("run");
    assert!(run(&study, &dir, &[]).status.success());
    let before = std::fs::read_to_string(dir.join("steps.jsonl")).unwrap();
    for (what, change) in [("thickness", "/material/thickness"), ("mesh", "/discretization/elements/0")] {
        let mut doc = roof();
        let v = doc.pointer(change).unwrap().as_f64().unwrap();
        *doc.pointer_mut(change).unwrap() =
            if what == "mesh" { serde_json::json!(6) } else { serde_json::json!(v * 1.01) };
        let other = base.join(format!("{what}.json"));
        std::fs::write(&other, doc.to_string()).unwrap();
        let out = run(&other, &dir, &["--restart", dir.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{what}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("another study"), "{what}: {err}");
        assert_eq!(std::fs::read_to_string(dir.join("steps.jsonl")).unwrap(), before, "{what}: the run was changed");
    }
    // A directory that is not a run at all.
    let empty = tmp("other-empty");
    let out = run(&study, &base.join("x"), &["--restart", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a stimshell run directory"));
}

#[test]
fn one_run_at_a_time_per_directory_and_a_rerun_moves_the_old_results_away() {
    let base = tmp("lock");
    let study = write_study(&base, &roof());
    let dir = base.join("run");
    let mut first = exe().args(["run", "--quiet", "--out"]).arg(&dir).arg(&study).spawn().unwrap();
    // Wait until the first run holds the directory (it writes run.json after locking).
    let t0 = Instant::now();
    while !dir.join("run.json").exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = run(&study, &dir, &[]);
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("in use by another stimshell run") && err.contains(&first.id().to_string()), "{err}");
    assert!(first.wait().unwrap().success());
    let old = result(&dir);
    // A re-run killed early leaves no stale result.json: the old run is in previous/.
    let mut rerun = exe().args(["run", "--quiet", "--out"]).arg(&dir).arg(&study).spawn().unwrap();
    let t0 = Instant::now();
    while !dir.join("previous/result.json").exists() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(5));
    }
    rerun.kill().unwrap();
    rerun.wait().unwrap();
    assert!(!dir.join("result.json").exists(), "a stale result.json would show the old run as the new one");
    assert_same(&result(&dir.join("previous")), &old, "previous");
    let plot = exe().arg("plot").arg(&dir).output().unwrap();
    assert_eq!(plot.status.code(), Some(2), "plot of a run without result.json");
}

#[test]
fn a_stepping_run_records_every_state_for_vtk_shape_and_restart() {
    let base = tmp("stepping");
    let mut doc = shipped("cantilever_moment.json");
    doc["parameter"]["steps"] = 8.into();
    doc["solver"] = serde_json::json!({"tolerance": 1e-10, "max_iterations": 40, "method": "stepping"});
    let study = write_study(&base, &doc);
    let (reference, dir) = (base.join("reference"), base.join("restarted"));
    assert!(run(&study, &reference, &[]).status.success());
    let n = result(&reference)["branches"][0]["steps"].as_array().unwrap().len();
    assert!(n >= 9);
    let vtk = exe().arg("vtk").arg(&reference).output().unwrap();
    assert!(vtk.status.success(), "{}", String::from_utf8_lossy(&vtk.stderr));
    assert!(
        String::from_utf8_lossy(&vtk.stdout).starts_with(&format!("{n} step files")),
        "{}",
        String::from_utf8_lossy(&vtk.stdout)
    );
    let shape = exe().arg("shape").arg(&reference).args(["--steps", &format!("0,{},last", n / 2)]).output().unwrap();
    assert!(shape.status.success(), "{}", String::from_utf8_lossy(&shape.stderr));
    assert_eq!(String::from_utf8_lossy(&shape.stdout).lines().count(), 3);
    let out = run(&study, &dir, &["--restart", reference.to_str().unwrap(), "--from-step", "4"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&reference, &dir);
}

/// Restarts from steps spread over the whole run (every 7th, on every branch), each into its own
/// directory, all equal to the uninterrupted run: the kill test's points are random, these are
/// not (a restart on a switched branch must keep that branch's visited states, for one).
#[test]
fn restarts_from_steps_across_all_branches_equal_the_uninterrupted_run() {
    let base = tmp("sweep");
    let study = write_study(&base, &roof());
    let reference = base.join("reference");
    assert!(run(&study, &reference, &[]).status.success());
    let n = result(&reference)["branches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["steps"].as_array().unwrap().len())
        .sum::<usize>();
    for k in (3..n).step_by(7) {
        let dir = base.join(format!("from{k}"));
        let out = run(&study, &dir, &["--restart", reference.to_str().unwrap(), "--from-step", &k.to_string()]);
        assert!(out.status.success(), "from step {k}: {}", String::from_utf8_lossy(&out.stderr));
        assert_same_run(&reference, &dir);
    }
}

/// A restart inside the first branch of a double crossing (the clamped disc's n = 1 pair)
/// rebuilds the branches planned along the pair's second mode from the parent's recorded
/// eigenspace: the same run as the uninterrupted one.
#[test]
fn a_restart_keeps_the_branches_of_a_double_crossing() {
    let base = tmp("double");
    let mut d = shipped("clamped_disc_compression.json");
    d["parameter"]["end"] = serde_json::json!(1.85e-4);
    d["parameter"]["steps"] = serde_json::json!(8);
    d["stability"] = serde_json::json!({"eigenvalues": 0});
    d["continuation"] = serde_json::json!({"branch_depth": 1, "branch_at": {"bifurcations": [1]}});
    let study = write_study(&base, &d);
    let reference = base.join("reference");
    assert!(run(&study, &reference, &[]).status.success());
    let r = result(&reference);
    let branches = r["branches"].as_array().unwrap();
    assert_eq!(branches.iter().filter(|b| b["mode"] == 1).count(), 2, "branches along the second mode");
    let inside = branches.iter().find(|b| b["id"] == 1).unwrap()["steps"][3]["step"].as_u64().unwrap();
    let dir = base.join("restarted");
    let out = run(&study, &dir, &["--restart", reference.to_str().unwrap(), "--from-step", &inside.to_string()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_same_run(&reference, &dir);
}
