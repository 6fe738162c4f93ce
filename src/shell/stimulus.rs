//! Stimuli as natural fundamental forms `ā`, `b̄` and the stress amplification ρ/ρ₀
//! (THEORY §2, §3). Everything here is evaluated once per quadrature point and parameter value.

use crate::shell::laminate::Laminate;
use crate::shell::material::Multilayer;
use crate::shell::{Forms, Natural, V3};
use crate::study::expr::{Field, PointVars};

/// A compiled stimulus.
// One per model: boxing the large variant would only add an indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Stimulus {
    /// No stimulus: ā = A, b̄ = B.
    None,
    /// Principal natural stretches and curvatures along `d₁`, `d₂` (isotropic: both equal).
    Principal {
        /// Direction of `d₁`; `None` for an isotropic stimulus (any frame).
        direction: Option<Direction>,
        /// λ̄₁, λ̄₂.
        stretch: [Field; 2],
        /// k̄₁, k̄₂ in 1/m, > 0 curling toward +a₃.
        curvature: [Field; 2],
        /// ρ/ρ₀.
        density: Density,
    },
    /// Fibre families `(d_k, λ̄_k)` whose natural strains add up to one natural metric,
    /// `ā = A + Σ_k (λ̄_k² − 1) d_k ⊗ d_k` (ε̄ = Σ ½(λ̄_k² − 1) d_k⊗d_k), with b̄ = B: a balanced
    /// pair ±φ has no shear in the fibres' mean frame, a single family does.
    Fibres {
        /// Each family's direction and natural stretch along it.
        families: Vec<(Direction, Field)>,
        /// ρ/ρ₀ (`Growth`: the natural area stretch √(det ā / det A)).
        density: Density,
    },
    /// Full natural forms in the material frame `d₁ = direction`, `d₂ = a₃ × d₁`: the natural
    /// metric `ā = Σ ā_ij d_i ⊗ d_j` and the natural curvature `b̄ = B + Σ k̄_ij d_i ⊗ d_j`
    /// (covariant components `[11, 22, 12]`, k̄ in 1/m, > 0 curling toward +a₃; k̄₁₂ a natural
    /// twist).
    Tensor {
        /// Direction of `d₁`.
        direction: Direction,
        /// `[ā₁₁, ā₂₂, ā₁₂]` in the frame (dimensionless; the identity is no stretch).
        metric: [Field; 3],
        /// `[k̄₁₁, k̄₂₂, k̄₁₂]` in the frame, 1/m.
        curvature: [Field; 3],
        /// ρ/ρ₀ (`Growth`: √(det ā / det A)).
        density: Density,
    },
    /// The plies' own expansions (in their fibre frames) times `amount`, as the laminate's
    /// natural strains ([`Laminate::natural`]).
    Plies {
        /// The laminate.
        laminate: Laminate,
        /// Stimulus amount (dimensionless).
        amount: f64,
    },
}

/// Direction `d₁` of an anisotropic stimulus or a laminate's material direction.
#[derive(Clone, Debug)]
pub enum Direction {
    /// Along parameter line u (0) or v (1).
    Parameter(usize),
    /// A Cartesian vector projected on the tangent plane.
    Vector(V3),
    /// At an angle (degrees, a field: constant or varying over the surface) from parameter line
    /// u (0) or v (1), right-handed about +a₃: on a cylinder with u along the axis, a helix.
    Angle {
        /// The parameter line the angle is measured from.
        from: usize,
        /// The angle, degrees.
        degrees: Field,
    },
}

/// Stress amplification rule.
#[derive(Clone, Debug)]
pub enum Density {
    /// ρ_r = 1 (swelling, heating, voltage).
    One,
    /// Density-preserving growth: ρ_r = λ̄₁ λ̄₂.
    Growth,
    /// A given field.
    Field(Field),
}

