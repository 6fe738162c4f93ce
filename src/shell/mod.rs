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

pub mod dofs;
pub mod laminate;
pub mod loads;
pub mod material;
pub mod stimulus;
pub mod surface;

use nalgebra::{Matrix2, Matrix3, Matrix6, Vector3};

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
#[derive(Clone, Copy, Debug, PartialEq)]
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

/// Section stiffness at a point in Voigt form (stress type = matrix × strain type): membrane
/// `A` (N/m), membrane–bending coupling `B` (N) and bending `D` (N·m), so that the resultants are
/// `n = A(ε−ε̄) + B(κ−κ̄)`, `m = B(ε−ε̄) + D(κ−κ̄)` (THEORY §8). For a homogeneous section
/// `A = t C`, `B = 0`, `D = (t³/12) C`; a multilayer's equivalent monolayer about its neutral
/// plane has `B = 0` too (THEORY §3); a laminate about its mid-plane has `B ≠ 0` unless its
/// lay-up is symmetric.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// `A` (`t Cᵐ` for a monolayer), N/m.
    pub membrane: Matrix3<f64>,
    /// `D` (`(t³/12) Cᵇ` for a monolayer), N·m.
    pub bending: Matrix3<f64>,
    /// The parts most sections lack, boxed: a section is stored per Gauss point, and inline they
    /// cost 104 bytes a point (Scordelis–Lo 128², 262 144 points: 28 MB of a 608 MB peak).
    pub extra: Option<Box<SectionExtra>>,
}

/// The rarer parts of a [`Section`].
#[derive(Clone, Debug, PartialEq)]
pub struct SectionExtra {
    /// `B`, N (an unsymmetric laminate about its mid-plane).
    pub coupling: Matrix3<f64>,
    /// Helfrich bending on the current surface ([`surface`]), added to the quadratic energy of
    /// `A`, `B`, `D`.
    pub surface: Option<surface::Helfrich>,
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
            extra: None,
        }
    }

    /// The section with coupling `B` and Helfrich bending (none stored where both are absent).
    pub fn with(
        membrane: Matrix3<f64>,
        bending: Matrix3<f64>,
        coupling: Matrix3<f64>,
        surface: Option<surface::Helfrich>,
    ) -> Self {
        let rare = surface.is_some() || coupling.iter().any(|b| *b != 0.0);
        Section { membrane, bending, extra: rare.then(|| Box::new(SectionExtra { coupling, surface })) }
    }

    /// `B`, N (zero for a section without membrane–bending coupling).
    pub fn coupling(&self) -> Matrix3<f64> {
        self.extra.as_ref().map_or_else(Matrix3::zeros, |e| e.coupling)
    }

    /// A surface material's Helfrich bending; None for a shell section.
    pub fn surface(&self) -> Option<&surface::Helfrich> {
        self.extra.as_ref().and_then(|e| e.surface.as_ref())
    }

    /// Whether the section couples membrane and bending (`B ≠ 0`).
    pub fn is_coupled(&self) -> bool {
        self.extra.as_ref().is_some_and(|e| e.coupling.iter().any(|b| *b != 0.0))
    }

    /// Whether the kernel takes its general path (coupling or a surface material's bending),
    /// which costs about a third more per point.
    fn is_general(&self) -> bool {
        self.is_coupled() || self.surface().is_some()
    }

    /// Resultants `(n, m) = (A de + B dk, B de + D dk)` of the strain differences
    /// `de = ε − ε̄`, `dk = κ − κ̄` (strain Voigt form).
    pub fn resultants(&self, de: &Voigt, dk: &Voigt) -> (Voigt, Voigt) {
        let (n, m) = (self.membrane * de, self.bending * dk);
        match &self.extra {
            Some(e) => (n + e.coupling * dk, m + e.coupling * de),
            None => (n, m),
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

/// Rate of a point's [`Section`] with respect to a scalar parameter p: `∂A/∂p` (N/m per unit
/// of p), `∂D/∂p` (N·m per unit of p) and `∂B/∂p` (N per unit of p).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionRate {
    /// `∂A/∂p`.
    pub membrane: Matrix3<f64>,
    /// `∂D/∂p`.
    pub bending: Matrix3<f64>,
    /// `∂B/∂p`.
    pub coupling: Matrix3<f64>,
    /// The rates of the Helfrich moduli (zero without a surface material).
    pub surface: surface::Helfrich,
}

impl SectionRate {
    /// A section that does not depend on p.
    pub fn zero() -> Self {
        SectionRate {
            membrane: Matrix3::zeros(),
            bending: Matrix3::zeros(),
            coupling: Matrix3::zeros(),
            surface: surface::Helfrich::zero(),
        }
    }

    /// Central difference `(plus − minus) / (2h)` of the sections at p − h and p + h.
    pub fn central(minus: &Section, plus: &Section, h: f64) -> Self {
        let s = 0.5 / h;
        SectionRate {
            membrane: (plus.membrane - minus.membrane) * s,
            bending: (plus.bending - minus.bending) * s,
            coupling: (plus.coupling() - minus.coupling()) * s,
            surface: match (minus.surface(), plus.surface()) {
                (Some(a), Some(b)) => surface::Helfrich {
                    bending: (b.bending - a.bending) * s,
                    gaussian: (b.gaussian - a.gaussian) * s,
                    spontaneous: (b.spontaneous - a.spontaneous) * s,
                },
                _ => surface::Helfrich::zero(),
            },
        }
    }
}

/// Rate of a point's [`Natural`] data with respect to a scalar parameter p: `∂ε̄/∂p`, `∂κ̄/∂p`
/// (strain Voigt form, per unit of p) and `∂ρ_r/∂p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NaturalRate {
    /// `∂ε̄/∂p`, `[ε̄₁₁, ε̄₂₂, 2ε̄₁₂]` per unit of p.
    pub strain: Voigt,
    /// `∂κ̄/∂p` (1/m per unit of p in arc-length coordinates).
    pub bending: Voigt,
    /// `∂ρ_r/∂p`.
    pub density_ratio: f64,
}

