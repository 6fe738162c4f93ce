//! The study file: one JSON document describing a shell scene and what to compute.
//!
//! Units: any consistent set; the README and the studies use SI (m, N, Pa, V, F/m). Angles in
//! study files are in degrees (`*_deg` fields). Unknown fields are errors.

use super::json::describe;
use super::messages::at;
use serde::de::Error as _;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// A whole study.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Short name, used in result files.
    pub name: String,
    /// Free text: what the study is and which way the normal points.
    #[serde(default)]
    pub description: String,
    /// Reference surface.
    pub geometry: GeometrySpec,
    /// Which model discretizes it: `patch` (default), `axisymmetric` (the shell of revolution,
    /// for axisymmetric geometry, supports, loads and stimulus), or `auto` (the axisymmetric one
    /// where the study allows it, else the patch; the choice and its reason go to result.json).
    #[serde(default)]
    pub model: ModelChoice,
    /// Field degree and elements.
    pub discretization: DiscretizationSpec,
    /// Material and thickness (or layers).
    pub material: MaterialSpec,
    /// Non-mechanical stimulus as natural forms (none by default).
    #[serde(default)]
    pub stimulus: Option<StimulusSpec>,
    /// A geometric imperfection of the reference surface (none by default).
    #[serde(default)]
    pub imperfection: Option<ImperfectionSpec>,
    /// Named constants usable in expressions; each can be the study parameter (`/constants/NAME`).
    #[serde(default)]
    pub constants: BTreeMap<String, f64>,
    /// Named points, in patch parameters.
    #[serde(default)]
    pub points: BTreeMap<String, PointSpec>,
    /// Supports; edges and points not listed are free.
    #[serde(default)]
    pub supports: Vec<SupportSpec>,
    /// Mechanical loads, all scaled by the load factor.
    #[serde(default)]
    pub loads: Vec<LoadSpec>,
    /// The scalar parameter that is stepped.
    pub parameter: ParameterSpec,
    /// Newton and stepping settings.
    #[serde(default)]
    pub solver: SolverSpec,
    /// Path-following settings (method "continuation").
    #[serde(default)]
    pub continuation: ContinuationSpec,
    /// Stability output along the path.
    #[serde(default)]
    pub stability: StabilitySpec,
    /// A critical curve: the first critical point of the path for each value of a second parameter.
    #[serde(default)]
    pub critical_curve: Option<CriticalCurveSpec>,
    /// Named scalar outputs recorded at every step.
    pub outputs: Vec<OutputSpec>,
    /// Figures (`stimshell plot`): analytic reference curves drawn with the results.
    #[serde(default)]
    pub plot: Option<PlotSpec>,
}

/// The model of a study (`/model`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ModelChoice {
    /// The 2-D tensor-product patch.
    #[default]
    Patch,
    /// The shell of revolution with its circumferential families (`model::axisymmetric`).
    Axisymmetric,
    /// The axisymmetric model where the study allows it, else the patch.
    Auto,
}

/// What `stimshell plot` adds to the computed curves.
#[derive(Clone, Debug, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// Analytic reference curves y(p), drawn thin and grey on the bifurcation diagram of `y`.
    #[serde(default)]
    pub references: Vec<ReferenceSpec>,
}

/// An analytic reference curve of one output against the study parameter.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Legend text, e.g. `"thin-plate limit"`.
    pub label: String,
    /// The output (a name in `outputs`) the curve is a reference for.
    pub y: String,
    /// Expression of the parameter `p` (and the study's constants), in the output's units.
    pub expression: String,
    /// Parameter interval `[from, to]` to draw over; default `[start, end]` of the parameter.
    #[serde(default)]
    pub range: Option<[f64; 2]>,
}

