//! Planar rational (NURBS) curves on \[0,1\]: the generators of the tensor-product patches and
//! the meridians of shells of revolution, with their refinement and their rational basis.

use std::f64::consts::{FRAC_PI_2, TAU};

use nalgebra::Vector2;

use crate::geometry::spline::{refine_curve, BsplineBasis, SplineError};

/// A planar rational curve on \[0,1\]: degree, clamped knots, control points (unweighted, in the
/// caller's length unit) and positive weights.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneCurve {
    /// Polynomial degree.
    pub degree: usize,
    /// Clamped knot vector on \[0,1\].
    pub knots: Vec<f64>,
    /// Control points.
    pub pts: Vec<[f64; 2]>,
    /// Weights, one per control point.
    pub weights: Vec<f64>,
}

/// The non-zero rational basis functions of an element at a point and their first two
/// derivatives (per parameter unit^k).
#[derive(Clone, Debug, Default)]
pub struct RationalValues {
    /// Index of the first function; the element's functions are `first..first + p + 1`.
    pub first: usize,
    /// `R_i`, `R_i'`, `R_i''` of the element's functions.
    pub ders: [Vec<f64>; 3],
}

/// A point of a curve with its first two parametric derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// Position.
    pub x: Vector2<f64>,
    /// dx/ds.
    pub d1: Vector2<f64>,
    /// d²x/ds².
    pub d2: Vector2<f64>,
}

