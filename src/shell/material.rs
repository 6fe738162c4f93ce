//! Section stiffness from the material: homogeneous, a multilayer of isotropic layers reduced
//! to an equivalent monolayer about its neutral plane (THEORY §3; the reference surface is the
//! neutral surface, so there is no membrane–bending coupling), or a laminate of orthotropic
//! plies about its mid-plane ([`Laminate`], THEORY §8), or a surface material of
//! two-dimensional moduli with Helfrich bending ([`SurfaceMaterial`]).

use crate::shell::laminate::Laminate;
use crate::shell::surface::SurfaceMaterial;
use crate::shell::{lame_plane_stress, Forms, Section};
use crate::study::expr::PointVars;

/// Through-thickness description of a section.
#[derive(Clone, Debug)]
pub enum SectionModel {
    /// Isotropic layers with one Poisson's ratio (one layer: a homogeneous section).
    Layers(Multilayer),
    /// Orthotropic plies.
    Plies(Laminate),
    /// Two-dimensional moduli, Helfrich bending.
    Surface(SurfaceMaterial),
}

impl SectionModel {
    /// Layers stacked bottom to top (see [`Multilayer::stacked`]).
    pub fn stacked(poisson: f64, layers: &[(f64, f64, [f64; 2])]) -> Self {
        SectionModel::Layers(Multilayer::stacked(poisson, layers))
    }

    /// Section stiffness on the reference forms at a point with position variables `at`.
    /// Errors: a laminate whose material direction has no tangential part there.
    pub fn section(&self, reference: &Forms, at: &PointVars) -> Result<Section, String> {
        match self {
            SectionModel::Layers(m) => Ok(m.section(reference)),
            SectionModel::Plies(l) => l.section(reference, at),
            SectionModel::Surface(m) => Ok(m.section(reference)),
        }
    }

    /// The multilayer, None for a laminate or a surface material.
    pub fn layers(&self) -> Option<&Multilayer> {
        match self {
            SectionModel::Layers(m) => Some(m),
            SectionModel::Plies(_) | SectionModel::Surface(_) => None,
        }
    }

    /// Whether the section is isotropic in the surface (layers or a surface material, not plies).
    pub fn is_isotropic(&self) -> bool {
        !matches!(self, SectionModel::Plies(_))
    }

    /// Membrane (two-dimensional Young's) modulus, N/m: `E t` of layers, `Y` of a surface
    /// material; None for a laminate (anisotropic).
    pub fn membrane_modulus(&self) -> Option<f64> {
        match self {
            SectionModel::Layers(m) => Some(m.membrane_modulus()),
            SectionModel::Surface(m) => Some(m.young()),
            SectionModel::Plies(_) => None,
        }
    }
}

/// One layer, through-thickness coordinate z along +a₃ measured from the bottom face.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Bottom and top of the layer, m (z = 0 is the bottom face).
    pub z: (f64, f64),
    /// Young's modulus, Pa.
    pub young: f64,
    /// Expansion strains along the stimulus directions at full amount.
    pub expansion: [f64; 2],
}

/// Isotropic layers through the thickness.
#[derive(Clone, Debug, PartialEq)]
pub struct Multilayer {
    /// Poisson's ratio (common to all layers).
    pub poisson: f64,
    /// Total thickness t, m.
    pub thickness: f64,
    /// Layers (one for a homogeneous section).
    pub layers: Vec<Layer>,
    /// Neutral plane z_n = Σ E_i ∫ z dz / Σ E_i t_i, m from the bottom face.
    pub neutral: f64,
}

impl Multilayer {
    /// Layers stacked bottom to top, each `(thickness m, Young's modulus Pa, expansion strains
    /// along the stimulus directions at full amount)`, with one Poisson's ratio.
    pub fn stacked(poisson: f64, layers: &[(f64, f64, [f64; 2])]) -> Self {
        let mut z = 0.0;
        let layers: Vec<Layer> = layers
            .iter()
            .map(|&(t, young, expansion)| {
                let l = Layer { z: (z, z + t), young, expansion };
                z += t;
                l
            })
            .collect();
        let stiff: f64 = layers.iter().map(|l| l.young * (l.z.1 - l.z.0)).sum();
        let moment: f64 = layers.iter().map(|l| l.young * 0.5 * (l.z.1 * l.z.1 - l.z.0 * l.z.0)).sum();
        Multilayer { poisson, thickness: z, layers, neutral: moment / stiff }
    }

    /// `Σ E_i t_i`, N/m · (1/strain): the membrane modulus–thickness product.
    pub fn membrane_modulus(&self) -> f64 {
        self.layers.iter().map(|l| l.young * (l.z.1 - l.z.0)).sum()
    }

    /// `Σ E_i ∫ (z − z_n)² dz`, N·m: the bending modulus (without the 1/(1−ν²)).
    pub fn bending_modulus(&self) -> f64 {
        let zn = self.neutral;
        self.layers.iter().map(|l| l.young * ((l.z.1 - zn).powi(3) - (l.z.0 - zn).powi(3)) / 3.0).sum()
    }

    /// `Σ E_i e_i,k ∫ (z − z_n) dz` for stimulus direction k at unit amount.
    pub fn expansion_moment(&self, k: usize) -> f64 {
        let zn = self.neutral;
        self.layers.iter().map(|l| l.young * l.expansion[k] * 0.5 * ((l.z.1 - zn).powi(2) - (l.z.0 - zn).powi(2))).sum()
    }

    /// `Σ E_i t_i e_i,k` for stimulus direction k at unit amount.
    pub fn expansion_force(&self, k: usize) -> f64 {
        self.layers.iter().map(|l| l.young * l.expansion[k] * (l.z.1 - l.z.0)).sum()
    }

    /// Equivalent-monolayer Young's moduli (membrane, bending), Pa: `(λ̄, μ)ᵐ = (1/t) Σ t_i (λ̄_i, μ_i)`,
    /// `(λ̄, μ)ᵇ = (12/t³) Σ (λ̄_i, μ_i) ∫ (z − z_n)² dz`.
    pub fn equivalent_young(&self) -> (f64, f64) {
        let t = self.thickness;
        (self.membrane_modulus() / t, 12.0 * self.bending_modulus() / (t * t * t))
    }

    /// Section stiffness on the reference forms at a point.
    pub fn section(&self, reference: &Forms) -> Section {
        let (em, eb) = self.equivalent_young();
        let lm = lame_plane_stress(em, self.poisson);
        let lb = lame_plane_stress(eb, self.poisson);
        Section::layered(reference, lm, lb, self.thickness)
    }

    /// Bending stiffness D = E t³ / (12 (1 − ν²)) of the equivalent monolayer, N·m.
    pub fn bending_stiffness(&self) -> f64 {
        self.bending_modulus() / (1.0 - self.poisson * self.poisson)
    }
}
