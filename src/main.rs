//! `stimshell` command line: validate and run study files, plot and export their results.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use stimshell::study::runner::{Progress, RunOptions};

#[derive(Parser)]
#[command(name = "stimshell", version, about = "Path-following and bifurcation analysis of stimuli-responsive shells")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a study file and build its model without solving (exit 2 on any problem).
    Check {
        /// Study file (JSON).
        study: PathBuf,
        /// Admit a model whose memory estimate exceeds the available memory.
        #[arg(long)]
        allow_large_memory: bool,
    },
    /// Speed against error on reference problems: Scordelis-Lo roof, snap-through roof,
    /// clamped-disc and dielectric-film buckling, and one Newton iteration from 10^3 to 10^5
    /// unknowns (2*10^5 with --large).
    ///
    /// Each case runs in its own child process (peak memory per case) and the results go to
    /// OUT/bench.json, a Markdown report OUT/bench.md and figures OUT/plots/bench*.png. The
    /// default (full) plan takes about a minute on 2 cores (51 s measured); --quick is a smoke
    /// run of every kind of case (about 10 s); --large adds the 256x256 Newton iterations
    /// (~2*10^5 unknowns, up to 4.1 GB measured; 116 s in all). Cases are run directly, without the memory admission of `run` (their
    /// estimate is reported beside the measured peak).
    Bench {
        /// Scratch and result directory (bench.json is written there).
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
        /// A smoke run: the coarse meshes of each problem and small Newton iterations.
        #[arg(long, conflicts_with = "large")]
        quick: bool,
        /// Also the largest Newton iterations (~2*10^5 unknowns).
        #[arg(long)]
        large: bool,
        /// Only these cases (PROBLEM/pDEGREE/NUxNV, comma-separated, e.g. scordelis_lo/p3/16x16).
        #[arg(long, value_delimiter = ',', conflicts_with_all = ["quick", "large"])]
        cases: Vec<String>,
        /// Run one case in this process and print its result line (used by the parent run).
        #[arg(long, hide = true)]
        one: Option<String>,
    },
    /// Figures from DIR/result.json (or DIR/bench.json for --kind bench), PNG or SVG.
    Plot {
        /// Result directory of a run (or of `stimshell bench`).
        dir: PathBuf,
        /// What to show.
        #[arg(long, value_enum, default_value = "diagram")]
        kind: stimshell::results::plot::Kind,
        /// x quantity: `parameter` (default), an output name, or for bench `wall_s` / `equations`.
        #[arg(long)]
        x: Option<String>,
        /// y quantities, one figure each (default: every output; every energy for --kind energy).
        #[arg(long, num_args = 1..)]
        y: Vec<String>,
        /// x axis label (default: name and unit inferred from the study).
        #[arg(long)]
        xlabel: Option<String>,
        /// y axis label.
        #[arg(long)]
        ylabel: Option<String>,
        /// Output format (default: from --out's extension, else png).
        #[arg(long, value_enum)]
        format: Option<stimshell::results::plot::Format>,
        /// Output file (default DIR/plots/<kind>_<y>.<format>); with several y, `_<y>` is appended to its stem.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// CSV of a branch (or of every branch, with a `branch` column) of DIR/result.json.
    Export {
        /// Result directory of a run.
        dir: PathBuf,
        /// Only this branch id.
        #[arg(long)]
        branch: Option<usize>,
        /// Output file (default DIR/branches.csv, or DIR/branch_N.csv with --branch; `-` for stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a study: DIR/steps.jsonl is streamed, DIR/result.json written at the end.
    Run {
        /// Study file (JSON).
        study: PathBuf,
        /// Output directory (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Continue the run saved in this directory (it may be --out itself), from its last
        /// complete state or from --from-step.
        #[arg(long)]
        restart: Option<PathBuf>,
        /// Step of the restarted run to continue from (its steps 0..=N are kept; a located point
        /// inside a step moves back to the path state before it).
        #[arg(long, requires = "restart")]
        from_step: Option<usize>,
        /// Run a model whose memory estimate exceeds the available memory.
        #[arg(long)]
        allow_large_memory: bool,
    },
    // --- shapes and VTK (branch `shape`) ---
    /// Write DIR/vtk/step_NNNN.vts for every recorded step, branch_B.pvd time series and the modes.
    Vtk {
        /// Run directory (states.bin, steps.jsonl, result.json).
        dir: PathBuf,
        /// Sampling intervals per element and direction.
        #[arg(long, default_value_t = 4)]
        per_element: usize,
        /// Study file, for a run that did not finish (no result.json).
        #[arg(long)]
        study: Option<PathBuf>,
        /// Mirror a symmetry-reduced model across its symmetry planes (the whole structure).
        #[arg(long)]
        mirror: bool,
    },
    /// Draw deformed shapes (and event modes) beside the reference shape as PNG pictures.
    Shape {
        /// Run directory (states.bin, steps.jsonl, result.json).
        dir: PathBuf,
        /// Steps to draw: comma-separated global step indices or `last` (default: last).
        #[arg(long)]
        steps: Option<String>,
        /// Also draw each event's critical mode (DIR/modes/*.json).
        #[arg(long)]
        events: bool,
        /// Named view.
        #[arg(long, value_parser = ["iso", "top", "front", "side"], conflicts_with_all = ["azimuth", "elevation"])]
        view: Option<String>,
        /// Viewer azimuth about +z from +x, degrees (with --elevation).
        #[arg(long, requires = "elevation", allow_hyphen_values = true)]
        azimuth: Option<f64>,
        /// Viewer elevation above the x-y plane, degrees (with --azimuth).
        #[arg(long, requires = "azimuth", allow_hyphen_values = true)]
        elevation: Option<f64>,
        /// Output PNG (several pictures: FILE's stem gets _step_NNNN / _mode_NNNNN_KIND); default DIR/shape/.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sampling intervals per element and direction.
        #[arg(long, default_value_t = 4)]
        per_element: usize,
        /// Study file, for a run that did not finish (no result.json).
        #[arg(long)]
        study: Option<PathBuf>,
        /// Mirror a symmetry-reduced model across its symmetry planes (the whole structure).
        #[arg(long)]
        mirror: bool,
    },
    // --- end shapes and VTK ---
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Check { study, allow_large_memory } => {
            let opts = stimshell::study::admission::AdmitOptions { allow_large: allow_large_memory };
            if let Some(code) = check_revolution(&study) {
                return code;
            }
            match stimshell::study::load(&study)
                .and_then(|l| stimshell::study::admission::admit_with(&l, opts).map(|a| (l, a)))
            {
                Ok((l, a)) => {
                    println!("{}: valid study `{}`\n{}", study.display(), l.study.name, a.summary());
                    ExitCode::SUCCESS
                }
                Err(mut e) => {
                    e.source = study.display().to_string();
                    eprint!("{e}");
                    ExitCode::from(2)
                }
            }
        }
        Command::Run { study, out, quiet, restart, from_step, allow_large_memory } => {
            run(&study, &out, quiet, restart.map(|r| (r, from_step)), allow_large_memory)
        }
        Command::Bench { out, quick, large, cases, one } => match one {
            Some(case) => bench_one(&case, &out),
            None => bench(&out, quick, large, cases),
        },
        // --- shapes and VTK (branch `shape`) ---
        Command::Vtk { dir, per_element, study, mirror } => shapes::vtk(&dir, per_element, study.as_deref(), mirror),
        Command::Shape { dir, steps, events, view, azimuth, elevation, out, per_element, study, mirror } => {
            shapes::shape(
                &dir,
                shapes::ShapeArgs { steps, events, view, azimuth, elevation, out, per_element, mirror },
                study.as_deref(),
            )
        }
        // --- end shapes and VTK ---
        Command::Plot { dir, kind, x, y, xlabel, ylabel, format, out } => {
            let req = stimshell::results::plot::Request { kind, x, y, xlabel, ylabel, format, out };
            plot(&dir, &req)
        }
        Command::Export { dir, branch, out } => export(&dir, branch, out),
    }
}