impl NaturalRate {
    /// Natural data that do not depend on p.
    pub fn zero() -> Self {
        NaturalRate { strain: Voigt::zeros(), bending: Voigt::zeros(), density_ratio: 0.0 }
    }

    /// Central difference `(plus − minus) / (2h)` of the natural data at p − h and p + h.
    pub fn central(minus: &Natural, plus: &Natural, h: f64) -> Self {
        let s = 0.5 / h;
        NaturalRate {
            strain: (plus.strain - minus.strain) * s,
            bending: (plus.bending - minus.bending) * s,
            density_ratio: (plus.density_ratio - minus.density_ratio) * s,
        }
    }
}

/// The p-derivative request of [`add_point_with_rate`]: the rates of the point's data and the
/// local array (length 3n) that `∂R/∂p` of the point is added to.
pub struct RateRequest<'a> {
    /// `∂(section)/∂p`.
    pub section: &'a SectionRate,
    /// `∂(natural data)/∂p`.
    pub natural: &'a NaturalRate,
    /// Local `∂R_r/∂p`, accumulated.
    pub out: &'a mut [f64],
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

impl<'a> BasisDerivs<'a> {
    /// Number of local functions.
    pub fn len(&self) -> usize {
        self.d[0].len()
    }

    /// True when there are no local functions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The five derivative arrays in the order of the frame components `y = (a₁, a₂, x,11,
    /// x,22, x,12)`: `[N,1, N,2, N,11, N,22, N,12]`.
    pub fn columns(&self) -> [&'a [f64]; 5] {
        [self.d[0], self.d[1], self.dd[0], self.dd[1], self.dd[2]]
    }

