//! The interface between a discretized physical model and the solvers (Newton, load stepping,
//! and later continuation): residual, factorized tangent, and a residual scale. Solvers know
//! nothing of shells.

use crate::linalg::Inertia;

/// Why a problem could not be evaluated at a state.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The state is inadmissible or the tangent singular: the caller should cut the step.
    #[error("{0}")]
    Recoverable(String),
    /// Bad input or an internal failure: stop.
    #[error("{0}")]
    Fatal(String),
}

/// A nonlinear problem R(u, p) = 0 in unknowns u (length [`Problem::dim`]) and a scalar parameter p.
pub trait Problem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Residual R(u, p).
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError>;
    /// Factorizes the tangent ∂R/∂u at (u, p) for later [`Problem::solve`] calls; returns its inertia.
    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError>;
    /// Solves K x = b in place with the last factorization.
    fn solve(&self, b: &mut [f64]);
    /// y = K x with the tangent of the last [`Problem::factorize`] call (also when that
    /// factorization failed as singular); false when the problem cannot form products.
    fn apply_tangent(&self, _x: &[f64], _y: &mut [f64]) -> bool {
        false
    }
    /// Scale of the residual at p for relative tolerances (e.g. ‖R(0, p)‖, the effective load).
    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError>;
    /// ∂R/∂p at (u, p): exact where R is linear in p, else a central difference.
    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError>;
    /// A characteristic size of the unknowns (m for displacements: the model's size), used to
    /// keep the automatic path scaling sane on trivial branches where du/dp ≈ 0.
    fn length_scale(&self) -> f64 {
        1.0
    }
    /// Norm of the internal forces summed into the last residual (per equation the sum of the
    /// magnitudes of its contributions). Prestressed states whose net load nearly cancels
    /// (a uniformly stretched clamped film) need it as the scale of the relative test.
    fn internal_force_norm(&self) -> f64 {
        0.0
    }
    /// y = M x with M the problem's Gram ("mass") matrix of the unknowns, for eigenvalues that
    /// converge under refinement (THEORY §5); the identity by default.
    fn apply_mass(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }
    /// Total potential energy Π(u, p), J (for records; conservative parts only).
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError>;
}

/// Converged by the residual test: ‖R‖ ≤ tolerance · load scale.
pub fn converged(rn: f64, tolerance: f64, scale: f64) -> bool {
    rn <= tolerance * scale || rn == 0.0
}

/// Tracks Newton's residuals to recognize round-off: quadratic convergence that stopped
/// decreasing (two iterations in a row without halving ‖R‖) while ‖R‖ is already below 1e-6 of
/// the larger of the load scale and the internal force norm. Prestressed states whose net load
/// cancels (a uniformly stretched clamped film) can only converge this way.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stagnation {
    previous: Option<f64>,
    stalled: usize,
}

impl Stagnation {
    /// Records ‖R‖ of an iteration; true when the iteration has reached round-off.
    pub fn at_round_off(&mut self, rn: f64, scale: f64, internal: f64) -> bool {
        self.stalled = match self.previous {
            Some(p) if rn > 0.5 * p => self.stalled + 1,
            _ => 0,
        };
        self.previous = Some(rn);
        self.stalled >= 2 && rn <= 1e-6 * scale.max(internal)
    }
}

/// Euclidean dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
