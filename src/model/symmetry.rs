//! Stability classes of a symmetry-reduced patch.
//!
//! A model with symmetry planes (the study's `symmetry` supports) computes states symmetric
//! about every plane, and its tangent holds only the modes that are symmetric too. The
//! reflection about a plane splits the whole structure's second variation at a symmetric state
//! into the modes even and the modes odd across it, so the whole structure's stability is that
//! of 2^m classes for m planes: each the same tangent, on a DOF map with, per plane, the
//! symmetric conditions (normal component held, the others with zero slope) or the
//! antisymmetric ones ([`Support::Antisymmetry`]: in-plane components held, the normal one with
//! zero slope). The all-symmetric class is the model's own; the others are side classes for the
//! path drivers. On a mesh that the mirror images continue with C¹ joints the classes' spectra
//! together are exactly the whole structure's.
//!
//! Rigid motions that a class's conditions admit and the (mirrored) supports do not hold (a free
//! plate's rotation about its normal is antisymmetric about both planes through its centre) are
//! zero modes of the whole structure, not instabilities: each is removed by holding one DOF it
//! moves, chosen by complete pivoting on the motions' values. At an equilibrium K m = 0 for a
//! rigid motion m, so holding the DOF leaves the inertia of the other modes unchanged.

use super::{ModelError, ShellModel};
use crate::geometry::mesh::Edge;
use crate::linalg::SymmetricPattern;
use crate::shell::dofs::{DofMap, Extension, Place, Support};
use crate::study::Study;

/// One stability class of a symmetry-reduced model other than its own.
pub struct SymmetryClass {
    /// Per symmetry plane, its edge and parity ("u0 antisymmetric, v0 symmetric").
    pub label: String,
    /// The DOF map of the class's conditions (rigid motions held), its equations numbered
    /// consecutively.
    pub dofs: DofMap,
    /// The tangent's pattern on those equations (elements, then edge-moment pseudo-elements).
    pub pattern: SymmetricPattern,
    /// How each element's local arrays extend to its slots in that pattern (point supports'
    /// links; empty for most).
    pub extensions: Vec<Extension>,
    /// Rigid motions the class admits that were held to remove them.
    pub rigid_held: usize,
    /// The edges of the planes the class is antisymmetric about.
    pub antisymmetric: Vec<Edge>,
}

/// The symmetry planes among `supports`: (support index, edge, normal component).
pub fn planes(supports: &[Support]) -> Vec<(usize, Edge, usize)> {
    supports
        .iter()
        .enumerate()
        .filter_map(|(i, s)| match s {
            Support::Symmetry(Place::Edge(e), normal) => Some((i, *e, *normal)),
            _ => None,
        })
        .collect()
}

/// The side classes of a model with the study's `supports` (at most 3 planes: 7 classes): every
/// combination of symmetric and antisymmetric planes but the all-symmetric one, in binary order
/// of the antisymmetric planes (the first plane's bit lowest). `free_motions` gives the rigid
/// motions a DOF map leaves free, as values at every DOF
/// (`crate::study::admission::free_motions`). Prescribed displacements are held at zero (the
/// classes are operators of the second variation).
pub fn side_classes(
    model: &ShellModel,
    supports: &[Support],
    free_motions: impl Fn(&DofMap) -> Vec<Vec<f64>>,
) -> Result<Vec<SymmetryClass>, ModelError> {
    let planes = planes(supports);
    if planes.len() > 3 {
        return Err(ModelError::Inadmissible(format!(
            "{} symmetry planes: at most 3 are supported for the stability classes",
            planes.len()
        )));
    }
    let mut classes = Vec::new();
    for bits in 1..(1usize << planes.len()) {
        let anti = |k: usize| bits >> k & 1 == 1;
        let class_supports: Vec<Support> = supports
            .iter()
            .enumerate()
            .map(|(i, s)| match s {
                Support::Symmetry(at, n) if planes.iter().position(|p| p.0 == i).is_some_and(anti) => {
                    Support::Antisymmetry(*at, *n)
                }
                Support::Displacement { at, component, .. } => Support::Fixed(*at, vec![*component]),
                s => s.clone(),
            })
            .collect();
        let mut dofs = DofMap::new(&model.mesh, &class_supports, None).map_err(|c| {
            ModelError::Inadmissible(format!("support {} conflicts with an antisymmetric class", c.index))
        })?;
        let held = rigid_holds(&dofs, free_motions(&dofs));
        dofs.hold(&held);
        let pattern = model.pattern_on(&dofs)?;
        let extensions = model.extensions_on(&dofs);
        let label = planes
            .iter()
            .enumerate()
            .map(|(k, (_, e, _))| format!("{} {}", e.name(), if anti(k) { "antisymmetric" } else { "symmetric" }))
            .collect::<Vec<_>>()
            .join(", ");
        let antisymmetric = planes.iter().enumerate().filter(|(k, _)| anti(*k)).map(|(_, p)| p.1).collect();
        classes.push(SymmetryClass { label, dofs, pattern, extensions, rigid_held: held.len(), antisymmetric });
    }
    Ok(classes)
}

/// The label of the model's own class (every plane symmetric).
pub fn own_label(supports: &[Support]) -> String {
    planes(supports).iter().map(|(_, e, _)| format!("{} symmetric", e.name())).collect::<Vec<_>>().join(", ")
}

/// One DOF per free motion such that no combination of the motions leaves them all at zero:
/// complete pivoting on the motions' values at the free DOFs (the largest value held first, the
/// others' component along it eliminated).
fn rigid_holds(dofs: &DofMap, mut motions: Vec<Vec<f64>>) -> Vec<usize> {
    let mut held = Vec::new();
    while !motions.is_empty() {
        let mut best = (0, 0, 0.0f64);
        for (j, m) in motions.iter().enumerate() {
            for (d, v) in m.iter().enumerate() {
                if dofs.equation[d].is_some() && !held.contains(&d) && v.abs() > best.2 {
                    best = (j, d, v.abs());
                }
            }
        }
        let (j, d, size) = best;
        if size == 0.0 {
            break;
        }
        let pivot = motions.swap_remove(j);
        for m in &mut motions {
            let f = m[d] / pivot[d];
            m.iter_mut().zip(&pivot).for_each(|(x, p)| *x -= f * p);
        }
        held.push(d);
    }
    held
}

/// The rigid motions that the study's supports other than springs leave free on `model`'s own
/// DOF map, in its unknowns (each its value at a DOF of every equation): those only springs
/// hold. A structure held against rigid motion by weak springs (1e-9 N/m on a free sphere or
/// plate) has them as eigenvalues of order k/‖u‖²_M ≈ 1e-10, as near zero as a located
/// critical point's: the own class's eigen solves leave them out (`path::problem::Deflation`).
/// Without that the free plate's first mode (a cylinder) was 0.89 of its M-norm rigid motion
/// and the free sphere's 1 − 1.5e-8.
pub fn spring_held_motions(model: &ShellModel, study: &Study) -> Vec<Vec<f64>> {
    let mut bare = study.clone();
    bare.supports.retain(|s| !matches!(s, crate::study::SupportSpec::Spring { .. }));
    let dofs = &model.config.dofs;
    let motions = crate::study::admission::free_motions(model, &bare, dofs);
    motions
        .iter()
        .map(|m| {
            let mut q = vec![0.0; dofs.n_equations];
            dofs.equation.iter().zip(m).for_each(|(e, v)| e.iter().for_each(|k| q[*k] = *v));
            q
        })
        .collect()
}
