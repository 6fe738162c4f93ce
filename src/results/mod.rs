//! Result records and the files they stream to. Every record is appended and flushed as soon as
//! it is found, so a crash loses nothing already computed, and `result.json` (written at the
//! end, atomically) is a function of the streamed files plus the run's timing:
//!
//! - `steps.jsonl`: one [`StepRecord`] per accepted step, with its state in `states.bin`
//!   ([`crate::results::states`]);
//! - `events.jsonl`: one [`EventRecord`] per located fold, bifurcation or turning point (Maxwell
//!   points are found from all steps at the end and appended then);
//! - `branches.jsonl`: one [`BranchRecord`] line when a branch is planned (at its bifurcation)
//!   and one when it ends; the last line of an id holds its status.
//!
//! `result.json` contract: `{"stimshell_version", "format", "study", "status", "branches": [{"id",
//! "parent_event", "direction", "mode", "status", "steps": [...]}], "events": [...], "warnings",
//! "timing": {...}}`; later versions add fields, none is removed.

pub mod drawn;
pub mod fonts;
pub mod mirror;
pub mod output;
pub mod plot;
pub(crate) mod recorder;
pub mod render;
pub mod revolved;
pub mod rundir;
pub mod series;
pub mod shape;
pub mod states;
pub mod surface_fields;
pub mod vtk;

use crate::results::states::{StateHeader, StateRecord, StateWriter};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Output values by name; non-finite values are written as null and read back as NaN.
pub type Values = BTreeMap<String, f64>;

fn values_with_nulls<'de, D: Deserializer<'de>>(d: D) -> Result<Values, D::Error> {
    let m: BTreeMap<String, Option<f64>> = BTreeMap::deserialize(d)?;
    Ok(m.into_iter().map(|(k, v)| (k, v.unwrap_or(f64::NAN))).collect())
}

fn f64_or_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// One accepted step as recorded.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct StepRecord {
    /// Global step index: its line in `steps.jsonl` and its record in `states.bin`.
    pub step: usize,
    /// Branch the step belongs to (grouped in result.json).
    pub branch: usize,
    /// Parameter value.
    pub parameter: f64,
    /// Output values by name.
    #[serde(deserialize_with = "values_with_nulls")]
    pub values: Values,
    /// d(value)/ds along the unit path tangent (continuation), for turning points of outputs.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty", deserialize_with = "values_with_nulls")]
    pub rates: Values,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// Final residual norm, N.
    #[serde(deserialize_with = "f64_or_null")]
    pub residual_norm: f64,
    /// Scale of the relative test: max(effective load, internal force norm), N.
    #[serde(deserialize_with = "f64_or_null")]
    pub residual_scale: f64,
    /// The residual norm the step had to meet: tolerance × scale, N.
    #[serde(default, deserialize_with = "f64_or_null")]
    pub residual_limit: f64,
    /// Halvings of the nominal increment (or path step) that led here.
    pub step_cuts: usize,
    /// Accepted at round-off — the last Newton update at machine precision relative to the
    /// state (≤ 1e-13), so that iterating cannot change it — not by the residual test.
    pub round_off: bool,
    /// The last Newton update relative to the state (null before any update).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub newton_update: Option<f64>,
    /// `start`, `step` (load stepping), `regular`, `fold`, `bifurcation`, `target` or `bound`.
    pub kind: String,
    /// Path length from the start (continuation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arclength: Option<f64>,
    /// dp/ds of the unit path tangent (continuation; changes sign at a fold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dp_ds: Option<f64>,
    /// Negative eigenvalues of the constrained tangent (LDLᵀ inertia, Sylvester).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub negative_eigenvalues: Option<usize>,
    /// Tangent positive definite: the state is stable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable: Option<bool>,
    /// Total potential energy Π (strain energy − work of the loads), J.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<f64>,
    /// Membrane (stretching) strain energy, J.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stretching_energy: Option<f64>,
    /// Bending strain energy, J.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bending_energy: Option<f64>,
    /// Eigenvalues of K_T φ = ω M φ, N/m³, ascending: the negative ones nearest zero (as many as
    /// the inertia counts, up to the number asked) and then the smallest positive ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lowest_eigenvalues: Option<Vec<f64>>,
    /// Why the eigenvalues are missing at this step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eigen_error: Option<String>,
    /// A model of revolution's unstable count per stability family (`n=0`, `twist`, `n=1`, …),
    /// each in its own operator (a family n ≥ 1 stands for its cosine and sine modes: twice its
    /// count in `negative_eigenvalues`).
    #[serde(default, skip_serializing_if = "Option::is_none", serialize_with = "in_family_order")]
    pub families: Option<BTreeMap<String, usize>>,
    /// Its eigenvalue nearest zero per family, N/m³ (of K φ = ω M φ with the family's Gram
    /// matrix ∫ δx·δx dA, so that the families compare).
    #[serde(default, skip_serializing_if = "Option::is_none", serialize_with = "in_family_order")]
    pub family_eigenvalues: Option<BTreeMap<String, f64>>,
    /// The family whose eigenvalue nearest zero is lowest: the critical n of the state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critical_family: Option<String>,
}

