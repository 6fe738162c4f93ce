//! h- and p-refinement of NURBS surfaces: knot insertion (Boehm's single insertion, the r = 1
//! case of Piegl & Tiller A5.1, repeated) and degree elevation by Bezier decomposition.
//!
//! Both operations are linear in the control points with coefficients that depend on one
//! direction's knots only, so a surface is treated as a curve along `dir` whose "points" are
//! whole rows of homogeneous control points (w x, w y, w z, w) of the other direction.

use nalgebra::DMatrix;

use super::basis::{domain_breakpoints, find_span};
use super::{NurbsSurface, SplineError};

/// A B-spline curve with `dim`-dimensional control points stored flat (point k at k*dim..).
#[derive(Clone, Debug)]
struct FlatCurve {
    degree: usize,
    knots: Vec<f64>,
    dim: usize,
    pts: Vec<f64>,
}

impl FlatCurve {
    fn n(&self) -> usize {
        self.pts.len() / self.dim
    }

    fn multiplicity(&self, u: f64) -> usize {
        self.knots.iter().filter(|&&t| t == u).count()
    }

    /// Distinct interior knots with their multiplicities.
    fn interior_knots(&self) -> Vec<(f64, usize)> {
        let bps = domain_breakpoints(&self.knots, self.degree);
        bps[1..bps.len() - 1].iter().map(|&u| (u, self.multiplicity(u))).collect()
    }

    /// Insert u once (a < u < b): Q_i = α_i P_i + (1 − α_i) P_{i−1} on the p affected points.
    fn insert_once(&mut self, u: f64) {
        let (p, d, n) = (self.degree, self.dim, self.n());
        let s = find_span(&self.knots, p, u);
        let mut q = vec![0.0; (n + 1) * d];
        for i in 0..=n {
            let dst = &mut q[i * d..(i + 1) * d];
            if i + p <= s {
                dst.copy_from_slice(&self.pts[i * d..(i + 1) * d]);
            } else if i > s {
                dst.copy_from_slice(&self.pts[(i - 1) * d..i * d]);
            } else {
                // t_{i+p} > u >= t_i here because span s is non-empty, so no division by zero.
                let alpha = (u - self.knots[i]) / (self.knots[i + p] - self.knots[i]);
                for c in 0..d {
                    dst[c] = alpha * self.pts[i * d + c] + (1.0 - alpha) * self.pts[(i - 1) * d + c];
                }
            }
        }
        self.pts = q;
        self.knots.insert(s + 1, u);
    }

    /// Raise the degree by t: split into Bezier pieces, elevate each, then remove the surplus
    /// knots again (see [`remove_surplus_knots`]).
    fn elevate(&self, t: usize) -> Result<FlatCurve, SplineError> {
        let (p, d) = (self.degree, self.dim);
        let q = p + t;
        let interior = self.interior_knots();
        let mut bez = self.clone();
        for &(u, m) in &interior {
            for _ in m..p {
                bez.insert_once(u);
            }
        }
        let nseg = interior.len() + 1;
        let coef = elevation_coefficients(p, t);
        let mut pts = vec![0.0; (nseg * q + 1) * d];
        for seg in 0..nseg {
            // A piece's first point is the previous piece's last one: write it only once.
            for (i, row) in coef.iter().enumerate().skip(usize::from(seg > 0)) {
                let dst = (seg * q + i) * d;
                for (j, &c) in row.iter().enumerate() {
                    let src = (seg * p + j) * d;
                    for k in 0..d {
                        pts[dst + k] += c * bez.pts[src + k];
                    }
                }
            }
        }
        let (a, b) = (self.knots[0], self.knots[self.knots.len() - 1]);
        let target = clamped_knots(q, a, b, interior.iter().map(|&(u, m)| (u, m + t)));
        let bez_knots = clamped_knots(q, a, b, interior.iter().map(|&(u, _)| (u, q)));
        let bez_curve = FlatCurve { degree: q, knots: bez_knots, dim: d, pts };
        remove_surplus_knots(&bez_curve, target)
    }
}

