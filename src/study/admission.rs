//! Admission of a study: everything `run` would reject when it builds the model, found before
//! any solve, each as a [`FieldError`] with the field's path (`stimshell check` exits with 2).
//!
//! [`admit`] (or [`admit_with`] and [`AdmitOptions`]) checks, in order:
//! 1. memory: the estimate of [`memory_estimate`] against the machine's available memory
//!    ([`available_memory`]), unless `allow_large`;
//! 2. the study at the parameter's start, bound as the runner binds it (a JSON pointer
//!    substituted and validated, or the load factor);
//! 3. the mesh: element counts against the geometry's spans (`/discretization/elements/K`),
//!    degenerate reference points, folded or self-overlapping control nets (`/geometry`);
//! 4. the stimulus' fields at every Gauss point, at the start and at every other value the
//!    parameter takes (end, min, max, targets): finite, stretches positive
//!    (`/stimulus/curvature: not finite at (u, v) = ...`);
//! 5. conflicting supports (`/supports/K`);
//! 6. the model itself, `ShellModel::new(&study, load_factor, stepped_support)` as
//!    `model::problem::ShellProblem::new` builds it;
//! 7. rigid-body motions left free by the supports ([`rigid_body_modes`]): any is an error
//!    naming them;
//! 8. a finite residual at u = 0.
//!
//! ```no_run
//! let loaded = stimshell::study::load(std::path::Path::new("studies/scordelis_lo.json")).unwrap();
//! let a = stimshell::study::admission::admit(&loaded).unwrap();
//! println!("{}", a.summary());
//! ```

mod checks;
mod memory;
mod names;
mod rigid;

pub use memory::{
    available_memory, check_sampling, memory_estimate, sampling_estimate, MemoryEstimate, SamplingEstimate,
    FALLBACK_BYTES, SHAPE_BYTES_PER_POINT, VTK_BYTES_PER_POINT,
};
pub use rigid::{free_motions, rigid_body_modes, RigidModes};

use crate::geometry::mesh::Mesh;
use crate::model::{build_mesh, ModelError, ShellModel};
use crate::shell::Order;
use crate::study::{self, FieldError, GeometrySpec, LoadedStudy, Study, StudyError, SupportSpec};

/// What admission found about an admissible study.
#[derive(Clone, Debug, PartialEq)]
pub struct Admission {
    /// Unknowns (equations) of the model after the supports.
    pub unknowns: usize,
    /// Elements.
    pub elements: usize,
    /// Surface Gauss points.
    pub gauss_points: usize,
    /// Rigid-body motions the supports leave free (0 for an admitted study).
    pub rigid_body_modes: usize,
    /// The memory estimate.
    pub memory: MemoryEstimate,
    /// Memory available on this machine, bytes.
    pub available: u64,
}

impl Admission {
    /// Two lines for `stimshell check`: the model's size and the memory estimate.
    pub fn summary(&self) -> String {
        format!(
            "model: {} unknowns, {} elements ({} Gauss points), {} rigid-body modes left by the supports\nmemory: about {:.3} GB estimated (LDLᵀ factor ≈ {:.2e} entries), {:.1} GB available",
            self.unknowns,
            self.elements,
            self.gauss_points,
            self.rigid_body_modes,
            self.memory.gb(),
            self.memory.factor_nnz as f64,
            self.available as f64 / 1e9
        )
    }
}

/// Options of [`admit_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AdmitOptions {
    /// Admit a study whose memory estimate exceeds the available memory (`--allow-large-memory`).
    pub allow_large: bool,
}

/// [`admit_with`] with the default options (memory limit enforced).
pub fn admit(loaded: &LoadedStudy) -> Result<Admission, StudyError> {
    admit_with(loaded, AdmitOptions::default())
}

