//! The Kirchhoff–Love (Koiter) shell kernel at one quadrature point: strain energy, its first
//! variation (residual) and second variation (tangent), THEORY §1, §2, §4.
//!
//! This is the single source of truth for the shell mechanics; every model (full patch, reduced
//! or symmetric variants) calls [`add_point`].
//!
//! Conventions (identical to THEORY):
//! - strains `ε_αβ = ½(a_αβ − A_αβ)`, `κ_αβ = B_αβ − b_αβ`, natural strains `ε̄ = ½(ā − A)`,
//!   `κ̄ = B − b̄`; energy density `ρ_r [½ t (ε−ε̄):C:(ε−ε̄) + (t³/24)(κ−κ̄):C:(κ−κ̄)]` per
//!   reference area;
//! - Voigt vectors of strain type carry the engineering shear `[x₁₁, x₂₂, 2x₁₂]`, those of
//!   stress type `[s¹¹, s²², s¹²]`, so that `s:x = sᵀx`;
//! - the DOF r = (I, i) is the Cartesian component i of the displacement of field function I,
//!   local index `r = 3 I + i`.

use nalgebra::{Matrix2, Matrix3, Vector3};

/// A 3-vector (m or dimensionless, by context).
pub type V3 = Vector3<f64>;
/// A Voigt 3-vector `[x₁₁, x₂₂, 2x₁₂]` (strain type) or `[s¹¹, s²², s¹²]` (stress type).
pub type Voigt = Vector3<f64>;

/// Errors of the kernel: a degenerate surface point.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ShellError {
    /// The tangent vectors are (nearly) parallel, so the normal is undefined.
    #[error("degenerate surface point: |a₁×a₂| = {0:e} (tangent vectors parallel or zero)")]
    Degenerate(f64),
}

/// Surface derivatives at a point: `x,1`, `x,2` and `x,11`, `x,22`, `x,12`.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceFrame {
    /// Covariant base vectors `a_α = x,α`.
    pub a: [V3; 2],
    /// Second derivatives `[x,11, x,22, x,12]`.
    pub da: [V3; 3],
}

/// Fundamental forms of a surface at a point (reference or current).
#[derive(Clone, Copy, Debug)]
pub struct Forms {
    /// The derivatives the forms come from.
    pub frame: SurfaceFrame,
    /// Metric `[a₁₁, a₂₂, a₁₂]`.
    pub metric: V3,
    /// Curvature `[b₁₁, b₂₂, b₁₂]`, `b_αβ = x,αβ·a₃` (1/m in arc-length coordinates).
    pub curvature: V3,
    /// Unnormalized normal `ã₃ = a₁×a₂`.
    pub normal_raw: V3,
    /// Area ratio `|a₁×a₂|`.
    pub jacobian: f64,
    /// Unit normal `a₃`.
    pub normal: V3,
}

impl Forms {
    /// Fundamental forms from the surface derivatives.
    pub fn new(frame: SurfaceFrame) -> Result<Self, ShellError> {
        let [a1, a2] = frame.a;
        let normal_raw = a1.cross(&a2);
        let jacobian = normal_raw.norm();
        let scale = a1.norm() * a2.norm();
        if !(jacobian > 1e-12 * scale) || !jacobian.is_finite() {
            return Err(ShellError::Degenerate(jacobian));
        }
        let normal = normal_raw / jacobian;
        let metric = V3::new(a1.dot(&a1), a2.dot(&a2), a1.dot(&a2));
        let curvature = V3::new(frame.da[0].dot(&normal), frame.da[1].dot(&normal), frame.da[2].dot(&normal));
        Ok(Forms { frame, metric, curvature, normal_raw, jacobian, normal })
    }

    /// Contravariant metric `a^αβ` as a 2×2 matrix.
    pub fn metric_inverse(&self) -> Matrix2<f64> {
        let m = self.metric;
        Matrix2::new(m[0], m[2], m[2], m[1]).try_inverse().expect("non-degenerate metric")
    }

    /// Mean curvature `H = ½ a^αβ b_αβ` (1/m).
    pub fn mean_curvature(&self) -> f64 {
        let g = self.metric_inverse();
        let b = self.curvature;
        0.5 * (g[(0, 0)] * b[0] + g[(1, 1)] * b[1] + 2.0 * g[(0, 1)] * b[2])
    }

    /// Gaussian curvature `K = det b / det a` (1/m²).
    pub fn gaussian_curvature(&self) -> f64 {
        let (m, b) = (self.metric, self.curvature);
        (b[0] * b[1] - b[2] * b[2]) / (m[0] * m[1] - m[2] * m[2])
    }
}

