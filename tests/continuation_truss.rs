//! The continuation driver on a two-degree-of-freedom model with closed-form path and folds:
//! a von Mises truss (two bars, half-span L, rise h, axial stiffness k) whose apex is loaded
//! through a soft spring ks (load λ at the spring's end d). Along the path λ = F(w) =
//! 2k(l0 − l)(h − w)/l and d = w + λ/ks; λ has folds where F'(w) = 0 and, with ks < |F'(h)|,
//! d turns back too (snap-back). The driver must pass all turning points and locate both folds.

use stimshell::linalg::Inertia;
use stimshell::path::continuation::{follow, Kind, Location, Point, Settings, Start, Stop};
use stimshell::path::problem::{Factorization, Problem, ProblemError};

const L: f64 = 1.0;
const H: f64 = 0.5;
const K: f64 = 1.0;
const KS: f64 = 0.1;

fn l(w: f64) -> f64 {
    (L * L + (H - w) * (H - w)).sqrt()
}
fn l0() -> f64 {
    (L * L + H * H).sqrt()
}
/// λ along the path and its derivative.
fn force(w: f64) -> f64 {
    2.0 * K * (l0() - l(w)) * (H - w) / l(w)
}
fn dforce(w: f64) -> f64 {
    let (lw, dl, ddl) = (l(w), -(H - w) / l(w), L * L / l(w).powi(3));
    2.0 * K * (dl * dl + (lw - l0()) * ddl)
}

/// The inverse and inertia of a symmetric 2×2 tangent [a b; b c] (both test problems), and the
/// serial number of its factorization: a solve with any other handle is a driver's bug.
#[derive(Clone, Copy, Default)]
struct Sym2 {
    inv: [[f64; 2]; 2],
    inertia: Inertia,
    serial: u64,
}

impl Sym2 {
    /// Replaces `self` by the factorization of [a b; b c]; returns its handle.
    fn refactorize(&mut self, a: f64, b: f64, c: f64) -> Result<Factorization, ProblemError> {
        let serial = self.serial + 1;
        *self = Sym2 { serial, ..Sym2::factorize(a, b, c)? };
        Ok(Factorization::new(self.inertia, serial))
    }

    fn factorize(a: f64, b: f64, c: f64) -> Result<Self, ProblemError> {
        let det = a * c - b * b;
        if det == 0.0 {
            return Err(ProblemError::Recoverable("singular".into()));
        }
        let (tr, disc) = (a + c, ((a - c).powi(2) + 4.0 * b * b).sqrt());
        let neg = [(tr - disc) / 2.0, (tr + disc) / 2.0].iter().filter(|e| **e < 0.0).count();
        let inertia = Inertia { negative: neg, zero: 0, positive: 2 - neg };
        Ok(Sym2 { inv: [[c / det, -b / det], [-b / det, a / det]], inertia, serial: 0 })
    }

    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        assert_eq!(f.serial(), self.serial, "solve with a factorization no longer held");
        let m = &self.inv;
        let x = [m[0][0] * b[0] + m[0][1] * b[1], m[1][0] * b[0] + m[1][1] * b[1]];
        b.copy_from_slice(&x);
    }
}

struct Truss {
    inv: Sym2,
}

impl Problem for Truss {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        let (w, d) = (u[0], u[1]);
        let dl = -(H - w) / l(w);
        Ok(vec![2.0 * K * (l(w) - l0()) * dl - KS * (d - w), KS * (d - w) - p])
    }
    fn factorize(&mut self, u: &[f64], _p: f64) -> Result<Factorization, ProblemError> {
        let kww = dforce(u[0]) + KS;
        let (a, b, c) = (kww, -KS, KS);
        self.inv.refactorize(a, b, c)
    }
    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        self.inv.solve(f, b);
    }
    fn residual_scale(&mut self, _p: f64) -> Result<f64, ProblemError> {
        Ok(0.1)
    }
    fn parameter_derivative(&mut self, _u: &[f64], _p: f64) -> Result<Vec<f64>, ProblemError> {
        Ok(vec![0.0, -1.0])
    }
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        let (w, d) = (u[0], u[1]);
        Ok(K * (l(w) - l0()).powi(2) + 0.5 * KS * (d - w).powi(2) - p * d)
    }
}

/// Root of F'(w) in [a, b] by bisection: the independent reference for the folds.
fn fold_of(mut a: f64, mut b: f64) -> f64 {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if dforce(a) * dforce(m) <= 0.0 {
            b = m
        } else {
            a = m
        }
    }
    0.5 * (a + b)
}