/// Builds the model of `loaded` at the parameter's start (without solving) and runs every
/// admission check (module docs); all problems come back as one [`StudyError`].
pub fn admit_with(loaded: &LoadedStudy, opts: AdmitOptions) -> Result<Admission, StudyError> {
    admit_model(loaded, opts).map(|(a, _)| a)
}

/// [`admit_with`], also returning the model it built and checked: the model
/// `model::problem::ShellProblem::new` would build, for `study::runner::run_admitted` (a large model is then
/// built once, not twice).
pub fn admit_model(loaded: &LoadedStudy, opts: AdmitOptions) -> Result<(Admission, ShellModel), StudyError> {
    let fail = |errors: Vec<FieldError>| StudyError { source: format!("`{}`", loaded.study.name), errors };
    let memory = memory_estimate(&loaded.study);
    let available = available_memory();
    if !opts.allow_large && memory.bytes > available {
        return Err(fail(vec![too_large(&memory, available)]));
    }
    let start = Start::of(loaded).map_err(|e| fail(vec![e]))?;
    let mesh = build_mesh(&start.study).map_err(|e| fail(vec![e]))?;
    let (elements, gauss_points) = (mesh.elements.len(), mesh.points.len());
    let errors = mesh_checks(&mesh, loaded, &start);
    if !errors.is_empty() {
        return Err(fail(errors));
    }
    let model = start.model_on(mesh).map_err(|e| fail(vec![model_error(e)]))?;
    let rigid = rigid_body_modes(&model, &start.study);
    if rigid.count > 0 {
        return Err(fail(vec![unconstrained(&rigid)]));
    }
    if !residual_is_finite(&model) {
        return Err(fail(vec![overflow(&start)]));
    }
    let admission =
        Admission { unknowns: model.n_equations(), elements, gauss_points, rigid_body_modes: 0, memory, available };
    Ok((admission, model))
}

/// The refusal of a study too large for the machine.
fn too_large(m: &MemoryEstimate, available: u64) -> FieldError {
    FieldError::new(
        "/discretization/elements",
        format!(
            "the model needs about {:.1} GB ({} unknowns, {} Gauss points, LDLᵀ factor ≈ {:.2e} entries) but {:.1} GB are available; use fewer elements or a lower degree, or pass --allow-large-memory to try anyway",
            m.gb(),
            m.unknowns,
            m.gauss_points,
            m.factor_nnz as f64,
            available as f64 / 1e9
        ),
    )
}

/// The study at the parameter's start, bound as `model::problem::ShellProblem::new` binds it.
struct Start {
    study: Study,
    load_factor: f64,
    stepped_support: Option<usize>,
}

impl Start {
    fn of(loaded: &LoadedStudy) -> Result<Self, FieldError> {
        let p = &loaded.study.parameter;
        let stepped_support =
            p.path.strip_prefix("/supports/").and_then(|r| r.split('/').next()).and_then(|i| i.parse().ok());
        if p.path == "load_factor" {
            Ok(Start { study: loaded.study.clone(), load_factor: p.start, stepped_support })
        } else {
            Ok(Start { study: study::with_value(&loaded.json, &p.path, p.start)?, load_factor: 1.0, stepped_support })
        }
    }

    fn model(&self) -> Result<ShellModel, ModelError> {
        ShellModel::new(&self.study, self.load_factor, self.stepped_support)
    }

    fn model_on(&self, mesh: Mesh) -> Result<ShellModel, ModelError> {
        ShellModel::on_mesh(mesh, &self.study, self.load_factor, self.stepped_support)
    }
}