/// Plane-stress Saint-Venant–Kirchhoff moduli `C^αβγδ` on a metric with inverse `g` in Voigt
/// form (stress type = matrix × strain type). `lambda` = λ̄ = Eν/(1−ν²), `mu` = E/(2(1+ν)), Pa.
pub fn elasticity_voigt(g: &Matrix2<f64>, lambda: f64, mu: f64) -> Matrix3<f64> {
    let c = |a: usize, b: usize, c: usize, d: usize| {
        lambda * g[(a, b)] * g[(c, d)] + mu * (g[(a, c)] * g[(b, d)] + g[(a, d)] * g[(b, c)])
    };
    let idx = [(0, 0), (1, 1), (0, 1)];
    Matrix3::from_fn(|i, j| c(idx[i].0, idx[i].1, idx[j].0, idx[j].1))
}

/// Plane-stress Lamé pair `(λ̄, μ)` from Young's modulus (Pa) and Poisson's ratio.
pub fn lame_plane_stress(young: f64, poisson: f64) -> (f64, f64) {
    (young * poisson / (1.0 - poisson * poisson), young / (2.0 * (1.0 + poisson)))
}

/// Section stiffness at a point in Voigt form: membrane `t Cᵐ` (N/m) and bending
/// `(t³/12) Cᵇ` (N·m); the two differ for a multilayer's equivalent monolayer (THEORY §3).
#[derive(Clone, Copy, Debug)]
pub struct Section {
    /// `t Cᵐ`, N/m.
    pub membrane: Matrix3<f64>,
    /// `(t³/12) Cᵇ`, N·m.
    pub bending: Matrix3<f64>,
}

impl Section {
    /// Homogeneous isotropic section of thickness `t` (m) on the reference forms.
    pub fn isotropic(reference: &Forms, young: f64, poisson: f64, t: f64) -> Self {
        let (l, m) = lame_plane_stress(young, poisson);
        Section::layered(reference, (l, m), (l, m), t)
    }

    /// Section from membrane and bending Lamé pairs (Pa) and total thickness `t` (m).
    pub fn layered(reference: &Forms, membrane: (f64, f64), bending: (f64, f64), t: f64) -> Self {
        let g = reference.metric_inverse();
        Section {
            membrane: elasticity_voigt(&g, membrane.0, membrane.1) * t,
            bending: elasticity_voigt(&g, bending.0, bending.1) * (t * t * t / 12.0),
        }
    }
}

/// Natural (stimulus) strains at a point and the stress amplification factor, THEORY §2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Natural {
    /// `ε̄` in strain Voigt form `[ε̄₁₁, ε̄₂₂, 2ε̄₁₂]`.
    pub strain: Voigt,
    /// `κ̄ = B − b̄` in strain Voigt form (1/m in arc-length coordinates).
    pub bending: Voigt,
    /// `ρ_r = ρ/ρ₀`, dimensionless.
    pub density_ratio: f64,
}

impl Natural {
    /// No stimulus: `ā = A`, `b̄ = B`, `ρ_r = 1`.
    pub fn none() -> Self {
        Natural { strain: Voigt::zeros(), bending: Voigt::zeros(), density_ratio: 1.0 }
    }

    /// Natural strains from natural forms `ā = [ā₁₁, ā₂₂, ā₁₂]`, `b̄ = [b̄₁₁, b̄₂₂, b̄₁₂]`.
    pub fn from_forms(reference: &Forms, abar: V3, bbar: V3, density_ratio: f64) -> Self {
        let da = abar - reference.metric;
        let db = reference.curvature - bbar;
        Natural {
            strain: Voigt::new(0.5 * da[0], 0.5 * da[1], da[2]),
            bending: Voigt::new(db[0], db[1], 2.0 * db[2]),
            density_ratio,
        }
    }
}

/// Membrane strain `[ε₁₁, ε₂₂, 2ε₁₂]` and bending strain `[κ₁₁, κ₂₂, 2κ₁₂]` of the current
/// forms against the reference forms.
pub fn strains(reference: &Forms, current: &Forms) -> (Voigt, Voigt) {
    let da = current.metric - reference.metric;
    let db = reference.curvature - current.curvature;
    (Voigt::new(0.5 * da[0], 0.5 * da[1], da[2]), Voigt::new(db[0], db[1], 2.0 * db[2]))
}

