//! Publication figures and CSV export from result files (`stimshell plot`, `stimshell export`).
//!
//! - [`data`]: the parts of `result.json` / `bench.json` read (leniently: the contract grows);
//! - [`labels`]: axis labels with units inferred from the embedded study;
//! - [`kinds`]: what each figure kind shows, as a plotters-free [`figure::Figure`];
//! - [`chart`]: drawing a figure to PNG or SVG with the bundled font;
//! - [`style`]: the colour-blind-safe palette (one colour per branch id) and sizes;
//! - [`csv`]: RFC 4180 export of branches.

pub mod chart;
pub mod csv;
pub mod data;
pub mod figure;
pub mod kinds;
pub mod labels;
pub mod style;

use std::path::{Path, PathBuf};

/// Why a figure or export failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Bad input: missing or malformed result file, unknown names, empty branches (exit code 2).
    #[error("{0}")]
    Input(String),
    /// Drawing or writing the output failed (exit code 1).
    #[error("{0}")]
    Output(String),
}

impl PlotError {
    /// Process exit code: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            PlotError::Input(_) => 2,
            PlotError::Output(_) => 1,
        }
    }
}

/// What a figure shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Outputs against the parameter, every branch, stability, events, references.
    Diagram,
    /// Lowest eigenvalues of (K_T, M) against the parameter, with the zero line.
    Eigenvalues,
    /// Total, stretching and bending energy against the parameter.
    Energy,
    /// Critical curve of a two-parameter study.
    Critical,
    /// Speed against error from bench.json (log-log).
    Bench,
    /// Time of each phase of one Newton iteration against unknowns from bench.json (log-log).
    BenchScaling,
    /// Share of each phase of the study runs' wall time against unknowns, one figure per
    /// problem (log-log).
    BenchPhases,
}

impl Kind {
    /// Name used in file names.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Diagram => "diagram",
            Kind::Eigenvalues => "eigenvalues",
            Kind::Energy => "energy",
            Kind::Critical => "critical",
            Kind::Bench => "bench",
            Kind::BenchScaling => "bench_scaling",
            Kind::BenchPhases => "bench_phases",
        }
    }
}

/// Output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// 1200 × 800 px bitmap.
    Png,
    /// Vector, text as `<text>` in DejaVu Sans metrics (for papers; convert with any SVG tool).
    Svg,
}

impl Format {
    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// A `stimshell plot` request.
#[derive(Clone, Debug)]
pub struct Request {
    /// Figure kind.
    pub kind: Kind,
    /// x quantity (default: the parameter; `wall_s` for bench).
    pub x: Option<String>,
    /// y quantities, one figure each (default: every output; every energy for `energy`).
    pub y: Vec<String>,
    /// Axis label overrides.
    pub xlabel: Option<String>,
    /// Axis label override.
    pub ylabel: Option<String>,
    /// Output format (default: from `out`'s extension, else PNG).
    pub format: Option<Format>,
    /// Output file; with several figures `_<y>` is inserted before the extension.
    pub out: Option<PathBuf>,
}

impl Request {
    /// A request of `kind` with every default.
    pub fn new(kind: Kind) -> Self {
        Request { kind, x: None, y: Vec::new(), xlabel: None, ylabel: None, format: None, out: None }
    }
}

/// One written figure.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// File written.
    pub path: PathBuf,
    /// Where the plotting area is (for checks against the data).
    pub frame: chart::Frame,
}

