//! Location of a simple critical point (fold or bifurcation) by Newton on the minimally augmented
//! system (Govaerts; the standard of MatCont and BifurcationKit), on the [`Problem`] trait only.
//!
//! Unknowns (u, p); equations R(u, p) = 0 and g(u, p) = 0, where g is the border of
//! `[K φ; φᵀ 0] [v; g] = [0; 1]` with K = ∂R/∂u and a fixed border φ (an approximate null
//! vector). g vanishes exactly where K is singular. The augmented system is regular at simple
//! folds (and transcritical points), so Newton converges quadratically from a point located
//! roughly by regula falsi. At a symmetric pitchfork it is singular (the energy is even in the
//! mode's amplitude, so g_u·φ = 0 and (φ, 0) is a null vector): there the driver finds the zero
//! of a test function along the path instead (with borders Mφ, `path::continuation`).
//!
//! With K symmetric the left and right null vectors coincide, so g_u = −vᵀ(∂K/∂u)v and
//! g_p = −vᵀ(∂K/∂p)v. Both are third derivatives of the energy along v and are taken by one-sided
//! differences from the iterate, one residual (and one R_p) at u + hv: g_u = −D²R[v, v] =
//! −2(R(u + hv) − R(u) − h K v)/h² with K v = −g φ from the bordered solve, and
//! g_p = −v·(R_p(u + hv) − R_p(u))/h. They only set the rate of convergence (their O(h) error,
//! about 1e-4 relative, leaves it superlinear); the located point is defined by R and g
//! themselves, which are exact.

use crate::path::problem::{dot, norm, Convergence, Factorization, Problem, ProblemError};

/// Settings of the augmented Newton iteration.
#[derive(Clone, Copy, Debug)]
pub struct AugmentedSettings {
    /// Relative residual tolerance of R (as in the path's corrector).
    pub tolerance: f64,
    /// Converged when the last update of p is below this times the parameter scale.
    pub parameter_tolerance: f64,
    /// Scale of p for the relative test (e.g. max(|p|, 1e-3 × the parameter range)).
    pub parameter_scale: f64,
    /// Newton iterations.
    pub max_iterations: usize,
    /// The iteration is abandoned when p leaves this interval (the bracket of the rough location,
    /// widened): it has found another critical point or diverged.
    pub bounds: (f64, f64),
}

/// A located critical point.
#[derive(Clone, Debug)]
pub struct Located {
    /// Unknowns at the critical point.
    pub u: Vec<f64>,
    /// Critical parameter.
    pub p: f64,
    /// v of the bordered system, normalized to unit Euclidean length: the null vector of K.
    pub null_vector: Vec<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Error estimate of p: |Δp| of the last Newton update, or where the last two updates show
    /// quadratic convergence (the last below a tenth of the one before) the next one that model
    /// predicts, |Δp_k|³/|Δp_(k−1)|².
    pub parameter_error: f64,
    /// Eigenvalue of K φ = ω M φ nearest zero there, as the Rayleigh quotient of v:
    /// vᵀKv / vᵀMv = −g / vᵀMv (K v = −g φ and φᵀv = 1).
    pub eigenvalue: f64,
    /// ‖R‖ at the located point.
    pub residual_norm: f64,
    /// Scale of the relative residual test there, N.
    pub residual_scale: f64,
    /// The residual norm it had to meet, N.
    pub residual_limit: f64,
    /// K was singular to machine precision at the point (smallest pivot below ε·max|K_ij|), so
    /// g = 0 to round-off and the null vector is that of the previous iterate.
    pub singular: bool,
}

