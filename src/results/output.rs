//! Named scalar outputs of a state (study `outputs`).

use crate::model::{EnergyParts, ShellModel};
use crate::shell::V3;
use crate::study::expr::OutputExpr;
use crate::study::{OutputKind, Study};
use std::collections::BTreeMap;

/// Area-averaged (reference area) mean and Gaussian curvature of the current surface.
pub fn average_curvatures(model: &ShellModel, u: &[f64]) -> Result<(f64, f64), String> {
    let [h, k] = model
        .area_average(u, |current| [current.mean_curvature(), current.gaussian_curvature()])
        .map_err(|e| e.to_string())?;
    Ok((h, k))
}

/// Values of all outputs at unknowns `q` and parameter `p` with energies `energy`; the run's
/// first point had the values `initial` (None: this is it), which expression outputs may read.
pub fn evaluate(
    study: &Study,
    model: &ShellModel,
    (q, p): (&[f64], f64),
    energy: &EnergyParts,
    initial: Option<&BTreeMap<String, f64>>,
) -> Result<BTreeMap<String, f64>, String> {
    let u = model.full(q);
    let mut curv = None;
    let reactions =
        study.outputs.iter().any(|o| matches!(o.kind, OutputKind::Reaction { .. } | OutputKind::ReactionMoment { .. }));
    // One residual pass for all reaction outputs, and none without them.
    let residual = match reactions {
        true => model.full_residual(q, study.solver.linear).map_err(|e| e.to_string())?,
        false => Vec::new(),
    };
    let mut out = BTreeMap::new();
    let at = |name: &str| model.current_at(study.points[name].uv, &u);
    for o in &study.outputs {
        let v = match &o.kind {
            OutputKind::Displacement { at: p, component, direction } => along(at(p).1, component, direction),
            OutputKind::Position { at: p, component } => at(p).0[component.index()],
            OutputKind::Distance { between } => (at(&between[0]).0 - at(&between[1]).0).norm(),
            OutputKind::SectionRotation { between, axis } => {
                let ((xa, wa), (xb, wb)) = (at(&between[0]), at(&between[1]));
                chord_rotation((xb - wb) - (xa - wa), xb - xa, V3::from(*axis))
            }
            OutputKind::MeanCurvature {} => curv.get_or_insert(average_curvatures(model, &u)?).0,
            OutputKind::GaussianCurvature {} => curv.get_or_insert(average_curvatures(model, &u)?).1,
            OutputKind::StretchingEnergy {} => energy.strain.stretching,
            OutputKind::BendingEnergy {} => energy.strain.bending,
            OutputKind::StrainEnergy {} => energy.strain.total(),
            OutputKind::ExternalPotential {} => -energy.work,
            OutputKind::TotalEnergy {} => energy.total(),
            OutputKind::Volume { origin } => model.enclosed_volume(&u, origin.map_or(V3::zeros(), V3::from)),
            OutputKind::Pressure {} => model.config.load_factor * model.config.pressure,
            OutputKind::Reaction { at: place, component, direction } => {
                let uv = study.points.get(place).map(|p| p.uv);
                along(model.reaction(&residual, place, uv).0, component, direction)
            }
            OutputKind::ReactionMoment { at: place, about, axis } => {
                let uv = study.points.get(place).map(|p| p.uv);
                let m = model.reaction_moment(&residual, &u, place, uv, V3::from(*about)).ok_or_else(|| {
                    format!("output `{}`: the geometry is not in the displacement's spline space", o.name)
                })?;
                m.dot(&V3::from(*axis).normalize())
            }
            OutputKind::Expression { .. } => continue,
        };
        out.insert(o.name.clone(), v);
    }
    add_expressions(study, &mut out, p, initial);
    Ok(out)
}

/// The part of `v` along a Cartesian `component` or a `direction` (validation gives exactly one).
fn along(v: V3, component: &Option<crate::study::Component>, direction: &Option<[f64; 3]>) -> f64 {
    match (component, direction) {
        (Some(c), _) => v[c.index()],
        (None, Some(d)) => v.dot(&V3::from(*d).normalize()),
        _ => f64::NAN,
    }
}

/// The rotation (rad, right-handed about `axis`, in (−π, π]) from chord `reference` to chord
/// `current`, both projected on the plane normal to the axis.
pub fn chord_rotation(reference: V3, current: V3, axis: V3) -> f64 {
    let n = axis.normalize();
    let (a, b) = (reference - n * n.dot(&reference), current - n * n.dot(&current));
    a.cross(&b).dot(&n).atan2(a.dot(&b))
}

/// Adds the study's expression outputs to `values` (its other outputs at a state of parameter
/// `p`), the run's first point having `initial` (None: this is it); NaN where one is undefined
/// there (e.g. a ratio to a zero start).
pub fn add_expressions(
    study: &Study,
    values: &mut BTreeMap<String, f64>,
    p: f64,
    initial: Option<&BTreeMap<String, f64>>,
) {
    let measured = study.measured_outputs();
    for o in &study.outputs {
        let OutputKind::Expression { value } = &o.kind else { continue };
        let e = OutputExpr::compile(value, &measured, study.parameter_alias(), &study.constants)
            .expect("study validation compiles every expression output with these arguments");
        let v = e.eval(values, initial.unwrap_or(values), p);
        values.insert(o.name.clone(), v);
    }
}
