//! Running a study: the path (load stepping or continuation with its branches) on the
//! [`ShellProblem`], its outputs and result files.

use crate::model::problem::ShellProblem;
use crate::model::ShellModel;
use crate::path::continuation::{self, Point, Settings as ContSettings, Start, Stop};
use crate::path::problem::Problem;
use crate::path::solver::{self, NewtonSettings, SteppingSettings};
use crate::results::recorder::{
    blank, continuation_record, continuation_state, kind_name, main_branch, stepping_record, Recorder, Solve,
};
use crate::results::rundir::{self, DirLock, Prefix};
use crate::results::states::{StateFile, StateHeader, StateRecord};
use crate::results::{self, BranchRecord, EventRecord, ResultWriter, StepRecord, Summary, Timing};
use crate::study::{ContinuationSpec, CriticalKind, LoadedStudy, Method, Study};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod revolution;

/// Summary of a finished run.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Accepted steps (including located events and targets; a restart's kept steps too).
    pub steps: Vec<StepRecord>,
    /// Located events.
    pub events: Vec<EventRecord>,
    /// Branches (the last line of each id).
    pub branches: Vec<BranchRecord>,
    /// Warnings of the run.
    pub warnings: Vec<String>,
    /// Costs.
    pub timing: Timing,
    /// "completed", or "stopped: REASON" when the main path ended early.
    pub status: String,
}

/// How a run starts.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Continue the run in this directory from its step N (None: its last complete state).
    pub restart: Option<(PathBuf, Option<usize>)>,
}

/// One line of progress.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Parameter name.
    pub name: String,
    /// Parameter value.
    pub parameter: f64,
    /// Step index.
    pub step: usize,
    /// Path step length (continuation) or parameter increment.
    pub ds: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Kind of point.
    pub kind: String,
}

/// Why a run failed before it could record results.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad input: the study, an option or a restart directory (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A failure while running or writing (exit code 1).
    #[error("{0}")]
    Failed(String),
}

impl RunError {
    /// Process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Input(_) => 2,
            RunError::Failed(_) => 1,
        }
    }
}

/// Runs a loaded study into `out` (see [`run_with`]).
pub fn run(loaded: &LoadedStudy, out: &Path, log: &mut dyn FnMut(&Progress)) -> Result<RunSummary, RunError> {
    run_with(loaded, out, log, &RunOptions::default())
}

/// Runs a loaded study, streaming each accepted step, event and branch to `out` as it is found
/// and writing `out/result.json` at the end, also when the path stops early. `out` is locked for
/// the run; an earlier run there is moved to `out/previous/`, except when the run restarts from
/// it (`opts.restart` naming `out`), which keeps its records up to the restart step.
pub fn run_with(
    loaded: &LoadedStudy,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let t0 = Instant::now();
    let mut notes = Vec::new();
    match loaded.study.model {
        crate::study::ModelChoice::Patch => {}
        crate::study::ModelChoice::Axisymmetric => {
            let (problem, warnings) = revolution::translate(loaded).map_err(RunError::Input)?;
            return revolution::run(loaded, problem, warnings, (t0, opts), out, log);
        }
        crate::study::ModelChoice::Auto => match revolution::translate(loaded) {
            Ok((problem, mut warnings)) => {
                warnings.push("/model: auto chose the model of revolution (geometry, supports, loads, stimulus and outputs are axisymmetric)".into());
                return revolution::run(loaded, problem, warnings, (t0, opts), out, log);
            }
            Err(why) => notes.push(format!("/model: auto chose the patch model: {why}")),
        },
    }
    let problem = ShellProblem::new(loaded).map_err(|e| RunError::Input(e.to_string()))?;
    run_problem(loaded, problem, t0, out, log, opts, notes)
}

