//! Reading `result.json` and `bench.json` for figures and CSV export.
//!
//! The reader is lenient on purpose: the result contract only ever adds fields, so unknown
//! fields are ignored and everything a figure may do without is optional.

use super::PlotError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The parts of `result.json` the figures use.
#[derive(Clone, Debug, Deserialize)]
pub struct ResultFile {
    /// The study as given (its `parameter`, `outputs`, `constants` and `plot` sections are read).
    #[serde(default)]
    pub study: serde_json::Value,
    /// Branches in id order.
    #[serde(default)]
    pub branches: Vec<Branch>,
    /// Located folds, bifurcations and Maxwell points.
    #[serde(default)]
    pub events: Vec<Event>,
    /// Critical curve (two-parameter study), when the study asked for one.
    #[serde(default)]
    pub critical_curve: Option<CriticalCurve>,
}

/// One branch of the path.
#[derive(Clone, Debug, Deserialize)]
pub struct Branch {
    /// Branch id (0 is the primary path).
    pub id: usize,
    /// Index into `events` of the bifurcation the branch was switched from.
    #[serde(default)]
    pub parent_event: Option<usize>,
    /// Accepted steps in path order.
    #[serde(default)]
    pub steps: Vec<Step>,
}

/// One accepted step (see `results::StepRecord`).
#[derive(Clone, Debug, Deserialize)]
pub struct Step {
    /// Index of the step in the run (across branches), when recorded.
    #[serde(default)]
    pub step: Option<usize>,
    /// Study parameter value.
    pub parameter: f64,
    /// Outputs by name; null where the value was not finite.
    #[serde(default)]
    pub values: BTreeMap<String, Option<f64>>,
    /// `start`, `regular`, `fold`, `bifurcation`, `target`, `bound` or `step`.
    #[serde(default)]
    pub kind: String,
    /// Tangent positive definite (absent without stability output).
    #[serde(default)]
    pub stable: Option<bool>,
    /// Negative eigenvalues of the constrained tangent.
    #[serde(default)]
    pub negative_eigenvalues: Option<usize>,
    /// Total potential energy, J.
    #[serde(default)]
    pub energy: Option<f64>,
    /// Membrane strain energy, J.
    #[serde(default)]
    pub stretching_energy: Option<f64>,
    /// Bending strain energy, J.
    #[serde(default)]
    pub bending_energy: Option<f64>,
    /// Eigenvalues ω of K_T φ = ω M φ nearest zero, ascending, N/m³.
    #[serde(default)]
    pub lowest_eigenvalues: Option<Vec<f64>>,
}

impl Step {
    /// The named output, or one of the step's own quantities (`parameter`, `energy`,
    /// `stretching_energy`, `bending_energy`, `negative_eigenvalues`); `None` when missing.
    pub fn quantity(&self, name: &str) -> Option<f64> {
        if let Some(v) = self.values.get(name) {
            return *v;
        }
        match name {
            "parameter" => Some(self.parameter),
            "energy" => self.energy,
            "stretching_energy" => self.stretching_energy,
            "bending_energy" => self.bending_energy,
            "negative_eigenvalues" => self.negative_eigenvalues.map(|n| n as f64),
            _ => None,
        }
    }
}

/// A located event.
#[derive(Clone, Debug, Deserialize)]
pub struct Event {
    /// `fold`, `bifurcation`, `turning_point` or `maxwell`.
    pub kind: String,
    /// The output whose turning point this is.
    #[serde(default)]
    pub output: Option<String>,
    /// Parameter value.
    pub parameter: f64,
    /// Outputs at the event.
    #[serde(default)]
    pub values: BTreeMap<String, Option<f64>>,
    /// Branch id.
    #[serde(default)]
    pub branch: usize,
}

impl Event {
    /// The event's coordinate for quantity `name` (`parameter` or an output).
    pub fn quantity(&self, name: &str) -> Option<f64> {
        match name {
            "parameter" => Some(self.parameter),
            _ => self.values.get(name).copied().flatten(),
        }
    }
}

/// `critical_curve` of result.json.
#[derive(Clone, Debug, Deserialize)]
pub struct CriticalCurve {
    /// JSON pointer of the second study number.
    pub path: String,
    /// The stepped parameter's path.
    #[serde(default)]
    pub parameter: String,
    /// One point per value; points with an `error` have no `critical`.
    #[serde(default)]
    pub points: Vec<CriticalPoint>,
}

/// One point of a critical curve.
#[derive(Clone, Debug, Deserialize)]
pub struct CriticalPoint {
    /// Value of the second study number.
    pub value: f64,
    /// First critical value of the stepped parameter.
    #[serde(default)]
    pub critical: Option<f64>,
    /// `fold` or `bifurcation`.
    #[serde(default)]
    pub kind: Option<String>,
    /// Why this value has no critical point.
    #[serde(default)]
    pub error: Option<String>,
}

