//! Pseudo-arclength continuation of R(u, p) = 0 in a scalar parameter (THEORY §5), on the
//! [`Problem`] trait only: no physics here.
//!
//! Path length `ds² = w²‖Δu‖² + Δp²` with a weight w on the unknowns (automatic: the first
//! tangent gets equal parts, or set by the caller). Tangent predictor, Newton corrector on the
//! bordered system `[K R_p; w²t_uᵀ t_p]` solved by block elimination with two solves per
//! iteration on one factorization of K. Limit points are detected by a sign change of dp/ds and
//! located by regula falsi on the path length; targets (parameter values) are hit exactly by a
//! final natural-parameter Newton solve.

use crate::linalg::Inertia;
use crate::path::hermite;
use crate::path::problem::{combination, dot, norm, Convergence, Factorization, Problem, ProblemError};
use crate::path::solver::{self, newton, NewtonError, NewtonSettings};
use serde::{Deserialize, Serialize};

mod side;
mod visited;

pub use visited::{Crossing, Visited};

/// Driver settings.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Initial path step (in the weighted norm).
    pub ds: f64,
    /// Smallest step before giving up.
    pub ds_min: f64,
    /// Largest step.
    pub ds_max: f64,
    /// Maximum accepted steps (regular points).
    pub max_steps: usize,
    /// Maximum path length.
    pub max_arclength: f64,
    /// The path stops where p leaves [p_min, p_max]; the bound is hit exactly.
    pub bounds: (f64, f64),
    /// Parameter values to hit exactly when the path crosses them.
    pub targets: Vec<f64>,
    /// Relative residual tolerance.
    pub tolerance: f64,
    /// Newton iterations per corrector attempt.
    pub max_iterations: usize,
    /// Iterations the step adaptation aims at.
    pub target_iterations: usize,
    /// Weight w of the unknowns in the path norm; None = automatic.
    pub scale: Option<f64>,
    /// Initial direction of travel in p: +1 or −1.
    pub direction: f64,
    /// Relative accuracy of located folds in p.
    pub fold_tolerance: f64,
    /// End the path at the first located fold or bifurcation (critical curves).
    pub stop_at_event: bool,
    /// Which critical points are detected and located.
    pub locate: Locate,
}

/// Which critical points [`follow`] detects and locates ([`Settings::locate`]). A kind not
/// located is passed without a point of its own (a fold by the arclength, a change of the
/// unstable count recorded at the step after it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Locate {
    /// Folds (dp/ds changes sign).
    pub folds: bool,
    /// Bifurcations (the unstable count of the tangent or of a side class changes).
    pub bifurcations: bool,
}

impl Locate {
    /// Every kind.
    pub const ALL: Locate = Locate { folds: true, bifurcations: true };

    /// Any kind at all.
    pub fn any(self) -> bool {
        self.folds || self.bifurcations
    }
}

/// The driver's complete state at an accepted point (enough to restart exactly).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct State {
    /// Unknowns.
    pub u: Vec<f64>,
    /// Parameter.
    pub p: f64,
    /// Unit tangent (weighted norm): du/ds and dp/ds.
    pub tu: Vec<f64>,
    /// dp/ds.
    pub tp: f64,
    /// Next step length.
    pub ds: f64,
    /// Path length from the start.
    pub s: f64,
    /// Weight of the unknowns in the path norm.
    pub w: f64,
    /// Regular steps taken so far.
    pub steps: usize,
}

/// What an emitted point is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// The start of the path.
    Start,
    /// A regular accepted step.
    Regular,
    /// A located limit point (dp/ds = 0).
    Fold,
    /// A located bifurcation point (an eigenvalue of K crosses zero with φ·R_p = 0).
    Bifurcation,
    /// A target parameter value, hit exactly.
    Target,
    /// The end of the parameter range, hit exactly.
    Bound,
}

/// An emitted point of the path.
#[derive(Clone, Debug)]
pub struct Point {
    /// Driver state at the point.
    pub state: State,
    /// Its kind.
    pub kind: Kind,
    /// Newton iterations of its last solve.
    pub iterations: usize,
    /// ‖R‖ at the point, N.
    pub residual_norm: f64,
    /// Scale of the relative test there: max(effective load, internal force norm), N.
    pub residual_scale: f64,
    /// The residual norm the point had to meet (tolerance × scale), N.
    pub residual_limit: f64,
    /// Failed attempts (halvings of ds) before this step.
    pub retries: usize,
    /// Converged to round-off (the last update at machine precision) rather than by the
    /// residual test.
    pub round_off: bool,
    /// The last Newton update relative to the state.
    pub update: f64,
    /// Inertia of the tangent at the point (None where it was singular to round-off).
    pub inertia: Option<Inertia>,
    /// For folds and bifurcations: the critical mode and its classification.
    pub critical: Option<Critical>,
    /// Unstable counts of the problem's side classes at the point ([`Problem::side_classes`];
    /// empty when it has none or they were not counted here).
    pub side: Vec<usize>,
}

/// Eigenvalues of K φ = ω M φ with their M-normalized modes.
pub type EigenPairs = Vec<(f64, Vec<f64>)>;

/// The critical mode at a located fold or bifurcation.
#[derive(Clone, Debug)]
pub struct Critical {
    /// Eigenvalues crossing zero between the neighbouring steps (change of the unstable count).
    pub multiplicity: usize,
    /// Eigenvalue of K φ = ω M φ nearest zero at the located point (inverse iteration).
    pub eigenvalue: f64,
    /// |φ·R_p| / (‖φ‖‖R_p‖): O(1) at a fold, 0 at a bifurcation.
    pub alignment: f64,
    /// The null vector φ (M-normalized), in the problem's unknowns.
    pub mode: Vec<f64>,
    /// At a multiple crossing, the rest of the critical eigenspace: eigenvalue and mode
    /// (M-orthonormal to `mode` and to each other), nearest zero first; empty at a simple point
    /// or where the eigenspace could not be computed (the notes say why).
    pub further_modes: EigenPairs,
    /// Negative eigenvalues just before and just after the point along the path.
    pub negative: (usize, usize),
    /// How the point was located.
    pub located_by: Location,
    /// Error estimate of the located parameter: the last Newton update of the augmented system,
    /// or the bracket width in p of bisection and regula falsi.
    pub parameter_error: f64,
    /// What limited the location or classification, for the record.
    pub notes: Vec<String>,
    /// Numeric factorizations spent locating and classifying the point.
    pub factorizations: usize,
    /// Residual evaluations (R alone) spent on it.
    pub residuals: usize,
    /// The side class whose operator is singular here ([`Problem::side_classes`]); None for the
    /// tangent itself. A side-class point is located and reported, not followed: its mode lives
    /// in that class's unknowns.
    pub class: Option<usize>,
}

/// The method that located a critical point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Location {
    /// Newton on the minimally augmented system ([`crate::path::critical`]): simple folds.
    MinimallyAugmented,
    /// Zero of the minimally augmented test function g along the path (regula falsi on the path
    /// length): simple bifurcations, where Newton on the full system is singular.
    TestFunction,
    /// Regula falsi on the path length for the zero of the mean of the m eigenvalues nearest
    /// zero, all m then within the location tolerance of it: a multiple crossing.
    ClusterSecant,
    /// Bisection of the unstable count along the path (multiple crossings, or when the
    /// augmented Newton failed).
    Bisection,
    /// Regula falsi on dp/ds along the path (a fold where the augmented Newton failed).
    RegulaFalsi,
    /// A fold where the path crosses another at a bifurcation located there before (a symmetric
    /// pitchfork's bifurcating branch turns at it): that point (`fold_at_crossing`).
    Crossing,
}

/// Why the path ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// Reached a parameter bound.
    Bound(f64),
    /// Maximum number of steps.
    MaxSteps,
    /// Maximum path length.
    MaxArclength,
    /// A fold or bifurcation was located and `stop_at_event` is set.
    Event(f64),
    /// The path came back to a state it had computed (a closed loop, or a branch retraced).
    Revisited(String),
}

/// Errors that end a path early.
#[derive(Debug, thiserror::Error)]
pub enum ContinuationError {
    /// The corrector failed even with the smallest step.
    #[error("continuation stopped at p = {p}: corrector failed with ds = {ds:e} < ds_min ({reason})")]
    StepTooSmall { p: f64, ds: f64, reason: String },
    /// The first point could not be solved.
    #[error("start point: {0}")]
    Start(String),
    /// Fatal problem error or the callback failed.
    #[error("{0}")]
    Fatal(String),
}

type Emit<'a, P> = dyn FnMut(&Point, &mut P) -> Result<(), String> + 'a;

fn lift(e: ProblemError) -> ContinuationError {
    ContinuationError::Fatal(e.to_string())
}

/// Weighted dot product of two path vectors (u parts weighted by w²).
fn wdot(w: f64, au: &[f64], ap: f64, bu: &[f64], bp: f64) -> f64 {
    w * w * au.iter().zip(bu).map(|(a, b)| a * b).sum::<f64>() + ap * bp
}

/// A unit path tangent with the inertia of K at its point.
struct Tangent {
    tu: Vec<f64>,
    tp: f64,
    w: f64,
    inertia: Inertia,
}

/// Weight of the unknowns in the path norm.
#[derive(Clone, Copy, Debug)]
enum Weight {
    /// A given weight.
    Fixed(f64),
    /// Equal parts of u and p in this tangent: w = 1/max(‖du/dp‖, floor).
    Auto { floor: f64 },
}

/// Unit tangent at (u, p): K z = −R_p, t = (z, 1)/‖(z, 1)‖, oriented along `prev` when given,
/// else along `direction` in p.
fn tangent<P: Problem>(
    pr: &mut P,
    u: &[f64],
    p: f64,
    w: Weight,
    prev: Option<(&[f64], f64)>,
    direction: f64,
) -> Result<Tangent, ProblemError> {
    let f = pr.factorize(u, p)?;
    let inertia = f.inertia;
    let mut z = pr.parameter_derivative(u, p)?;
    pr.solve(&f, &mut z);
    z.iter_mut().for_each(|x| *x = -*x);
    let zn = norm(&z);
    let w = match w {
        Weight::Fixed(w) => w,
        Weight::Auto { floor } => 1.0 / zn.max(floor).max(f64::MIN_POSITIVE),
    };
    let len = (w * w * zn * zn + 1.0).sqrt();
    let sign = match prev {
        Some((tu, tp)) => wdot(w, tu, tp, &z, 1.0).signum(),
        None => direction.signum(),
    };
    let sign = if sign == 0.0 { 1.0 } else { sign };
    Ok(Tangent { tu: z.iter().map(|x| sign * x / len).collect(), tp: sign / len, w, inertia })
}

/// Converged corrector result.
struct Corrected {
    u: Vec<f64>,
    p: f64,
    iterations: usize,
    residual_norm: f64,
    /// Scale and limit of the residual test there (N).
    scale: f64,
    limit: f64,
    round_off: bool,
    update: f64,
    /// The unstable count at the converged point, where [`Chord::Count`] took it there.
    inertia: Option<Result<Inertia, ProblemError>>,
}

/// Newton on R = 0, w²t_u·(u − u₀) + t_p(p − p₀) = σ, from the predictor at σ: Newton's step
/// first (a chord from `from` contracts far less than Newton at the predictor), then the chord
/// where [`correct_from`]'s contraction test allows it.
fn correct<P: Problem>(
    pr: &mut P,
    from: &State,
    sigma: f64,
    set: &Settings,
    load: f64,
) -> Result<Corrected, ProblemError> {
    let u: Vec<f64> = from.u.iter().zip(&from.tu).map(|(x, t)| x + sigma * t).collect();
    let p = from.p + sigma * from.tp;
    correct_from(pr, from, sigma, (u, p), set, load, Chord::None)
}