impl PlaneCurve {
    /// The largest coordinate magnitude of the control points, m: the curve's size, the scale
    /// of its tolerances.
    pub fn size(&self) -> f64 {
        self.pts.iter().fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()))
    }

    /// Straight segment from a to b, degree 1.
    pub fn line(a: [f64; 2], b: [f64; 2]) -> Self {
        Self { degree: 1, knots: vec![0.0, 0.0, 1.0, 1.0], pts: vec![a, b], weights: vec![1.0, 1.0] }
    }

    /// Arc of the unit circle, points (cos t, sin t), t from t0 to t1 > t0, as rational
    /// quadratic spans of equal angle <= 90° (weights cos(Δ/2) on the middle points). A full
    /// turn gets its last point set equal to the first so the seam closes exactly.
    pub fn unit_arc(t0: f64, t1: f64) -> Self {
        let span = t1 - t0;
        let nseg = ((span / FRAC_PI_2) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        let d = span / nseg as f64;
        let wm = (0.5 * d).cos();
        let (mut pts, mut weights) = (Vec::new(), Vec::new());
        let mut knots = vec![0.0; 3];
        for k in 0..nseg {
            let ta = t0 + d * k as f64;
            let tm = ta + 0.5 * d;
            pts.push([ta.cos(), ta.sin()]);
            pts.push([tm.cos() / wm, tm.sin() / wm]);
            weights.extend([1.0, wm]);
            if k > 0 {
                knots.extend([k as f64 / nseg as f64; 2]);
            }
        }
        pts.push(if span == TAU { pts[0] } else { [t1.cos(), t1.sin()] });
        weights.push(1.0);
        knots.extend([1.0; 3]);
        Self { degree: 2, knots, pts, weights }
    }

    /// Apply an affine map to the control points (rational curves are affinely invariant).
    pub fn affine(mut self, f: impl Fn([f64; 2]) -> [f64; 2]) -> Self {
        self.pts.iter_mut().for_each(|p| *p = f(*p));
        self
    }

    /// The curves end to end as one, on \[0,1\] with equal parameter intervals: each raised to
    /// the highest degree, its weights scaled so that they agree at the joints (a rational
    /// curve is unchanged by a common factor), joined by knots of full multiplicity (the basis
    /// is C⁰ there). Consecutive curves must meet (to 1e-10 of their size) with the same
    /// tangent direction (to 1e-9): a model on the curve then imposes the slope continuity.
    pub fn join(parts: &[PlaneCurve]) -> Result<Self, SplineError> {
        let q = parts.iter().map(|c| c.degree).max().ok_or_else(|| SplineError::Degree("no curve to join".into()))?;
        let parts: Vec<PlaneCurve> = parts.iter().map(|c| c.refined(q, 1)).collect::<Result<_, _>>()?;
        let size = parts.iter().map(PlaneCurve::size).fold(0.0f64, f64::max);
        let n = parts.len() as f64;
        let (mut pts, mut weights, mut knots) = (Vec::new(), Vec::new(), vec![0.0; q + 1]);
        for (k, c) in parts.iter().enumerate() {
            let scale = match weights.last() {
                None => 1.0,
                Some(w) => {
                    let (end, start): ([f64; 2], [f64; 2]) = (*pts.last().expect("with a weight"), c.pts[0]);
                    let gap = (end[0] - start[0]).hypot(end[1] - start[1]);
                    if gap > 1e-10 * size {
                        return Err(SplineError::Knots(format!(
                            "curve {k} starts {gap:e} away from the end of curve {}",
                            k - 1
                        )));
                    }
                    let prev = &parts[k - 1];
                    let m = prev.pts.len();
                    let (t0, t1) = (sub(prev.pts[m - 1], prev.pts[m - 2]), sub(c.pts[1], c.pts[0]));
                    let cross = (t0[0] * t1[1] - t0[1] * t1[0]) / (t0[0].hypot(t0[1]) * t1[0].hypot(t1[1]));
                    if cross.abs() > 1e-9 || t0[0] * t1[0] + t0[1] * t1[1] <= 0.0 {
                        return Err(SplineError::Knots(format!(
                            "curves {} and {k} meet at an angle (sin = {cross:e})",
                            k - 1
                        )));
                    }
                    w / c.weights[0]
                }
            };
            let skip = usize::from(k > 0);
            pts.extend(c.pts.iter().skip(skip));
            weights.extend(c.weights.iter().skip(skip).map(|w| w * scale));
            let (a, span) = (k as f64 / n, 1.0 / n);
            let inner = c.knots.iter().filter(|&&t| t > 0.0 && t < 1.0).map(|t| a + span * t);
            knots.extend(inner);
            if k + 1 < parts.len() {
                knots.extend(std::iter::repeat_n(a + span, q));
            }
        }
        knots.extend(std::iter::repeat_n(1.0, q + 1));
        Ok(PlaneCurve { degree: q, knots, pts, weights })
    }

    /// Distinct knot values, 0..=1.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b = self.knots.clone();
        b.dedup();
        b
    }

    /// The same curve with degree `degree` (≥ its own) and every span cut into `per_span`
    /// equal elements by single knots: the refined space contains the curve exactly, so its
    /// rational basis represents the geometry and its rigid motions.
    pub fn refined(&self, degree: usize, per_span: usize) -> Result<Self, SplineError> {
        if degree < self.degree || per_span == 0 {
            return Err(SplineError::Degree(format!(
                "refinement to degree {degree} (curve degree {}) with {per_span} elements per span",
                self.degree
            )));
        }
        let bps = self.breakpoints();
        let inserts: Vec<f64> = bps
            .windows(2)
            .flat_map(|w| (1..per_span).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / per_span as f64))
            .collect();
        let homogeneous: Vec<f64> =
            self.pts.iter().zip(&self.weights).flat_map(|(p, w)| [w * p[0], w * p[1], *w]).collect();
        let (degree, knots, h) =
            refine_curve(self.degree, self.knots.clone(), 3, homogeneous, degree - self.degree, &inserts)?;
        let pts = h.chunks_exact(3).map(|c| [c[0] / c[2], c[1] / c[2]]).collect();
        let weights = h.chunks_exact(3).map(|c| c[2]).collect();
        Ok(Self { degree, knots, pts, weights })
    }

    /// The non-rational basis of the knot vector.
    pub fn basis(&self) -> Result<BsplineBasis, SplineError> {
        BsplineBasis::open(self.degree, self.knots.clone())
    }

    /// The rational basis `R_i = w_i N_i / Σ w_j N_j` of element `element` of `basis` (this
    /// curve's [`PlaneCurve::basis`]) at s, with two derivatives (quotient rule).
    pub fn rational(&self, basis: &BsplineBasis, element: usize, s: f64, out: &mut RationalValues) {
        let v = basis.eval_in_element(element, s, 2);
        let first = v.indices[0];
        let w = &self.weights[first..first + v.indices.len()];
        let sums: [f64; 3] = std::array::from_fn(|k| v.ders[k].iter().zip(w).map(|(n, w)| n * w).sum());
        let [r0, r1, r2] = &mut out.ders;
        *r0 = v.ders[0].iter().zip(w).map(|(n, w)| n * w / sums[0]).collect();
        *r1 = (0..w.len()).map(|i| (v.ders[1][i] * w[i] - r0[i] * sums[1]) / sums[0]).collect();
        *r2 = (0..w.len()).map(|i| (v.ders[2][i] * w[i] - 2.0 * r1[i] * sums[1] - r0[i] * sums[2]) / sums[0]).collect();
        out.first = first;
    }

    /// The point and derivatives from the rational basis values of [`PlaneCurve::rational`].
    pub fn point(&self, r: &RationalValues) -> CurvePoint {
        let sum = |k: usize| {
            r.ders[k].iter().enumerate().fold(Vector2::zeros(), |acc, (i, c)| {
                let p = self.pts[r.first + i];
                acc + *c * Vector2::new(p[0], p[1])
            })
        };
        CurvePoint { x: sum(0), d1: sum(1), d2: sum(2) }
    }
}

/// `a − b` of two points of the plane.
pub(crate) fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
