//! stimshell: path-following and bifurcation analysis of stimuli-responsive
//! Kirchhoff–Love (Koiter) shells, discretized isogeometrically.
//!
//! Conventions follow `../shared/THEORY.md`.

pub mod geometry;
pub mod shell;
pub mod linalg;
pub mod spline;