/// Which factorization a corrector may start on.
#[derive(Clone, Copy)]
enum Chord<'a> {
    /// Newton from the first iteration.
    None,
    /// That of this state, when the problem holds it.
    At(&'a [f64], f64),
    /// That of this state, kept while it contracts and converges within the iterations left,
    /// and the converged point not factorized in advance: near a singular point (Newton is
    /// only linear there, a nearby regular factorization contracts), or where the caller
    /// counts the point on a side factorization so that this one stays held.
    Keep(&'a [f64], f64),
    /// [`Chord::Keep`], and the unstable count taken at the first chord iterate by a side
    /// factorization before its residual, whose pass gives that residual: where the first
    /// chord step converges (a step's middle, close to its interpolation), the count costs
    /// no residual pass of its own ([`Corrected::inertia`]).
    Count(&'a [f64], f64),
}

/// A chord iteration (on a factorization of a nearby state) is kept while the residual falls by
/// at least this factor per iteration (and reaches the tolerance within [`CHORD_STEPS`]); otherwise
/// the tangent is factorized at the iterate.
const CHORD_CONTRACTION: f64 = 0.5;

/// A chord is taken where its contraction reaches the tolerance within this many iterations:
/// a residual with its solve costs about a tenth of a tangent assembly and factorization
/// (cubic roof 8×8: 0.65 ms against 5.5 + 1 ms), so three chord steps cost less than Newton's one.
const CHORD_STEPS: i32 = 3;

/// How the next corrector iterate is taken.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Next {
    /// Residual first, then the chord on the held factorization if it still contracts.
    Chord,
    /// Residual first: after a Newton step the chord on its factorization may finish the
    /// correction (when the contraction just measured reaches half the limit within
    /// [`CHORD_STEPS`]); otherwise Newton's step.
    AfterNewton,
    /// Factorize first (the tangent's pass gives the residual): Newton's step, or the
    /// converged point, which needs the factorization anyway (tangent, inertia, eigenvalues).
    Factorize,
}

/// [`correct`] from the start guess `(u, p)` (on or near the hyperplane). With `chord`, a state
/// whose factorization the problem may hold: the iteration starts on it (a chord, no new
/// factorization) and factorizes at its iterate only when the residual stops falling by
/// [`CHORD_CONTRACTION`] per iteration. After a Newton step whose contraction predicts that one
/// chord step on its factorization reaches the tolerance, that chord step is taken instead of a
/// second factorization (quadratic convergence makes the chord's contraction about the last
/// Newton step's). The border column is R_p at the start guess throughout (R_p varies slowly
/// within a correction; the converged point is checked on R itself).
fn correct_from<P: Problem>(
    pr: &mut P,
    from: &State,
    sigma: f64,
    (mut u, mut p): (Vec<f64>, f64),
    set: &Settings,
    load: f64,
    chord: Chord,
) -> Result<Corrected, ProblemError> {
    let w = from.w;
    let test = Convergence { tolerance: set.tolerance, load };
    // Length of the last Newton update, and the relative one before it (weighted path norm).
    let mut last_update = f64::INFINITY;
    let mut previous_update = f64::INFINITY;
    // K⁻¹R_p with the factorization in use, while it is kept.
    let mut b: Option<Vec<f64>> = None;
    let mut rp: Option<Vec<f64>> = None;
    // The factorization the solves use: the chord's, or the last Newton iterate's.
    let (mut held, keep) = match chord {
        Chord::None => (None, false),
        Chord::At(cu, cp) => (pr.factorization_at(cu, cp), false),
        Chord::Keep(cu, cp) | Chord::Count(cu, cp) => (pr.factorization_at(cu, cp), true),
    };
    let count = matches!(chord, Chord::Count(..));
    let mut counted = None;
    let mut next = if held.is_some() { Next::Chord } else { Next::Factorize };
    let mut last_rn = f64::INFINITY;
    // The iterate before the last chord step: a chord step that makes the residual grow is
    // undone and Newton's step taken from there instead (a factorization of a state too far
    // away can throw the iteration off the path, e.g. on a very thin shell).
    let mut before_chord: Option<(Vec<f64>, f64)> = None;
    let mut slow_newton = 0;
    for it in 0..=set.max_iterations {
        let mut factorized = (next == Next::Factorize).then(|| pr.factorize(&u, p));
        if next == Next::Chord && rp.is_none() && pr.rate_gives_residual() {
            // A stimulus parameter's rate comes with R in one pass: asked first, R is free.
            rp = Some(pr.parameter_derivative(&u, p)?);
        }
        if count && it == 1 {
            counted = Some(pr.inertia_elsewhere(&u, p));
            // A problem that counts in place (the trait's default) no longer holds the chord's
            // factorization: the iterate's own, just made, takes its place (Newton's step).
            if let Chord::Count(cu, cp) = chord {
                if held.is_some() && pr.factorization_at(cu, cp).is_none() {
                    next = Next::Factorize;
                    factorized = Some(pr.factorize(&u, p));
                }
            }
        }
        let r = pr.residual(&u, p)?;
        let internal = pr.internal_force_norm();
        let rn = norm(&r);
        let du: Vec<f64> = u.iter().zip(&from.u).map(|(a, b)| a - b).collect();
        let n = wdot(w, &from.tu, from.tp, &du, p - from.p) - sigma;
        if !rn.is_finite() {
            return Err(ProblemError::Recoverable(format!("residual not finite after {it} iterations")));
        }
        let by_residual = test.met(rn, internal);
        let relative_update = last_update / wdot(w, &u, p, &u, p).sqrt().max(sigma.abs());
        let at_round_off = !by_residual && test.at_round_off(relative_update, previous_update);
        previous_update = relative_update;
        if std::env::var_os("STIMSHELL_TRACE").is_some() {
            eprintln!(
                "      corrector {it} ({next:?}): |R| = {rn:.3e} (limit {:.3e}), N = {n:.3e} (σ = {sigma:.3e}), p = {p:e}, update {relative_update:.2e}",
                test.limit(internal)
            );
        }
        if (by_residual || at_round_off) && n.abs() <= set.tolerance * sigma.abs().max(1e-300) {
            let (scale, limit) = (test.scale(internal), test.limit(internal));
            return Ok(Corrected {
                u,
                p,
                iterations: it,
                residual_norm: rn,
                scale,
                limit,
                round_off: at_round_off,
                update: relative_update,
                inertia: if it == 1 { counted } else { None },
            });
        }
        if it == set.max_iterations || rn > 1e8 * test.scale(internal) {
            break;
        }
        let rho = rn / last_rn;
        let limit = test.limit(internal);
        // Kept near a singular point, Newton that only halves the residual twice running is
        // at the singular point itself: the caller's looser fallback takes over from here.
        slow_newton = if next == Next::AfterNewton && rho > 0.25 { slow_newton + 1 } else { 0 };
        if keep && slow_newton == 2 {
            return Err(ProblemError::Recoverable(format!("Newton stalls at ‖R‖ = {rn:.3e} (singular tangent)")));
        }
        let chord_now = match next {
            // Keep the chord only where its measured contraction ρ converges within
            // CHORD_STEPS more iterations.
            // Kept (near a singular point, where Newton converges only linearly, or to keep
            // the held factorization) it may use every iteration left.
            Next::Chord => {
                let more = if keep { (set.max_iterations - it) as i32 } else { CHORD_STEPS };
                it == 0 || (rho <= CHORD_CONTRACTION && rn * rho.powi(more) <= limit)
            }
            Next::AfterNewton => rho <= CHORD_CONTRACTION && rn * rho.powi(CHORD_STEPS) <= 0.5 * limit,
            Next::Factorize => false,
        };
        if next == Next::Chord && rho > 1.0 {
            if let Some((ub, pb)) = before_chord.take() {
                (u, p) = (ub, pb);
                next = Next::Factorize;
                continue;
            }
        }
        last_rn = rn;
        before_chord = chord_now.then(|| (u.clone(), p));
        if chord_now {
            // The next iterate is expected to converge where one more chord step suffices.
            let converges = it > 0 && rn * rho.min(CHORD_CONTRACTION) <= limit;
            next = if converges && !keep { Next::Factorize } else { Next::Chord };
        } else {
            // Newton's step, then its matrix as the chord if the contraction allows.
            held = Some(match factorized.take() {
                Some(f) => f?,
                None => pr.factorize(&u, p)?,
            });
            b = None;
            next = Next::AfterNewton;
        }
        let f = held.expect("a chord step follows a held factorization, a Newton step makes one");
        let mut a = r;
        pr.solve(&f, &mut a);
        if b.is_none() {
            // R_p at the first iterate serves every iteration (a chord in the border column):
            // R_p at `from` is off by the whole step where it turns with the state (a rolling
            // strip), and Newton then stalls.
            if rp.is_none() {
                rp = Some(pr.parameter_derivative(&u, p)?);
            }
            let mut k_rp = rp.clone().expect("set above");
            pr.solve(&f, &mut k_rp);
            b = Some(k_rp);
        }
        let b = b.as_deref().expect("set above");
        // a = K⁻¹R, b = K⁻¹R_p: Δu = −a − Δp b, and the constraint row fixes Δp.
        let ta = w * w * dot(&from.tu, &a);
        let tb = w * w * dot(&from.tu, b);
        let dp = (-n + ta) / (from.tp - tb);
        let step: Vec<f64> = a.iter().zip(b).map(|(ai, bi)| ai + dp * bi).collect();
        last_update = wdot(w, &step, dp, &step, dp).sqrt();
        u.iter_mut().zip(&step).for_each(|(x, d)| *x -= d);
        p += dp;
    }
    Err(ProblemError::Recoverable(format!("corrector did not converge in {} iterations", set.max_iterations)))
}

/// The load scale at p inside the step from `a` to `b`: linear in p between the ends' (which the
/// problem holds since their steps). A convergence test cannot tell it from p's own, which costs
/// a stimulus parameter a residual pass (at every step's middle and every iterate of a location).
fn load_inside<P: Problem>(pr: &mut P, (a, b): (&State, &State), p: f64) -> Result<f64, ProblemError> {
    let (la, lb) = (load_at(pr, a.p)?, load_at(pr, b.p)?);
    let t = if b.p == a.p { 0.0 } else { ((p - a.p) / (b.p - a.p)).clamp(0.0, 1.0) };
    Ok(la + t * (lb - la))
}

/// The effective load at parameter p, the load part of the [`Convergence`] test.
fn load_at<P: Problem>(pr: &mut P, p: f64) -> Result<f64, ProblemError> {
    Ok(pr.residual_scale(p)?.max(f64::MIN_POSITIVE))
}

/// Follows the path from a converged start (`u0` at `p0`, solved here) or from a saved state,
/// calling `emit` for every point as soon as it is accepted.
pub fn follow<P: Problem>(
    pr: &mut P,
    start: Start,
    set: &Settings,
    emit: &mut Emit<P>,
) -> Result<Stop, ContinuationError> {
    let mut visited = Visited::new(pr.dim(), 0);
    follow_with(pr, start, set, &mut visited, emit)
}

/// [`follow`] with the path's record of visited states (shared by the branches of one run, so
/// that a branch that comes back to a computed state — a closed loop, or a branch retracing
/// another — is stopped and reported).
pub fn follow_with<P: Problem>(
    pr: &mut P,
    start: Start,
    set: &Settings,
    visited: &mut Visited,
    emit: &mut Emit<P>,
) -> Result<Stop, ContinuationError> {
    let range = (set.bounds.1 - set.bounds.0).abs().max(f64::MIN_POSITIVE);
    let (mut state, mut negative) = match start {
        Start::Restart(s) => {
            let n = pr.factorize(&s.u, s.p).ok().map(|f| f.inertia.negative);
            (s, n)
        }
        // Leaving a bifurcation point: its own count is ambiguous (K singular there), so the
        // first segment is not searched for a change of the unstable count.
        Start::Branch(s) => (s, None),
        Start::Fresh { u0, p0 } => {
            // The start point with its side counts, like every later point.
            let classes = pr.side_classes().len();
            let mut counted = |pt: &Point, pr: &mut P| -> Result<(), String> {
                if classes == 0 {
                    return emit(pt, pr);
                }
                let side = side::counts(pr, &pt.state.u, pt.state.p, classes).map_err(|e| e.to_string())?;
                emit(&Point { side, ..pt.clone() }, pr)
            };
            start_point(pr, u0, p0, set, range, &mut counted)?
        }
    };
    let classes = pr.side_classes().len();
    let mut side_counts = side::counts(pr, &state.u, state.p, classes)?;
    loop {
        if state.steps >= set.max_steps {
            return Ok(Stop::MaxSteps);
        }
        if state.s >= set.max_arclength {
            return Ok(Stop::MaxArclength);
        }
        let (next, mut point, mut inside, stop) = checked_step(pr, &state, negative, set, range, visited)?;
        if classes > 0 {
            let after = side::counts(pr, &next.u, next.p, classes)?;
            let mut found = if set.locate.bifurcations {
                side::events(pr, (&state, &next), (&side_counts, &after), set, range)?
            } else {
                Vec::new()
            };
            // Not past a point where the path stops (a bound or an event inside the step).
            if let Some(end) = stop.as_ref().and(inside.last()) {
                found.retain(|pt| pt.state.s <= end.state.s);
            }
            inside.extend(found);
            inside.sort_by(|x, y| x.state.s.total_cmp(&y.state.s));
            // Each point inside the step has the counts after the crossings before it (a
            // crossing itself the count past it).
            let mut counts = side_counts.clone();
            for pt in inside.iter_mut() {
                if let Some(c) = pt.critical.as_ref().and_then(|c| c.class) {
                    counts[c] = if after[c] > counts[c] { counts[c] + 1 } else { counts[c].saturating_sub(1) };
                }
                pt.side.clone_from(&counts);
            }
            point.side.clone_from(&after);
            side_counts = after;
        }
        let count = point.inertia.map(|i| i.negative);
        if let Some(why) = visited.revisits(&state, &next, count) {
            return Ok(Stop::Revisited(why));
        }
        for pt in &inside {
            emit(pt, pr).map_err(ContinuationError::Fatal)?;
            if let Some(c) = pt.critical.as_ref().filter(|c| c.multiplicity == 1 && c.class.is_none()) {
                if pt.kind == Kind::Bifurcation {
                    visited.add_crossing(visited.branch(), &pt.state, c.parameter_error);
                }
            }
        }
        if let Some(stop) = stop {
            return Ok(stop);
        }
        emit(&point, pr).map_err(ContinuationError::Fatal)?;
        visited.add(&state, &next, count);
        negative = point.inertia.map(|i| i.negative);
        state = next;
    }
}

/// A step whose inside has been checked ([`between`]): a rejected step is cut in half and
/// tried again. Returns the new state, its point, the points located inside, and their stop.
fn checked_step<P: Problem>(
    pr: &mut P,
    state: &State,
    negative: Option<usize>,
    set: &Settings,
    range: f64,
    known: &Visited,
) -> Result<(State, Point, Vec<Point>, Option<Stop>), ContinuationError> {
    let mut trial = state.clone();
    let mut rejected = 0;
    loop {
        let (next, point) = step(pr, &trial, set)?;
        let (next, mut point) = cut_at_bound(pr, &trial, (next, point), set)?;
        let used = next.s - trial.s;
        let counts = (negative, point.inertia.map(|i| i.negative));
        let may_reject = used > 64.0 * set.ds_min;
        let reached = (point.kind == Kind::Bound).then_some(&point);
        let hidden = if may_reject && reached.is_none() { probe_middle(pr, &trial, &next, counts, set)? } else { None };
        let verdict = match hidden {
            Some(why) => Between::Reject(why),
            None => between(pr, (&trial, &next), counts, set, range, (may_reject, reached), known)?,
        };

        match verdict {
            Between::Accept(inside, stop) => {
                point.retries += rejected;
                return Ok((next, point, inside, stop));
            }
            Between::Reject(reason) => {
                if std::env::var_os("STIMSHELL_TRACE").is_some() {
                    eprintln!("    step rejected at p = {} with ds {used:e}: {reason}", state.p);
                }
                trial.ds = 0.5 * used;
                rejected += 1;
            }
        }
    }
}

/// A step from `a` that passes a bound ends on it (its point at the bound by [`hermite_hit`]),
/// so that nothing beyond the parameter range is probed or located: measured on the free annulus,
/// 65 factorizations spent on crossings past the end of its range. Unchanged where the bound is
/// not passed or cannot be hit from the step's interpolation ([`between`] then brackets it).
fn cut_at_bound<P: Problem>(
    pr: &mut P,
    a: &State,
    (next, point): (State, Point),
    set: &Settings,
) -> Result<(State, Point), ContinuationError> {
    let passed = [set.bounds.0, set.bounds.1].into_iter().find(|v| (a.p - v) * (next.p - v) < 0.0);
    let Some(v) = passed else { return Ok((next, point)) };
    match hermite_hit(pr, a, &next, v, set)? {
        Some(pt) => {
            let state = State { ds: next.ds, steps: next.steps, ..pt.state };
            Ok((state.clone(), Point { state, kind: Kind::Bound, retries: point.retries, ..pt }))
        }
        None => Ok((next, point)),
    }
}

/// The middle of the step from `a` to `b`, corrected from its cubic Hermite prediction (ends and
/// tangents) on the hyperplane through it: a reason to cut the step when the path departs from
/// that prediction by more than 2 % of the step (a smooth arc turning by 45° departs by about
/// 0.1 %), when the middle does not converge, or when its unstable count differs from both ends'
/// (two crossings that cancel, e.g. the two folds of an S hidden in a long step).
fn probe_middle<P: Problem>(
    pr: &mut P,
    a: &State,
    b: &State,
    (na, nb): (Option<usize>, Option<usize>),
    set: &Settings,
) -> Result<Option<String>, ContinuationError> {
    let h = b.s - a.s;
    let mid = |xa: f64, xb: f64, ta: f64, tb: f64| 0.5 * (xa + xb) + 0.125 * h * (ta - tb);
    let u: Vec<f64> = (0..a.u.len()).map(|i| mid(a.u[i], b.u[i], a.tu[i], b.tu[i])).collect();
    let p = mid(a.p, b.p, a.tp, b.tp);
    let du: Vec<f64> = u.iter().zip(&a.u).map(|(x, y)| x - y).collect();
    let sigma = wdot(a.w, &a.tu, a.tp, &du, p - a.p);
    // The chord on b's factorization (the path's own, which the next step and b's eigenvalues
    // reuse): the middle is close to its interpolation, so one chord step mostly converges it,
    // and its count's pass gives that iterate's residual. The middle is only measured against
    // its interpolation (to 2 % of the step) and counted: converged to 1e-5 (or the path's
    // tolerance, if looser), where the iterate is 1e-5 of the load from the path.
    let loose = Settings { tolerance: set.tolerance.max(1e-5), ..set.clone() };
    let chord = if set.locate.any() { Chord::Count(&b.u, b.p) } else { Chord::Keep(&b.u, b.p) };
    let corrected =
        load_inside(pr, (a, b), p).and_then(|load| correct_from(pr, a, sigma, (u.clone(), p), &loose, load, chord));
    let c = match corrected {
        Ok(c) => c,
        Err(ProblemError::Recoverable(why)) => {
            return Ok(Some(format!("the middle of the step does not converge ({why})")))
        }
        Err(e) => return Err(lift(e)),
    };
    let dev: Vec<f64> = c.u.iter().zip(&u).map(|(x, y)| x - y).collect();
    let departure = wdot(a.w, &dev, c.p - p, &dev, c.p - p).sqrt() / h;
    if departure > 0.02 {
        return Ok(Some(format!(
            "the path departs from the step's smooth interpolation by {:.1} % of the step at its middle",
            100.0 * departure
        )));
    }
    if !set.locate.any() {
        // Nothing is located: two crossings that cancel inside the step hide nothing asked for.
        return Ok(None);
    }
    let inertia = match c.inertia {
        Some(i) => i,
        None => pr.inertia_elsewhere(&c.u, c.p),
    };
    let nm = inertia.ok().map(|i| i.negative);
    if nm.is_some() && nm != na && nm != nb {
        return Ok(Some(format!(
            "the unstable count in the middle of the step ({nm:?}) differs from both ends ({na:?}, {nb:?})"
        )));
    }
    Ok(None)
}

/// How a path begins.
pub enum Start {
    /// Solve R(u, p₀) = 0 from u₀ by Newton, then follow.
    Fresh { u0: Vec<f64>, p0: f64 },
    /// Continue from a saved state (restart).
    Restart(State),
    /// Leave a bifurcation point along a new branch (state with the branch direction as tangent).
    Branch(State),
}

fn start_point<P: Problem>(
    pr: &mut P,
    u0: Vec<f64>,
    p0: f64,
    set: &Settings,
    range: f64,
    emit: &mut Emit<P>,
) -> Result<(State, Option<usize>), ContinuationError> {
    let ns = NewtonSettings { tolerance: set.tolerance, max_iterations: set.max_iterations };
    let sol = newton(pr, &u0, p0, ns, false).map_err(|e| match e {
        NewtonError::Fatal(m) => ContinuationError::Fatal(m),
        e => ContinuationError::Start(e.to_string()),
    })?;
    // Automatic scale: equal parts of u and p in the first tangent, unless du/dp is below a
    // thousandth of the model size over the parameter range (a trivial branch, u ≈ 0), where
    // the rate would only be round-off.
    let weight = set.scale.map_or(Weight::Auto { floor: 1e-3 * pr.length_scale() / range }, Weight::Fixed);
    let t =
        tangent(pr, &sol.u, p0, weight, None, set.direction).map_err(|e| ContinuationError::Start(e.to_string()))?;
    let state = State { u: sol.u, p: p0, tu: t.tu, tp: t.tp, ds: set.ds, s: 0.0, w: t.w, steps: 0 };
    let point = Point {
        state: state.clone(),
        kind: Kind::Start,
        iterations: sol.iterations,
        residual_norm: sol.residual_norm,
        residual_scale: sol.scale,
        residual_limit: sol.limit,
        retries: 0,
        round_off: sol.round_off,
        update: sol.update,
        inertia: Some(t.inertia),
        critical: None,
        side: Vec::new(),
    };
    emit(&point, pr).map_err(ContinuationError::Fatal)?;
    Ok((state, Some(t.inertia.negative)))
}

/// One accepted step from `state`, halving ds on failure.
fn step<P: Problem>(pr: &mut P, state: &State, set: &Settings) -> Result<(State, Point), ContinuationError> {
    let mut ds = state.ds;
    let mut retries = 0;
    loop {
        let p_pred = state.p + ds * state.tp;
        let u_pred: Vec<f64> = state.u.iter().zip(&state.tu).map(|(x, t)| x + ds * t).collect();
        let attempt = load_at(pr, p_pred).and_then(|scale| {
            let c = correct(pr, state, ds, set, scale)?;
            let t = tangent(pr, &c.u, c.p, Weight::Fixed(state.w), Some((&state.tu, state.tp)), set.direction)?;
            Ok((c, t))
        });
        let attempt = attempt.and_then(|(c, t)| {
            // Reject steps that jumped: a correction much longer than the step, or a tangent
            // that turned by more than ~45° (both signal a nearby branch or a fold passed badly).
            let du: Vec<f64> = c.u.iter().zip(&u_pred).map(|(a, b)| a - b).collect();
            let correction = wdot(state.w, &du, c.p - p_pred, &du, c.p - p_pred).sqrt();
            let turn = wdot(state.w, &state.tu, state.tp, &t.tu, t.tp);
            if correction > 0.5 * ds || turn < std::f64::consts::FRAC_1_SQRT_2 {
                return Err(ProblemError::Recoverable(format!(
                    "step rejected: correction {:.2}·ds, tangent turned to cos = {turn:.3}",
                    correction / ds
                )));
            }
            Ok((c, t))
        });
        match attempt {
            Ok((c, t)) => {
                let grow = (set.target_iterations as f64 / c.iterations.max(1) as f64).clamp(0.5, 2.0);
                let next_ds = (ds * grow).clamp(set.ds_min, set.ds_max);
                let next = State {
                    u: c.u,
                    p: c.p,
                    tu: t.tu,
                    tp: t.tp,
                    ds: next_ds,
                    s: state.s + ds,
                    w: state.w,
                    steps: state.steps + 1,
                };
                let point = Point {
                    state: next.clone(),
                    kind: Kind::Regular,
                    iterations: c.iterations,
                    residual_norm: c.residual_norm,
                    residual_scale: c.scale,
                    residual_limit: c.limit,
                    retries,
                    round_off: c.round_off,
                    update: c.update,
                    inertia: Some(t.inertia),
                    critical: None,
                    side: Vec::new(),
                };
                return Ok((next, point));
            }
            Err(ProblemError::Fatal(m)) => return Err(ContinuationError::Fatal(m)),
            Err(ProblemError::Recoverable(reason)) => {
                if std::env::var_os("STIMSHELL_TRACE").is_some() {
                    eprintln!("    retry at p = {}: ds {ds:e}: {reason}", state.p);
                }
                // A bound within this step: solve there directly (past it the problem may not
                // even be defined, e.g. ν > 0.5).
                if let Some(v) = [set.bounds.0, set.bounds.1].into_iter().find(|v| (state.p - v) * (p_pred - v) < 0.0) {
                    if let Ok(pt) = reach_bound(pr, state, v, set, retries) {
                        return Ok((pt.state.clone(), pt));
                    }
                }
                ds *= 0.5;
                retries += 1;
                if ds < set.ds_min {
                    return Err(ContinuationError::StepTooSmall { p: state.p, ds, reason });
                }
            }
        }
    }
}

/// The point at the bound p = v ahead of `state` by a natural-parameter Newton solve from the
/// tangent predictor, as the end of the path.
fn reach_bound<P: Problem>(
    pr: &mut P,
    state: &State,
    v: f64,
    set: &Settings,
    retries: usize,
) -> Result<Point, ProblemError> {
    let sigma = (v - state.p) / state.tp;
    let u0: Vec<f64> = state.u.iter().zip(&state.tu).map(|(x, t)| x + sigma * t).collect();
    let ns = NewtonSettings { tolerance: set.tolerance, max_iterations: set.max_iterations };
    let sol = newton(pr, &u0, v, ns, false).map_err(|e| ProblemError::Recoverable(e.to_string()))?;
    let t = tangent(pr, &sol.u, v, Weight::Fixed(state.w), Some((&state.tu, state.tp)), set.direction)?;
    let next = State {
        u: sol.u,
        p: v,
        tu: t.tu,
        tp: t.tp,
        ds: state.ds,
        s: state.s + sigma,
        w: state.w,
        steps: state.steps + 1,
    };
    Ok(Point {
        state: next,
        kind: Kind::Bound,
        iterations: sol.iterations,
        residual_norm: sol.residual_norm,
        residual_scale: sol.scale,
        residual_limit: sol.limit,
        retries,
        round_off: sol.round_off,
        update: sol.update,
        inertia: Some(t.inertia),
        critical: None,
        side: Vec::new(),
    })
}

/// What lies between two accepted states.
enum Between {
    /// The located folds, bifurcations, targets and bound in path order, and the stop they
    /// cause (a bound, or the first event with `stop_at_event`).
    Accept(Vec<Point>, Option<Stop>),
    /// The step hides what it passes: cut it and try again.
    Reject(String),
}

/// The folds, bifurcations, targets and bounds crossed between two accepted states, located,
/// or a rejection when the step cannot be trusted to show them: p not monotone along the step
/// although dp/ds has the same sign at both ends (two folds inside it), a fold and another
/// crossing of the unstable count in one step, a jump between branches, or a change of the
/// unstable count larger than the located points account for. `may_reject` is false once the
/// step is too short to be cut further; `reached` is `b`'s point when the step ended on a bound.
#[allow(clippy::too_many_arguments)]
fn between<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    counts: (Option<usize>, Option<usize>),
    set: &Settings,
    range: f64,
    (may_reject, reached): (bool, Option<&Point>),
    known: &Visited,
) -> Result<Between, ContinuationError> {
    let sigma_b = b.s - a.s;
    let fold = a.tp * b.tp < 0.0;
    if !fold && may_reject && b.tp.abs() < 0.1 * a.tp.abs() {
        // Ending a step on a fold hides it (dp/ds keeps its sign, the count may come back).
        return Ok(Between::Reject(format!(
            "dp/ds falls from {:.2e} to {:.2e} within the step: it ends at a fold",
            a.tp, b.tp
        )));
    }
    if !fold && may_reject {
        if let Some(t) = stationary_inside(a.p, b.p, a.tp * sigma_b, b.tp * sigma_b) {
            return Ok(Between::Reject(format!(
                "p is not monotone along the step (its cubic interpolation turns at {:.0} % of it) although dp/ds keeps its sign: two folds may lie inside",
                100.0 * t
            )));
        }
    }
    // (σ, kind, value, located point).
    let mut found: Vec<(f64, Kind, f64, Option<Point>)> = Vec::new();
    let mut explained = 0;
    if fold && !set.locate.folds {
        // Passed, not located: it accounts for its change of the count.
        explained += 1;
    }
    if fold && set.locate.folds {
        let before = work(pr);
        let located = match fold_at_crossing(pr, (a, b), counts, set, known)? {
            Some(pt) => Some(pt),
            None => fold_by_augmented(pr, a, b, counts, set, range)?,
        };
        let mut pt = match located {
            Some(pt) => pt,
            None => {
                let (pt, p_error) = locate(pr, a, sigma_b, set, range, |s| s.tp, 0.0, Kind::Fold)?;
                let rough = classify(pr, pt, counts, 1, (Location::RegulaFalsi, p_error), None)?;
                refine(pr, &rough, set, range, segment_bounds(a, sigma_b))?.unwrap_or(rough)
            }
        };
        cost(&mut pt, pr, before);
        found.push((pt.state.s - a.s, Kind::Fold, 0.0, Some(pt)));
        explained += 1;
    }
    if let (Some(na), Some(nb), true) = (counts.0, counts.1, set.locate.bifurcations) {
        let change = na.abs_diff(nb);
        // A fold changes the count by one, or by none where it touches a bifurcation point
        // (the turn of a branch that joins two pitchforks); more is a second crossing.
        // Many crossings in one step: cut it before locating any (each costs a bisection).
        if change > 4 && may_reject {
            return Ok(Between::Reject(format!("the unstable count changed by {change} ({na} → {nb}) in one step")));
        }
        if fold && change >= 2 && may_reject {
            return Ok(Between::Reject(format!(
                "a fold and another change of the unstable count ({na} → {nb}) in one step"
            )));
        }
        let before = work(pr);
        let simple = (change == 1 && !fold).then(|| bifurcation_by_secant(pr, a, b, (na, nb), set, range));
        match simple.transpose()? {
            Some(Secant::Located(mut pt)) => {
                cost(&mut pt, pr, before);
                explained += 1;
                found.push((pt.state.s - a.s, Kind::Bifurcation, 0.0, Some(*pt)));
            }
            Some(Secant::Neutral) => explained += 1,
            Some(Secant::Failed) | None => {}
        }
        if change > 1 && !fold {
            if let Some(mut pt) = multiple_by_secant(pr, a, b, (na, nb), set, range)? {
                cost(&mut pt, pr, before);
                explained += change;
                found.push((pt.state.s - a.s, Kind::Bifurcation, 0.0, Some(pt)));
            }
        }
        if change > explained {
            match bifurcations(pr, a, sigma_b, (na, nb), set, range)? {
                Err(jump) if may_reject => return Ok(Between::Reject(jump)),
                Err(_) => {}
                Ok(points) => {
                    for pt in points {
                        explained += pt.critical.as_ref().map_or(0, |c| c.multiplicity);
                        found.push((pt.state.s - a.s, Kind::Bifurcation, 0.0, Some(pt)));
                    }
                }
            }
        }
        if explained < change && may_reject {
            return Ok(Between::Reject(format!(
                "the unstable count changed by {change} ({na} → {nb}) but the located points account for {explained}"
            )));
        }
    }
    let crosses = |v: f64| (a.p - v) * (b.p - v) < 0.0 || (b.p == v && a.p != v);
    for &t in &set.targets {
        if crosses(t) {
            found.push((sigma_b * (t - a.p) / (b.p - a.p), Kind::Target, t, None));
        }
    }
    for v in [set.bounds.0, set.bounds.1] {
        match reached {
            // The step ended on the bound itself: it is the last point.
            Some(end) if end.state.p == v => found.push((sigma_b, Kind::Bound, v, Some(end.clone()))),
            _ if crosses(v) => found.push((sigma_b * (v - a.p) / (b.p - a.p), Kind::Bound, v, None)),
            _ => {}
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut points = Vec::new();
    for (_, kind, value, located) in found {
        let point = match located {
            Some(pt) => pt,
            None => match hermite_hit(pr, a, b, value, set)? {
                Some(pt) => Point { kind, ..pt },
                None => {
                    let (near, _) = locate(pr, a, sigma_b, set, range, |s| s.p - value, value, kind)?;
                    hit_exactly(pr, near, value, set)?
                }
            },
        };
        let stop = match kind {
            Kind::Bound => Some(Stop::Bound(value)),
            Kind::Fold | Kind::Bifurcation if set.stop_at_event => Some(Stop::Event(point.state.p)),
            _ => None,
        };
        points.push(point);
        if stop.is_some() {
            return Ok(Between::Accept(points, stop));
        }
    }
    Ok(Between::Accept(points, None))
}

/// The state at fraction t of the step from `a` to `b` by cubic Hermite interpolation in the path
/// length (ends and unit tangents): a predictor for points inside an accepted step, and its
/// path length from `a` along `a`'s tangent (the corrector's hyperplane).
fn hermite_point(a: &State, b: &State, t: f64) -> ((Vec<f64>, f64), f64) {
    let h = b.s - a.s;
    let u: Vec<f64> = (0..a.u.len()).map(|i| hermite::value(a.u[i], b.u[i], h * a.tu[i], h * b.tu[i], t)).collect();
    let p = hermite::value(a.p, b.p, h * a.tp, h * b.tp, t);
    let du: Vec<f64> = u.iter().zip(&a.u).map(|(x, y)| x - y).collect();
    let sigma = wdot(a.w, &a.tu, a.tp, &du, p - a.p);
    ((u, p), sigma)
}

/// The t ∈ (0, 1) where the cubic Hermite interpolant of p over the step has zero slope, given
/// end slopes of opposite sign (a fold inside the step).
fn hermite_root_of_slope(a: &State, b: &State) -> Option<f64> {
    let h = b.s - a.s;
    let (alpha, beta, gamma) = hermite::slope_coefficients(a.p, b.p, h * a.tp, h * b.tp);
    // The ends bracket an odd number of the quadratic's roots: bisection finds one.
    hermite::bisect(|t| (alpha * t + beta) * t + gamma)
}

/// The mode nearest zero at `b` by inverse iteration with its factorization (held after its
/// tangent, so no new one): the border of the test function for a crossing just before `b`.
fn mode_at<P: Problem>(pr: &mut P, b: &State, steps: usize) -> Result<Option<Vec<f64>>, ContinuationError> {
    match pr.factorize(&b.u, b.p) {
        Ok(f) => Ok(Some(inverse_iteration_steps(pr, &f, b.u.len(), 0.0, steps).0)),
        Err(ProblemError::Recoverable(_)) => Ok(None),
        Err(e) => Err(lift(e)),
    }
}

/// The mode of the eigenvalue that crosses zero inside the step from `a` to `b` (counts `na`,
/// `nb`; a simple crossing): at the end where that eigenvalue is negative it is the negative one
/// nearest zero (the eigenvalue nearest zero there may be another one about to cross, or a rigid
/// motion held by weak springs). That end's factorization stays held. None where the eigen-solves
/// fail.
fn crossing_mode<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    (na, nb): (usize, usize),
) -> Result<Option<Vec<f64>>, ContinuationError> {
    let end = if nb > na { b } else { a };
    let f = match pr.factorize(&end.u, end.p) {
        Ok(f) => f,
        Err(ProblemError::Recoverable(_)) => return Ok(None),
        Err(e) => return Err(lift(e)),
    };
    match crate::path::stability::negative_nearest_zero(pr, &f) {
        Ok((phi, _)) => Ok(Some(phi)),
        // The Lanczos solver failed (too few unknowns, say): the eigenvalue nearest zero, if
        // negative; the secant checks that its g changes sign across the step.
        Err(_) => match inverse_iteration(pr, &f, end.u.len(), 0.0) {
            (phi, omega) if omega < 0.0 => Ok(Some(phi)),
            _ => Ok(None),
        },
    }
}

/// The test function of a crossing along the mode φ at (u, p), with the factorization it used
/// and that factorization's shift: g = σ + φᵀMφ/(Mφ·(K − σM)⁻¹Mφ), the minimally augmented
/// system's −1/(cᵀK⁻¹b) with both borders Mφ, which changes sign with the eigenvalue near φ and
/// equals it where φ is its mode. Other modes enter by their M-overlap with φ, which vanishes for
/// eigenvectors; a Euclidean border (b = c = φ) overlaps every mode, and one far nearer zero than
/// the crossing eigenvalue (a rigid motion held by weak springs) then sets g at both ends: on the
/// free annulus (springs 10⁻⁹) g = −1.71e-12 and −1.65e-12 across the crossing of ω = −4.9e-5.
/// σ = 0 but where K is singular to round-off: there K − σM with σ = [`Problem::round_off_shift`],
/// so that an iterate that lands on the point still measures g and has an error of its own. None
/// where K is singular and the problem has no shifted factorization (g = 0 to round-off).
fn crossing_test<P: Problem>(
    pr: &mut P,
    u: &[f64],
    p: f64,
    phi: &[f64],
) -> Result<Option<(f64, f64, Factorization)>, ProblemError> {
    match crate::path::problem::factorize_or_shifted(pr, u, p) {
        Ok((sigma, f)) => Ok(Some((sigma + eigenvalue_along(pr, &f, phi), sigma, f))),
        Err(ProblemError::Recoverable(_)) => Ok(None),
        Err(e) => Err(e),
    }
}

/// The accuracy in p attainable for the zero of an eigenvalue (or of a test function equal to it
/// at its mode) that changes by `slope` per unit of p: the eigenvalue's round-off, ε × the
/// spectral scale, over the slope. A location's error is at least this: measured, the located
/// parameter of the same crossing moved by up to 9e-8 V (dielectric film) and 7e-14 (roof's
/// second bifurcation) between builds whose arithmetic differed only in rounding, where the
/// secant's own estimate said 2.5e-8 and 9.4e-15 and this bound says 3.3e-7 and 6.3e-12.
fn round_off_in_p<P: Problem>(pr: &P, slope: f64) -> f64 {
    f64::EPSILON * pr.spectral_scale() / slope.abs().max(f64::MIN_POSITIVE)
}

/// The Rayleigh estimate xᵀMx/(Mx·A⁻¹Mx) along the direction x with the factorization `f` of
/// A = K − σM: ω − σ for an eigenvector of K φ = ω M φ; one solve.
fn eigenvalue_along<P: Problem>(pr: &mut P, f: &Factorization, x: &[f64]) -> f64 {
    let mut mx = vec![0.0; x.len()];
    pr.apply_mass(x, &mut mx);
    let m_norm = dot(x, &mx);
    let mut y = mx.clone();
    pr.solve(f, &mut y);
    m_norm / dot(&mx, &y)
}

/// Whether an eigenvalue ω of K φ = ω M φ is at the round-off of the tangent: |ω| ≤ 10³ε·(the
/// problem's spectral scale), the shift [`classify`] takes for a tangent singular to round-off.
fn at_round_off<P: Problem>(pr: &P, omega: f64) -> bool {
    omega.abs() <= pr.round_off_shift().abs()
}

/// A fold inside the step from `a` to `b` (dp/ds changes sign) by Newton on the minimally
/// augmented system from the stationary point of the step's Hermite interpolation in p, with
/// the border from b's factorization: a few factorizations where regula falsi on dp/ds needs a
/// corrector and a tangent per iterate. None when that Newton fails or lands away from the step
/// (the caller then brackets the fold by regula falsi).
/// A fold inside the step from `a` to `b` at a bifurcation located on another branch: where
/// the unstable count is the same at both ends and the step's Hermite interpolation turns
/// within a fiftieth of the step of the bifurcation, the branch crosses
/// that path there and turns (a symmetric pitchfork's bifurcating branch is even in the mode's
/// amplitude). The point is that bifurcation: the augmented system is singular at it, and next
/// to the crossing a corrector lands on either path, so dp/ds cannot be bracketed.
fn fold_at_crossing<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    counts: (Option<usize>, Option<usize>),
    set: &Settings,
    known: &Visited,
) -> Result<Option<Point>, ContinuationError> {
    // A regular fold changes the unstable count by one; the bifurcating branch only touches the
    // crossing's singularity (its eigenvalue is even in the mode's amplitude), so the count
    // keeps its value across.
    if counts.0.is_none() || counts.0 != counts.1 {
        return Ok(None);
    }
    let Some(t) = hermite_root_of_slope(a, b) else { return Ok(None) };
    let ((u, p), sigma) = hermite_point(a, b, t);
    let h = b.s - a.s;
    let Some(x) = known.crossing_near(&State { u, p, ..a.clone() }, 0.02 * h) else { return Ok(None) };
    let (u, p) = (x.u.clone(), x.p);
    let r = pr.residual(&u, p).map_err(lift)?;
    let internal = pr.internal_force_norm();
    let test = Convergence { tolerance: set.tolerance, load: load_at(pr, p).map_err(lift)? };
    let c = Corrected {
        u,
        p,
        iterations: 0,
        residual_norm: norm(&r),
        scale: test.scale(internal),
        limit: test.limit(internal),
        round_off: false,
        update: 0.0,
        inertia: None,
    };
    // The tangent system is singular at the crossing: the interpolation's, turning (dp/ds = 0).
    let slope = |xa: f64, xb: f64, ta: f64, tb: f64| {
        let (alpha, beta, gamma) = hermite::slope_coefficients(xa, xb, h * ta, h * tb);
        ((alpha * t + beta) * t + gamma) / h
    };
    let tu: Vec<f64> = (0..a.u.len()).map(|i| slope(a.u[i], b.u[i], a.tu[i], b.tu[i])).collect();
    let len = wdot(a.w, &tu, 0.0, &tu, 0.0).sqrt();
    let tu = tu.iter().map(|x| x / len).collect();
    let pt = segment_point(a, sigma, c, (tu, 0.0), None, Kind::Fold);
    let mut pt = classify(pr, pt, counts, 1, (Location::Crossing, x.parameter_error), None)?;
    if let Some(c) = pt.critical.as_mut() {
        c.notes.push(format!(
            "the branch turns where it crosses the path of branch {} at the bifurcation located there: this point (p = {}), where a symmetric pitchfork's bifurcating branch turns",
            x.branch, x.p
        ));
    }
    Ok(Some(pt))
}