impl Stimulus {
    /// Natural strains at a point with reference forms `reference` and position variables `at`.
    pub fn natural(&self, reference: &Forms, at: &PointVars) -> Result<Natural, String> {
        let (direction, stretch, curvature, density) = match self {
            Stimulus::None => return Ok(Natural::none()),
            Stimulus::Plies { laminate, amount } => return laminate.natural(reference, at, *amount),
            Stimulus::Fibres { families, density } => return fibres_natural(reference, at, families, density),
            Stimulus::Tensor { direction, metric, curvature, density } => {
                return tensor_natural(reference, at, direction, metric, curvature, density)
            }
            Stimulus::Principal { direction, stretch, curvature, density } => (direction, stretch, curvature, density),
        };
        let lam = [stretch[0].eval(at)?, stretch[1].eval(at)?];
        let kap = [curvature[0].eval(at)?, curvature[1].eval(at)?];
        if lam.iter().any(|l| *l <= 0.0) {
            return Err(format!("natural stretch must be positive, got {lam:?} at x = {:?}", &at.values[..3]));
        }
        let c = principal_frame(reference, direction.as_ref(), at)?;
        let (abar, bbar) = natural_forms(reference, &c, lam, kap);
        let rho = match density {
            Density::One => 1.0,
            Density::Growth => lam[0] * lam[1],
            Density::Field(f) => f.eval(at)?,
        };
        Ok(Natural::from_forms(reference, abar, bbar, rho))
    }
}

/// Covariant components `c[i][α] = d_i · A_α` of an orthonormal tangent frame `d₁`, `d₂ = A₃ × d₁`
/// at a point with position variables `at` (an angle field is evaluated there).
pub fn principal_frame(
    reference: &Forms,
    direction: Option<&Direction>,
    at: &PointVars,
) -> Result<[[f64; 2]; 2], String> {
    let [a1, a2] = reference.frame.a;
    let n = reference.normal;
    let raw = match direction {
        None | Some(Direction::Parameter(0)) | Some(Direction::Angle { from: 0, .. }) => a1,
        Some(Direction::Parameter(_)) | Some(Direction::Angle { .. }) => a2,
        Some(Direction::Vector(v)) => v - n * n.dot(v),
    };
    let len = raw.norm();
    if !(len > 1e-9 * a1.norm().max(a2.norm())) {
        return Err("stimulus direction is normal to the surface at a point: it has no tangential part".into());
    }
    let mut d1 = raw / len;
    if let Some(Direction::Angle { degrees, .. }) = direction {
        let (s, c) = degrees.eval(at)?.to_radians().sin_cos();
        d1 = d1 * c + n.cross(&d1) * s;
    }
    let d2 = n.cross(&d1);
    Ok([[d1.dot(&a1), d1.dot(&a2)], [d2.dot(&a1), d2.dot(&a2)]])
}

/// The covariant components `[11, 22, 12]` of `Σ_ij t_ij d_i ⊗ d_j` for a symmetric tensor with
/// frame components `t = [t₁₁, t₂₂, t₁₂]` and the frame's covariant components `c`
/// ([`principal_frame`]).
pub fn from_frame(c: &[[f64; 2]; 2], t: [f64; 3]) -> V3 {
    let m = [[t[0], t[2]], [t[2], t[1]]];
    let f = |a: usize, b: usize| (0..2).map(|i| (0..2).map(|j| m[i][j] * c[i][a] * c[j][b]).sum::<f64>()).sum::<f64>();
    V3::new(f(0, 0), f(1, 1), f(0, 1))
}

/// ρ_r for a natural metric `abar`: `Growth` is the natural area stretch √(det ā / det A).
fn density_ratio(density: &Density, reference: &Forms, abar: &V3, at: &PointVars) -> Result<f64, String> {
    Ok(match density {
        Density::One => 1.0,
        Density::Growth => {
            let det = |m: &V3| m[0] * m[1] - m[2] * m[2];
            (det(abar) / det(&reference.metric)).sqrt()
        }
        Density::Field(f) => f.eval(at)?,
    })
}

/// A natural metric must be positive definite (a real stretch).
fn check_metric(abar: &V3, at: &PointVars) -> Result<(), String> {
    if abar[0] > 0.0 && abar[0] * abar[1] - abar[2] * abar[2] > 0.0 {
        return Ok(());
    }
    Err(format!("the natural metric {abar:?} is not positive definite at x = {:?}", &at.values[..3]))
}

/// [`Stimulus::Fibres`] at a point.
fn fibres_natural(
    reference: &Forms,
    at: &PointVars,
    families: &[(Direction, Field)],
    density: &Density,
) -> Result<Natural, String> {
    let mut abar = reference.metric;
    for (direction, stretch) in families {
        let lam = stretch.eval(at)?;
        if lam <= 0.0 {
            return Err(format!("natural stretch must be positive, got {lam} at x = {:?}", &at.values[..3]));
        }
        let c = principal_frame(reference, Some(direction), at)?;
        abar += from_frame(&c, [lam * lam - 1.0, 0.0, 0.0]);
    }
    check_metric(&abar, at)?;
    let rho = density_ratio(density, reference, &abar, at)?;
    Ok(Natural::from_forms(reference, abar, reference.curvature, rho))
}

