//! A study as a shell of revolution: the meridian of its geometry, the ends from its edge
//! supports, its section, stimulus and pressure, and the parameter bound by putting each value
//! into the study and validating it again (as the patch model's binding does) — or the reason
//! the study cannot be one.

use std::f64::consts::PI;

use super::ends::End;
use super::problem::{Binding, RevolutionProblem};
use super::{DeadLoads, RevolutionModel, VolumeTarget};
use crate::geometry::curve::PlaneCurve;
use crate::model::Parts;
use crate::shell::stimulus::{Direction, Stimulus};
use crate::shell::{Natural, V3};
use crate::study::compile;
use crate::study::expr::PointVars;
use crate::study::{Component, GeometrySpec, LoadSpec, LoadedStudy, Study, SupportSpec};

/// How a geometry's patch parameters and axes sit on the shell of revolution: its meridian
/// (points (r, z), oriented so that A₁ × A₂ is the patch constructors' normal — annulus +z,
/// caps, zones and cylinders outward), whether it runs against the patch's u (s = 1 − u), the
/// azimuth of v = 0 (θ = θ₀ + 2π v), and whether the axis is the patch's x (cylinders:
/// patch (x, y, z) = (z, y, x) of the revolution's frame).
#[derive(Clone, Debug)]
pub struct Placement {
    /// The meridian.
    pub curve: PlaneCurve,
    /// s = 1 − u.
    pub reversed: bool,
    /// θ₀, rad.
    pub theta0: f64,
    /// The axis is the patch's x.
    pub axis_x: bool,
}

impl Placement {
    /// The placement of an axisymmetric geometry, or why it is not one.
    pub fn of(g: &GeometrySpec) -> Result<Self, String> {
        let sphere = |r: f64, p0: f64, p1: f64| PlaneCurve::unit_arc(p0, p1).affine(|q| [r * q[1], r * q[0]]);
        let about_z = |curve| Placement { curve, reversed: false, theta0: 0.0, axis_x: false };
        match *g {
            GeometrySpec::Annulus { inner, outer, angle_deg: 360.0, slit: false } => Ok(about_z(PlaneCurve::line([inner, 0.0], [outer, 0.0]))),
            GeometrySpec::SphericalCap { radius, polar_angle_deg } => Ok(about_z(sphere(radius, 0.0, polar_angle_deg.to_radians()))),
            GeometrySpec::Hemisphere { radius } => Ok(about_z(sphere(radius, 0.0, 0.5 * PI))),
            GeometrySpec::SphericalZone { radius, polar_min_deg, polar_max_deg } => {
                Ok(about_z(sphere(radius, polar_min_deg.to_radians(), polar_max_deg.to_radians())))
            }
            GeometrySpec::Capsule { radius, length } => Ok(about_z(crate::geometry::capsule_meridian(radius, length))),
            // The patch's x from 0 to L is the axis; the meridian runs from x = L down so that
            // its normal points away from the axis, as the patch's does.
            GeometrySpec::Cylinder { radius, length } => Ok(Placement {
                curve: PlaneCurve::line([radius, length], [radius, 0.0]),
                reversed: true,
                theta0: -PI,
                axis_x: true,
            }),
            _ => Err(format!(
                "/geometry: {g:?} is not a closed surface of revolution (the model of revolution takes an annulus of 360°, a spherical cap, hemisphere or zone, a capsule, a closed cylinder)"
            )),
        }
    }

    /// The meridian end (0: s = 0, 1: s = 1) of the patch edge u0 or u1.
    fn end_of(&self, edge: usize) -> usize {
        if self.reversed {
            1 - edge
        } else {
            edge
        }
    }

    /// Meridian parameter and azimuth of patch parameters (u, v).
    pub fn at(&self, uv: [f64; 2]) -> (f64, f64) {
        (if self.reversed { 1.0 - uv[0] } else { uv[0] }, self.theta0 + 2.0 * PI * uv[1])
    }

    /// A vector of the revolution's frame in the patch's axes.
    pub fn to_patch(&self, v: V3) -> V3 {
        if self.axis_x {
            V3::new(v[2], v[1], v[0])
        } else {
            v
        }
    }

    /// The expression variables at meridian parameter s, radius r, height z and patch
    /// parameter v (azimuth θ₀ + 2π v): the patch's position and parameters there.
    fn vars(&self, s: f64, r: f64, z: f64, v: f64) -> PointVars {
        let theta = self.theta0 + 2.0 * PI * v;
        let x = self.to_patch(V3::new(r * theta.cos(), r * theta.sin(), z));
        let u = if self.reversed { 1.0 - s } else { s };
        PointVars::new([x[0], x[1], x[2]], [u, v])
    }
}