tagged_enum! {
    "geometry";
    /// Reference surface constructors (THEORY §1 sign note: each says where its normal points).
    pub enum GeometrySpec {
        /// Flat rectangle `[0,lx]×[0,ly]` in z = 0; u along x, v along y, normal +z.
        Rectangle { lx: f64, ly: f64 },
        /// Open cylindrical panel, axis x, u along the axis, v along the arc from −angle/2 to angle/2
        /// about the crown on +z (or from `from_deg` to `from_deg + angle_deg`, θ = 0 on +z,
        /// positive toward +y); normal points away from the axis.
        CylindricalPanel {
            radius: f64,
            length: f64,
            angle_deg: f64,
            #[serde(default)]
            from_deg: Option<f64>,
        },
        /// Closed cylinder, axis x; closed in v.
        Cylinder { radius: f64, length: f64 },
        /// Annulus or sector in z = 0, u radial, v azimuthal (closed when angle_deg = 360 unless
        /// `slit`: then open along θ = 0, its edges v0 and v1 the cut's two lips), normal +z.
        Annulus {
            inner: f64,
            outer: f64,
            angle_deg: f64,
            #[serde(default)]
            slit: bool,
        },
        /// Patch of a sphere about the origin between polar angles `polar_deg` (from +z; 0 is
        /// the pole, a degenerate row) and azimuths `azimuth_deg` (from +x toward +y), open in
        /// both directions; u polar, v azimuthal, normal outward.
        SphericalPatch { radius: f64, polar_deg: [f64; 2], azimuth_deg: [f64; 2] },
        /// Spherical cap about +z (pole at u = 0), closed in v.
        SphericalCap { radius: f64, polar_angle_deg: f64 },
        /// Hemisphere about +z.
        Hemisphere { radius: f64 },
        /// Spherical zone between two polar angles, closed in v.
        SphericalZone { radius: f64, polar_min_deg: f64, polar_max_deg: f64 },
        /// Closed capsule about z: a cylinder of `radius` and `length` (between z = ∓length/2)
        /// closed by hemispherical caps; u along the meridian from the pole on +z (u = 0) to the
        /// pole on −z (u = 1), three spans (cap, cylinder, cap); v azimuthal, closed; normal
        /// outward.
        Capsule { radius: f64, length: f64 },
        /// Doubly curved lobe: a circular-arc meridian revolved about x.
        BarrelLobe { radius: f64, length: f64, bulge: f64, angle_deg: f64 },
        /// A NURBS patch given by its control net (index i + n_u j).
        ControlNet {
            degree: [usize; 2],
            knots: [Vec<f64>; 2],
            points: Vec<[f64; 3]>,
            #[serde(default)]
            weights: Option<Vec<f64>>,
            #[serde(default)]
            closed: [bool; 2],
        },
    }
}

/// Displacement field: B-spline degree (C^{degree−1}, ≥ 2 for Kirchhoff–Love) and elements per direction.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DiscretizationSpec {
    /// Polynomial degree in both directions (2 to 5); default 3.
    #[serde(default = "default_degree")]
    pub degree: usize,
    /// Elements per direction `[n_u, n_v]`; each must be a multiple of the geometry's spans.
    pub elements: [usize; 2],
    /// Gauss points per direction and element; default degree + 1.
    #[serde(default)]
    pub quadrature: Option<usize>,
}

fn default_degree() -> usize {
    3
}

/// Material, plane-stress Saint-Venant–Kirchhoff: homogeneous (`young`, `thickness`,
/// `poisson`), isotropic layers about their neutral plane (`layers`, `poisson`), or an
/// orthotropic laminate about its mid-plane (`plies`, optional `direction`; THEORY §8).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Poisson's ratio (common to all layers), in (−1, 0.5]; not with `plies` (each ply has its own).
    #[serde(default)]
    pub poisson: Option<f64>,
    /// Young's modulus, Pa (homogeneous section).
    #[serde(default)]
    pub young: Option<f64>,
    /// Thickness, m (homogeneous section).
    #[serde(default)]
    pub thickness: Option<f64>,
    /// Layers from bottom (−a₃ side) to top (+a₃ side), THEORY §3.
    #[serde(default)]
    pub layers: Option<Vec<LayerSpec>>,
    /// Orthotropic plies from bottom (−a₃ side) to top (+a₃ side), the reference surface at
    /// their mid-plane (THEORY §8).
    #[serde(default)]
    pub plies: Option<Vec<PlySpec>>,
    /// The material direction the ply angles are measured from (`"u"`, `"v"` or a vector
    /// projected on the surface); default `"u"`. Only with `plies`.
    #[serde(default)]
    pub direction: Option<DirectionSpec>,
    /// A surface material of two-dimensional moduli with Helfrich bending, instead of a
    /// thickness and three-dimensional moduli.
    #[serde(default)]
    pub surface: Option<SurfaceSpec>,
}

