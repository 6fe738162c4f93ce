//! Study specs turned into the physics' own types: the material's section model and the
//! compiled stimulus. The physics modules (`material`, `stimulus`) know nothing of the schema;
//! this is where a spec becomes their data.

use super::{
    DensitySpec, DirectionSpec, FieldError, FieldSpec, ImperfectionSpec, MaterialSpec, StimulusSpec, Study,
    SupportSpec, SurfaceSpec,
};
use crate::geometry::mesh::{Edge, Mesh};
use crate::shell::dofs::{DofMap, Place, Support};
use crate::shell::laminate::{Laminate, Ply};
use crate::shell::material::SectionModel;
use crate::shell::stimulus::{dielectric_stretch, equivalent_monolayer, Density, Direction, Stimulus};
use crate::shell::surface::{spontaneous_of_sphere, Helfrich, SurfaceMaterial};
use crate::shell::V3;
use crate::study::expr::{Field, PointVars};
use std::collections::BTreeMap;

/// The study's supports for the DOF map, in study order (springs and free edges as
/// [`Support::None`], so that indices stay the study's).
pub fn supports(s: &Study) -> Vec<Support> {
    let closed = super::closed_directions(&s.geometry);
    let place = |at: &str| match (Edge::parse(at), s.points.get(at).map(|p| p.uv)) {
        (Some(e), _) => Place::Edge(e),
        (None, Some(uv)) if crate::geometry::is_corner(uv, closed) => Place::Corner(uv),
        (None, uv) => Place::Point(uv.expect("validated point")),
    };
    let indices = |c: &[super::Component]| c.iter().map(|c| c.index()).collect();
    s.supports
        .iter()
        .map(|sup| match sup {
            SupportSpec::Clamped { at } => Support::Clamped(place(at)),
            SupportSpec::Pinned { at } => Support::Pinned(place(at)),
            SupportSpec::Fixed { at, components } => Support::Fixed(place(at), indices(components)),
            SupportSpec::Symmetry { at, normal } => Support::Symmetry(place(at), normal.index()),
            SupportSpec::Displacement { at, component, value } => {
                Support::Displacement { at: place(at), component: component.index(), value: *value }
            }
            SupportSpec::Free { .. } | SupportSpec::Spring { .. } => Support::None,
        })
        .collect()
}

/// The DOF map of the study's supports on `mesh` (see [`DofMap::new`]), a conflict reported
/// at the support's path.
pub fn dof_map(mesh: &Mesh, s: &Study, stepped_support: Option<usize>) -> Result<DofMap, FieldError> {
    DofMap::new(mesh, &supports(s), stepped_support).map_err(|c| {
        FieldError::new(format!("/supports/{}", c.index), "prescribes a DOF that another support already holds")
    })
}

/// The section model of a validated material spec: its plies or layers bottom to top, or one
/// layer of the given thickness and modulus.
pub fn section_model(m: &MaterialSpec) -> SectionModel {
    if let Some(surface) = &m.surface {
        return SectionModel::Surface(surface_material(surface));
    }
    if let Some(plies) = &m.plies {
        let plies = plies
            .iter()
            .map(|p| Ply {
                thickness: p.thickness,
                young: [p.young_1, p.young_2],
                shear: p.shear_12,
                poisson: p.poisson_12,
                angle: p.angle_deg.to_radians(),
                expansion: p.expansion,
                curvature: p.curvature,
            })
            .collect();
        let direction = m
            .direction
            .as_ref()
            .map_or(Ok(Direction::Parameter(0)), |d| direction(d, &BTreeMap::new()))
            .expect("validation compiles the material direction");
        return SectionModel::Plies(Laminate { plies, direction });
    }
    let layers: Vec<(f64, f64, [f64; 2])> = match &m.layers {
        Some(l) => l.iter().map(|l| (l.thickness, l.young, l.expansion)).collect(),
        None => vec![(m.thickness.unwrap_or(0.0), m.young.unwrap_or(0.0), [0.0; 2])],
    };
    SectionModel::stacked(m.poisson.unwrap_or(0.0), &layers)
}