/// What holds each end of the meridian (u = 0, u = 1): the edge supports, a pole where r = 0.
/// Springs are allowed only on a shell no edge holds, where they stand for the rigid-motion
/// holders the model of revolution does not need (it removes rigid motions itself); they are
/// reported in the warnings.
fn ends(s: &Study, place: &Placement, warnings: &mut Vec<String>) -> Result<[End; 2], String> {
    let curve = &place.curve;
    let size = curve.size();
    let pole = |p: [f64; 2]| p[0].abs() <= 1e-12 * size;
    let mut ends = [curve.pts[0], curve.pts[curve.pts.len() - 1]].map(|p| if pole(p) { End::Pole } else { End::Free });
    let mut springs = Vec::new();
    for (k, support) in s.supports.iter().enumerate() {
        let at = |name: &str| -> Result<usize, String> {
            match name {
                "u0" => Ok(place.end_of(0)),
                "u1" => Ok(place.end_of(1)),
                _ => Err(format!(
                    "/supports/{k}/at: `{name}` is not an end of the meridian (u0 or u1) for the model of revolution"
                )),
            }
        };
        let (end, kind) = match support {
            SupportSpec::Clamped { at: a } => (at(a)?, End::Clamped),
            SupportSpec::Pinned { at: a } => (at(a)?, End::Pinned),
            SupportSpec::Free { at: a } => (at(a)?, End::Free),
            // A symmetry plane across the axis (its normal the axis) at an end.
            SupportSpec::Symmetry { at: a, normal } if *normal == axis(place) => (at(a)?, End::Symmetry),
            SupportSpec::Spring { at: a, stiffness, .. } => {
                // Only springs too weak to matter stand for rigid-motion holders: a point spring
                // is not axisymmetric.
                let section = compile::section_model(&s.material);
                let modulus =
                    section.membrane_modulus().ok_or("/material/plies: laminates are not in the model of revolution")?;
                let limit = 1e-6 * modulus;
                if *stiffness > limit {
                    return Err(format!(
                        "/supports/{k}/stiffness: {stiffness} N/m at `{a}` is not axisymmetric; the model of revolution takes only springs that hold rigid motions, at most 1e-6 of the membrane stiffness (E t or Y = {:e} N/m): ≤ {limit:e}",
                        limit / 1e-6
                    ));
                }
                springs.push(format!("/supports/{k} (spring at {a})"));
                continue;
            }
            other => {
                return Err(format!(
                    "/supports/{k}: {other:?} is not available in the model of revolution (its ends take clamped, pinned, free, or symmetry across the axis)"
                ))
            }
        };
        if ends[end] == End::Pole {
            return Err(format!("/supports/{k}: the end u{end} is a pole (r = 0), which holds nothing"));
        }
        ends[end] = kind;
    }
    if !springs.is_empty() {
        if ends.iter().any(|e| matches!(e, End::Pinned | End::Clamped)) {
            return Err(format!("{}: springs on a shell an edge holds are not axisymmetric", springs.join(", ")));
        }
        warnings.push(format!(
            "{} ignored: the model of revolution removes the rigid motions of a free shell itself",
            springs.join(", ")
        ));
    }
    Ok(ends)
}

/// The patch's Cartesian component along the axis of revolution.
fn axis(place: &Placement) -> Component {
    if place.axis_x {
        Component::X
    } else {
        Component::Z
    }
}

/// The follower pressure (Pa) and the dead loads along the axis of the study's loads at load
/// factor 1: pressure, surface loads and edge forces on u0/u1 along the axis, point forces
/// along the axis at a pole; other loads are refused with the reason.
fn loads(s: &Study, place: &Placement, ends: &[End; 2]) -> Result<(f64, DeadLoads), String> {
    let axis = place.to_patch(V3::new(0.0, 0.0, 1.0));
    let along = |f: &[f64; 3], path: String| -> Result<f64, String> {
        let f = V3::from(*f);
        let a = f.dot(&axis);
        if (f - a * axis).norm() > 1e-12 * f.norm() {
            return Err(format!("{path}: {f:?} is not along the axis {axis:?}: not axisymmetric"));
        }
        Ok(a)
    };
    let (mut p, mut dead) = (0.0, DeadLoads::default());
    for (k, load) in s.loads.iter().enumerate() {
        let path = |f: &str| format!("/loads/{k}/{f}");
        match load {
            LoadSpec::Pressure { value, closed_by: None } => p += value,
            LoadSpec::SurfaceLoad { traction } => dead.traction += along(traction, path("traction"))?,
            LoadSpec::EdgeForce { at, force } => {
                let end = match at.as_str() {
                    "u0" => place.end_of(0),
                    "u1" => place.end_of(1),
                    _ => return Err(format!("{}: `{at}` is not an end of the meridian (u0 or u1)", path("at"))),
                };
                if ends[end] == End::Pole {
                    return Err(format!("{}: `{at}` is a pole (no length): use a point force there", path("at")));
                }
                dead.end_forces[end] += along(force, path("force"))?;
            }
            LoadSpec::PointForce { at, force } => {
                let uv = s.points.get(at).map(|pt| pt.uv).ok_or_else(|| format!("{}: no point `{at}`", path("at")))?;
                let end = [0, 1].into_iter().find(|&e| uv[0] == e as f64).map(|e| place.end_of(e));
                match end.filter(|&k| ends[k] == End::Pole) {
                    Some(k) => dead.pole_forces[k] += along(force, path("force"))?,
                    None => {
                        return Err(format!(
                            "{}: `{at}` is not a pole: a point force off the axis is not axisymmetric",
                            path("at")
                        ))
                    }
                }
            }
            LoadSpec::Volume { .. } => {} // the volume target (`volume_target`)
            other => return Err(format!("/loads/{k}: {other:?} is not axisymmetric in the model of revolution")),
        }
    }
    Ok((p, dead))
}