/// A detected and located event of the path.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct EventRecord {
    /// `fold`, `bifurcation`, `turning_point` (of an output) or `maxwell`.
    pub kind: String,
    /// Parameter value.
    pub parameter: f64,
    /// Outputs at the event.
    #[serde(deserialize_with = "values_with_nulls")]
    pub values: Values,
    /// Global step of the event's state in `steps.jsonl` and `states.bin` (for turning points and
    /// Maxwell points, which lie between recorded states: the step before, resp. the nearest).
    pub step: usize,
    /// Branch id.
    pub branch: usize,
    /// Steps recorded when the event was found (its position in the streams; a restart keeps
    /// the events found up to its restart step).
    pub record: usize,
    /// The output whose turning point this is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<String>,
    /// Eigenvalues crossing zero there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multiplicity: Option<usize>,
    /// Eigenvalue of K φ = ω M φ nearest zero at the located point, N/m³.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eigenvalue: Option<f64>,
    /// |φ·∂R/∂p| / (‖φ‖‖∂R/∂p‖): O(1) at a fold, ~0 at a bifurcation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alignment: Option<f64>,
    /// Negative eigenvalues before and after the event.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub negative_eigenvalues: Option<[usize; 2]>,
    /// How the point was located.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub located_by: Option<crate::path::continuation::Location>,
    /// Error estimate of `parameter` (absolute, in the parameter's unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameter_error: Option<f64>,
    /// Numeric factorizations spent locating and classifying the point (its cost).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factorizations: Option<usize>,
    /// Residual evaluations (R alone) spent on it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_evaluations: Option<usize>,
    /// Mode file, relative to the output directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// At a multiple crossing, the rest of the critical eigenspace: each further mode's file
    /// and its eigenvalue of K φ = ω M φ (N/m per unit M-norm, as `eigenvalue`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub further_modes: Vec<FurtherMode>,
    /// The stability family of a model of revolution the critical mode belongs to (`n=0`,
    /// `twist`, `n=3`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<String>,
    /// Its circumferential wave number n.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wave_number: Option<usize>,
    /// What limited the location or classification (e.g. a tangent singular to machine
    /// precision at the point).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// A further mode of a multiple critical point.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FurtherMode {
    /// Mode file, relative to the output directory.
    pub file: String,
    /// Its eigenvalue (as the event's `eigenvalue`).
    pub eigenvalue: f64,
}

/// A branch of the run: the main path (id 0) or one switched from a bifurcation.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BranchRecord {
    /// Branch id (0 = the main path).
    pub id: usize,
    /// Index in `events` of the bifurcation it leaves.
    pub parent_event: Option<usize>,
    /// Direction (±1) along the parent's critical mode.
    pub direction: f64,
    /// Which of the parent's critical modes it leaves along: 0 for the first (the only one at a
    /// simple bifurcation), k for the event's further mode k at a multiple one.
    #[serde(default)]
    pub mode: usize,
    /// Levels of switching that led here (0 = the main path).
    pub depth: usize,
    /// Global step of the parent event's state (where the branch starts).
    pub start_step: Option<usize>,
    /// `planned`, `completed` or `stopped: REASON`.
    pub status: String,
    /// Steps recorded when this line was written.
    pub record: usize,
}