/// Folds (control nets), sections and stimulus fields at every parameter value, support conflicts.
fn mesh_checks(mesh: &Mesh, loaded: &LoadedStudy, start: &Start) -> Vec<FieldError> {
    let mut errors = Vec::new();
    if matches!(start.study.geometry, GeometrySpec::ControlNet { .. }) {
        errors.extend(checks::fold(mesh));
    }
    errors.extend(checks::sections(mesh, &start.study, ""));
    errors.extend(checks::stimulus(mesh, &start.study, ""));
    if errors.is_empty() {
        for (label, s) in parameter_studies(loaded) {
            match s {
                Ok(s) => {
                    errors.extend(checks::sections(mesh, &s, &label));
                    errors.extend(checks::stimulus(mesh, &s, &label));
                }
                Err(e) => errors.push(e),
            }
            if !errors.is_empty() {
                break;
            }
        }
    }
    errors.extend(checks::support_conflicts(mesh, &start.study, start.stepped_support));
    errors.extend(checks::reaction_moments(mesh, &start.study));
    errors
}

/// The study at each value other than the start that the parameter takes (end, min, max,
/// targets), with a label for messages.
fn parameter_studies(loaded: &LoadedStudy) -> Vec<(String, Result<Study, FieldError>)> {
    let p = &loaded.study.parameter;
    if p.path == "load_factor" {
        return Vec::new();
    }
    let mut values = vec![("end", p.end)];
    values.extend(p.min.map(|v| ("min", v)));
    values.extend(p.max.map(|v| ("max", v)));
    values.extend(p.targets.iter().map(|v| ("target", *v)));
    values
        .into_iter()
        .map(|(what, v)| {
            (format!(" (with {} = {v}, the parameter's {what})", p.path), study::with_value(&loaded.json, &p.path, v))
        })
        .collect()
}

/// A model build failure as a field error.
fn model_error(e: ModelError) -> FieldError {
    match e {
        ModelError::Field(f) => f,
        e => FieldError::new("", e.to_string()),
    }
}

/// The refusal of an unconstrained structure.
fn unconstrained(r: &RigidModes) -> FieldError {
    let approx = if r.exact { "" } else { " (rotations approximated in the closed directions' field)" };
    FieldError::new(
        "/supports",
        format!(
            "the supports leave {} rigid-body motion(s) free{approx}: {}; hold them with supports (`clamped`, `pinned` or `fixed` edges, `fixed` points, `symmetry` planes) or with weak `spring` supports at named points (a free shell under a stimulus needs only those)",
            r.count,
            r.free.join(", ")
        ),
    )
}

/// Whether energy and residual at u = 0 are finite.
fn residual_is_finite(model: &ShellModel) -> bool {
    let q = vec![0.0; model.n_equations()];
    model
        .assemble(&q, Order::Residual)
        .is_ok_and(|a| a.energy.total().is_finite() && a.residual.iter().all(|r| r.is_finite()))
}

/// A residual at u = 0 that overflows, attributed to the first load, prescribed displacement
/// or the stimulus whose removal makes it finite (else the material).
fn overflow(start: &Start) -> FieldError {
    let finite_without = |edit: &dyn Fn(&mut Study)| {
        let mut s = Start { study: start.study.clone(), ..*start };
        edit(&mut s.study);
        s.model().is_ok_and(|m| residual_is_finite(&m))
    };
    let mut path = "/material".to_string();
    for i in 0..start.study.loads.len() {
        if finite_without(&|s: &mut Study| {
            s.loads.remove(i);
        }) {
            path = format!("/loads/{i}");
            break;
        }
    }
    if path == "/material" {
        for (k, sup) in start.study.supports.iter().enumerate() {
            if matches!(sup, SupportSpec::Displacement { .. })
                && finite_without(&|s: &mut Study| {
                    if let SupportSpec::Displacement { value, .. } = &mut s.supports[k] {
                        *value = 0.0;
                    }
                })
            {
                path = format!("/supports/{k}/value");
                break;
            }
        }
    }
    if path == "/material" && start.study.stimulus.is_some() && finite_without(&|s: &mut Study| s.stimulus = None) {
        path = "/stimulus".into();
    }
    FieldError::new(
        path,
        "makes the residual at u = 0 overflow double precision (not finite): the study's numbers are too large for the units; rescale them",
    )
}