/// Sets the parts `parts` of study `s` on `m` (sections, natural forms, loads and volume
/// target); `check` also proves the stimulus axisymmetric (the natural forms at three azimuths),
/// which a binding skips: the study was checked at the parameter's start and end.
fn apply(m: &mut RevolutionModel, s: &Study, place: &Placement, parts: Parts, check: bool) -> Result<(), String> {
    let section = compile::section_model(&s.material);
    if parts.sections {
        m.set_section(&section)?;
    }
    if parts.naturals {
        let stimulus = compile::stimulus(s, &section)?;
        if check {
            check_axisymmetric(m, &stimulus, place)?;
        }
        m.set_stimulus_at(&stimulus, &|s, r, z| place.vars(s, r, z, 0.0))?;
    }
    if parts.loads {
        (m.pressure, m.dead) = loads(s, place, &m.ends)?;
        m.volume = volume_target(m, s, place, &section)?;
    }
    Ok(())
}

/// Why `stimulus` is not axisymmetric on `m`, if it is not.
fn check_axisymmetric(m: &RevolutionModel, stimulus: &Stimulus, place: &Placement) -> Result<(), String> {
    if let Stimulus::Principal { direction: Some(Direction::Vector(_)), .. } = stimulus {
        return Err("/stimulus/direction: a Cartesian direction is not axisymmetric (use \"u\" or \"v\")".into());
    }
    // Natural forms in the meridian's coordinates are the same at every azimuth for an
    // axisymmetric stimulus: evaluated at v = 0 and at two other azimuths, they must agree.
    let naturals = m.naturals_of(stimulus, &|s, r, z| place.vars(s, r, z, 0.0))?;
    for v in [0.29, 0.61] {
        let other = m.naturals_of(stimulus, &|s, r, z| place.vars(s, r, z, v))?;
        let same = |a: &Natural, b: &Natural| {
            let scale = 1.0 + a.strain.abs().max() + a.bending.abs().max();
            (a.strain - b.strain).abs().max() <= 1e-12 * scale
                && (a.bending - b.bending).abs().max() <= 1e-12 * scale
                && (a.density_ratio - b.density_ratio).abs() <= 1e-12 * a.density_ratio.abs()
        };
        if !naturals.iter().zip(&other).all(|(a, b)| same(a, b)) {
            return Err(format!(
                "/stimulus: varies around the axis (its natural forms at v = 0 and v = {v} differ): not axisymmetric"
            ));
        }
    }
    // A natural shear or twist needs the twist displacement, which the axisymmetric state
    // does not have: it would be ignored, not followed.
    let twisting = |n: &Natural| {
        let scale = 1e-12 * (1.0 + n.strain.abs().max() + n.bending.abs().max());
        n.strain[2].abs() > scale || n.bending[2].abs() > scale
    };
    if naturals.iter().any(twisting) {
        return Err("/stimulus: a natural shear or twist (meridian–hoop) is not in the axisymmetric state (use the patch model)".into());
    }
    Ok(())
}

