//! Sparse symmetric assembly and indefinite LDLᵀ factorization (faer).
//!
//! * [`SymmetricPattern`] / [`SymmetricMatrix`]: the sparsity pattern of a symmetric operator assembled
//!   from element matrices is computed once per model (lower triangle, CSC, plus per-element scatter
//!   maps), so each Newton iteration only refills values.
//! * [`LdltSolver`]: `P A Pᵀ = L D Lᵀ` with Bunch–Kaufman 1×1/2×2 pivots inside supernodes. The
//!   fill-reducing (AMD) symbolic analysis is done once per pattern and reused for every numeric
//!   factorization; the factorization also yields the Sylvester [`Inertia`] used for stability.
//! * [`Border`]: one constraint bordering a factorized symmetric matrix (a Lagrange multiplier),
//!   solved by block elimination.

mod border;
mod error;
mod ldlt;
mod pattern;

pub use border::Border;
pub use error::LinalgError;
pub use ldlt::{
    default_pivot_tolerance, FactorStats, FillOrdering, Inertia, LdltOptions, LdltSolver, Parallelism, AUTO_THREADS,
    PARALLEL_FACTOR_NNZ,
};
pub use pattern::{SymmetricMatrix, SymmetricPattern};
