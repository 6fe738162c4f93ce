//! A run directory: the files a run writes (see [`crate::results`] and [`crate::results::states`]),
//! its exclusive use by one run (a lock), the identity of its study (a hash, also in the state
//! file's header), the prefix a restart keeps, and reading it back for post-processing. Works on
//! a finished run and on a crashed one (the complete records are used, a torn last record or line
//! is ignored with a warning; the study comes from `run.json`, written when the run starts).
//!
//! Step `i` of `steps.jsonl` (global over all branches, its `step` field) is record `i` of
//! `states.bin`: the writer appends both together, the state first.

use crate::model::problem::ShellProblem;
use crate::results::states::{StateFile, StateRecord};
use crate::results::{read_lines, BranchRecord, EventRecord, StepRecord};
use crate::study::{self, LoadedStudy};
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Files and folders a run writes into its directory (a new run moves an earlier run's into
/// `previous/`; post-processing adds `vtk/`, `shape/`, `plots/`, which are moved with them).
pub const RUN_FILES: [&str; 12] = [
    "run.json",
    "result.json",
    "steps.jsonl",
    "events.jsonl",
    "branches.jsonl",
    "states.bin",
    "critical_curve.json",
    "branches.csv",
    "modes",
    "vtk",
    "shape",
    "plots",
];

/// Why post-processing failed: bad input (exit code 2) or a failure writing or computing (1).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PostError {
    /// The directory, a file in it, or an option is unusable.
    #[error("{0}")]
    Input(String),
    /// Writing the output or evaluating a state failed.
    #[error("{0}")]
    Output(String),
}

impl PostError {
    /// Process exit code: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            PostError::Input(_) => 2,
            PostError::Output(_) => 1,
        }
    }
}

/// Exclusive use of a run directory: an advisory lock on `DIR/.lock`, released when the run
/// ends (also when it is killed), so a second run into the same directory is refused instead of
/// interleaving its files with the first one's.
pub struct DirLock {
    _file: File,
}

impl DirLock {
    /// Creates `dir` if needed and locks it; an error names the process holding it.
    pub fn acquire(dir: &Path) -> Result<Self, String> {
        fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let path = dir.join(".lock");
        let mut file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let holder = fs::read_to_string(&path).unwrap_or_default();
                return Err(format!(
                    "{} is in use by another stimshell run (pid {}); wait for it to finish or choose another --out",
                    dir.display(),
                    holder.trim()
                ));
            }
            Err(fs::TryLockError::Error(e)) => return Err(format!("cannot lock {}: {e}", path.display())),
        }
        file.set_len(0).and_then(|_| write!(file, "{}", std::process::id())).map_err(|e| e.to_string())?;
        Ok(DirLock { _file: file })
    }
}

/// Moves the files of an earlier run in `dir` into `dir/previous/` (replacing an older copy
/// there), so that a new run never mixes with or shows an old one, and nothing computed is
/// deleted by a re-run. Returns a note when something was moved.
pub fn move_previous_run(dir: &Path) -> Result<Option<String>, String> {
    let present: Vec<&str> = RUN_FILES.iter().copied().filter(|f| dir.join(f).exists()).collect();
    if present.is_empty() {
        return Ok(None);
    }
    let previous = dir.join("previous");
    if previous.exists() {
        fs::remove_dir_all(&previous).map_err(|e| format!("cannot clear {}: {e}", previous.display()))?;
    }
    fs::create_dir_all(&previous).map_err(|e| format!("cannot create {}: {e}", previous.display()))?;
    for f in &present {
        fs::rename(dir.join(f), previous.join(f))
            .map_err(|e| format!("cannot move {f} to {}: {e}", previous.display()))?;
    }
    Ok(Some(format!("the earlier run in {} was moved to {}", dir.display(), previous.display())))
}

/// Hash of what determines a run's results: the study as parsed (numbers normalized), without
/// its `description` and `plot` sections. CRC-32 (hex) of the canonical JSON text.
pub fn study_hash(study: &study::Study) -> String {
    let mut v = serde_json::to_value(study).expect("a study serializes");
    if let Some(o) = v.as_object_mut() {
        o.remove("description");
        o.remove("plot");
    }
    format!("{:08x}", crc32fast::hash(v.to_string().as_bytes()))
}

/// `run.json`: written when a run starts (atomically), so a crashed run still names its study.
pub fn write_run_json(dir: &Path, loaded: &LoadedStudy, equations: usize) -> Result<(), String> {
    let doc = serde_json::json!({
        "stimshell_version": env!("CARGO_PKG_VERSION"),
        "format": 2,
        "study_hash": study_hash(&loaded.study),
        "equations": equations,
        "study": loaded.json,
    });
    let (path, tmp) = (dir.join("run.json"), dir.join("run.json.tmp"));
    let text = serde_json::to_string_pretty(&doc).expect("serializes");
    fs::write(&tmp, text).and_then(|_| fs::rename(&tmp, &path)).map_err(|e| format!("writing {}: {e}", path.display()))
}