/// [`Stimulus::Tensor`] at a point.
fn tensor_natural(
    reference: &Forms,
    at: &PointVars,
    direction: &Direction,
    metric: &[Field; 3],
    curvature: &[Field; 3],
    density: &Density,
) -> Result<Natural, String> {
    let c = principal_frame(reference, Some(direction), at)?;
    let eval3 = |f: &[Field; 3]| -> Result<[f64; 3], String> { Ok([f[0].eval(at)?, f[1].eval(at)?, f[2].eval(at)?]) };
    let abar = from_frame(&c, eval3(metric)?);
    check_metric(&abar, at)?;
    let bbar = reference.curvature + from_frame(&c, eval3(curvature)?);
    let rho = density_ratio(density, reference, &abar, at)?;
    Ok(Natural::from_forms(reference, abar, bbar, rho))
}

/// `ā_αβ = Σ λ̄_i² c_iα c_iβ` and `b̄_αβ = √(λ̄₁λ̄₂) B_αβ + Σ λ̄_i² k̄_i c_iα c_iβ` as `[11, 22, 12]`.
///
/// For λ̄₁ = λ̄₂ this is THEORY §2's isotropic form `b̄ = λ̄B + λ̄²k̄A` (a uniformly dilated curved
/// shell stays stress-free); for λ̄ = 1 it is THEORY's anisotropic form `B + Σ k̄_i d_i⊗d_i`.
pub fn natural_forms(reference: &Forms, c: &[[f64; 2]; 2], lam: [f64; 2], kap: [f64; 2]) -> (V3, V3) {
    let sym = |w: [f64; 2]| from_frame(c, [w[0], w[1], 0.0]);
    // Equal principal values make the frame irrelevant: use the metric itself, so that an
    // inactive stimulus (λ̄ = 1, k̄ = 0) reproduces A and B exactly, not to round-off.
    let a2 = [lam[0] * lam[0], lam[1] * lam[1]];
    let abar = if a2[0] == a2[1] { reference.metric * a2[0] } else { sym(a2) };
    let k2 = [a2[0] * kap[0], a2[1] * kap[1]];
    let kbar = if k2[0] == k2[1] { reference.metric * k2[0] } else { sym(k2) };
    let bbar =
        if lam[0] == lam[1] { reference.curvature * lam[0] } else { reference.curvature * (lam[0] * lam[1]).sqrt() }
            + kbar;
    (abar, bbar)
}

/// Equivalent monolayer of a multilayer whose layer expansions are scaled by `amount`
/// (THEORY §3): natural stretches `λ̄_k = 1 + Σ E_i t_i e_ik / Σ E_i t_i` and natural curvatures
/// `k̄_k = −Σ E_i e_ik ∫(z−z_n)dz / Σ E_i ∫(z−z_n)²dz` (1/m, > 0 toward +a₃).
///
/// The minus sign makes the section bend away from its more-expanding side (THEORY's physical
/// statement): with z along +a₃, a top layer that expands more gives k̄ < 0. THEORY's bilayer
/// formula gives the magnitude.
pub fn equivalent_monolayer(section: &Multilayer, amount: f64) -> ([f64; 2], [f64; 2]) {
    let (em, eb) = (section.membrane_modulus(), section.bending_modulus());
    let lam = [0, 1].map(|k| 1.0 + amount * section.expansion_force(k) / em);
    let kap = [0, 1].map(|k| -amount * section.expansion_moment(k) / eb);
    (lam, kap)
}

/// Natural stretch of a free dielectric film of a homogeneous section under voltage V (V) with
/// permittivity ε (F/m): Maxwell stress `p = ε (V/t)²` squeezes the thickness and the in-plane
/// strain of a free film is `e = ν p / E` (linear isotropic, incompressible limit e = p/(2E)),
/// so that `ε̄ = e A`, i.e. `λ̄ = √(1 + 2e)`.
pub fn dielectric_stretch(section: &Multilayer, voltage: f64, permittivity: f64) -> f64 {
    let t = section.thickness;
    let young = section.layers[0].young;
    let p = permittivity * (voltage / t).powi(2);
    (1.0 + 2.0 * section.poisson * p / young).sqrt()
}