/// What `result.json` says of a symmetry-reduced model's stability classes.
fn stability_classes_json(own: &str, side: &[(String, usize)]) -> serde_json::Value {
    serde_json::json!({
        "own": own,
        "checked": side.iter().map(|(label, rigid)| serde_json::json!({"class": label, "rigid_motions_removed": rigid})).collect::<Vec<_>>(),
        "note": "per symmetry plane, modes even (symmetric) or odd (antisymmetric) across it; the model's own tangent holds the all-symmetric class, every other class is checked at every step on the same tangent with its own conditions; negative_eigenvalues and stable are the whole structure's (the sum over the classes, per class in `families`), rigid motions a class admits are removed",
        // The model and its mirror images: 2^m copies for m planes (the classes are 2^m).
        "copies": side.len() + 1,
        "copies_note": "the whole structure is this many mirror copies of the model: its energies and the loads' work are that many times the recorded ones; `stimshell vtk --mirror` and `stimshell shape --mirror` draw it",
    })
}

/// The run directory `out` (locked by the caller) opened for writing a run of `equations`
/// unknowns: a fresh run (an earlier one moved to `out/previous/`), or a restart's records
/// kept up to its step (`opts.restart`), which it returns.
pub(crate) fn open_run(
    loaded: &LoadedStudy,
    out: &Path,
    opts: &RunOptions,
    equations: usize,
    warnings: &mut Vec<String>,
) -> Result<(ResultWriter, Option<Prefix>), RunError> {
    let hash = rundir::study_hash(&loaded.study);
    let header = StateHeader { format: 2, equations, study_hash: hash.clone() };
    Ok(match &opts.restart {
        None => {
            warnings.extend(rundir::move_previous_run(out).map_err(RunError::Failed)?);
            rundir::write_run_json(out, loaded, equations).map_err(RunError::Failed)?;
            (ResultWriter::create(out, &header).map_err(|e| RunError::Failed(e.to_string()))?, None)
        }
        Some((from, step)) => {
            let same = same_dir(from, out);
            let _from_lock = if same { None } else { Some(DirLock::acquire(from).map_err(RunError::Input)?) };
            let prefix = rundir::read_prefix(from, *step, &hash, equations).map_err(RunError::Input)?;
            if !same {
                warnings.extend(rundir::move_previous_run(out).map_err(RunError::Failed)?);
            }
            rundir::keep_prefix(from, out, &prefix).map_err(RunError::Failed)?;
            (ResultWriter::append(out).map_err(|e| RunError::Failed(e.to_string()))?, Some(prefix))
        }
    })
}

/// [`run_with`] on the model admission built and checked (`crate::study::admission::admit_model`).
pub fn run_admitted(
    loaded: &LoadedStudy,
    model: ShellModel,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let t0 = Instant::now();
    let problem = ShellProblem::with_model(loaded, model).map_err(|e| RunError::Input(e.to_string()))?;
    let notes = match (loaded.study.model, revolution::translate(loaded)) {
        (crate::study::ModelChoice::Auto, Err(why)) => vec![format!("/model: auto chose the patch model: {why}")],
        _ => Vec::new(),
    };
    run_problem(loaded, problem, t0, out, log, opts, notes)
}

