//! C¹ poles of the displacement field: where an edge u = 0 or u = 1 of a patch closed in v
//! collapses to one point (a cap's pole, a disc's centre), the field's first two rows of
//! functions there are replaced by three (polar splines, after Toshniwal et al. 2017).
//!
//! Near the pole the field is `u = Σ_j N_0j u_0j + Σ_j N_1j u_1j + …` (row 0 on the pole, row 1
//! next to it). It is continuous there when every `u_0j` is one `u₀`, and differentiable (C¹,
//! which a Kirchhoff–Love shell's bending energy needs: a kink at a point is a cone of
//! unbounded curvature) exactly when the offsets of row 1 are one linear map `G` of the
//! tangent plane applied to the row's positions, `u_1j − u₀ = G P_j`. (The s-derivative at the
//! pole is `Σ_j ∂_s N_1j (u_1j − u₀)` and that of the geometry `Σ_j ∂_s N_1j P_j`, the
//! `∂_s N_1j(0, v)` being independent functions of v.) Three scalar functions span that:
//! `Φ₀ = Σ_j (N_0j + N_1j)` carries `u₀`, and `Φ_k = Σ_j (P_j·e_k/ρ) N_1j` (k = 1, 2, the
//! tangent axes) carry `ρ G e_k`, both in metres (ρ = max |P_j|).
//!
//! The positions `P_j` are the reference surface's row-1 offsets in the field basis. A closed
//! direction's field is a periodic polynomial B-spline, which carries the circle's tangent
//! `∂_u X(pole, v)` (cos and sin of the azimuth 2πv) only approximately, so `P_j` is its
//! least-squares fit (relative error O(h^{p+1}), 1.3e-7 for 64 cubic elements): the field's
//! derivative at the pole is single-valued up to that error, as its rigid rotations are
//! reproduced to it everywhere else in a closed direction.
//! A pole where the tangents do not lie in one plane (a cone's apex) is not smooth: its row is
//! tied C⁰ only (`shell::dofs`).

use crate::geometry::spline::{BasisValues, BsplineBasis};
use crate::geometry::Patch;
use crate::shell::V3;
use nalgebra::{DMatrix, DVector};

/// A C¹ pole of the field.
#[derive(Clone, Debug)]
pub struct Pole {
    /// The end of u it closes: 0 (u = 0) or 1 (u = 1).
    pub end: usize,
    /// Its field functions Φ₀, Φ₁, Φ₂.
    pub functions: [usize; 3],
    /// Reference position of the pole, m.
    pub position: V3,
    /// The tangent axes times ρ, m: the reference position's coefficients on Φ₁ and Φ₂.
    pub axes: [V3; 2],
    /// Weights of each row-1 function (index j along v) in Φ₁ and Φ₂.
    pub ring: Vec<[f64; 2]>,
}

impl Pole {
    /// The tensor rows (along u) the pole replaces: `[on the pole, next to it]`.
    pub fn rows(&self, nu: usize) -> [usize; 2] {
        if self.end == 0 {
            [0, 1]
        } else {
            [nu - 1, nu - 2]
        }
    }

    /// Weights of tensor function (row `i`, column `j`) in Φ₀, Φ₁, Φ₂, or None when it is not
    /// one of the pole's rows.
    pub fn weights(&self, nu: usize, i: usize, j: usize) -> Option<[f64; 3]> {
        let [on, next] = self.rows(nu);
        if i == on {
            Some([1.0, 0.0, 0.0])
        } else if i == next {
            Some([1.0, self.ring[j][0], self.ring[j][1]])
        } else {
            None
        }
    }
}