    /// Each local function's five derivatives in the order of [`BasisDerivs::columns`], the
    /// arrays walked together without index checks (an index per value was 9 % of a roof
    /// run's work in the frame residual).
    fn per_function(&self) -> impl Iterator<Item = [f64; 5]> + 'a {
        let [y0, y1, y2, y3, y4] = self.columns();
        y0.iter().zip(y1).zip(y2).zip(y3).zip(y4).map(|((((a, b), c), d), e)| [*a, *b, *c, *d, *e])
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

/// First derivatives of the current forms with respect to one frame component r = (a, i).
#[derive(Clone, Copy, Debug, Default)]
struct DofDeriv {
    /// `ε,r` (strain Voigt).
    eps: Voigt,
    /// `κ,r` (strain Voigt).
    kap: Voigt,
    /// `ã₃,r`, `ā,r`, `a₃,r`.
    nt: V3,
    jac: f64,
    n: V3,
}

fn unit(i: usize) -> V3 {
    let mut e = V3::zeros();
    e[i] = 1.0;
    e
}

/// First derivatives of the current strains for component `i` of a function with first
/// derivatives `(n1, n2)` and no second derivatives (an a_α pseudo-function).
fn dof_deriv(cur: &Forms, n1: f64, n2: f64, i: usize) -> DofDeriv {
    let [a1, a2] = cur.frame.a;
    let (a3, jac) = (cur.normal, cur.jacobian);
    let e = unit(i);
    let eps = Voigt::new(n1 * a1[i], n2 * a2[i], n1 * a2[i] + n2 * a1[i]);
    let nt = n1 * e.cross(&a2) + n2 * a1.cross(&e);
    let jr = a3.dot(&nt);
    let n = (nt - a3 * jr) / jac;
    let kc = |c: usize| -cur.frame.da[c].dot(&n);
    let kap = Voigt::new(kc(0), kc(1), 2.0 * kc(2));
    DofDeriv { eps, kap, nt, jac: jr, n }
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

/// The moment weights `w = (m¹¹, m²², 2m¹²)` and `M = Σ_k w_k x,k`.
fn moment_vector(cur: &Forms, m_res: &Voigt) -> ([f64; 3], V3) {
    let w = [m_res[0], m_res[1], 2.0 * m_res[2]];
    (w, cur.frame.da[0] * w[0] + cur.frame.da[1] * w[1] + cur.frame.da[2] * w[2])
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
///
/// The energy density depends on the displacements only through the 15 frame components
/// `y = (a₁, a₂, x,11, x,22, x,12)`, each linear in u with coefficient `N_I,a`. Hence
/// `R_(I,i) = Σ_a N_I,a g_(a,i)` and `K_(I,i)(J,j) = Σ_ab N_I,a N_J,b H_(a,i)(b,j)` with g, H the
/// gradient and Hessian of the density in y; these are computed once per point (see
/// [`FrameHessian`]) and contracted with the basis, which is O(n²) with a small constant instead of
/// evaluating the full pair formula for every DOF pair. The tangent is exactly symmetric (every
/// pair value is computed once and written to both places).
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
    add_point_with_rate(reference, current, section, natural, basis, weight, order, energy, residual, tangent, None);
}

/// [`add_point`] that, given `rate`, also adds the point's parameter derivative `∂R_r/∂p` to
/// `rate.out` (ignored for `Order::Energy`), in the same pass: the frame derivatives of the
/// current forms, the expensive part, are shared with the residual.
///
/// The residual is linear in the weighted effective resultants `w n`, `w m` (w = weight·ρ_r) at
/// fixed displacements, so `∂R/∂p` is the residual's contraction with
///
/// ```text
/// (w n)' = weight ρ_r' n + w (Cᵐ' (ε − ε̄) − Cᵐ ε̄'),   (w m)' = weight ρ_r' m + w (Cᵇ' (κ − κ̄) − Cᵇ κ̄')
/// ```
///
/// (primes: ∂/∂p; the strains ε, κ and their variations do not depend on p).
#[allow(clippy::too_many_arguments)]
pub fn add_point_with_rate(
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
    rate: Option<RateRequest>,
) {
    let point = PointData { reference, current, section, natural, basis: *basis, weight };
    if let Some(h) = add_point_terms(&point, order, energy, residual, rate) {
        h.add_tangent(basis, tangent);
    }
}

/// What the kernel reads at one quadrature point.
#[derive(Clone, Copy)]
pub struct PointData<'a> {
    /// Reference forms.
    pub reference: &'a Forms,
    /// Current forms.
    pub current: &'a Forms,
    /// Section stiffness.
    pub section: &'a Section,
    /// Natural strains and density ratio.
    pub natural: &'a Natural,
    /// The local functions' derivatives.
    pub basis: BasisDerivs<'a>,
    /// Reference area of the point (quadrature weight × dA), m².
    pub weight: f64,
}

/// [`add_point_with_rate`] without the tangent's contraction: adds the energy, residual and rate,
/// and returns (for `Order::Tangent`) the point's [`FrameHessian`], for the caller to contract
/// with its basis, one point at a time ([`FrameHessian::add_tangent`]) or an element's points at
/// once ([`TangentBatch`]).
pub fn add_point_terms(
    pt: &PointData,
    order: Order,
    energy: &mut Energy,
    residual: &mut [f64],
    rate: Option<RateRequest>,
) -> Option<FrameHessian> {
    let PointData { reference, current, section, natural, ref basis, weight } = *pt;
    let point = point_energy(reference, current, section, natural, weight, energy, order)?;
    let mut dd = [DofDeriv::default(); NY];
    frame_dof_derivs(current, &mut dd);
    add_frame_residual(&frame_gradient(&dd, &point.n_res, &point.m_res, point.w), basis, residual);
    if let Some(req) = rate {
        point.add_rate(&dd, (reference, current), section, req.section, req.natural, weight, basis, req.out);
    }
    (order == Order::Tangent).then(|| FrameHessian::new((reference, current), section, &point, &dd))
}

/// The kernel at one point as a function of the frame components alone, for a model whose
/// unknowns do not enter the frame as scalar functions times Cartesian unit vectors (a shell
/// of revolution, whose a₂ = r e_θ moves with the radial displacement): the energy is added to
/// `energy`, and the result holds the gradient `g_(a,i)` (J per unit of the component, index
/// `3a + i` for `y = (a₁, a₂, x,11, x,22, x,12)`) and, for `Order::Tangent`, the Hessian. A
/// model contracts them with the derivatives of its frame with respect to its unknowns.
/// `weight` is the point's reference area (m²), as in [`add_point`]. With the rates of the
/// point's section and natural data, also the frame gradient of `∂R/∂p` (as
/// [`add_point_with_rate`]'s). None for `Order::Energy`.
#[allow(clippy::too_many_arguments)]
pub fn frame_terms(
    reference: &Forms,
    current: &Forms,
    section: &Section,
    natural: &Natural,
    weight: f64,
    order: Order,
    energy: &mut Energy,
    rates: Option<(&SectionRate, &NaturalRate)>,
) -> Option<FrameTerms> {
    let point = point_energy(reference, current, section, natural, weight, energy, order)?;
    let mut dd = [DofDeriv::default(); NY];
    frame_dof_derivs(current, &mut dd);
    let gradient = frame_gradient(&dd, &point.n_res, &point.m_res, point.w);
    let forms = (reference, current);
    let rate = rates.map(|r| point.rate_gradient(&dd, forms, section, r, weight));
    let hessian = (order == Order::Tangent).then(|| FrameHessian::new(forms, section, &point, &dd));
    Some(FrameTerms { gradient, hessian, rate })
}

/// Number of frame components: `y = (a₁, a₂, x,11, x,22, x,12)`, three Cartesian components each.
pub const FRAME_COMPONENTS: usize = NY;

/// The kernel's first and second derivatives at a point with respect to the frame components
/// ([`frame_terms`]).
pub struct FrameTerms {
    /// `∂W/∂y_(a,i)`, index `3a + i`, J per unit of the component.
    pub gradient: [f64; NY],
    /// `∂²W/∂y∂y` for `Order::Tangent`.
    pub hessian: Option<FrameHessian>,
    /// `∂g/∂p` for the rates of the point's data (N·m per unit of the component and of p),
    /// when they were given.
    pub rate: Option<[f64; NY]>,
}

/// The point's parameter derivative `∂R_r/∂p` (length 3n, accumulated into `rate`) alone, for
/// the rates `section_rate`, `natural_rate` of its data; see [`add_point_with_rate`], which
/// computes it together with the residual and tangent.
#[allow(clippy::too_many_arguments)]
pub fn add_point_rate(
    reference: &Forms,
    current: &Forms,
    section: &Section,
    natural: &Natural,
    section_rate: &SectionRate,
    natural_rate: &NaturalRate,
    basis: &BasisDerivs,
    weight: f64,
    rate: &mut [f64],
) {
    let mut energy = Energy::default();
    let point = point_energy(reference, current, section, natural, weight, &mut energy, Order::Residual)
        .expect("residual order yields the resultants");
    let mut dd = [DofDeriv::default(); NY];
    frame_dof_derivs(current, &mut dd);
    point.add_rate(&dd, (reference, current), section, section_rate, natural_rate, weight, basis, rate);
}

/// Effective resultants, the strains they come from and the stress weight `weight·ρ_r` at a point.
struct PointStress {
    n_res: Voigt,
    m_res: Voigt,
    /// `ε − ε̄` and `κ − κ̄`.
    de: Voigt,
    dk: Voigt,
    w: f64,
}

impl PointStress {
    /// Adds the point's `∂R/∂p` to `out`: [`PointStress::rate_gradient`] contracted with the
    /// local functions' derivatives.
    #[allow(clippy::too_many_arguments)]
    fn add_rate(
        &self,
        dd: &[DofDeriv; NY],
        forms: (&Forms, &Forms),
        section: &Section,
        sr: &SectionRate,
        nr: &NaturalRate,
        weight: f64,
        basis: &BasisDerivs,
        out: &mut [f64],
    ) {
        add_frame_residual(&self.rate_gradient(dd, forms, section, (sr, nr), weight), basis, out);
    }