/// A surface material: bending energy `(κ/2)(2H − 2c₀)² + κ_G K` per current area (Helfrich,
/// H the mean and K the Gaussian curvature of the current surface), stretching by an area
/// modulus and a shear modulus (`area`, `shear`) or by a two-dimensional Young's modulus and
/// Poisson's ratio (`young`, `poisson`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    /// Bending modulus κ, N·m (J).
    pub bending: f64,
    /// Gaussian modulus κ_G, N·m (J); any sign (a flat or open surface is stable for
    /// −2κ < κ_G < 0). A thin isotropic plate has κ_G = (ν − 1)κ.
    #[serde(default)]
    pub gaussian: f64,
    /// Spontaneous mean curvature c₀, 1/m (> 0 bending toward +a₃); default 0.
    #[serde(default)]
    pub spontaneous_curvature: Option<f64>,
    /// Instead of c₀: the curvature c_S (1/m) of the sphere that is the stress-free shape, which
    /// sets `c₀ = c_S (1 + κ_G/(2κ))` (THEORY §7).
    #[serde(default)]
    pub sphere_curvature: Option<f64>,
    /// Area (two-dimensional bulk) modulus χ, N/m.
    #[serde(default)]
    pub area: Option<f64>,
    /// Shear modulus μ, N/m.
    #[serde(default)]
    pub shear: Option<f64>,
    /// Two-dimensional Young's modulus Y, N/m (with `poisson`).
    #[serde(default)]
    pub young: Option<f64>,
    /// Two-dimensional Poisson's ratio, in (−1, 1) (with `young`).
    #[serde(default)]
    pub poisson: Option<f64>,
}

/// One orthotropic ply of a laminate.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlySpec {
    /// Thickness, m.
    pub thickness: f64,
    /// Young's modulus along the fibre E₁, Pa.
    pub young_1: f64,
    /// Young's modulus across the fibre E₂, Pa.
    pub young_2: f64,
    /// In-plane shear modulus G₁₂, Pa.
    pub shear_12: f64,
    /// Major Poisson's ratio ν₁₂ (ν₂₁ = ν₁₂ E₂/E₁); ν₁₂ν₂₁ < 1.
    pub poisson_12: f64,
    /// Fibre angle from the material direction about +a₃, degrees; default 0.
    #[serde(default)]
    pub angle_deg: f64,
    /// Expansion strains `[e₁, e₂]` along and across the fibre at full stimulus amount (Green–
    /// Lagrange); used by the `layers` stimulus.
    #[serde(default)]
    pub expansion: [f64; 2],
    /// The ply's own natural curvatures `[k₁, k₂]` along and across the fibre at full stimulus
    /// amount, 1/m (> 0 curling toward +a₃); used by the `layers` stimulus.
    #[serde(default)]
    pub curvature: [f64; 2],
}

/// One layer of a multilayer section.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// Thickness, m.
    pub thickness: f64,
    /// Young's modulus, Pa.
    pub young: f64,
    /// In-plane expansion strains `[e₁, e₂]` along the stimulus directions `d₁, d₂` at full
    /// stimulus amount (e.g. 0.07 = 7 % longer); used by the `layers` stimulus.
    #[serde(default)]
    pub expansion: [f64; 2],
}

/// A scalar field in a study: a number or an expression string (see `expr`).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum FieldSpec {
    /// Constant.
    Number(f64),
    /// Expression of x, y, z, r, theta, u, v and the study's constants.
    Expr(String),
}

impl<'de> Deserialize<'de> for FieldSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Value::deserialize(d)? {
            Value::String(s) => Ok(FieldSpec::Expr(s)),
            v => v.as_f64().map(FieldSpec::Number).ok_or_else(|| {
                D::Error::custom(format!("must be a number or an expression string, got {}", describe(&v)))
            }),
        }
    }
}

/// In-plane direction `d₁` of an anisotropic stimulus (`d₂ = a₃ × d₁`) or of a laminate.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum DirectionSpec {
    /// `"u"` or `"v"`: along the patch parameter line.
    Parameter(String),
    /// A Cartesian vector, projected on the tangent plane.
    Vector([f64; 3]),
    /// `{"from": "u" | "v", "angle_deg": field}`: at an angle (degrees, a number or an
    /// expression of position) from the parameter line, right-handed about +a₃ (a helix angle
    /// on a cylinder).
    Angle {
        /// `"u"` or `"v"`.
        from: String,
        /// Degrees.
        angle_deg: FieldSpec,
    },
}

impl<'de> Deserialize<'de> for DirectionSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(d)?;
        match &v {
            Value::String(s) if s == "u" || s == "v" => return Ok(DirectionSpec::Parameter(s.clone())),
            Value::Array(a) if a.len() == 3 => {
                if let [Some(x), Some(y), Some(z)] = [a[0].as_f64(), a[1].as_f64(), a[2].as_f64()] {
                    return Ok(DirectionSpec::Vector([x, y, z]));
                }
            }
            Value::Object(m) if m.len() == 2 && m.contains_key("from") && m.contains_key("angle_deg") => {
                let from = m["from"].as_str().filter(|s| *s == "u" || *s == "v");
                let angle = FieldSpec::deserialize(m["angle_deg"].clone()).ok();
                if let (Some(from), Some(angle_deg)) = (from, angle) {
                    return Ok(DirectionSpec::Angle { from: from.to_string(), angle_deg });
                }
            }
            _ => {}
        }
        Err(D::Error::custom(format!(
            "must be \"u\", \"v\", a vector [x, y, z] of numbers or {{\"from\": \"u\" | \"v\", \"angle_deg\": number or expression}}, got {}",
            describe(&v)
        )))
    }
}

