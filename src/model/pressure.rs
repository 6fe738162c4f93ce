//! Where a follower pressure's symmetric load stiffness is its exact derivative, and the note a
//! run records where it is not.

use crate::geometry::mesh::{Edge, Mesh};
use crate::study::{LoadSpec, Study};

/// Where a follower pressure's load stiffness in the tangent is not exact: None when the
/// study has no pressure on the surface alone (a `closed_by` pressure is conservative), is
/// linear, or every edge of its patch is exact.
///
/// The tangent carries the symmetric part of the pressure's load stiffness (element by
/// element, ½(K + Kᵀ)). The exact derivative differs from it by a boundary integral of
/// `p (δu × Δu)·τ` along the edges (τ the edge tangent), which vanishes on a closed surface, at
/// an edge of zero length (a pole), and wherever the edge's free displacements δu, Δu lie on
/// one line or in one plane that holds τ: an edge clamped, pinned, a symmetry plane, or fixed
/// in two or three components, or in one component c with the edge normal to c (a rim on
/// rollers). Elsewhere — a free edge, or one fixed in a component along it — the pressure is
/// not conservative: the tangent is then not its Jacobian (Newton converges linearly) and the
/// stability counts are those of its symmetric part, which the note says. (Discretely, the
/// identity holds up to the quadrature's error: the integrands are of higher degree than
/// p + 1 Gauss points integrate.) `tests/follower_pressure.rs` checks these statements against
/// finite differences.
pub fn pressure_stiffness_note(mesh: &Mesh, study: &Study) -> Option<String> {
    use crate::study::SupportSpec;
    let pressure = study.loads.iter().position(|l| matches!(l, LoadSpec::Pressure { closed_by: None, .. }))?;
    if study.solver.linear {
        return None;
    }
    let exact = |edge: Edge, points: &[crate::geometry::mesh::EdgePoint]| {
        let mut held = [false; 3];
        for s in study.supports.iter().filter(|s| s.at() == edge.name()) {
            match s {
                SupportSpec::Clamped { .. } | SupportSpec::Pinned { .. } | SupportSpec::Symmetry { .. } => return true,
                SupportSpec::Fixed { components, .. } => components.iter().for_each(|c| held[c.index()] = true),
                _ => {}
            }
        }
        let along = 1 - edge.across().0;
        match held.iter().filter(|h| **h).count() {
            0 => false,
            1 => {
                let c = held.iter().position(|h| *h).expect("one held component");
                points.iter().all(|p| p.frame.a[along][c].abs() <= 1e-9 * p.frame.a[along].norm())
            }
            _ => true,
        }
    };
    let open: Vec<&str> =
        mesh.boundary_edges().into_iter().filter(|(e, points)| !exact(*e, points)).map(|(e, _)| e.name()).collect();
    (!open.is_empty()).then(|| {
        format!(
            "/loads/{pressure}: the follower pressure is not conservative on this shell (edges {} are free or held along themselves): the tangent carries the symmetric part of its load stiffness, exact only on closed surfaces and where the free displacements of every edge lie in a plane that holds the edge (clamped, pinned, symmetry, fixed in two components or in the one normal to the edge), so Newton converges more slowly and the stability counts are those of that symmetric part; `closed_by` (\"edges\" or a point) makes it conservative",
            open.join(", ")
        )
    })
}