    /// The frame gradient of the point's `∂R/∂p`: the residual's contraction (frame derivatives
    /// `dd`) with the weighted resultant rates `((w n)', (w m)')` of [`add_point_with_rate`].
    fn rate_gradient(
        &self,
        dd: &[DofDeriv; NY],
        forms: (&Forms, &Forms),
        section: &Section,
        (sr, nr): (&SectionRate, &NaturalRate),
        weight: f64,
    ) -> [f64; NY] {
        let wr = weight * nr.density_ratio;
        let mut n_p = self.n_res * wr + (sr.membrane * self.de - section.membrane * nr.strain) * self.w;
        let mut m_p = self.m_res * wr + (sr.bending * self.dk - section.bending * nr.bending) * self.w;
        // B enters n through κ − κ̄ and m through ε − ε̄.
        n_p += sr.coupling * self.dk * self.w;
        m_p += sr.coupling * self.de * self.w;
        if let Some(e) = &section.extra {
            n_p -= e.coupling * nr.bending * self.w;
            m_p -= e.coupling * nr.strain * self.w;
        }
        if let Some(h) = section.surface() {
            let (nh, mh) = surface::rate_terms(h, &sr.surface, forms.0, forms.1);
            n_p += nh * self.w;
            m_p += mh * self.w;
        }
        frame_gradient(dd, &n_p, &m_p, 1.0)
    }
}

/// Adds the point's energy; returns the resultants unless only the energy is wanted.
fn point_energy(
    reference: &Forms,
    current: &Forms,
    section: &Section,
    natural: &Natural,
    weight: f64,
    energy: &mut Energy,
    order: Order,
) -> Option<PointStress> {
    let (eps, kap) = strains(reference, current);
    let w = weight * natural.density_ratio;
    let (de, dk) = (eps - natural.strain, kap - natural.bending);
    let (n_res, m_res) = section.resultants(&de, &dk);
    // With coupling each part carries half of the coupling energy (ε − ε̄)·B(κ − κ̄).
    energy.stretching += 0.5 * w * de.dot(&n_res);
    energy.bending += 0.5 * w * dk.dot(&m_res);
    let (n_res, m_res) = match section.surface() {
        None => (n_res, m_res),
        Some(h) => {
            let (wh, nh, mh) = surface::terms(h, reference, current);
            energy.bending += w * wh;
            (n_res + nh, m_res + mh)
        }
    };
    (order != Order::Energy).then_some(PointStress { n_res, m_res, de, dk, w })
}

/// Number of frame components `y = (a₁, a₂, x,11, x,22, x,12)` × 3 Cartesian components.
const NY: usize = 15;

/// The first pseudo-DOF without membrane strain: the frame components x,αβ (index 6 on).
const MEMBRANE_FREE: usize = 6;

/// Frame DOFs `(a, i)` with `a` a first derivative (`a₁`, `a₂`) come first.
const NA: usize = 6;

/// Gradient `g_(a,i) = w (n·ε,(a,i) + m·κ,(a,i))` (15) of the energy density with respect to the
/// frame components, index `3a + i` for derivative `a ∈ (,1 ,2 ,11 ,22 ,12)` and Cartesian
/// component i: the residual of the kernel for five pseudo-functions whose derivative vectors
/// `(N,1, N,2, N,11, N,22, N,12)` are the unit vectors (every per-DOF quantity is linear in the
/// function's derivatives, so this is exact). With the rate resultants of
/// [`add_point_with_rate`] (and w = 1) it is the frame gradient of `∂R/∂p`.
fn frame_gradient(dd: &[DofDeriv; NY], n: &Voigt, m: &Voigt, w: f64) -> [f64; NY] {
    std::array::from_fn(|r| w * (n.dot(&dd[r].eps) + m.dot(&dd[r].kap)))
}

/// `R_(I,i) += Σ_a N_I,a g_(a,i)`, the sum over a in order (a = 0 … 4) for every (I, i).
fn add_frame_residual(grad: &[f64; NY], basis: &BasisDerivs, residual: &mut [f64]) {
    assert!(residual.len() >= 3 * basis.len(), "add_frame_residual: 3 residuals per local function");
    let g: [[f64; 5]; 3] = std::array::from_fn(|i| std::array::from_fn(|a| grad[3 * a + i]));
    for (r, y) in residual.chunks_exact_mut(3).zip(basis.per_function()) {
        for (ri, g) in r.iter_mut().zip(&g) {
            *ri += y[0] * g[0] + y[1] * g[1] + y[2] * g[2] + y[3] * g[3] + y[4] * g[4];
        }
    }
}

/// Weighted Hessian `H` (15×15, row-major, exactly symmetric) of the energy density with respect
/// to the frame components `y = (a₁, a₂, x,11, x,22, x,12)` (index `3a + i`, as in
/// `frame_gradient`), J per unit of the components' squares: the kernel's second derivative at a
/// point, which a model contracts with the derivatives of its own unknowns.
pub struct FrameHessian {
    hess: [f64; NY * NY],
}

impl FrameHessian {
    fn new(forms: (&Forms, &Forms), section: &Section, p: &PointStress, dd: &[DofDeriv; NY]) -> Self {
        let cur = forms.1;
        let mut hess = [0.0; NY * NY];
        // The pseudo-DOFs from MEMBRANE_FREE on (x,αβ) have no membrane strain (see
        // `frame_dof_derivs`): their membrane products are exact zeros and are skipped.
        debug_assert!(dd[MEMBRANE_FREE..].iter().all(|d| d.eps == Voigt::zeros()));
        // Indexing instead of `map` avoids copying the (large) derivative array.
        if section.is_general() {
            general_material_part(&material_matrix(forms, section), dd, &mut hess);
        } else {
            let cm: [Voigt; MEMBRANE_FREE] = std::array::from_fn(|r| section.membrane * dd[r].eps);
            let cb: [Voigt; NY] = std::array::from_fn(|r| section.bending * dd[r].kap);
            for r in 0..NY {
                for s in r..NY {
                    let bending = dd[r].kap.dot(&cb[s]);
                    hess[r * NY + s] = if s < MEMBRANE_FREE { dd[r].eps.dot(&cm[s]) + bending } else { bending };
                }
            }
        }
        add_frame_stress(cur, dd, p, &mut hess);
        for r in 0..NY {
            for s in r..NY {
                hess[r * NY + s] *= p.w;
                hess[s * NY + r] = hess[r * NY + s];
            }
        }
        FrameHessian { hess }
    }

