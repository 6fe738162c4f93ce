//! `states.bin`: the full state of every recorded step, for restarts and post-processing.
//!
//! The file format is its own versioned record type ([`StateRecord`]), independent of the path
//! drivers' structs. Format 2, little-endian:
//!
//! - magic `STMSTAT2`, a u64 byte length and a JSON header ([`StateHeader`]: format, unknowns,
//!   study hash);
//! - one record per recorded step (record i = step i of `steps.jsonl`): a u64 payload length,
//!   the payload, and the CRC-32 of the payload (u32). A record torn by a crash fails its length
//!   or checksum and is ignored with a warning, so the complete records before it stay usable.
//!
//! Payload: seven u64 words (step, branch, driver, resumable, steps, target, cuts), five f64
//! (p, dp/ds, ds, s, w), then five f64 vectors, each a u64 length and its values: u, du/ds,
//! mode, eigen_start, history. Vectors a record does not use are empty. A record of a multiple
//! critical point then holds a u64 count and that many further modes of its eigenspace (each a
//! vector as above); the others end after history.

use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Magic bytes of format 2.
pub const MAGIC: &[u8; 8] = b"STMSTAT2";

/// Which driver wrote a record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Driver {
    /// Pseudo-arclength continuation.
    #[default]
    Continuation,
    /// Equal parameter steps.
    Stepping,
}

/// The state of one recorded step.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct StateRecord {
    /// Global step index (its line in `steps.jsonl`).
    pub step: usize,
    /// Branch id.
    pub branch: usize,
    /// The driver that wrote it.
    pub driver: Driver,
    /// A state the driver continues from (a regular step, the start, a stepping state); located
    /// events, targets and bounds lie inside a step and are not.
    pub resumable: bool,
    /// Parameter value.
    pub p: f64,
    /// Unknowns (m for displacements).
    pub u: Vec<f64>,
    /// Continuation: unit path tangent du/ds, dp/ds, next step length, path length, weight of
    /// the unknowns in the path norm (1/m), regular steps taken.
    pub tu: Vec<f64>,
    pub tp: f64,
    pub ds: f64,
    pub s: f64,
    pub w: f64,
    pub steps: usize,
    /// Stepping: index of the target value being approached, halvings of its increment.
    pub target: usize,
    pub cuts: usize,
    /// Critical mode of a fold or bifurcation (in the unknowns, M-normalized); else empty.
    pub mode: Vec<f64>,
    /// The rest of a multiple critical point's eigenspace (M-orthonormal modes); else empty.
    pub further_modes: Vec<Vec<f64>>,
    /// Start vector of the next eigen-solve (the run's warm start after this step).
    pub eigen_start: Vec<f64>,
    /// Path-dependent quantities of the model (the unwrapped rotations of edge moments, rad).
    pub history: Vec<f64>,
}

/// The JSON header of a states file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateHeader {
    /// File format (2).
    pub format: u32,
    /// Unknowns of the model (length of `u`).
    pub equations: usize,
    /// Hash of the study the states belong to (see `rundir::study_hash`).
    pub study_hash: String,
}

fn invalid(path: &Path, m: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, format!("{}: {m}", path.display()))
}

fn encode(r: &StateRecord) -> Vec<u8> {
    let mut b = Vec::with_capacity(8 * (14 + 5 + r.u.len() * 2 + r.mode.len() + r.eigen_start.len()));
    let driver = match r.driver {
        Driver::Continuation => 0u64,
        Driver::Stepping => 1,
    };
    for w in
        [r.step as u64, r.branch as u64, driver, r.resumable as u64, r.steps as u64, r.target as u64, r.cuts as u64]
    {
        b.extend_from_slice(&w.to_le_bytes());
    }
    for x in [r.p, r.tp, r.ds, r.s, r.w] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    fn vector(b: &mut Vec<u8>, v: &[f64]) {
        b.extend_from_slice(&(v.len() as u64).to_le_bytes());
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for v in [&r.u, &r.tu, &r.mode, &r.eigen_start, &r.history] {
        vector(&mut b, v);
    }
    if !r.further_modes.is_empty() {
        b.extend_from_slice(&(r.further_modes.len() as u64).to_le_bytes());
        for v in &r.further_modes {
            vector(&mut b, v);
        }
    }
    b
}

/// Reads words from a payload.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn word(&mut self) -> Option<[u8; 8]> {
        let w = self.bytes.get(self.at..self.at + 8)?;
        self.at += 8;
        w.try_into().ok()
    }
    fn u64(&mut self) -> Option<u64> {
        self.word().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.word().map(f64::from_le_bytes)
    }
    fn vec(&mut self) -> Option<Vec<f64>> {
        let n = self.u64()? as usize;
        if n > (self.bytes.len() - self.at) / 8 {
            return None;
        }
        (0..n).map(|_| self.f64()).collect()
    }
}

fn decode(bytes: &[u8]) -> Option<StateRecord> {
    let mut c = Cursor { bytes, at: 0 };
    let w: Vec<u64> = (0..7).map(|_| c.u64()).collect::<Option<_>>()?;
    let f: Vec<f64> = (0..5).map(|_| c.f64()).collect::<Option<_>>()?;
    let driver = match w[2] {
        0 => Driver::Continuation,
        1 => Driver::Stepping,
        _ => return None,
    };
    let mut r = StateRecord {
        step: w[0] as usize,
        branch: w[1] as usize,
        driver,
        resumable: w[3] == 1,
        steps: w[4] as usize,
        target: w[5] as usize,
        cuts: w[6] as usize,
        p: f[0],
        tp: f[1],
        ds: f[2],
        s: f[3],
        w: f[4],
        u: c.vec()?,
        tu: c.vec()?,
        mode: c.vec()?,
        eigen_start: c.vec()?,
        history: c.vec()?,
        further_modes: Vec::new(),
    };
    if c.at < bytes.len() {
        let count = c.u64()? as usize;
        r.further_modes = (0..count.min(bytes.len() / 8)).map(|_| c.vec()).collect::<Option<_>>()?;
    }
    (c.at == bytes.len()).then_some(r)
}

