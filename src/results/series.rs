//! `stimshell vtk`: every recorded state of a run as a VTK structured grid with its fields, one
//! ParaView time series (`.pvd`) per branch, and the critical modes.
//!
//! Written per point (see [`FIELDS`]): displacement (m), current mean and Gaussian curvature,
//! the principal membrane and bending strains and their elastic parts (net of the stimulus'
//! natural strains), from the kernel's kinematics ([`crate::results::surface_fields`]).

use crate::model::problem::ShellProblem;
use crate::results::drawn::{self, Drawn, DrawnMode};
use crate::results::mirror::{self, Plane, SampledGrid};
use crate::results::rundir::{PostError, RunDir};
use crate::results::states::StateRecord;
use crate::results::surface_fields::{FieldEvaluator, PointFields};
use crate::results::vtk::{self, Grid, PointArray};
use crate::shell::V3;
use crate::study::SupportSpec;
use std::path::{Path, PathBuf};

/// Point-data arrays of every `.vts` written here, with units.
pub const FIELDS: [(&str, &str); 7] = [
    ("displacement", "m, Cartesian vector"),
    ("mean_curvature", "H = ½ a^αβ b_αβ of the current surface, 1/m (> 0 bending toward +a₃)"),
    ("gaussian_curvature", "K = det b / det a of the current surface, 1/m²"),
    ("membrane_strain", "principal Green–Lagrange strains of ε = ½(a − A), larger first"),
    ("bending_strain", "principal values of κ = B − b, 1/m, larger first"),
    ("elastic_membrane_strain", "principal values of ε − ε̄ (net of the natural strain)"),
    ("elastic_bending_strain", "principal values of κ − κ̄, 1/m (net of the natural curvature change)"),
];

/// A run's model with the sampling grid: turns saved states into sampled fields.
pub struct Sampler {
    /// The run's problem (its parameter is set to each state's before use).
    pub problem: ShellProblem,
    /// Sampling grid (element boundaries are grid lines).
    pub grid: Grid,
    /// The symmetry planes to mirror the grid across (empty: the model as modelled).
    pub mirror: Vec<Plane>,
}

impl Sampler {
    /// The model of `run` sampled with `per_element` intervals per element and direction.
    pub fn new(run: &RunDir, per_element: usize) -> Result<Self, PostError> {
        if per_element == 0 {
            return Err(PostError::Input("--per-element must be at least 1".into()));
        }
        let problem = run.problem()?;
        let grid = vtk::grid(&problem.model, per_element);
        Ok(Sampler { problem, grid, mirror: Vec::new() })
    }

    /// [`Sampler::new`] mirroring every sampled surface across the study's symmetry planes
    /// (the whole structure; an input error when the study has none).
    pub fn mirrored(run: &RunDir, per_element: usize) -> Result<Self, PostError> {
        let mut s = Self::new(run, per_element)?;
        let reference = SampledGrid { size: s.grid.size, points: s.positions(&vec![0.0; s.problem.model.full_len()]) };
        s.mirror = mirror::planes(&run.loaded.study, &reference);
        if s.mirror.is_empty() {
            return Err(PostError::Input(format!(
                "--mirror: {} has no symmetry planes (`symmetry` supports) to mirror across",
                run.loaded.study.name
            )));
        }
        Ok(s)
    }

    /// The sampled surface at full DOFs `u` with `arrays`, mirrored across [`Sampler::mirror`]
    /// (the array `mode` odd across the planes of the edges `antisymmetric`).
    pub fn whole(
        &self,
        u: &[f64],
        arrays: Vec<PointArray>,
        antisymmetric: &[String],
    ) -> (SampledGrid, Vec<PointArray>) {
        let grid = SampledGrid { size: self.grid.size, points: self.positions(u) };
        let odd = |p: &Plane, name: &str| name == "mode" && antisymmetric.iter().any(|e| e == p.edge.name());
        mirror::mirror_all(grid, arrays, &self.mirror, &odd)
    }

    /// Full DOFs of a saved state (sets the parameter: prescribed values may depend on it).
    pub fn full(&mut self, state: &StateRecord) -> Result<Vec<f64>, PostError> {
        if state.u.len() != self.problem.model.n_equations() {
            return Err(PostError::Input(format!(
                "a state has {} unknowns but the study's model has {}: states.bin belongs to another study",
                state.u.len(),
                self.problem.model.n_equations()
            )));
        }
        self.problem.set_parameter(state.p).map_err(|e| PostError::Output(format!("parameter {}: {e}", state.p)))?;
        Ok(self.problem.model.full(&state.u))
    }

