//! Continuation on shell studies: agreement with load stepping, snap-through and snap-back
//! panels, the snap bracelet's fold, and exact restarts.

use serde_json::Value;
use std::path::{Path, PathBuf};
use stimshell::study;
use stimshell::study::runner::{self, RunOptions, RunSummary};

fn doc(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies").join(name);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn dir(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("stimshell-cont-{tag}-{}", std::process::id()))
}

fn run(d: &Value, tag: &str, opts: &RunOptions) -> RunSummary {
    let loaded = study::parse(&d.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    runner::run_with(&loaded, &dir(tag), &mut |_| {}, opts).unwrap()
}

#[path = "common/converged.rs"]
mod converged;

fn assert_converged(s: &RunSummary, tol: f64) {
    converged::assert_converged(&s.steps, tol);
}

#[test]
fn cantilever_continuation_agrees_with_load_stepping() {
    let mut d = doc("cantilever_moment.json");
    d["solver"] = serde_json::json!({"tolerance": 1e-11, "max_iterations": 40, "method": "stepping"});
    let stepping = run(&d, "cm-step", &RunOptions::default());
    d["solver"]["method"] = "continuation".into();
    d["parameter"]["targets"] = serde_json::json!([0.25, 0.5, 0.75]);
    let cont = run(&d, "cm-cont", &RunOptions::default());
    assert_eq!(cont.status, "completed");
    assert_converged(&cont, 1e-11);
    let mut compared = 0;
    for t in [0.25, 0.5, 0.75, 1.0] {
        let a = stepping.steps.iter().find(|r| r.parameter == t).unwrap();
        let b = cont.steps.iter().find(|r| r.parameter == t && (r.kind == "target" || r.kind == "bound")).unwrap();
        for k in ["u_tip", "w_tip"] {
            let diff = (a.values[k] - b.values[k]).abs() / 12.0;
            assert!(diff < 1e-6, "{k} at {t}: stepping {} vs continuation {}", a.values[k], b.values[k]);
            compared += 1;
        }
    }
    assert_eq!(compared, 8);
}

fn folds(s: &RunSummary) -> Vec<f64> {
    s.events.iter().filter(|e| e.kind == "fold").map(|e| e.parameter).collect()
}

#[test]
fn panel_snaps_through() {
    let s = run(&doc("panel_snap_through.json"), "snap-through", &RunOptions::default());
    assert_eq!(s.status, "completed");
    assert_converged(&s, 1e-9);
    let f = folds(&s);
    assert_eq!(f.len(), 2, "load maximum and minimum: {f:?}");
    // The load maximum is a maximum: every step before the load minimum has a lower load.
    let second = s.steps.iter().position(|r| r.kind == "fold" && r.parameter == f[1]).unwrap();
    assert!(s.steps[..second].iter().filter(|r| r.kind == "regular").all(|r| r.parameter < f[0]));
    assert!(f[1] < f[0]);
    let last = s.steps.last().unwrap();
    assert_eq!(last.parameter, 3.0);
    // Folds are limit points (mode not orthogonal to the load); the asymmetric modes found on
    // the unstable stretch are bifurcations (φ·R_p = 0 by symmetry).
    let maxwell: Vec<f64> = s.events.iter().filter(|e| e.kind == "maxwell").map(|e| e.parameter).collect();
    // Bistable between the load minimum and maximum: the two stable stretches' energies cross once.
    assert_eq!(maxwell.len(), 1, "{maxwell:?}");
    assert!(maxwell[0] > f[1] && maxwell[0] < f[0]);
    for e in s.events.iter().filter(|e| e.kind != "maxwell") {
        let a = e.alignment.unwrap();
        match e.kind.as_str() {
            "fold" => assert!(a > 1e-2, "fold alignment {a}"),
            "bifurcation" => assert!(a < 1e-5, "bifurcation alignment {a}"),
            k => panic!("unexpected event {k}"),
        }
        // Each event's mode is written as JSON and as a VTK grid whose points parse back.
        let mode = dir("snap-through").join(e.mode.as_ref().unwrap());
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&mode).unwrap()).unwrap();
        assert_eq!(json["displacements"].as_array().unwrap().len(), 11 * 11);
        let vts = std::fs::read_to_string(mode.with_extension("vts")).unwrap();
        let points = vts.split("Name=\"Points\"").nth(1).unwrap().split('>').nth(1).unwrap().split('<').next().unwrap();
        let coords: Vec<f64> = points.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert_eq!(coords.len(), 3 * 33 * 33, "4 samples per element on 8×8 elements");
        assert!(vts.contains("Name=\"mode\""));
    }
    // Folds are refined by Newton on the minimally augmented system, to |Δp| ≤ 1e-8 relative.
    for e in s.events.iter().filter(|e| e.kind == "fold") {
        assert_eq!(e.located_by, Some(stimshell::path::continuation::Location::MinimallyAugmented), "{e:?}");
        assert!(e.parameter_error.unwrap() <= 1e-8 * e.parameter.abs(), "{e:?}");
    }
    // The located critical points have a zero eigenvalue of (K_T, M).
    for e in s.events.iter().filter(|e| e.kind != "maxwell") {
        assert!(e.eigenvalue.unwrap().abs() < 1e-8, "eigenvalue {:?}", e.eigenvalue);
    }
}

