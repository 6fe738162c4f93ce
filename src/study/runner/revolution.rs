//! Running a study on the model of revolution (`/model`: `axisymmetric`, or `auto` where the
//! study allows it): the main path by continuation, every accepted point and located event
//! streamed, the side classes' crossings recorded with their wave number, Maxwell points and
//! `result.json` at the end (with the critical curve, when asked), every located event's mode
//! as the full 3-D surface in VTK (`modes/event_K.vts`); restarts from a step of the main path.
//! Not yet: branches of branches.

use super::*;
use crate::model::axisymmetric::fourier::Family;
use crate::model::axisymmetric::problem::RevolutionProblem;
use crate::model::axisymmetric::study::Placement;
use crate::shell::V3;
use crate::study::{OutputKind, Study};

/// The side classes: twist and n = 1 to half the study's circumferential elements (what its
/// patch mesh would resolve), at least 4.
pub fn waves(s: &Study) -> usize {
    (s.discretization.elements[1] / 2).max(4)
}

/// Whether the study runs on the model of revolution: `/model` is `axisymmetric` (its
/// translation's errors are then the study's), or `auto` and the study translates.
pub fn applies(loaded: &LoadedStudy) -> bool {
    match loaded.study.model {
        crate::study::ModelChoice::Patch => false,
        crate::study::ModelChoice::Axisymmetric => true,
        crate::study::ModelChoice::Auto => translate(loaded).is_ok(),
    }
}

/// The study translated to the model of revolution, with the translation's warnings.
pub fn translate(loaded: &LoadedStudy) -> Result<(RevolutionProblem, Vec<String>), String> {
    let (mut problem, warnings) = translate_path(loaded)?;
    if loaded.study.solver.linear {
        problem.linear = true;
        problem.model.load_stiffness = false;
    }
    Ok((problem, warnings))
}

/// [`translate`] of the study's path alone (the critical curve's points, each a path).
pub fn translate_path(loaded: &LoadedStudy) -> Result<(RevolutionProblem, Vec<String>), String> {
    crate::model::axisymmetric::study::problem(loaded, waves(&loaded.study))
}

/// The values of the study's outputs at the axisymmetric state of `u` at p, the run's first
/// point having `initial` (None: this is it).
fn outputs(
    pr: &mut RevolutionProblem,
    (s, place): (&Study, &Placement),
    (u, p): (&[f64], f64),
    initial: Option<&results::Values>,
) -> Result<results::Values, String> {
    let energy = pr.energy_parts(u, p)?;
    let state = pr.coefficients(u);
    let pressure = pr.model.load_factor * pr.model.pressure + pr.multiplier(u);
    let m = &pr.model;
    let at = |name: &str| -> Result<(V3, V3), String> {
        let pt = s.points.get(name).ok_or_else(|| format!("point `{name}` is not defined"))?;
        let (meridian, theta) = place.at(pt.uv);
        let (x, d) = m.point_at(&state, meridian, theta);
        Ok((place.to_patch(x), place.to_patch(d)))
    };
    let mut values = results::Values::new();
    // Only where an output asks for them (a pass over every point).
    let wants =
        s.outputs.iter().any(|o| matches!(o.kind, OutputKind::MeanCurvature {} | OutputKind::GaussianCurvature {}));
    let curvatures =
        if wants { m.average_curvatures(&state).map_err(|e| e.to_string())? } else { (f64::NAN, f64::NAN) };
    for o in &s.outputs {
        let v = match &o.kind {
            OutputKind::StretchingEnergy {} => energy.0,
            OutputKind::BendingEnergy {} => energy.1,
            OutputKind::StrainEnergy {} => energy.0 + energy.1,
            OutputKind::ExternalPotential {} => -energy.2,
            OutputKind::TotalEnergy {} => energy.0 + energy.1 - energy.2,
            OutputKind::MeanCurvature {} => curvatures.0,
            OutputKind::GaussianCurvature {} => curvatures.1,
            OutputKind::Displacement { at: a, component, direction } => {
                let (_, d) = at(a)?;
                match (component, direction) {
                    (Some(c), _) => d[*c as usize],
                    (None, Some(dir)) => d.dot(&V3::from(*dir).normalize()),
                    (None, None) => d.norm(),
                }
            }
            OutputKind::Position { at: a, component } => {
                let (x, d) = at(a)?;
                (x + d)[*component as usize]
            }
            OutputKind::Distance { between } => {
                let ((xa, da), (xb, db)) = (at(&between[0])?, at(&between[1])?);
                ((xa + da) - (xb + db)).norm()
            }
            OutputKind::SectionRotation { between, axis } => {
                let ((xa, da), (xb, db)) = (at(&between[0])?, at(&between[1])?);
                crate::results::output::chord_rotation(xb - xa, (xb + db) - (xa + da), V3::from(*axis))
            }
            OutputKind::Pressure {} => pressure,
            OutputKind::Volume { origin } => {
                let axis = place.to_patch(V3::new(0.0, 0.0, 1.0));
                m.enclosed_volume(&state, origin.map_or(0.0, |o| V3::from(o).dot(&axis)))
            }
            OutputKind::Reaction { .. } | OutputKind::ReactionMoment { .. } => {
                unreachable!("the model of revolution refuses reaction outputs")
            }
            OutputKind::Expression { .. } => continue,
        };
        values.insert(o.name.clone(), v);
    }
    crate::results::output::add_expressions(s, &mut values, p, initial);
    Ok(values)
}

