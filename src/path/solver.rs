//! Newton's method and load stepping in one scalar parameter, with step cutting: a step whose
//! Newton iteration fails is retried at half the parameter increment and never accepted
//! unconverged.

use crate::path::problem::{norm, Convergence, Problem, ProblemError};

/// Newton settings.
#[derive(Clone, Copy, Debug)]
pub struct NewtonSettings {
    /// Relative residual tolerance.
    pub tolerance: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
}

/// A converged Newton solve.
#[derive(Clone, Debug)]
pub struct Converged {
    /// Solution.
    pub u: Vec<f64>,
    /// Iterations used (tangent factorizations).
    pub iterations: usize,
    /// Final ‖R‖, N (of the linear system for a linear solve).
    pub residual_norm: f64,
    /// Scale of the relative test: max(effective load, internal force norm), N.
    pub scale: f64,
    /// The residual norm the solve had to meet, tolerance × scale, N.
    pub limit: f64,
    /// Accepted at round-off (the last update at machine precision), not by the residual test.
    pub round_off: bool,
    /// The last Newton update relative to the state (∞ without an update).
    pub update: f64,
}

/// Why Newton did not converge.
#[derive(Debug, thiserror::Error)]
pub enum NewtonError {
    /// Not converged within the iterations, or diverged, or hit an inadmissible state.
    #[error("Newton did not converge at p = {p}: {reason}")]
    NotConverged { p: f64, reason: String },
    /// A fatal problem error.
    #[error("{0}")]
    Fatal(String),
}

/// Newton's method from `u0` at parameter `p`, converged by the [`Convergence`] test (the
/// tolerance times the larger of the effective load and the current internal force norm).
/// With `linear` it is one solve with the tangent at `u0`, and the residual reported is that of
/// the linear system, R(u₀) + K Δu (the nonlinear residual says nothing about a linear analysis).
pub fn newton(
    problem: &mut dyn Problem,
    u0: &[f64],
    p: f64,
    s: NewtonSettings,
    linear: bool,
) -> Result<Converged, NewtonError> {
    let fail = |reason: String| NewtonError::NotConverged { p, reason };
    let lift = |e: ProblemError| match e {
        ProblemError::Recoverable(m) => NewtonError::NotConverged { p, reason: m },
        ProblemError::Fatal(m) => NewtonError::Fatal(m),
    };
    let test = Convergence { tolerance: s.tolerance, load: problem.residual_scale(p).map_err(lift)? };
    let mut u = u0.to_vec();
    // Each iterate is factorized first: the tangent's pass gives the residual too, and a
    // converged state needs the factorization anyway (its inertia, the path's tangent).
    let mut factorized = problem.factorize(&u, p);
    let mut r = problem.residual(&u, p).map_err(lift)?;
    let mut internal = problem.internal_force_norm();
    let mut rn = norm(&r);
    let (mut last_update, mut previous_update) = (f64::INFINITY, f64::INFINITY);
    let done = |u: Vec<f64>, it: usize, rn: f64, internal: f64, round_off: bool, update: f64| Converged {
        u,
        iterations: it,
        residual_norm: rn,
        scale: test.scale(internal),
        limit: test.limit(internal),
        round_off,
        update,
    };
    for it in 0..=s.max_iterations {
        if !rn.is_finite() {
            return Err(fail(format!("residual is not finite after {it} iterations")));
        }
        if test.met(rn, internal) {
            return Ok(done(u, it, rn, internal, false, last_update));
        }
        if test.at_round_off(last_update, previous_update) {
            return Ok(done(u, it, rn, internal, true, last_update));
        }
        if it == s.max_iterations {
            break;
        }
        if rn > 1e8 * test.scale(internal) {
            return Err(fail(format!("diverged: ‖R‖ = {rn:e} against scale {:e}", test.scale(internal))));
        }
        let f = factorized.map_err(lift)?;
        let mut du = r.clone();
        problem.solve(&f, &mut du);
        previous_update = last_update;
        last_update = norm(&du) / norm(&u).max(f64::MIN_POSITIVE);
        u.iter_mut().zip(&du).for_each(|(x, d)| *x -= d);
        if linear {
            let rn = linear_residual(problem, &r, &du);
            if !test.met(rn, internal) {
                return Err(fail(format!("the linear solve left ‖R₀ − KΔu‖ = {rn:e} > {:e}", test.limit(internal))));
            }
            return Ok(done(u, 1, rn, internal, false, last_update));
        }
        factorized = problem.factorize(&u, p);
        r = problem.residual(&u, p).map_err(lift)?;
        internal = problem.internal_force_norm();
        rn = norm(&r);
        if std::env::var_os("STIMSHELL_TRACE").is_some() {
            eprintln!("    newton {it}: |R| = {rn:e}, limit {:e}", test.limit(internal));
        }
    }
    Err(fail(format!("‖R‖ = {rn:e} > {:e} after {} iterations", test.limit(internal), s.max_iterations)))
}