/// Newton on the minimally augmented system from (u0, p0) with border `phi` (any scaling).
/// Errors when it does not converge within the settings (the caller keeps its rough location).
pub fn locate<P: Problem>(
    pr: &mut P,
    u0: &[f64],
    p0: f64,
    phi: &[f64],
    set: &AugmentedSettings,
) -> Result<Located, ProblemError> {
    let phi_n = norm(phi);
    if !(phi_n > 0.0) {
        return Err(ProblemError::Recoverable("zero border vector".into()));
    }
    let phi: Vec<f64> = phi.iter().map(|x| x / phi_n).collect();
    let (mut u, mut p) = (u0.to_vec(), p0);
    let mut last_dp = f64::INFINITY;
    let mut previous_dp = f64::INFINITY;
    let mut last_v = Vec::new();
    // p moves within the rough bracket only: the effective load there is that at p0.
    let test = Convergence { tolerance: set.tolerance, load: pr.residual_scale(p0)? };
    for it in 0..=set.max_iterations {
        // Factorized first: where the tangent's pass gives R (the patch model), R is free.
        let bordered = border(pr, &u, p, &phi);
        let r = pr.residual(&u, p)?;
        let internal = pr.internal_force_norm();
        let rn = norm(&r);
        let (scale, limit) = (test.scale(internal), test.limit(internal));
        let ok_r = test.met(rn, internal);
        let (v, g, held) = match bordered {
            Ok((v, g, f)) => (v, g, Some(f)),
            // K singular to machine precision after a Newton update (its smallest pivot below
            // ε·max|K_ij|): the factorization cannot resolve g from zero, so the point is
            // critical to round-off; it is accepted once R has converged, with the last null
            // vector, and reported as such (`Located::singular`).
            Err(ProblemError::Recoverable(_)) if ok_r && it > 0 => (last_v.clone(), 0.0, None),
            Err(e) => return Err(e),
        };
        let singular = held.is_none();
        if ok_r && (last_dp <= set.parameter_tolerance * set.parameter_scale || singular) {
            let mut mv = vec![0.0; v.len()];
            pr.apply_mass(&v, &mut mv);
            let eigenvalue = -g / dot(&v, &mv);
            let vn = norm(&v);
            return Ok(Located {
                null_vector: v.iter().map(|x| x / vn).collect(),
                u,
                p,
                iterations: it,
                parameter_error: if last_dp <= 0.1 * previous_dp {
                    last_dp.powi(3) / previous_dp.powi(2)
                } else {
                    last_dp
                },
                eigenvalue,
                residual_norm: rn,
                residual_scale: scale,
                residual_limit: limit,
                singular,
            });
        }
        if it == set.max_iterations {
            break;
        }
        let f = held.expect("a singular tangent returned above");
        let (du, dp) = newton_step(pr, &f, &u, p, &r, (&v, g, &phi))?;
        last_v = v;
        u.iter_mut().zip(&du).for_each(|(x, d)| *x += d);
        p += dp;
        previous_dp = last_dp;
        last_dp = dp.abs();
        if !(p >= set.bounds.0 && p <= set.bounds.1) {
            return Err(ProblemError::Recoverable(format!("augmented Newton left the bracket: p = {p:e}")));
        }
        if std::env::var_os("STIMSHELL_TRACE").is_some() {
            eprintln!(
                "      augmented {it}: |R| = {rn:.3e} (limit {limit:.3e}), g = {g:.3e}, dp = {dp:.3e}, p = {p:.12e}"
            );
        }
    }
    Err(ProblemError::Recoverable(format!("augmented Newton did not converge in {} iterations", set.max_iterations)))
}

/// Factorizes K(u, p) and solves the bordered system: v = z/(φᵀz), g = −1/(φᵀz) with K z = φ;
/// returns v, g and the factorization.
fn border<P: Problem>(
    pr: &mut P,
    u: &[f64],
    p: f64,
    phi: &[f64],
) -> Result<(Vec<f64>, f64, Factorization), ProblemError> {
    let f = pr.factorize(u, p)?;
    let mut z = phi.to_vec();
    pr.solve(&f, &mut z);
    let c = dot(phi, &z);
    if !(c.is_finite() && c != 0.0) {
        return Err(ProblemError::Recoverable("bordered system singular (φ orthogonal to K⁻¹φ)".into()));
    }
    Ok((z.iter().map(|x| x / c).collect(), -1.0 / c, f))
}