/// The step line of a point with its stability from `spectrum` (every family's count and
/// eigenvalue nearest zero): the count of the whole shell's second variation, in which a family
/// n ≥ 1 counts twice (its cosine and sine modes), stable when all are zero, and the family
/// with the lowest eigenvalue. Where a family is singular (the point is its critical point)
/// the whole count is not given, as the patch model does at a singular tangent.
fn step_record(
    pt: &Point,
    step: usize,
    values: results::Values,
    spectrum: &[(Family, Option<usize>, f64)],
) -> StepRecord {
    let base = StepRecord {
        arclength: Some(pt.state.s),
        dp_ds: Some(pt.state.tp),
        ..blank(&kind_name(pt.kind), pt.state.p, Solve::of(pt))
    };
    with_spectrum(base, step, values, spectrum)
}

/// A step line `base` (kind, parameter, solve) with its index, values and the stability of
/// `spectrum` (see [`step_record`]).
fn with_spectrum(
    base: StepRecord,
    step: usize,
    values: results::Values,
    spectrum: &[(Family, Option<usize>, f64)],
) -> StepRecord {
    let physical = |f: &Family| if f.wave_number() > 0 { 2 } else { 1 };
    let negative: Option<usize> = spectrum.iter().map(|(f, n, _)| n.map(|n| n * physical(f))).sum();
    let computed = |x: &&(Family, Option<usize>, f64)| x.1.is_some() && x.2.is_finite();
    let critical = spectrum.iter().filter(computed).min_by(|a, b| a.2.total_cmp(&b.2)).map(|x| x.0.label());
    StepRecord {
        step,
        values,
        negative_eigenvalues: negative,
        stable: negative.map(|n| n == 0),
        families: Some(spectrum.iter().filter_map(|(f, n, _)| n.map(|n| (f.label(), n))).collect()),
        // Only the eigenvalues computed: a family whose count failed, or whose eigen solve did
        // (NaN), is missing from the map rather than a number.
        family_eigenvalues: Some(spectrum.iter().filter(computed).map(|(f, _, w)| (f.label(), *w)).collect()),
        critical_family: critical,
        ..base
    }
}

