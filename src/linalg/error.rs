//! Error type of the linear-algebra layer.

use super::Inertia;

/// Errors of pattern construction and factorization. Messages are meant to be shown to users as is.
#[derive(Debug, thiserror::Error)]
pub enum LinalgError {
    /// An element refers to an equation number `>= n`.
    #[error("element {element}, local dof {local}: global equation {dof} is out of range (n = {n})")]
    DofOutOfRange {
        /// Element index.
        element: usize,
        /// Local dof index within the element.
        local: usize,
        /// The offending global equation number.
        dof: usize,
        /// Number of equations.
        n: usize,
    },
    /// The scatter maps store positions as `u32` (halves their memory); this pattern is too big for that.
    #[error("sparsity pattern has {nnz} stored non-zeros, more than the supported {max}")]
    PatternTooLarge {
        /// Stored non-zeros of the pattern.
        nnz: usize,
        /// Largest supported count.
        max: usize,
    },
    /// A matrix or solver was used with a pattern it was not created from.
    #[error("matrix/solver belongs to a different SymmetricPattern (pattern id {expected}, got {found})")]
    PatternMismatch {
        /// Id of the pattern the object was created for.
        expected: u64,
        /// Id of the pattern that was passed.
        found: u64,
    },
    /// The matrix contains NaN or ±∞.
    #[error("matrix contains a non-finite value ({value}) at ({row}, {col})")]
    NonFinite {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The value.
        value: f64,
    },
    /// A pivot (a 1×1 pivot or an eigenvalue of a 2×2 pivot block) is below the relative tolerance.
    #[error(
        "matrix is numerically singular: pivot {pivot:e} at equation {equation} (elimination step {step}) \
         is below the tolerance {tolerance:e} = {relative_tolerance:e} × max|a_ij|; \
         {small_pivots} pivot(s) below tolerance; inertia with those counted as zero: {inertia:?}"
    )]
    Singular {
        /// Original (unpermuted) equation number of the first small pivot in elimination order.
        equation: usize,
        /// Elimination step (position in the pivoted order) of that pivot.
        step: usize,
        /// Value of that pivot (for a 2×2 block: its eigenvalue of smallest magnitude); may be NaN.
        pivot: f64,
        /// Absolute tolerance that was applied.
        tolerance: f64,
        /// Relative tolerance (multiplies max|a_ij|).
        relative_tolerance: f64,
        /// Number of pivots below the tolerance.
        small_pivots: usize,
        /// Inertia with small pivots counted as `zero`; `None` if the factor became non-finite
        /// (an exactly zero pivot with non-zero coupling), because then later pivots are meaningless.
        inertia: Option<Inertia>,
    },
    /// A custom ordering is not a permutation of `0..n`.
    #[error("invalid custom ordering: {0}")]
    InvalidOrdering(String),
    /// Error reported by faer (index overflow, out of memory).
    #[error("faer: {0}")]
    Faer(#[from] faer::sparse::FaerError),
    /// Workspace allocation failed.
    #[error("workspace allocation of the sparse factorization failed")]
    OutOfMemory,
}