    /// The entry `H_rs` (index `3a + i` as in [`frame_terms`]), J per unit of the components'
    /// product.
    pub fn get(&self, r: usize, s: usize) -> f64 {
        self.hess[r * NY + s]
    }

    /// `K_(I,i)(J,j) += Σ_a N_I,a G_J[a]_ij` with `G_J[a] = Σ_b N_J,b H_ab` (3×3 blocks). Each
    /// value with I < J is computed once and added at (I,i)(J,j) and (J,j)(I,i); diagonal blocks
    /// use their upper triangle only, so K stays exactly symmetric. The I < J part of a block
    /// column J is built in strips of `STRIP` functions so that both writes are contiguous.
    pub fn add_tangent(&self, basis: &BasisDerivs, tangent: &mut [f64]) {
        const STRIP: usize = 8;
        let ndof = 3 * basis.len();
        for jf in 0..basis.len() {
            let yj = frame_coeffs(basis, jf);
            let g = self.half_contract(&yj);
            for i0 in (0..jf).step_by(STRIP) {
                let len = 3 * (jf.min(i0 + STRIP) - i0);
                // strip[j][q] = K_(I,i)(J,j) for q = 3(I − i0) + i.
                let mut strip = [[0.0; 3 * STRIP]; 3];
                for q in (0..len).step_by(3) {
                    let blk = contract_block(&g, &frame_coeffs(basis, i0 + q / 3));
                    for (j, row) in strip.iter_mut().enumerate() {
                        row[q..q + 3].copy_from_slice(&[blk[j], blk[3 + j], blk[6 + j]]);
                    }
                }
                for (j, row) in strip.iter().enumerate() {
                    let start = (3 * jf + j) * ndof + 3 * i0;
                    tangent[start..start + len].iter_mut().zip(row).for_each(|(t, v)| *t += v);
                }
                for q in 0..len {
                    let start = (3 * i0 + q) * ndof + 3 * jf;
                    let col = &mut tangent[start..start + 3];
                    (0..3).for_each(|j| col[j] += strip[j][q]);
                }
            }
            let blk = contract_block(&g, &yj);
            for i in 0..3 {
                for j in i..3 {
                    tangent[(3 * jf + i) * ndof + 3 * jf + j] += blk[3 * i + j];
                    if j != i {
                        tangent[(3 * jf + j) * ndof + 3 * jf + i] += blk[3 * i + j];
                    }
                }
            }
        }
    }

