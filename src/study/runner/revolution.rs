//! Running a study on the model of revolution (`/model`: `axisymmetric`, or `auto` where the
//! study allows it): the main path by continuation, every accepted point and located event
//! streamed, the side classes' crossings recorded with their wave number, Maxwell points and
//! `result.json` at the end. Not yet: branches, restarts, mode files, pictures and VTK.

use super::*;
use crate::model::axisymmetric::fourier::Family;
use crate::model::axisymmetric::problem::RevolutionProblem;
use crate::path::continuation::Kind;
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
    if loaded.study.solver.linear || loaded.study.solver.method == Method::Stepping {
        return Err(
            "/solver: the model of revolution follows its path by continuation (method \"continuation\", not linear)"
                .into(),
        );
    }
    if loaded.study.critical_curve.is_some() || loaded.study.stability.linear_buckling > 0 {
        return Err("/critical_curve, /stability/linear_buckling: not yet on the model of revolution".into());
    }
    crate::model::axisymmetric::study::problem(loaded, waves(&loaded.study))
}

/// The values of the study's outputs at the axisymmetric state of `u` at p.
fn outputs(pr: &mut RevolutionProblem, s: &Study, u: &[f64], p: f64) -> Result<results::Values, String> {
    let energy = pr.energy_parts(u, p)?;
    let state = pr.coefficients(u);
    let m = &pr.model;
    let at = |name: &str| -> Result<(V3, V3), String> {
        let pt = s.points.get(name).ok_or_else(|| format!("point `{name}` is not defined"))?;
        Ok(m.point_at(&state, pt.uv[0], 2.0 * std::f64::consts::PI * pt.uv[1]))
    };
    let mut values = results::Values::new();
    let curvatures = m.average_curvatures(&state).map_err(|e| e.to_string())?;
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
        };
        values.insert(o.name.clone(), v);
    }
    Ok(values)
}

/// The step line of a point, with its stability: the axisymmetric family's count and the side
/// classes' (stable when all are zero).
fn step_record(pt: &Point, step: usize, values: results::Values) -> StepRecord {
    let solve = Solve {
        iterations: pt.iterations,
        residual: [pt.residual_norm, pt.residual_scale, pt.residual_limit],
        cuts: pt.retries,
        round_off: pt.round_off,
        update: pt.update,
    };
    let negative = pt.inertia.map(|i| i.negative + pt.side.iter().sum::<usize>());
    StepRecord {
        step,
        values,
        arclength: Some(pt.state.s),
        dp_ds: Some(pt.state.tp),
        negative_eigenvalues: negative,
        stable: negative.map(|n| n == 0),
        ..blank(&kind_name(pt.kind), pt.state.p, solve)
    }
}

/// The event line of a located point.
fn event_record(pt: &Point, step: usize, values: results::Values, classes: &[Family]) -> Option<EventRecord> {
    let c = pt.critical.as_ref()?;
    let family = c.class.map_or(Family::Axisymmetric, |k| classes[k]);
    let mut notes = c.notes.clone();
    notes.push(match c.class {
        None => format!("family {} (axisymmetric; the model of revolution's own path)", family.label()),
        Some(_) => format!(
            "family {} (a non-axisymmetric mode, cos and sin {} θ): located on the axisymmetric path, not followed — the patch model (`\"model\": \"patch\"`) follows it",
            family.label(),
            family.wave_number()
        ),
    });
    Some(EventRecord {
        kind: kind_name(pt.kind),
        parameter: pt.state.p,
        values,
        step,
        branch: 0,
        record: step,
        multiplicity: Some(c.multiplicity),
        eigenvalue: Some(c.eigenvalue),
        alignment: c.alignment.is_finite().then_some(c.alignment),
        negative_eigenvalues: Some([c.negative.0, c.negative.1]),
        located_by: Some(c.located_by),
        parameter_error: Some(c.parameter_error),
        factorizations: Some(c.factorizations),
        residual_evaluations: Some(c.residuals),
        notes,
        ..Default::default()
    })
}

