//! Tensor-product NURBS surface with exact rational derivatives (Piegl & Tiller A4.4).

use nalgebra::Vector3;

use super::basis::{ders_basis_funs, domain_breakpoints, element_spans, find_span, validate_open_knots};
use super::SplineError;

/// Tensor-product NURBS surface. Control net index = i + n_u * j (i along u, j along v).
///
/// Knot vectors are clamped (end multiplicity p+1); coordinates are in the caller's length unit.
/// Build it with [`NurbsSurface::new`]: the evaluation and refinement methods assume a validated
/// net and may panic on a hand-assembled inconsistent one.
#[derive(Clone, Debug, PartialEq)]
pub struct NurbsSurface {
    /// Degree per direction [p_u, p_v].
    pub degree: [usize; 2],
    /// Clamped knot vectors per direction.
    pub knots: [Vec<f64>; 2],
    /// Number of control points per direction [n_u, n_v].
    pub n: [usize; 2],
    /// Control points (Cartesian, not weighted), index i + n_u * j.
    pub points: Vec<[f64; 3]>,
    /// Positive weights, same indexing as `points`.
    pub weights: Vec<f64>,
}

/// Point and first and second parametric derivatives of a surface (per parameter unit^k).
#[derive(Clone, Copy, Debug)]
pub struct SurfaceDerivs {
    /// Position x(u, v).
    pub x: Vector3<f64>,
    /// ∂x/∂u.
    pub xu: Vector3<f64>,
    /// ∂x/∂v.
    pub xv: Vector3<f64>,
    /// ∂²x/∂u².
    pub xuu: Vector3<f64>,
    /// ∂²x/∂u∂v.
    pub xuv: Vector3<f64>,
    /// ∂²x/∂v².
    pub xvv: Vector3<f64>,
}

/// Homogeneous sums Σ N_i^{(k)} N_j^{(l)} w P and Σ N_i^{(k)} N_j^{(l)} w for k + l <= 2,
/// indexed [k][l].
struct Homogeneous {
    a: [[Vector3<f64>; 3]; 3],
    w: [[f64; 3]; 3],
}

