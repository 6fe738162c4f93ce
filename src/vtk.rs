//! VTK XML structured-grid files (`.vts`) of the shell surface for ParaView: the surface sampled
//! on a regular grid in the patch parameters, with vector fields as point data.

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
    let lines = |d: usize| -> Vec<f64> {
        let b = model.mesh.bases[d].breakpoints();
        let mut v: Vec<f64> = b.windows(2).flat_map(|w| (0..per_element).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / per_element as f64)).collect();
        v.push(*b.last().expect("breakpoints"));
        v
    };
    let (lu, lv) = (lines(0), lines(1));
    let uv = lv.iter().flat_map(|v| lu.iter().map(move |u| [*u, *v])).collect();
    Grid { size: [lu.len(), lv.len()], uv }
}

/// Values of a full-DOF field (3 per field function) at the grid points.
pub fn sample(model: &ShellModel, g: &Grid, field: &[f64]) -> Vec<V3> {
    g.uv.iter().map(|&uv| model.current_at(uv, field).1).collect()
}

/// Writes `path` with points at reference + `displacement` and the named vector fields.
pub fn write_vts(path: &Path, model: &ShellModel, g: &Grid, displacement: &[f64], fields: &[(&str, &[f64])]) -> std::io::Result<()> {
    let pos: Vec<V3> = g.uv.iter().map(|&uv| model.current_at(uv, displacement).0).collect();
    let [nx, ny] = g.size;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(s, r#"<VTKFile type="StructuredGrid" version="1.0" byte_order="LittleEndian">"#);
    let _ = writeln!(s, r#"<StructuredGrid WholeExtent="0 {} 0 {} 0 0"><Piece Extent="0 {} 0 {} 0 0">"#, nx - 1, ny - 1, nx - 1, ny - 1);
    let _ = writeln!(s, "<PointData Vectors=\"displacement\">");
    let mut all: Vec<(&str, Vec<V3>)> = vec![("displacement", sample(model, g, displacement))];
    all.extend(fields.iter().map(|(n, f)| (*n, sample(model, g, f))));
    for (name, vals) in &all {
        write_array(&mut s, name, vals);
    }
    let _ = writeln!(s, "</PointData><Points>");
    write_array(&mut s, "Points", &pos);
    let _ = writeln!(s, "</Points></Piece></StructuredGrid></VTKFile>");
    std::fs::write(path, s)
}

fn write_array(s: &mut String, name: &str, vals: &[V3]) {
    let _ = writeln!(s, r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#);
    for v in vals {
        let _ = writeln!(s, "{:.17e} {:.17e} {:.17e}", v[0], v[1], v[2]);
    }
    let _ = writeln!(s, "</DataArray>");
}