    /// `G[a]_ij = Σ_b y_b H_(a,i)(b,j)` for one function's coefficients y. H is symmetric, so
    /// this reads contiguous rows `H_(b,j)·` (axpys that vectorize) and transposes the result.
    fn half_contract(&self, y: &[f64; 5]) -> [[f64; 9]; 5] {
        let mut t = [[0.0; NY]; 3];
        for (j, tj) in t.iter_mut().enumerate() {
            for (b, yb) in y.iter().enumerate() {
                let row = &self.hess[(3 * b + j) * NY..(3 * b + j + 1) * NY];
                tj.iter_mut().zip(row).for_each(|(x, h)| *x += yb * h);
            }
        }
        std::array::from_fn(|a| std::array::from_fn(|ij| t[ij % 3][3 * a + ij / 3]))
    }
}

/// The point's material matrix `∂²W/∂e∂e` for `e = (ε, κ)` (6×6): `[A B; Bᵀ D]` plus a surface
/// material's Helfrich part.
fn material_matrix(forms: (&Forms, &Forms), section: &Section) -> Matrix6<f64> {
    let mut c = laminate::stiffness_6(section);
    if let Some(h) = section.surface() {
        c += surface::hessian(h, forms.0, forms.1);
    }
    c
}

/// The material part `e,r·C e,s` of the frame Hessian (upper triangle) for a general material
/// matrix `C` (6×6 in `e = (ε, κ)`): with coupling the membrane strain of the a_α-components
/// meets the bending strain of every component, so the x,αβ-components are no longer membrane
/// free in the products.
fn general_material_part(c: &Matrix6<f64>, dd: &[DofDeriv; NY], hess: &mut [f64; NY * NY]) {
    let (a, b, d) = (c.fixed_view::<3, 3>(0, 0), c.fixed_view::<3, 3>(0, 3), c.fixed_view::<3, 3>(3, 3));
    let bt = c.fixed_view::<3, 3>(3, 0);
    let cm: [Voigt; NY] = std::array::from_fn(|s| a * dd[s].eps + b * dd[s].kap);
    let cb: [Voigt; NY] = std::array::from_fn(|s| bt * dd[s].eps + d * dd[s].kap);
    for r in 0..NY {
        for s in r..NY {
            let membrane = if r < MEMBRANE_FREE { dd[r].eps.dot(&cm[s]) } else { 0.0 };
            hess[r * NY + s] = membrane + dd[r].kap.dot(&cb[s]);
        }
    }
}

/// The 3×3 block `Σ_a y_a G[a]` (row-major).
fn contract_block(g: &[[f64; 9]; 5], y: &[f64; 5]) -> [f64; 9] {
    let mut blk = [0.0; 9];
    for (ga, ya) in g.iter().zip(y) {
        blk.iter_mut().zip(ga).for_each(|(b, v)| *b += ya * v);
    }
    blk
}

/// Cartesian component pairs `(i, j)`, i ≤ j, of the tangent's 3×3 blocks.
const PAIRS: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

/// `z[5 × 6n]` (row-major) `= [H^00 Y … H^22 Y]` for one point's Hessian and its 5 × n
/// derivatives `y` (row-major), on AVX2 where the processor has it: the rows are axpys of
/// length n, twice as wide in AVX2 registers as in the SSE2 of the default target. Only the
/// width changes (Rust never fuses a multiply and an add), so both paths give the same bits.
fn hessian_rows(z: &mut [f64], y: &[f64], hess: &[f64; NY * NY], n: usize) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2 (checked just above).
        unsafe { hessian_rows_avx2(z, y, hess, n) };
        return;
    }
    hessian_rows_any(z, y, hess, n);
}

/// [`hessian_rows_any`] with its four-column sums written in AVX2 intrinsics: left to the
/// autovectorizer, the same loop was compiled to 256-bit code in one build and to scalar code in
/// the next (an unrelated change elsewhere in the crate: 1.3·10⁹ more instructions on the roof).
/// Multiplies and adds stay separate (no FMA), so the bits equal the portable path's.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn hessian_rows_avx2(z: &mut [f64], y: &[f64], hess: &[f64; NY * NY], n: usize) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    for_each_row_block(z, y, hess, n, |head, rows, hb| {
        for k in (0..head.len()).step_by(ROW_BLOCK) {
            // SAFETY: AVX2 is enabled for this function; k + ROW_BLOCK <= head.len() <= n bounds
            // every row slice (length n) and head, so the unaligned loads and the store stay
            // inside them.
            unsafe {
                let mut acc = _mm256_setzero_pd();
                for (h, r) in hb.iter().zip(rows) {
                    acc = _mm256_add_pd(acc, _mm256_mul_pd(_mm256_set1_pd(*h), _mm256_loadu_pd(r.as_ptr().add(k))));
                }
                _mm256_storeu_pd(head.as_mut_ptr().add(k), acc);
            }
        }
    });
}

/// Columns summed together in registers by the Hessian rows' kernels.
const ROW_BLOCK: usize = 4;