/// The figures of a request with the tag each file is named by (`None`: one figure per kind).
fn figures(dir: &Path, req: &Request) -> Result<Vec<(Option<String>, figure::Figure)>, PlotError> {
    match req.kind {
        Kind::Bench if !req.y.is_empty() => {
            return Err(PlotError::Input("--y does not apply to --kind bench (it shows |relative error|)".into()))
        }
        Kind::Bench => {
            let b = data::read_bench(dir)?;
            return Ok(vec![(None, kinds::bench(&b.rows, req.x.as_deref().unwrap_or("wall_s"))?)]);
        }
        Kind::BenchScaling if !req.y.is_empty() => {
            return Err(PlotError::Input("--y does not apply to --kind bench-scaling (it shows every phase)".into()))
        }
        Kind::BenchScaling => return Ok(vec![(None, kinds::bench_scaling(&data::read_bench(dir)?.newton)?)]),
        Kind::BenchPhases => {
            let b = data::read_bench(dir)?;
            let mut problems: Vec<String> = Vec::new();
            for r in &b.rows {
                if !problems.contains(&r.problem) {
                    problems.push(r.problem.clone());
                }
            }
            let problems = if req.y.is_empty() { problems } else { req.y.clone() };
            return problems.iter().map(|p| Ok((Some(p.clone()), kinds::bench_phases(&b.rows, p)?))).collect();
        }
        _ => {}
    }
    let r = data::read_result(dir)?;
    if r.branches.iter().all(|b| b.steps.is_empty()) {
        return Err(PlotError::Input(format!("{}: no steps in result.json", dir.display())));
    }
    let x = req.x.clone().unwrap_or_else(|| "parameter".into());
    kinds::check_name(&r, &x, "--x")?;
    let ys = match (req.kind, req.y.is_empty()) {
        (Kind::Diagram, true) => r.value_names(),
        (Kind::Energy, true) => kinds::ENERGIES
            .iter()
            .filter(|e| kinds::available(&r).iter().any(|a| a == *e))
            .map(|e| e.to_string())
            .collect(),
        (Kind::Diagram | Kind::Energy, false) => req.y.clone(),
        (_, false) => return Err(PlotError::Input(format!("--y does not apply to --kind {}", req.kind.name()))),
        (_, true) => Vec::new(),
    };
    for y in &ys {
        kinds::check_name(&r, y, "--y")?;
    }
    match req.kind {
        Kind::Diagram | Kind::Energy if ys.is_empty() => Err(PlotError::Input(format!(
            "nothing to plot: result.json has no {}",
            if req.kind == Kind::Energy { "energies" } else { "values" }
        ))),
        Kind::Diagram | Kind::Energy => ys.iter().map(|y| Ok((Some(y.clone()), kinds::diagram(&r, &x, y)?))).collect(),
        Kind::Eigenvalues => Ok(vec![(None, kinds::eigenvalues(&r, &x)?)]),
        Kind::Critical => Ok(vec![(None, kinds::critical(&r)?)]),
        Kind::Bench | Kind::BenchScaling | Kind::BenchPhases => unreachable!("handled above"),
    }
}

/// Where a figure goes: `--out` (tagged when there are several), else `DIR/plots/<kind>_<tag>.<ext>`.
fn output_path(dir: &Path, req: &Request, format: Format, tag: Option<&str>, several: bool) -> PathBuf {
    let suffix = tag.map_or(String::new(), |t| format!("_{}", sanitize(t)));
    match &req.out {
        Some(out) if !several => out.clone(),
        Some(out) => {
            let stem = out.file_stem().map_or("figure".into(), |s| s.to_string_lossy().into_owned());
            out.with_file_name(format!("{stem}{suffix}.{}", format.extension()))
        }
        None => dir.join("plots").join(format!("{}{suffix}.{}", req.kind.name(), format.extension())),
    }
}

/// A quantity name made safe for a file name (`M/Mmax` → `M_Mmax`).
fn sanitize(name: &str) -> String {
    name.chars().map(|c| if c.is_alphanumeric() || c == '-' || c == '_' || c == '.' { c } else { '_' }).collect()
}

/// Renders the figures of `req` from `dir`'s result files.
pub fn plot(dir: &Path, req: &Request) -> Result<Vec<Rendered>, PlotError> {
    let format = req.format.unwrap_or_else(|| match req.out.as_ref().and_then(|o| o.extension()) {
        Some(e) if e.eq_ignore_ascii_case("svg") => Format::Svg,
        _ => Format::Png,
    });
    let figs = figures(dir, req)?;
    let several = figs.len() > 1;
    let mut out = Vec::new();
    for (tag, mut fig) in figs {
        if fig.is_empty() || !fig.points().any(|(x, y)| x.is_finite() && y.is_finite()) {
            return Err(PlotError::Input(format!(
                "nothing to plot for {}{}: no finite values",
                req.kind.name(),
                tag.as_ref().map_or(String::new(), |t| format!(" of `{t}`"))
            )));
        }
        if let Some(l) = &req.xlabel {
            fig.xlabel = l.clone();
        }
        if let Some(l) = &req.ylabel {
            fig.ylabel = l.clone();
        }
        let path = output_path(dir, req, format, tag.as_deref(), several);
        let frame = chart::render(&fig, &path, format)?;
        out.push(Rendered { path, frame });
    }
    Ok(out)
}

/// CSV of branch `branch` (or every branch) of `dir/result.json`.
pub fn export(dir: &Path, branch: Option<usize>) -> Result<String, PlotError> {
    csv::export(&data::read_result(dir)?, branch)
}