/// Runs `loaded` on the model of revolution `problem` into `out` (see [`run_with`]).
pub fn run(
    loaded: &LoadedStudy,
    mut problem: RevolutionProblem,
    mut warnings: Vec<String>,
    t0: Instant,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
) -> Result<RunSummary, RunError> {
    let s = &loaded.study;
    let _lock = DirLock::acquire(out).map_err(RunError::Input)?;
    let header = StateHeader { format: 2, equations: problem.dim(), study_hash: rundir::study_hash(s) };
    warnings.extend(rundir::move_previous_run(out).map_err(RunError::Failed)?);
    rundir::write_run_json(out, loaded, problem.dim()).map_err(RunError::Failed)?;
    let mut writer = ResultWriter::create(out, &header).map_err(|e| RunError::Failed(e.to_string()))?;
    let classes = problem.side_families();
    let (mut steps, mut events): (Vec<StepRecord>, Vec<EventRecord>) = (Vec::new(), Vec::new());
    let set = continuation_settings(s);
    let u0 = vec![0.0; problem.dim()];
    let io = |e: std::io::Error| format!("writing results to {}: {e}", out.display());
    let result = continuation::follow(&mut problem, Start::Fresh { u0, p0: s.parameter.start }, &set, &mut |pt, pr| {
        let values = outputs(pr, s, &pt.state.u, pt.state.p)?;
        let step = steps.len();
        let rec = step_record(pt, step, values.clone());
        let state = StateRecord {
            step,
            branch: 0,
            driver: Driver::Continuation,
            resumable: matches!(pt.kind, Kind::Start | Kind::Regular),
            p: pt.state.p,
            u: pt.state.u.clone(),
            tu: pt.state.tu.clone(),
            tp: pt.state.tp,
            ds: pt.state.ds,
            s: pt.state.s,
            w: pt.state.w,
            steps: pt.state.steps,
            mode: pt.critical.as_ref().filter(|c| c.class.is_none()).map_or(Vec::new(), |c| c.mode.clone()),
            ..Default::default()
        };
        writer.step(&rec, &state).map_err(io)?;
        log(&Progress {
            name: s.parameter.name.clone(),
            parameter: pt.state.p,
            step,
            ds: pt.state.ds,
            iterations: pt.iterations,
            kind: rec.kind.clone(),
        });
        if let Some(ev) = event_record(pt, step, values, &classes) {
            writer.event(&ev).map_err(io)?;
            events.push(ev);
        }
        steps.push(rec);
        Ok(())
    });
    let status = match &result {
        Ok(Stop::Revisited(why)) => format!("completed ({why})"),
        Ok(_) => "completed".to_string(),
        Err(e) => format!("stopped: {e}"),
    };
    for mut ev in crate::path::maxwell::maxwell_points(&steps) {
        ev.record = steps.len();
        writer.event(&ev).map_err(|e| RunError::Failed(io(e)))?;
        events.push(ev);
    }
    let mut branch = main_branch(0);
    branch.status = status.clone();
    writer.branch(&branch).map_err(|e| RunError::Failed(io(e)))?;
    warnings.extend(round_off_warning(&steps, s.solver.tolerance));
    let timing = Timing {
        total_s: t0.elapsed().as_secs_f64(),
        equations: problem.dim(),
        elements: problem.model.n_elements(),
        factorizations: problem.factorizations(),
        residual_evaluations: problem.residual_evaluations(),
        ..Default::default()
    };
    let mut extra = BTreeMap::new();
    extra.insert(
        "model".to_string(),
        serde_json::json!({
            "choice": "axisymmetric",
            "reason": if s.model == crate::study::ModelChoice::Auto { "auto: geometry, supports, loads, stimulus and outputs are axisymmetric" } else { "/model: axisymmetric" },
            "families": std::iter::once(Family::Axisymmetric).chain(classes.iter().copied()).map(|f| f.label()).collect::<Vec<_>>(),
        }),
    );
    let branches = vec![branch];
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