fn fold_by_augmented<P: Problem>(
    pr: &mut P,
    a: &State,
    b: &State,
    counts: (Option<usize>, Option<usize>),
    set: &Settings,
    range: f64,
) -> Result<Option<Point>, ContinuationError> {
    let Some(t) = hermite_root_of_slope(a, b) else { return Ok(None) };
    let Some(phi) = mode_at(pr, b, 6)? else { return Ok(None) };
    let ((u0, p0), _) = hermite_point(a, b, t);
    let h = b.s - a.s;
    let aset = crate::path::critical::AugmentedSettings {
        tolerance: set.tolerance,
        parameter_tolerance: 0.1 * set.fold_tolerance,
        parameter_scale: p0.abs().max(range * 1e-3),
        max_iterations: 10,
        bounds: segment_bounds(a, h),
    };
    let l = match crate::path::critical::locate(pr, &u0, p0, &phi, &aset) {
        Ok(l) => l,
        Err(ProblemError::Fatal(m)) => return Err(ContinuationError::Fatal(m)),
        Err(ProblemError::Recoverable(_)) => return Ok(None),
    };
    // A fold's p lies beyond both ends of the step, ahead of a along its direction of travel and
    // behind b along its own (a mirror fold elsewhere on the path is not this one).
    if (l.p - a.p) * a.tp < 0.0 || (l.p - b.p) * b.tp > 0.0 {
        return Ok(None);
    }
    // On this step: within a fifth of the step of its interpolation (another fold is farther).
    let du: Vec<f64> = l.u.iter().zip(&u0).map(|(x, y)| x - y).collect();
    if wdot(a.w, &du, l.p - p0, &du, l.p - p0).sqrt() > 0.2 * h {
        return Ok(None);
    }
    // The path tangent at a fold is the null vector (dp/ds = 0), along the direction of travel.
    let ((u1, _), _) = hermite_point(a, b, (t + 1e-3).min(1.0));
    let ahead = dot(&l.null_vector, &u1.iter().zip(&u0).map(|(x, y)| x - y).collect::<Vec<_>>());
    let len = a.w * norm(&l.null_vector);
    let sign = if ahead < 0.0 { -1.0 } else { 1.0 };
    let tu = l.null_vector.iter().map(|x| sign * x / len).collect();
    let (mode, alignment) = normalized_mode(pr, l.null_vector.clone(), &l.u, l.p)?;
    let mut notes = Vec::new();
    if l.singular {
        notes.push("the tangent became singular to machine precision during the augmented Newton: g = 0 to round-off there, and the null vector is the last iterate's".into());
    }
    let state = State { u: l.u, p: l.p, tu, tp: 0.0, ds: a.ds, s: a.s + t * h, w: a.w, steps: a.steps };
    Ok(Some(Point {
        state,
        kind: Kind::Fold,
        iterations: l.iterations,
        residual_norm: l.residual_norm,
        residual_scale: l.residual_scale,
        residual_limit: l.residual_limit,
        retries: 0,
        round_off: false,
        update: l.parameter_error / l.p.abs().max(f64::MIN_POSITIVE),
        // The critical eigenvalue is zero at the fold: it is recorded with the count of the more
        // stable side it closes (a stable stretch ends at its fold).
        inertia: match counts {
            (Some(na), Some(nb)) => {
                let negative = na.min(nb);
                Some(Inertia { negative, zero: 0, positive: a.u.len() - negative })
            }
            _ => None,
        },
        critical: Some(Critical {
            multiplicity: 1,
            eigenvalue: l.eigenvalue,
            alignment,
            mode,
            negative: (counts.0.unwrap_or(0), counts.1.unwrap_or(0)),
            located_by: Location::MinimallyAugmented,
            parameter_error: l.parameter_error,
            notes,
            factorizations: 0,
            residuals: 0,
            further_modes: Vec::new(),
            class: None,
        }),
        side: Vec::new(),
    }))
}