/// One fibre family of a `fibres` stimulus.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FibreSpec {
    /// The fibre direction.
    pub direction: DirectionSpec,
    /// Natural stretch along the fibre (> 0; 1 is none).
    pub stretch: FieldSpec,
}

/// Stress amplification ρ/ρ₀ (THEORY §2).
#[derive(Clone, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum DensitySpec {
    /// `"growth"`: density-preserving growth, ρ_r = the natural area stretch (λ̄₁λ̄₂); `"one"`: ρ_r = 1.
    /// Any other string is an expression (compiled by the validation).
    Named(String),
    /// An explicit field.
    Field(FieldSpec),
}

impl<'de> Deserialize<'de> for DensitySpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match Value::deserialize(d)? {
            Value::String(s) => Ok(DensitySpec::Named(s)),
            v => v.as_f64().map(|x| DensitySpec::Field(FieldSpec::Number(x))).ok_or_else(|| {
                D::Error::custom(format!(
                    "must be \"one\", \"growth\", a number or an expression string, got {}",
                    describe(&v)
                ))
            }),
        }
    }
}

tagged_enum! {
    "stimulus";
    /// The stimulus as natural fundamental forms (THEORY §2, §3).
    pub enum StimulusSpec {
        /// `ā = λ̄² A`, `b̄ = λ̄ B + λ̄² k̄ A`; `curvature` k̄ > 0 curls toward +a₃ (1/m).
        Isotropic {
            #[serde(default = "one")]
            stretch: FieldSpec,
            #[serde(default = "zero")]
            curvature: FieldSpec,
            #[serde(default = "density_one")]
            density_ratio: DensitySpec,
        },
        /// Principal natural stretches and curvatures along `d₁ = direction`, `d₂ = a₃ × d₁`.
        Orthotropic {
            direction: DirectionSpec,
            #[serde(default = "ones")]
            stretch: [FieldSpec; 2],
            #[serde(default = "zeros")]
            curvature: [FieldSpec; 2],
            #[serde(default = "density_one")]
            density_ratio: DensitySpec,
        },
        /// Layer expansions (`material.layers[*].expansion`) times `amount`, turned into an
        /// equivalent monolayer (THEORY §3).
        /// Fibre families whose natural strains add into one natural metric,
        /// `ā = A + Σ_k (λ̄_k² − 1) d_k ⊗ d_k`, `b̄ = B` (e.g. ±φ helices of a growing cell wall).
        Fibres {
            families: Vec<FibreSpec>,
            #[serde(default = "density_one")]
            density_ratio: DensitySpec,
        },
        /// Full natural forms in the material frame `d₁ = direction` (default `"u"`),
        /// `d₂ = a₃ × d₁`: `metric` `[ā₁₁, ā₂₂, ā₁₂]` (default the identity: no stretch) and
        /// `curvature` `[k̄₁₁, k̄₂₂, k̄₁₂]` (1/m, default 0) with `b̄ = B + Σ k̄_ij d_i ⊗ d_j`; a
        /// shear ā₁₂ or a twist k̄₁₂ states twist-producing growth directly.
        Tensor {
            #[serde(default)]
            direction: Option<DirectionSpec>,
            #[serde(default = "identity")]
            metric: [FieldSpec; 3],
            #[serde(default = "zeros3")]
            curvature: [FieldSpec; 3],
            #[serde(default = "density_one")]
            density_ratio: DensitySpec,
        },
        /// With `plies`, each ply's expansion acts along its own fibre frame: no `direction`.
        Layers {
            #[serde(default)]
            direction: Option<DirectionSpec>,
            #[serde(default = "one")]
            amount: FieldSpec,
        },
        /// Dielectric film under voltage V (V) with permittivity ε = ε₀ε_r (F/m): Maxwell stress
        /// p = ε(V/t)², free in-plane expansion e = ν p / E (THEORY §3).
        Dielectric { voltage: f64, permittivity: f64 },
    }
}