    /// Positions (m) of the grid points for full DOFs `u` (zero: the reference surface).
    pub fn positions(&self, u: &[f64]) -> Vec<V3> {
        self.grid.uv.iter().map(|&uv| self.problem.model.current_at(uv, u).0).collect()
    }

    /// Displacements (m) of the grid points for full DOFs `u`.
    pub fn displacements(&self, u: &[f64]) -> Vec<V3> {
        vtk::sample(&self.problem.model, &self.grid, u)
    }

    /// The arrays of [`FIELDS`] for full DOFs `u` at the parameter last set.
    pub fn arrays(&self, u: &[f64]) -> Result<Vec<PointArray>, PostError> {
        let eval = FieldEvaluator::new(&self.problem.model, &self.problem.study).map_err(PostError::Output)?;
        let f: Vec<PointFields> =
            self.grid.uv.iter().map(|&uv| eval.at(uv, u)).collect::<Result<_, _>>().map_err(PostError::Output)?;
        Ok(vec![
            PointArray::vectors(FIELDS[0].0, &self.displacements(u)),
            PointArray::scalars(FIELDS[1].0, f.iter().map(|p| p.mean_curvature).collect()),
            PointArray::scalars(FIELDS[2].0, f.iter().map(|p| p.gaussian_curvature).collect()),
            PointArray::pairs(FIELDS[3].0, &f.iter().map(|p| p.membrane).collect::<Vec<_>>()),
            PointArray::pairs(FIELDS[4].0, &f.iter().map(|p| p.bending).collect::<Vec<_>>()),
            PointArray::pairs(FIELDS[5].0, &f.iter().map(|p| p.elastic_membrane).collect::<Vec<_>>()),
            PointArray::pairs(FIELDS[6].0, &f.iter().map(|p| p.elastic_bending).collect::<Vec<_>>()),
        ])
    }

    /// Full DOFs of a mode file (checked against the model's control net).
    pub fn mode_dofs(&self, m: &crate::results::rundir::ModeFile) -> Result<Vec<f64>, PostError> {
        let n = self.problem.model.full_len();
        if m.displacements.len() != n {
            return Err(PostError::Input(format!(
                "{}: {} displacement values, the model has {n}",
                m.file,
                m.displacements.len()
            )));
        }
        Ok(m.displacements.clone())
    }
}

/// What the `.pvd` times of a series are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeAxis {
    /// The parameter value (it increases strictly along the series).
    Parameter,
    /// The global step index (the parameter is not strictly increasing, e.g. past a fold,
    /// or decreases; ParaView needs increasing times).
    Step,
}

/// [`TimeAxis::Parameter`] when `values` increase strictly, else [`TimeAxis::Step`].
pub fn time_axis(values: &[f64]) -> TimeAxis {
    if values.iter().all(|v| v.is_finite()) && values.windows(2).all(|w| w[1] > w[0]) {
        TimeAxis::Parameter
    } else {
        TimeAxis::Step
    }
}

/// What [`write_series`] wrote.
#[derive(Clone, Debug)]
pub struct SeriesSummary {
    /// The `vtk/` directory.
    pub dir: PathBuf,
    /// Step files written.
    pub steps: usize,
    /// Per branch: id, its `.pvd` file and its time axis.
    pub branches: Vec<(usize, PathBuf, TimeAxis)>,
    /// Mode files written (and `modes.pvd` when any).
    pub modes: usize,
}

/// Writes `DIR/vtk/step_NNNN.vts` for every recorded step, `DIR/vtk/branch_B.pvd` per branch
/// and, when the run wrote modes, `DIR/vtk/mode_….vts` (the event state with the mode as the
/// point vector `mode`) with `DIR/vtk/modes.pvd` (times: the event's step index), for the
/// run's model ([`crate::results::drawn`]: the patch model's point arrays are [`FIELDS`], the
/// model of revolution's the displacement).
///
/// With `mirror`, every surface is mirrored across the study's symmetry planes: the whole
/// structure of a half or quarter model ([`crate::results::mirror`]).
pub fn write_series(run: &RunDir, per_element: usize, mirror: bool) -> Result<SeriesSummary, PostError> {
    let mut model = drawn::open(run, per_element, mirror)?;
    let out = run.dir.join("vtk");
    std::fs::create_dir_all(&out).map_err(|e| PostError::Output(format!("{}: {e}", out.display())))?;
    let mut files = Vec::with_capacity(run.steps.len());
    for info in &run.steps {
        let name = format!("step_{:04}.vts", info.step);
        let (grid, arrays) = model.step(run, info.step, true)?;
        let meta = [("parameter", info.parameter), ("step", info.step as f64), ("branch", info.branch as f64)];
        write(&out.join(&name), &grid, &meta, &arrays)?;
        files.push(name);
    }
    let branches = write_branches(run, &files, &out)?;
    let mut entries = Vec::new();
    for m in model.modes(run, true)? {
        let name = format!("{}.vts", m.name);
        write(&out.join(&name), &m.state, &[("parameter", m.parameter), ("step", m.step as f64)], &m.arrays)?;
        entries.push((m.step as f64, name));
    }
    if !entries.is_empty() {
        let path = out.join("modes.pvd");
        vtk::write_pvd(&path, &entries).map_err(|e| PostError::Output(format!("{}: {e}", path.display())))?;
    }
    Ok(SeriesSummary { dir: out, steps: files.len(), branches, modes: entries.len() })
}

