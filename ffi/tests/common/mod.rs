//! Helpers shared by the integration tests: a reproducible RNG and dense reference problems.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector};

/// SplitMix64: reproducible test matrices without a `rand` dependency.
pub struct Rng(u64);
impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Uniform in [−1, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Random symmetric matrix with entries in [−1, 1) (indefinite, spectrum ≈ [−2√n, 2√n]).
pub fn random_symmetric(n: usize, rng: &mut Rng) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.uniform());
    (&a + a.transpose()) * 0.5
}

/// Random SPD matrix BᵀB/n + shift·I.
pub fn random_spd(n: usize, shift: f64, rng: &mut Rng) -> DMatrix<f64> {
    let b = DMatrix::from_fn(n, n, |_, _| rng.uniform());
    b.transpose() * &b / n as f64 + DMatrix::identity(n, n) * shift
}

/// All eigenvalues of K x = λ M x (M SPD) by Cholesky reduction M = LLᵀ,
/// C = L⁻¹ K L⁻ᵀ and a dense symmetric eigensolve; ascending.
pub fn generalized_reference(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().expect("M must be SPD").l();
    let li = l.clone().try_inverse().unwrap();
    let c = &li * k * li.transpose();
    let c = (&c + c.transpose()) * 0.5;
    let mut ev: Vec<f64> = c.symmetric_eigen().eigenvalues.iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    ev
}

pub fn mat_vec(a: &DMatrix<f64>, x: &[f64]) -> Vec<f64> {
    (a * DVector::from_column_slice(x)).iter().copied().collect()
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Spectral norm of a symmetric matrix (largest |eigenvalue|).
pub fn sym_norm2(a: &DMatrix<f64>) -> f64 {
    a.clone().symmetric_eigen().eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}
