//! Mechanical loads: point forces, dead surface loads, follower pressure, edge forces and edge
//! moments. Each adds to the element's energy, residual and tangent (sign: R = internal − external).

use crate::geometry::mesh::{EdgePoint, LocalBasis};
use crate::shell::{SurfaceFrame, V3};
use nalgebra::Matrix3;

/// A load acting at an edge Gauss point.
#[derive(Clone, Debug, PartialEq)]
pub enum EdgeLoad {
    /// Dead force per reference length, N/m.
    Force(V3),
}

/// A moment on a whole edge about a fixed unit axis: `moment` per reference length (N·m/m) times
/// the edge's reference length, conjugate to the rotation about the axis of the edge's *mean*
/// transverse tangent ā = (1/L) ∫ a_across ds (an end that turns as a whole, free to twist and
/// warp). Measuring instead the rotation of every edge fibre makes the work depend on the twist
/// rate across the edge to second order — a boundary term in the highest derivatives whose
/// energy gain does not shrink with the elements beside the edge, so that a twisting boundary
/// layer becomes a spurious instability at a load that falls as the mesh is refined (measured
/// on the cantilever rolled into a circle: 0.938, 0.934, 0.926 of the full-circle moment on 32,
/// 64, 128 elements, a mode of lateral deflection and twist).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeMoment {
    /// Field functions whose across-edge derivative is nonzero on the edge.
    pub functions: Vec<usize>,
    /// ∂ā/∂x_f for each of them: Σ over the edge's Gauss points of (ds/L) N_f,across.
    pub weights: Vec<f64>,
    /// ā of the reference surface.
    pub mean: V3,
    /// Unit axis.
    pub axis: V3,
    /// Unit direction ⊥ axis the rotation is measured from (ā's reference projection).
    pub reference: V3,
    /// Moment per reference length, N·m/m.
    pub moment: f64,
    /// Reference length of the edge, m.
    pub length: f64,
}

impl EdgeMoment {
    /// The mean transverse tangent at local displacements `ul` (of `functions`, `3 a + i`).
    pub fn mean_tangent(&self, ul: &[f64]) -> V3 {
        self.mean + displacement(&self.weights, ul)
    }

    /// Adds the moment's residual and (when given) load stiffness at load factor `scale` to the
    /// local arrays of `functions`; returns its work c·θ (J) with θ ∈ (−π, π], and θ.
    pub fn add(&self, ul: &[f64], scale: f64, residual: &mut [f64], tangent: Option<&mut [f64]>) -> (f64, f64) {
        let c = scale * self.moment * self.length;
        let (theta, g, h) = rotation_about(&self.mean_tangent(ul), &self.axis, &self.reference);
        let w = &self.weights;
        for (k, wk) in w.iter().enumerate() {
            for i in 0..3 {
                residual[3 * k + i] -= c * wk * g[i];
            }
        }
        if let Some(t) = tangent {
            let n3 = 3 * w.len();
            for (k, wk) in w.iter().enumerate() {
                for (l, wl) in w.iter().enumerate() {
                    for i in 0..3 {
                        for j in 0..3 {
                            t[(3 * k + i) * n3 + 3 * l + j] -= c * wk * wl * h[(i, j)];
                        }
                    }
                }
            }
        }
        (c * theta, theta)
    }
}

/// Local displacement `u(θ) = Σ N_I u_I`.
pub fn displacement(n: &[f64], u: &[f64]) -> V3 {
    let mut w = V3::zeros();
    for (k, nk) in n.iter().enumerate() {
        w += *nk * V3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2]);
    }
    w
}

/// Dead force `f` (N) weighted by `n` at local functions: returns the work `f·u` and adds
/// `−scale·N_I f_i` to the residual.
pub fn add_dead(n: &[f64], f: &V3, u: &[f64], scale: f64, residual: &mut [f64]) -> f64 {
    for (k, nk) in n.iter().enumerate() {
        for i in 0..3 {
            residual[3 * k + i] -= scale * nk * f[i];
        }
    }
    scale * f.dot(&displacement(n, u))
}

