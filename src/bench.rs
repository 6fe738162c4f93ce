//! Speed against error on reference problems (`stimshell bench`).
//!
//! Every case runs in a child process of the same binary (`stimshell bench --one CASE`), so
//! that its peak memory (`VmHWM`) is its own, and reports one JSON line. The parent collects
//! the rows, derives the observed convergence rates, writes `OUT/bench.json` and a Markdown
//! report `OUT/bench.md` (the tables of docs/benchmarks.md), and draws the figures under
//! `OUT/plots/`.
//!
//! Cases (`PROBLEM/pDEGREE/NUxNV`):
//! - `scordelis_lo`: the linear Scordelis–Lo roof, w at the free-edge midpoint (0.3006) and the
//!   strain energy (compliance);
//! - `panel_snap_through`: the hinged roof (t = 12.7) over its whole path through both limit
//!   points, the two limit loads;
//! - `clamped_disc`: the first bifurcation of the compressed clamped disc, N_c R²/D = j₁,₁²;
//! - `dielectric_film`: the critical voltage of the clamped dielectric film (THEORY §6);
//! - `annulus`: the critical thickness of the free annulus with a spherical natural metric;
//! - `*_revolution`: the same study on the model of revolution (`model::axisymmetric`), its
//!   meridian with the study's `elements[0]` and side classes n ≤ `elements[1]`/2: the two
//!   models of one kernel side by side at equal error;
//! - `newton`: one Newton iteration of the Scordelis–Lo roof phase by phase, with the
//!   factorization's options (ordering, threads).

pub mod cases;
pub mod measure;
pub mod newton;
pub mod report;

use serde::{Deserialize, Serialize};
use std::path::Path;

pub use cases::Row;
pub use newton::NewtonRow;

/// How much to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plan {
    /// A smoke run of every kind of case (< 1 min).
    Quick,
    /// Every refinement study and the scaling series to ~5·10⁴ unknowns.
    Full,
    /// `Full` and the scaling series at ~2·10⁵ unknowns.
    Large,
    /// Cases named on the command line (`--cases`).
    Cases,
}

/// The cases of a plan, in order.
pub fn plan(plan: Plan) -> Vec<String> {
    let mut c = Vec::new();
    let mut add = |problem: &str, p: usize, meshes: &[[usize; 2]]| {
        for m in meshes {
            c.push(format!("{problem}/p{p}/{}x{}", m[0], m[1]));
        }
    };
    let square = |ns: &[usize]| ns.iter().map(|&n| [n, n]).collect::<Vec<_>>();
    match plan {
        Plan::Quick => {
            add("scordelis_lo", 3, &square(&[8, 16]));
            add("panel_snap_through", 3, &square(&[8]));
            add("clamped_disc", 3, &[[4, 8], [8, 16]]);
            add("dielectric_film", 3, &[[4, 8]]);
            add("dielectric_film_revolution", 3, &[[4, 8]]);
            add("annulus_revolution", 3, &[[8, 16]]);
            add("newton", 2, &square(&[16, 32]));
            add("newton", 3, &square(&[16, 32]));
        }
        Plan::Cases => {}
        Plan::Full | Plan::Large => {
            for p in [2, 3, 4] {
                add("scordelis_lo", p, &square(&[8, 16, 32, 64]));
            }
            add("scordelis_lo", 3, &square(&[128]));
            for p in [2, 3, 4] {
                add("panel_snap_through", p, &square(&[4, 8, 16]));
            }
            add("clamped_disc", 3, &[[4, 8], [8, 16], [12, 24], [16, 32]]);
            add("dielectric_film", 3, &[[4, 8], [8, 16], [12, 24], [16, 32]]);
            add("dielectric_film_revolution", 3, &[[4, 8], [8, 16], [12, 24], [16, 32]]);
            add("annulus", 3, &[[8, 16], [16, 32]]);
            add("annulus_revolution", 3, &[[8, 16], [16, 32], [32, 32], [64, 32]]);
            let sizes: &[usize] = if plan == Plan::Large { &[16, 32, 64, 128, 256] } else { &[16, 32, 64, 128] };
            for p in [2, 3] {
                add("newton", p, &square(sizes));
            }
        }
    }
    c
}

/// A parsed case name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Case {
    /// Problem (`newton` for the Newton-iteration series).
    pub problem: String,
    /// Degree.
    pub degree: usize,
    /// Elements per direction.
    pub elements: [usize; 2],
}

