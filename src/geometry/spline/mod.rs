//! B-spline and NURBS bases and surfaces (after Piegl & Tiller, *The NURBS Book*).
//!
//! * [`BsplineBasis`]: 1-D non-rational basis, open (clamped) or periodic, used for the
//!   displacement field.
//! * [`NurbsSurface`]: tensor-product rational surface, used for the exact reference geometry,
//!   with exact rational first and second derivatives, knot insertion and degree elevation.

mod basis;
mod refine;
mod surface;

pub use basis::{BasisValues, BsplineBasis};
pub use refine::refine_curve;
pub use surface::{NurbsSurface, SurfaceDerivs};

/// Errors of the spline constructors and refinement operations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// The knot vector violates a requirement (the message says which and where).
    #[error("invalid knot vector: {0}")]
    Knots(String),
    /// Unsupported degree (the message says why).
    #[error("invalid degree: {0}")]
    Degree(String),
    /// The breakpoint list violates a requirement.
    #[error("invalid breakpoints: {0}")]
    Breakpoints(String),
    /// A periodic basis needs enough elements for its p+1 functions per element to be distinct.
    #[error("periodic basis of degree {degree} needs at least {min} elements, got {got}")]
    TooFewElements {
        /// Polynomial degree requested.
        degree: usize,
        /// Minimum number of elements (degree + 1).
        min: usize,
        /// Number of elements given.
        got: usize,
    },
    /// The parameter domain is empty, reversed or not finite.
    #[error("invalid domain ({0}, {1}): need finite a < b")]
    Domain(f64, f64),
    /// A list has the wrong length.
    #[error("{what}: expected {expected} entries, got {got}")]
    Length {
        /// Which list.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A weight is not strictly positive and finite.
    #[error("weight {index} must be finite and > 0, got {value}")]
    Weight {
        /// Index into the control net (i + n_u j).
        index: usize,
        /// Offending value.
        value: f64,
    },
    /// A control point has a non-finite coordinate.
    #[error("control point {index} is not finite: {point:?}")]
    Point {
        /// Index into the control net (i + n_u j).
        index: usize,
        /// Offending point.
        point: [f64; 3],
    },
    /// Parametric direction other than 0 (u) or 1 (v).
    #[error("direction must be 0 (u) or 1 (v), got {0}")]
    Direction(usize),
    /// A knot to insert lies outside the open interior of the domain.
    #[error("knot {u} to insert must lie strictly inside the domain ({a}, {b})")]
    KnotOutsideDomain {
        /// Knot value.
        u: f64,
        /// Domain start.
        a: f64,
        /// Domain end.
        b: f64,
    },
    /// Inserting would make a knot's multiplicity exceed the degree (a discontinuous surface).
    #[error(
        "inserting knot {u} {times} time(s) gives multiplicity {} > degree {degree}",
        existing + times
    )]
    Multiplicity {
        /// Knot value.
        u: f64,
        /// Current multiplicity.
        existing: usize,
        /// Requested number of insertions.
        times: usize,
        /// Degree in that direction.
        degree: usize,
    },
    /// Numerical failure in the degree-elevation recombination (should not happen for valid input).
    #[error("degree elevation failed: {0}")]
    Elevation(String),
}