/// The surface material of a validated spec: its stretching moduli `(χ, μ)` from `area` and
/// `shear` or from `young` and `poisson`, its c₀ given or converted from `sphere_curvature`.
pub fn surface_material(s: &SurfaceSpec) -> SurfaceMaterial {
    let (area, shear) = match (s.area, s.shear) {
        (Some(a), Some(m)) => (a, m),
        _ => SurfaceMaterial::moduli_of_young(s.young.unwrap_or(0.0), s.poisson.unwrap_or(0.0)),
    };
    let mut helfrich = Helfrich { bending: s.bending, gaussian: s.gaussian, spontaneous: 0.0 };
    helfrich.spontaneous = match (s.spontaneous_curvature, s.sphere_curvature) {
        (Some(c), _) => c,
        (None, Some(c)) => spontaneous_of_sphere(&helfrich, c),
        (None, None) => 0.0,
    };
    SurfaceMaterial { helfrich, area, shear }
}

/// The study's stimulus, compiled for the section `section` (a validated study: errors here
/// are unexpected but reported).
pub fn stimulus(s: &Study, section: &SectionModel) -> Result<Stimulus, String> {
    let c = |f: &FieldSpec| Field::compile(f, &s.constants);
    let spec = match &s.stimulus {
        None => return Ok(Stimulus::None),
        Some(spec) => spec,
    };
    Ok(match spec {
        StimulusSpec::Isotropic { stretch, curvature, density_ratio } => Stimulus::Principal {
            direction: None,
            stretch: [c(stretch)?, c(stretch)?],
            curvature: [c(curvature)?, c(curvature)?],
            density: density(density_ratio, s)?,
        },
        StimulusSpec::Orthotropic { direction: d, stretch, curvature, density_ratio } => Stimulus::Principal {
            direction: Some(direction(d, &s.constants)?),
            stretch: [c(&stretch[0])?, c(&stretch[1])?],
            curvature: [c(&curvature[0])?, c(&curvature[1])?],
            density: density(density_ratio, s)?,
        },
        StimulusSpec::Layers { direction: d, amount } => {
            let amount = c(amount)?;
            let s_val = if amount.is_constant() {
                amount.eval(&PointVars::new([0.0; 3], [0.0; 2]))?
            } else {
                return Err("a layers stimulus needs a constant `amount` (number or constants only)".into());
            };
            let layers = match section {
                SectionModel::Plies(laminate) => {
                    return Ok(Stimulus::Plies { laminate: laminate.clone(), amount: s_val });
                }
                SectionModel::Layers(m) => m,
                SectionModel::Surface(_) => return Err("a layers stimulus needs `layers` or `plies`".into()),
            };
            let d = d.as_ref().ok_or("a layers stimulus on `layers` needs a `direction` (d₁ of the expansions)")?;
            let (lam, kap) = equivalent_monolayer(layers, s_val);
            Stimulus::Principal {
                direction: Some(direction(d, &s.constants)?),
                stretch: lam.map(Field::Constant),
                curvature: kap.map(Field::Constant),
                density: Density::One,
            }
        }
        StimulusSpec::Fibres { families, density_ratio } => Stimulus::Fibres {
            families: families
                .iter()
                .map(|f| Ok((direction(&f.direction, &s.constants)?, c(&f.stretch)?)))
                .collect::<Result<_, String>>()?,
            density: density(density_ratio, s)?,
        },
        StimulusSpec::Tensor { direction: d, metric, curvature, density_ratio } => Stimulus::Tensor {
            direction: d.as_ref().map_or(Ok(Direction::Parameter(0)), |d| direction(d, &s.constants))?,
            metric: [c(&metric[0])?, c(&metric[1])?, c(&metric[2])?],
            curvature: [c(&curvature[0])?, c(&curvature[1])?, c(&curvature[2])?],
            density: density(density_ratio, s)?,
        },
        StimulusSpec::Dielectric { voltage, permittivity } => {
            let layers = section.layers().ok_or("a dielectric stimulus needs an isotropic section, not `plies`")?;
            let lam = dielectric_stretch(layers, *voltage, *permittivity);
            Stimulus::Principal {
                direction: None,
                stretch: [Field::Constant(lam), Field::Constant(lam)],
                curvature: [Field::Constant(0.0), Field::Constant(0.0)],
                density: Density::One,
            }
        }
    })
}

