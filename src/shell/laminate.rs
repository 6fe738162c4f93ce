//! Laminated sections: orthotropic plies at angles to a material direction, stacked about the
//! reference (mid-) surface, with the classical-lamination stiffness A, B, D and the natural
//! strains of the plies' expansions (THEORY §8).
//!
//! Everything is written in the reference surface's covariant components: a ply's fibre and
//! transverse directions `f`, `g` (unit in the reference metric) give its plane-stress moduli
//! as the contravariant tensor `C^αβγδ = Σ Q_ijkl F_i^α F_j^β F_k^γ F_l^δ` with `F_1 = f`,
//! `F_2 = g`, so the same code serves flat and curved, orthogonal and skew parametrizations.

use nalgebra::{Matrix2, Matrix3, Matrix6, Vector6};

use crate::shell::stimulus::{from_frame, principal_frame, Direction};
use crate::shell::{Forms, Natural, Section, Voigt};
use crate::study::expr::PointVars;

/// One orthotropic ply.
#[derive(Clone, Debug, PartialEq)]
pub struct Ply {
    /// Thickness, m.
    pub thickness: f64,
    /// Young's moduli along and across the fibre, `E₁`, `E₂`, Pa.
    pub young: [f64; 2],
    /// In-plane shear modulus `G₁₂`, Pa.
    pub shear: f64,
    /// Major Poisson's ratio `ν₁₂` (strain across per strain along the fibre); `ν₂₁ = ν₁₂E₂/E₁`.
    pub poisson: f64,
    /// Fibre angle from the laminate's material direction about +a₃ (right-handed), rad.
    pub angle: f64,
    /// Expansion (eigen-)strains along and across the fibre at unit stimulus amount (Green–
    /// Lagrange, so that the natural strains are linear in the amount).
    pub expansion: [f64; 2],
    /// The ply's own natural curvatures along and across the fibre at unit amount (1/m, > 0
    /// curling toward +a₃): an eigenstrain `−(z − z_mid) k` through the ply.
    pub curvature: [f64; 2],
}

impl Ply {
    /// Plane-stress moduli in the ply frame `[Q₁₁, Q₂₂, Q₁₂, Q₆₆]`, Pa.
    pub fn moduli(&self) -> [f64; 4] {
        let [e1, e2] = self.young;
        let nu21 = self.poisson * e2 / e1;
        let den = 1.0 - self.poisson * nu21;
        [e1 / den, e2 / den, self.poisson * e2 / den, self.shear]
    }
}

/// Plies stacked bottom (−a₃ side) to top (+a₃ side), symmetric about the reference surface:
/// z runs from −t/2 to t/2.
#[derive(Clone, Debug)]
pub struct Laminate {
    /// Plies, bottom to top.
    pub plies: Vec<Ply>,
    /// The material direction the ply angles are measured from.
    pub direction: Direction,
}

impl Laminate {
    /// Total thickness t, m.
    pub fn thickness(&self) -> f64 {
        self.plies.iter().map(|p| p.thickness).sum()
    }

    /// Bottom and top `(z_{k−1}, z_k)` of every ply, m, z = 0 at the reference surface.
    pub fn heights(&self) -> Vec<(f64, f64)> {
        let mut z = -0.5 * self.thickness();
        self.plies
            .iter()
            .map(|p| {
                let h = (z, z + p.thickness);
                z += p.thickness;
                h
            })
            .collect()
    }

    /// The section `A = Σ C_k Δz`, `B = ½ Σ C_k Δ(z²)`, `D = ⅓ Σ C_k Δ(z³)` on the reference forms.
    /// `at`: the point's position variables (a material direction given as an angle field).
    pub fn section(&self, reference: &Forms, at: &PointVars) -> Result<Section, String> {
        let frames = self.ply_frames(reference, at)?;
        let (mut a, mut b, mut d) = (Matrix3::zeros(), Matrix3::zeros(), Matrix3::zeros());
        for ((ply, (z0, z1)), frame) in self.plies.iter().zip(self.heights()).zip(&frames) {
            let c = ply_moduli_voigt(reference, frame, ply.moduli());
            a += c * (z1 - z0);
            b += c * (0.5 * (z1 * z1 - z0 * z0));
            d += c * ((z1 * z1 * z1 - z0 * z0 * z0) / 3.0);
        }
        Ok(Section::with(a, d, b, None))
    }

