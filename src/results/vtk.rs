//! VTK XML files for ParaView: structured grids (`.vts`) of the shell surface sampled on a
//! regular grid in the patch parameters, with scalar, pair and vector point data, and
//! collections (`.pvd`) of them as time series. The single VTK writer of the crate.

use crate::model::ShellModel;
use crate::shell::V3;
use std::fmt::Write as _;
use std::path::Path;

/// A sampled surface: grid size and point positions (m), u fastest.
pub struct Grid {
    /// Points per direction.
    pub size: [usize; 2],
    /// Parameters of each point.
    pub uv: Vec<[f64; 2]>,
}

/// A grid with `per_element` intervals in every element (element boundaries are grid lines).
pub fn grid(model: &ShellModel, per_element: usize) -> Grid {
    let [lu, lv] = model.parameter_lines(per_element);
    let uv = lv.iter().flat_map(|v| lu.iter().map(move |u| [*u, *v])).collect();
    Grid { size: [lu.len(), lv.len()], uv }
}

/// Values of a full-DOF field (3 per field function) at the grid points.
pub fn sample(model: &ShellModel, g: &Grid, field: &[f64]) -> Vec<V3> {
    g.uv.iter().map(|&uv| model.current_at(uv, field).1).collect()
}

/// Writes `path` with points at reference + `displacement` and the named vector fields.
pub fn write_vts(
    path: &Path,
    model: &ShellModel,
    g: &Grid,
    displacement: &[f64],
    fields: &[(&str, &[f64])],
) -> std::io::Result<()> {
    let all: Vec<&[f64]> = std::iter::once(displacement).chain(fields.iter().map(|f| f.1)).collect();
    let mut values = vec![Vec::with_capacity(g.uv.len()); all.len()];
    let mut at = Vec::with_capacity(all.len());
    let pos: Vec<V3> =
        g.uv.iter()
            .map(|&uv| {
                at.clear();
                let x0 = model.fields_at(uv, &all, &mut at);
                values.iter_mut().zip(&at).for_each(|(v, w)| v.push(*w));
                x0 + at[0]
            })
            .collect();
    let names = std::iter::once("displacement").chain(fields.iter().map(|f| f.0));
    let arrays: Vec<PointArray> = names.zip(&values).map(|(n, v)| PointArray::vectors(n, v)).collect();
    write_grid(path, g.size, &pos, &[], &arrays)
}

/// A point-data array: `components` values per point, point after point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointArray {
    /// Array name shown in ParaView.
    pub name: String,
    /// Values per point (1: scalar, 2: pair, 3: vector).
    pub components: usize,
    /// All values, point-major.
    pub values: Vec<f64>,
}

impl PointArray {
    /// A 3-component array from vectors.
    pub fn vectors(name: &str, v: &[V3]) -> Self {
        PointArray { name: name.into(), components: 3, values: v.iter().flat_map(|x| [x[0], x[1], x[2]]).collect() }
    }

    /// A 1-component array.
    pub fn scalars(name: &str, v: Vec<f64>) -> Self {
        PointArray { name: name.into(), components: 1, values: v }
    }

    /// A 2-component array (e.g. principal values, larger first).
    pub fn pairs(name: &str, v: &[[f64; 2]]) -> Self {
        PointArray { name: name.into(), components: 2, values: v.iter().flatten().copied().collect() }
    }
}

/// Writes a structured grid of `size` points (u fastest) at positions `points` (m) with global
/// scalars `field_data` (e.g. the parameter value) and `arrays` as point data. The first
/// 3-component array is marked as the vectors, the first 1-component one as the scalars.
/// Values are written with 17 significant digits, so they read back exactly.
pub fn write_grid(
    path: &Path,
    size: [usize; 2],
    points: &[V3],
    field_data: &[(&str, f64)],
    arrays: &[PointArray],
) -> std::io::Result<()> {
    let [nx, ny] = size;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(s, r#"<VTKFile type="StructuredGrid" version="1.0" byte_order="LittleEndian">"#);
    let _ = writeln!(s, r#"<StructuredGrid WholeExtent="0 {} 0 {} 0 0">"#, nx - 1, ny - 1);
    if !field_data.is_empty() {
        let _ = writeln!(s, "<FieldData>");
        for (name, v) in field_data {
            let _ = writeln!(
                s,
                r#"<DataArray type="Float64" Name="{name}" NumberOfTuples="1" format="ascii">{v:.17e}</DataArray>"#
            );
        }
        let _ = writeln!(s, "</FieldData>");
    }
    let _ = writeln!(s, r#"<Piece Extent="0 {} 0 {} 0 0">"#, nx - 1, ny - 1);
    let _ = write!(s, "<PointData");
    for (attr, k) in [("Vectors", 3), ("Scalars", 1)] {
        if let Some(a) = arrays.iter().find(|a| a.components == k) {
            let _ = write!(s, r#" {attr}="{}""#, a.name);
        }
    }
    let _ = writeln!(s, ">");
    for a in arrays {
        write_array(&mut s, &a.name, a.components, &a.values);
    }
    let _ = writeln!(s, "</PointData><Points>");
    let flat: Vec<f64> = points.iter().flat_map(|x| [x[0], x[1], x[2]]).collect();
    write_array(&mut s, "Points", 3, &flat);
    let _ = writeln!(s, "</Points></Piece></StructuredGrid></VTKFile>");
    std::fs::write(path, s)
}

fn write_array(s: &mut String, name: &str, components: usize, vals: &[f64]) {
    let _ = writeln!(s, r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="{components}" format="ascii">"#);
    // The shortest representation that reads back to the same f64 (exact, unlike a fixed 17
    // digits), by zmij: std's formatting took a fifth of a small model's whole run.
    let mut buffer = zmij::Buffer::new();
    for row in vals.chunks(components) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                s.push(' ');
            }
            s.push_str(buffer.format(*v));
        }
        s.push('\n');
    }
    let _ = writeln!(s, "</DataArray>");
}

/// Writes a ParaView collection (`.pvd`) of `(time, file)` entries, files relative to the
/// collection's directory. ParaView needs strictly increasing times; the caller chooses them.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> std::io::Result<()> {
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(s, r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#);
    let _ = writeln!(s, "<Collection>");
    for (t, file) in entries {
        let _ = writeln!(s, r#"<DataSet timestep="{t:.17e}" group="" part="0" file="{file}"/>"#);
    }
    let _ = writeln!(s, "</Collection>");
    let _ = writeln!(s, "</VTKFile>");
    std::fs::write(path, s)
}
