//! Rigid-body motions the supports leave free, counted before any solve.
//!
//! The six rigid motions of the reference surface, three translations `e_k` and three
//! infinitesimal rotations `ω × (X − c)/ℓ` about the centroid `c` of the control net (ℓ its
//! size, so that all six have comparable magnitude), are written in the displacement field's
//! coefficients: a translation is the same vector at every control point (partition of unity),
//! a rotation is `ω × (P_J − c)/ℓ` at each control point `P_J` of the reference surface in the
//! field basis ([`crate::geometry::mesh::Mesh::isoparametric_net`]). A motion m = Σ a_i m_i survives the
//! supports when it satisfies every constraint, each a linear functional of the coefficients:
//! - a prescribed DOF (`DofMap::equation[d] == None`) must be zero,
//! - DOFs tied to one equation (symmetry planes, degenerate edges) must be equal,
//! - a spring holds u(θ)·e_c = Σ_J N_J(θ) u_Jc at its point.
//!
//! With the constraint rows C (one per functional, 6 columns), the free motions are the null
//! space of the 6×6 Gram matrix G = CᵀC; their number is 6 − rank G. The rank uses the
//! eigenvalues of G with the relative threshold λ ≤ 10⁻¹⁰ λ_max: a motion that satisfies the
//! constraints exactly gives λ at round-off (~10⁻¹⁶ λ_max, the rows are exact sums of the same
//! numbers), while a held motion has at least one row with an entry of order one (the
//! columns are scaled to magnitude ≤ 1), λ ≥ 1/(rows) · λ_max ≈ 10⁻⁶ λ_max even for a million
//! constraints.
//!
//! Where the field is not isoparametric (closed directions: a periodic C^{p−1} field cannot
//! carry the circles' C⁰ joints exactly, so rotations are only approximately in the field
//! space) the control points are replaced by the surface at the field's Greville abscissae,
//! `P_J ≈ X(ξ_J)`: Schoenberg's variation-diminishing approximation, second-order accurate,
//! which keeps what the count depends on exactly: a row of control points on a degenerate edge
//! (a pole) maps to that one point, and rows along an open direction share their positions
//! across it. The perturbation of the other entries is O(h²) of entries of order one, far above
//! the threshold, so the count is the exact one unless a constraint holds a motion only by
//! this approximation error (a mechanism the field itself would carry with near-zero
//! stiffness). A C¹ pole's functions ([`crate::geometry::pole`]) carry a motion's value at the
//! pole (Φ₀) and its linear part along the scaled tangent axes (Φ₁, Φ₂: no translation):
//! [`Mesh::affine_coefficients`].

use crate::geometry::mesh::Mesh;
use crate::model::ShellModel;
use crate::shell::dofs::DofMap;
use crate::shell::V3;
use crate::study::{Study, SupportSpec};
use nalgebra::{Matrix3xX, Matrix6, SymmetricEigen, Vector6};

/// Relative eigenvalue threshold of the Gram matrix below which a motion counts as free.
const FREE_THRESHOLD: f64 = 1e-10;

/// The rigid-body motions left free by a model's supports.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidModes {
    /// How many independent rigid motions are free (0 to 6).
    pub count: usize,
    /// Human-readable names ("translation along x", "rotation about z through (0, 0, 0)").
    pub free: Vec<String>,
    /// Whether the rotations are exact in the field (isoparametric) or approximated (see the
    /// module docs).
    pub exact: bool,
}

/// Counts and names the rigid motions of `model` that its supports (and the study's springs)
/// do not hold.
pub fn rigid_body_modes(model: &ShellModel, study: &Study) -> RigidModes {
    let (free, frame, exact) = free_combinations(model, study, &model.config.dofs);
    RigidModes { count: free.len(), free: super::names::describe(&free, frame.centre, frame.size), exact }
}

/// The rigid motions that the DOF map `dofs` on `model`'s mesh (and the study's springs) leave
/// free, each as its value at every DOF (`3 I + i`, field function I): a basis of them, of
/// magnitude ≤ 1 at every DOF. For the stability classes of a symmetry-reduced model, whose
/// DOF maps hold other components than the model's own (`model::symmetry`).
pub fn free_motions(model: &ShellModel, study: &Study, dofs: &DofMap) -> Vec<Vec<f64>> {
    let (free, frame, _) = free_combinations(model, study, dofs);
    let net = net_of(&model.mesh).0;
    free.iter()
        .map(|a| (0..3 * net.len()).map(|d| Vector6::from(frame.row(net[d / 3], d % 3)).dot(a)).collect())
        .collect()
}

/// The control net the motions are written on (each function's coefficients of X and of 1),
/// and whether it is exact (see the module docs).
fn net_of(mesh: &Mesh) -> (Vec<(V3, f64)>, bool) {
    match mesh.isoparametric_net() {
        Some(n) => (n.into_iter().map(|x| (x, 1.0)).collect(), true),
        None => (mesh.affine_coefficients(&greville_net(mesh)), false),
    }
}

