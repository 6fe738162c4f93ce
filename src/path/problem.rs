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

/// A factorization a problem holds, as [`Problem::factorize`] hands it out: the inertia of the
/// factorized matrix and the serial number that [`Problem::solve`] checks. A solve names the
/// factorization it means; a handle the problem no longer holds (another state was factorized
/// since) is a driver's bug, and the solve panics instead of using the wrong matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Factorization {
    /// Sylvester inertia of the factorized matrix.
    pub inertia: Inertia,
    serial: u64,
}

impl Factorization {
    /// The handle of an implementor's factorization number `serial` (distinct for every
    /// factorization it makes).
    pub fn new(inertia: Inertia, serial: u64) -> Self {
        Factorization { inertia, serial }
    }

    /// The implementor's serial number.
    pub fn serial(&self) -> u64 {
        self.serial
    }
}

/// A nonlinear problem R(u, p) = 0 in unknowns u (length [`Problem::dim`]) and a scalar parameter p.
pub trait Problem {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// Residual R(u, p).
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError>;
    /// Factorizes the tangent ∂R/∂u at (u, p), replacing the factorization held so far; returns
    /// its handle for [`Problem::solve`].
    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Factorization, ProblemError>;
    /// Factorizes `K − σM` at (u, p) (M of [`Problem::apply_mass`]) for later solves: shift-invert
    /// where K itself is singular to machine precision (at a located critical point). The
    /// default cannot.
    fn factorize_shifted(&mut self, _u: &[f64], _p: f64, _sigma: f64) -> Result<Factorization, ProblemError> {
        Err(ProblemError::Recoverable("this problem has no shifted factorization".into()))
    }
    /// A typical magnitude of the eigenvalues ω of K φ = ω M φ (max K_ii / max M_ii), in K's
    /// units over M's: the scale of shifts.
    fn spectral_scale(&self) -> f64 {
        1.0
    }
    /// The shift σ = −10³ε·(spectral scale) taken where K is singular to round-off: above the
    /// round-off of ω, far below the rest of the spectrum; |ω| below |σ| is at round-off.
    fn round_off_shift(&self) -> f64 {
        -1e3 * f64::EPSILON * self.spectral_scale()
    }
    /// Solves A x = b in place with the factorization `f` of A.
    ///
    /// # Panics
    /// If the problem no longer holds `f`.
    fn solve(&self, f: &Factorization, b: &mut [f64]);
    /// The handle of the factorization held, if it is that of K itself at exactly (u, p): a
    /// [`Problem::factorize`] there would cost nothing.
    fn factorization_at(&self, _u: &[f64], _p: f64) -> Option<Factorization> {
        None
    }
    /// The inertia of K(u, p) without replacing the factorization held (a count at a side
    /// point, e.g. inside a step). The default factorizes in place.
    fn inertia_elsewhere(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError> {
        self.factorize(u, p).map(|f| f.inertia)
    }
    /// Numeric factorizations so far (for per-event costs).
    fn factorizations(&self) -> usize {
        0
    }
    /// Residual evaluations so far (passes for R alone; for per-event costs).
    fn residual_evaluations(&self) -> usize {
        0
    }
    /// y = K x with the tangent of the last [`Problem::factorize`] call (also when that
    /// factorization failed as singular, so there is no handle to name it); false when the
    /// problem cannot form products.
    fn apply_tangent(&self, _x: &[f64], _y: &mut [f64]) -> bool {
        false
    }
    /// Scale of the residual at p for relative tolerances (e.g. ‖R(0, p)‖, the effective load).
    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError>;
    /// ∂R/∂p at (u, p): exact where R is linear in p, else a central difference.
    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError>;
    /// Whether [`Problem::parameter_derivative`] at a state gives R there in the same pass, so
    /// that a driver needing both asks for the rate first (R is then free). False by default:
    /// a rate by differences of residuals asked for needlessly costs two passes.
    fn rate_gives_residual(&self) -> bool {
        false
    }
    /// A characteristic size of the unknowns (m for displacements: the model's size), used to
    /// keep the automatic path scaling sane on trivial branches where du/dp ≈ 0.
    fn length_scale(&self) -> f64 {
        1.0
    }
    /// Norm of the internal forces summed into the last residual (per equation the sum of the
    /// magnitudes of its contributions), N: the scale of the relative test beside the load
    /// ([`Convergence`]).
    fn internal_force_norm(&self) -> f64 {
        0.0
    }
    /// y = M x with M the problem's Gram ("mass") matrix of the unknowns, for eigenvalues that
    /// converge under refinement (THEORY §5); the identity by default.
    fn apply_mass(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
    }
    /// Directions the eigen solves of the tangent's own class leave out ([`Deflation`]): the
    /// rigid motions that only weak springs hold. None by default.
    fn deflation(&self) -> Option<&Deflation> {
        None
    }
    /// A basis of the span of `modes` (a multiple critical point's eigenspace, M-orthonormal)
    /// adapted to a discrete symmetry of the problem that maps the span onto itself without
    /// fixing each of its vectors: each combination even or odd under it, the directions of
    /// the branches that keep or break it, with the symmetry's name. None where the problem
    /// knows no such symmetry: the drivers keep the eigen solver's basis.
    fn symmetry_adapted(&self, _modes: &[Vec<f64>]) -> Option<(Vec<Vec<f64>>, String)> {
        None
    }
    /// Stability classes besides the tangent's own, by label: operators of the second variation
    /// that the path's tangent does not contain (the circumferential wave numbers of a shell of
    /// revolution; the antisymmetric classes of a symmetry-reduced patch). The drivers count
    /// them at every accepted point and locate where a count changes. None by default.
    fn side_classes(&self) -> Vec<String> {
        Vec::new()
    }
    /// The unstable count (negative eigenvalues) of side class `class` at (u, p).
    fn side_count(&mut self, _u: &[f64], _p: f64, _class: usize) -> Result<usize, ProblemError> {
        Err(ProblemError::Fatal("this problem has no side classes".into()))
    }
    /// The eigenvalue of index `index` (ascending from 0) of side class `class` at (u, p), in
    /// the class operator's units, with its unit eigenvector in the class's unknowns: a test
    /// function through zero where that eigenvalue crosses.
    fn side_eigen(
        &mut self,
        _u: &[f64],
        _p: f64,
        _class: usize,
        _index: usize,
    ) -> Result<(f64, Vec<f64>), ProblemError> {
        Err(ProblemError::Fatal("this problem has no side classes".into()))
    }
    /// Total potential energy Π(u, p), J (for records; conservative parts only).
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError>;
}

/// The convergence test every Newton iteration uses (natural, corrector, augmented): the
/// residual against the tolerance times the larger of the effective load and the internal force
/// norm of the *current* state (per equation the sum of the magnitudes of its contributions,
/// [`Problem::internal_force_norm`]). The internal forces make the test relative to what flows
/// through the structure, so a prestressed state whose net load cancels (a clamped film under
/// its natural stretch) converges normally instead of being judged against round-off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Convergence {
    /// Relative tolerance.
    pub tolerance: f64,
    /// Effective load ‖R(0, p)‖ (N), see [`Problem::residual_scale`].
    pub load: f64,
}