/// `z`'s rows `H^(a,ij) Y` for every frame block a and component pair (i, j): the head of each
/// row (a multiple of [`ROW_BLOCK`] columns) by `head(z_row_head, y_rows, h)` with `h` the five
/// weights `H_(a,i)(b,j)`, the remaining columns here.
#[inline(always)]
fn for_each_row_block(
    z: &mut [f64],
    y: &[f64],
    hess: &[f64; NY * NY],
    n: usize,
    mut head: impl FnMut(&mut [f64], &[&[f64]; 5], &[f64; 5]),
) {
    let full = n - n % ROW_BLOCK;
    let rows: [&[f64]; 5] = std::array::from_fn(|b| &y[b * n..(b + 1) * n]);
    for (a, row) in z.chunks_exact_mut(6 * n).enumerate() {
        for (zp, &(i, j)) in row.chunks_exact_mut(n).zip(&PAIRS) {
            let h_row = &hess[(3 * a + i) * NY..(3 * a + i + 1) * NY];
            let hb: [f64; 5] = std::array::from_fn(|b| h_row[3 * b + j]);
            let (first, tail) = zp.split_at_mut(full);
            head(first, &rows, &hb);
            for (k, zc) in tail.iter_mut().enumerate() {
                *zc = hb.iter().zip(&rows).fold(0.0, |acc, (h, r)| acc + h * r[full + k]);
            }
        }
    }
}

#[inline(always)]
fn hessian_rows_any(z: &mut [f64], y: &[f64], hess: &[f64; NY * NY], n: usize) {
    // Four columns at a time, summed over b in registers (a row-at-a-time axpy reloads and
    // stores z for every b: twice the memory traffic). The five rows of y are walked in chunks,
    // so the inner loop has no index arithmetic or bounds checks (they were half of this
    // function's instructions).
    for_each_row_block(z, y, hess, n, |head, rows, hb| {
        let full = head.len();
        let [c0, c1, c2, c3, c4] = rows.map(|r| r[..full].chunks_exact(ROW_BLOCK));
        for (zc, ((((y0, y1), y2), y3), y4)) in head.chunks_exact_mut(ROW_BLOCK).zip(c0.zip(c1).zip(c2).zip(c3).zip(c4))
        {
            let mut acc = [0.0; ROW_BLOCK];
            for (h, yb) in hb.iter().zip([y0, y1, y2, y3, y4]) {
                (0..ROW_BLOCK).for_each(|l| acc[l] += h * yb[l]);
            }
            zc.copy_from_slice(&acc);
        }
    });
}

/// An element's tangent `K = Σ_q B_qᵀ H_q B_q` from its points' [`FrameHessian`]s as one matrix
/// product instead of a contraction per point (the same sums, in another order).
///
/// With `Y_q` the 5 × n derivatives `(N,1, N,2, N,11, N,22, N,12)` of the n local functions at
/// point q and `H_q^ij` the 5 × 5 part of H_q for Cartesian components (i, j), the block
/// `K^ij[I, J] = K_(I,i)(J,j) = Σ_q Y_qᵀ H_q^ij Y_q` is `Ŷᵀ Ẑ^ij`, with Ŷ the points' `Y_q` stacked
/// (5Q × n) and `Ẑ^ij` the `H_q^ij Y_q` stacked. The six pairs i ≤ j are one product
/// `Ŷᵀ [Ẑ^00 … Ẑ^22]` (n × 5Q times 5Q × 6n), which runs at the matrix-product kernel's speed; the
/// per-point contraction it replaces was bound by scalar loops (4× slower for cubics). The
/// buffers are kept between elements: nothing is allocated once they have grown.
#[derive(Debug, Default)]
pub struct TangentBatch {
    /// Local functions n.
    n: usize,
    /// Points pushed, Q.
    points: usize,
    /// `Ŷᵀ` column-major (n × 5Q): column `5q + a` is `Y_q[a, ·]`.
    y: Vec<f64>,
    /// `[Ẑ^00 … Ẑ^22]` row-major (5Q × 6n): row `5q + a`, column `p n + J` for pair p.
    z: Vec<f64>,
    /// The product (n × 6n, column-major).
    k: Vec<f64>,
}

impl TangentBatch {
    /// Starts an element with n local functions.
    pub fn start(&mut self, n: usize) {
        self.n = n;
        self.points = 0;
        self.y.clear();
    }

    /// Adds a point's Hessian `h` with the basis derivatives `basis` (n functions).
    ///
    /// # Panics
    /// If `basis` does not have the n functions of [`TangentBatch::start`].
    pub fn push(&mut self, h: &FrameHessian, basis: &BasisDerivs) {
        let n = self.n;
        assert_eq!(basis.len(), n, "TangentBatch::push: {n} functions expected");
        let y0 = self.y.len();
        for c in basis.columns() {
            self.y.extend_from_slice(c);
        }
        let y = &self.y[y0..];
        // Rows are assigned, not accumulated: z keeps its length between elements (no zeroing).
        let z0 = self.points * 5 * 6 * n;
        if self.z.len() < z0 + 5 * 6 * n {
            self.z.resize(z0 + 5 * 6 * n, 0.0);
        }
        hessian_rows(&mut self.z[z0..z0 + 5 * 6 * n], y, &h.hess, n);
        self.points += 1;
    }

