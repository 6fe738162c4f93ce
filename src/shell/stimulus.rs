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
    /// The plies' own expansions (in their fibre frames) times `amount`, as the laminate's
    /// natural strains ([`Laminate::natural`]).
    Plies {
        /// The laminate.
        laminate: Laminate,
        /// Stimulus amount (dimensionless).
        amount: f64,
    },
}

/// Direction `d₁` of an anisotropic stimulus.
#[derive(Clone, Debug, PartialEq)]
pub enum Direction {
    /// Along parameter line u (0) or v (1).
    Parameter(usize),
    /// A Cartesian vector projected on the tangent plane.
    Vector(V3),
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
            Stimulus::Plies { laminate, amount } => return laminate.natural(reference, *amount),
            Stimulus::Principal { direction, stretch, curvature, density } => (direction, stretch, curvature, density),
        };
        let lam = [stretch[0].eval(at)?, stretch[1].eval(at)?];
        let kap = [curvature[0].eval(at)?, curvature[1].eval(at)?];
        if lam.iter().any(|l| *l <= 0.0) {
            return Err(format!("natural stretch must be positive, got {lam:?} at x = {:?}", &at.values[..3]));
        }
        let c = principal_frame(reference, direction.as_ref())?;
        let (abar, bbar) = natural_forms(reference, &c, lam, kap);
        let rho = match density {
            Density::One => 1.0,
            Density::Growth => lam[0] * lam[1],
            Density::Field(f) => f.eval(at)?,
        };
        Ok(Natural::from_forms(reference, abar, bbar, rho))
    }
}

/// Covariant components `c[i][α] = d_i · A_α` of an orthonormal tangent frame `d₁`, `d₂ = A₃ × d₁`.
pub fn principal_frame(reference: &Forms, direction: Option<&Direction>) -> Result<[[f64; 2]; 2], String> {
    let [a1, a2] = reference.frame.a;
    let n = reference.normal;
    let raw = match direction {
        None | Some(Direction::Parameter(0)) => a1,
        Some(Direction::Parameter(_)) => a2,
        Some(Direction::Vector(v)) => v - n * n.dot(v),
    };
    let len = raw.norm();
    if !(len > 1e-9 * a1.norm().max(a2.norm())) {
        return Err("stimulus direction is normal to the surface at a point: it has no tangential part".into());
    }
    let d1 = raw / len;
    let d2 = n.cross(&d1);
    Ok([[d1.dot(&a1), d1.dot(&a2)], [d2.dot(&a1), d2.dot(&a2)]])
}

/// `ā_αβ = Σ λ̄_i² c_iα c_iβ` and `b̄_αβ = √(λ̄₁λ̄₂) B_αβ + Σ λ̄_i² k̄_i c_iα c_iβ` as `[11, 22, 12]`.
///
/// For λ̄₁ = λ̄₂ this is THEORY §2's isotropic form `b̄ = λ̄B + λ̄²k̄A` (a uniformly dilated curved
/// shell stays stress-free); for λ̄ = 1 it is THEORY's anisotropic form `B + Σ k̄_i d_i⊗d_i`.
pub fn natural_forms(reference: &Forms, c: &[[f64; 2]; 2], lam: [f64; 2], kap: [f64; 2]) -> (V3, V3) {
    let sym = |w: [f64; 2]| {
        let f = |a: usize, b: usize| w[0] * c[0][a] * c[0][b] + w[1] * c[1][a] * c[1][b];
        V3::new(f(0, 0), f(1, 1), f(0, 1))
    };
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