/// Degree-elevation coefficients of one Bezier piece: row i (0..=p+t) holds the weights of the
/// p+1 original points, C(p,j) C(t,i−j) / C(p+t,i).
fn elevation_coefficients(p: usize, t: usize) -> Vec<Vec<f64>> {
    (0..=p + t)
        .map(|i| {
            (0..=p)
                .map(
                    |j| {
                        if j > i || i - j > t {
                            0.0
                        } else {
                            binomial(p, j) * binomial(t, i - j) / binomial(p + t, i)
                        }
                    },
                )
                .collect()
        })
        .collect()
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Clamped knot vector of degree q on [a, b] with the given interior knots and multiplicities.
fn clamped_knots(q: usize, a: f64, b: f64, interior: impl Iterator<Item = (f64, usize)>) -> Vec<f64> {
    let mut k = vec![a; q + 1];
    for (u, m) in interior {
        k.extend(std::iter::repeat_n(u, m));
    }
    k.extend(std::iter::repeat_n(b, q + 1));
    k
}

/// Express a curve known to lie in the coarser space of `target` (a subset of its knots) in
/// that space. Knot insertion from `target` to the curve's knots is a linear map T (built by
/// inserting into the identity); solving T P = Q in the least-squares sense recovers P exactly up
/// to rounding, because Q is in the range of T and T (a knot-insertion matrix) is well
/// conditioned. This replaces the element-by-element knot removal of A5.8 with one small solve
/// shared by all rows of the surface.
fn remove_surplus_knots(curve: &FlatCurve, target: Vec<f64>) -> Result<FlatCurve, SplineError> {
    let q = curve.degree;
    let nf = target.len() - q - 1;
    let nb = curve.n();
    if nf == nb {
        return Ok(FlatCurve { knots: target, ..curve.clone() });
    }
    let mut ident = FlatCurve { degree: q, knots: target.clone(), dim: nf, pts: vec![0.0; nf * nf] };
    for i in 0..nf {
        ident.pts[i * nf + i] = 1.0;
    }
    for (u, m) in interior_with_mult(&curve.knots, q) {
        for _ in target.iter().filter(|&&t| t == u).count()..m {
            ident.insert_once(u);
        }
    }
    let t_mat = DMatrix::from_row_slice(nb, nf, &ident.pts);
    let q_mat = DMatrix::from_row_slice(nb, curve.dim, &curve.pts);
    let sol = t_mat.svd(true, true).solve(&q_mat, 1e-13).map_err(|e| SplineError::Elevation(e.to_string()))?;
    let mut pts = vec![0.0; nf * curve.dim];
    for i in 0..nf {
        for k in 0..curve.dim {
            pts[i * curve.dim + k] = sol[(i, k)];
        }
    }
    Ok(FlatCurve { degree: q, knots: target, dim: curve.dim, pts })
}

fn interior_with_mult(knots: &[f64], p: usize) -> Vec<(f64, usize)> {
    let bps = domain_breakpoints(knots, p);
    bps[1..bps.len() - 1].iter().map(|&u| (u, knots.iter().filter(|&&t| t == u).count())).collect()
}

/// Surface as a curve along `dir`: point k = the row of homogeneous points with index k along dir.
fn to_curve(s: &NurbsSurface, dir: usize) -> FlatCurve {
    let other = 1 - dir;
    let (nd, no) = (s.n[dir], s.n[other]);
    let dim = 4 * no;
    let mut pts = vec![0.0; nd * dim];
    for k in 0..nd {
        for l in 0..no {
            let idx = if dir == 0 { k + s.n[0] * l } else { l + s.n[0] * k };
            let (p, w) = (s.points[idx], s.weights[idx]);
            pts[k * dim + 4 * l..k * dim + 4 * l + 4].copy_from_slice(&[w * p[0], w * p[1], w * p[2], w]);
        }
    }
    FlatCurve { degree: s.degree[dir], knots: s.knots[dir].clone(), dim, pts }
}

/// Inverse of [`to_curve`], taking the other direction's data from `s`.
fn from_curve(s: &NurbsSurface, dir: usize, c: FlatCurve) -> NurbsSurface {
    let mut out = s.clone();
    out.degree[dir] = c.degree;
    out.n[dir] = c.n();
    out.knots[dir] = c.knots;
    let len = out.n[0] * out.n[1];
    out.points = vec![[0.0; 3]; len];
    out.weights = vec![0.0; len];
    for k in 0..out.n[dir] {
        for l in 0..out.n[1 - dir] {
            let idx = if dir == 0 { k + out.n[0] * l } else { l + out.n[0] * k };
            let h = &c.pts[k * c.dim + 4 * l..k * c.dim + 4 * l + 4];
            out.points[idx] = [h[0] / h[3], h[1] / h[3], h[2] / h[3]];
            out.weights[idx] = h[3];
        }
    }
    out
}

/// A curve's homogeneous control points `(w x, w y, w)` (flat, `dim` per point) with its degree
/// raised by `elevate` and then each of `inserts` (strictly inside the domain, increasing)
/// inserted once: the same curve in a finer space. Returns the new degree, knots and points.
pub fn refine_curve(
    degree: usize,
    knots: Vec<f64>,
    dim: usize,
    pts: Vec<f64>,
    elevate: usize,
    inserts: &[f64],
) -> Result<(usize, Vec<f64>, Vec<f64>), SplineError> {
    let mut c = FlatCurve { degree, knots, dim, pts };
    if elevate > 0 {
        c = c.elevate(elevate)?;
    }
    for &u in inserts {
        c.insert_once(u);
    }
    Ok((c.degree, c.knots, c.pts))
}

impl NurbsSurface {
    /// h-refinement: insert knot u `times` times in direction dir; the surface is unchanged.
    /// Errors if dir > 1, u is not strictly inside the domain, or the multiplicity would exceed
    /// the degree.
    pub fn insert_knot(&self, dir: usize, u: f64, times: usize) -> Result<Self, SplineError> {
        if dir > 1 {
            return Err(SplineError::Direction(dir));
        }
        let (a, b) = self.domain(dir);
        if !(u > a && u < b) {
            return Err(SplineError::KnotOutsideDomain { u, a, b });
        }
        let mut c = to_curve(self, dir);
        let (existing, degree) = (c.multiplicity(u), self.degree[dir]);
        if existing + times > degree {
            return Err(SplineError::Multiplicity { u, existing, times, degree });
        }
        for _ in 0..times {
            c.insert_once(u);
        }
        Ok(from_curve(self, dir, c))
    }

    /// p-refinement: raise degree in direction dir by `times`; the surface is unchanged and every
    /// interior knot's multiplicity grows by `times` (continuity is kept).
    pub fn elevate_degree(&self, dir: usize, times: usize) -> Result<Self, SplineError> {
        if dir > 1 {
            return Err(SplineError::Direction(dir));
        }
        if times == 0 {
            return Ok(self.clone());
        }
        let c = to_curve(self, dir).elevate(times)?;
        Ok(from_curve(self, dir, c))
    }
}