#[test]
fn von_mises_truss_path_and_both_folds() {
    let (w1, w2) = (fold_of(0.0, H), fold_of(H, 2.0 * H));
    let (lmax, lmin) = (force(w1), force(w2));
    assert!(lmax > 0.0 && lmin < 0.0 && dforce(H) < -KS, "set-up must snap through and back");
    let set = Settings {
        ds: 0.02,
        ds_min: 1e-8,
        ds_max: 0.05,
        max_steps: 2000,
        max_arclength: f64::INFINITY,
        bounds: (-2.0 * lmax, 1.5 * lmax),
        targets: vec![0.5 * lmax],
        tolerance: 1e-12,
        max_iterations: 25,
        target_iterations: 4,
        scale: None,
        direction: 1.0,
        fold_tolerance: 1e-10,
        stop_at_event: false,
        locate: stimshell::path::continuation::Locate::ALL,
    };
    let mut pts: Vec<Point> = Vec::new();
    let mut emit = |p: &Point, _: &mut Truss| {
        pts.push(p.clone());
        Ok(())
    };
    let stop =
        follow(&mut Truss { inv: Sym2::default() }, Start::Fresh { u0: vec![0.0, 0.0], p0: 0.0 }, &set, &mut emit)
            .unwrap();
    assert_eq!(stop, Stop::Bound(1.5 * lmax));
    // The whole path lies on the closed form.
    for p in &pts {
        let (w, d, lam) = (p.state.u[0], p.state.u[1], p.state.p);
        assert!((lam - force(w)).abs() < 1e-10, "λ = {lam} vs F(w) = {}", force(w));
        assert!((d - w - lam / KS).abs() < 1e-9, "d off the path at w = {w}");
    }
    let folds: Vec<&Point> = pts.iter().filter(|p| p.kind == Kind::Fold).collect();
    assert_eq!(folds.len(), 2, "two load folds");
    for (f, exact) in folds.iter().zip([lmax, lmin]) {
        let rel = (f.state.p - exact).abs() / exact.abs();
        eprintln!("fold λ = {:.15} exact {exact:.15} rel {rel:.1e}", f.state.p);
        assert!(rel < 1e-8, "fold at {} vs {exact}: {rel:e}", f.state.p);
        // Refined by Newton on the minimally augmented system: the state too is the fold's.
        let c = f.critical.as_ref().unwrap();
        assert_eq!(c.located_by, Location::MinimallyAugmented);
        assert!(c.parameter_error <= 1e-8 * exact.abs(), "error estimate {}", c.parameter_error);
    }
    for (f, w_exact) in folds.iter().zip([w1, w2]) {
        assert!((f.state.u[0] - w_exact).abs() < 1e-8, "fold apex w = {} vs {w_exact}", f.state.u[0]);
    }
    // Snap-back: d (the loaded point) has turning points along the path too.
    let d: Vec<f64> = pts.iter().map(|p| p.state.u[1]).collect();
    let turns = d.windows(3).filter(|x| (x[1] - x[0]) * (x[2] - x[1]) < 0.0).count();
    assert!(turns >= 2, "displacement turning points passed: {turns}");
    // The target is hit exactly on each of the three crossings of λ = λmax/2.
    let targets: Vec<f64> = pts.iter().filter(|p| p.kind == Kind::Target).map(|p| p.state.p).collect();
    assert_eq!(targets.len(), 3);
    assert!(targets.iter().all(|t| *t == 0.5 * lmax));
}

/// A pitchfork with a coupled, non-trivial primary path: Π = ½(a(p) x² ) + x⁴/4 + ½(y − p)² − c x² y
/// gives R = [a x + x³ − 2c x y, y − p − c x²]; on x = 0 (y = p) K = diag(a − 2c p, 1), singular at
/// p* where 1 − p*(1 + 2c) = 0 for a(p) = 1 − p; φ = (1, 0) and φ·R_p = 0 there.
struct Pitchfork {
    inv: Sym2,
}

const C: f64 = 0.3;

impl Problem for Pitchfork {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        let (x, y) = (u[0], u[1]);
        Ok(vec![(1.0 - p) * x + x * x * x - 2.0 * C * x * y, y - p - C * x * x])
    }
    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Factorization, ProblemError> {
        let (x, y) = (u[0], u[1]);
        let (a, b, c) = (1.0 - p + 3.0 * x * x - 2.0 * C * y, -2.0 * C * x, 1.0);
        self.inv.refactorize(a, b, c)
    }
    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        self.inv.solve(f, b);
    }
    fn residual_scale(&mut self, _p: f64) -> Result<f64, ProblemError> {
        Ok(1.0)
    }
    fn parameter_derivative(&mut self, u: &[f64], _p: f64) -> Result<Vec<f64>, ProblemError> {
        Ok(vec![-u[0], -1.0])
    }
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        let (x, y) = (u[0], u[1]);
        Ok(0.5 * (1.0 - p) * x * x + 0.25 * x.powi(4) + 0.5 * (y - p).powi(2) - C * x * x * y)
    }
}

