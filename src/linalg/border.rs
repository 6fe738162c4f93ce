//! A symmetric matrix bordered by one constraint, `[A −c; −cᵀ 0]`, solved by block elimination
//! on a factorization of A: the Jacobian of a problem with one Lagrange multiplier (a prescribed
//! volume, its pressure the multiplier), without putting the dense row into A's pattern.
//!
//! With `w = A⁻¹c` and `s = cᵀw` (so that the Schur complement of A is `−s`), the system
//! `[A −c; −cᵀ 0][x; y] = [b; β]` has `y = −(β + cᵀA⁻¹b)/s` and `x = A⁻¹b + w y`, and by
//! Sylvester's law the bordered matrix has A's inertia plus one eigenvalue of the sign of −s.
//! The second variation on the constraint's tangent space (`cᵀδq = 0`) has one positive and one
//! negative eigenvalue fewer than the bordered matrix ([`Border::constrained`]). The
//! elimination needs A regular; A is singular only where the unconstrained problem has a
//! critical point, which the constraint moves (a pressure maximum is regular under volume
//! control), so an exactly singular A is not met in practice and is reported as such.

use super::Inertia;

/// The border of a factorized A: `c`, `w = A⁻¹c` and `s = cᵀw`.
#[derive(Clone, Debug)]
pub struct Border {
    c: Vec<f64>,
    w: Vec<f64>,
    s: f64,
}

impl Border {
    /// The border `c` of A, with `solve_a` solving `A x = b` in place. None where `cᵀA⁻¹c` is
    /// zero or not finite (the bordered matrix is singular).
    pub fn new(c: Vec<f64>, solve_a: impl Fn(&mut [f64])) -> Option<Self> {
        let mut w = c.clone();
        solve_a(&mut w);
        let s = dot(&c, &w);
        (s != 0.0 && s.is_finite()).then_some(Border { c, w, s })
    }

    /// Solves the bordered system in place: `b` holds `[b; β]` (length n + 1) and returns
    /// `[x; y]`.
    pub fn solve(&self, b: &mut [f64], solve_a: impl Fn(&mut [f64])) {
        let n = self.c.len();
        let (bq, beta) = b.split_at_mut(n);
        solve_a(bq);
        let y = -(beta[0] + dot(&self.c, bq)) / self.s;
        bq.iter_mut().zip(&self.w).for_each(|(x, w)| *x += w * y);
        beta[0] = y;
    }

    /// `[A x − c y; −cᵀx]` for `[x; y]`, with `apply_a` forming `A x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64], apply_a: impl Fn(&[f64], &mut [f64])) {
        let n = self.c.len();
        apply_a(&x[..n], &mut out[..n]);
        out[..n].iter_mut().zip(&self.c).for_each(|(o, c)| *o -= c * x[n]);
        out[n] = -dot(&self.c, &x[..n]);
    }

    /// The inertia of the second variation on the constraint's tangent space from A's inertia:
    /// the bordered matrix's (`a` plus the sign of −s) less one positive and one negative.
    pub fn constrained(&self, a: Inertia) -> Inertia {
        let (negative, positive) = if self.s > 0.0 {
            (a.negative, a.positive.saturating_sub(1))
        } else {
            (a.negative.saturating_sub(1), a.positive)
        };
        Inertia { negative, zero: a.zero, positive }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
