//! stimshell: path-following and bifurcation analysis of stimuli-responsive Kirchhoff–Love
//! (Koiter) shells, discretized isogeometrically.
//!
//! Conventions follow `../shared/THEORY.md`.

pub mod expr;
pub mod geometry;
pub mod linalg;
pub mod material;
pub mod quadrature;
pub mod shell;
pub mod spline;
pub mod stimulus;
pub mod study;