tagged_enum! {
    "imperfection";
    /// The reference surface moved by `amplitude` (m) times a shape in the displacement's
    /// spline space: the imperfect surface is exactly the perfect one plus that field.
    pub enum ImperfectionSpec {
        /// A mode written by an earlier run (`modes/event_K.json`: a located critical mode,
        /// control-point displacements of the same discretization), scaled so that its largest
        /// control-point displacement is `amplitude`. `file` is relative to the working directory.
        Mode { file: String, amplitude: f64 },
        /// A displacement `amplitude · f · A₃` along the reference normal, f a field expression
        /// (x, y, z, r, theta, u, v, constants), L²-projected on the field space.
        Normal { shape: FieldSpec, amplitude: f64 },
    }
}

fn one() -> FieldSpec {
    FieldSpec::Number(1.0)
}
fn zero() -> FieldSpec {
    FieldSpec::Number(0.0)
}
fn ones() -> [FieldSpec; 2] {
    [one(), one()]
}
fn zeros() -> [FieldSpec; 2] {
    [zero(), zero()]
}
fn identity() -> [FieldSpec; 3] {
    [one(), one(), zero()]
}
fn zeros3() -> [FieldSpec; 3] {
    [zero(), zero(), zero()]
}
fn density_one() -> DensitySpec {
    DensitySpec::Named("one".into())
}

/// A named point in patch parameters.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// `[u, v]` in [0, 1]².
    pub uv: [f64; 2],
}

/// Cartesian component name.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Component {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Component {
    /// Index 0, 1, 2.
    pub fn index(self) -> usize {
        self as usize
    }
}

tagged_enum! {
    "support";
    /// A support on an edge (`u0`, `u1`, `v0`, `v1`) or a named point (`at`).
    pub enum SupportSpec {
        /// Displacement and rotation held: the edge row is fixed, and the next row's normal
        /// component when the edge normal is a Cartesian axis (flat plates), else the whole next
        /// row (which also holds the in-plane stretch across the edge in the first element).
        Clamped { at: String },
        /// Displacement held, rotation free (hinge).
        Pinned { at: String },
        /// Chosen displacement components held.
        Fixed { at: String, components: Vec<Component> },
        /// Symmetry plane with Cartesian normal: normal displacement held, in-plane components of the
        /// first two control-point rows tied (zero slope).
        Symmetry { at: String, normal: Component },
        /// Prescribed displacement of one component, m (scaled by the load factor).
        Displacement { at: String, component: Component, value: f64 },
        /// Explicitly free (no constraint); for documentation.
        Free { at: String },
        /// Linear spring (N/m) on chosen displacement components at any named point (also on closed
        /// patches): holds a free shell against rigid-body motion without constraining its shape
        /// when the loads are self-equilibrated (stimuli), and models elastic supports.
        Spring { at: String, stiffness: f64, components: Vec<Component> },
    }
}

impl SupportSpec {
    /// The edge or point the support acts on.
    pub fn at(&self) -> &str {
        match self {
            SupportSpec::Clamped { at }
            | SupportSpec::Pinned { at }
            | SupportSpec::Fixed { at, .. }
            | SupportSpec::Symmetry { at, .. }
            | SupportSpec::Displacement { at, .. }
            | SupportSpec::Spring { at, .. }
            | SupportSpec::Free { at } => at,
        }
    }
}

tagged_enum! {
    "load";
    /// Mechanical loads, scaled by the load factor.
    pub enum LoadSpec {
        /// Dead force at a named point, N.
        PointForce { at: String, force: [f64; 3] },
        /// Dead load per reference area (self-weight), N/m².
        SurfaceLoad { traction: [f64; 3] },
        /// Follower pressure along +a₃ on the current surface, N/m² (Pa). `closed_by`: what
        /// closes an open shell, the pressure then acting on it too and conservative (the
        /// derivative of p times the enclosed volume): `[x, y, z]` (m), cones anchored at that
        /// point; `"edges"`, each edge's cone from its own current centroid (a flat cap on a
        /// planar edge), which moves with the shell (a free tube's turgor).
        Pressure {
            value: f64,
            #[serde(default)]
            closed_by: Option<ClosureSpec>,
        },
        /// Dead force per reference length along an edge, N/m.
        EdgeForce { at: String, force: [f64; 3] },
        /// Moment per reference length along an edge about the fixed unit `axis`, N·m/m; its work is
        /// the moment times the rotation of the edge's transverse tangent about the axis.
        EdgeMoment { at: String, moment: f64, axis: [f64; 3] },
        /// Volume control: the enclosed volume held at `ratio` times its reference value (about
        /// `origin`, m, default the coordinate origin, as the `volume` output), the pressure its
        /// Lagrange multiplier (the `pressure` output). A closed surface, or ends that do not
        /// move; in the model of revolution.
        Volume {
            ratio: f64,
            #[serde(default)]
            origin: Option<[f64; 3]>,
        },
    }
}