/// A simple bifurcation inside the step from `a` to `b` (the unstable count changes by one, no
/// fold) as the zero of the minimally augmented test function g along the path, by Illinois'
/// superlinear secant on g between the step's ends, each iterate corrected from the step's
/// Hermite interpolation (on the factorization of the previous iterate while it contracts) and
/// g from its factorization; the border is b's mode nearest zero. [`Secant::Neutral`] when
/// that eigenvalue is at round-off at both ends; [`Secant::Failed`] when g does not change
/// sign, an iterate fails, or an iterate lands away from the interpolation (a jump): the caller
/// then brackets the change by bisection.
fn bifurcation_by_secant<P: Problem>(
    pr: &mut P,
    a: &State,
    b: &State,
    (na, nb): (usize, usize),
    set: &Settings,
    range: f64,
) -> Result<Secant, ContinuationError> {
    let Some(phi) = crossing_mode(pr, (a, b), (na, nb))? else { return Ok(Secant::Failed) };
    let h = b.s - a.s;
    let tol = set.fold_tolerance * a.p.abs().max(range * 1e-3);
    // Next to the singular point the corrector leaves an error along the mode of about the
    // residual over the small eigenvalue, which moves the zero of g (a chord's last residual is
    // just below the tolerance, Newton's far below): each iterate is polished.
    let mut near_mode: Option<Vec<f64>> = None;
    let mut neutral = false;
    let mut floor = 0.0;
    let found = (|| -> Result<Option<(Point, f64, Option<String>)>, ProblemError> {
        // The end whose factorization the mode left held first.
        let (first, second) = if nb > na { (b, a) } else { (a, b) };
        let Some((g_first, ..)) = crossing_test(pr, &first.u, first.p, &phi)? else { return Ok(None) };
        let Some((g_second, ..)) = crossing_test(pr, &second.u, second.p, &phi)? else { return Ok(None) };
        let (g_a, g_b) = if nb > na { (g_second, g_first) } else { (g_first, g_second) };
        floor = round_off_in_p(pr, (g_b - g_a) / (b.p - a.p));
        if at_round_off(pr, g_b) && at_round_off(pr, g_a) {
            neutral = true;
            return Ok(None);
        }
        if !(g_a * g_b < 0.0) {
            return Ok(None);
        }
        let mut last: (Vec<f64>, f64) = (a.u.clone(), a.p);
        let near = &mut near_mode;
        // The path's departures from the step's Hermite interpolation at the iterates so far:
        // smooth in σ, so the next iterate's guess adds their linear fit at its σ, and its
        // corrector starts within a small fraction of the interpolation's error.
        let mut departures: Vec<Departure> = Vec::new();
        let mut eval = |pr: &mut P, sigma: f64| -> Result<(f64, Point), ProblemError> {
            let (interpolated, on_plane) = hermite_point(a, b, sigma / h);
            let mut guess = interpolated.clone();
            if let Some((du, dp)) = departure_at(&departures, sigma) {
                guess.0.iter_mut().zip(&du).for_each(|(x, d)| *x += d);
                guess.1 += dp;
            }
            let load = load_inside(pr, (a, b), guess.1)?;
            // A thousand times tighter than the path, on the previous iterate's factorization
            // while it contracts; where round-off forbids that, Newton to the path's tolerance,
            // whose last step lands far below it.
            let tight = Settings { tolerance: 1e-3 * set.tolerance, max_iterations: 8, ..set.clone() };
            let c = match correct_from(pr, a, on_plane, guess.clone(), &tight, load, Chord::Keep(&last.0, last.1)) {
                // Recorded against the path's tolerance, which it meets a thousand times over.
                Ok(c) => Corrected { limit: set.tolerance * c.scale, ..c },
                Err(ProblemError::Recoverable(_)) => {
                    let short = Settings { max_iterations: set.max_iterations.min(8), ..set.clone() };
                    correct_from(pr, a, on_plane, guess.clone(), &short, load, Chord::None)?
                }
                Err(e) => return Err(e),
            };
            let du: Vec<f64> = c.u.iter().zip(&interpolated.0).map(|(x, y)| x - y).collect();
            let dp = c.p - interpolated.1;
            if wdot(a.w, &du, dp, &du, dp).sqrt() > 0.2 * h {
                return Err(ProblemError::Recoverable("an iterate left the step's interpolation".into()));
            }
            departures.push(Departure { sigma, du, dp });
            let g = match crossing_test(pr, &c.u, c.p, &phi)? {
                Some((g, sigma, f)) => {
                    // Close to the point: its mode from this factorization (solves only).
                    if g.abs() < 1e-6 * g_a.abs() {
                        *near = Some(inverse_iteration(pr, &f, c.u.len(), sigma).0);
                    }
                    g
                }
                None => 0.0,
            };
            last = (c.u.clone(), c.p);
            Ok((g, segment_point(a, on_plane, c, (a.tu.clone(), a.tp), None, Kind::Bifurcation)))
        };
        illinois_until(pr, (0.0, g_a), (h, g_b), tol, Some((a.p, b.p)), &mut eval)
    })();
    let (mut pt, moved, stalled) = match found {
        Ok(Some(x)) => x,
        Ok(None) if neutral => return Ok(Secant::Neutral),
        Ok(None) | Err(ProblemError::Recoverable(_)) => return Ok(Secant::Failed),
        Err(e) => return Err(lift(e)),
    };
    let moved = moved.max(floor);
    set_tangent(pr, &mut pt, a, set);
    let counts = (Some(na), Some(nb));
    // Where g vanished exactly (the point singular to round-off) and no iterate came near it, the
    // recorded mode is the crossing one from the step's end (converged by the eigen-solve).
    let guess = near_mode.unwrap_or(phi);
    let mut pt = classify(pr, pt, counts, 1, (Location::TestFunction, moved), Some(&guess))?;
    if let (Some(c), Some(why)) = (pt.critical.as_mut(), stalled) {
        c.notes.push(format!(
            "the secant on g stopped at its most accurate iterate: the next one's corrector failed next to the branch point, where the arclength system is singular ({why}); the error is that iterate's secant estimate"
        ));
    }
    Ok(Secant::Located(Box::new(pt)))
}

