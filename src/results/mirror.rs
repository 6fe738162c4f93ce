//! Mirror images of a symmetry-reduced model's sampled surface: the whole structure for
//! pictures and VTK (`stimshell shape --mirror`, `stimshell vtk --mirror`).
//!
//! A grid sampled on the patch (u fastest) is reflected across the plane of a `symmetry`
//! support's edge: the mirrored points are appended on the far side of that edge in reversed
//! parameter order, so that the whole grid stays one structured grid with a consistent
//! orientation (the reflection and the reversal each flip it). Reflecting across the plane with
//! unit normal e_c maps a position's c-component x_c to 2 d − x_c (d: the plane's offset) and a
//! vector field even across the plane (a symmetric state's displacement, a symmetric mode) to
//! the reflected vector (v_c negated); a field odd across it (an antisymmetric class's mode)
//! to minus the reflected vector (the other components negated). Scalars and principal pairs
//! (curvatures, principal strains) are invariant: the reflected surface's normal is the
//! reflected normal.

use crate::geometry::mesh::Edge;
use crate::results::vtk::PointArray;
use crate::shell::V3;
use crate::study::{Study, SupportSpec};

/// A symmetry plane of the model: its edge, the Cartesian axis of its normal and its offset
/// along that axis (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// The patch edge on the plane.
    pub edge: Edge,
    /// The normal's Cartesian axis (0, 1, 2).
    pub normal: usize,
    /// The plane is x_normal = offset, m.
    pub offset: f64,
}

/// A sampled grid: its size (points per direction, u fastest) and positions (m).
#[derive(Clone, Debug, PartialEq)]
pub struct SampledGrid {
    /// Points per direction.
    pub size: [usize; 2],
    /// Positions, u fastest.
    pub points: Vec<V3>,
}

/// The grid index (i, j) of the mirrored grid's point (i', j') and whether it is a reflected
/// point, for a grid of `size` mirrored across `edge`.
fn source(size: [usize; 2], edge: Edge, [i, j]: [usize; 2]) -> ([usize; 2], bool) {
    let [nx, ny] = size;
    match edge {
        Edge::U0 if i < nx - 1 => ([nx - 1 - i, j], true),
        Edge::U0 => ([i - (nx - 1), j], false),
        Edge::U1 if i >= nx => ([2 * (nx - 1) - i, j], true),
        Edge::U1 => ([i, j], false),
        Edge::V0 if j < ny - 1 => ([i, ny - 1 - j], true),
        Edge::V0 => ([i, j - (ny - 1)], false),
        Edge::V1 if j >= ny => ([i, 2 * (ny - 1) - j], true),
        Edge::V1 => ([i, j], false),
    }
}

/// The grid and its point arrays mirrored across `plane`. `odd(name)` says whether the vector
/// array `name` is odd across the plane (an antisymmetric mode); every other vector array is
/// taken as even.
pub fn mirror(
    grid: &SampledGrid,
    arrays: &[PointArray],
    plane: &Plane,
    odd: &dyn Fn(&str) -> bool,
) -> (SampledGrid, Vec<PointArray>) {
    let [nx, ny] = grid.size;
    let size = match plane.edge {
        Edge::U0 | Edge::U1 => [2 * nx - 1, ny],
        Edge::V0 | Edge::V1 => [nx, 2 * ny - 1],
    };
    let c = plane.normal;
    let map: Vec<(usize, bool)> = (0..size[1])
        .flat_map(|j| (0..size[0]).map(move |i| (i, j)))
        .map(|(i, j)| {
            let ([si, sj], reflected) = source(grid.size, plane.edge, [i, j]);
            (si + nx * sj, reflected)
        })
        .collect();
    let points = map
        .iter()
        .map(|&(k, reflected)| {
            let mut x = grid.points[k];
            if reflected {
                x[c] = 2.0 * plane.offset - x[c];
            }
            x
        })
        .collect();
    let arrays = arrays
        .iter()
        .map(|a| {
            let n = a.components;
            let flip: [f64; 3] = match (n, odd(&a.name)) {
                (3, false) => std::array::from_fn(|k| if k == c { -1.0 } else { 1.0 }),
                (3, true) => std::array::from_fn(|k| if k == c { 1.0 } else { -1.0 }),
                _ => [1.0; 3],
            };
            let values = map
                .iter()
                .flat_map(|&(k, reflected)| {
                    a.values[n * k..n * (k + 1)]
                        .iter()
                        .enumerate()
                        .map(move |(m, v)| if reflected { v * flip[m] } else { *v })
                })
                .collect();
            PointArray { name: a.name.clone(), components: n, values }
        })
        .collect();
    (SampledGrid { size, points }, arrays)
}

/// [`mirror`] across every plane in turn: the whole structure of a half or quarter model.
/// `odd(plane, name)`: whether array `name` is odd across `plane`.
pub fn mirror_all(
    grid: SampledGrid,
    arrays: Vec<PointArray>,
    planes: &[Plane],
    odd: &dyn Fn(&Plane, &str) -> bool,
) -> (SampledGrid, Vec<PointArray>) {
    planes.iter().fold((grid, arrays), |(g, a), p| mirror(&g, &a, p, &|name| odd(p, name)))
}

/// The symmetry planes of `study` (its `symmetry` supports), their offsets read from the
/// `reference` grid's point on each edge.
pub fn planes(study: &Study, reference: &SampledGrid) -> Vec<Plane> {
    let [nx, ny] = reference.size;
    study
        .supports
        .iter()
        .filter_map(|s| match s {
            SupportSpec::Symmetry { at, normal } => Some((Edge::parse(at)?, normal.index())),
            _ => None,
        })
        .map(|(edge, normal)| {
            let corner = match edge {
                Edge::U0 | Edge::V0 => 0,
                Edge::U1 => nx - 1,
                Edge::V1 => nx * (ny - 1),
            };
            Plane { edge, normal, offset: reference.points[corner][normal] }
        })
        .collect()
}