/// The geometry of a smooth pole at the end `end` of u, before its functions are numbered:
/// None when that edge is not a single point or the surface is not smooth there.
///
/// `bases`/`u_values` are the field's bases and its 1-D u-basis (rational where the field is)
/// evaluated at the end, `v_values` evaluates the v-basis at a parameter.
pub fn smooth_pole(
    patch: &Patch,
    bases: &[BsplineBasis; 2],
    end: usize,
    u_values: &BasisValues,
    v_values: &dyn Fn(f64) -> BasisValues,
) -> Option<Pole> {
    let u_end = end as f64;
    let size = patch.eval_derivs(0.5, 0.5).xu.norm();
    let samples = tangent_samples(bases, v_values);
    let position = patch.eval(u_end, 0.0);
    if samples.iter().any(|(v, _)| (patch.eval(u_end, *v) - position).norm() > 1e-12 * size) {
        return None;
    }
    let tangents: Vec<V3> = samples.iter().map(|(v, _)| patch.eval_derivs(u_end, *v).xu).collect();
    let [e1, e2] = tangent_axes(&tangents)?;
    // ∂_u N_1j(end, v) = c M_j(v): the row-1 function's u-derivative at the end.
    let nu = bases[0].n_functions();
    let next = if end == 0 { 1 } else { nu - 2 };
    let c = u_values.indices.iter().position(|&i| i == next).map(|k| u_values.ders[1][k])?;
    let nv = bases[1].n_functions();
    let fit = least_squares(nv, &samples, &tangents, [e1, e2])?;
    let offsets: Vec<[f64; 2]> = fit.iter().map(|y| [y[0] / c, y[1] / c]).collect();
    let rho = offsets.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
    if rho <= 0.0 {
        return None;
    }
    Some(Pole {
        end,
        functions: [usize::MAX; 3],
        position,
        axes: [e1 * rho, e2 * rho],
        ring: offsets.iter().map(|p| [p[0] / rho, p[1] / rho]).collect(),
    })
}

/// Parameters v (p + 1 Gauss points per v-span of the field) with the v-basis there.
fn tangent_samples(bases: &[BsplineBasis; 2], v_values: &dyn Fn(f64) -> BasisValues) -> Vec<(f64, BasisValues)> {
    let p = bases[1].degree();
    let brk = bases[1].breakpoints();
    brk.windows(2)
        .flat_map(|w| crate::geometry::quadrature::gauss_legendre(p + 1, w[0], w[1]))
        .map(|(v, _)| (v, v_values(v)))
        .collect()
}

/// Orthonormal axes of the plane the tangents `t` lie in, or None when they do not lie in one
/// plane (to 10⁻⁸ of their size) or do not span one.
fn tangent_axes(t: &[V3]) -> Option<[V3; 2]> {
    let first = t.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
    let e1 = first.try_normalize(0.0)?;
    let across = t.iter().map(|x| e1.cross(x)).max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
    if across.norm() <= 1e-8 * first.norm() {
        return None;
    }
    let n = across.normalize();
    if t.iter().any(|x| x.dot(&n).abs() > 1e-8 * first.norm()) {
        return None;
    }
    Some([e1, n.cross(&e1)])
}

/// The coefficients Y_j (one 2-vector per v-function) of the least-squares fit
/// `Σ_j M_j(v) Y_j ≈ (t(v)·e₁, t(v)·e₂)` over the samples.
fn least_squares(nv: usize, samples: &[(f64, BasisValues)], tangents: &[V3], axes: [V3; 2]) -> Option<Vec<[f64; 2]>> {
    let mut normal = DMatrix::<f64>::zeros(nv, nv);
    let mut rhs = [DVector::<f64>::zeros(nv), DVector::<f64>::zeros(nv)];
    for ((_, b), t) in samples.iter().zip(tangents) {
        for (a, &ia) in b.indices.iter().enumerate() {
            for (k, &ib) in b.indices.iter().enumerate() {
                normal[(ia, ib)] += b.ders[0][a] * b.ders[0][k];
            }
            for (r, e) in rhs.iter_mut().zip(&axes) {
                r[ia] += b.ders[0][a] * t.dot(e);
            }
        }
    }
    let chol = normal.cholesky()?;
    let [y1, y2] = rhs.map(|r| chol.solve(&r));
    Some((0..nv).map(|j| [y1[j], y2[j]]).collect())
}