/// `notes`: what the run says before it starts (the model choice of `/model: auto`).
fn run_problem(
    loaded: &LoadedStudy,
    mut problem: ShellProblem,
    t0: Instant,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
    notes: Vec<String>,
) -> Result<RunSummary, RunError> {
    let s = &loaded.study;
    let _lock = DirLock::acquire(out).map_err(RunError::Input)?;
    let mut warnings = notes;
    warnings.extend(crate::model::pressure_stiffness_note(&problem.model.mesh, s));
    let (writer, prefix) = open_run(loaded, out, opts, problem.dim(), &mut warnings)?;
    for w in &warnings {
        log(&Progress {
            name: String::new(),
            parameter: f64::NAN,
            step: 0,
            ds: 0.0,
            iterations: 0,
            kind: format!("note: {w}"),
        });
    }
    let mut rec = Recorder {
        writer,
        steps: Vec::new(),
        events: Vec::new(),
        branches: Vec::new(),
        warnings,
        log,
        pname: s.parameter.name.clone(),
        branch: 0,
        depth: 0,
        warm: None,
        history: Vec::new(),
        previous: None,
        plans: BTreeMap::new(),
        classes: None,
    };
    let mut extra = BTreeMap::new();
    if let Some((own, side)) = problem.stability_classes() {
        extra.insert("stability_classes".to_string(), stability_classes_json(&own, &side));
        rec.classes = Some((own, side.into_iter().map(|c| c.0).collect()));
    }
    if s.model != crate::study::ModelChoice::Patch {
        let reason = rec.warnings.iter().find(|w| w.starts_with("/model")).cloned();
        extra.insert("model".to_string(), serde_json::json!({"choice": "patch", "reason": reason}));
    }
    if s.stability.linear_buckling > 0 {
        let b = match crate::path::buckling::linear_buckling(&mut problem, s.stability.linear_buckling) {
            Ok((mut b, modes)) => {
                match rec.write_buckling_modes(&problem, &modes, s.parameter.start) {
                    Ok(files) => b["mode_files"] = files.into(),
                    Err(e) => {
                        rec.warnings.push(format!("the linear-buckling modes were not written: {e}"));
                        b["mode_files_error"] = e.into();
                    }
                }
                b
            }
            Err(e) => serde_json::json!({"error": e}),
        };
        extra.insert("linear_buckling".to_string(), b);
    }
    let stepping = s.solver.linear || s.solver.method == Method::Stepping;
    let result = match prefix {
        Some(prefix) => {
            let resumed = resume(&mut rec, prefix, out, &continuation_settings(s));
            match resumed {
                Err(e) => Err(e),
                Ok(last) if stepping => run_stepping(&mut problem, s, &mut rec, Some(last)).map(|()| None),
                Ok(last) => run_continuation(&mut problem, s, &mut rec, Some(last)),
            }
        }
        None if stepping => run_stepping(&mut problem, s, &mut rec, None).map(|()| None),
        None => run_continuation(&mut problem, s, &mut rec, None),
    };
    let status = match &result {
        Ok(None) => "completed".to_string(),
        Ok(Some(end)) => format!("completed ({end})"),
        Err(e) => format!("stopped: {e}"),
    };
    finish(loaded, out, &mut problem, rec, status, extra, t0)
}

/// Maxwell points, the critical curve and `result.json`, once the paths are done.
fn finish(
    loaded: &LoadedStudy,
    out: &Path,
    problem: &mut ShellProblem,
    mut rec: Recorder,
    status: String,
    mut extra: BTreeMap<String, serde_json::Value>,
    t0: Instant,
) -> Result<RunSummary, RunError> {
    let failed = |e: String| RunError::Failed(e);
    let r = add_maxwell_points(&mut rec.writer, &rec.steps, &mut rec.events);
    rec.io(r).map_err(failed)?;
    add_critical_curve(loaded, out, &mut *rec.log, &mut extra)?;
    rec.warnings.extend(round_off_warning(&rec.steps, loaded.study.solver.tolerance));
    let locates_bifurcations =
        loaded.study.continuation.locate.as_ref().is_none_or(|k| k.contains(&CriticalKind::Bifurcation));
    if locates_bifurcations {
        rec.warnings.extend(unlocated_changes(&rec.steps));
    }
    let mut timing = problem.costs();
    timing.total_s = t0.elapsed().as_secs_f64();
    let mut branches: Vec<BranchRecord> = Vec::new();
    for b in rec.branches.iter().rev() {
        if !branches.iter().any(|x| x.id == b.id) {
            branches.push(b.clone());
        }
    }
    branches.sort_by_key(|b| b.id);
    let summary = Summary {
        status: &status,
        steps: &rec.steps,
        events: &rec.events,
        branches: &branches,
        warnings: &rec.warnings,
        timing: &timing,
        extra: &extra,
    };
    results::write_result(out, &loaded.json, &summary).map_err(|e| failed(format!("writing result.json: {e}")))?;
    Ok(RunSummary { steps: rec.steps, events: rec.events, branches, warnings: rec.warnings, timing, status })
}

/// The Maxwell points of the recorded `steps`, written and appended to `events`.
fn add_maxwell_points(
    writer: &mut ResultWriter,
    steps: &[StepRecord],
    events: &mut Vec<EventRecord>,
) -> std::io::Result<()> {
    for mut ev in crate::path::maxwell::maxwell_points(steps) {
        ev.record = steps.len();
        writer.event(&ev)?;
        events.push(ev);
    }
    Ok(())
}