    /// Natural strains of the plies' expansions and curvatures times `amount`: `(ε̄, κ̄)`
    /// minimizing `½ Σ ∫ (ε + zκ − e_k(z)) : C_k : (ε + zκ − e_k(z)) dz` with the ply eigenstrain
    /// `e_k(z) = e_k − (z − z_k) k_k` (z_k its mid-height), i.e. `[A B; B D] [ε̄; κ̄] = [N_e; M_e]`
    /// with `N_e = Σ C_k e_k Δz`, `M_e = Σ C_k (e_k ½Δ(z²) − k_k Δz³/12)` (ρ_r = 1). A
    /// more-expanding top ply gives κ̄ > 0 (Kiendl's κ = B − b), i.e. a natural curvature away
    /// from its side; n identical plies of natural curvature k give the laminate k/n² (the
    /// best linear fit of their saw-tooth eigenstrain).
    pub fn natural(&self, reference: &Forms, at: &PointVars, amount: f64) -> Result<Natural, String> {
        let section = self.section(reference, at)?;
        let frames = self.ply_frames(reference, at)?;
        let (mut ne, mut me) = (Voigt::zeros(), Voigt::zeros());
        for ((ply, (z0, z1)), frame) in self.plies.iter().zip(self.heights()).zip(&frames) {
            let c = ply_moduli_voigt(reference, frame, ply.moduli());
            let e = c * ply_strain(frame, ply.expansion) * amount;
            // The ply's curvature k as a bending strain: κ = −k (strain Voigt, 2κ₁₂ shear).
            let k = c * ply_strain(frame, ply.curvature) * amount;
            ne += e * (z1 - z0);
            me += e * (0.5 * (z1 * z1 - z0 * z0)) - k * ((z1 - z0).powi(3) / 12.0);
        }
        let s = stiffness_6(&section);
        let rhs = Vector6::new(ne[0], ne[1], ne[2], me[0], me[1], me[2]);
        let x = s.lu().solve(&rhs).ok_or("the laminate's stiffness [A B; B D] is singular at a point")?;
        Ok(Natural { strain: Voigt::new(x[0], x[1], x[2]), bending: Voigt::new(x[3], x[4], x[5]), density_ratio: 1.0 })
    }

    /// Each ply's fibre and transverse directions as covariant components `[f_α, g_α]`.
    fn ply_frames(&self, reference: &Forms, at: &PointVars) -> Result<Vec<[[f64; 2]; 2]>, String> {
        let c = principal_frame(reference, Some(&self.direction), at)?;
        Ok(self
            .plies
            .iter()
            .map(|p| {
                let (s, k) = p.angle.sin_cos();
                let f = [k * c[0][0] + s * c[1][0], k * c[0][1] + s * c[1][1]];
                let g = [-s * c[0][0] + k * c[1][0], -s * c[0][1] + k * c[1][1]];
                [f, g]
            })
            .collect())
    }
}

/// `[[A, B], [B, D]]`, the 6×6 section stiffness.
pub fn stiffness_6(s: &Section) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&s.membrane);
    let b = s.coupling();
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&b);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&b.transpose());
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&s.bending);
    m
}

/// Covariant strain `[e₁₁, e₂₂, 2e₁₂]` of principal strains `e` along the frame `[f_α, g_α]`.
fn ply_strain(frame: &[[f64; 2]; 2], e: [f64; 2]) -> Voigt {
    let c = from_frame(frame, [e[0], e[1], 0.0]);
    Voigt::new(c[0], c[1], 2.0 * c[2])
}

/// The ply's moduli `[Q₁₁, Q₂₂, Q₁₂, Q₆₆]` in its frame as the Voigt matrix of `C^αβγδ` on the
/// reference metric (stress type = matrix × strain type, like [`crate::shell::elasticity_voigt`]).
fn ply_moduli_voigt(reference: &Forms, frame: &[[f64; 2]; 2], q: [f64; 4]) -> Matrix3<f64> {
    let g_inv: Matrix2<f64> = reference.metric_inverse();
    // Contravariant components F_i^α = A^αβ F_iβ.
    let up: [[f64; 2]; 2] =
        frame.map(|c| [g_inv[(0, 0)] * c[0] + g_inv[(0, 1)] * c[1], g_inv[(1, 0)] * c[0] + g_inv[(1, 1)] * c[1]]);
    let [q11, q22, q12, q66] = q;
    let qf = |i: usize, j: usize, k: usize, l: usize| match (i, j, k, l) {
        (0, 0, 0, 0) => q11,
        (1, 1, 1, 1) => q22,
        (0, 0, 1, 1) | (1, 1, 0, 0) => q12,
        (0, 1, 0, 1) | (0, 1, 1, 0) | (1, 0, 0, 1) | (1, 0, 1, 0) => q66,
        _ => 0.0,
    };
    let c = |a: usize, b: usize, cc: usize, d: usize| {
        let mut sum = 0.0;
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    for l in 0..2 {
                        let v = qf(i, j, k, l);
                        if v != 0.0 {
                            sum += v * up[i][a] * up[j][b] * up[k][cc] * up[l][d];
                        }
                    }
                }
            }
        }
        sum
    };
    let idx = [(0, 0), (1, 1), (0, 1)];
    Matrix3::from_fn(|i, j| c(idx[i].0, idx[i].1, idx[j].0, idx[j].1))
}