#[test]
fn panel_snaps_back() {
    let s = run(&doc("panel_snap_back.json"), "snap-back", &RunOptions::default());
    assert_eq!(s.status, "completed");
    assert_converged(&s, 1e-9);
    assert!(folds(&s).len() >= 2, "load turning points: {:?}", folds(&s));
    let w: Vec<f64> = s.steps.iter().map(|r| r.values["w_center"]).collect();
    let turns = w.windows(3).filter(|x| (x[1] - x[0]) * (x[2] - x[1]) < 0.0).count();
    assert!(turns >= 2, "the central deflection must turn back and forth: {turns}");
    // Its turning points are events of their own, located between steps: checked against a run
    // with a quarter of the largest step (measured: p agrees to 2.7e-5 and 3.8e-4, inside the
    // reported errors 2.1e-3 and 1.4e-2; w to 1e-4 relative).
    let turning = |s: &RunSummary| -> Vec<(f64, f64, f64)> {
        s.events
            .iter()
            .filter(|e| e.kind == "turning_point" && e.output.as_deref() == Some("w_center"))
            .map(|e| (e.parameter, e.parameter_error.unwrap(), e.values["w_center"]))
            .collect()
    };
    let mut d = doc("panel_snap_back.json");
    d["continuation"]["ds_max"] = 0.075.into();
    let fine = run(&d, "snap-back-fine", &RunOptions::default());
    let (a, b) = (turning(&s), turning(&fine));
    println!("w_center turning points: {a:?}\n  with ds_max/4: {b:?}");
    assert_eq!(a.len(), 2, "{a:?}");
    assert_eq!(b.len(), 2, "{b:?}");
    for ((p, err, w), (pf, errf, wf)) in a.iter().zip(&b) {
        assert!((p - pf).abs() <= *err, "turning point at p = {p} ± {err} vs {pf}");
        assert!(errf < err, "the error estimate falls with the step");
        assert!((w - wf).abs() <= 1e-3 * w.abs(), "w {w} vs {wf}");
    }
}

#[test]
fn snap_bracelet_unrolls_and_snaps_near_the_inextensible_threshold() {
    let mut d = doc("cylinder_natural_curvature.json");
    d["material"]["thickness"] = 0.01.into();
    d["continuation"] = serde_json::json!({"max_steps": 30});
    let s = run(&d, "bracelet", &RunOptions::default());
    assert!(s.status.contains("maximum number of steps"), "{}", s.status);
    let f = folds(&s);
    assert!(!f.is_empty(), "the snap (fold) must be found");
    // Inextensible branch I loses stability at kR = 1/(1+ν) = 2/3; finite length and
    // stretching shift it a little (0.653 on this mesh).
    assert!((f[0] - 2.0 / 3.0).abs() < 0.05, "fold at kR = {}", f[0]);
    // Until the fold it unrolls: the distance between the free edges grows monotonically.
    let before: Vec<f64> = s.steps.iter().take_while(|r| r.kind != "fold").map(|r| r.values["opening"]).collect();
    assert!(before.windows(2).all(|x| x[1] > x[0]) && before[0] == 2.0, "opening {before:?}");
}