/// The event line of a located point, with `spectrum` (every family's count and eigenvalue
/// nearest zero at it) for the whole shell's unstable counts before and after: the critical
/// family's counts before and after plus every other family's at the point, a family n ≥ 1
/// counting twice, as the step lines count (none where another family was not counted).
fn event_record(
    pt: &Point,
    step: usize,
    values: results::Values,
    classes: &[Family],
    spectrum: &[(Family, Option<usize>, f64)],
) -> Option<EventRecord> {
    let c = pt.critical.as_ref()?;
    let family = c.class.map_or(Family::Axisymmetric, |k| classes[k]);
    let physical = |f: &Family| if f.wave_number() > 0 { 2 } else { 1 };
    let others: Option<usize> =
        spectrum.iter().filter(|(f, _, _)| *f != family).map(|(f, n, _)| n.map(|n| n * physical(f))).sum();
    let whole = others.map(|o| [c.negative.0, c.negative.1].map(|n| o + n * physical(&family)));
    let mut notes = c.notes.clone();
    notes.push(match c.class {
        None => format!("family {} (axisymmetric; the model of revolution's own path)", family.label()),
        Some(_) => format!(
            "family {} (a non-axisymmetric mode, cos and sin {} θ): located on the axisymmetric path, not followed — the patch model (`\"model\": \"patch\"`) follows it",
            family.label(),
            family.wave_number()
        ),
    });
    // The whole shell's multiplicity: a family n ≥ 1 crossing is its cosine and its sine mode.
    let multiplicity = c.multiplicity * if family.wave_number() > 0 { 2 } else { 1 };
    Some(EventRecord {
        kind: kind_name(pt.kind),
        parameter: pt.state.p,
        values,
        step,
        branch: 0,
        record: step,
        multiplicity: Some(multiplicity),
        eigenvalue: Some(c.eigenvalue),
        alignment: c.alignment.is_finite().then_some(c.alignment),
        negative_eigenvalues: whole,
        located_by: Some(c.located_by),
        parameter_error: Some(c.parameter_error),
        factorizations: Some(c.factorizations),
        residual_evaluations: Some(c.residuals),
        notes,
        ..Default::default()
    })
}

/// The records of a run of the model of revolution as they are written.
struct Records<'a> {
    writer: ResultWriter,
    steps: Vec<StepRecord>,
    events: Vec<EventRecord>,
    branches: Vec<BranchRecord>,
    classes: Vec<Family>,
    /// The study's axes and parameters on the meridian.
    place: Placement,
    /// Axisymmetric bifurcations of the main path with their event index, for branch starts.
    located: Vec<(continuation::State, Vec<f64>, usize)>,
    log: &'a mut dyn FnMut(&Progress),
}

impl Records<'_> {
    fn io(&self, e: std::io::Error) -> String {
        format!("writing results to {}: {e}", self.writer.dir().display())
    }

    /// Writes the point as a step of `branch` (and as an event if it is one).
    fn emit(&mut self, pt: &Point, pr: &mut RevolutionProblem, s: &Study, branch: usize) -> Result<(), String> {
        let values = outputs(pr, (s, &self.place), (&pt.state.u, pt.state.p), self.steps.first().map(|r| &r.values))?;
        let step = self.steps.len();
        let spectrum = pr.spectrum(&pt.state.u, pt.state.p).map_err(|e| e.to_string())?;
        let rec = StepRecord { branch, ..step_record(pt, step, values.clone(), &spectrum) };
        let state = StateRecord {
            step,
            branch,
            mode: pt.critical.as_ref().filter(|c| c.class.is_none()).map_or(Vec::new(), |c| c.mode.clone()),
            ..continuation_record(pt)
        };
        self.writer.step(&rec, &state).map_err(|e| self.io(e))?;
        (self.log)(&Progress {
            name: s.parameter.name.clone(),
            parameter: pt.state.p,
            step,
            ds: pt.state.ds,
            iterations: pt.iterations,
            kind: rec.kind.clone(),
        });
        if let Some(ev) = event_record(pt, step, values, &self.classes, &spectrum) {
            let mut ev = EventRecord { branch, ..ev };
            if let Some(c) = pt.critical.as_ref() {
                let family = c.class.map_or(Family::Axisymmetric, |k| self.classes[k]);
                let coefficients = match c.class {
                    None => pr.coefficients(&c.mode),
                    Some(k) => pr.side_coefficients(k, &c.mode),
                };
                let name = format!("modes/event_{}.vts", self.events.len());
                let at = (pt.state.p, step);
                write_mode(self.writer.dir(), &name, &self.place, pr, &pt.state.u, (family, &coefficients), at)
                    .map_err(|e| self.io(e))?;
                (ev.mode, ev.family, ev.wave_number) = (Some(name), Some(family.label()), Some(family.wave_number()));
            }
            self.writer.event(&ev).map_err(|e| self.io(e))?;
            let axisymmetric = pt.critical.as_ref().filter(|c| c.class.is_none() && c.multiplicity == 1);
            if let (0, Some(c)) = (branch, axisymmetric) {
                self.located.push((pt.state.clone(), c.mode.clone(), self.events.len()));
            }
            self.events.push(ev);
        }
        self.steps.push(rec);
        Ok(())
    }

    /// Writes a load step (every family's count, no events: stepping locates none).
    fn emit_step(&mut self, st: &solver::Step, pr: &mut RevolutionProblem, s: &Study) -> Result<(), String> {
        let sol = &st.solution;
        let values = outputs(pr, (s, &self.place), (&sol.u, st.p), self.steps.first().map(|r| &r.values))?;
        let step = self.steps.len();
        let spectrum = pr.spectrum(&sol.u, st.p).map_err(|e| e.to_string())?;
        let p = &s.parameter;
        let (mut state, kind) = stepping_record(st, p);
        state.step = step;
        let rec = with_spectrum(blank(kind, st.p, Solve::of_step(st)), step, values, &spectrum);
        self.writer.step(&rec, &state).map_err(|e| self.io(e))?;
        (self.log)(&Progress {
            name: p.name.clone(),
            parameter: st.p,
            step,
            ds: state.ds,
            iterations: sol.iterations,
            kind: rec.kind.clone(),
        });
        self.steps.push(rec);
        Ok(())
    }

    fn branch_line(&mut self, b: BranchRecord) -> Result<(), RunError> {
        self.writer.branch(&b).map_err(|e| RunError::Failed(self.io(e)))?;
        self.branches.retain(|x| x.id != b.id);
        self.branches.push(b);
        Ok(())
    }
}

