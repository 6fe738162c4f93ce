//! A run's model as post-processing sees it: the sampled reference surface, every saved state's
//! sampled surface with its fields, and every critical mode on its event state. The patch model
//! ([`crate::results::series::Sampler`]) and the model of revolution
//! ([`crate::results::revolved::Revolved`]) offer it, so that `stimshell vtk`
//! ([`crate::results::series::write_series`]) and `stimshell shape`
//! ([`crate::results::shape::render`]) are written once and ask the model, not its internals.

use crate::results::mirror::SampledGrid;
use crate::results::rundir::{PostError, RunDir};
use crate::results::vtk::PointArray;
use crate::shell::V3;

/// A critical mode drawn on its event state.
pub struct DrawnMode {
    /// File stem of its picture and VTK file (`mode_00012_bifurcation`, `mode_event_0`).
    pub name: String,
    /// Global step of the event state.
    pub step: usize,
    /// Parameter value at the event.
    pub parameter: f64,
    /// What it is, for captions (`bifurcation at step 12`).
    pub what: String,
    /// The reference surface on the mode's grid.
    pub reference: SampledGrid,
    /// The event state on the same grid.
    pub state: SampledGrid,
    /// The mode's displacement at the grid points (its normalization's units, m per unit).
    pub field: Vec<V3>,
    /// With fields: the event state's point arrays and `mode`; else empty.
    pub arrays: Vec<PointArray>,
}

/// What post-processing asks of a run's model.
pub trait Drawn {
    /// The sampled reference surface.
    fn reference(&self) -> SampledGrid;
    /// Step `step`'s sampled surface and, with `fields`, its point arrays (displacement first).
    fn step(&mut self, run: &RunDir, step: usize, fields: bool) -> Result<(SampledGrid, Vec<PointArray>), PostError>;
    /// The run's critical modes, in event order.
    fn modes(&mut self, run: &RunDir, fields: bool) -> Result<Vec<DrawnMode>, PostError>;
    /// What the surfaces show (the model as modelled, mirrored, revolved), for captions.
    fn scope(&self, run: &RunDir) -> String;
}

/// The drawn model of `run` with `per_element` sampling intervals per element, mirrored across
/// the study's symmetry planes with `mirror` (refused where there are none).
pub fn open(run: &RunDir, per_element: usize, mirror: bool) -> Result<Box<dyn Drawn>, PostError> {
    if per_element == 0 {
        return Err(PostError::Input("--per-element must be at least 1".into()));
    }
    if is_revolution(run) {
        return Ok(Box::new(crate::results::revolved::Revolved::new(run, per_element, mirror)?));
    }
    let sampler = if mirror {
        crate::results::series::Sampler::mirrored(run, per_element)?
    } else {
        crate::results::series::Sampler::new(run, per_element)?
    };
    Ok(Box::new(sampler))
}

/// Whether `run` ran on the model of revolution: its `result.json` says so, or (a run that
/// stopped before writing it) the study would choose it.
pub fn is_revolution(run: &RunDir) -> bool {
    let result: Option<serde_json::Value> =
        std::fs::read_to_string(run.dir.join("result.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    match result.as_ref().and_then(|r| r.pointer("/model/choice")).and_then(|c| c.as_str()) {
        Some(choice) => choice == "axisymmetric",
        None => result.is_none() && crate::study::runner::revolution::applies(&run.loaded),
    }
}

/// Bounding-box diagonal of points, m.
pub fn diagonal(x: &[V3]) -> f64 {
    let lo = x.iter().fold(V3::repeat(f64::INFINITY), |a, b| a.inf(b));
    let hi = x.iter().fold(V3::repeat(f64::NEG_INFINITY), |a, b| a.sup(b));
    (hi - lo).norm()
}
