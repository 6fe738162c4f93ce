//! stimshell: path-following and bifurcation analysis of stimuli-responsive Kirchhoff–Love
//! (Koiter) shells, discretized isogeometrically.
//!
//! Conventions follow `../shared/THEORY.md`.

pub mod admission;
pub mod bench;
pub mod buckling;
pub mod continuation;
pub mod critical;
pub mod critical_curve;
pub mod dofs;
pub mod expr;
pub mod fonts;
pub mod geometry;
pub mod hermite;
pub mod linalg;
pub mod loads;
pub mod material;
pub mod maxwell;
pub mod mesh;
pub mod model;
pub mod output;
pub mod plot;
pub mod problem;
pub mod quadrature;
mod recorder;
pub mod render;
pub mod results;
pub mod rundir;
pub mod runner;
pub mod series;
pub mod shape;
pub mod shell;
pub mod shell_problem;
pub mod solver;
pub mod spline;
pub mod stability;
pub mod states;
pub mod stimulus;
pub mod study;
pub mod surface_fields;
pub mod vtk;