/// The Newton update of (u, p) for [K R_p; g_uᵀ g_p] [Δu; Δp] = −[R; g] by block elimination on
/// the factorization `f` of K made by [`border`], with two steps of iterative refinement: near the
/// critical point K is nearly singular and plain block elimination loses the component along
/// the null vector (Govaerts), while the augmented matrix itself is well conditioned.
fn newton_step<P: Problem>(
    pr: &mut P,
    f: &Factorization,
    u: &[f64],
    p: f64,
    r: &[f64],
    (v, g, phi): (&[f64], f64, &[f64]),
) -> Result<(Vec<f64>, f64), ProblemError> {
    let rp = pr.parameter_derivative(u, p)?;
    let (gu, gp) = border_gradient(pr, (u, p), (v, g, phi), r, &rp)?;
    let mut b = rp.clone();
    pr.solve(f, &mut b);
    let denominator = gp - dot(&gu, &b);
    // Solves [K R_p; g_uᵀ g_p] [x; y] = [f; h].
    let eliminate = |pr: &P, rhs: &[f64], h: f64| -> (Vec<f64>, f64) {
        let mut a = rhs.to_vec();
        pr.solve(f, &mut a);
        let y = (h - dot(&gu, &a)) / denominator;
        (a.iter().zip(&b).map(|(ai, bi)| ai - y * bi).collect(), y)
    };
    let minus_r: Vec<f64> = r.iter().map(|x| -x).collect();
    let (mut du, mut dp) = eliminate(pr, &minus_r, -g);
    let mut kx = vec![0.0; u.len()];
    for _ in 0..2 {
        if !pr.apply_tangent(&du, &mut kx) {
            break;
        }
        let res: Vec<f64> = (0..u.len()).map(|i| minus_r[i] - kx[i] - rp[i] * dp).collect();
        let (ddu, ddp) = eliminate(pr, &res, -g - dot(&gu, &du) - gp * dp);
        du.iter_mut().zip(&ddu).for_each(|(x, d)| *x += d);
        dp += ddp;
    }
    if !(dp.is_finite() && du.iter().all(|x| x.is_finite())) {
        return Err(ProblemError::Recoverable("augmented Newton matrix singular".into()));
    }
    Ok((du, dp))
}

/// g_u = −D²R[v, v] and g_p = −v·∂(Kv)/∂p by one-sided differences along v from (u, p), where
/// R = `r0`, R_p = `rp0` and K v = −g φ, with a step of 1e-4 of the model size (R of a Koiter
/// shell is nearly cubic in u, so the difference is accurate long before round-off matters).
fn border_gradient<P: Problem>(
    pr: &mut P,
    (u, p): (&[f64], f64),
    (v, g, phi): (&[f64], f64, &[f64]),
    r0: &[f64],
    rp0: &[f64],
) -> Result<(Vec<f64>, f64), ProblemError> {
    let vmax = v.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(f64::MIN_POSITIVE);
    let h = 1e-4 * pr.length_scale() / vmax;
    let up: Vec<f64> = u.iter().zip(v).map(|(x, y)| x + h * y).collect();
    // R_p first where its pass gives R (a stimulus parameter's exact rate).
    let (kp_plus, rplus) = if pr.rate_gives_residual() {
        let kp = pr.parameter_derivative(&up, p)?;
        (kp, pr.residual(&up, p)?)
    } else {
        let r = pr.residual(&up, p)?;
        (pr.parameter_derivative(&up, p)?, r)
    };
    let gu = (0..u.len()).map(|i| -2.0 * (rplus[i] - r0[i] + h * g * phi[i]) / (h * h)).collect();
    let gp = -(0..u.len()).map(|i| v[i] * (kp_plus[i] - rp0[i])).sum::<f64>() / h;
    Ok((gu, gp))
}
