//! A run of the model of revolution as post-processing sees it ([`Drawn`]): every recorded
//! state as the revolved 3-D surface (the meridian sampled `per_element` times per element,
//! the azimuth 64 times), in the study's own axes, and the events' modes
//! (`modes/event_K.json`, the coefficients of a family's mode) on the event state, with their
//! n waves around.

use crate::model::axisymmetric::fourier::Family;
use crate::model::axisymmetric::problem::RevolutionProblem;
use crate::model::axisymmetric::study::Placement;
use crate::results::drawn::{Drawn, DrawnMode};
use crate::results::mirror::SampledGrid;
use crate::results::rundir::{PostError, RunDir};
use crate::results::vtk::PointArray;
use crate::shell::V3;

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

/// A run's model of revolution with its sampling.
pub struct Revolved {
    problem: RevolutionProblem,
    place: Placement,
    per_element: usize,
    reference: SampledGrid,
}

impl Revolved {
    /// The model of revolution of `run`, its meridian sampled `per_element` times per element;
    /// `mirror` is refused (the run is whole already).
    pub fn new(run: &RunDir, per_element: usize, mirror: bool) -> Result<Self, PostError> {
        refuse_mirror(mirror)?;
        let (problem, place) = model(run)?;
        let zero = vec![0.0; crate::path::problem::Problem::dim(&problem)];
        let s = sample(&problem, &place, &zero, None, per_element);
        let reference = SampledGrid { size: s.size, points: s.points };
        Ok(Revolved { problem, place, per_element, reference })
    }

    fn sample(&self, u: &[f64], mode: Option<(Family, &[f64])>) -> Sampled {
        sample(&self.problem, &self.place, u, mode, self.per_element)
    }
}

impl Drawn for Revolved {
    fn reference(&self) -> SampledGrid {
        self.reference.clone()
    }

    /// The displacement is its one point array.
    fn step(&mut self, run: &RunDir, step: usize, fields: bool) -> Result<(SampledGrid, Vec<PointArray>), PostError> {
        let s = self.sample(&state(run, &self.problem, step)?, None);
        let arrays = if fields { vec![PointArray::vectors("displacement", &s.displacement)] } else { Vec::new() };
        Ok((SampledGrid { size: s.size, points: s.points }, arrays))
    }

    /// Each on a grid of 16 azimuthal intervals per wave (at least 64).
    fn modes(&mut self, run: &RunDir, fields: bool) -> Result<Vec<DrawnMode>, PostError> {
        let zero = vec![0.0; crate::path::problem::Problem::dim(&self.problem)];
        let mut out = Vec::new();
        for (k, m) in modes(run)?.into_iter().enumerate() {
            let mode = Some((m.family, &m.coefficients[..]));
            let s = self.sample(&state(run, &self.problem, m.step)?, mode);
            let reference = self.sample(&zero, mode);
            let arrays = match fields {
                true => {
                    vec![PointArray::vectors("displacement", &s.displacement), PointArray::vectors("mode", &s.mode)]
                }
                false => Vec::new(),
            };
            out.push(DrawnMode {
                name: format!("mode_event_{k}"),
                step: m.step,
                parameter: m.parameter,
                what: format!("{} mode ({}) at step {}", m.family.label(), m.file, m.step),
                reference: SampledGrid { size: reference.size, points: reference.points },
                state: SampledGrid { size: s.size, points: s.points },
                field: s.mode,
                arrays,
            });
        }
        Ok(out)
    }

    fn scope(&self, _run: &RunDir) -> String {
        "the shell of revolution, revolved whole".into()
    }
}