/// ‖R₀ − K Δ‖ of the linear system K Δ = R₀ just solved (the product with the factorized tangent).
fn linear_residual(problem: &dyn Problem, r0: &[f64], du: &[f64]) -> f64 {
    let mut kdu = vec![0.0; du.len()];
    if !problem.apply_tangent(du, &mut kdu) {
        return f64::NAN;
    }
    norm(&r0.iter().zip(&kdu).map(|(a, b)| a - b).collect::<Vec<_>>())
}

/// An accepted equilibrium state.
#[derive(Clone, Debug)]
pub struct Step {
    /// Parameter value.
    pub p: f64,
    /// The converged solve.
    pub solution: Converged,
    /// How many halvings of the nominal increment led to it (0 = a nominal step).
    pub cuts: usize,
    /// Index k of the value start + k·Δp the stepping approaches next (steps + 1: done).
    pub target: usize,
    /// The halving counter after this step (a restart from it continues with this).
    pub cuts_after: usize,
}

/// Load stepping settings.
#[derive(Clone, Copy, Debug)]
pub struct SteppingSettings {
    /// Newton settings.
    pub newton: NewtonSettings,
    /// Maximum halvings of a failed increment.
    pub max_cuts: usize,
    /// One linear solve per step from the reference state.
    pub linear: bool,
}

/// Where load stepping begins.
#[derive(Clone, Debug)]
pub enum Resume {
    /// Solve at the start value first.
    Fresh,
    /// Continue from an accepted state (a restart): the state before it (for the predictor),
    /// the state itself, and its [`Step::target`] and [`Step::cuts_after`].
    From { previous: Option<(f64, Vec<f64>)>, current: (f64, Vec<f64>), target: usize, cuts: usize },
}

/// Steps p from `start` to `end` in `steps` equal increments, calling `on_step` for every
/// accepted state (including the start) as soon as it is found. A failed increment is halved
/// up to `max_cuts` times; the intermediate states are accepted and reported too. The
/// predictor extrapolates the last two states linearly in p. A step whose increment rounds to
/// zero cannot advance the parameter and is a failure.
/// The callback also gets the problem back, to evaluate outputs at the accepted state.
pub fn step_parameter<P: Problem>(
    problem: &mut P,
    start: f64,
    end: f64,
    steps: usize,
    s: SteppingSettings,
    resume: Resume,
    on_step: &mut dyn FnMut(&Step, &mut P) -> Result<(), String>,
) -> Result<(), NewtonError> {
    let zero = vec![0.0; problem.dim()];
    let (mut prev, mut cur, first, mut cuts) = match resume {
        Resume::Fresh => {
            let sol = newton(problem, &zero, start, s.newton, s.linear)?;
            let u = sol.u.clone();
            on_step(&Step { p: start, solution: sol, cuts: 0, target: 1, cuts_after: 0 }, problem)
                .map_err(NewtonError::Fatal)?;
            (None, (start, u), 1, 0)
        }
        Resume::From { previous, current, target, cuts } => (previous, current, target, cuts),
    };
    let dp = (end - start) / steps as f64;
    for k in first..=steps {
        let target = start + dp * k as f64;
        while cur.0 != target {
            let p = if cuts == 0 { target } else { cur.0 + (target - cur.0) / 2f64.powi(cuts as i32) };
            if p == cur.0 {
                // The halved increment rounds to zero: the step cannot advance the parameter.
                return Err(NewtonError::NotConverged {
                    p,
                    reason: format!("the increment toward {target} rounds to zero after {cuts} halvings"),
                });
            }
            let guess = if s.linear { zero.clone() } else { predict(&prev, &cur, p) };
            match newton(problem, &guess, p, s.newton, s.linear) {
                Ok(sol) => {
                    let cuts_after = cuts.saturating_sub(1);
                    let next = if p == target { k + 1 } else { k };
                    let step = Step { p, solution: sol, cuts, target: next, cuts_after };
                    on_step(&step, problem).map_err(NewtonError::Fatal)?;
                    prev = Some(std::mem::replace(&mut cur, (p, step.solution.u)));
                    cuts = cuts_after;
                }
                Err(NewtonError::NotConverged { .. }) if cuts < s.max_cuts => cuts += 1,
                Err(e) => return Err(e),
            }
        }
    }
    Ok(())
}

/// Linear extrapolation in p from the last two states (or the last one).
fn predict(prev: &Option<(f64, Vec<f64>)>, cur: &(f64, Vec<f64>), p: f64) -> Vec<f64> {
    match prev {
        Some((p0, u0)) if cur.0 != *p0 => {
            let t = (p - cur.0) / (cur.0 - p0);
            cur.1.iter().zip(u0).map(|(c, o)| c + t * (c - o)).collect()
        }
        _ => cur.1.clone(),
    }
}