/// The 3-D surface of the state `u` with the critical mode of `family` (coefficients, scaled
/// to a largest displacement of 1) as `dir/name`, a VTK structured grid: the full revolved
/// surface, whatever the family, so that a non-axisymmetric mode is seen with its n waves.
fn write_mode(
    dir: &Path,
    name: &str,
    place: &Placement,
    pr: &RevolutionProblem,
    u: &[f64],
    (family, coefficients): (Family, &[f64]),
    (p, step): (f64, usize),
) -> std::io::Result<()> {
    let n_theta = (16 * family.wave_number()).max(64);
    let surface = pr.model.surface(&pr.coefficients(u), Some((family, coefficients)), 4, n_theta);
    let largest = surface.mode.iter().fold(0.0f64, |m, v| m.max(v.norm()));
    // In the study's own axes (a cylinder's axis is its x).
    let to = |v: &Vec<V3>| -> Vec<V3> { v.iter().map(|x| place.to_patch(*x)).collect() };
    let mode: Vec<V3> = to(&surface.mode).iter().map(|v| v / largest.max(f64::MIN_POSITIVE)).collect();
    let (points, displacement) = (to(&surface.points), to(&surface.displacement));
    std::fs::create_dir_all(dir.join("modes"))?;
    // The coefficients too, for pictures (`stimshell shape --events`).
    let doc = serde_json::json!({
        "family": family.label(), "wave_number": family.wave_number(), "parameter": p, "step": step,
        "note": "the mode's coefficients in its family's unknowns (meridian functions × 3 components), largest displacement 1 on the sampled surface",
        "coefficients": coefficients.iter().map(|c| c / largest.max(f64::MIN_POSITIVE)).collect::<Vec<_>>(),
    });
    std::fs::write(dir.join(name).with_extension("json"), doc.to_string())?;
    let arrays = [
        crate::results::vtk::PointArray::vectors("mode", &mode),
        crate::results::vtk::PointArray::vectors("displacement", &displacement),
    ];
    let n = family.wave_number() as f64;
    crate::results::vtk::write_grid(
        &dir.join(name),
        surface.size,
        &points,
        &[("parameter", p), ("wave_number", n)],
        &arrays,
    )
}