/// The free combinations of the six motions under `dofs` and the springs, the frame they are
/// written in, and whether the net is exact.
fn free_combinations(model: &ShellModel, study: &Study, dofs: &DofMap) -> (Vec<Vector6<f64>>, Frame, bool) {
    let (net, exact) = net_of(&model.mesh);
    let frame = Frame::of(&net);
    let g = gram(model, study, dofs, &net, &frame);
    let eig = SymmetricEigen::new(g);
    let max = eig.eigenvalues.iter().fold(0.0_f64, |a, b| a.max(*b));
    let free = (0..6)
        .filter(|&i| eig.eigenvalues[i] <= FREE_THRESHOLD * max)
        .map(|i| eig.eigenvectors.column(i).into_owned())
        .collect();
    (free, frame, exact)
}

/// Centre and size of a control net: the rotation columns are `ω × (P − c)/ℓ`.
struct Frame {
    centre: V3,
    size: f64,
}

impl Frame {
    fn of(net: &[(V3, f64)]) -> Self {
        let points: Vec<V3> = net.iter().filter(|(_, t)| *t == 1.0).map(|(x, _)| *x).collect();
        let centre = points.iter().fold(V3::zeros(), |a, p| a + p) / points.len().max(1) as f64;
        let size = points.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
        Frame { centre, size: if size > 0.0 { size } else { 1.0 } }
    }

    /// The six motions' coefficients, component `i`, on a function with the coefficients `x`
    /// of the position and `t` of the constant (a control point: its position and 1).
    fn row(&self, (x, t): (V3, f64), i: usize) -> [f64; 6] {
        let r = (x - self.centre * t) / self.size;
        let mut out = [0.0; 6];
        out[i] = t;
        for k in 0..3 {
            let mut w = V3::zeros();
            w[k] = 1.0;
            out[3 + k] = w.cross(&r)[i];
        }
        out
    }
}

/// G = Σ c cᵀ over the constraint rows c.
fn gram(model: &ShellModel, study: &Study, dofs: &DofMap, net: &[(V3, f64)], frame: &Frame) -> Matrix6<f64> {
    let value = |d: usize| Vector6::from(frame.row(net[d / 3], d % 3));
    let mut g = Matrix6::zeros();
    let mut add = |c: Vector6<f64>| g += c * c.transpose();
    let mut first_of_equation: Vec<Option<usize>> = vec![None; dofs.n_equations];
    let linked = |d: usize| dofs.links.iter().any(|l| l.dof == d);
    for (d, eq) in dofs.equation.iter().enumerate() {
        match eq {
            None if linked(d) => {}
            None => add(value(d)),
            Some(e) => match first_of_equation[*e] {
                None => first_of_equation[*e] = Some(d),
                Some(d0) => add(value(d) - value(d0)),
            },
        }
    }
    // A point support's linked DOF equals the combination of its terms' equations.
    for l in &dofs.links {
        let terms = l.terms.iter().map(|&(e, f)| value(first_of_equation[e].expect("an equation has a DOF")) * f);
        add(value(l.dof) - terms.sum::<Vector6<f64>>());
    }
    for s in &study.supports {
        if let SupportSpec::Spring { at, components, .. } = s {
            let uv = study.points[at].uv;
            let (functions, basis) = model.mesh.basis_in(model.mesh.cell_of(uv), uv);
            for c in components {
                let row = functions
                    .iter()
                    .zip(&basis.n)
                    .fold(Vector6::zeros(), |acc, (f, n)| acc + Vector6::from(frame.row(net[*f], c.index())) * *n);
                add(row);
            }
        }
    }
    g
}

/// The reference surface at the field's Greville abscissae, index `i + n_u j` (the control
/// points of Schoenberg's approximation of the geometry in the field basis).
fn greville_net(mesh: &Mesh) -> Vec<V3> {
    let [gu, gv] = [mesh.bases[0].greville(), mesh.bases[1].greville()];
    let [mu, mv] =
        [(0, gu), (1, gv)].map(|(d, g)| g.iter().map(|t| mesh.patch.parameter_map(d, *t)).collect::<Vec<_>>());
    mv.iter().flat_map(|v| mu.iter().map(move |u| mesh.patch.surface.eval(u[0], v[0]))).collect()
}

/// The translation (rows 0–2) and rotation (rows 3–5) parts of a set of motions, as 3×k.
pub(super) fn parts(free: &[Vector6<f64>]) -> (Matrix3xX<f64>, Matrix3xX<f64>) {
    let t = Matrix3xX::from_fn(free.len(), |i, j| free[j][i]);
    let r = Matrix3xX::from_fn(free.len(), |i, j| free[j][3 + i]);
    (t, r)
}