/// A converged iterate's departure from the step's Hermite interpolation at its σ.
struct Departure {
    sigma: f64,
    du: Vec<f64>,
    dp: f64,
}

/// The departure at σ from the two recorded nearest it in σ (linear, extrapolated beyond them),
/// or from the one recorded; None before any.
fn departure_at(recorded: &[Departure], sigma: f64) -> Option<(Vec<f64>, f64)> {
    let mut by_distance: Vec<&Departure> = recorded.iter().collect();
    by_distance.sort_by(|x, y| (x.sigma - sigma).abs().total_cmp(&(y.sigma - sigma).abs()));
    match by_distance[..] {
        [] => None,
        [d] => Some((d.du.clone(), d.dp)),
        [d0, d1, ..] => {
            let t = if d1.sigma == d0.sigma { 0.0 } else { (sigma - d0.sigma) / (d1.sigma - d0.sigma) };
            let du = d0.du.iter().zip(&d1.du).map(|(x, y)| x + t * (y - x)).collect();
            Some((du, d0.dp + t * (d1.dp - d0.dp)))
        }
    }
}

/// A multiple crossing inside the step from `a` to `b` (the count changes by m = |na − nb| ≥ 2):
/// where m eigenvalues ([`cluster_ends`]) change sign together between the ends,
/// regula falsi on their mean along the path, each iterate a corrector solve and a
/// factorization; the point is multiple if each of the m eigenvalues vanishes within the
/// location tolerance of it (by the step's mean slope). None otherwise (crossings apart, or
/// other eigenvalues nearer zero): the caller bisects the count.
fn multiple_by_secant<P: Problem>(
    pr: &mut P,
    a: &State,
    b: &State,
    (na, nb): (usize, usize),
    set: &Settings,
    range: f64,
) -> Result<Option<Point>, ContinuationError> {
    let m = na.abs_diff(nb);
    let ends = cluster_ends(pr, (a, b), m, if nb > na { 1.0 } else { -1.0 });
    let (f_a, f_b) = match ends {
        Ok(Some(e)) => e,
        Ok(None) | Err(ProblemError::Recoverable(_)) => return Ok(None),
        Err(e) => return Err(lift(e)),
    };
    let sigma_b = b.s - a.s;
    let tol = set.fold_tolerance * a.p.abs().max(range * 1e-3);
    let mut eval = |pr: &mut P, sigma: f64| -> Result<(f64, Point), ProblemError> {
        let scale = load_inside(pr, (a, b), a.p + sigma * a.tp)?;
        let c = correct(pr, a, sigma, set, scale)?;
        let line = f_a + (f_b - f_a) * sigma / sigma_b;
        let mean = cluster(pr, &c.u, c.p, m, line)?.map_or(0.0, |c| c.mean);
        Ok((mean, segment_point(a, sigma, c, (a.tu.clone(), a.tp), None, Kind::Bifurcation)))
    };
    let located = (|| {
        let bracket = Some((a.p, b.p));
        let Some((pt, moved, _)) = illinois_until(pr, (0.0, f_a), (sigma_b, f_b), tol, bracket, &mut eval)? else {
            return Ok(None);
        };
        // Each eigenvalue's own zero by the mean slope dω/dp over the step (the point's
        // factorization is held: solves only).
        let spread = cluster(pr, &pt.state.u, pt.state.p, m, 0.0)?.map_or(f64::INFINITY, |c| c.largest);
        let slope = (f_b - f_a) / (b.p - a.p);
        Ok((spread / slope.abs() <= tol).then_some((pt, moved)))
    })();
    let (pt, moved) = match located {
        Ok(Some(x)) => x,
        Ok(None) | Err(ProblemError::Recoverable(_)) => return Ok(None),
        Err(e) => return Err(lift(e)),
    };
    // At a multiple point the crossing eigenvalues split by round-off, and the point's own
    // count may fall between the sides'; the state one tolerance before it has a's count.
    let (mut pt, moved) = match before_crossing(pr, a, pt.clone(), na, nb, tol, set) {
        Ok(Some(back)) => {
            let shift = (back.state.p - pt.state.p).abs();
            (back, moved.max(shift))
        }
        Ok(None) | Err(ProblemError::Recoverable(_)) => (pt, moved),
        Err(e) => return Err(lift(e)),
    };
    let moved = moved.max(round_off_in_p(pr, (f_b - f_a) / (b.p - a.p)));
    set_tangent(pr, &mut pt, a, set);
    Ok(Some(classify(pr, pt, (Some(na), Some(nb)), m, (Location::ClusterSecant, moved), None)?))
}

