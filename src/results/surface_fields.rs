//! Point fields of a state for post-processing: the current mean and Gaussian curvature and the
//! invariants of the membrane and bending strains at any surface point.
//!
//! The kinematics are the kernel's ([`ShellModel::forms_at`] → [`shell::strains`]), so the
//! pictures and VTK files show exactly what the energy sees. Strains are tensors in the patch
//! parameters (whose lengths are not metres), so only their invariants relative to the
//! reference metric are written: the eigenvalues of the mixed tensor `A^αγ x_γβ`, i.e. the
//! principal values along reference-orthonormal directions (dimensionless for ε, 1/m for κ).

use crate::model::ShellModel;
use crate::shell::stimulus::Stimulus;
use crate::shell::{self, Forms, Voigt};
use crate::study::expr::PointVars;
use crate::study::Study;

/// Fields of one state at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointFields {
    /// Mean curvature of the current surface `H = ½ a^αβ b_αβ`, 1/m (> 0 bending toward +a₃).
    pub mean_curvature: f64,
    /// Gaussian curvature of the current surface `K = det b / det a`, 1/m².
    pub gaussian_curvature: f64,
    /// Principal Green–Lagrange membrane strains of `ε = ½(a − A)`, larger first.
    pub membrane: [f64; 2],
    /// Principal bending strains of `κ = B − b`, 1/m, larger first.
    pub bending: [f64; 2],
    /// Principal elastic membrane strains `ε − ε̄` (what the stimulus does not explain).
    pub elastic_membrane: [f64; 2],
    /// Principal elastic bending strains `κ − κ̄`, 1/m.
    pub elastic_bending: [f64; 2],
}

/// Evaluates [`PointFields`] of states of one model at one parameter value (the natural strains
/// depend on the parameter, so build one per parameter value).
pub struct FieldEvaluator<'a> {
    model: &'a ShellModel,
    stimulus: Stimulus,
}

impl<'a> FieldEvaluator<'a> {
    /// An evaluator for `model` configured by `study` (the study at the state's parameter).
    pub fn new(model: &'a ShellModel, study: &Study) -> Result<Self, String> {
        let stimulus = crate::study::compile::stimulus(study, &model.config.section_model)?;
        Ok(FieldEvaluator { model, stimulus })
    }

    /// Fields at parameters `uv` of the state with full DOFs `u`. Where the surface is
    /// degenerate (a disc centre or cap pole, where a₁×a₂ = 0) the point is moved 10⁻⁶ towards
    /// the patch centre, the limit of the fields there.
    pub fn at(&self, uv: [f64; 2], u: &[f64]) -> Result<PointFields, String> {
        let (reference, current) = match self.model.forms_at(uv, u) {
            Ok(f) => f,
            Err(_) => {
                let nudged = uv.map(|t| t + 1e-6 * (0.5 - t).signum());
                self.model.forms_at(nudged, u).map_err(|e| format!("at (u, v) = {uv:?}: {e}"))?
            }
        };
        let x = self.model.reference_position(uv);
        let natural = self.stimulus.natural(&reference, &PointVars::new([x[0], x[1], x[2]], uv))?;
        let (eps, kap) = shell::strains(&reference, &current);
        let principal = |s: Voigt| principal_values(&reference, s);
        Ok(PointFields {
            mean_curvature: current.mean_curvature(),
            gaussian_curvature: current.gaussian_curvature(),
            membrane: principal(eps),
            bending: principal(kap),
            elastic_membrane: principal(eps - natural.strain),
            elastic_bending: principal(kap - natural.bending),
        })
    }
}

/// Eigenvalues (larger first) of the mixed tensor `A^αγ x_γβ` of a covariant strain `x` given in
/// strain Voigt form `[x₁₁, x₂₂, 2x₁₂]`, relative to the reference metric `A`.
pub fn principal_values(reference: &Forms, x: Voigt) -> [f64; 2] {
    let m = reference.metric;
    let det_a = m[0] * m[1] - m[2] * m[2];
    let x12 = 0.5 * x[2];
    // tr(A⁻¹x) and det(A⁻¹x) = det x / det A; A⁻¹x is self-adjoint in the A inner product,
    // so its eigenvalues are real (clamp the discriminant's round-off).
    let trace = (m[1] * x[0] + m[0] * x[1] - 2.0 * m[2] * x12) / det_a;
    let det = (x[0] * x[1] - x12 * x12) / det_a;
    let half = 0.5 * trace;
    let root = (half * half - det).max(0.0).sqrt();
    [half + root, half - root]
}