/// Newton updates below this size relative to the state (about 4500 ε: twelve digits no longer
/// change) that also stop decreasing are round-off: the state is converged to machine precision
/// whatever its residual, whose round-off floor is set by the gross terms inside the kernel (the
/// natural strains a stimulus subtracts, the membrane forces of a thin shell), not by the sums
/// the residual test sees.
pub const ROUND_OFF_UPDATE: f64 = 1e-12;

impl Convergence {
    /// The scale of the test at a state with internal force norm `internal`, N.
    pub fn scale(&self, internal: f64) -> f64 {
        self.load.max(internal)
    }

    /// The residual norm to meet, N.
    pub fn limit(&self, internal: f64) -> f64 {
        self.tolerance * self.scale(internal)
    }

    /// Converged by the residual test.
    pub fn met(&self, rn: f64, internal: f64) -> bool {
        rn <= self.limit(internal) || rn == 0.0
    }

    /// Converged at round-off: the last Newton update relative to the state is below
    /// [`ROUND_OFF_UPDATE`] and no smaller than half the one before (quadratic convergence has
    /// ended in noise), so further iterations cannot improve the state.
    pub fn at_round_off(&self, update: f64, previous: f64) -> bool {
        update <= ROUND_OFF_UPDATE && update > 0.5 * previous
    }
}

