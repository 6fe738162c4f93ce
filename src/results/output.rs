//! Named scalar outputs of a state (study `outputs`).

use crate::model::{EnergyParts, ShellModel};
use crate::shell::V3;
use crate::study::{OutputKind, Study};
use std::collections::BTreeMap;

/// Area-averaged (reference area) mean and Gaussian curvature of the current surface.
pub fn average_curvatures(model: &ShellModel, u: &[f64]) -> Result<(f64, f64), String> {
    let [h, k] = model
        .area_average(u, |current| [current.mean_curvature(), current.gaussian_curvature()])
        .map_err(|e| e.to_string())?;
    Ok((h, k))
}

/// Values of all outputs at unknowns `q` with energies `energy`.
pub fn evaluate(
    study: &Study,
    model: &ShellModel,
    q: &[f64],
    energy: &EnergyParts,
) -> Result<BTreeMap<String, f64>, String> {
    let u = model.full(q);
    let mut curv = None;
    let mut out = BTreeMap::new();
    let at = |name: &str| model.current_at(study.points[name].uv, &u);
    for o in &study.outputs {
        let v = match &o.kind {
            OutputKind::Displacement { at: p, component, direction } => {
                let w = at(p).1;
                match (component, direction) {
                    (Some(c), _) => w[c.index()],
                    (None, Some(d)) => w.dot(&V3::new(d[0], d[1], d[2]).normalize()),
                    _ => f64::NAN,
                }
            }
            OutputKind::Position { at: p, component } => at(p).0[component.index()],
            OutputKind::Distance { between } => (at(&between[0]).0 - at(&between[1]).0).norm(),
            OutputKind::MeanCurvature {} => curv.get_or_insert(average_curvatures(model, &u)?).0,
            OutputKind::GaussianCurvature {} => curv.get_or_insert(average_curvatures(model, &u)?).1,
            OutputKind::StretchingEnergy {} => energy.strain.stretching,
            OutputKind::BendingEnergy {} => energy.strain.bending,
            OutputKind::StrainEnergy {} => energy.strain.total(),
            OutputKind::ExternalPotential {} => -energy.work,
            OutputKind::TotalEnergy {} => energy.total(),
        };
        out.insert(o.name.clone(), v);
    }
    Ok(out)
}
