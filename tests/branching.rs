//! Which critical points a run locates (`/continuation/locate`) and where it switches branches
//! (`/continuation/branch_at`, `/continuation/max_branches`), on the hinged snap-through roof:
//! two folds and, between them, two symmetry-breaking bifurcations joined by one loop of
//! asymmetric states.

#[path = "common/shipped.rs"]
mod shipped;

use serde_json::json;
use shipped::shipped;
use stimshell::study::{self, runner};

/// Runs the roof with `continuation` merged into its own settings.
fn roof(tag: &str, continuation: serde_json::Value) -> (runner::RunSummary, serde_json::Value) {
    let mut d = shipped("panel_snap_through.json");
    let c = d["continuation"].as_object_mut().expect("the roof sets its continuation");
    c.extend(continuation.as_object().unwrap().clone());
    let loaded = study::parse(&d.to_string(), tag).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-branching-{tag}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let r = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    (s, r)
}

fn critical(s: &runner::RunSummary, kind: &str) -> Vec<f64> {
    s.events.iter().filter(|e| e.kind == kind && e.branch == 0).map(|e| e.parameter).collect()
}

fn regular(s: &runner::RunSummary) -> Vec<f64> {
    s.steps.iter().filter(|r| r.kind == "regular").map(|r| r.parameter).collect()
}

/// Location off changes nothing of the path: the same regular steps to the last bit, no fold or
/// bifurcation point, and at least the events' work saved. Folds alone: the same folds as the
/// full run (the bifurcations are passed), and the first against the converged reference
/// 2.225359816 (bench case panel_snap_through; this 8×8 mesh is 2.7e-4 above it).
#[test]
fn locating_less_keeps_the_path_and_its_folds() {
    let (all, _) = roof("all", json!({}));
    let (none, _) = roof("none", json!({"locate": []}));
    let (folds, _) = roof("folds", json!({"locate": ["fold"]}));
    assert_eq!(critical(&all, "fold").len(), 2);
    assert_eq!(critical(&all, "bifurcation").len(), 2);
    assert_eq!(regular(&none), regular(&all), "the located points are extra records, not other steps");
    assert!(none.events.iter().all(|e| e.kind != "fold" && e.kind != "bifurcation"), "{:?}", none.events);
    let events_work: usize = all.events.iter().filter_map(|e| e.factorizations).sum();
    assert!(
        none.timing.factorizations + events_work <= all.timing.factorizations,
        "unlocated {} + events {events_work} vs located {}",
        none.timing.factorizations,
        all.timing.factorizations
    );
    // The path passes the folds: it reaches its load bound after coming back from the snap.
    assert!(none.steps.iter().any(|r| r.kind == "bound"));
    assert_eq!(critical(&folds, "fold"), critical(&all, "fold"));
    assert!(critical(&folds, "bifurcation").is_empty());
    let p_max = critical(&folds, "fold")[0];
    assert!(((p_max - 2.225359816) / 2.225359816).abs() < 3e-3, "{p_max}");
}

/// Where branch switching leaves: the first bifurcation only, the second by index or by a
/// parameter range. Each branch is the loop of asymmetric states and comes back to the main path
/// at the other bifurcation, where it turns (the bifurcating branch of a symmetric pitchfork is
/// even in the mode's amplitude): its fold is recognized as that located bifurcation (its step's
/// interpolation turns within a fiftieth of a step of it) at one factorization. Before, the
/// augmented Newton (singular there) and then a regula falsi whose correctors landed on either
/// path took 74 factorizations and put it 1.1e-7 off with an error estimate of 4e-10.
#[test]
fn branches_leave_from_the_selected_bifurcations_only() {
    let (first, r) = roof("first", json!({"branch_depth": 1, "branch_at": {"first": 1}}));
    let bif = critical(&first, "bifurcation");
    let branches = r["branches"].as_array().unwrap();
    assert_eq!(branches.len(), 3, "the main path and the two directions of one bifurcation");
    let parent = |b: &serde_json::Value| first.events[b["parent_event"].as_u64().unwrap() as usize].parameter;
    assert!(branches[1..].iter().all(|b| parent(b) == bif[0]), "{bif:?}");
    let turns_at = |s: &runner::RunSummary, p: f64| {
        let turn = s.events.iter().find(|e| e.branch == 1 && e.kind == "fold").expect("the loop turns");
        assert_eq!(turn.parameter, p);
        assert_eq!(turn.located_by, Some(stimshell::path::continuation::Location::Crossing));
        assert!(turn.factorizations.unwrap() <= 15, "{turn:?}");
    };
    turns_at(&first, bif[1]);

    for (tag, at) in [("index", json!({"bifurcations": [1]})), ("range", json!({"parameter_range": [0.8, 1.0]}))] {
        let (s, r) = roof(tag, json!({"branch_depth": 1, "branch_at": at}));
        let branches = r["branches"].as_array().unwrap();
        assert_eq!(branches.len(), 3, "{tag}");
        let parent = |b: &serde_json::Value| s.events[b["parent_event"].as_u64().unwrap() as usize].parameter;
        assert!(branches[1..].iter().all(|b| parent(b) == bif[1]), "{tag}");
        turns_at(&s, bif[0]);
    }
}