/// What closes an open shell for a pressure.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ClosureSpec {
    /// Cones anchored at a point, m.
    Point([f64; 3]),
    /// `"edges"`: each edge's cone from its current centroid.
    Edges,
}

impl<'de> Deserialize<'de> for ClosureSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Value::deserialize(d)?;
        if v.as_str() == Some("edges") {
            return Ok(ClosureSpec::Edges);
        }
        if let Some([Some(x), Some(y), Some(z)]) =
            v.as_array().filter(|a| a.len() == 3).map(|a| [a[0].as_f64(), a[1].as_f64(), a[2].as_f64()])
        {
            return Ok(ClosureSpec::Point([x, y, z]));
        }
        Err(D::Error::custom(format!("must be \"edges\" or a point [x, y, z] of numbers, got {}", describe(&v))))
    }
}

/// The stepped parameter.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// Name shown in results and plots.
    pub name: String,
    /// `"load_factor"`, or a JSON pointer to a number in this study (e.g. `/stimulus/curvature`,
    /// `/material/thickness`, `/constants/K`, `/loads/0/value`).
    pub path: String,
    /// First value.
    pub start: f64,
    /// Last value.
    pub end: f64,
    /// Number of equal steps from start to end (≥ 1); for continuation, the initial step is
    /// chosen so that its parameter increment is about (end − start)/steps.
    pub steps: usize,
    /// Parameter values to hit exactly when the path crosses them (continuation).
    #[serde(default)]
    pub targets: Vec<f64>,
    /// Lower bound of the path (continuation); default min(start, end). The path stops where it
    /// leaves [min, max], hitting the bound exactly.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper bound of the path (continuation); default max(start, end).
    #[serde(default)]
    pub max: Option<f64>,
}

/// Critical curve: for each value of a second study number (JSON pointer `path`, e.g.
/// `/material/thickness`), the path is followed from the start to its first located fold or
/// bifurcation, giving p_c as a function of that number (written to `critical_curve.json`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CriticalCurveSpec {
    /// JSON pointer of the second parameter.
    pub path: String,
    /// Its values.
    pub values: Vec<f64>,
}

/// Stability output at every accepted step.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StabilitySpec {
    /// How many eigenvalues of K_T φ = ω M φ nearest zero to record per step (ARPACK,
    /// shift-invert); 0 records only the inertia. Default 3.
    #[serde(default = "default_eigenvalues")]
    pub eigenvalues: usize,
    /// Linear buckling estimate about the start (K₀ + λK_G): how many multipliers to report in
    /// result.json `linear_buckling`; default 0 (none).
    #[serde(default)]
    pub linear_buckling: usize,
    /// What the `symmetry` supports are: `all` (default) — symmetry planes of a larger
    /// structure, whose stability is checked in every class of symmetric and antisymmetric
    /// modes about them (`model::symmetry`); `own` — the structure's own boundary conditions
    /// (a sliding clamp: normal displacement and slope held), only the model's own tangent.
    #[serde(default)]
    pub symmetry_classes: SymmetryClasses,
}

/// Which stability classes a model with `symmetry` supports checks ([`StabilitySpec`]).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SymmetryClasses {
    /// Every combination of symmetric and antisymmetric modes about the planes.
    #[default]
    All,
    /// Only the model's own (the supports are boundary conditions, not symmetry planes).
    Own,
}

fn default_eigenvalues() -> usize {
    3
}

impl Default for StabilitySpec {
    fn default() -> Self {
        StabilitySpec { eigenvalues: default_eigenvalues(), linear_buckling: 0, symmetry_classes: SymmetryClasses::All }
    }
}

/// How the parameter is advanced.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Pseudo-arclength continuation (passes folds and snap-backs).
    #[default]
    Continuation,
    /// Equal parameter steps with Newton (cannot pass a fold).
    Stepping,
}