/// What a restart keeps of an earlier run: records 0..=`last.step`, cut back to the last state
/// the driver continues from at or before the requested step.
pub struct Prefix {
    /// The kept steps.
    pub steps: Vec<StepRecord>,
    /// The events found up to the restart step.
    pub events: Vec<EventRecord>,
    /// The branch lines written up to the restart step.
    pub branches: Vec<BranchRecord>,
    /// The state the run continues from.
    pub last: StateRecord,
    /// Notes for the user (a torn record, a step moved back).
    pub warnings: Vec<String>,
}

/// Reads the prefix of the run in `dir` up to step `from` (default: its last complete state) for
/// a restart of the study with hash `hash` and `equations` unknowns; refuses a directory of
/// another study or mesh.
pub fn read_prefix(dir: &Path, from: Option<usize>, hash: &str, equations: usize) -> Result<Prefix, String> {
    let bad = |m: String| format!("restart from {}: {m}", dir.display());
    let run: serde_json::Value = fs::read_to_string(dir.join("run.json"))
        .map_err(|e| bad(format!("run.json: {e} (not a stimshell run directory, or one of an older version)")))
        .and_then(|t| serde_json::from_str(&t).map_err(|e| bad(format!("run.json: {e}"))))?;
    let their_hash = run["study_hash"].as_str().unwrap_or("?");
    if their_hash != hash {
        return Err(bad(format!(
            "it holds a run of another study (study hash {their_hash}, this study's {hash}); a restart continues the same study"
        )));
    }
    let (states, tail) = StateFile::open(&dir.join("states.bin")).map_err(|e| bad(e.to_string()))?;
    if states.header.study_hash != hash || states.header.equations != equations {
        return Err(bad(format!(
            "states.bin belongs to another study or mesh ({} unknowns, study hash {}; this study: {equations}, {hash})",
            states.header.equations, states.header.study_hash
        )));
    }
    let mut warnings: Vec<String> = tail.into_iter().collect();
    let (mut steps, torn) = read_lines::<StepRecord>(&dir.join("steps.jsonl")).map_err(bad)?;
    warnings.extend(torn);
    let count = steps.len().min(states.len());
    if count == 0 {
        return Err(bad("no recorded step with a complete state".into()));
    }
    let wanted = from.unwrap_or(count - 1);
    if wanted >= count {
        return Err(bad(format!("--from-step {wanted} but the complete steps are 0..={}", count - 1)));
    }
    let k = (0..=wanted)
        .rev()
        .find(|&i| states.read(i).is_ok_and(|s| s.resumable))
        .ok_or_else(|| bad(format!("no state at or before step {wanted} to continue from")))?;
    if k != wanted {
        warnings.push(format!(
            "step {wanted} is a located point inside a step; continuing from step {k}, the last path state before it (the steps after it are recomputed)"
        ));
    }
    steps.truncate(k + 1);
    let last = states.read(k).map_err(|e| bad(e.to_string()))?;
    let (events, t) = read_lines::<EventRecord>(&dir.join("events.jsonl")).map_err(bad)?;
    warnings.extend(t);
    let (branches, t) = read_lines::<BranchRecord>(&dir.join("branches.jsonl")).map_err(bad)?;
    warnings.extend(t);
    let events = events.into_iter().filter(|e| e.record <= k && e.kind != "maxwell").collect();
    let branches = branches.into_iter().filter(|b| b.record <= k).collect();
    Ok(Prefix { steps, events, branches, last, warnings })
}