/// The mean of the m crossing eigenvalues at the ends of the step `(a, b)`: the m nearest zero
/// on the side of zero they leave at a (`leaving` = +1: positive ones, where the count grows)
/// and reach at b. None unless they form a cluster (within 1 % of their mean at both ends):
/// separate crossings go to bisection at once.
fn cluster_ends<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    m: usize,
    leaving: f64,
) -> Result<Option<(f64, f64)>, ProblemError> {
    let side = |pr: &mut P, s: &State, sign: f64| -> Result<Option<f64>, ProblemError> {
        let mut values = eigenvalues_near_zero(pr, &s.u, s.p, m + 2)?;
        values.retain(|w| w * sign > 0.0);
        values.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
        if values.len() < m {
            return Ok(None);
        }
        let mean = values[..m].iter().sum::<f64>() / m as f64;
        Ok(values[..m].iter().all(|w| (w - mean).abs() <= 0.01 * mean.abs()).then_some(mean))
    };
    let Some(at_b) = side(pr, b, -leaving)? else { return Ok(None) };
    let Some(at_a) = side(pr, a, leaving)? else { return Ok(None) };
    Ok(Some((at_a, at_b)))
}

/// Of the m + 2 eigenvalues nearest zero at (u, p), the m nearest `near` (the crossing ones at
/// an iterate of [`multiple_by_secant`], `near` on the secant line): their mean and largest size.
fn cluster<P: Problem>(pr: &mut P, u: &[f64], p: f64, m: usize, near: f64) -> Result<Option<Cluster>, ProblemError> {
    let mut values = eigenvalues_near_zero(pr, u, p, m + 2)?;
    values.sort_by(|x, y| (x - near).abs().total_cmp(&(y - near).abs()));
    values.truncate(m);
    Ok((values.len() == m).then(|| Cluster {
        mean: values.iter().sum::<f64>() / m as f64,
        largest: values.iter().fold(0.0f64, |x, w| x.max(w.abs())),
    }))
}

/// Where the count at `pt` lies strictly between `na` and `nb`: the corrected state a tolerance
/// `tol` in p before it along the path, if its count is `na`. None where `pt`'s count is a
/// side's (or that state's is not).
fn before_crossing<P: Problem>(
    pr: &mut P,
    a: &State,
    pt: Point,
    na: usize,
    nb: usize,
    tol: f64,
    set: &Settings,
) -> Result<Option<Point>, ProblemError> {
    let count = |pr: &mut P, u: &[f64], p: f64| pr.factorize(u, p).ok().map(|f| f.inertia.negative);
    let n = count(pr, &pt.state.u, pt.state.p);
    if n.is_none_or(|n| n == na || n == nb) {
        return Ok(None);
    }
    let sigma = pt.state.s - a.s;
    let back = (sigma - tol / a.tp.abs().max(f64::MIN_POSITIVE)).max(0.5 * sigma);
    let scale = load_at(pr, a.p + back * a.tp)?;
    let c = correct(pr, a, back, set, scale)?;
    let before = segment_point(a, back, c, (a.tu.clone(), a.tp), None, Kind::Bifurcation);
    Ok((count(pr, &before.state.u, before.state.p) == Some(na)).then_some(before))
}

/// The `k` eigenvalues of K φ = ω M φ nearest zero at (u, p) ([`eigenspace`]); where K is
/// singular to round-off, those of K − σM with σ = −10³ε·(spectral scale), as [`classify`].
fn eigenvalues_near_zero<P: Problem>(pr: &mut P, u: &[f64], p: f64, k: usize) -> Result<Vec<f64>, ProblemError> {
    let (sigma, f) = crate::path::problem::factorize_or_shifted(pr, u, p)?;
    Ok(eigenspace(pr, &f, u.len(), sigma, k).iter().map(|(w, _)| *w).collect())
}

/// The crossing eigenvalues at a point of [`multiple_by_secant`]: their mean and largest size.
struct Cluster {
    mean: f64,
    largest: f64,
}

/// What [`bifurcation_by_secant`] found.
enum Secant {
    /// The point.
    Located(Box<Point>),
    /// The eigenvalue that changed sign is at round-off at both ends of the step
    /// ([`at_round_off`]): a neutral direction (the rotation of a state that breaks a
    /// continuous symmetry of the scene), not a critical point; the change is not located.
    Neutral,
    /// No point: the caller brackets it by bisection.
    Failed,
}

/// The problem's work so far: (factorizations, residual evaluations).
fn work<P: Problem>(pr: &P) -> (usize, usize) {
    (pr.factorizations(), pr.residual_evaluations())
}

/// Records the work spent on a located point since `before` ([`work`]).
fn cost<P: Problem>(pt: &mut Point, pr: &P, before: (usize, usize)) {
    if let Some(c) = pt.critical.as_mut() {
        let (f, r) = work(pr);
        (c.factorizations, c.residuals) = (f - before.0, r - before.1);
    }
}

/// The t ∈ (0.02, 0.98) where the cubic Hermite interpolant of values a, b with end slopes
/// da, db (per unit t, of the same sign) is stationary, if it turns inside.
fn stationary_inside(a: f64, b: f64, da: f64, db: f64) -> Option<f64> {
    let (alpha, beta, gamma) = hermite::slope_coefficients(a, b, da, db);
    let disc = beta * beta - 4.0 * alpha * gamma;
    if alpha == 0.0 || disc <= 0.0 {
        return None;
    }
    hermite::quadratic_roots(alpha, beta, gamma, disc)
        .into_iter()
        .filter(|t| *t > 0.02 && *t < 0.98)
        .min_by(f64::total_cmp)
}

/// Every change of the unstable count along a segment, located and classified one after the
/// other (a long step can pass several eigenvalues crossing zero). Each is bracketed by
/// bisection to √(fold tolerance), then located on the path by the augmented test function when
/// simple; else bisection goes on to the fold tolerance.
#[allow(clippy::too_many_arguments)]
fn bifurcations<P: Problem>(
    pr: &mut P,
    a: &State,
    sigma_b: f64,
    (na, nb): (usize, usize),
    set: &Settings,
    range: f64,
) -> Result<Result<Vec<Point>, String>, ContinuationError> {
    let (mut n_cur, mut lo, mut out) = (na, 0.0, Vec::new());
    let tol = |t: f64| t * a.p.abs().max(range * 1e-3);
    for _ in 0..16 {
        let before = work(pr);
        let Some(mut br) = bisect_inertia(pr, a, lo, sigma_b, n_cur, set, tol(set.fold_tolerance.sqrt()))? else {
            break;
        };
        if let Some(why) = br.jump {
            return Ok(Err(why));
        }
        let mut multiplicity = n_cur.abs_diff(br.after);
        // A multiple change at the coarse bracket: resolve it to the fold tolerance first, so that
        // simple crossings closer than the bracket are told apart from a multiple one.
        let mut fine_located = false;
        if multiplicity > 1 {
            if let Some(fine) = bisect_inertia(pr, a, br.lo, br.hi, n_cur, set, tol(set.fold_tolerance))? {
                if fine.jump.is_none() {
                    br = fine;
                    multiplicity = n_cur.abs_diff(br.after);
                    fine_located = multiplicity > 1;
                }
            }
        }
        let counts = (Some(n_cur), Some(br.after));
        let rough = classify(pr, br.point.clone(), counts, multiplicity, (Location::Bisection, br.p_error), None)?;
        let phi =
            rough.critical.as_ref().filter(|c| multiplicity == 1 && c.alignment.is_finite()).map(|c| c.mode.clone());
        let on_path = match phi {
            Some(phi) => bifurcation_on_path(pr, a, &br, &phi, set, tol(set.fold_tolerance))?,
            None => None,
        };
        let point = match on_path {
            Some((pt, moved)) => {
                classify(pr, pt, counts, multiplicity, (Location::TestFunction, moved), rough_mode(&rough))?
            }
            None if fine_located => rough,
            None => match bisect_inertia(pr, a, br.lo, br.hi, n_cur, set, tol(set.fold_tolerance))? {
                Some(fine) if fine.jump.is_none() => classify(
                    pr,
                    fine.point,
                    counts,
                    multiplicity,
                    (Location::Bisection, fine.p_error),
                    rough_mode(&rough),
                )?,
                _ => rough,
            },
        };
        let mut point = point;
        cost(&mut point, pr, before);
        out.push(point);
        n_cur = br.after;
        lo = br.hi;
        if n_cur == nb {
            break;
        }
    }
    Ok(Ok(out))
}

/// Regula falsi (Illinois) on the path length σ ∈ (0, σ_b) from `a` for f(state) = 0, each
/// evaluation a corrector solve plus a tangent; stops when p moves by less than the fold
/// tolerance between iterates (p is stationary at a fold, so this is fast). Returns the point and
/// that last change of p.
#[allow(clippy::too_many_arguments)]
fn locate<P: Problem>(
    pr: &mut P,
    a: &State,
    sigma_b: f64,
    set: &Settings,
    range: f64,
    f: impl Fn(&State) -> f64,
    value: f64,
    kind: Kind,
) -> Result<(Point, f64), ContinuationError> {
    let mut eval = |pr: &mut P, sigma: f64| -> Result<(f64, Point), ProblemError> {
        let scale = load_at(pr, a.p + sigma * a.tp)?;
        let c = correct(pr, a, sigma, set, scale)?;
        // A tangent solve that fails as singular means K is singular to round-off here: this is
        // the fold itself (dp/ds = 0); take the secant direction from `a` as its tangent.
        let (tu, tp, inertia) = match tangent(pr, &c.u, c.p, Weight::Fixed(a.w), Some((&a.tu, a.tp)), set.direction) {
            Ok(t) => (t.tu, t.tp, Some(t.inertia)),
            Err(ProblemError::Recoverable(_)) if kind == Kind::Fold => {
                let du: Vec<f64> = c.u.iter().zip(&a.u).map(|(x, y)| x - y).collect();
                let len = wdot(a.w, &du, c.p - a.p, &du, c.p - a.p).sqrt();
                (du.iter().map(|x| x / len).collect(), 0.0, None)
            }
            Err(e) => return Err(e),
        };
        let pt = segment_point(a, sigma, c, (tu, tp), inertia, kind);
        if std::env::var_os("STIMSHELL_TRACE").is_some() {
            eprintln!(
                "    regula falsi ({kind:?}): sigma = {sigma:.15e}, p = {:.15e}, f = {:.6e}",
                pt.state.p,
                f(&pt.state)
            );
        }
        Ok((f(&pt.state), pt))
    };
    let hi = eval(pr, sigma_b).map_err(lift)?.0;
    let tol = set.fold_tolerance * value.abs().max(a.p.abs()).max(range * 1e-3);
    illinois(pr, (0.0, f(a)), (sigma_b, hi), tol, &mut eval).map_err(lift)?.ok_or_else(|| {
        ContinuationError::Fatal(format!(
            "could not locate the {kind:?} point between p = {} and p = {}",
            a.p,
            a.p + sigma_b * a.tp
        ))
    })
}

/// Illinois regula falsi on σ for a sign change of f(σ) between (lo, f_lo) and (hi, f_hi), where
/// `eval` corrects the point at σ and returns (f, point). Stops when p moves by ≤ `tol` between
/// iterates; returns the point and that last change of p (None after 60 iterations).
fn illinois<P: Problem>(
    pr: &mut P,
    lo: (f64, f64),
    hi: (f64, f64),
    tol: f64,
    eval: &mut impl FnMut(&mut P, f64) -> Result<(f64, Point), ProblemError>,
) -> Result<Option<(Point, f64)>, ProblemError> {
    Ok(illinois_until(pr, lo, hi, tol, None, eval)?.map(|(pt, moved, _)| (pt, moved)))
}