/// Derivatives of the local field functions at a point: `N,1`, `N,2`, `N,11`, `N,22`, `N,12`.
#[derive(Clone, Copy, Debug)]
pub struct BasisDerivs<'a> {
    /// First derivatives `[N,1, N,2]`, each of length n (local functions).
    pub d: [&'a [f64]; 2],
    /// Second derivatives `[N,11, N,22, N,12]`.
    pub dd: [&'a [f64]; 3],
}

impl BasisDerivs<'_> {
    /// Number of local functions.
    pub fn len(&self) -> usize {
        self.d[0].len()
    }

    /// True when there are no local functions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Energies at a point, J (already multiplied by the area weight).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Stretching part `∫ ρ_r ½ t (ε−ε̄):C:(ε−ε̄) dA`.
    pub stretching: f64,
    /// Bending part `∫ ρ_r (t³/24)(κ−κ̄):C:(κ−κ̄) dA`.
    pub bending: f64,
}

impl Energy {
    /// Stretching + bending.
    pub fn total(&self) -> f64 {
        self.stretching + self.bending
    }
}

impl std::ops::AddAssign for Energy {
    fn add_assign(&mut self, o: Energy) {
        self.stretching += o.stretching;
        self.bending += o.bending;
    }
}

/// First derivatives of the current forms with respect to one DOF r = (I, i).
#[derive(Clone, Copy, Debug, Default)]
struct DofDeriv {
    /// Component i and function derivatives (N,1, N,2) of the DOF.
    comp: usize,
    n1: f64,
    n2: f64,
    /// `[N,11, N,22, N,12]`.
    nn: [f64; 3],
    /// `ε,r` (strain Voigt).
    eps: Voigt,
    /// `κ,r` (strain Voigt).
    kap: Voigt,
    /// `ã₃,r`, `ā,r`, `a₃,r`.
    nt: V3,
    jac: f64,
    n: V3,
    /// `x,αβ · ã₃,r` for the three second derivatives.
    dnt: [f64; 3],
}

fn unit(i: usize) -> V3 {
    let mut e = V3::zeros();
    e[i] = 1.0;
    e
}

/// Per-DOF first derivatives of the current strains.
fn dof_derivs(cur: &Forms, basis: &BasisDerivs) -> Vec<DofDeriv> {
    let [a1, a2] = cur.frame.a;
    let (a3, jac) = (cur.normal, cur.jacobian);
    let mut out = Vec::with_capacity(3 * basis.len());
    for k in 0..basis.len() {
        let (n1, n2) = (basis.d[0][k], basis.d[1][k]);
        let nn = [basis.dd[0][k], basis.dd[1][k], basis.dd[2][k]];
        for i in 0..3 {
            let e = unit(i);
            let eps = Voigt::new(n1 * a1[i], n2 * a2[i], n1 * a2[i] + n2 * a1[i]);
            let nt = n1 * e.cross(&a2) + n2 * a1.cross(&e);
            let jr = a3.dot(&nt);
            let n = (nt - a3 * jr) / jac;
            let kc = |c: usize| -(nn[c] * a3[i] + cur.frame.da[c].dot(&n));
            let kap = Voigt::new(kc(0), kc(1), 2.0 * kc(2));
            let dnt = [0, 1, 2].map(|c| cur.frame.da[c].dot(&nt));
            out.push(DofDeriv { comp: i, n1, n2, nn, eps, kap, nt, jac: jr, n, dnt });
        }
    }
    out
}

/// `v·(e_i × e_j)` for unit vectors: the Levi-Civita contraction.
fn cross_dot(v: &V3, i: usize, j: usize) -> f64 {
    if i == j {
        return 0.0;
    }
    let k = 3 - i - j;
    let sign = if (i + 1) % 3 == j { 1.0 } else { -1.0 };
    sign * v[k]
}

/// Per-point constants of the geometric (stress) part of the tangent.
struct StressTerms {
    /// `M = Σ_k w_k m_k x,k` with `x,k` the second derivatives and w = (1, 1, 2).
    m_vec: V3,
    /// `M·a₃`.
    m_a3: f64,
    /// Per function: `Σ_k w_k m_k N_I,k`.
    m_n: Vec<f64>,
    /// Per DOF: `M·ã₃,r`.
    m_nt: Vec<f64>,
}

impl StressTerms {
    fn new(cur: &Forms, dd: &[DofDeriv], m_res: &Voigt) -> Self {
        let w = [m_res[0], m_res[1], 2.0 * m_res[2]];
        let m_vec = cur.frame.da[0] * w[0] + cur.frame.da[1] * w[1] + cur.frame.da[2] * w[2];
        let m_n = dd.chunks(3).map(|c| c[0].nn[0] * w[0] + c[0].nn[1] * w[1] + c[0].nn[2] * w[2]).collect();
        let m_nt = dd.iter().map(|d| m_vec.dot(&d.nt)).collect();
        StressTerms { m_vec, m_a3: m_vec.dot(&cur.normal), m_n, m_nt }
    }
}