impl Case {
    /// Parses `PROBLEM/pDEGREE/NUxNV`.
    pub fn parse(name: &str) -> Result<Case, String> {
        let bad = || format!("bad case `{name}`: expected PROBLEM/pDEGREE/NUxNV, e.g. scordelis_lo/p3/16x16");
        let parts: Vec<&str> = name.split('/').collect();
        let [problem, p, m] = parts[..] else { return Err(bad()) };
        let degree: usize = p.strip_prefix('p').and_then(|d| d.parse().ok()).ok_or_else(bad)?;
        let (a, b) = m.split_once('x').ok_or_else(bad)?;
        let elements = [a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?];
        let known: Vec<&str> = cases::problems().iter().map(|p| p.name).chain(["newton"]).collect();
        if !known.contains(&problem) {
            return Err(format!("unknown problem `{problem}` in `{name}`; known: {}", known.join(", ")));
        }
        Ok(Case { problem: problem.into(), degree, elements })
    }

    /// Directory of its run under the benchmark's output directory.
    fn run_dir(&self, out: &Path) -> std::path::PathBuf {
        out.join("runs").join(format!("{}_p{}_{}x{}", self.problem, self.degree, self.elements[0], self.elements[1]))
    }
}

/// What one case measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measured {
    /// A study run.
    Study(Row),
    /// One Newton iteration.
    Newton(NewtonRow),
}

/// Runs one case in this process (the child's side of `stimshell bench --one`).
pub fn run_one(name: &str, out: &Path) -> Result<Measured, String> {
    let case = Case::parse(name)?;
    if case.problem == "newton" {
        if case.elements[0] != case.elements[1] {
            return Err(format!("{name}: the Newton series uses square meshes"));
        }
        return newton::run(name, case.degree, case.elements[0]).map(Measured::Newton);
    }
    let problems = cases::problems();
    let problem = problems.iter().find(|p| p.name == case.problem).expect("parsed names are known");
    cases::run(name, problem, case.degree, case.elements, &case.run_dir(out)).map(Measured::Study)
}

/// The marker of the child's result line on its standard output.
pub const ROW_MARKER: &str = "BENCH_ROW ";

/// A case that failed, with the child's error.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Failure {
    /// Case name.
    pub case: String,
    /// What went wrong.
    pub error: String,
}

/// Everything `stimshell bench` measured: `OUT/bench.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// The command line that produced it.
    pub command: String,
    /// The plan.
    pub plan: Plan,
    /// The machine.
    pub machine: measure::Machine,
    /// Wall time of the whole benchmark, s.
    pub wall_s: f64,
    /// Study runs.
    pub rows: Vec<Row>,
    /// Observed convergence rates between successive meshes.
    pub rates: Vec<report::Rate>,
    /// The Newton-iteration series.
    pub newton: Vec<NewtonRow>,
    /// Cases that failed.
    pub failures: Vec<Failure>,
}

/// Runs `cases`, each in a child process `exe bench --one CASE --out OUT`, passing each result
/// to `progress` as it arrives.
pub fn run_children(
    exe: &Path,
    out: &Path,
    cases: &[String],
    progress: &mut dyn FnMut(&str, &Result<Measured, String>),
) -> (Vec<Row>, Vec<NewtonRow>, Vec<Failure>) {
    let (mut rows, mut newton, mut failures) = (Vec::new(), Vec::new(), Vec::new());
    for case in cases {
        let result = std::process::Command::new(exe)
            .args(["bench", "--one", case, "--out"])
            .arg(out)
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))
            .and_then(|o| {
                let stdout = String::from_utf8_lossy(&o.stdout);
                match stdout.lines().find_map(|l| l.strip_prefix(ROW_MARKER)) {
                    Some(line) if o.status.success() => {
                        serde_json::from_str::<Measured>(line).map_err(|e| format!("bad result line: {e}"))
                    }
                    _ => Err(format!(
                        "exit {}: {}",
                        o.status.code().map_or("by signal".into(), |c| c.to_string()),
                        String::from_utf8_lossy(&o.stderr).trim()
                    )),
                }
            });
        progress(case, &result);
        match result {
            Ok(Measured::Study(r)) => rows.push(r),
            Ok(Measured::Newton(r)) => newton.push(r),
            Err(error) => failures.push(Failure { case: case.clone(), error }),
        }
    }
    (rows, newton, failures)
}