/// A restart's kept records into `rec`, the main path's visited segments and its axisymmetric
/// bifurcations (their states and modes, for the branches) rebuilt from the kept states; the
/// state the main path continues from. A restart from a step of a branch is refused: the
/// branches of a run of the model of revolution start once its main path is done.
fn resume(
    rec: &mut Records,
    prefix: crate::results::rundir::Prefix,
    out: &Path,
    visited: &mut continuation::Visited,
) -> Result<Start, RunError> {
    if prefix.last.branch != 0 {
        return Err(RunError::Input(format!(
            "--restart: step {} is on branch {}: a run of the model of revolution restarts from a step of its main path (branch 0)",
            prefix.last.step, prefix.last.branch
        )));
    }
    let (states, _) = StateFile::open(&out.join("states.bin")).map_err(|e| RunError::Failed(e.to_string()))?;
    let read = |step: usize| states.read(step).map_err(|e| RunError::Failed(e.to_string()));
    (rec.steps, rec.events, rec.branches) = (prefix.steps, prefix.events, prefix.branches);
    for (k, ev) in rec.events.iter().enumerate() {
        let axisymmetric = ev.family.as_deref() == Some("n=0") && ev.multiplicity == Some(1);
        if ev.branch == 0 && ev.kind == "bifurcation" && axisymmetric {
            let r = read(ev.step)?;
            if !r.mode.is_empty() {
                rec.located.push((continuation_state(&r), r.mode, k));
            }
        }
    }
    let mut previous: Option<continuation::State> = None;
    for step in rec.steps.iter().filter(|r| r.branch == 0) {
        let r = read(step.step)?;
        if !r.resumable {
            continue;
        }
        let state = continuation_state(&r);
        if let Some(a) = &previous {
            // The path's own count: the axisymmetric family's.
            visited.add(a, &state, step.families.as_ref().and_then(|f| f.get("n=0").copied()));
        }
        previous = Some(state);
    }
    Ok(Start::Restart(continuation_state(&prefix.last)))
}

/// Why a path ended, as a branch status.
fn status_of(result: &Result<Stop, continuation::ContinuationError>) -> String {
    match result {
        Ok(Stop::Revisited(why)) => format!("completed ({why})"),
        Ok(_) => "completed".to_string(),
        Err(e) => format!("stopped: {e}"),
    }
}

/// Runs `loaded` on the model of revolution `problem` into `out` (see [`run_with`]): the main
/// path, then (with `/continuation/branch_depth` ≥ 1) both directions of every simple
/// axisymmetric bifurcation on it; deeper branches are not followed yet.
pub fn run(
    loaded: &LoadedStudy,
    mut problem: RevolutionProblem,
    mut warnings: Vec<String>,
    (t0, opts): (Instant, &RunOptions),
    out: &Path,
    log: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    let s = &loaded.study;
    let _lock = DirLock::acquire(out).map_err(RunError::Input)?;
    let (writer, prefix) = open_run(loaded, out, opts, problem.dim(), &mut warnings)?;
    let classes = problem.side_families();
    let mut rec = Records {
        writer,
        steps: Vec::new(),
        events: Vec::new(),
        branches: Vec::new(),
        classes: classes.clone(),
        place: Placement::of(&s.geometry).map_err(RunError::Input)?,
        located: Vec::new(),
        log,
    };
    let set = continuation_settings(s);
    let mut visited = continuation::Visited::new(problem.dim(), 0);
    if s.solver.method == Method::Stepping || s.solver.linear {
        if prefix.is_some() {
            return Err(RunError::Input(
                "--restart: a load-stepping run of the model of revolution does not restart yet".into(),
            ));
        }
        rec.branch_line(main_branch(0))?;
        let linear = s.solver.linear;
        let settings = SteppingSettings {
            newton: NewtonSettings {
                tolerance: s.solver.tolerance,
                max_iterations: if linear { 1 } else { s.solver.max_iterations },
            },
            max_cuts: s.solver.max_step_cuts,
            linear,
        };
        let p = &s.parameter;
        let mut on_step = |st: &solver::Step, pr: &mut RevolutionProblem| rec.emit_step(st, pr, s);
        let r = solver::step_parameter(
            &mut problem,
            p.start,
            p.end,
            p.steps,
            settings,
            solver::Resume::Fresh,
            &mut on_step,
        )
        .map_err(|e| {
            format!("{e}; try more /solver/max_step_cuts or /solver/max_iterations, or the continuation method")
        });
        let status = match &r {
            Ok(()) => "completed".to_string(),
            Err(e) => format!("stopped: {e}"),
        };
        rec.branch_line(BranchRecord { status: status.clone(), ..main_branch(0) })?;
        return finish(loaded, problem, rec, (status, warnings), (t0, out));
    }
    let start = match prefix {
        None => {
            rec.branch_line(main_branch(0))?;
            Start::Fresh { u0: vec![0.0; problem.dim()], p0: s.parameter.start }
        }
        Some(prefix) => {
            warnings.extend(prefix.warnings.iter().cloned());
            resume(&mut rec, prefix, out, &mut visited)?
        }
    };
    let result =
        continuation::follow_with(&mut problem, start, &set, &mut visited, &mut |pt, pr| rec.emit(pt, pr, s, 0));
    let status = status_of(&result);
    rec.branch_line(BranchRecord { status: status.clone(), ..main_branch(0) })?;
    if s.continuation.branch_depth.unwrap_or(0) >= 1 {
        for (at, mode, event) in std::mem::take(&mut rec.located) {
            let (room, warning) = super::branch_room(&s.continuation, &rec.events, event, &rec.branches, 1);
            warnings.extend(warning);
            for sign in [1.0, -1.0].into_iter().take(room) {
                let Some(state) = continuation::branch_start(&at, &mode, sign, set.ds) else { continue };
                let id = rec.branches.iter().map(|b| b.id).max().unwrap_or(0) + 1;
                let step = rec.steps.len();
                let line = BranchRecord {
                    id,
                    parent_event: Some(event),
                    direction: sign,
                    mode: 0,
                    depth: 1,
                    start_step: Some(step),
                    status: "running".into(),
                    record: step,
                };
                rec.branch_line(line.clone())?;
                visited.set_branch(id);
                let r =
                    continuation::follow_with(&mut problem, Start::Branch(state), &set, &mut visited, &mut |pt, pr| {
                        rec.emit(pt, pr, s, id)
                    });
                rec.branch_line(BranchRecord { status: status_of(&r), ..line })?;
            }
        }
    }
    finish(loaded, problem, rec, (status, warnings), (t0, out))
}

