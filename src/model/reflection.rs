//! Reflections of a patch model's reference surface, and the bases of a critical
//! eigenspace they single out.
//!
//! At a multiple crossing the eigen solver returns an arbitrary basis of the critical
//! eigenspace. Where the discrete problem has a symmetry that maps the eigenspace onto itself
//! but does not fix each of its vectors (a disc's pair cos nθ, sin nθ under the reflection
//! θ → −θ), the branches the discrete problem has leave along that symmetry's even and odd
//! modes: a branch started along any other combination lies on no branch of the discrete
//! problem (the mesh breaks the continuous rotation), and its path drifts. The candidates are
//! the flips of the parameter domain (u → 1 − u, v → 1 − v, both, and u ↔ v on a square
//! domain) that an isometry x ↦ S x + t of space realizes on the reference surface, keeping the
//! shell's upper side (S n(θ) = n(F θ)). Whether the problem (supports, loads, stimuli) shares
//! the symmetry is checked where it matters, on the eigenspace itself: the matrix of the
//! mirror on the modes must be an involution there.

use super::ShellModel;
use crate::shell::V3;
use nalgebra::{DMatrix, Matrix3};

/// A flip of the parameter domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flip {
    /// u → 1 − u.
    U,
    /// v → 1 − v.
    V,
    /// Both.
    UV,
    /// u ↔ v.
    Swap,
}

impl Flip {
    /// The flip as the study's parameters read it.
    pub fn name(self) -> &'static str {
        match self {
            Flip::U => "u → 1 − u",
            Flip::V => "v → 1 − v",
            Flip::UV => "(u, v) → (1 − u, 1 − v)",
            Flip::Swap => "u ↔ v",
        }
    }

    /// The image of parameters `uv` on the domain with these `ends` along u and v.
    fn image(self, [a, b]: [f64; 2], [u, v]: [(f64, f64); 2]) -> [f64; 2] {
        match self {
            Flip::U => [u.0 + u.1 - a, b],
            Flip::V => [a, v.0 + v.1 - b],
            Flip::UV => [u.0 + u.1 - a, v.0 + v.1 - b],
            Flip::Swap => [b, a],
        }
    }
}

/// An isometric involution of the reference surface: the parameter flip and the linear part S
/// of the map of space that realizes it (displacements transform by S).
#[derive(Clone, Debug)]
pub struct Reflection {
    /// The parameter flip.
    pub flip: Flip,
    /// Linear part S of x ↦ S x + t (orthogonal).
    pub linear: Matrix3<f64>,
}

/// Largest deviation (relative to the model's size) of the fitted isometry on the surface's
/// Gauss points for a flip to count as a symmetry: far above the round-off of the fit, far
/// below any real asymmetry of a mesh.
const ISOMETRY_TOLERANCE: f64 = 1e-9;

impl ShellModel {
    /// The reflections of the reference surface (with its imperfection) onto itself, in the
    /// order of [`Flip`]'s variants.
    pub fn reflections(&self) -> Vec<Reflection> {
        let [u, v] = self.domain_ends();
        let square = u == v;
        let candidates = [Flip::U, Flip::V, Flip::UV, Flip::Swap].into_iter().filter(|f| *f != Flip::Swap || square);
        candidates
            .filter_map(|f| self.isometry(|uv| f.image(uv, [u, v])).map(|linear| Reflection { flip: f, linear }))
            .collect()
    }

    /// The parameter domain's ends along u and along v.
    fn domain_ends(&self) -> [(f64, f64); 2] {
        [0, 1].map(|d| {
            let b = self.mesh.bases[d].breakpoints();
            (b[0], *b.last().expect("breakpoints"))
        })
    }

    /// The linear part of the isometry that maps each Gauss point θ and its unit normal to
    /// F(θ) and the normal there, if one does (orthogonal Procrustes on the points and the
    /// points one size along their normals).
    fn isometry(&self, f: impl Fn([f64; 2]) -> [f64; 2]) -> Option<Matrix3<f64>> {
        let size = self.size();
        let pairs: Vec<(V3, V3)> = self
            .mesh
            .points
            .iter()
            .flat_map(|qp| {
                let image = f(qp.uv);
                let y = self.mesh.reference_point(image);
                let frame = self.mesh.reference_frame(image);
                let n = frame.a[0].cross(&frame.a[1]).normalize();
                [(qp.x, y), (qp.x + size * qp.reference.normal, y + size * n)]
            })
            .collect();
        let count = pairs.len() as f64;
        let (cx, cy) = pairs.iter().fold((V3::zeros(), V3::zeros()), |(a, b), (x, y)| (a + x, b + y));
        let (cx, cy) = (cx / count, cy / count);
        let h: Matrix3<f64> = pairs.iter().map(|(x, y)| (y - cy) * (x - cx).transpose()).sum();
        let svd = h.svd(true, true);
        let linear = svd.u? * svd.v_t?;
        let fits = pairs.iter().all(|(x, y)| (linear * (x - cx) + cy - y).norm() <= ISOMETRY_TOLERANCE * size);
        fits.then_some(linear)
    }