/// Follower pressure `p` (Pa) along +a₃ at a point of parameter weight `w`: adds the residual
/// `−p N_I ã₃,i w` and the (non-symmetric) load stiffness `−p w N_I ∂ã₃,i/∂u_s` to `tangent`
/// when given. Returns the volume-type potential term `p w ⅓ x·ã₃` (exact work only on closed surfaces).
pub fn add_pressure(
    cur: &SurfaceFrame,
    x: &V3,
    b: &LocalBasis,
    p: f64,
    w: f64,
    residual: &mut [f64],
    tangent: Option<&mut [f64]>,
) -> f64 {
    let [a1, a2] = cur.a;
    let nt = a1.cross(&a2);
    let nloc = b.n.len();
    for k in 0..nloc {
        for i in 0..3 {
            residual[3 * k + i] -= p * w * b.n[k] * nt[i];
        }
    }
    if let Some(t) = tangent {
        let nd = 3 * nloc;
        for s in 0..nd {
            let (js, j) = (s / 3, s % 3);
            let e = unit(j);
            let dnt = b.d[0][js] * e.cross(&a2) + b.d[1][js] * a1.cross(&e);
            for k in 0..nloc {
                for i in 0..3 {
                    t[(3 * k + i) * nd + s] -= p * w * b.n[k] * dnt[i];
                }
            }
        }
    }
    p * w * x.dot(&nt) / 3.0
}

/// A pressure `p` (Pa) on the body that the shell encloses together with the cones from `x0` to
/// its edges, at a point of parameter weight `w`: the potential `−p V` with the point's share
/// `V = ⅓ w (x − x0)·(a₁ × a₂)` of the enclosed volume (the cones add nothing: x − x0 lies in
/// them). Its residual and load stiffness are the gradient and Hessian of that potential —
/// exactly symmetric, conservative on an open shell (the cones carry the pressure on its
/// edges: on a tube's free ends the caps' axial force pπR²) and on a closed surface the same
/// as [`add_pressure`] once assembled. Adds the residual and (given) the tangent; returns the
/// work `p V` (J).
#[allow(clippy::too_many_arguments)]
pub fn add_closed_pressure(
    cur: &SurfaceFrame,
    x: &V3,
    x0: &V3,
    b: &LocalBasis,
    p: f64,
    w: f64,
    residual: &mut [f64],
    tangent: Option<&mut [f64]>,
) -> f64 {
    let [a1, a2] = cur.a;
    let y = x - x0;
    let s = -p * w / 3.0;
    // Gradient of the triple product [y, a₁, a₂] in (y, a₁, a₂).
    let grad = [a1.cross(&a2), a2.cross(&y), y.cross(&a1)];
    let coeffs = |k: usize| [b.n[k], b.d[0][k], b.d[1][k]];
    let nloc = b.n.len();
    for k in 0..nloc {
        let c = coeffs(k);
        for i in 0..3 {
            residual[3 * k + i] += s * (c[0] * grad[0][i] + c[1] * grad[1][i] + c[2] * grad[2][i]);
        }
    }
    if let Some(t) = tangent {
        // Hessian blocks: ∂²/∂yᵢ∂a₁ⱼ = ε_ijk a₂ₖ, ∂²/∂yᵢ∂a₂ₖ = ε_ijk a₁ⱼ, ∂²/∂a₁ⱼ∂a₂ₖ = ε_ijk yᵢ.
        let vecs = [[V3::zeros(), a2, -a1], [-a2, V3::zeros(), y], [a1, -y, V3::zeros()]];
        // H[(a,i)(b,j)] = Σ_k ε_ijk v_ab[k] with v_ab the vector of the pair (a, b) above.
        let h = |a: usize, i: usize, bb: usize, j: usize| cross_entry(&vecs[a][bb], i, j);
        let nd = 3 * nloc;
        for kk in 0..nloc {
            let ck = coeffs(kk);
            for ll in 0..nloc {
                let cl = coeffs(ll);
                for i in 0..3 {
                    for j in 0..3 {
                        let mut v = 0.0;
                        for a in 0..3 {
                            for bb in 0..3 {
                                v += ck[a] * cl[bb] * h(a, i, bb, j);
                            }
                        }
                        t[(3 * kk + i) * nd + 3 * ll + j] += s * v;
                    }
                }
            }
        }
    }
    p * w * y.dot(&a1.cross(&a2)) / 3.0
}