/// Maxwell points, linear buckling, the critical curve and `result.json`, once the paths are
/// done.
fn finish(
    loaded: &LoadedStudy,
    mut problem: RevolutionProblem,
    rec: Records,
    (status, mut warnings): (String, Vec<String>),
    (t0, out): (Instant, &Path),
) -> Result<RunSummary, RunError> {
    let s = &loaded.study;
    let Records { mut writer, mut steps, mut events, branches, log, classes, .. } = rec;
    let io = |e: std::io::Error| RunError::Failed(format!("writing results to {}: {e}", out.display()));
    add_maxwell_points(&mut writer, &steps, &mut events).map_err(io)?;
    let mut extra = BTreeMap::new();
    if s.stability.linear_buckling > 0 {
        let b = crate::path::buckling::linear_buckling_revolution(&mut problem, s, s.stability.linear_buckling);
        extra.insert("linear_buckling".to_string(), b.unwrap_or_else(|e| serde_json::json!({"error": e})));
    }
    add_critical_curve(loaded, out, log, &mut extra)?;
    steps.sort_by_key(|r| r.step);
    warnings.extend(round_off_warning(&steps, s.solver.tolerance));
    let timing = Timing {
        total_s: t0.elapsed().as_secs_f64(),
        equations: problem.dim(),
        elements: problem.model.n_elements(),
        ..problem.costs()
    };
    extra.insert(
        "model".to_string(),
        serde_json::json!({
            "choice": "axisymmetric",
            "reason": if s.model == crate::study::ModelChoice::Auto { "auto: geometry, supports, loads, stimulus and outputs are axisymmetric" } else { "/model: axisymmetric" },
            "families": std::iter::once(Family::Axisymmetric).chain(classes.iter().copied()).map(|f| f.label()).collect::<Vec<_>>(),
        }),
    );
    let mut branches = branches;
    branches.sort_by_key(|b| b.id);
    let summary = Summary {
        status: &status,
        steps: &steps,
        events: &events,
        branches: &branches,
        warnings: &warnings,
        timing: &timing,
        extra: &extra,
    };
    results::write_result(out, &loaded.json, &summary)
        .map_err(|e| RunError::Failed(format!("writing result.json: {e}")))?;
    Ok(RunSummary { steps, events, branches, warnings, timing, status })
}