/// Appends records to a states file, flushing each before returning.
pub struct StateWriter {
    file: BufWriter<File>,
    path: PathBuf,
}

impl StateWriter {
    /// Creates (or replaces) the file with its header.
    pub fn create(path: &Path, header: &StateHeader) -> std::io::Result<Self> {
        let mut file = BufWriter::new(File::create(path)?);
        let json = serde_json::to_vec(header)?;
        file.write_all(MAGIC)?;
        file.write_all(&(json.len() as u64).to_le_bytes())?;
        file.write_all(&json)?;
        file.flush()?;
        Ok(StateWriter { file, path: path.to_path_buf() })
    }

    /// Opens an existing file (already cut to its kept records) for appending.
    pub fn append(path: &Path) -> std::io::Result<Self> {
        let file = BufWriter::new(OpenOptions::new().append(true).open(path)?);
        Ok(StateWriter { file, path: path.to_path_buf() })
    }

    /// Appends one record.
    pub fn push(&mut self, r: &StateRecord) -> std::io::Result<()> {
        let payload = encode(r);
        self.file.write_all(&(payload.len() as u64).to_le_bytes())?;
        self.file.write_all(&payload)?;
        self.file.write_all(&crc32fast::hash(&payload).to_le_bytes())?;
        self.file.flush().map_err(|e| invalid(&self.path, e))
    }
}

/// A states file opened for reading: its header and the byte range of every complete record,
/// read on demand (a long run's states need not fit in memory).
pub struct StateFile {
    path: PathBuf,
    /// The header.
    pub header: StateHeader,
    /// (offset, payload length) of each complete record.
    records: Vec<(u64, u64)>,
    /// Byte length of the header and the complete records.
    complete_len: u64,
}

impl StateFile {
    /// Opens `path` and indexes its complete records; the second value describes an incomplete or
    /// damaged tail (ignored), e.g. a record torn by a crash.
    pub fn open(path: &Path) -> std::io::Result<(Self, Option<String>)> {
        let mut f = File::open(path)?;
        let total = f.metadata()?.len();
        let mut head = [0u8; 16];
        f.read_exact(&mut head).map_err(|_| invalid(path, "not a stimshell states file (too short)"))?;
        if &head[..8] != MAGIC {
            let old = &head[..8] == b"STMSTAT1";
            let why = if old {
                "written by an older stimshell (format 1); rerun the study"
            } else {
                "not a stimshell states file"
            };
            return Err(invalid(path, why));
        }
        let hlen = u64::from_le_bytes(head[8..16].try_into().expect("8 bytes"));
        if hlen > total.saturating_sub(16) || hlen > 1 << 20 {
            return Err(invalid(path, "damaged header"));
        }
        let mut json = vec![0u8; hlen as usize];
        f.read_exact(&mut json)?;
        let header: StateHeader = serde_json::from_slice(&json).map_err(|e| invalid(path, format!("header: {e}")))?;
        let mut at = 16 + hlen;
        let mut records = Vec::new();
        let mut tail = None;
        while at < total {
            match check_record(&mut f, at, total) {
                Ok(len) => {
                    records.push((at + 8, len));
                    at += 8 + len + 4;
                }
                Err(why) => {
                    tail = Some(format!(
                        "{}: record {} is incomplete or damaged ({why}); using the {} complete records before it",
                        path.display(),
                        records.len(),
                        records.len()
                    ));
                    break;
                }
            }
        }
        Ok((StateFile { path: path.to_path_buf(), header, records, complete_len: at }, tail))
    }

    /// Number of complete records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True without records.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Record `i`.
    pub fn read(&self, i: usize) -> std::io::Result<StateRecord> {
        let &(offset, len) = self
            .records
            .get(i)
            .ok_or_else(|| invalid(&self.path, format!("no record {i} ({} records)", self.len())))?;
        let mut f = File::open(&self.path)?;
        f.seek(SeekFrom::Start(offset))?;
        let mut payload = vec![0u8; len as usize];
        f.read_exact(&mut payload)?;
        decode(&payload).ok_or_else(|| invalid(&self.path, format!("record {i} does not decode")))
    }

    /// Byte length of the file up to and including record `i` (all records if `i` is past the end).
    pub fn end_of(&self, i: usize) -> u64 {
        match self.records.get(i) {
            Some(&(offset, len)) => offset + len + 4,
            None => self.complete_len,
        }
    }
}

/// Validates the record at `at`: its length fits and its checksum matches; returns the length.
fn check_record(f: &mut File, at: u64, total: u64) -> Result<u64, String> {
    f.seek(SeekFrom::Start(at)).map_err(|e| e.to_string())?;
    let mut w = [0u8; 8];
    f.read_exact(&mut w).map_err(|_| "truncated length".to_string())?;
    let len = u64::from_le_bytes(w);
    if at + 8 + len + 4 > total {
        return Err("truncated".into());
    }
    let mut payload = vec![0u8; len as usize];
    f.read_exact(&mut payload).map_err(|e| e.to_string())?;
    let mut c = [0u8; 4];
    f.read_exact(&mut c).map_err(|e| e.to_string())?;
    if crc32fast::hash(&payload) != u32::from_le_bytes(c) {
        return Err("checksum mismatch".into());
    }
    Ok(len)
}