/// The cone from the current centroid of an edge loop to the edge: the surface that closes an
/// open shell there for a pressure (`closed_by: "edges"`), moving with the edge. Its share of
/// the enclosed volume is `⅓ c·(s A)` with the centroid `c = (1/L)∫x ds`, the edge's vector area
/// `A = ½∫ x × x_t dt` along increasing t and `s` the sign that makes `s A` the cap's outward
/// area (the surface part's reference point is the origin). A cubic of the edge's
/// displacements; its gradient and Hessian are exact.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeClosure {
    /// The field functions on the edge (its first row).
    pub functions: Vec<usize>,
    /// Per edge Gauss point: the functions' values and derivatives along t (same order as
    /// `functions`), the reference position and tangent x_t, the Gauss weight in t and the
    /// reference length element ds.
    pub points: Vec<ClosurePoint>,
    /// Reference length of the edge, m.
    pub length: f64,
    /// +1 or −1: `s A` is the cap's area vector pointing out of the body.
    pub sign: f64,
}

/// One Gauss point of an [`EdgeClosure`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClosurePoint {
    /// N_I of the closure's functions.
    pub n: Vec<f64>,
    /// dN_I/dt.
    pub t: Vec<f64>,
    /// Reference position and its t-derivative.
    pub x: V3,
    pub xt: V3,
    /// Gauss weight in t and reference length weight (ds).
    pub wt: f64,
    pub ds: f64,
}

impl EdgeClosure {
    /// Adds `−p ∂V_e/∂u` to `residual` and (given) `−p ∂²V_e/∂u²` to `tangent` (3n × 3n,
    /// row-major) at the local displacements `ul` (of `functions`, `3a + i`), `p` the pressure
    /// times the load factor; returns the work `p V_e` (J).
    pub fn add(&self, ul: &[f64], p: f64, residual: &mut [f64], tangent: Option<&mut [f64]>) -> f64 {
        let n = self.functions.len();
        let u = |a: usize| V3::new(ul[3 * a], ul[3 * a + 1], ul[3 * a + 2]);
        let cur: Vec<(V3, V3)> = self
            .points
            .iter()
            .map(|q| ((0..n).fold(q.x, |x, a| x + u(a) * q.n[a]), (0..n).fold(q.xt, |x, a| x + u(a) * q.t[a])))
            .collect();
        // ĉ_a = (1/L) ∫ N_a ds: the centroid's weight of function a.
        let chat: Vec<f64> =
            (0..n).map(|a| self.points.iter().map(|q| q.ds * q.n[a]).sum::<f64>() / self.length).collect();
        let c = cur.iter().zip(&self.points).fold(V3::zeros(), |c, ((x, _), q)| c + x * (q.ds / self.length));
        let area = cur.iter().zip(&self.points).fold(V3::zeros(), |a, ((x, xt), q)| a + x.cross(xt) * (0.5 * q.wt));
        let s = -p * self.sign / 3.0;
        for a in 0..n {
            let mut g = area * chat[a];
            for ((x, xt), q) in cur.iter().zip(&self.points) {
                g += (xt.cross(&c) * q.n[a] + c.cross(x) * q.t[a]) * (0.5 * q.wt);
            }
            (0..3).for_each(|i| residual[3 * a + i] += s * g[i]);
        }
        if let Some(k) = tangent {
            let nd = 3 * n;
            // M_b = ∂A/∂u_b = ½ Σ wt (−N_b [x_t]× + T_b [x]×).
            let m: Vec<Matrix3<f64>> = (0..n)
                .map(|b| {
                    cur.iter().zip(&self.points).fold(Matrix3::zeros(), |m, ((x, xt), q)| {
                        m + (x.cross_matrix() * q.t[b] - xt.cross_matrix() * q.n[b]) * (0.5 * q.wt)
                    })
                })
                .collect();
            let yx = c.cross_matrix();
            for a in 0..n {
                for b in 0..n {
                    // ĉ_a ∂A/∂u_b, Mₐᵀ ∂c/∂u_b, and Mₐᵀ's own dependence on x, x_t.
                    let mut h = m[b] * chat[a] + m[a].transpose() * chat[b];
                    for q in &self.points {
                        h += yx * ((q.t[a] * q.n[b] - q.n[a] * q.t[b]) * 0.5 * q.wt);
                    }
                    for i in 0..3 {
                        for j in 0..3 {
                            k[(3 * a + i) * nd + 3 * b + j] += s * h[(i, j)];
                        }
                    }
                }
            }
        }
        p * self.sign * c.dot(&area) / 3.0
    }
}