impl NurbsSurface {
    /// Build a surface (degrees >= 1), inferring n = knots.len() - p - 1 per direction and validating knots,
    /// net size, finiteness of points and positivity of weights.
    pub fn new(
        degree: [usize; 2],
        knots: [Vec<f64>; 2],
        points: Vec<[f64; 3]>,
        weights: Vec<f64>,
    ) -> Result<Self, SplineError> {
        for d in 0..2 {
            if degree[d] == 0 {
                return Err(SplineError::Degree(format!("degree in direction {d} must be >= 1, got 0")));
            }
            validate_open_knots(degree[d], &knots[d])?;
        }
        let n = [knots[0].len() - degree[0] - 1, knots[1].len() - degree[1] - 1];
        let len = n[0] * n[1];
        if points.len() != len {
            return Err(SplineError::Length { what: "control points", expected: len, got: points.len() });
        }
        if weights.len() != len {
            return Err(SplineError::Length { what: "weights", expected: len, got: weights.len() });
        }
        if let Some(index) = weights.iter().position(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(SplineError::Weight { index, value: weights[index] });
        }
        if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(SplineError::Point { index, point: points[index] });
        }
        Ok(Self { degree, knots, n, points, weights })
    }

    /// Parameter domain (a, b) of direction `dir` (0 = u, 1 = v).
    pub fn domain(&self, dir: usize) -> (f64, f64) {
        let k = &self.knots[dir];
        (k[0], k[k.len() - 1])
    }

    /// Point on the surface; (u, v) is clamped to the domain.
    pub fn eval(&self, u: f64, v: f64) -> Vector3<f64> {
        let s = [self.span_of(0, u), self.span_of(1, v)];
        let h = self.homogeneous(s, u, v, 0);
        h.a[0][0] / h.w[0][0]
    }

    /// Point and first and second parametric derivatives (exact rational derivatives).
    pub fn eval_derivs(&self, u: f64, v: f64) -> SurfaceDerivs {
        let (u, v) = (self.clamp(0, u), self.clamp(1, v));
        let s = [self.span_of(0, u), self.span_of(1, v)];
        rational(&self.homogeneous(s, u, v, 2))
    }

    /// Same, with the knot spans forced (for evaluation on a span boundary from one side); span
    /// given as element index per direction (clamped to the last element). (u, v) are used as
    /// given, so the element's rational piece is evaluated even slightly outside it.
    pub fn eval_derivs_in_span(&self, span: [usize; 2], u: f64, v: f64) -> SurfaceDerivs {
        let s = [self.element_span(0, span[0]), self.element_span(1, span[1])];
        rational(&self.homogeneous(s, u, v, 2))
    }

    /// Distinct knots (element boundaries) in direction dir. Panics if dir > 1.
    pub fn breakpoints(&self, dir: usize) -> Vec<f64> {
        assert!(dir < 2, "direction must be 0 (u) or 1 (v), got {dir}");
        domain_breakpoints(&self.knots[dir], self.degree[dir])
    }

    /// Affinely map the parameter domain of both directions to \[0,1\].
    pub fn normalized(&self) -> Self {
        let mut out = self.clone();
        for d in 0..2 {
            let (a, b) = self.domain(d);
            out.knots[d] = self.knots[d].iter().map(|t| (t - a) / (b - a)).collect();
        }
        out
    }

    fn clamp(&self, dir: usize, u: f64) -> f64 {
        let (a, b) = self.domain(dir);
        u.clamp(a, b)
    }

    fn span_of(&self, dir: usize, u: f64) -> usize {
        find_span(&self.knots[dir], self.degree[dir], self.clamp(dir, u))
    }

    /// Knot-span index of element `e` in direction `dir` (clamped to the last element).
    fn element_span(&self, dir: usize, e: usize) -> usize {
        let spans = element_spans(&self.knots[dir], self.degree[dir]);
        spans[e.min(spans.len() - 1)]
    }

    /// Weighted sums of control points and weights with basis derivatives up to total order nd.
    fn homogeneous(&self, s: [usize; 2], u: f64, v: f64, nd: usize) -> Homogeneous {
        let [pu, pv] = self.degree;
        let bu = ders_basis_funs(s[0], u, pu, nd, &self.knots[0]);
        let bv = ders_basis_funs(s[1], v, pv, nd, &self.knots[1]);
        let mut h = Homogeneous { a: [[Vector3::zeros(); 3]; 3], w: [[0.0; 3]; 3] };
        for b in 0..=pv {
            let j = s[1] - pv + b;
            for a in 0..=pu {
                let idx = s[0] - pu + a + self.n[0] * j;
                let w = self.weights[idx];
                let pw = Vector3::from(self.points[idx]) * w;
                for k in 0..=nd {
                    for l in 0..=nd - k {
                        let c = bu[k][a] * bv[l][b];
                        h.a[k][l] += pw * c;
                        h.w[k][l] += w * c;
                    }
                }
            }
        }
        h
    }
}

/// Rational derivatives from homogeneous ones (quotient rule, A4.4 for k + l <= 2).
fn rational(h: &Homogeneous) -> SurfaceDerivs {
    let (a, w) = (&h.a, &h.w);
    let w0 = w[0][0];
    let x = a[0][0] / w0;
    let xu = (a[1][0] - x * w[1][0]) / w0;
    let xv = (a[0][1] - x * w[0][1]) / w0;
    let xuu = (a[2][0] - xu * (2.0 * w[1][0]) - x * w[2][0]) / w0;
    let xuv = (a[1][1] - xu * w[0][1] - xv * w[1][0] - x * w[1][1]) / w0;
    let xvv = (a[0][2] - xv * (2.0 * w[0][1]) - x * w[0][2]) / w0;
    SurfaceDerivs { x, xu, xv, xuu, xuv, xvv }
}