/// The cap: three branches of the four, the fourth named in a warning.
#[test]
fn max_branches_caps_the_run_and_says_what_it_left() {
    let (s, r) = roof("cap", json!({"branch_depth": 1, "max_branches": 3}));
    assert_eq!(r["branches"].as_array().unwrap().len(), 4);
    let w = s.warnings.iter().find(|w| w.contains("max_branches")).expect("a warning");
    assert!(w.contains("1 of the 2 branches") && w.contains("p = 0.91005645"), "{w}");
}

/// The settings are checked before any work, with the field and the accepted range.
#[test]
fn branch_and_location_settings_are_validated() {
    let with = |c: serde_json::Value| {
        let mut d = shipped("panel_snap_through.json");
        d["continuation"].as_object_mut().unwrap().extend(c.as_object().unwrap().clone());
        study::parse(&d.to_string(), "v").expect_err("rejected")
    };
    let has = |err: &study::StudyError, path: &str, needle: &str| {
        assert!(err.errors.iter().any(|e| e.path == path && e.message.contains(needle)), "{path}: {err}");
    };
    has(&with(json!({"branch_at": {"first": 1}})), "/continuation/branch_at", "branch_depth");
    has(&with(json!({"branch_depth": 1, "max_branches": 0})), "/continuation/max_branches", "1 or more");
    has(&with(json!({"branch_depth": 1, "branch_at": {"first": 0}})), "/continuation/branch_at/first", "1 or more");
    let range = json!({"branch_depth": 1, "branch_at": {"parameter_range": [1.0, 0.5]}});
    has(&with(range), "/continuation/branch_at/parameter_range", "min ≤ max");
    let twice = json!({"branch_depth": 1, "branch_at": {"bifurcations": [1, 1]}});
    has(&with(twice), "/continuation/branch_at/bifurcations", "distinct");
    has(&with(json!({"branch_depth": 1, "locate": ["fold"]})), "/continuation/locate", "bifurcation");
    has(&with(json!({"locate": ["fold", "fold"]})), "/continuation/locate", "at most once");
    has(&with(json!({"locate": ["cusp"]})), "/continuation/locate/0", "must be one of \"fold\", \"bifurcation\"");
}

/// The model of revolution switches by the same selection: the free annulus buckles at
/// t_c = 0.0286290 (tests/revolution.rs); a range without it follows no branch, one with it both.
#[test]
fn the_model_of_revolution_selects_alike() {
    let branches = |range: [f64; 2]| {
        let mut d = shipped("annulus_critical_thickness.json");
        d["model"] = json!("axisymmetric");
        d["continuation"] = json!({"branch_depth": 1, "branch_at": {"parameter_range": range}});
        let loaded = study::parse(&d.to_string(), "rev").unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-branching-rev-{}-{}", range[0], std::process::id()));
        let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let t_c = critical(&s, "bifurcation")[0];
        assert!((t_c / 0.0286290 - 1.0).abs() < 1e-4, "{t_c}");
        s.branches.len()
    };
    assert_eq!(branches([0.03, 0.05]), 1);
    assert_eq!(branches([0.028, 0.029]), 3);
}