    /// Adds the element's tangent to `tangent` (3n × 3n, row-major; DOF `3I + i`), exactly
    /// symmetric: each value is written to both of its places.
    pub fn add_to(&mut self, tangent: &mut [f64]) {
        let (n, rows) = (self.n, 5 * self.points);
        if rows == 0 {
            return;
        }
        self.k.resize(6 * n * n, 0.0);
        let lhs = faer::MatRef::from_column_major_slice(&self.y, n, rows);
        let rhs = faer::MatRef::from_row_major_slice(&self.z[..rows * 6 * n], rows, 6 * n);
        let dst = faer::MatMut::from_column_major_slice_mut(&mut self.k, n, 6 * n);
        faer::linalg::matmul::matmul(dst, faer::Accum::Replace, lhs, rhs, 1.0, faer::Par::Seq);
        let nd = 3 * n;
        for (p, &(i, j)) in PAIRS.iter().enumerate() {
            let kp = &self.k[p * n * n..(p + 1) * n * n];
            for jf in 0..n {
                let first = if i == j { jf } else { 0 };
                for (ifn, &v) in kp[jf * n..(jf + 1) * n].iter().enumerate().skip(first) {
                    let (r, c) = (3 * ifn + i, 3 * jf + j);
                    tangent[r * nd + c] += v;
                    if r != c {
                        tangent[c * nd + r] += v;
                    }
                }
            }
        }
    }
}

/// Adds the geometric part `n:ε,rs + m:κ,rs` (unweighted, upper triangle) of the frame Hessian.
/// It is the DOF-pair formula of the reference kernel (`tests/common/kernel_reference.rs`)
/// specialized to the pseudo-functions: the x,αβ-components enter κ only
/// linearly through `x,αβ·a₃`, so they couple only to the a_α-components, through
/// `−w_c a₃,s`; the a_α–a_α block carries the membrane stress and `−M·a₃,rs`.
fn add_frame_stress(cur: &Forms, dd: &[DofDeriv; NY], p: &PointStress, hess: &mut [f64; NY * NY]) {
    let (wm, m_vec) = moment_vector(cur, &p.m_res);
    let (a3, inv) = (&cur.normal, 1.0 / cur.jacobian);
    let m_a3 = m_vec.dot(a3);
    let m_nt: [f64; NA] = std::array::from_fn(|r| m_vec.dot(&dd[r].nt));
    // Membrane stress on the a_α–a_β block: n^αβ, Voigt [n¹¹, n²², n¹²].
    let n_ab = [[p.n_res[0], p.n_res[2]], [p.n_res[2], p.n_res[1]]];
    for r in 0..NA {
        let (dr, (al, i)) = (&dd[r], (r / 3, r % 3));
        for s in r..NA {
            let (ds, (be, j)) = (&dd[s], (s / 3, s % 3));
            let mut v = if i == j { n_ab[al][be] } else { 0.0 };
            // ã₃,rs = (e_i × e_j) for (a₁, a₂) pairs, zero within a₁ or a₂.
            if al != be {
                v -= (cross_dot(&m_vec, i, j) - m_a3 * cross_dot(a3, i, j)) * inv;
            }
            v += (m_nt[r] * ds.jac + m_nt[s] * dr.jac) * inv * inv + m_a3 * ds.n.dot(&dr.nt) * inv
                - 2.0 * m_a3 * dr.jac * ds.jac * inv * inv;
            hess[r * NY + s] += v;
        }
        for s in NA..NY {
            hess[r * NY + s] -= wm[s / 3 - 2] * dr.n[s % 3];
        }
    }
}

/// Derivatives of the current strains for the 15 pseudo-DOFs (unit derivative vectors). For the
/// x,αβ-components only `κ_αβ,r = −a₃[i]` is nonzero, so they are written out directly.
/// Filled in place: building the (2 kB) array by value and returning it cost a copy per point
/// that was 8 % of the assembly time.
fn frame_dof_derivs(cur: &Forms, dd: &mut [DofDeriv; NY]) {
    for (r, d) in dd.iter_mut().enumerate() {
        let (a, i) = (r / 3, r % 3);
        if a < 2 {
            *d = dof_deriv(cur, (a == 0) as u8 as f64, (a == 1) as u8 as f64, i);
            continue;
        }
        let mut kap = Voigt::zeros();
        kap[a - 2] = if a == 4 { -2.0 } else { -1.0 } * cur.normal[i];
        *d = DofDeriv { kap, ..Default::default() };
    }
}

/// The derivatives `(N,1, N,2, N,11, N,22, N,12)` of local function k.
fn frame_coeffs(basis: &BasisDerivs, k: usize) -> [f64; 5] {
    basis.columns().map(|c| c[k])
}

/// Current surface derivatives `a = A + Σ_I N_I,· u_I` from the local displacements `u`
/// (length 3n, `u[3I+i]`).
pub fn current_frame(reference: &SurfaceFrame, basis: &BasisDerivs, u: &[f64]) -> SurfaceFrame {
    assert!(u.len() >= 3 * basis.len(), "current_frame: 3 displacements per local function");
    let mut f = *reference;
    for (uk, y) in u.chunks_exact(3).zip(basis.per_function()) {
        let uk = V3::new(uk[0], uk[1], uk[2]);
        f.a[0] += y[0] * uk;
        f.a[1] += y[1] * uk;
        f.da[0] += y[2] * uk;
        f.da[1] += y[3] * uk;
        f.da[2] += y[4] * uk;
    }
    f
}
