//! Axis labels with units, inferred from the study embedded in result.json.

use super::data::{last_segment, ResultFile};

/// Unit of a study number addressed by a JSON pointer, when the schema fixes it (SI, as the
/// README's unit table); `None` for dimensionless or user-defined numbers (constants).
pub fn unit_of_path(study: &serde_json::Value, path: &str) -> Option<&'static str> {
    let seg: Vec<&str> = path.split('/').filter(|s| !s.is_empty()).collect();
    match seg.as_slice() {
        ["material", "thickness"] | ["material", "layers", _, "thickness"] => Some("m"),
        ["material", "young"] | ["material", "layers", _, "young"] => Some("Pa"),
        ["stimulus", "curvature", ..] => Some("1/m"),
        ["stimulus", "voltage"] => Some("V"),
        ["stimulus", "permittivity"] => Some("F/m"),
        ["supports", _, "value"] => Some("m"),
        ["supports", _, "stiffness"] => Some("N/m"),
        ["loads", i, field] => load_unit(&study["loads"][i.parse::<usize>().ok()?], field),
        _ => None,
    }
}

/// Unit of a load's number: pressure in Pa, edge moments in N·m/m, forces by their type.
fn load_unit(load: &serde_json::Value, field: &str) -> Option<&'static str> {
    match (load["type"].as_str()?, field) {
        ("pressure", "value") => Some("Pa"),
        ("edge_moment", "moment") => Some("N·m/m"),
        ("point_force", "force") => Some("N"),
        ("edge_force", "force") => Some("N/m"),
        ("surface_load", "traction") => Some("N/m²"),
        _ => None,
    }
}

/// Unit of a named output, from its type in the study's `outputs`.
pub fn unit_of_output(study: &serde_json::Value, name: &str) -> Option<&'static str> {
    let outputs = study["outputs"].as_array()?;
    let o = outputs.iter().find(|o| o["name"].as_str() == Some(name))?;
    match o["type"].as_str()? {
        "displacement" | "position" | "distance" => Some("m"),
        "mean_curvature" => Some("1/m"),
        "gaussian_curvature" => Some("1/m²"),
        "stretching_energy" | "bending_energy" | "strain_energy" | "external_potential" | "total_energy" => Some("J"),
        _ => None,
    }
}

/// `text (unit)`, or `text` alone when the unit is unknown.
pub fn with_unit(text: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("{text} ({u})"),
        None => text.to_string(),
    }
}

/// Label of the study parameter axis: its name and the unit of the number it steps.
pub fn parameter_label(r: &ResultFile) -> String {
    let path = r.parameter_path();
    let unit = if path == "load_factor" { None } else { unit_of_path(&r.study, path) };
    with_unit(&r.parameter_name(), unit)
}

/// Label of any quantity a step carries (`parameter`, an output, an energy).
pub fn quantity_label(r: &ResultFile, name: &str) -> String {
    match name {
        "parameter" => parameter_label(r),
        "energy" => "total potential energy Π (J)".into(),
        "stretching_energy" if unit_of_output(&r.study, name).is_none() => "stretching energy (J)".into(),
        "bending_energy" if unit_of_output(&r.study, name).is_none() => "bending energy (J)".into(),
        "negative_eigenvalues" => "negative eigenvalues of K_T".into(),
        _ => with_unit(name, unit_of_output(&r.study, name)),
    }
}

/// Label of the second study number of a critical curve (`/material/thickness` → `thickness (m)`).
pub fn path_label(study: &serde_json::Value, path: &str) -> String {
    with_unit(last_segment(path), unit_of_path(study, path))
}

/// Label of the eigenvalue axis (units from `stability`: displacements in m, M in m²).
pub const EIGENVALUE_LABEL: &str = "eigenvalues ω of (K_T, M) (N/m³)";
