//! Result files: `steps.jsonl` streamed (one accepted step per line, flushed at once, so a
//! crash loses nothing already computed) and `result.json` written atomically at the end.
//!
//! `result.json` contract: `{"stimshell_version", "study", "branches": [{"id", "steps":
//! [{"parameter", "values": {NAME: number}, "newton_iterations", "residual_norm"}]}],
//! "events": [...], "timing": {...}}`; later versions add fields, none is removed.

use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One accepted step as recorded.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct StepRecord {
    /// Parameter value.
    pub parameter: f64,
    /// Output values by name (non-finite values are written as null).
    pub values: BTreeMap<String, f64>,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// Final residual norm, N.
    pub residual_norm: f64,
    /// Residual scale of the relative test, N.
    pub residual_scale: f64,
    /// Halvings of the nominal increment that led here.
    pub step_cuts: usize,
}

/// Wall-clock costs, s, and problem size.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Whole run.
    pub total_s: f64,
    /// Assembling residuals and tangents.
    pub assembly_s: f64,
    /// Numeric factorizations.
    pub factorization_s: f64,
    /// Triangular solves.
    pub solve_s: f64,
    /// Unknowns.
    pub equations: usize,
    /// Elements.
    pub elements: usize,
    /// Stored non-zeros of the tangent (one triangle).
    pub tangent_nnz: usize,
    /// Non-zeros of the factor.
    pub factor_nnz: usize,
    /// Residual assemblies / factorizations.
    pub residual_evaluations: usize,
    /// Factorizations.
    pub factorizations: usize,
}

/// Writes a run's results into a directory.
pub struct ResultWriter {
    dir: PathBuf,
    steps: BufWriter<File>,
    records: Vec<StepRecord>,
}

impl ResultWriter {
    /// Creates `dir` (and parents) and a fresh `steps.jsonl`.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        fs::create_dir_all(dir)?;
        let steps = BufWriter::new(File::create(dir.join("steps.jsonl"))?);
        Ok(ResultWriter { dir: dir.to_path_buf(), steps, records: Vec::new() })
    }

    /// Appends a step to `steps.jsonl` and flushes it to the OS before returning.
    pub fn push(&mut self, branch: usize, rec: StepRecord) -> std::io::Result<()> {
        let mut line = serde_json::to_value(&rec)?;
        line["branch"] = branch.into();
        line["step"] = self.records.len().into();
        writeln!(self.steps, "{line}")?;
        self.steps.flush()?;
        self.records.push(rec);
        Ok(())
    }

    /// Steps recorded so far.
    pub fn records(&self) -> &[StepRecord] {
        &self.records
    }

    /// Writes `result.json` (via a temporary file and rename, so it is never half-written).
    pub fn finish(&mut self, study: &serde_json::Value, status: &str, timing: &Timing) -> std::io::Result<PathBuf> {
        let doc = serde_json::json!({
            "stimshell_version": env!("CARGO_PKG_VERSION"),
            "study": study,
            "status": status,
            "branches": [{"id": 0, "parent_event": null, "steps": &self.records}],
            "events": [],
            "timing": timing,
        });
        let path = self.dir.join("result.json");
        let tmp = self.dir.join("result.json.tmp");
        fs::write(&tmp, serde_json::to_string_pretty(&doc)?)?;
        fs::rename(&tmp, &path)?;
        Ok(path)
    }
}
