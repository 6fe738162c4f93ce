//! Named scalar outputs of a state (study `outputs`).

use crate::model::{EnergyParts, ShellModel};
use crate::shell::{self, Forms, V3};
use crate::study::{OutputKind, Study};
use std::collections::BTreeMap;

/// Area-averaged (reference area) mean and Gaussian curvature of the current surface.
pub fn average_curvatures(model: &ShellModel, u: &[f64]) -> Result<(f64, f64), String> {
    let (mut h, mut k, mut area) = (0.0, 0.0, 0.0);
    let mut basis = crate::geometry::mesh::LocalBasis::default();
    for (e, el) in model.mesh.elements.iter().enumerate() {
        let ul = crate::geometry::mesh::gather(&el.functions, u);
        for qi in el.points.clone() {
            let qp = &model.mesh.points[qi];
            model.mesh.point_basis_into(e, qi, &mut basis);
            let frame = shell::current_frame(&qp.reference.frame, &basis.derivs(), &ul);
            let cur = Forms::new(frame).map_err(|e| e.to_string())?;
            h += cur.mean_curvature() * qp.area;
            k += cur.gaussian_curvature() * qp.area;
            area += qp.area;
        }
    }
    Ok((h / area, k / area))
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