/// Pseudo-arclength continuation settings; unset values are derived from the parameter range.
#[derive(Clone, Debug, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ContinuationSpec {
    /// Initial path step (weighted norm); default √2·|end − start|/steps.
    #[serde(default)]
    pub ds: Option<f64>,
    /// Smallest step before giving up; default 1e-6·ds.
    #[serde(default)]
    pub ds_min: Option<f64>,
    /// Largest step; default 4·ds.
    #[serde(default)]
    pub ds_max: Option<f64>,
    /// Maximum regular steps; default 20·steps + 100.
    #[serde(default)]
    pub max_steps: Option<usize>,
    /// Maximum path length; default unlimited.
    #[serde(default)]
    pub max_arclength: Option<f64>,
    /// Corrector iterations the step adaptation aims at; default 6.
    #[serde(default)]
    pub target_iterations: Option<usize>,
    /// Branch switching at simple bifurcation points: how many levels of new branches to
    /// follow (each in both directions); default 0 (none).
    #[serde(default)]
    pub branch_depth: Option<usize>,
    /// Weight w of the unknowns in ds² = w²‖Δu‖² + Δp² (1/m for displacements); default
    /// automatic (the first tangent has equal parts).
    #[serde(default)]
    pub scale: Option<f64>,
    /// Which bifurcations branch switching leaves from (with `branch_depth` ≥ 1); default
    /// every one. A simple one gives two branches (both directions along its mode), one where
    /// m eigenvalues cross at once 2m (both directions along each mode of its eigenspace).
    #[serde(default)]
    pub branch_at: Option<BranchSelection>,
    /// The most branches a run follows besides the main path (each direction of a switch is
    /// one); default no limit. Bifurcations past it are recorded but not followed, with a
    /// warning.
    #[serde(default)]
    pub max_branches: Option<usize>,
    /// Which critical points are detected and located along each path: `["fold",
    /// "bifurcation"]` by default; `[]` follows the path (through folds) and records its
    /// unstable counts without locating any critical point.
    #[serde(default)]
    pub locate: Option<Vec<CriticalKind>>,
}

/// A kind of critical point the path drivers can locate ([`ContinuationSpec::locate`]).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum CriticalKind {
    /// Limit points of the parameter (dp/ds = 0).
    Fold,
    /// Bifurcations: a change of the unstable count with p monotone (of every stability class).
    Bifurcation,
}

/// Which bifurcations of a branch branch switching leaves from
/// ([`ContinuationSpec::branch_at`]): those meeting every condition given.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BranchSelection {
    /// Only the first this many bifurcations located along each branch (in path order).
    #[serde(default)]
    pub first: Option<usize>,
    /// Only these, by index along their branch (0 = the first bifurcation located on it, as
    /// `events.jsonl` lists them for that branch).
    #[serde(default)]
    pub bifurcations: Option<Vec<usize>>,
    /// Only those whose parameter lies in [min, max] (the parameter's units).
    #[serde(default)]
    pub parameter_range: Option<[f64; 2]>,
}

impl BranchSelection {
    /// Whether the bifurcation of index `index` along its branch, at parameter `p`, is selected.
    pub fn admits(&self, index: usize, p: f64) -> bool {
        self.first.is_none_or(|k| index < k)
            && self.bifurcations.as_ref().is_none_or(|list| list.contains(&index))
            && self.parameter_range.is_none_or(|[lo, hi]| (lo..=hi).contains(&p))
    }
}

/// Newton and stepping settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Converged when ‖R‖ ≤ tolerance · ‖R(0, p)‖ (relative to the effective load: forces,
    /// stimulus, prescribed displacements).
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// Newton iterations per attempt.
    #[serde(default = "default_iters")]
    pub max_iterations: usize,
    /// How many times a failed step may be halved before the run stops.
    #[serde(default = "default_cuts")]
    pub max_step_cuts: usize,
    /// `"continuation"` (default) or `"stepping"`.
    #[serde(default)]
    pub method: Method,
    /// Linear analysis: per parameter value one solve with the reference tangent at u = 0
    /// (stimulus prestress included, load stiffness of pressure and moments excluded).
    #[serde(default)]
    pub linear: bool,
}

fn default_tol() -> f64 {
    1e-9
}
fn default_iters() -> usize {
    30
}
fn default_cuts() -> usize {
    10
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            tolerance: default_tol(),
            max_iterations: default_iters(),
            max_step_cuts: default_cuts(),
            method: Method::default(),
            linear: false,
        }
    }
}

/// A named scalar output: `{"name": ..., "type": ..., ...}`.
#[derive(Clone, Debug, Serialize)]
pub struct OutputSpec {
    /// Key in `values`.
    pub name: String,
    /// What to measure.
    #[serde(flatten)]
    pub kind: OutputKind,
}