/// The study's critical curve, when it asks for one: computed, written to
/// `out/critical_curve.json` and put into `extra` for `result.json`.
fn add_critical_curve(
    loaded: &LoadedStudy,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    extra: &mut BTreeMap<String, serde_json::Value>,
) -> Result<(), RunError> {
    let Some(cc) = &loaded.study.critical_curve else { return Ok(()) };
    let curve = crate::path::critical_curve::critical_curve(loaded, cc, log);
    let text = serde_json::to_string_pretty(&curve).expect("serializes");
    std::fs::write(out.join("critical_curve.json"), text)
        .map_err(|e| RunError::Failed(format!("writing critical_curve.json: {e}")))?;
    extra.insert("critical_curve".to_string(), curve);
    Ok(())
}

/// A note when the unstable count changed between two path steps of a branch with no located
/// point between them and dp/ds of one sign (no fold passed): the drivers leave such a change
/// unlocated where the eigenvalue that changed sign is at round-off at both ends of its step,
/// or where a step at its smallest length could not be cut to resolve it.
fn unlocated_changes(steps: &[StepRecord]) -> Option<String> {
    let path = |r: &&StepRecord| r.kind == "regular" || r.kind == "target" || r.kind == "bound";
    let mut at: Vec<(usize, f64)> = Vec::new();
    let mut last: BTreeMap<usize, &StepRecord> = BTreeMap::new();
    for r in steps {
        if let Some(prev) = last.insert(r.branch, r).filter(|p| path(p) && path(&r)) {
            let turned = prev.dp_ds.zip(r.dp_ds).is_some_and(|(x, y)| x * y < 0.0);
            let (na, nb) = (prev.negative_eigenvalues, r.negative_eigenvalues);
            if !turned && na.is_some() && nb.is_some() && na != nb {
                at.push((r.branch, r.parameter));
            }
        }
    }
    let (first, last) = (at.first()?, at.last()?);
    let branches: std::collections::BTreeSet<usize> = at.iter().map(|(b, _)| *b).collect();
    Some(format!(
        "{} change(s) of the unstable count were not located (branches {branches:?}, first at p = {}, last at p = {}): at each, the eigenvalue that changed sign was at round-off (|ω| ≤ 10³ε × the spectral scale) at both ends of its step — a neutral direction such as the rotation of a state that breaks a continuous symmetry of the scene, not a critical point — or the step was at its smallest length (see the steps' counts)",
        at.len(),
        first.1,
        last.1
    ))
}

