//! Hard paths: folds hidden inside one step, turning points of outputs, and paths that come back
//! onto computed states.

use stimshell::linalg::Inertia;
use stimshell::path::continuation::{follow, Kind, Point, Settings, Start};
use stimshell::path::problem::{Factorization, Problem, ProblemError};

/// R(u, p) = u³ − εu − p: two folds close together, at u = ∓√(ε/3), p = ±(2ε/3)√(ε/3).
struct TwoFolds {
    eps: f64,
    k: f64,
    /// Serial number of the factorization held.
    serial: u64,
}

impl Problem for TwoFolds {
    fn dim(&self) -> usize {
        1
    }
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        Ok(vec![u[0].powi(3) - self.eps * u[0] - p])
    }
    fn factorize(&mut self, u: &[f64], _p: f64) -> Result<Factorization, ProblemError> {
        self.k = 3.0 * u[0] * u[0] - self.eps;
        self.serial += 1;
        if self.k == 0.0 {
            return Err(ProblemError::Recoverable("singular".into()));
        }
        let negative = (self.k < 0.0) as usize;
        Ok(Factorization::new(Inertia { negative, zero: 0, positive: 1 - negative }, self.serial))
    }
    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        assert_eq!(f.serial(), self.serial, "solve with a factorization no longer held");
        b[0] /= self.k;
    }
    fn residual_scale(&mut self, _p: f64) -> Result<f64, ProblemError> {
        Ok(1.0)
    }
    fn parameter_derivative(&mut self, _u: &[f64], _p: f64) -> Result<Vec<f64>, ProblemError> {
        Ok(vec![-1.0])
    }
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        Ok(0.25 * u[0].powi(4) - 0.5 * self.eps * u[0] * u[0] - p * u[0])
    }
}

fn settings(ds: f64) -> Settings {
    Settings {
        ds,
        ds_min: 1e-10,
        ds_max: ds.max(0.5),
        max_steps: 2000,
        max_arclength: f64::INFINITY,
        bounds: (-1.0, 1.0),
        targets: vec![],
        tolerance: 1e-12,
        max_iterations: 25,
        target_iterations: 5,
        scale: Some(1.0),
        direction: 1.0,
        fold_tolerance: 1e-9,
        stop_at_event: false,
        locate: stimshell::path::continuation::Locate::ALL,
    }
}

/// Each fold is found exactly once, at its closed-form place, whatever the initial step: from
/// steps far longer than the distance between the folds (the step then hides them both, with
/// dp/ds > 0 at its ends) to short ones.
#[test]
fn two_close_folds_are_each_found_at_any_initial_step_length() {
    let eps = 0.01;
    let uf = (eps / 3.0f64).sqrt();
    let pf = 2.0 * eps / 3.0 * uf;
    for ds in [2.0, 1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.02, 0.01] {
        let mut pts: Vec<Point> = Vec::new();
        let mut emit = |p: &Point, _: &mut TwoFolds| {
            pts.push(p.clone());
            Ok(())
        };
        let start = Start::Fresh { u0: vec![-1.0], p0: -1.0 + eps };
        let stop = follow(&mut TwoFolds { eps, k: 1.0, serial: 0 }, start, &settings(ds), &mut emit).unwrap();
        for q in &pts {
            eprintln!(
                "{:?} p={:.6} u={:.5} tp={:.3e} s={:.4} n={:?}",
                q.kind,
                q.state.p,
                q.state.u[0],
                q.state.tp,
                q.state.s,
                q.inertia.map(|i| i.negative)
            );
        }
        let folds: Vec<&Point> = pts.iter().filter(|p| p.kind == Kind::Fold).collect();
        let summary: Vec<(f64, f64)> = folds.iter().map(|f| (f.state.p, f.state.u[0])).collect();
        assert_eq!(folds.len(), 2, "ds = {ds}: folds {summary:?} ({stop:?})");
        for (f, (p, u)) in folds.iter().zip([(pf, -uf), (-pf, uf)]) {
            assert!((f.state.p - p).abs() < 1e-12, "ds = {ds}: fold at p = {} vs {p}", f.state.p);
            assert!((f.state.u[0] - u).abs() < 1e-6, "ds = {ds}: fold at u = {} vs {u}", f.state.u[0]);
        }
        assert_eq!(pts.last().unwrap().kind, Kind::Bound);
    }
}
