//! CSV export of branches (`stimshell export`): one row per step, RFC 4180 (CRLF line ends,
//! fields with a comma, quote or line break quoted, quotes doubled); missing values empty.

use super::data::{Branch, ResultFile, Step};
use super::PlotError;

/// Fixed leading columns; then every output name, then lowest_eigenvalue_1..k.
pub const FIXED_COLUMNS: [&str; 9] = [
    "step",
    "branch",
    "parameter",
    "kind",
    "stable",
    "negative_eigenvalues",
    "energy",
    "stretching_energy",
    "bending_energy",
];

/// One field, quoted where RFC 4180 requires it.
pub fn field(text: &str) -> String {
    if text.contains([',', '"', '\r', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// A number as the shortest text that reads back to the same f64 (exponent form outside
/// [1e-4, 1e15), where plain digits would run long); empty when missing or not finite.
pub fn number(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => {
            if v == 0.0 || (1e-4..1e15).contains(&v.abs()) {
                format!("{v}")
            } else {
                format!("{v:e}")
            }
        }
        _ => String::new(),
    }
}

/// The branches to export: all, or the one with id `branch`; an unknown or empty branch is an error.
fn selected(r: &ResultFile, branch: Option<usize>) -> Result<Vec<&Branch>, PlotError> {
    let ids: Vec<String> = r.branches.iter().map(|b| b.id.to_string()).collect();
    let chosen: Vec<&Branch> = r.branches.iter().filter(|b| branch.is_none_or(|id| b.id == id)).collect();
    match (branch, chosen.first()) {
        (Some(id), None) => {
            Err(PlotError::Input(format!("no branch {id} in result.json (branches: {})", ids.join(", "))))
        }
        (Some(id), Some(b)) if b.steps.is_empty() => Err(PlotError::Input(format!("branch {id} has no steps"))),
        (None, _) if chosen.iter().all(|b| b.steps.is_empty()) => {
            Err(PlotError::Input("result.json has no steps".into()))
        }
        _ => Ok(chosen),
    }
}

/// Column of output `name`: the name itself, or `values.NAME` where it would repeat a fixed
/// column (studies often record `bending_energy` as an output too).
pub fn value_column(name: &str) -> String {
    if FIXED_COLUMNS.contains(&name) {
        format!("values.{name}")
    } else {
        name.to_string()
    }
}

/// One step's row.
fn row(s: &Step, index: usize, branch: usize, names: &[String], k: usize) -> Vec<String> {
    let mut cells = vec![
        s.step.unwrap_or(index).to_string(),
        branch.to_string(),
        number(Some(s.parameter)),
        field(&s.kind),
        s.stable.map_or(String::new(), |b| b.to_string()),
        s.negative_eigenvalues.map_or(String::new(), |n| n.to_string()),
        number(s.energy),
        number(s.stretching_energy),
        number(s.bending_energy),
    ];
    cells.extend(names.iter().map(|n| number(s.values.get(n).copied().flatten())));
    let eig = s.lowest_eigenvalues.as_deref().unwrap_or(&[]);
    cells.extend((0..k).map(|j| number(eig.get(j).copied())));
    cells
}

/// The CSV text of `branch` (or of every branch, told apart by the `branch` column).
pub fn export(r: &ResultFile, branch: Option<usize>) -> Result<String, PlotError> {
    let branches = selected(r, branch)?;
    let steps = || branches.iter().flat_map(|b| b.steps.iter());
    let mut names: Vec<String> = steps().flat_map(|s| s.values.keys().cloned()).collect();
    names.sort();
    names.dedup();
    let k = steps().filter_map(|s| s.lowest_eigenvalues.as_ref().map(Vec::len)).max().unwrap_or(0);
    let mut header: Vec<String> = FIXED_COLUMNS.iter().map(|c| c.to_string()).collect();
    header.extend(names.iter().map(|n| field(&value_column(n))));
    header.extend((1..=k).map(|j| format!("lowest_eigenvalue_{j}")));
    let mut out = header.join(",") + "\r\n";
    for b in branches {
        for (i, s) in b.steps.iter().enumerate() {
            out += &row(s, i, b.id, &names, k).join(",");
            out += "\r\n";
        }
    }
    Ok(out)
}