/// Cuts the run in `dir` to the records `prefix` keeps (a restart into the same directory), or
/// copies them from `from` into the fresh directory `dir`. The state and step files are cut at
/// byte offsets (no rewrite); the small files are rewritten atomically.
pub fn keep_prefix(from: &Path, dir: &Path, prefix: &Prefix) -> Result<(), String> {
    let err = |e: std::io::Error| format!("restart: writing {}: {e}", dir.display());
    let k = prefix.last.step;
    let (states, _) = StateFile::open(&from.join("states.bin")).map_err(err)?;
    let steps_text = fs::read_to_string(from.join("steps.jsonl")).map_err(err)?;
    let steps_len: usize = steps_text.split_inclusive('\n').take(k + 1).map(str::len).sum();
    if from == dir {
        OpenOptions::new()
            .write(true)
            .open(dir.join("states.bin"))
            .and_then(|f| f.set_len(states.end_of(k)))
            .map_err(err)?;
        OpenOptions::new()
            .write(true)
            .open(dir.join("steps.jsonl"))
            .and_then(|f| f.set_len(steps_len as u64))
            .map_err(err)?;
        for f in ["result.json", "critical_curve.json"] {
            let _ = fs::remove_file(dir.join(f));
        }
        remove_modes_after(dir, k).map_err(err)?;
    } else {
        let bytes = fs::read(from.join("states.bin")).map_err(err)?;
        fs::write(dir.join("states.bin"), &bytes[..states.end_of(k) as usize]).map_err(err)?;
        fs::write(dir.join("steps.jsonl"), &steps_text[..steps_len]).map_err(err)?;
        copy_modes_up_to(from, dir, k).map_err(err)?;
        fs::copy(from.join("run.json"), dir.join("run.json")).map_err(err)?;
    }
    write_lines(&dir.join("events.jsonl"), &prefix.events).map_err(err)?;
    write_lines(&dir.join("branches.jsonl"), &prefix.branches).map_err(err)
}

fn write_lines<T: serde::Serialize>(path: &Path, items: &[T]) -> std::io::Result<()> {
    let mut text = String::new();
    for i in items {
        text.push_str(&serde_json::to_string(i)?);
        text.push('\n');
    }
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, text)?;
    fs::rename(&tmp, path)
}

fn remove_modes_after(dir: &Path, k: usize) -> std::io::Result<()> {
    let Ok(entries) = fs::read_dir(dir.join("modes")) else { return Ok(()) };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if mode_step(&name).is_some_and(|s| s > k) {
            fs::remove_file(e.path())?;
        }
    }
    Ok(())
}

fn copy_modes_up_to(from: &Path, dir: &Path, k: usize) -> std::io::Result<()> {
    let Ok(entries) = fs::read_dir(from.join("modes")) else { return Ok(()) };
    fs::create_dir_all(dir.join("modes"))?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if mode_step(&name).is_some_and(|s| s <= k) {
            fs::copy(e.path(), dir.join("modes").join(&name))?;
        }
    }
    Ok(())
}

/// `step00031_bifurcation.json` or `.vts` → 31.
fn mode_step(name: &str) -> Option<usize> {
    name.strip_prefix("step")?.split('_').next()?.parse().ok()
}

/// A critical mode written by the run (`modes/stepNNNNN_KIND.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeFile {
    /// Global step index of the event state.
    pub step: usize,
    /// Event kind (`fold`, `bifurcation`).
    pub kind: String,
    /// Parameter value at the event.
    pub parameter: f64,
    /// Path relative to the run directory.
    pub file: String,
    /// Mode displacement of every field control point (full DOFs, `3 I + i`, M-normalized).
    pub displacements: Vec<f64>,
    /// The edges of the symmetry planes the mode is antisymmetric about (a side class of a
    /// symmetry-reduced model; empty: symmetric about every plane).
    pub antisymmetric_about: Vec<String>,
}

/// A run directory's contents, for post-processing.
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
    /// The study of the run.
    pub loaded: LoadedStudy,
    /// Recorded steps with a complete state, in order (index = global step).
    pub steps: Vec<StepRecord>,
    /// Their states (read on demand).
    pub states: StateFile,
    /// Notes on a partially written run (ignored incomplete records).
    pub warnings: Vec<String>,
}

impl RunDir {
    /// Reads `dir`; the study is `study_file` if given, else the run's own (`run.json`, or the
    /// one embedded in `result.json`).
    pub fn open(dir: &Path, study_file: Option<&Path>) -> Result<Self, PostError> {
        let input = PostError::Input;
        if !dir.is_dir() {
            return Err(input(format!("{}: not a directory", dir.display())));
        }
        let loaded = load_study(dir, study_file)?;
        let states_path = dir.join("states.bin");
        if !states_path.exists() {
            return Err(input(format!(
                "{}: missing (is {} a stimshell run directory?)",
                states_path.display(),
                dir.display()
            )));
        }
        let (states, tail) = StateFile::open(&states_path).map_err(|e| input(e.to_string()))?;
        let mut warnings: Vec<String> = tail.into_iter().collect();
        let (mut steps, torn) = read_lines::<StepRecord>(&dir.join("steps.jsonl")).map_err(input)?;
        warnings.extend(torn);
        if steps.len() != states.len() {
            warnings.push(format!(
                "{} steps recorded but {} complete states: using the first {}",
                steps.len(),
                states.len(),
                steps.len().min(states.len())
            ));
        }
        steps.truncate(states.len());
        if let Some((i, s)) = steps.iter().enumerate().find(|(i, s)| s.step != *i) {
            return Err(input(format!("{}: line {} holds step {} (out of order)", dir.display(), i + 1, s.step)));
        }
        if steps.is_empty() {
            return Err(input(format!("{}: no recorded step with a complete state", dir.display())));
        }
        Ok(RunDir { dir: dir.to_path_buf(), loaded, steps, states, warnings })
    }

