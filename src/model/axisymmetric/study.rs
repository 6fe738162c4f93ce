//! A study as a shell of revolution: the meridian of its geometry, the ends from its edge
//! supports, its section, stimulus and pressure, and the parameter bound by putting each value
//! into the study and validating it again (as the patch model's binding does) — or the reason
//! the study cannot be one.

use std::f64::consts::PI;

use super::ends::End;
use super::problem::{Binding, RevolutionProblem};
use super::RevolutionModel;
use crate::geometry::curve::PlaneCurve;
use crate::shell::stimulus::{Direction, Stimulus};
use crate::study::compile;
use crate::study::{GeometrySpec, LoadSpec, LoadedStudy, Study, SupportSpec};

/// The meridian (r, z) of an axisymmetric geometry, oriented so that A₁ × A₂ is the patch
/// constructors' normal (annulus +z, caps and zones outward), and its number of spans.
pub fn meridian(g: &GeometrySpec) -> Result<PlaneCurve, String> {
    let sphere = |r: f64, p0: f64, p1: f64| PlaneCurve::unit_arc(p0, p1).affine(|q| [r * q[1], r * q[0]]);
    match *g {
        GeometrySpec::Annulus { inner, outer, angle_deg: 360.0 } => {
            Ok(PlaneCurve::line([inner, 0.0], [outer, 0.0]))
        }
        GeometrySpec::SphericalCap { radius, polar_angle_deg } => Ok(sphere(radius, 0.0, polar_angle_deg.to_radians())),
        GeometrySpec::Hemisphere { radius } => Ok(sphere(radius, 0.0, 0.5 * PI)),
        GeometrySpec::SphericalZone { radius, polar_min_deg, polar_max_deg } => {
            Ok(sphere(radius, polar_min_deg.to_radians(), polar_max_deg.to_radians()))
        }
        _ => Err(format!(
            "/geometry: {g:?} is not a closed surface of revolution about z (the model of revolution takes an annulus of 360°, a spherical cap, hemisphere or zone)"
        )),
    }
}

/// What holds each end of the meridian (u = 0, u = 1): the edge supports, a pole where r = 0.
/// Springs are allowed only on a shell no edge holds, where they stand for the rigid-motion
/// holders the model of revolution does not need (it removes rigid motions itself); they are
/// reported in the warnings.
fn ends(s: &Study, curve: &PlaneCurve, warnings: &mut Vec<String>) -> Result<[End; 2], String> {
    let size = curve.pts.iter().fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    let pole = |p: [f64; 2]| p[0].abs() <= 1e-12 * size;
    let mut ends = [curve.pts[0], curve.pts[curve.pts.len() - 1]].map(|p| if pole(p) { End::Pole } else { End::Free });
    let mut springs = Vec::new();
    for (k, support) in s.supports.iter().enumerate() {
        let at = |name: &str| -> Result<usize, String> {
            match name {
                "u0" => Ok(0),
                "u1" => Ok(1),
                _ => Err(format!(
                    "/supports/{k}/at: `{name}` is not an end of the meridian (u0 or u1) for the model of revolution"
                )),
            }
        };
        let (end, kind) = match support {
            SupportSpec::Clamped { at: a } => (at(a)?, End::Clamped),
            SupportSpec::Pinned { at: a } => (at(a)?, End::Pinned),
            SupportSpec::Free { at: a } => (at(a)?, End::Free),
            SupportSpec::Spring { at: a, .. } => {
                springs.push(format!("/supports/{k} (spring at {a})"));
                continue;
            }
            other => {
                return Err(format!(
                    "/supports/{k}: {other:?} is not available in the model of revolution (its ends take clamped, pinned or free)"
                ))
            }
        };
        if ends[end] == End::Pole {
            return Err(format!("/supports/{k}: the end u{end} is a pole (r = 0), which holds nothing"));
        }
        ends[end] = kind;
    }
    if !springs.is_empty() {
        if ends.iter().any(End::holds) {
            return Err(format!("{}: springs on a shell an edge holds are not axisymmetric", springs.join(", ")));
        }
        warnings.push(format!(
            "{} ignored: the model of revolution removes the rigid motions of a free shell itself",
            springs.join(", ")
        ));
    }
    Ok(ends)
}

/// The follower pressure of the study's loads at load factor 1, Pa; other loads are refused.
fn pressure(s: &Study) -> Result<f64, String> {
    let mut p = 0.0;
    for (k, load) in s.loads.iter().enumerate() {
        match load {
            LoadSpec::Pressure { value } => p += value,
            other => return Err(format!("/loads/{k}: {other:?} is not axisymmetric in the model of revolution")),
        }
    }
    Ok(p)
}

/// Sets the section, stimulus and pressure of study `s` on `m`.
fn apply(m: &mut RevolutionModel, s: &Study) -> Result<(), String> {
    let section = compile::section_model(&s.material);
    m.set_section(&section);
    let stimulus = compile::stimulus(s, &section)?;
    if let Stimulus::Principal { direction: Some(Direction::Vector(_)), .. } = stimulus {
        return Err("/stimulus/direction: a Cartesian direction is not axisymmetric (use \"u\" or \"v\")".into());
    }
    m.set_stimulus(&stimulus)?;
    m.pressure = pressure(s)?;
    Ok(())
}

/// The study as a shell of revolution with side classes twist and n = 1..=`waves`, and the
/// warnings of the translation. The meridian's degree is the study's, its elements per span
/// `elements[0]` over the geometry's spans (at least one).
pub fn problem(loaded: &LoadedStudy, waves: usize) -> Result<(RevolutionProblem, Vec<String>), String> {
    let s = &loaded.study;
    let curve = meridian(&s.geometry)?;
    let spans = curve.breakpoints().len() - 1;
    let per_span = (s.discretization.elements[0] / spans).max(1);
    let mut warnings = Vec::new();
    let ends = ends(s, &curve, &mut warnings)?;
    let section = compile::section_model(&s.material);
    let mut model =
        RevolutionModel::new(&curve, s.discretization.degree, per_span, &section, ends).map_err(|e| e.to_string())?;
    apply(&mut model, s)?;
    let (json, path) = (loaded.json.clone(), s.parameter.path.clone());
    let bind: Binding = Box::new(move |m: &mut RevolutionModel, value: f64| {
        if path == "load_factor" {
            m.load_factor = value;
            return Ok(());
        }
        let study = crate::study::with_value(&json, &path, value).map_err(|e| format!("{}: {}", e.path, e.message))?;
        apply(m, &study)
    });
    let range = (s.parameter.end - s.parameter.start).abs();
    let problem = RevolutionProblem::new(model, bind, waves, range).map_err(|e| e.to_string())?;
    Ok((problem, warnings))
}