/// A direction spec compiled (an angle's field with the study's `constants`).
fn direction(d: &DirectionSpec, constants: &BTreeMap<String, f64>) -> Result<Direction, String> {
    let line = |p: &str| if p == "u" { 0 } else { 1 };
    Ok(match d {
        DirectionSpec::Parameter(p) => Direction::Parameter(line(p)),
        DirectionSpec::Vector(v) => Direction::Vector(V3::new(v[0], v[1], v[2])),
        DirectionSpec::Angle { from, angle_deg } => {
            Direction::Angle { from: line(from), degrees: Field::compile(angle_deg, constants)? }
        }
    })
}

fn density(d: &DensitySpec, s: &Study) -> Result<Density, String> {
    Ok(match d {
        DensitySpec::Named(n) if n == "one" => Density::One,
        DensitySpec::Named(n) if n == "growth" => Density::Growth,
        DensitySpec::Named(n) => Density::Field(Field::compile(&FieldSpec::Expr(n.clone()), &s.constants)?),
        DensitySpec::Field(f) => Density::Field(Field::compile(f, &s.constants)?),
    })
}

/// The control-point shifts (m) of the study's imperfection on `mesh` ([`Mesh::perturb`]),
/// None without one: a mode file's displacements scaled to the largest control-point
/// displacement `amplitude`, or `amplitude · f · A₃` projected on the field space.
pub fn imperfection(mesh: &Mesh, s: &Study) -> Result<Option<Vec<V3>>, FieldError> {
    let shift = match &s.imperfection {
        None => return Ok(None),
        Some(ImperfectionSpec::Mode { file, amplitude }) => {
            let fail = |m: String| FieldError::new("/imperfection/file", m);
            let mode = read_mode(file, mesh.n_functions()).map_err(fail)?;
            let largest = mode.iter().map(|d| d.norm()).fold(0.0, f64::max);
            if !(largest > 0.0 && largest.is_finite()) {
                return Err(fail(format!("{file}: the mode is zero or not finite")));
            }
            mode.into_iter().map(|d| d * (amplitude / largest)).collect()
        }
        Some(ImperfectionSpec::Normal { shape, amplitude }) => {
            let fail = |m: String| FieldError::new("/imperfection/shape", m);
            let f = Field::compile(shape, &s.constants).map_err(fail)?;
            let value = |p: &crate::geometry::mesh::QuadPoint| {
                f.eval(&crate::model::at_point(p)).map(|v| p.reference.normal * v)
            };
            let values: Vec<V3> = mesh.points.iter().map(value).collect::<Result<_, _>>().map_err(fail)?;
            let shifts = mesh.project(&values).map_err(fail)?;
            shifts.into_iter().map(|c| c * *amplitude).collect()
        }
    };
    Ok(Some(shift))
}

/// The control-point displacements of a mode file (`displacements`: one `[x, y, z]` per field
/// function), which must have `n` of them.
fn read_mode(file: &str, n: usize) -> Result<Vec<V3>, String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{file}: {e}"))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{file}: not JSON: {e}"))?;
    let rows = doc["displacements"]
        .as_array()
        .ok_or_else(|| format!("{file}: no `displacements` (a mode file of the patch model, modes/event_K.json)"))?;
    if rows.len() != n {
        return Err(format!(
            "{file}: {} control-point displacements, the discretization has {n} field functions (the mode must come from a run of the same geometry and discretization)",
            rows.len()
        ));
    }
    rows.iter()
        .map(|r| match r.as_array().map(|a| a.iter().map(|x| x.as_f64()).collect::<Option<Vec<f64>>>()) {
            Some(Some(v)) if v.len() == 3 => Ok(V3::new(v[0], v[1], v[2])),
            _ => Err(format!("{file}: a displacement that is not [x, y, z] numbers")),
        })
        .collect()
}