/// [`illinois`]; with `bracket` = the parameter values at the two ends, the error of an iterate
/// is the secant's next move in p across the bracket, |Δp|·|f|/|f − f_other| (the last move of
/// a secant that stalls on one side says nothing), or the bracket's width if smaller; it stops
/// when that error is within `tol` and returns it.
fn illinois_until<P: Problem>(
    pr: &mut P,
    (mut lo, mut flo): (f64, f64),
    (mut hi, mut fhi): (f64, f64),
    tol: f64,
    mut bracket: Option<(f64, f64)>,
    eval: &mut impl FnMut(&mut P, f64) -> Result<(f64, Point), ProblemError>,
) -> Result<Option<(Point, f64, Option<String>)>, ProblemError> {
    let width = (hi - lo).abs();
    let mut last_p = f64::NAN;
    let mut side = 0;
    // The most accurate iterate so far and its error (bracket mode): kept when a later
    // iterate's corrector fails within a hundred tolerances of the point.
    let mut best: Option<(Point, f64)> = None;
    for _ in 0..60 {
        let sigma = (lo * fhi - hi * flo) / (fhi - flo);
        let (fm, pt) = match eval(pr, sigma) {
            Ok(x) => x,
            Err(ProblemError::Recoverable(why)) => match best {
                Some((pt, error)) if error <= 100.0 * tol => return Ok(Some((pt, error, Some(why)))),
                _ => return Err(ProblemError::Recoverable(why)),
            },
            Err(e) => return Err(e),
        };
        let moved = (pt.state.p - last_p).abs();
        let error = match bracket.as_mut() {
            Some(ends) => {
                // The other end: the one whose f has the opposite sign.
                let (p_other, f_other) = if fm * flo > 0.0 { (ends.1, fhi) } else { (ends.0, flo) };
                let next = (pt.state.p - p_other).abs() * (fm / (fm - f_other)).abs();
                if fm * flo > 0.0 {
                    ends.0 = pt.state.p;
                } else {
                    ends.1 = pt.state.p;
                }
                next.min((ends.1 - ends.0).abs())
            }
            None => moved,
        };
        if error <= tol || fm == 0.0 || (hi - lo).abs() < 1e-14 * width {
            return Ok(Some((pt, if error.is_finite() && fm != 0.0 { error } else { 0.0 }, None)));
        }
        if bracket.is_some() && best.as_ref().is_none_or(|b| error < b.1) {
            best = Some((pt.clone(), error));
        }
        last_p = pt.state.p;
        if fm * flo > 0.0 {
            lo = sigma;
            flo = fm;
            if side == -1 {
                fhi *= 0.5;
            }
            side = -1;
        } else {
            hi = sigma;
            fhi = fm;
            if side == 1 {
                flo *= 0.5;
            }
            side = 1;
        }
    }
    Ok(None)
}

/// A simple bifurcation inside the bracket (σ_lo, σ_hi) from `a`, located on the path as the zero
/// of the minimally augmented test function g(σ) (border φ, the rough point's mode) by regula
/// falsi to the fold tolerance in p. Newton on the full augmented system is singular at a
/// symmetric pitchfork (the energy is even in the mode's amplitude, so g_u·φ = 0); on the path
/// the zero of g is simple. None when g does not change sign or the iteration fails.
fn bifurcation_on_path<P: Problem>(
    pr: &mut P,
    a: &State,
    br: &Bracket,
    phi: &[f64],
    set: &Settings,
    tol: f64,
) -> Result<Option<(Point, f64)>, ContinuationError> {
    let mut eval = |pr: &mut P, sigma: f64| -> Result<(f64, Point), ProblemError> {
        let scale = load_at(pr, a.p + sigma * a.tp)?;
        let c = correct(pr, a, sigma, set, scale)?;
        let g = crossing_test(pr, &c.u, c.p, phi)?.map_or(0.0, |(g, ..)| g);
        Ok((g, segment_point(a, sigma, c, (a.tu.clone(), a.tp), None, Kind::Bifurcation)))
    };
    // A corrector that fails near the singular point ends this method: bisection takes over.
    let mut floor = 0.0;
    let found = (|| -> Result<Option<(Point, f64)>, ProblemError> {
        let (g_lo, lo) = eval(pr, br.lo)?;
        let (g_hi, hi) = eval(pr, br.hi)?;
        if !(g_lo * g_hi <= 0.0) {
            return Ok(None);
        }
        floor = round_off_in_p(pr, (g_hi - g_lo) / (hi.state.p - lo.state.p));
        illinois(pr, (br.lo, g_lo), (br.hi, g_hi), tol, &mut eval)
    })();
    let (mut pt, moved) = match found {
        Ok(Some(x)) => x,
        Ok(None) | Err(ProblemError::Recoverable(_)) => return Ok(None),
        Err(e) => return Err(lift(e)),
    };
    set_tangent(pr, &mut pt, a, set);
    Ok(Some((pt, moved.max(floor))))
}

/// The path tangent and inertia at a located point inside a segment from `a` (oriented along
/// `a`'s); where K is singular there the point keeps the segment's direction and no inertia.
fn set_tangent<P: Problem>(pr: &mut P, pt: &mut Point, a: &State, set: &Settings) {
    if let Ok(t) = tangent(pr, &pt.state.u, pt.state.p, Weight::Fixed(a.w), Some((&a.tu, a.tp)), set.direction) {
        pt.state.tu = t.tu;
        pt.state.tp = t.tp;
        pt.inertia = Some(t.inertia);
    }
}

/// A point corrected at path length σ from `a` (inside a segment: located events, bisection).
fn segment_point(
    a: &State,
    sigma: f64,
    c: Corrected,
    (tu, tp): (Vec<f64>, f64),
    inertia: Option<Inertia>,
    kind: Kind,
) -> Point {
    let state = State { u: c.u, p: c.p, tu, tp, ds: a.ds, s: a.s + sigma, w: a.w, steps: a.steps };
    Point {
        state,
        kind,
        iterations: c.iterations,
        residual_norm: c.residual_norm,
        residual_scale: c.scale,
        residual_limit: c.limit,
        retries: 0,
        round_off: c.round_off,
        update: c.update,
        inertia,
        critical: None,
        side: Vec::new(),
    }
}

/// The point at p = `value` inside the step from `a` to `b` by a natural-parameter Newton solve
/// from the step's Hermite interpolation there (p is monotone along an accepted step without a
/// fold). None when Newton fails (the caller then brackets the value on the path).
fn hermite_hit<P: Problem>(
    pr: &mut P,
    a: &State,
    b: &State,
    value: f64,
    set: &Settings,
) -> Result<Option<Point>, ContinuationError> {
    let h = b.s - a.s;
    let Some(t) = hermite::bisect(|t| hermite::value(a.p, b.p, h * a.tp, h * b.tp, t) - value) else {
        return Ok(None);
    };
    // Corrected onto the path first (on b's factorization while it contracts), so that the
    // natural-parameter Newton starts next to the point like a located one.
    let (guess, sigma) = hermite_point(a, b, t);
    let corrected = load_inside(pr, (a, b), guess.1)
        .and_then(|load| correct_from(pr, a, sigma, guess, set, load, Chord::At(&b.u, b.p)));
    let u = match corrected {
        Ok(c) => c.u,
        Err(ProblemError::Fatal(m)) => return Err(ContinuationError::Fatal(m)),
        Err(ProblemError::Recoverable(_)) => return Ok(None),
    };
    let near = State { u, p: value, s: a.s + t * h, ..a.clone() };
    let point = Point {
        state: near,
        kind: Kind::Target,
        iterations: 0,
        residual_norm: f64::NAN,
        residual_scale: f64::NAN,
        residual_limit: f64::NAN,
        retries: 0,
        round_off: false,
        update: f64::NAN,
        inertia: None,
        critical: None,
        side: Vec::new(),
    };
    match hit_exactly(pr, point, value, set) {
        Ok(pt) => Ok(Some(pt)),
        Err(ContinuationError::Fatal(m)) if !m.starts_with("hitting") => Err(ContinuationError::Fatal(m)),
        Err(_) => Ok(None),
    }
}

/// A natural-parameter Newton solve at exactly p = value from a nearby located point.
fn hit_exactly<P: Problem>(pr: &mut P, near: Point, value: f64, set: &Settings) -> Result<Point, ContinuationError> {
    // A point users read off (a target, a bound) is converged a thousand times tighter than the
    // path where round-off allows (its start from an interpolation may already meet the path's
    // tolerance, which on a very thin shell leaves visible state error); recorded against the
    // path's tolerance.
    let tight = NewtonSettings { tolerance: 1e-3 * set.tolerance, max_iterations: set.max_iterations };
    let ns = NewtonSettings { tolerance: set.tolerance, ..tight };
    let sol = match newton(pr, &near.state.u, value, tight, false) {
        Ok(sol) => {
            // Accepted at round-off of the tight test but within the path's: converged by residual.
            let limit = set.tolerance * sol.scale;
            solver::Converged { limit, round_off: sol.round_off && sol.residual_norm > limit, ..sol }
        }
        Err(NewtonError::NotConverged { .. }) => newton(pr, &near.state.u, value, ns, false)
            .map_err(|e| ContinuationError::Fatal(format!("hitting p = {value}: {e}")))?,
        Err(e) => return Err(ContinuationError::Fatal(format!("hitting p = {value}: {e}"))),
    };
    let t =
        tangent(pr, &sol.u, value, Weight::Fixed(near.state.w), Some((&near.state.tu, near.state.tp)), set.direction)
            .map_err(lift)?;
    let state = State { u: sol.u, p: value, tu: t.tu, tp: t.tp, ..near.state };
    Ok(Point {
        state,
        iterations: sol.iterations,
        residual_norm: sol.residual_norm,
        residual_scale: sol.scale,
        residual_limit: sol.limit,
        round_off: sol.round_off,
        update: sol.update,
        inertia: Some(t.inertia),
        ..near
    })
}

/// A change of the unstable count bracketed by bisection on the path length.
struct Bracket {
    /// The last bisection point (the change lies within `p_error` of its p).
    point: Point,
    /// Unstable count just after the change.
    after: usize,
    /// Path lengths from `a` on either side of the change.
    lo: f64,
    hi: f64,
    /// Change of p between the last two bisection points.
    p_error: f64,
    /// Why the change is no crossing on the path (a jump between branches), if it is not.
    jump: Option<String>,
}

/// An end of a bracket: the state `(u, p)`.
type End = (Vec<f64>, f64);

/// Bisection on the path length in (σ_lo, σ_hi) from `a` for the first point where the unstable
/// count leaves `na` (an eigenvalue crosses zero while p moves on), until p moves by less than
/// `tol`. None when the count at σ_hi is `na` (nothing to find).
#[allow(clippy::too_many_arguments)]
fn bisect_inertia<P: Problem>(
    pr: &mut P,
    a: &State,
    sigma_lo: f64,
    sigma_hi: f64,
    na: usize,
    set: &Settings,
    tol: f64,
) -> Result<Option<Bracket>, ContinuationError> {
    let eval = |pr: &mut P, sigma: f64| -> Result<Option<(Point, Option<usize>)>, ContinuationError> {
        let scale = load_at(pr, a.p + sigma * a.tp).map_err(lift)?;
        // Right at a pitchfork the corrector's matrix is singular too and Newton stalls at
        // round-off: the caller then stops refining.
        let c = match correct(pr, a, sigma, set, scale) {
            Ok(c) => c,
            Err(ProblemError::Recoverable(_)) => return Ok(None),
            Err(e) => return Err(lift(e)),
        };
        let negative = pr.factorize(&c.u, c.p).ok().map(|f| f.inertia.negative);
        let pt = segment_point(a, sigma, c, (a.tu.clone(), a.tp), None, Kind::Bifurcation);
        Ok(Some((pt, negative)))
    };
    let Some((hi_pt, n_hi)) = eval(pr, sigma_hi)? else { return Ok(None) };
    let Some(mut after) = n_hi.filter(|n| *n != na) else { return Ok(None) };
    let (mut lo, mut hi) = (sigma_lo, sigma_hi);
    // The corrected states at the bracket's ends: on a continuous path they close in on each
    // other with the bracket; when they do not, the corrector converges to two different
    // branches on either side (the step jumped between them), and the change of the count is no
    // crossing on this path.
    let mut ends: (Option<End>, End) = ((sigma_lo == 0.0).then(|| (a.u.clone(), a.p)), (hi_pt.state.u, hi_pt.state.p));
    let mut best: Option<Point> = None;
    let mut p_error = f64::INFINITY;
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        let Some((pt, negative)) = eval(pr, mid)? else { break };
        if negative == Some(na) {
            lo = mid;
            ends.0 = Some((pt.state.u.clone(), pt.state.p));
        } else {
            hi = mid;
            after = negative.unwrap_or(after);
            ends.1 = (pt.state.u.clone(), pt.state.p);
        }
        if let Some(b) = &best {
            p_error = (b.state.p - pt.state.p).abs();
        }
        best = Some(pt);
        if p_error <= tol {
            break;
        }
    }
    let lo_end = match ends.0 {
        Some(e) => Some(e),
        None => eval(pr, lo)?.map(|(pt, _)| (pt.state.u, pt.state.p)),
    };
    let jump = lo_end.and_then(|(ul, pl)| {
        let du: Vec<f64> = ul.iter().zip(&ends.1 .0).map(|(x, y)| x - y).collect();
        let d = wdot(a.w, &du, pl - ends.1 .1, &du, pl - ends.1 .1).sqrt();
        (d > 4.0 * (hi - lo) + 1e-9 * sigma_hi).then(|| {
            format!(
                "the corrected states on either side of the change of the unstable count stay {:.2e} apart as the bracket shrinks to {:.2e}: the step jumped between branches",
                d,
                hi - lo
            )
        })
    });
    let Some(mut point) = best else { return Ok(None) };
    set_tangent(pr, &mut point, a, set);
    Ok(Some(Bracket { point, after, lo, hi, p_error, jump }))
}