/// Wall-clock costs, s, problem size and counts of work.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Whole run (this process; a restart counts only its own part).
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
    /// Residual assemblies (a pass over the Gauss points for R alone).
    pub residual_evaluations: usize,
    /// Tangent assemblies (a pass for R and K together).
    pub tangent_assemblies: usize,
    /// Numeric factorizations.
    pub factorizations: usize,
    /// Factorizations asked for at a state already factorized and served from it.
    pub factorizations_reused: usize,
    /// ∂R/∂p evaluations: `exact` (the load vector, or the kernel's rate in the same pass as a
    /// residual) and by central difference (two residuals each).
    pub rates_exact: usize,
    /// ∂R/∂p evaluations by difference of residuals.
    pub rates_differenced: usize,
    /// Solves with a factorization (each right-hand side counts once).
    pub solves: usize,
    /// Symbolic analysis (ordering and elimination tree), s.
    pub symbolic_s: f64,
    /// Eigen solves (ARPACK or inverse iteration) and their operator applications.
    pub eigen_solves: usize,
    /// Operator applications ((K − σM)⁻¹M x or K x) inside the eigen solves.
    pub eigen_operator_applications: usize,
    /// Time in eigen solves (including their triangular solves), s.
    pub eigen_s: f64,
    /// Time writing the step records and the critical modes (JSON and VTK), s.
    pub output_s: f64,
}

/// Reads a JSON-lines file: the records of its complete lines, and a warning when its last line
/// is torn (a crash while writing it), which is dropped. A bad line before the last is an error.
pub fn read_lines<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<(Vec<T>, Option<String>), String> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), None)),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let mut out = Vec::with_capacity(lines.len());
    for (i, line) in lines.iter().enumerate() {
        let last = i + 1 == lines.len();
        match serde_json::from_str(line.trim_end()) {
            Ok(v) if line.ends_with('\n') => out.push(v),
            Ok(_) | Err(_) if last => {
                let warning =
                    format!("{}:{}: incomplete last line (a crash while writing it): ignored", path.display(), i + 1);
                return Ok((out, Some(warning)));
            }
            Err(e) => return Err(format!("{}:{}: {e}", path.display(), i + 1)),
            Ok(_) => unreachable!("only the last line can lack its newline"),
        }
    }
    Ok((out, None))
}

/// Appends JSON lines to a file, flushing each.
struct Lines {
    file: BufWriter<File>,
}

impl Lines {
    fn open(path: &Path, fresh: bool) -> std::io::Result<Self> {
        let file = if fresh { File::create(path)? } else { OpenOptions::new().append(true).create(true).open(path)? };
        Ok(Lines { file: BufWriter::new(file) })
    }

    fn push<T: Serialize>(&mut self, v: &T) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.file, v)?;
        self.file.write_all(b"\n")?;
        self.file.flush()
    }
}

/// Writes a run's streams into its directory (see the module docs).
pub struct ResultWriter {
    dir: PathBuf,
    steps: Lines,
    events: Lines,
    branches: Lines,
    states: StateWriter,
}

impl ResultWriter {
    /// Fresh streams in `dir` (which exists and holds no earlier run).
    pub fn create(dir: &Path, header: &StateHeader) -> std::io::Result<Self> {
        Ok(ResultWriter {
            dir: dir.to_path_buf(),
            steps: Lines::open(&dir.join("steps.jsonl"), true)?,
            events: Lines::open(&dir.join("events.jsonl"), true)?,
            branches: Lines::open(&dir.join("branches.jsonl"), true)?,
            states: StateWriter::create(&dir.join("states.bin"), header)?,
        })
    }

    /// Appends to the streams of `dir`, already cut to the records a restart keeps.
    pub fn append(dir: &Path) -> std::io::Result<Self> {
        Ok(ResultWriter {
            dir: dir.to_path_buf(),
            steps: Lines::open(&dir.join("steps.jsonl"), false)?,
            events: Lines::open(&dir.join("events.jsonl"), false)?,
            branches: Lines::open(&dir.join("branches.jsonl"), false)?,
            states: StateWriter::append(&dir.join("states.bin"))?,
        })
    }

