//! Cubic Hermite interpolation on t ∈ [0, 1] from end values a, b and end slopes da, db (per
//! unit t): the interpolant inside a path step (states, parameter, outputs) and where it turns.

/// The interpolant at t.
pub fn value(a: f64, b: f64, da: f64, db: f64, t: f64) -> f64 {
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * a + (t3 - 2.0 * t2 + t) * da + (-2.0 * t3 + 3.0 * t2) * b + (t3 - t2) * db
}

/// Coefficients (α, β, γ) of its derivative α t² + β t + γ.
pub fn slope_coefficients(a: f64, b: f64, da: f64, db: f64) -> (f64, f64, f64) {
    (6.0 * a + 3.0 * da - 6.0 * b + 3.0 * db, -6.0 * a - 4.0 * da + 6.0 * b - 2.0 * db, da)
}

/// The two roots of α t² + β t + γ by the cancellation-free formula, for a non-negative
/// discriminant `disc` = β² − 4αγ (α ≠ 0; the second root stays accurate as α → 0).
pub fn quadratic_roots(alpha: f64, beta: f64, gamma: f64, disc: f64) -> [f64; 2] {
    let q = -0.5 * (beta + beta.signum() * disc.sqrt());
    [q / alpha, gamma / q]
}

/// A t ∈ [0, 1] where `f` vanishes, by bisection of a sign change between the ends (None when
/// the ends have the same sign).
pub fn bisect(f: impl Fn(f64) -> f64) -> Option<f64> {
    let (mut lo, mut hi) = (0.0, 1.0);
    if f(lo) * f(hi) > 0.0 {
        return None;
    }
    // 60 halvings reach adjacent doubles.
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) * f(lo) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}