/// A note when steps were accepted at round-off: the tolerance asked for is below what double
/// precision resolves for this model, and the tolerance that would converge them by the residual
/// test.
fn round_off_warning(steps: &[StepRecord], tolerance: f64) -> Option<String> {
    let at: Vec<&StepRecord> = steps.iter().filter(|r| r.round_off).collect();
    let worst = at.iter().map(|r| r.residual_norm / r.residual_limit).fold(0.0f64, f64::max);
    (!at.is_empty()).then(|| {
        let suggested = 10f64.powf((10.0 * worst * tolerance).log10().ceil());
        format!(
            "{} of {} steps were accepted at round-off (Newton's updates stalled below 1e-12 of the state with ‖R‖ up to {worst:.1}× its limit): /solver/tolerance = {tolerance:e} is below what double precision resolves for this model; {suggested:e} would converge them by the residual test",
            at.len(),
            steps.len()
        )
    })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Loads a restart's kept records into the recorder; returns the state to continue from.
fn resume(rec: &mut Recorder, prefix: Prefix, out: &Path, set: &ContSettings) -> Result<StateRecord, String> {
    rec.warnings.extend(prefix.warnings.iter().cloned());
    rec.steps = prefix.steps;
    rec.events = prefix.events;
    rec.branches = prefix.branches;
    let last = prefix.last;
    rec.warm = (!last.eigen_start.is_empty()).then(|| last.eigen_start.clone());
    rec.history = last.history.clone();
    rec.branch = last.branch;
    rec.depth = rec.branch_of(last.branch).map_or(0, |b| b.depth);
    rec.previous = Some(last.step);
    // Branches planned and not yet followed, from their parents' recorded states.
    let (states, _) = StateFile::open(&out.join("states.bin")).map_err(|e| e.to_string())?;
    let planned: Vec<BranchRecord> = rec
        .branches
        .iter()
        .filter(|b| b.id > last.branch && b.status == "planned" && rec.branch_of(b.id) == Some(b))
        .cloned()
        .collect();
    for b in planned {
        let step = b.start_step.ok_or("a planned branch without its start step")?;
        let parent = states.read(step).map_err(|e| e.to_string())?;
        let mode = if b.mode == 0 { Some(&parent.mode) } else { parent.further_modes.get(b.mode - 1) };
        let mode = mode.ok_or_else(|| format!("branch {}: its parent has no mode {}", b.id, b.mode))?;
        if let Some(st) = continuation::branch_start(&continuation_state(&parent), mode, b.direction, set.ds) {
            rec.plans.insert(b.id, st);
        }
    }
    Ok(last)
}

/// Equal parameter steps (or one linear solve per step), from the start or a restart.
fn run_stepping(
    problem: &mut ShellProblem,
    s: &Study,
    rec: &mut Recorder,
    resume_from: Option<StateRecord>,
) -> Result<(), String> {
    let settings = SteppingSettings {
        newton: NewtonSettings {
            tolerance: s.solver.tolerance,
            max_iterations: if s.solver.linear { 1 } else { s.solver.max_iterations },
        },
        max_cuts: s.solver.max_step_cuts,
        linear: s.solver.linear,
    };
    let p = &s.parameter;
    if resume_from.is_none() {
        rec.branch_line(main_branch(0))?;
    }
    let start = match resume_from {
        None => solver::Resume::Fresh,
        Some(last) => {
            let prev = (last.step > 0).then(|| rec.steps[last.step - 1].parameter);
            let prev_u = match prev {
                Some(_) => Some(read_state(rec, last.step - 1)?.u),
                None => None,
            };
            solver::Resume::From {
                previous: prev.zip(prev_u),
                current: (last.p, last.u.clone()),
                target: last.target,
                cuts: last.cuts,
            }
        }
    };
    let mut on_step = |step: &solver::Step, pr: &mut ShellProblem| -> Result<(), String> {
        let (state, kind) = stepping_record(step, p);
        let r = blank(kind, step.p, Solve::of_step(step));
        rec.record(pr, state, r, None).map(|_| ())
    };
    let status =
        solver::step_parameter(problem, p.start, p.end, p.steps, settings, start, &mut on_step).map(|()| None).map_err(
            |e| format!("{e}; try more /solver/max_step_cuts or /solver/max_iterations, or the continuation method"),
        );
    rec.close_branch(0, &status)?;
    status.map(|_| ())
}

/// A recorded state of this run (from its states file).
fn read_state(rec: &Recorder, step: usize) -> Result<StateRecord, String> {
    let (states, _) = StateFile::open(&rec.writer.dir().join("states.bin")).map_err(|e| e.to_string())?;
    states.read(step).map_err(|e| e.to_string())
}

/// Continuation settings from the study, with defaults derived from the parameter range.
pub fn continuation_settings(s: &Study) -> ContSettings {
    let p = &s.parameter;
    let c = &s.continuation;
    let range = (p.end - p.start).abs();
    let ds = c.ds.unwrap_or(std::f64::consts::SQRT_2 * range / p.steps as f64);
    ContSettings {
        ds,
        ds_min: c.ds_min.unwrap_or(1e-6 * ds),
        ds_max: c.ds_max.unwrap_or(4.0 * ds).max(ds),
        max_steps: c.max_steps.unwrap_or(20 * p.steps + 100),
        max_arclength: c.max_arclength.unwrap_or(f64::INFINITY),
        bounds: (p.min.unwrap_or(p.start.min(p.end)), p.max.unwrap_or(p.start.max(p.end))),
        targets: p.targets.clone(),
        tolerance: s.solver.tolerance,
        max_iterations: s.solver.max_iterations,
        target_iterations: c.target_iterations.unwrap_or(6),
        scale: c.scale,
        direction: (p.end - p.start).signum(),
        fold_tolerance: 1e-9,
        stop_at_event: false,
        locate: c.locate.as_ref().map_or(continuation::Locate::ALL, |kinds| continuation::Locate {
            folds: kinds.contains(&CriticalKind::Fold),
            bifurcations: kinds.contains(&CriticalKind::Bifurcation),
        }),
    }
}

/// How many of the branches of the bifurcation `events[event]` the run follows (two per
/// critical mode: `multiplicity` modes at a multiple crossing), given the branches recorded so
/// far (0 where `/continuation/branch_at` leaves it out: its place among the bifurcations
/// located on its branch and its parameter decide), with the warning where
/// `/continuation/max_branches` stops one.
pub(crate) fn branch_room(
    c: &ContinuationSpec,
    events: &[EventRecord],
    event: usize,
    branches: &[BranchRecord],
    modes: usize,
) -> (usize, Option<String>) {
    let (branch, p) = (events[event].branch, events[event].parameter);
    let index = events[..event].iter().filter(|e| e.branch == branch && e.kind == "bifurcation").count();
    if !c.branch_at.as_ref().is_none_or(|sel| sel.admits(index, p)) {
        return (0, None);
    }
    let all = 2 * modes;
    let planned = branches.iter().filter(|b| b.id != 0).count();
    let room = c.max_branches.map_or(all, |m| m.saturating_sub(planned).min(all));
    let warning = (room < all).then(|| {
        format!(
            "branch switching reached /continuation/max_branches = {}: {room} of the {all} branches of the bifurcation at p = {p} (its branch's bifurcation {index}) followed",
            c.max_branches.unwrap_or(0)
        )
    });
    (room, warning)
}

/// The main path and every planned branch, in id order (the order of their bifurcations), from
/// the start or from a restart's state; the main path's end (Some(why) when it came back onto
/// computed states).
fn run_continuation(
    problem: &mut ShellProblem,
    s: &Study,
    rec: &mut Recorder,
    resume_from: Option<StateRecord>,
) -> Result<Option<String>, String> {
    let set = continuation_settings(s);
    let max_depth = s.continuation.branch_depth.unwrap_or(0);
    let (mut id, mut start, mut visited) = match resume_from {
        None => {
            rec.branch_line(main_branch(0))?;
            let zero = vec![0.0; problem.dim()];
            (0, Start::Fresh { u0: zero, p0: s.parameter.start }, continuation::Visited::new(problem.dim(), 0))
        }
        Some(last) => (last.branch, Start::Restart(continuation_state(&last)), rebuild_visited(rec, problem.dim())?),
    };
    let mut main = match rec.branch_of(0).map(|b| b.status.clone()) {
        Some(st) if st == "completed" => Some(Ok(None)),
        Some(st) if st.starts_with("completed (") => {
            Some(Ok(Some(st.trim_start_matches("completed (").trim_end_matches(')').to_string())))
        }
        Some(st) => st.strip_prefix("stopped: ").map(|e| Err(e.to_string())),
        None => None,
    };
    loop {
        visited.set_branch(id);
        let status = follow_branch(problem, start, &set, rec, &mut visited, id, max_depth);
        rec.close_branch(id, &status)?;
        if let Ok(Some(end)) = &status {
            rec.warnings.push(format!("branch {id} ended: {end}"));
        }
        if id == 0 {
            main = Some(status);
        }
        let Some((next, state)) = rec.plans.pop_first() else { break };
        id = next;
        rec.history = read_state(rec, rec.branch_of(id).and_then(|b| b.start_step).unwrap_or(0))?.history;
        rec.open_branch(id);
        start = Start::Branch(state);
    }
    main.unwrap_or(Ok(None))
}

/// The visited segments of a restart's kept steps, in the order the run added them: per branch,
/// from its start (the parent event's state) through its resumable states.
fn rebuild_visited(rec: &Recorder, n: usize) -> Result<continuation::Visited, String> {
    let (states, _) = StateFile::open(&rec.writer.dir().join("states.bin")).map_err(|e| e.to_string())?;
    let mut visited = continuation::Visited::new(n, 0);
    let mut ids: Vec<usize> = rec.steps.iter().map(|r| r.branch).collect();
    ids.dedup();
    for id in ids {
        visited.set_branch(id);
        let start = rec.branch_of(id).and_then(|b| b.start_step);
        let mut previous = match start {
            Some(step) => Some(continuation_state(&states.read(step).map_err(|e| e.to_string())?)),
            None => None,
        };
        for r in rec.steps.iter().filter(|r| r.branch == id) {
            let record = states.read(r.step).map_err(|e| e.to_string())?;
            if !record.resumable {
                continue;
            }
            let state = continuation_state(&record);
            if let Some(a) = &previous {
                // The path's own count (a symmetry-reduced model records the whole structure's).
                let own = rec.classes.as_ref().and_then(|(own, _)| r.families.as_ref()?.get(own).copied());
                visited.add(a, &state, own.or(r.negative_eigenvalues));
            }
            previous = Some(state);
        }
    }
    // The simple bifurcations of the path's own class, which later branches may cross.
    let own = rec.classes.as_ref().map(|(own, _)| own.as_str());
    for e in
        rec.events.iter().filter(|e| e.kind == "bifurcation" && e.multiplicity == Some(1) && e.family.as_deref() == own)
    {
        let record = states.read(e.step).map_err(|e| e.to_string())?;
        visited.add_crossing(e.branch, &continuation_state(&record), e.parameter_error.unwrap_or(f64::NAN));
    }
    Ok(visited)
}

/// Follows one branch, recording its points and planning the branches of its bifurcations.
/// Ok(Some(why)) when it ended on a state computed before (a closed loop or a retraced branch).
fn follow_branch(
    problem: &mut ShellProblem,
    start: Start,
    set: &ContSettings,
    rec: &mut Recorder,
    visited: &mut continuation::Visited,
    branch: usize,
    max_depth: usize,
) -> Result<Option<String>, String> {
    rec.branch = branch;
    // The branch's last recorded step (a restart continues after it).
    let mut last: Option<(f64, usize)> = rec.steps.last().filter(|r| r.branch == branch).map(|r| (r.parameter, r.step));
    let mut emit = |pt: &Point, pr: &mut ShellProblem| -> Result<(), String> {
        let mut r = blank(&kind_name(pt.kind), pt.state.p, Solve::of(pt));
        r.arclength = Some(pt.state.s);
        r.dp_ds = Some(pt.state.tp);
        r.negative_eigenvalues = pt.inertia.map(|i| i.negative);
        r.stable = pt.inertia.map(|i| i.negative == 0 && i.zero == 0);
        rec.class_counts(pt, &mut r);
        let step = rec.steps.len();
        let event = rec.record(pr, continuation_record(pt), r, pt.critical.as_ref())?;
        last = Some((pt.state.p, step));
        if let (Some(ev), continuation::Kind::Bifurcation) = (event, pt.kind) {
            // A side class's bifurcation breaks a symmetry of the model: not followed in it.
            if rec.depth < max_depth && pt.critical.as_ref().is_some_and(|c| c.class.is_none()) {
                let modes = pt.critical.as_ref().map_or(1, |c| 1 + c.further_modes.len());
                let (room, warning) = branch_room(&pr.study.continuation, &rec.events, ev, &rec.branches, modes);
                rec.warnings.extend(warning);
                rec.plan_branches(pt, ev, step, set.ds, room)?;
            }
        }
        Ok(())
    };
    let stop = continuation::follow_with(problem, start, set, visited, &mut emit);
    let whence = || match last {
        Some((p, step)) => format!("branch {branch} after step {step} (p = {p})"),
        None => format!("branch {branch} at its start"),
    };
    match stop {
        Ok(Stop::Bound(_)) | Ok(Stop::Event(_)) => Ok(None),
        Ok(Stop::Revisited(why)) => {
            Ok(Some(last.map_or(format!("{why}, at its start"), |(_, step)| format!("{why}, after step {step}"))))
        }
        Ok(Stop::MaxSteps) => Err(format!(
            "{}: the maximum number of steps ({}) was reached; raise /continuation/max_steps or /continuation/ds_max",
            whence(),
            set.max_steps
        )),
        Ok(Stop::MaxArclength) => Err(format!(
            "{}: the maximum path length ({}) was reached; raise /continuation/max_arclength",
            whence(),
            set.max_arclength
        )),
        Err(e @ continuation::ContinuationError::StepTooSmall { .. }) => Err(format!(
            "{}: {e}; try a smaller /continuation/ds_min, a smaller /continuation/ds_max, more /solver/max_iterations, or a finer mesh",
            whence()
        )),
        Err(e) => Err(format!("{}: {e}", whence())),
    }
}