fn plot(dir: &Path, req: &stimshell::results::plot::Request) -> ExitCode {
    match stimshell::results::plot::plot(dir, req) {
        Ok(figs) => {
            for f in figs {
                println!("{}", f.path.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

fn export(dir: &Path, branch: Option<usize>, out: Option<PathBuf>) -> ExitCode {
    let text = match stimshell::results::plot::export(dir, branch) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let out = out.unwrap_or_else(|| dir.join(branch.map_or("branches.csv".into(), |b| format!("branch_{b}.csv"))));
    if out.as_os_str() == "-" {
        print!("{text}");
        return ExitCode::SUCCESS;
    }
    match std::fs::write(&out, text) {
        Ok(()) => {
            println!("{}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: writing {}: {e}", out.display());
            ExitCode::from(1)
        }
    }
}

fn bench_one(case: &str, out: &Path) -> ExitCode {
    match stimshell::bench::run_one(case, out) {
        Ok(m) => {
            println!("{}{}", stimshell::bench::ROW_MARKER, serde_json::to_string(&m).expect("rows serialize"));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn bench(out: &Path, quick: bool, large: bool, cases: Vec<String>) -> ExitCode {
    use stimshell::bench::{self, Measured, Plan};
    let plan = if !cases.is_empty() {
        Plan::Cases
    } else if quick {
        Plan::Quick
    } else if large {
        Plan::Large
    } else {
        Plan::Full
    };
    let cases = if plan == Plan::Cases { cases } else { bench::plan(plan) };
    for c in &cases {
        if let Err(e) = bench::Case::parse(c) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("error: {}: {e}", out.display());
        return ExitCode::from(1);
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find this executable: {e}");
            return ExitCode::from(1);
        }
    };
    let command: Vec<String> = std::env::args().collect();
    let t0 = std::time::Instant::now();
    println!(
        "{:<34} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6} {:>7}  value (rel. error)",
        "case", "unknowns", "wall s", "CPU s", "asm s", "fact s", "ms/it", "peak MB"
    );
    let mut progress = |case: &str, r: &Result<Measured, String>| match r {
        Ok(Measured::Study(r)) => println!(
            "{:<34} {:>8} {:>8.3} {:>8.2} {:>8.3} {:>8.3} {:>6.2} {:>7.0}  {:.7} ({})",
            case,
            r.equations,
            r.wall_s,
            r.cpu_s,
            r.assembly_s,
            r.factorization_s,
            r.cpu_ms_per_iteration,
            r.peak_mb,
            r.value,
            r.relative_error.map_or("no reference".into(), |e| format!("{e:+.2e}"))
        ),
        Ok(Measured::Newton(n)) => println!(
            "{:<34} {:>8} {:>8} {:>8} {:>8.3} {:>8.3} {:>6} {:>7.0}  symbolic {:.3} s, solve {:.4} s, factor nnz {}",
            case,
            n.equations,
            "",
            "",
            n.assembly_s,
            n.default.numeric_s,
            "",
            n.peak_mb,
            n.default.symbolic_s,
            n.default.solve_s,
            n.default.factor_nnz
        ),
        Err(e) => println!("{case:<34} failed: {e}"),
    };
    let (rows, newton, failures) = bench::run_children(&exe, out, &cases, &mut progress);
    let report = bench::Report {
        command: command.join(" "),
        plan,
        machine: bench::measure::machine(),
        wall_s: t0.elapsed().as_secs_f64(),
        rates: bench::report::rates(&rows),
        rows,
        newton,
        failures,
    };
    let text = serde_json::to_string_pretty(&report).expect("rows serialize");
    let md = bench::report::markdown(&report);
    for (name, text) in [("bench.json", &text), ("bench.md", &md)] {
        if let Err(e) = std::fs::write(out.join(name), text) {
            eprintln!("error: writing {name}: {e}");
            return ExitCode::from(1);
        }
    }
    println!("{}", out.join("bench.json").display());
    println!("{}", out.join("bench.md").display());
    use stimshell::results::plot::{Kind, Request};
    for (kind, x) in [(Kind::Bench, "cpu_s"), (Kind::BenchScaling, "equations"), (Kind::BenchPhases, "equations")] {
        let req = Request { x: Some(x.into()), ..Request::new(kind) };
        match stimshell::results::plot::plot(out, &req) {
            Ok(figs) => figs.iter().for_each(|f| println!("{}", f.path.display())),
            Err(e) => eprintln!("warning: figure {}: {e}", kind.name()),
        }
    }
    if report.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: {} case(s) failed (listed in bench.json and bench.md)", report.failures.len());
        ExitCode::from(1)
    }
}

/// `check` of a study on the model of revolution (`/model` axisymmetric, or auto where it
/// applies): its translation, or the field that prevents it. None for a patch study.
fn check_revolution(study: &Path) -> Option<ExitCode> {
    let loaded = stimshell::study::load(study).ok()?;
    if !stimshell::study::runner::revolution::applies(&loaded) {
        return None;
    }
    Some(match stimshell::study::runner::revolution::translate(&loaded) {
        Ok((pr, warnings)) => {
            println!(
                "{}: valid study `{}` on the model of revolution\n{} unknowns, {} meridian elements, families n=0, {}",
                study.display(),
                loaded.study.name,
                stimshell::path::problem::Problem::dim(&pr),
                pr.model.n_elements(),
                stimshell::path::problem::Problem::side_classes(&pr).join(", ")
            );
            warnings.iter().for_each(|w| println!("warning: {w}"));
            ExitCode::SUCCESS
        }
        Err(why) => {
            eprintln!("invalid study {}:\n  {why}", study.display());
            ExitCode::from(2)
        }
    })
}

fn run(study: &Path, out: &Path, quiet: bool, restart: Option<(PathBuf, Option<usize>)>, large: bool) -> ExitCode {
    // Everything `check` rejects is rejected here too, before any work.
    let opts = stimshell::study::admission::AdmitOptions { allow_large: large };
    let loaded = match stimshell::study::load(study) {
        Ok(l) => l,
        Err(mut e) => {
            e.source = study.display().to_string();
            eprint!("{e}");
            return ExitCode::from(2);
        }
    };
    // The model of revolution is admitted by its translation (inside the runner), not by the
    // patch model's checks.
    let revolution = stimshell::study::runner::revolution::applies(&loaded);
    let admitted =
        if revolution { Ok(None) } else { stimshell::study::admission::admit_model(&loaded, opts).map(|a| Some(a.1)) };
    let model = match admitted {
        Ok(m) => m,
        Err(mut e) => {
            e.source = study.display().to_string();
            eprint!("{e}");
            return ExitCode::from(2);
        }
    };
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::new_spinner();
        b.set_style(ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}").expect("valid template"));
        b.enable_steady_tick(std::time::Duration::from_millis(200));
        b
    });
    let mut log = |p: &Progress| {
        let line = format!(
            "step {:>4}  {} = {:.6e}  ds {:.3e}  newton {:>2}  {}",
            p.step, p.name, p.parameter, p.ds, p.iterations, p.kind
        );
        match (&bar, quiet) {
            (Some(b), _) => {
                if p.kind != "regular" && p.kind != "step" {
                    b.println(&line);
                }
                b.set_message(line);
            }
            (None, false) => eprintln!("{line}"),
            (None, true) => {}
        }
    };
    let opts = RunOptions { restart };
    let result = match model {
        Some(model) => stimshell::study::runner::run_admitted(&loaded, model, out, &mut log, &opts),
        None => stimshell::study::runner::run_with(&loaded, out, &mut log, &opts),
    };
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match result {
        Ok(s) => {
            // A run that stopped early says why even with --quiet, as its last line.
            if !quiet || s.status != "completed" {
                for w in &s.warnings {
                    eprintln!("warning: {w}");
                }
                eprintln!(
                    "{} steps, {} events, {} equations, {:.2} s; results in {}",
                    s.steps.len(),
                    s.events.len(),
                    s.timing.equations,
                    s.timing.total_s,
                    out.join("result.json").display()
                );
                eprintln!("{}", s.status);
            }
            if s.status.starts_with("completed") {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

// --- shapes and VTK (branch `shape`) ---
/// `vtk` and `shape`: post-processing of a run directory (exit 2 for bad input, 1 for failures).
mod shapes {
    use std::path::{Path, PathBuf};
    use std::process::ExitCode;
    use stimshell::results::render::View;
    use stimshell::results::rundir::{PostError, RunDir};
    use stimshell::results::shape::{self, ShapeOptions};

    /// The `shape` options as parsed.
    pub struct ShapeArgs {
        pub steps: Option<String>,
        pub events: bool,
        pub view: Option<String>,
        pub azimuth: Option<f64>,
        pub elevation: Option<f64>,
        pub out: Option<PathBuf>,
        pub per_element: usize,
        pub mirror: bool,
    }

    fn open(dir: &Path, study: Option<&Path>) -> Result<RunDir, PostError> {
        let run = RunDir::open(dir, study)?;
        for w in &run.warnings {
            eprintln!("warning: {w}");
        }
        Ok(run)
    }

    /// The run's study without reading its states: `--study FILE`, else `DIR/result.json`'s.
    fn study_of(dir: &Path, study: Option<&Path>) -> Option<stimshell::study::Study> {
        match study {
            Some(f) => stimshell::study::load(f).ok().map(|l| l.study),
            None => {
                let text = std::fs::read_to_string(dir.join("result.json")).ok()?;
                let result: serde_json::Value = serde_json::from_str(&text).ok()?;
                stimshell::study::from_value(result.get("study")?).ok()
            }
        }
    }

    /// Refuses a `--per-element` whose sampled grid would not fit in memory, before any state
    /// is read (a study that cannot be read is left to `RunDir::open` to report).
    fn sampling_fits(dir: &Path, study: Option<&Path>, per_element: usize, bytes: u64) -> Result<(), PostError> {
        match study_of(dir, study) {
            Some(s) => stimshell::study::admission::check_sampling(&s, per_element, bytes)
                .map(|_| ())
                .map_err(PostError::Input),
            None => Ok(()),
        }
    }

    fn finish(r: Result<(), PostError>) -> ExitCode {
        match r {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(e.exit_code())
            }
        }
    }

    pub fn vtk(dir: &Path, per_element: usize, study: Option<&Path>, mirror: bool) -> ExitCode {
        finish((|| {
            sampling_fits(dir, study, per_element, stimshell::study::admission::VTK_BYTES_PER_POINT)?;
            let run = open(dir, study)?;
            let s = stimshell::results::series::write_series(&run, per_element, mirror)?;
            println!("{} step files, {} mode files in {}", s.steps, s.modes, s.dir.display());
            for (b, path, axis) in &s.branches {
                println!("branch {b}: {} (time = {:?})", path.display(), axis);
            }
            Ok(())
        })())
    }

    pub fn shape(dir: &Path, a: ShapeArgs, study: Option<&Path>) -> ExitCode {
        finish((|| {
            let view = match (a.azimuth, a.elevation) {
                (Some(azimuth_deg), Some(elevation_deg)) => View { azimuth_deg, elevation_deg },
                _ => View::named(a.view.as_deref().unwrap_or("iso"))
                    .ok_or_else(|| PostError::Input("unknown --view".into()))?,
            };
            let steps = a.steps.as_deref().map(shape::parse_steps).transpose().map_err(PostError::Input)?;
            sampling_fits(dir, study, a.per_element, stimshell::study::admission::SHAPE_BYTES_PER_POINT)?;
            let run = open(dir, study)?;
            let opts = ShapeOptions {
                steps,
                events: a.events,
                view,
                out: a.out,
                per_element: a.per_element,
                mirror: a.mirror,
            };
            let written = shape::render(&run, &opts)?;
            for p in written {
                println!("{}", p.display());
            }
            Ok(())
        })())
    }
}
// --- end shapes and VTK ---
