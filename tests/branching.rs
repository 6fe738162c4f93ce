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

/// A double crossing (the clamped disc's n = 1 pair under radial compression, j₂,₁² =
/// 26.3746): reported with its multiplicity and both modes, which are the pair's combinations
/// even and odd under the disc's reflection θ → −θ (checked here on the written control-point
/// displacements, independently of how the run chose them: measured 2.6e-14 and 8.8e-14 of
/// the peak; 1.2e-14 and 1.3e-13 on the shorter path of the restart test), and switched along each mode in both directions. The four branches are congruent
/// (the 8×16 polar mesh has the disc's quarter-turn symmetry, which carries the even mode's
/// branch onto the odd one's): the same energy at the end to 2.5e-13 (measured 1.9e-14), and
/// each completes. Along them the pair's other mode — the rotation of the n = 1 state, neutral
/// but for the mesh — stays within round-off of zero and its sign changes at random (60 times
/// on this path): none is located as a bifurcation, and the run says so.
#[test]
fn a_double_crossing_switches_along_each_mode() {
    let mut d = shipped("clamped_disc_compression.json");
    d["parameter"]["end"] = json!(2.2e-4);
    d["parameter"]["steps"] = json!(10);
    d["stability"] = json!({"eigenvalues": 0});
    d["continuation"] = json!({"branch_depth": 1, "branch_at": {"bifurcations": [1]}});
    let loaded = study::parse(&d.to_string(), "double").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-branching-double-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    let main: Vec<_> = s.events.iter().filter(|e| e.branch == 0).collect();
    assert_eq!(main.len(), 2, "{main:?}");
    let pair = main[1];
    assert_eq!((pair.multiplicity, pair.negative_eigenvalues), (Some(2), Some([1, 3])));
    // N = E t e/(1 − ν) in units of D/R²: the located pair on this mesh 1.6e-4 above j₂,₁².
    let k = 0.01 * pair.parameter / (1.0 - 0.3) / (1e-6 / (12.0 * (1.0 - 0.09)));
    assert!((k / 26.3746 - 1.0).abs() < 3e-4, "k = {k}");
    assert_eq!(pair.further_modes.len(), 1);
    // Located by the secant on the pair's mean eigenvalue within the budget of issue #10
    // (measured 5 factorizations; bisection took 31).
    assert_eq!(pair.located_by, Some(stimshell::path::continuation::Location::ClusterSecant));
    assert!(pair.factorizations.unwrap() <= 15, "{:?}", pair.factorizations);

    // Parities on the control net: 9 rows of 16 periodic azimuthal functions off the C¹ pole
    // (index i + 9 j); the reflection maps azimuthal function j to (c − j) mod 16 for one c.
    let z = |file: &str| -> Vec<f64> {
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(file)).unwrap()).unwrap();
        m["displacements"].as_array().unwrap()[..144].iter().map(|d| d[2].as_f64().unwrap()).collect()
    };
    let (even, odd) = (z(pair.mode.as_ref().unwrap()), z(&pair.further_modes[0].file));
    let peak = |w: &[f64]| w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let parity = |w: &[f64], c: usize, sign: f64| {
        (0..144).map(|a| (w[a] - sign * w[a % 9 + 9 * ((c + 16 - a / 9) % 16)]).abs()).fold(0.0, f64::max) / peak(w)
    };
    let c = (0..16).min_by(|&a, &b| parity(&even, a, 1.0).total_cmp(&parity(&even, b, 1.0))).unwrap();
    println!("parities: even {:.1e}, odd {:.1e} (c = {c})", parity(&even, c, 1.0), parity(&odd, c, -1.0));
    assert!(parity(&even, c, 1.0) < 1.5e-12 && parity(&odd, c, -1.0) < 1.5e-12);

    let from_pair: Vec<_> = s.branches.iter().filter(|b| b.parent_event == Some(pair_index(&s, pair))).collect();
    let mut leaves: Vec<(usize, f64)> = from_pair.iter().map(|b| (b.mode, b.direction)).collect();
    leaves.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(leaves, vec![(0, -1.0), (0, 1.0), (1, -1.0), (1, 1.0)]);
    let end_energy: Vec<f64> = from_pair
        .iter()
        .map(|b| {
            assert_eq!(b.status, "completed", "branch {}", b.id);
            let last = s.steps.iter().rfind(|r| r.branch == b.id).unwrap();
            assert_eq!(last.parameter, 2.2e-4);
            last.energy.unwrap()
        })
        .collect();
    assert!(s.events.iter().all(|e| e.branch == 0), "events on the switched branches: {:?}", s.events);
    assert!(
        s.warnings.iter().any(|w| w.contains("change(s) of the unstable count were not located")),
        "{:?}",
        s.warnings
    );
    let spread = end_energy.iter().fold(0.0f64, |m, e| m.max((e / end_energy[0] - 1.0).abs()));
    println!("end energies {end_energy:?}, spread {spread:.1e}");
    assert!(spread < 2.5e-13);
}

fn pair_index(s: &runner::RunSummary, e: &stimshell::results::EventRecord) -> usize {
    s.events.iter().position(|x| std::ptr::eq(x, e)).unwrap()
}