/// `m:κ,rs + n:ε,rs` for one DOF pair: the geometric (stress) part of the tangent, with
/// `κ_αβ,rs = −(N_I,αβ a₃,s[i] + N_J,αβ a₃,r[j] + x,αβ·a₃,rs)` contracted with m through the
/// precomputed vector M (THEORY §4's a₃,rs formula dotted with M).
fn stress_part(cur: &Forms, st: &StressTerms, r: usize, s: usize, dr: &DofDeriv, ds: &DofDeriv, n_res: &Voigt) -> f64 {
    let (a3, jac) = (&cur.normal, cur.jacobian);
    let mut sum = 0.0;
    if dr.comp == ds.comp {
        sum += n_res[0] * dr.n1 * ds.n1 + n_res[1] * dr.n2 * ds.n2 + n_res[2] * (dr.n1 * ds.n2 + ds.n1 * dr.n2);
    }
    // ã₃,rs = (N_I,1 N_J,2 − N_J,1 N_I,2)(e_i × e_j)
    let c = dr.n1 * ds.n2 - ds.n1 * dr.n2;
    let jac_rs = ds.n.dot(&dr.nt) + c * cross_dot(a3, dr.comp, ds.comp);
    let m_nt_rs = c * cross_dot(&st.m_vec, dr.comp, ds.comp);
    let m_n_rs = m_nt_rs / jac - (st.m_nt[r] * ds.jac + st.m_nt[s] * dr.jac) / (jac * jac) - jac_rs * st.m_a3 / jac
        + 2.0 * dr.jac * ds.jac * st.m_a3 / (jac * jac);
    sum - (st.m_n[r / 3] * ds.n[dr.comp] + st.m_n[s / 3] * dr.n[ds.comp] + m_n_rs)
}

/// What [`add_point`] should compute besides the energy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Energy only.
    Energy,
    /// Energy and residual.
    Residual,
    /// Energy, residual and tangent.
    Tangent,
}

/// Accumulates the point's energy, residual `R_r` (length 3n) and tangent `K_rs` (3n×3n,
/// row-major), multiplied by `weight` (reference area of the point: quadrature weight × dA, m²).
#[allow(clippy::too_many_arguments)]
pub fn add_point(
    reference: &Forms,
    current: &Forms,
    section: &Section,
    natural: &Natural,
    basis: &BasisDerivs,
    weight: f64,
    order: Order,
    energy: &mut Energy,
    residual: &mut [f64],
    tangent: &mut [f64],
) {
    let (eps, kap) = strains(reference, current);
    let w = weight * natural.density_ratio;
    let (de, dk) = (eps - natural.strain, kap - natural.bending);
    let (n_res, m_res) = (section.membrane * de, section.bending * dk);
    energy.stretching += 0.5 * w * de.dot(&n_res);
    energy.bending += 0.5 * w * dk.dot(&m_res);
    if order == Order::Energy {
        return;
    }
    let dd = dof_derivs(current, basis);
    for (r, d) in dd.iter().enumerate() {
        residual[r] += w * (n_res.dot(&d.eps) + m_res.dot(&d.kap));
    }
    if order == Order::Residual {
        return;
    }
    let ndof = dd.len();
    let cm: Vec<Voigt> = dd.iter().map(|d| section.membrane * d.eps).collect();
    let cb: Vec<Voigt> = dd.iter().map(|d| section.bending * d.kap).collect();
    let st = StressTerms::new(current, &dd, &m_res);
    for r in 0..ndof {
        for s in r..ndof {
            let mat = dd[r].eps.dot(&cm[s]) + dd[r].kap.dot(&cb[s]);
            let k = w * (mat + stress_part(current, &st, r, s, &dd[r], &dd[s], &n_res));
            tangent[r * ndof + s] += k;
            if s != r {
                tangent[s * ndof + r] += k;
            }
        }
    }
}

/// Current surface derivatives `a = A + Σ_I N_I,· u_I` from the local displacements `u`
/// (length 3n, `u[3I+i]`).
pub fn current_frame(reference: &SurfaceFrame, basis: &BasisDerivs, u: &[f64]) -> SurfaceFrame {
    let mut f = *reference;
    for k in 0..basis.len() {
        let uk = V3::new(u[3 * k], u[3 * k + 1], u[3 * k + 2]);
        for a in 0..2 {
            f.a[a] += basis.d[a][k] * uk;
        }
        for c in 0..3 {
            f.da[c] += basis.dd[c][k] * uk;
        }
    }
    f
}
