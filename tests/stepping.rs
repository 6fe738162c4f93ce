//! Load stepping with step cutting: a failed increment is retried smaller and never accepted
//! unconverged; the path still reaches the end and matches the exact solution.

use std::path::Path;
use stimshell::study::{self, runner};

#[path = "common/converged.rs"]
mod converged;

#[test]
fn failed_increments_are_halved_and_every_accepted_state_is_converged() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/cantilever_moment.json");
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    // Two nominal steps to the full circle with at most 12 iterations: too large to converge.
    doc["parameter"]["steps"] = 2.into();
    doc["solver"] = serde_json::json!({"tolerance": 1e-10, "max_iterations": 12, "method": "stepping"});
    let loaded = study::parse(&doc.to_string(), "cut").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-cut-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    assert!(s.steps.iter().any(|r| r.step_cuts > 0), "expected step cuts");
    converged::assert_converged(&s.steps, 1e-10);
    assert!(s.steps.iter().all(|r| r.newton_iterations <= 12));
    let last = s.steps.last().unwrap();
    assert_eq!(last.parameter, 1.0);
    // Full circle: tip back at the root, (u, w) = (−L, 0), within 1 % of L.
    assert!((last.values["u_tip"] + 12.0).abs() < 0.12 && last.values["w_tip"].abs() < 0.12, "{:?}", last.values);
}

/// R(u, p) = u − p/(1 − p) has no solution at p = 1; Newton from the last state fails ever closer
/// to it. Stepping toward p = 1.5 halves the increment until it rounds to zero and then stops with
/// an error, instead of accepting the same parameter value forever.
#[test]
fn a_step_that_cannot_advance_the_parameter_is_a_failure() {
    use stimshell::linalg::Inertia;
    use stimshell::path::problem::{Factorization, Problem, ProblemError};
    use stimshell::path::solver::{step_parameter, NewtonSettings, Resume, SteppingSettings};
    struct Pole;
    impl Problem for Pole {
        fn dim(&self) -> usize {
            1
        }
        fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
            if p >= 1.0 {
                return Err(ProblemError::Recoverable("no solution for p ≥ 1".into()));
            }
            Ok(vec![u[0] - p / (1.0 - p)])
        }
        fn factorize(&mut self, _u: &[f64], _p: f64) -> Result<Factorization, ProblemError> {
            Ok(Factorization::new(Inertia { negative: 0, zero: 0, positive: 1 }, 0))
        }
        fn solve(&self, _f: &Factorization, _b: &mut [f64]) {}
        fn residual_scale(&mut self, _p: f64) -> Result<f64, ProblemError> {
            Ok(1.0)
        }
        fn parameter_derivative(&mut self, _u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
            Ok(vec![-1.0 / (1.0 - p).powi(2)])
        }
        fn energy(&mut self, _u: &[f64], _p: f64) -> Result<f64, ProblemError> {
            Ok(0.0)
        }
    }
    let set = SteppingSettings {
        newton: NewtonSettings { tolerance: 1e-12, max_iterations: 5 },
        max_cuts: 2000,
        linear: false,
    };
    let mut accepted = Vec::new();
    let mut on_step = |s: &stimshell::path::solver::Step, _: &mut Pole| {
        accepted.push(s.p);
        Ok(())
    };
    let r = step_parameter(&mut Pole, 0.0, 1.5, 3, set, Resume::Fresh, &mut on_step);
    let err = r.expect_err("must stop").to_string();
    assert!(err.contains("rounds to zero"), "{err}");
    // Every accepted value is distinct and below the pole.
    assert!(accepted.windows(2).all(|w| w[1] > w[0]) && accepted.iter().all(|p| *p < 1.0), "{accepted:?}");
    // It closes in on the pole by halvings until the increment is below the spacing of doubles
    // there (measured: 1513 accepted states), then stops.
    assert!(accepted.len() < 3000, "{} steps", accepted.len());
    assert!(1.0 - accepted.last().unwrap() < 1e-12, "{}", accepted.last().unwrap());
}