/// Path settings of the pitchfork tests.
fn pitchfork_settings() -> Settings {
    Settings {
        ds: 0.13,
        ds_min: 1e-8,
        ds_max: 0.2,
        max_steps: 100,
        max_arclength: f64::INFINITY,
        bounds: (0.0, 1.0),
        targets: vec![],
        tolerance: 1e-12,
        max_iterations: 25,
        target_iterations: 4,
        scale: Some(1.0),
        direction: 1.0,
        fold_tolerance: 1e-9,
        stop_at_event: false,
        locate: stimshell::path::continuation::Locate::ALL,
    }
}

#[test]
fn pitchfork_is_located_by_the_augmented_test_function_to_round_off() {
    let exact = 1.0 / (1.0 + 2.0 * C);
    let set = pitchfork_settings();
    let mut pts: Vec<Point> = Vec::new();
    let mut emit = |p: &Point, _: &mut Pitchfork| {
        pts.push(p.clone());
        Ok(())
    };
    follow(&mut Pitchfork { inv: Sym2::default() }, Start::Fresh { u0: vec![0.0, 0.0], p0: 0.0 }, &set, &mut emit)
        .unwrap();
    let bif: Vec<&Point> = pts.iter().filter(|p| p.kind == Kind::Bifurcation).collect();
    assert_eq!(bif.len(), 1);
    let c = bif[0].critical.as_ref().unwrap();
    let err = (bif[0].state.p - exact).abs() / exact;
    eprintln!(
        "pitchfork p = {:.15} exact {exact:.15}: rel {err:.1e}, estimate {:.1e}, alignment {:.1e}",
        bif[0].state.p, c.parameter_error, c.alignment
    );
    // Newton on the full augmented system is singular at this symmetric pitchfork: located on the
    // path by the augmented test function; the error is round-off, far below the 1e-8 asked for.
    assert_eq!(c.located_by, Location::TestFunction);
    assert!(err < 1e-12, "relative error {err:e}");
    assert!(c.alignment < 1e-12, "φ·R_p must vanish at a pitchfork: {}", c.alignment);
    assert!(c.mode[0].abs() > 0.999 * (c.mode[0].powi(2) + c.mode[1].powi(2)).sqrt(), "mode {:?}", c.mode);
}

/// Maxwell point of two stable stretches with closed-form energies Π₁ = p² and Π₂ = 1 − p,
/// sampled every 0.1: the energies cross at p* = (√5 − 1)/2. The quadratic refinement is exact
/// for these energies.
#[test]
fn maxwell_point_of_sampled_stable_stretches() {
    use stimshell::results::StepRecord;
    let record = |branch: usize, p: f64, energy: f64| StepRecord {
        parameter: p,
        values: [("y".to_string(), 2.0 * p)].into(),
        newton_iterations: 0,
        residual_norm: 0.0,
        residual_scale: 1.0,
        step_cuts: 0,
        round_off: false,
        kind: "regular".into(),
        arclength: None,
        branch,
        dp_ds: None,
        negative_eigenvalues: Some(0),
        stable: Some(true),
        energy: Some(energy),
        stretching_energy: None,
        bending_energy: None,
        lowest_eigenvalues: None,
        eigen_error: None,
        ..Default::default()
    };
    let grid = |a: f64| (0..=10).map(move |k| a + 0.1 * k as f64);
    let mut steps: Vec<StepRecord> = grid(0.0).map(|p| record(0, p, p * p)).collect();
    steps.extend(grid(0.05).map(|p| record(1, p, 1.0 - p)));
    let events = stimshell::path::maxwell::maxwell_points(&steps);
    assert_eq!(events.len(), 1);
    let exact = (5f64.sqrt() - 1.0) / 2.0;
    let e = &events[0];
    // The error estimate is the interpolation uncertainty over the slope of the difference:
    // Π₁'s linear interpolant between its steps 0.6 and 0.7 is off by (p − 0.6)(0.7 − p) at p,
    // Π₂ is linear, and the difference has the secant slope 2.25 between the resolved
    // bracket ends 0.6 and 0.65. (The quadratic itself is exact here: the estimate is an upper
    // bound, as it must be where the energies are not known to be quadratic.)
    let spread = ((exact - 0.6) * (0.7 - exact) + 1e-12 * (exact * exact + 1.0 - exact)) / 2.25;
    println!(
        "Maxwell p = {:.15} exact {exact:.15}, estimate {:?}, expected {spread:.6e}",
        e.parameter, e.parameter_error
    );
    assert!((e.parameter - exact).abs() < 1e-12, "{}", e.parameter);
    let est = e.parameter_error.unwrap();
    assert!((est - spread).abs() < 1e-9 * spread, "estimate {est}, expected {spread}");
    assert!((e.values["y"] - 2.0 * exact).abs() < 1e-12, "outputs interpolated at the point");
}

