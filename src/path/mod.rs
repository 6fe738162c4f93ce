//! Path following, independent of the physics: the [`problem::Problem`] trait that a model
//! implements, Newton and load stepping, pseudo-arclength continuation with branch switching,
//! critical points (folds and bifurcations) located on extended systems, stability by the
//! second variation's lowest eigenvalues, Maxwell points, linear buckling and critical curves.

pub mod buckling;
pub mod continuation;
pub mod critical;
pub mod critical_curve;
pub mod hermite;
pub mod maxwell;
pub mod problem;
pub mod solver;
pub mod stability;