/// The volume to hold under the study's volume control: its ratio times the reference volume
/// about the origin's height on the axis. The multiplier's pressure is conservative (the
/// tangent symmetric and exact) only where the ends do not move: a closed meridian (poles) or
/// held ends.
fn volume_target(
    m: &RevolutionModel,
    s: &Study,
    place: &Placement,
    section: &crate::shell::material::SectionModel,
) -> Result<Option<VolumeTarget>, String> {
    let Some((k, ratio, origin)) = s.loads.iter().enumerate().find_map(|(k, l)| match l {
        LoadSpec::Volume { ratio, origin } => Some((k, *ratio, *origin)),
        _ => None,
    }) else {
        return Ok(None);
    };
    if s.stability.linear_buckling > 0 {
        return Err(format!(
            "/stability/linear_buckling: not under volume control (/loads/{k}): its estimate about the unconstrained tangent would ignore the constraint; the path's located events are exact"
        ));
    }
    if let Some(end) = m.ends.iter().find(|e| !matches!(e, End::Pole | End::Clamped | End::Pinned)) {
        return Err(format!(
            "/loads/{k}: volume control needs a closed surface or ends that do not move (pole, clamped, pinned); an end is {end:?}"
        ));
    }
    let axis = place.to_patch(V3::new(0.0, 0.0, 1.0));
    let z0 = origin.map_or(0.0, |o| V3::from(o).dot(&axis));
    let reference = m.enclosed_volume(&vec![0.0; 2 * m.n_functions()], z0);
    let size = m.curve.size();
    if !(reference.abs() > 1e-9 * size.powi(3)) {
        return Err(format!(
            "/loads/{k}: the reference volume about the origin is {reference:e} m³: a ratio of it holds nothing (move the origin)"
        ));
    }
    let modulus = section.membrane_modulus().ok_or("/material/plies: laminates are not in the model of revolution")?;
    Ok(Some(VolumeTarget { volume: ratio * reference, z0, scale: modulus / (size * size) }))
}

/// The study as a shell of revolution with side classes twist and n = 1..=`waves`, and the
/// warnings of the translation. The meridian's degree is the study's, its elements per span
/// `elements[0]` over the geometry's spans (at least one).
pub fn problem(loaded: &LoadedStudy, waves: usize) -> Result<(RevolutionProblem, Vec<String>), String> {
    let s = &loaded.study;
    let place = Placement::of(&s.geometry)?;
    let spans = place.curve.breakpoints().len() - 1;
    let per_span = (s.discretization.elements[0] / spans).max(1);
    let mut warnings = Vec::new();
    let ends = ends(s, &place, &mut warnings)?;
    let reaction = |k: &crate::study::OutputKind| {
        matches!(k, crate::study::OutputKind::Reaction { .. } | crate::study::OutputKind::ReactionMoment { .. })
    };
    if s.outputs.iter().any(|o| reaction(&o.kind)) {
        return Err("/outputs: reactions are outputs of the patch model only".into());
    }
    if s.imperfection.is_some() {
        return Err("/imperfection: an imperfection is not axisymmetric in general (the patch model takes it)".into());
    }
    let section = compile::section_model(&s.material);
    if !section.is_isotropic() {
        // Its side classes assume a section symmetric about the meridian (no A₁₆, D₁₆ terms).
        return Err("/material/plies: laminates are not in the model of revolution (use the patch model)".into());
    }
    let mut model = RevolutionModel::new(&place.curve, s.discretization.degree, per_span, &section, ends)
        .map_err(|e| e.to_string())?;
    apply(&mut model, s, &place, Parts::ALL, true)?;
    let bind = binding(loaded, &model, place)?;
    let range = (s.parameter.end - s.parameter.start).abs();
    let problem = RevolutionProblem::new(model, bind, waves, range).map_err(|e| e.to_string())?;
    Ok((problem, warnings))
}

/// The parameter's binding: the load factor, or its pointer's value set on the study
/// ([`crate::study::BoundStudy`]: typed for the numbers studies step), which is validated
/// again (a value outside a field's range is an error the path can cut), and only the parts
/// the pointer feeds set on the model ([`Parts::for_pointer`]). The stimulus is proved
/// axisymmetric here at the parameter's start and end (and by the caller on the study as
/// written), not at every value.
fn binding(loaded: &LoadedStudy, model: &RevolutionModel, place: Placement) -> Result<Binding, String> {
    let path = &loaded.study.parameter.path;
    if path == "load_factor" {
        return Ok(Binding::LoadFactor);
    }
    let parts = Parts::for_pointer(path);
    let bound = crate::study::BoundStudy::new(&loaded.json, &loaded.study, path);
    let at = move |value: f64| bound.at(value).map_err(|e| format!("{}: {}", e.path, e.message));
    if parts.naturals {
        for value in [loaded.study.parameter.start, loaded.study.parameter.end] {
            let s = at(value)?;
            check_axisymmetric(model, &compile::stimulus(&s, &compile::section_model(&s.material))?, &place)?;
        }
    }
    Ok(Binding::Data(Box::new(move |m: &mut RevolutionModel, value: f64| apply(m, &at(value)?, &place, parts, false))))
}