/// Newton on the minimally augmented system from a roughly located and classified simple
/// critical point. None when the point is not simple or Newton fails: the caller keeps (or
/// improves) the rough location.
fn refine<P: Problem>(
    pr: &mut P,
    pt: &Point,
    set: &Settings,
    range: f64,
    bounds: (f64, f64),
) -> Result<Option<Point>, ContinuationError> {
    let Some(c) = pt.critical.as_ref().filter(|c| c.multiplicity == 1 && c.alignment.is_finite()) else {
        return Ok(None);
    };
    let aset = crate::path::critical::AugmentedSettings {
        tolerance: set.tolerance,
        parameter_tolerance: 0.1 * set.fold_tolerance,
        parameter_scale: pt.state.p.abs().max(range * 1e-3),
        max_iterations: 10,
        bounds,
    };
    let l = match crate::path::critical::locate(pr, &pt.state.u, pt.state.p, &c.mode, &aset) {
        Ok(l) => l,
        Err(ProblemError::Fatal(m)) => return Err(ContinuationError::Fatal(m)),
        Err(ProblemError::Recoverable(why)) => {
            if std::env::var_os("STIMSHELL_TRACE").is_some() {
                eprintln!("    augmented location failed at p = {}: {why}", pt.state.p);
            }
            return Ok(None);
        }
    };
    // The mode signed like the rough one.
    let sign = dot(&l.null_vector, &c.mode).signum();
    let (mode, alignment) = normalized_mode(pr, l.null_vector.iter().map(|x| sign * x).collect(), &l.u, l.p)?;
    let mut notes = c.notes.clone();
    if l.singular {
        notes.push("the tangent became singular to machine precision during the augmented Newton: g = 0 to round-off there, and the null vector is the last iterate's".into());
    }
    let critical = Critical {
        eigenvalue: l.eigenvalue,
        alignment,
        mode,
        located_by: Location::MinimallyAugmented,
        parameter_error: l.parameter_error,
        notes,
        ..c.clone()
    };
    let state = State { u: l.u, p: l.p, ..pt.state.clone() };
    Ok(Some(Point {
        state,
        iterations: l.iterations,
        residual_norm: l.residual_norm,
        residual_scale: l.residual_scale,
        residual_limit: l.residual_limit,
        round_off: false,
        update: l.parameter_error / l.p.abs().max(f64::MIN_POSITIVE),
        critical: Some(critical),
        ..pt.clone()
    }))
}

/// p-interval in which the augmented Newton may look for a critical point of the segment from
/// `a` of length σ_b (|dp/ds| ≤ 1, so p stays within σ_b of the segment's ends).
fn segment_bounds(a: &State, sigma_b: f64) -> (f64, f64) {
    let b = a.p + sigma_b * a.tp;
    (a.p.min(b) - sigma_b, a.p.max(b) + sigma_b)
}

/// Critical mode at a located point by inverse iteration (K φ = ω M φ, ω nearest 0) and its
/// classification by φ·R_p. Where K is singular to machine precision (the point is critical to
/// round-off) the iteration shifts to σ = −10³ε·(spectral scale), above the round-off of ω and
/// far below the rest of the spectrum, and says so in the notes; if even that factorization
/// fails the mode is the nearby `guess` (else the path tangent), ω is unknown (NaN) and the notes
/// say why.
fn classify<P: Problem>(
    pr: &mut P,
    mut pt: Point,
    counts: (Option<usize>, Option<usize>),
    multiplicity: usize,
    (located_by, parameter_error): (Location, f64),
    guess: Option<&[f64]>,
) -> Result<Point, ContinuationError> {
    let (u, p) = (pt.state.u.clone(), pt.state.p);
    let mut notes = Vec::new();
    let shifted = match pr.factorize(&u, p) {
        Ok(f) => Some((0.0, f)),
        Err(ProblemError::Fatal(m)) => return Err(ContinuationError::Fatal(m)),
        Err(ProblemError::Recoverable(why)) => {
            let sigma = pr.round_off_shift();
            match pr.factorize_shifted(&u, p, sigma) {
                Ok(f) => {
                    notes.push(format!("the tangent is singular to machine precision at the point ({why}); its mode and eigenvalue come from shift-invert about σ = {sigma:.3e}"));
                    Some((sigma, f))
                }
                Err(e) => {
                    notes.push(format!("no mode could be computed: the tangent is singular ({why}) and K − σM with σ = {sigma:.3e} failed too ({e}); the mode recorded is that of a nearby point and the eigenvalue is unknown"));
                    None
                }
            }
        }
    };
    let (x, omega, further_modes) = match shifted {
        Some((sigma, f)) if multiplicity > 1 => {
            let mut space = eigenspace(pr, &f, u.len(), sigma, multiplicity);
            match symmetry_adapted(pr, &f, sigma, &space) {
                Some((adapted, name)) => {
                    notes.push(format!("the modes are the eigenspace's even and odd combinations under {name}: the directions of the branches that keep or break it"));
                    space = adapted;
                }
                None => notes.push("the modes are the eigen solver's basis of the eigenspace (no symmetry of the problem known to map it onto itself): a branch started along one of them need not be a branch of the discrete problem".into()),
            }
            let (omega, x) = space.remove(0);
            (x, omega, space)
        }
        Some((sigma, f)) => {
            let (x, omega) = inverse_iteration(pr, &f, u.len(), sigma);
            (x, omega, Vec::new())
        }
        None => (guess.unwrap_or(&pt.state.tu).to_vec(), f64::NAN, Vec::new()),
    };
    if multiplicity > 1 && further_modes.len() + 1 < multiplicity {
        notes.push(format!("{multiplicity} eigenvalues cross here but only {} mode(s) could be computed: branches leave along those only", further_modes.len() + 1));
    }
    let (x, alignment) = normalized_mode(pr, x, &u, p)?;
    pt.critical = Some(Critical {
        multiplicity,
        eigenvalue: omega,
        alignment,
        mode: x,
        further_modes,
        negative: (counts.0.unwrap_or(0), counts.1.unwrap_or(0)),
        located_by,
        parameter_error,
        notes,
        factorizations: 0,
        residuals: 0,
        class: None,
    });
    Ok(pt)
}

/// Six steps of inverse iteration with the factorization `f` of K − σM (made by the caller) from
/// a deterministic start with all components (a constant start misses antisymmetric modes):
/// the eigenvector nearest σ and its eigenvalue σ + 1/(xᵀM(K − σM)⁻¹Mx) for M-normalized x.
fn inverse_iteration<P: Problem>(pr: &mut P, f: &Factorization, n: usize, sigma: f64) -> (Vec<f64>, f64) {
    inverse_iteration_steps(pr, f, n, sigma, 6)
}

/// The `m` eigenpairs of K φ = ω M φ nearest σ, by subspace iteration with the factorization
/// `f` of K − σM (a block of m + 2 vectors, the two guard vectors speeding convergence by
/// |ω_m − σ|/|ω_{m+3} − σ| per step) and a Rayleigh–Ritz step on (K − σM)⁻¹ in the M inner
/// product; M-orthonormal modes, ω nearest σ first. Fewer pairs where the block degenerates.
fn eigenspace<P: Problem>(pr: &mut P, f: &Factorization, n: usize, sigma: f64, m: usize) -> EigenPairs {
    let b = (m + 2).min(n);
    // Deterministic starts with all components, one irrational stride per column.
    let mut x: Vec<Vec<f64>> = (0..b)
        .map(|c| {
            let stride = 0.618_033_988_749_895 + 0.414_213_562_373_095 * c as f64 / b as f64;
            (0..n).map(|i| ((i as f64 + 1.0) * stride).fract() - 0.5).collect()
        })
        .collect();
    let solve_all = |pr: &mut P, mut v: Vec<Vec<f64>>| {
        v.iter_mut().for_each(|y| pr.solve(f, y));
        v
    };
    for _ in 0..6 {
        let mx = m_orthonormalize(pr, &mut x);
        x = solve_all(pr, mx);
    }
    let mx = m_orthonormalize(pr, &mut x);
    let z = solve_all(pr, mx.clone());
    let k = x.len();
    let h = nalgebra::DMatrix::from_fn(k, k, |i, j| 0.5 * (dot(&mx[i], &z[j]) + dot(&mx[j], &z[i])));
    let eig = nalgebra::SymmetricEigen::new(h);
    let mut pairs: Vec<(f64, Vec<f64>)> = (0..k)
        .filter(|&j| eig.eigenvalues[j] != 0.0)
        .map(|j| (sigma + 1.0 / eig.eigenvalues[j], combination(&x, eig.eigenvectors.column(j).iter())))
        .collect();
    pairs.sort_by(|a, b| (a.0 - sigma).abs().total_cmp(&(b.0 - sigma).abs()));
    pairs.truncate(m);
    pairs
}

/// The eigenpairs `space` recombined by the problem's symmetry ([`Problem::symmetry_adapted`]),
/// M-orthonormal, each with its Rayleigh estimate ([`eigenvalue_along`]); None where the
/// problem gives no such basis.
fn symmetry_adapted<P: Problem>(
    pr: &mut P,
    f: &Factorization,
    sigma: f64,
    space: &[(f64, Vec<f64>)],
) -> Option<(EigenPairs, String)> {
    let modes: Vec<Vec<f64>> = space.iter().map(|(_, x)| x.clone()).collect();
    let (mut adapted, name) = pr.symmetry_adapted(&modes)?;
    m_orthonormalize(pr, &mut adapted);
    if adapted.len() != space.len() {
        return None;
    }
    let pairs = adapted.into_iter().map(|x| (sigma + eigenvalue_along(pr, f, &x), x)).collect();
    Some((pairs, name))
}

/// Makes the block M-orthonormal in place (modified Gram–Schmidt, twice, after the
/// deflation's projection), dropping vectors that are dependent to round-off; returns M x.
fn m_orthonormalize<P: Problem>(pr: &mut P, x: &mut Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = x.first().map_or(0, Vec::len);
    let mut out: Vec<Vec<f64>> = Vec::new();
    let mut m_out: Vec<Vec<f64>> = Vec::new();
    for mut v in std::mem::take(x) {
        if let Some(d) = pr.deflation() {
            d.project(&mut v);
        }
        let mut mv = vec![0.0; n];
        pr.apply_mass(&v, &mut mv);
        let first = dot(&v, &mv).sqrt();
        for _ in 0..2 {
            for (q, mq) in out.iter().zip(&m_out) {
                let c = dot(&v, mq);
                v.iter_mut().zip(q).for_each(|(a, b)| *a -= c * b);
            }
            pr.apply_mass(&v, &mut mv);
        }
        let len = dot(&v, &mv).sqrt();
        if !(len > 1e-10 * first) {
            continue;
        }
        v.iter_mut().for_each(|a| *a /= len);
        mv.iter_mut().for_each(|a| *a /= len);
        out.push(v);
        m_out.push(mv);
    }
    *x = out;
    m_out
}

/// [`inverse_iteration`] with `steps` steps.
fn inverse_iteration_steps<P: Problem>(
    pr: &mut P,
    f: &Factorization,
    n: usize,
    sigma: f64,
    steps: usize,
) -> (Vec<f64>, f64) {
    let mut x: Vec<f64> = (0..n).map(|i| ((i as f64 + 1.0) * 0.618_033_988_749_895).fract() - 0.5).collect();
    let mut mx = vec![0.0; n];
    let mut omega = sigma;
    for _ in 0..steps {
        if let Some(d) = pr.deflation() {
            d.project(&mut x);
        }
        pr.apply_mass(&x, &mut mx);
        let m_norm = dot(&x, &mx).sqrt();
        x.iter_mut().for_each(|v| *v /= m_norm);
        mx.iter_mut().for_each(|v| *v /= m_norm);
        let mut y = mx.clone();
        pr.solve(f, &mut y);
        omega = sigma + 1.0 / dot(&mx, &y);
        x = y;
    }
    if let Some(d) = pr.deflation() {
        d.project(&mut x);
    }
    (x, omega)
}

/// A mode M-normalized, with its alignment |φ·R_p| / (‖φ‖‖R_p‖) at (u, p).
fn normalized_mode<P: Problem>(
    pr: &mut P,
    mut x: Vec<f64>,
    u: &[f64],
    p: f64,
) -> Result<(Vec<f64>, f64), ContinuationError> {
    let mut mx = vec![0.0; x.len()];
    pr.apply_mass(&x, &mut mx);
    let m_norm = dot(&x, &mx).sqrt();
    x.iter_mut().for_each(|v| *v /= m_norm);
    let rp = pr.parameter_derivative(u, p).map_err(lift)?;
    let alignment = dot(&x, &rp).abs() / (norm(&x) * norm(&rp)).max(f64::MIN_POSITIVE);
    Ok((x, alignment))
}

fn rough_mode(pt: &Point) -> Option<&[f64]> {
    pt.critical.as_ref().map(|c| c.mode.as_slice())
}

/// The state that leaves a located bifurcation point along its mode φ in direction `sign`
/// (the new branch of a pitchfork is tangent to φ with dp/ds = 0).
pub fn branch_start(point: &State, mode: &[f64], sign: f64, ds: f64) -> Option<State> {
    let len = point.w * norm(mode);
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    let tu = mode.iter().map(|x| sign * x / len).collect();
    Some(State { tu, tp: 0.0, ds, ..point.clone() })
}