/// One study row of `bench.json` (see `bench::Row`; older files have fewer fields).
#[derive(Clone, Debug, Deserialize)]
pub struct BenchRow {
    /// Problem name.
    pub problem: String,
    /// Degree (absent in files of earlier versions).
    #[serde(default)]
    pub degree: Option<usize>,
    /// Unknowns.
    pub equations: usize,
    /// Wall time of the whole run, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_s: f64,
    /// CPU time of the whole run, s.
    #[serde(default)]
    pub cpu_s: Option<f64>,
    /// (value − reference)/reference; null when the value was not finite.
    #[serde(default)]
    pub relative_error: Option<f64>,
    /// Phase times, s (0 when absent).
    #[serde(default, deserialize_with = "nan_if_null")]
    pub assembly_s: f64,
    /// Symbolic analysis, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub symbolic_s: f64,
    /// Numeric factorizations, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub factorization_s: f64,
    /// Solves, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub solve_s: f64,
    /// Eigen solves, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub eigen_s: f64,
    /// Writing results, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub output_s: f64,
    /// The rest of the wall time, s.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub other_s: f64,
}

/// One factorization of a Newton-iteration row of `bench.json`.
#[derive(Clone, Debug, Deserialize)]
pub struct BenchFactorization {
    /// Symbolic analysis, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub symbolic_s: f64,
    /// Numeric factorization, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub numeric_s: f64,
    /// One solve, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub solve_s: f64,
}

/// One Newton-iteration row of `bench.json` (see `bench::NewtonRow`).
#[derive(Clone, Debug, Deserialize)]
pub struct BenchNewton {
    /// Degree.
    pub degree: usize,
    /// Unknowns.
    pub equations: usize,
    /// Tangent assembly, s.
    #[serde(deserialize_with = "nan_if_null")]
    pub assembly_s: f64,
    /// The default factorization.
    pub default: BenchFactorization,
}

/// `bench.json`: the rows of study runs and the Newton-iteration series (an array of rows in
/// files of earlier versions).
#[derive(Clone, Debug, Default)]
pub struct Bench {
    /// Study runs.
    pub rows: Vec<BenchRow>,
    /// Newton iterations.
    pub newton: Vec<BenchNewton>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum BenchFile {
    Rows(Vec<BenchRow>),
    Report {
        rows: Vec<BenchRow>,
        #[serde(default)]
        newton: Vec<BenchNewton>,
    },
}

/// Reads and parses a JSON file; a missing or malformed file is an input error.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, PlotError> {
    let text =
        std::fs::read_to_string(path).map_err(|e| PlotError::Input(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| PlotError::Input(format!("{} is not a valid stimshell result file: {e}", path.display())))
}

/// `DIR/result.json`.
pub fn read_result(dir: &Path) -> Result<ResultFile, PlotError> {
    read_json(&dir.join("result.json"))
}

/// `DIR/bench.json`.
pub fn read_bench(dir: &Path) -> Result<Bench, PlotError> {
    Ok(match read_json(&dir.join("bench.json"))? {
        BenchFile::Rows(rows) => Bench { rows, newton: Vec::new() },
        BenchFile::Report { rows, newton } => Bench { rows, newton },
    })
}

impl ResultFile {
    /// Output names recorded in the steps (sorted, every branch).
    pub fn value_names(&self) -> Vec<String> {
        let mut names: Vec<String> =
            self.branches.iter().flat_map(|b| b.steps.iter().flat_map(|s| s.values.keys().cloned())).collect();
        names.sort();
        names.dedup();
        names
    }

    /// The study's `/parameter/name`, falling back to the last segment of its path.
    pub fn parameter_name(&self) -> String {
        let p = &self.study["parameter"];
        match (p["name"].as_str(), p["path"].as_str()) {
            (Some(n), _) if !n.trim().is_empty() => n.to_string(),
            (_, Some(path)) => last_segment(path).to_string(),
            _ => "parameter".to_string(),
        }
    }

    /// The study's `/parameter/path` (`""` when absent).
    pub fn parameter_path(&self) -> &str {
        self.study["parameter"]["path"].as_str().unwrap_or("")
    }
}

/// Last segment of a JSON pointer (`/material/thickness` → `thickness`).
pub fn last_segment(path: &str) -> &str {
    path.rsplit('/').find(|s| !s.is_empty() && s.parse::<usize>().is_err()).unwrap_or(path)
}

/// A number of bench.json, where `null` stands for NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
