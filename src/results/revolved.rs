//! `stimshell vtk` and `stimshell shape` on a run of the model of revolution: every recorded
//! state as the revolved 3-D surface (the meridian sampled `per_element` times per element,
//! the azimuth 64 times), in the study's own axes, and the events' modes (`modes/event_K.json`,
//! the coefficients of a family's mode) on the event state, with their n waves around.

use crate::model::axisymmetric::fourier::Family;
use crate::model::axisymmetric::problem::RevolutionProblem;
use crate::model::axisymmetric::study::Placement;
use crate::results::render::View;
use crate::results::rundir::{PostError, RunDir};
use crate::results::series::{write_branches, SeriesSummary};
use crate::results::shape::{self, ShapeOptions, MODE_SIZE};
use crate::results::vtk::{self, PointArray};
use crate::shell::V3;
use std::path::{Path, PathBuf};

/// Azimuthal intervals of a sampled surface (16 per wave of a mode, at least 64).
fn n_theta(family: Option<Family>) -> usize {
    (16 * family.map_or(0, |f| f.wave_number())).max(64)
}

/// The run's model of revolution and its placement in the study's axes.
fn model(run: &RunDir) -> Result<(RevolutionProblem, Placement), PostError> {
    let input = |e: String| PostError::Input(format!("study of {}: {e}", run.dir.display()));
    let (pr, _) = crate::study::runner::revolution::translate_path(&run.loaded).map_err(input)?;
    let place = Placement::of(&run.loaded.study.geometry).map_err(input)?;
    Ok((pr, place))
}

/// A sampled revolved surface in the study's axes: grid size, positions (m), the state's
/// displacement (m) and a mode's field (empty without one).
struct Sampled {
    size: [usize; 2],
    points: Vec<V3>,
    displacement: Vec<V3>,
    mode: Vec<V3>,
}

fn sample(
    pr: &RevolutionProblem,
    place: &Placement,
    u: &[f64],
    mode: Option<(Family, &[f64])>,
    per_element: usize,
) -> Sampled {
    let s = pr.model.surface(&pr.coefficients(u), mode, per_element, n_theta(mode.map(|m| m.0)));
    let to = |v: Vec<V3>| -> Vec<V3> { v.into_iter().map(|x| place.to_patch(x)).collect() };
    Sampled { size: s.size, points: to(s.points), displacement: to(s.displacement), mode: to(s.mode) }
}

/// A recorded state's unknowns, checked against the model's.
fn state(run: &RunDir, pr: &RevolutionProblem, step: usize) -> Result<Vec<f64>, PostError> {
    use crate::path::problem::Problem;
    let u = run.state(step)?.u;
    if u.len() != pr.dim() {
        return Err(PostError::Input(format!(
            "a state has {} unknowns but the study's model of revolution has {}: states.bin belongs to another study",
            u.len(),
            pr.dim()
        )));
    }
    Ok(u)
}

/// `DIR/vtk/step_NNNN.vts` for every recorded step (the revolved surface with its
/// `displacement`), and `DIR/vtk/branch_B.pvd` per branch; the events' modes are the run's own
/// `modes/event_K.vts`. `mirror` is refused.
pub fn write_series(run: &RunDir, per_element: usize, mirror: bool) -> Result<SeriesSummary, PostError> {
    refuse_mirror(mirror)?;
    if per_element == 0 {
        return Err(PostError::Input("--per-element must be at least 1".into()));
    }
    let (pr, place) = model(run)?;
    let out = run.dir.join("vtk");
    let output = |p: &Path, e: std::io::Error| PostError::Output(format!("{}: {e}", p.display()));
    std::fs::create_dir_all(&out).map_err(|e| output(&out, e))?;
    let mut files = Vec::with_capacity(run.steps.len());
    for info in &run.steps {
        let s = sample(&pr, &place, &state(run, &pr, info.step)?, None, per_element);
        let name = format!("step_{:04}.vts", info.step);
        let meta = [("parameter", info.parameter), ("step", info.step as f64), ("branch", info.branch as f64)];
        let path = out.join(&name);
        vtk::write_grid(&path, s.size, &s.points, &meta, &[PointArray::vectors("displacement", &s.displacement)])
            .map_err(|e| output(&path, e))?;
        files.push(name);
    }
    let branches = write_branches(run, &files, &out)?;
    Ok(SeriesSummary { dir: out, steps: files.len(), branches, modes: modes(run)?.len() })
}

/// An event's mode as the run wrote it.
struct Mode {
    file: String,
    step: usize,
    parameter: f64,
    family: Family,
    coefficients: Vec<f64>,
}

