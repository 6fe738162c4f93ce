//! Sparse symmetric assembly and indefinite LDLᵀ factorization (faer).