/// `Σ_k ε_ijk v_k`.
fn cross_entry(v: &V3, i: usize, j: usize) -> f64 {
    (0..3).map(|k| levi_civita(i, j, k) * v[k]).sum()
}

fn levi_civita(i: usize, j: usize, k: usize) -> f64 {
    match (i, j, k) {
        (0, 1, 2) | (1, 2, 0) | (2, 0, 1) => 1.0,
        (0, 2, 1) | (2, 1, 0) | (1, 0, 2) => -1.0,
        _ => 0.0,
    }
}

/// [`add_pressure`] as a function of the position and base vectors `z = (x, a₁, a₂)` (index
/// `3b + i`), for a model that contracts it with its own unknowns: the residual's gradient
/// `−p w ã₃` on x, and the symmetric part of the load stiffness `−p w δx·(δa₁×a₂ + a₁×δa₂)`
/// (exact where the pressure has a potential: closed surfaces and edges that do not move,
/// where the antisymmetric part integrates to zero). Returns the gradient, the 9×9 Hessian and
/// the volume-type work `p w ⅓ x·ã₃` (J).
pub fn pressure_terms(cur: &SurfaceFrame, x: &V3, p: f64, w: f64) -> ([f64; 9], [[f64; 9]; 9], f64) {
    let [a1, a2] = cur.a;
    let nt = a1.cross(&a2);
    let mut g = [0.0; 9];
    (0..3).for_each(|i| g[i] = -p * w * nt[i]);
    let mut h = [[0.0; 9]; 9];
    for j in 0..3 {
        let e = unit(j);
        let (d1, d2) = (e.cross(&a2), a1.cross(&e));
        for i in 0..3 {
            // Half of the bilinear form on each side: the contraction sums both orders.
            h[i][3 + j] = -0.5 * p * w * d1[i];
            h[3 + j][i] = h[i][3 + j];
            h[i][6 + j] = -0.5 * p * w * d2[i];
            h[6 + j][i] = h[i][6 + j];
        }
    }
    (g, h, p * w * x.dot(&nt) / 3.0)
}

fn unit(i: usize) -> V3 {
    let mut e = V3::zeros();
    e[i] = 1.0;
    e
}

/// Rotation angle (rad) of `a` about unit `axis` from unit `reference` (both ⟂ axis), its gradient
/// `∂θ/∂a = d×p/|p|²` and Hessian `[d]×/|p|² − 2 (d×p) pᵀ/|p|⁴` with `p` the part of `a` ⟂ axis.
pub fn rotation_about(a: &V3, axis: &V3, reference: &V3) -> (f64, V3, Matrix3<f64>) {
    let p = a - axis * axis.dot(a);
    let p2 = p.norm_squared();
    let g = axis.cross(&p) / p2;
    let theta = axis.dot(&reference.cross(&p)).atan2(reference.dot(&p));
    let h = axis.cross_matrix() / p2 - 2.0 * (axis.cross(&p)) * p.transpose() / (p2 * p2);
    (theta, g, h)
}

/// Adds an edge load at an edge point; `scale` is the load factor. Returns the work done (J),
/// the negative of the load potential.
pub fn add_edge(pt: &EdgePoint, load: &EdgeLoad, u: &[f64], scale: f64, residual: &mut [f64]) -> f64 {
    match load {
        EdgeLoad::Force(f) => add_dead(&pt.basis.n, f, u, scale * pt.length, residual),
    }
}