/// Two stable stretches with the same energy up to noise far below their interpolation
/// uncertainty (mirror-image branches: Π = p² sampled on offset grids, one copy perturbed by
/// 1e-9 relative) have no Maxwell point between them, however the noise alternates in sign;
/// a real crossing of the same size as the old spurious ones is still found.
#[test]
fn mirror_image_branches_have_no_maxwell_point() {
    use stimshell::results::StepRecord;
    let record = |branch: usize, p: f64, energy: f64| StepRecord {
        parameter: p,
        branch,
        kind: "regular".into(),
        negative_eigenvalues: Some(0),
        stable: Some(true),
        energy: Some(energy),
        ..Default::default()
    };
    let mut steps: Vec<StepRecord> = (0..=20).map(|k| 0.05 * k as f64).map(|p| record(1, p, p * p)).collect();
    let noise = |k: usize| if k.is_multiple_of(2) { 1.0 + 1e-9 } else { 1.0 - 1e-9 };
    steps.extend((0..20).map(|k| (0.025 + 0.05 * k as f64, k)).map(|(p, k)| record(2, p, p * p * noise(k))));
    assert_eq!(stimshell::path::maxwell::maxwell_points(&steps), vec![]);
    // The same copy tilted by 1e-2 (p − 0.5), a genuine crossing at p = 0.5, is found.
    let n = steps.len();
    for r in &mut steps[21..n] {
        r.energy = r.energy.map(|e| e + 1e-2 * (r.parameter - 0.5));
    }
    let events = stimshell::path::maxwell::maxwell_points(&steps);
    assert_eq!(events.len(), 1, "{events:?}");
    assert!((events[0].parameter - 0.5).abs() < 1e-6, "{}", events[0].parameter);
}

/// The pitchfork with a tangent reported singular within 1e-9 of singularity (as the shell
/// solver's pivot tolerance does at a located point): the located point's mode and eigenvalue
/// come from the shifted factorization K − σI, not from a neighbour, and the event says so.
struct CoarsePitchfork(Pitchfork);

impl Problem for CoarsePitchfork {
    fn dim(&self) -> usize {
        2
    }
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        self.0.residual(u, p)
    }
    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Factorization, ProblemError> {
        self.factorize_shifted(u, p, 0.0)
    }
    fn factorize_shifted(&mut self, u: &[f64], p: f64, sigma: f64) -> Result<Factorization, ProblemError> {
        let (x, y) = (u[0], u[1]);
        let (a, b, c) = (1.0 - p + 3.0 * x * x - 2.0 * C * y - sigma, -2.0 * C * x, 1.0 - sigma);
        if (a * c - b * b).abs() < 1e-9 {
            return Err(ProblemError::Recoverable("singular to the pivot tolerance".into()));
        }
        self.0.inv.refactorize(a, b, c)
    }
    fn spectral_scale(&self) -> f64 {
        // A shift of −10³ε·s must clear the 1e-9 tolerance of this toy factorization.
        1e7
    }
    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        self.0.solve(f, b);
    }
    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError> {
        self.0.residual_scale(p)
    }
    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        self.0.parameter_derivative(u, p)
    }
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        self.0.energy(u, p)
    }
}

#[test]
fn a_located_point_with_a_singular_tangent_gets_its_mode_by_shift_invert() {
    let set = pitchfork_settings();
    let mut pts: Vec<Point> = Vec::new();
    let mut emit = |p: &Point, _: &mut CoarsePitchfork| {
        pts.push(p.clone());
        Ok(())
    };
    let mut pr = CoarsePitchfork(Pitchfork { inv: Sym2::default() });
    follow(&mut pr, Start::Fresh { u0: vec![0.0, 0.0], p0: 0.0 }, &set, &mut emit).unwrap();
    let bif: Vec<&Point> = pts.iter().filter(|p| p.kind == Kind::Bifurcation).collect();
    assert_eq!(bif.len(), 1);
    let c = bif[0].critical.as_ref().unwrap();
    // On x = 0 the exact eigenvalue is a − 2cp = 1 − p(1 + 2c), tiny at the located point.
    let p = bif[0].state.p;
    let exact = 1.0 - p * (1.0 + 2.0 * C);
    eprintln!("ω = {:e} (exact {exact:e}), notes {:?}", c.eigenvalue, c.notes);
    assert!(c.notes.iter().any(|n| n.contains("shift-invert")), "{:?}", c.notes);
    assert!((c.eigenvalue - exact).abs() < 1e-12, "ω = {} vs {exact}", c.eigenvalue);
    assert!(c.mode[1].abs() < 1e-9 * c.mode[0].abs(), "mode {:?}", c.mode);
}