    /// The reference model's size, m: the largest extent of its Gauss points.
    fn size(&self) -> f64 {
        let p = &self.mesh.points;
        let (lo, hi) = p.iter().fold((p[0].x, p[0].x), |(lo, hi), q| (lo.inf(&q.x), hi.sup(&q.x)));
        (hi - lo).max()
    }

    /// For full-DOF fields d_k: the matrices C_kl = ∫ d_k(θ)·S d_l(F θ) dA and G_kl =
    /// ∫ d_k·d_l dA (Gauss quadrature of the model). On a space the mirror maps onto itself,
    /// G⁻¹C is the matrix of the mirror there, an involution.
    pub fn reflection_matrices(&self, mirror: &Reflection, fields: &[Vec<f64>]) -> (DMatrix<f64>, DMatrix<f64>) {
        let m = fields.len();
        let refs: Vec<&[f64]> = fields.iter().map(Vec::as_slice).collect();
        let ends = self.domain_ends();
        let (mut c, mut g) = (DMatrix::zeros(m, m), DMatrix::zeros(m, m));
        let (mut here, mut there) = (Vec::with_capacity(m), Vec::with_capacity(m));
        for qp in &self.mesh.points {
            let image = mirror.flip.image(qp.uv, ends);
            here.clear();
            there.clear();
            self.fields_at(qp.uv, &refs, &mut here);
            self.fields_at(image, &refs, &mut there);
            for k in 0..m {
                for l in 0..m {
                    c[(k, l)] += qp.area * here[k].dot(&(mirror.linear * there[l]));
                    g[(k, l)] += qp.area * here[k].dot(&here[l]);
                }
            }
        }
        (c, g)
    }
}

/// Largest deviation of an eigenvalue of the mirror's matrix G⁻¹C from ±1 for the modes' span
/// to count as mapped onto itself.
const INVOLUTION_TOLERANCE: f64 = 1e-6;

/// For the matrices of [`ShellModel::reflection_matrices`]: the coefficients (one vector per
/// mode, G-orthonormal) of the even combinations, then the odd ones, if G⁻¹C is an involution
/// with both parities; None if the span is not mapped onto itself or the mirror fixes it.
pub fn parities(c: &DMatrix<f64>, g: &DMatrix<f64>) -> Option<Vec<Vec<f64>>> {
    let l = g.clone().cholesky()?.l();
    let l_inv = l.clone().try_inverse()?;
    let a = &l_inv * c * l_inv.transpose();
    let eig = nalgebra::SymmetricEigen::new(0.5 * (&a + a.transpose()));
    let involution = eig.eigenvalues.iter().all(|x| (x.abs() - 1.0).abs() <= INVOLUTION_TOLERANCE);
    let both = eig.eigenvalues.iter().any(|&x| x > 0.0) && eig.eigenvalues.iter().any(|&x| x < 0.0);
    if !(involution && both) {
        return None;
    }
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let back = l_inv.transpose();
    Some(order.into_iter().map(|k| (&back * eig.eigenvectors.column(k)).iter().copied().collect()).collect())
}

#[cfg(test)]
mod tests {
    use super::parities;
    use nalgebra::DMatrix;

    /// The swap of two orthonormal modes splits into their sum and difference; a matrix that is
    /// no involution (the span not mapped onto itself) or fixes the span gives none.
    #[test]
    fn parities_split_an_involution_only() {
        let g = DMatrix::identity(2, 2);
        let swap = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
        let v = parities(&swap, &g).expect("the swap splits");
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((v[0][0] * v[0][1] - 0.5).abs() < 1e-15 && (v[0][0].abs() - h).abs() < 1e-15);
        assert!((v[1][0] * v[1][1] + 0.5).abs() < 1e-15);
        assert!(parities(&DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.0]), &g).is_none());
        assert!(parities(&g, &g).is_none());
    }
}