    /// `0..=N`, the valid step indices, for messages.
    pub fn range_text(&self) -> String {
        format!("0..={}", self.steps.len() - 1)
    }

    /// Branch ids in increasing order.
    pub fn branches(&self) -> Vec<usize> {
        let mut b: Vec<usize> = self.steps.iter().map(|s| s.branch).collect();
        b.sort_unstable();
        b.dedup();
        b
    }

    /// The state of step `i`, checked to be finite and of this study's size.
    pub fn state(&self, i: usize) -> Result<StateRecord, PostError> {
        let s = self.states.read(i).map_err(|e| PostError::Input(e.to_string()))?;
        if let Some(bad) = s.u.iter().find(|x| !x.is_finite()) {
            return Err(PostError::Input(format!(
                "{}: the state of step {i} is not finite ({bad})",
                self.dir.display()
            )));
        }
        Ok(s)
    }

    /// A fresh problem of the run's study (the model the states belong to).
    pub fn problem(&self) -> Result<ShellProblem, PostError> {
        ShellProblem::new(&self.loaded).map_err(|e| PostError::Input(format!("study of {}: {e}", self.dir.display())))
    }

    /// The mode files of `modes/` whose event state was recorded, by step.
    pub fn modes(&self) -> Result<Vec<ModeFile>, PostError> {
        let dir = self.dir.join("modes");
        let Ok(entries) = std::fs::read_dir(&dir) else { return Ok(Vec::new()) };
        let mut out = Vec::new();
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some((step, kind)) = parse_mode_name(&name) else { continue };
            if step >= self.steps.len() {
                continue;
            }
            out.push(read_mode(&e.path(), &name, step, kind)?);
        }
        out.sort_by(|a, b| a.step.cmp(&b.step).then_with(|| a.kind.cmp(&b.kind)));
        Ok(out)
    }
}

/// The study from `study_file`, else from `DIR/run.json`, else from `DIR/result.json`.
fn load_study(dir: &Path, study_file: Option<&Path>) -> Result<LoadedStudy, PostError> {
    if let Some(f) = study_file {
        return study::load(f).map_err(|e| PostError::Input(e.to_string().trim_end().to_string()));
    }
    let found = ["run.json", "result.json"].iter().map(|f| dir.join(f)).find(|p| p.exists());
    let path = found.ok_or_else(|| {
        PostError::Input(format!(
            "{}: neither run.json nor result.json (not a stimshell run directory? pass the study file with --study FILE)",
            dir.display()
        ))
    })?;
    let text = std::fs::read_to_string(&path).map_err(|e| PostError::Input(format!("{}: {e}", path.display())))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PostError::Input(format!("{}: {e}", path.display())))?;
    let embedded = doc.get("study").ok_or_else(|| PostError::Input(format!("{}: no `study` field", path.display())))?;
    study::parse(&embedded.to_string(), &format!("{} (study)", path.display()))
        .map_err(|e| PostError::Input(e.to_string().trim_end().to_string()))
}

/// `step00031_bifurcation.json` → (31, "bifurcation").
fn parse_mode_name(name: &str) -> Option<(usize, String)> {
    let stem = name.strip_prefix("step")?.strip_suffix(".json")?;
    let (num, kind) = stem.split_once('_')?;
    Some((num.parse().ok()?, kind.to_string()))
}

fn read_mode(path: &Path, name: &str, step: usize, kind: String) -> Result<ModeFile, PostError> {
    let bad = |m: String| PostError::Input(format!("{}: {m}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let rows = doc["displacements"].as_array().ok_or_else(|| bad("no `displacements` array".into()))?;
    let mut displacements = Vec::with_capacity(3 * rows.len());
    for r in rows {
        let r =
            r.as_array().filter(|r| r.len() == 3).ok_or_else(|| bad("displacements must be [x, y, z] rows".into()))?;
        for c in r {
            displacements.push(c.as_f64().ok_or_else(|| bad("non-numeric displacement".into()))?);
        }
    }
    let parameter = doc["parameter"].as_f64().unwrap_or(f64::NAN);
    let antisymmetric_about = doc["antisymmetric_about"]
        .as_array()
        .map_or(Vec::new(), |a| a.iter().filter_map(|e| e.as_str().map(String::from)).collect());
    Ok(ModeFile { step, kind, parameter, file: format!("modes/{name}"), displacements, antisymmetric_about })
}