fn write(path: &Path, grid: &SampledGrid, meta: &[(&str, f64)], arrays: &[PointArray]) -> Result<(), PostError> {
    vtk::write_grid(path, grid.size, &grid.points, meta, arrays)
        .map_err(|e| PostError::Output(format!("{}: {e}", path.display())))
}

/// `out/branch_B.pvd` for every branch of the run, listing its steps' files `files` (by global
/// step): the time series and their time axes.
pub fn write_branches(
    run: &RunDir,
    files: &[String],
    out: &Path,
) -> Result<Vec<(usize, PathBuf, TimeAxis)>, PostError> {
    let mut branches = Vec::new();
    for b in run.branches() {
        let members: Vec<usize> = run.steps.iter().filter(|s| s.branch == b).map(|s| s.step).collect();
        let params: Vec<f64> = members.iter().map(|&i| run.steps[i].parameter).collect();
        let axis = time_axis(&params);
        let entries: Vec<(f64, String)> = members
            .iter()
            .zip(&params)
            .map(|(&i, &p)| (if axis == TimeAxis::Parameter { p } else { i as f64 }, files[i].clone()))
            .collect();
        let path = out.join(format!("branch_{b}.pvd"));
        vtk::write_pvd(&path, &entries).map_err(|e| PostError::Output(format!("{}: {e}", path.display())))?;
        branches.push((b, path, axis));
    }
    Ok(branches)
}

impl Drawn for Sampler {
    fn reference(&self) -> SampledGrid {
        self.whole(&vec![0.0; self.problem.model.full_len()], Vec::new(), &[]).0
    }

    fn step(&mut self, run: &RunDir, step: usize, fields: bool) -> Result<(SampledGrid, Vec<PointArray>), PostError> {
        let u = self.full(&run.state(step)?)?;
        let arrays = if fields { self.arrays(&u)? } else { Vec::new() };
        Ok(self.whole(&u, arrays, &[]))
    }

    /// Mirrored as the surfaces, the mode odd across the planes it is antisymmetric about.
    fn modes(&mut self, run: &RunDir, fields: bool) -> Result<Vec<DrawnMode>, PostError> {
        let reference = self.reference();
        let mut out = Vec::new();
        for m in run.modes()? {
            let u = self.full(&run.state(m.step)?)?;
            let mut arrays = if fields { self.arrays(&u)? } else { Vec::new() };
            arrays.push(PointArray::vectors("mode", &self.displacements(&self.mode_dofs(&m)?)));
            let (state, mut arrays) = self.whole(&u, arrays, &m.antisymmetric_about);
            let field = mode_field(arrays.last().expect("the mode array"));
            if !fields {
                arrays.clear();
            }
            out.push(DrawnMode {
                name: format!("mode_{:05}_{}", m.step, m.kind),
                step: m.step,
                parameter: m.parameter,
                what: format!("{} at step {}", m.kind, m.step),
                reference: reference.clone(),
                state,
                field,
                arrays,
            });
        }
        Ok(out)
    }

    /// The model as modelled (symmetry-reduced, with its planes), or mirrored whole.
    fn scope(&self, run: &RunDir) -> String {
        let planes: Vec<String> = run
            .loaded
            .study
            .supports
            .iter()
            .filter_map(|s| match s {
                SupportSpec::Symmetry { normal, .. } => Some(format!("{normal:?}").to_lowercase()),
                _ => None,
            })
            .collect();
        if planes.is_empty() {
            "the whole model".to_string()
        } else if !self.mirror.is_empty() {
            format!("mirrored to the whole structure across the symmetry planes ⊥ {}", planes.join(", "))
        } else {
            format!("as modelled: symmetry-reduced (symmetry planes ⊥ {})", planes.join(", "))
        }
    }
}

/// The vectors of a 3-component point array.
fn mode_field(a: &PointArray) -> Vec<V3> {
    a.values.chunks_exact(3).map(|m| V3::new(m[0], m[1], m[2])).collect()
}
