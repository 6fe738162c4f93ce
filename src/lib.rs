//! stimshell: path-following and bifurcation analysis of stimuli-responsive Kirchhoff–Love
//! (Koiter) shells, discretized isogeometrically.
//!
//! Conventions follow `../shared/THEORY.md`.

pub mod bench;
pub mod geometry;
pub mod linalg;
pub mod model;
pub mod path;
pub mod results;
pub mod shell;
pub mod study;