/// The factorization of K(u, p) and its shift 0, or where K is singular to round-off that of
/// K − σM with σ = [`Problem::round_off_shift`]; an error saying both where that fails too.
pub fn factorize_or_shifted<P: Problem + ?Sized>(
    pr: &mut P,
    u: &[f64],
    p: f64,
) -> Result<(f64, Factorization), ProblemError> {
    match pr.factorize(u, p) {
        Ok(f) => Ok((0.0, f)),
        Err(ProblemError::Recoverable(why)) => {
            let sigma = pr.round_off_shift();
            let both = |e| format!("K singular ({why}) and K − σM too: {e}");
            let f = pr.factorize_shifted(u, p, sigma).map_err(|e| match e {
                ProblemError::Recoverable(e) => ProblemError::Recoverable(both(e)),
                ProblemError::Fatal(e) => ProblemError::Fatal(both(e)),
            })?;
            Ok((sigma, f))
        }
        Err(e) => Err(e),
    }
}

/// The linear combination Σ w_k x_k of equal-length `vectors` with `weights`.
pub fn combination<'a>(vectors: &[Vec<f64>], weights: impl IntoIterator<Item = &'a f64>) -> Vec<f64> {
    let mut out = vec![0.0; vectors.first().map_or(0, Vec::len)];
    for (x, &w) in vectors.iter().zip(weights) {
        out.iter_mut().zip(x).for_each(|(a, b)| *a += w * b);
    }
    out
}

/// Euclidean dot product.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Directions R (in the unknowns) taken out of eigen solves M-orthogonally: the rigid motions of
/// a structure that only weak springs hold, whose eigenvalues (about k/‖u‖²_M) are as near zero
/// as a critical point's, so that inverse iteration and the Lanczos solves there would return
/// a mixture of them and the critical mode (the free sphere's mode was 1 − 1.5e-8 rigid). The
/// shift-invert operator becomes P (K − σM)⁻¹ Pᵀ M with P = I − R G⁻¹ (MR)ᵀ, G = Rᵀ M R, which
/// is M-self-adjoint and has the directions R in its null space.
#[derive(Clone, Debug)]
pub struct Deflation {
    r: Vec<Vec<f64>>,
    mr: Vec<Vec<f64>>,
    inverse: nalgebra::DMatrix<f64>,
}

impl Deflation {
    /// The deflation of the directions `r`, with `mr` = M r each; None when they are not
    /// independent in M.
    pub fn new(r: Vec<Vec<f64>>, mr: Vec<Vec<f64>>) -> Option<Self> {
        let k = r.len();
        let gram = nalgebra::DMatrix::from_fn(k, k, |i, j| dot(&r[i], &mr[j]));
        let inverse = gram.cholesky()?.inverse();
        Some(Deflation { r, mr, inverse })
    }

    /// x ← P x = x − R G⁻¹ (MR)ᵀ x: x made M-orthogonal to the directions.
    pub fn project(&self, x: &mut [f64]) {
        Self::remove(x, &self.mr, &self.r, &self.inverse);
    }

    /// b ← Pᵀ b = b − MR G⁻¹ Rᵀ b: the same on a vector b = M x (M P x from M x).
    pub fn project_dual(&self, b: &mut [f64]) {
        Self::remove(b, &self.r, &self.mr, &self.inverse);
    }

    /// `x` projected ([`Deflation::project`]) and scaled back to its M-norm, with the part of
    /// that norm the directions carried (0 to 1; `mass` applies M). `x` itself (and 0) when
    /// nothing is left.
    pub fn split(&self, x: &[f64], mass: impl Fn(&[f64], &mut [f64])) -> (Vec<f64>, f64) {
        let m_norm = |v: &[f64]| {
            let mut mv = vec![0.0; v.len()];
            mass(v, &mut mv);
            dot(v, &mv).sqrt()
        };
        let mut out = x.to_vec();
        self.project(&mut out);
        let (before, after) = (m_norm(x), m_norm(&out));
        if !(after > 0.0 && after.is_finite()) {
            return (x.to_vec(), 0.0);
        }
        out.iter_mut().for_each(|v| *v *= before / after);
        (out, (1.0 - (after / before).powi(2)).max(0.0).sqrt())
    }

    fn remove(x: &mut [f64], test: &[Vec<f64>], along: &[Vec<f64>], inverse: &nalgebra::DMatrix<f64>) {
        let c = inverse * nalgebra::DVector::from_iterator(test.len(), test.iter().map(|v| dot(v, x)));
        for (ci, a) in c.iter().zip(along) {
            x.iter_mut().zip(a).for_each(|(xi, ai)| *xi -= ci * ai);
        }
    }
}