// serde cannot combine `flatten` with `deny_unknown_fields`, so the name is split off by hand
// and the rest is parsed strictly.
impl<'de> Deserialize<'de> for OutputSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut v = Value::deserialize(d)?;
        let Some(obj) = v.as_object_mut() else {
            return Err(D::Error::custom(format!(
                "an output must be an object {{\"name\": ..., \"type\": ..., ...}}, got {}",
                describe(&v)
            )));
        };
        let name = match obj.remove("name") {
            Some(Value::String(s)) => s,
            Some(other) => {
                return Err(D::Error::custom(at("/name", format!("must be a string, got {}", describe(&other)))))
            }
            None => return Err(D::Error::custom("missing field `name` (required): the output's key in `values`")),
        };
        let kind = OutputKind::deserialize(v).map_err(|e| D::Error::custom(e.to_string()))?;
        Ok(OutputSpec { name, kind })
    }
}

tagged_enum! {
    "output";
    /// Output quantities. (Variants without data are written `{}` so that serde rejects unknown fields in them.)
    pub enum OutputKind {
        /// Displacement at a point along a component (`x`, `y`, `z`) or a direction vector, m.
        Displacement {
            at: String,
            #[serde(default)]
            component: Option<Component>,
            #[serde(default)]
            direction: Option<[f64; 3]>,
        },
        /// Current position component at a point, m.
        Position { at: String, component: Component },
        /// Current distance between two points, m.
        Distance { between: [String; 2] },
        /// Area-averaged (reference area) mean curvature `½ a^αβ b_αβ` of the current surface, 1/m.
        MeanCurvature {},
        /// Area-averaged Gaussian curvature of the current surface, 1/m².
        GaussianCurvature {},
        /// Stretching energy, J.
        StretchingEnergy {},
        /// Bending energy, J.
        BendingEnergy {},
        /// Stretching + bending energy, J.
        StrainEnergy {},
        /// Potential of the external loads, J (conservative loads only).
        ExternalPotential {},
        /// Strain energy + external potential, J.
        TotalEnergy {},
        /// Rotation (rad, right-handed about `axis`, in (−π, π]) of the chord from point
        /// `between[0]` to `between[1]` from its reference direction, both projected on the
        /// plane normal to `axis`: a section's rotation about a strip's axis (twist per length:
        /// an expression of two of them).
        SectionRotation { between: [String; 2], axis: [f64; 3] },
        /// The pressure on the surface along +a₃, Pa: under volume control its Lagrange
        /// multiplier, otherwise the follower pressure applied (load factor times the values).
        Pressure {},
        /// Volume enclosed by the current surface and the cones from `origin` (m; default the
        /// coordinate origin) to its edges, ⅓∮(x − x₀)·a₃ dA, m³, positive where the normal
        /// points away from x₀: a closed surface's volume (any origin), an open one's closed by
        /// those cones (a cap with x₀ on its base plane: the volume between cap and base).
        Volume {
            #[serde(default)]
            origin: Option<[f64; 3]>,
        },
        /// Sum of the reactions (N) at an edge (`u0`, `u1`, `v0`, `v1`: the field functions of its
        /// first two rows, which every support of that edge holds) or at a named corner point,
        /// along a `component` or a unit `direction`: the force the supports there exert on the
        /// shell, i.e. the residual at the held DOFs (at the free ones of those rows it is the
        /// out-of-balance force, zero to the solver's tolerance).
        Reaction {
            at: String,
            #[serde(default)]
            component: Option<Component>,
            #[serde(default)]
            direction: Option<[f64; 3]>,
        },
        /// Moment (N·m) about the point `about` (m) of the reactions at `at` (as `reaction`),
        /// along the unit `axis`: `Σ_I (x_I − x₀) × R_I` over the field functions there, with x_I
        /// the current control points — exact where the displacement's spline space holds the
        /// geometry (a rectangle, panels, annuli; not across a pole), which admission checks.
        ReactionMoment { at: String, about: [f64; 3], axis: [f64; 3] },
        /// An expression of the other outputs (not of other expressions), their values at the
        /// run's first point (`NAME_0`), the parameter `p` and the constants, in their units:
        /// e.g. `"mean_curvature / mean_curvature_0"` (H/H₀), `"gap / d0"`.
        Expression { value: String },
    }
}

impl Study {
    /// The outputs an expression output may read: those that are not expressions.
    pub fn measured_outputs(&self) -> Vec<&str> {
        let measured = self.outputs.iter().filter(|o| !matches!(o.kind, OutputKind::Expression { .. }));
        measured.map(|o| o.name.as_str()).collect()
    }

    /// The stepped constant's own name (the parameter's alias in expressions), if it is one.
    pub fn parameter_alias(&self) -> Option<&str> {
        self.parameter.path.strip_prefix("/constants/")
    }
}