    /// Appends a step and its state (state first: a step line always has its state).
    pub fn step(&mut self, rec: &StepRecord, state: &StateRecord) -> std::io::Result<()> {
        self.states.push(state)?;
        self.steps.push(rec)
    }

    /// Appends an event.
    pub fn event(&mut self, e: &EventRecord) -> std::io::Result<()> {
        self.events.push(e)
    }

    /// Appends a branch line.
    pub fn branch(&mut self, b: &BranchRecord) -> std::io::Result<()> {
        self.branches.push(b)
    }

    /// The output directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// Everything `result.json` holds besides the study.
pub struct Summary<'a> {
    /// "completed" or "stopped: REASON".
    pub status: &'a str,
    /// All steps, in order.
    pub steps: &'a [StepRecord],
    /// All events, in order.
    pub events: &'a [EventRecord],
    /// The last line of every branch id.
    pub branches: &'a [BranchRecord],
    /// Warnings of the run (also printed).
    pub warnings: &'a [String],
    /// Costs of this process.
    pub timing: &'a Timing,
    /// Further top-level sections (linear buckling, critical curve).
    pub extra: &'a BTreeMap<String, serde_json::Value>,
}

/// Writes `dir/result.json` (via a temporary file and rename, so it is never half-written).
pub fn write_result(dir: &Path, study: &serde_json::Value, s: &Summary) -> std::io::Result<PathBuf> {
    let mut ids: Vec<usize> = s.steps.iter().map(|r| r.branch).chain(s.branches.iter().map(|b| b.id)).collect();
    ids.push(0);
    ids.sort_unstable();
    ids.dedup();
    let branches: Vec<serde_json::Value> = ids
        .iter()
        .map(|&id| {
            let steps: Vec<serde_json::Value> = s
                .steps
                .iter()
                .filter(|r| r.branch == id)
                .map(|r| {
                    let mut v = serde_json::to_value(r).expect("a step serializes");
                    v.as_object_mut().expect("object").remove("branch");
                    v
                })
                .collect();
            let b = s.branches.iter().rev().find(|b| b.id == id);
            let status = b.map_or(s.status.to_string(), |b| b.status.clone());
            serde_json::json!({
                "id": id,
                "parent_event": b.and_then(|b| b.parent_event),
                "direction": b.map_or(1.0, |b| b.direction),
                "mode": b.map_or(0, |b| b.mode),
                "depth": b.map_or(0, |b| b.depth),
                "status": status,
                "steps": steps,
            })
        })
        .collect();
    let mut doc = serde_json::json!({
        "stimshell_version": env!("CARGO_PKG_VERSION"),
        "format": 2,
        "study": study,
        "status": s.status,
        "branches": branches,
        "events": s.events,
        "warnings": s.warnings,
        "timing": s.timing,
    });
    for (k, v) in s.extra {
        doc[k] = v.clone();
    }
    let path = dir.join("result.json");
    let tmp = dir.join("result.json.tmp");
    fs::write(&tmp, serde_json::to_string_pretty(&doc)?)?;
    fs::rename(&tmp, &path)?;
    Ok(path)
}

/// A per-family map written in the families' order — `n=0`, `twist`, `n=1`, `n=2`, … `n=24`,
/// then other labels (a reduced patch's classes) alphabetically — not the map's string order,
/// which puts `n=10` before `n=2`.
fn in_family_order<S: serde::Serializer, T: Serialize>(
    map: &Option<BTreeMap<String, T>>,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let Some(map) = map else { return s.serialize_none() };
    let rank = |label: &str| match label {
        "twist" => Some(1),
        _ => label.strip_prefix("n=").and_then(|n| n.parse::<usize>().ok()).map(|n| 2 * n),
    };
    let mut entries: Vec<(&String, &T)> = map.iter().collect();
    entries.sort_by(|a, b| match (rank(a.0), rank(b.0)) {
        (Some(x), Some(y)) => x.cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.0.cmp(b.0),
    });
    let mut out = s.serialize_map(Some(entries.len()))?;
    for (k, v) in entries {
        out.serialize_entry(k, v)?;
    }
    out.end()
}