/// The `modes/event_K.json` files, in event order.
fn modes(run: &RunDir) -> Result<Vec<Mode>, PostError> {
    let dir = run.dir.join("modes");
    let Ok(entries) = std::fs::read_dir(&dir) else { return Ok(Vec::new()) };
    let mut out = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(k) = name.strip_prefix("event_").and_then(|n| n.strip_suffix(".json")).and_then(|n| n.parse().ok())
        else {
            continue;
        };
        let bad = |m: &str| PostError::Input(format!("{}: {m}", e.path().display()));
        let text = std::fs::read_to_string(e.path()).map_err(|x| bad(&x.to_string()))?;
        let doc: serde_json::Value = serde_json::from_str(&text).map_err(|x| bad(&x.to_string()))?;
        let family = doc["family"].as_str().and_then(family_of).ok_or_else(|| bad("no known `family`"))?;
        let step = doc["step"].as_u64().ok_or_else(|| bad("no `step`"))? as usize;
        let coefficients = doc["coefficients"]
            .as_array()
            .ok_or_else(|| bad("no `coefficients`"))?
            .iter()
            .map(|c| c.as_f64().ok_or_else(|| bad("a non-numeric coefficient")))
            .collect::<Result<_, _>>()?;
        if step < run.steps.len() {
            let parameter = doc["parameter"].as_f64().unwrap_or(f64::NAN);
            out.push((k, Mode { file: format!("modes/{name}"), step, parameter, family, coefficients }));
        }
    }
    out.sort_by_key(|m: &(usize, Mode)| m.0);
    Ok(out.into_iter().map(|m| m.1).collect())
}

/// `--mirror` on a run of the model of revolution: an input error, the run is whole already.
fn refuse_mirror(mirror: bool) -> Result<(), PostError> {
    match mirror {
        true => Err(PostError::Input(
            "--mirror: a run of the model of revolution is drawn whole already (it has no symmetry planes)".into(),
        )),
        false => Ok(()),
    }
}

/// The family of a label (`n=0`, `twist`, `n=3`).
fn family_of(label: &str) -> Option<Family> {
    match label {
        "n=0" => Some(Family::Axisymmetric),
        "twist" => Some(Family::Twist),
        l => l.strip_prefix("n=")?.parse().ok().filter(|n| *n > 0).map(Family::Wave),
    }
}

/// The pictures of `stimshell shape` (see [`shape::render`]) for a run of the model of
/// revolution: the chosen steps' revolved surfaces and, with `events`, every event's state plus
/// its scaled mode, beside the reference surface.
pub fn render(run: &RunDir, opts: &ShapeOptions) -> Result<Vec<PathBuf>, PostError> {
    refuse_mirror(opts.mirror)?;
    let (pr, place) = model(run)?;
    let modes = if opts.events { modes(run)? } else { Vec::new() };
    if opts.events && modes.is_empty() {
        return Err(PostError::Input(format!("{}: --events but the run wrote no modes", run.dir.display())));
    }
    let steps = shape::resolve_steps(run, opts)?;
    let count = steps.len() + modes.len();
    crate::results::fonts::register();
    let zero = vec![0.0; state(run, &pr, 0)?.len()];
    let mut written = Vec::new();
    let reference = sample(&pr, &place, &zero, None, opts.per_element).points;
    for &i in &steps {
        let s = sample(&pr, &place, &state(run, &pr, i)?, None, opts.per_element);
        let lines = vec![shape::step_caption(run, i), view_line(&opts.view)];
        let path = shape::output_path(run, opts, &format!("step_{i:04}"), count);
        shape::picture(&path, &s.size, &reference, &s.points, &opts.view, &lines, "deformed")?;
        written.push(path);
    }
    for (k, m) in modes.iter().enumerate() {
        let u = state(run, &pr, m.step)?;
        let s = sample(&pr, &place, &u, Some((m.family, &m.coefficients)), opts.per_element);
        let reference = sample(&pr, &place, &zero, Some((m.family, &m.coefficients)), opts.per_element).points;
        let peak = s.mode.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let scale = if peak > 0.0 { MODE_SIZE * shape::diagonal(&reference) / peak } else { 0.0 };
        let shifted: Vec<V3> = s.points.iter().zip(&s.mode).map(|(x, v)| x + scale * v).collect();
        let lines = vec![
            shape::title(run, m.parameter, &format!("{} mode ({}) at step {}", m.family.label(), m.file, m.step)),
            format!(
                "right: event state + s·φ, s = {scale:.3e}: largest mode displacement {:.0} % of the model size",
                100.0 * MODE_SIZE
            ),
            view_line(&opts.view),
        ];
        let path = shape::output_path(run, opts, &format!("mode_event_{k}"), count);
        shape::picture(&path, &s.size, &reference, &shifted, &opts.view, &lines, "mode")?;
        written.push(path);
    }
    Ok(written)
}

fn view_line(view: &View) -> String {
    format!(
        "orthographic, azimuth {}°, elevation {}°; left: reference, right: same view and scale; the shell of revolution, revolved whole; orange: +a₃ side, blue: −a₃ side",
        view.azimuth_deg, view.elevation_deg
    )
}
