//! `stimshell` command line: validate and run study files.

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use stimshell::runner::{Progress, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "stimshell", version, about = "Path-following and bifurcation analysis of stimuli-responsive shells")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a study file without running it.
    Check {
        /// Study file (JSON).
        study: PathBuf,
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
        /// Continue the run saved in this directory (needs --from-step).
        #[arg(long, requires = "from_step")]
        restart: Option<PathBuf>,
        /// Step of the restarted run to continue from (its steps 0..=N are kept).
        #[arg(long, requires = "restart")]
        from_step: Option<usize>,
    },
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Check { study } => match stimshell::study::load(&study) {
            Ok(l) => {
                println!("{}: valid study `{}`", study.display(), l.study.name);
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprint!("{e}");
                ExitCode::from(2)
            }
        },
        Command::Run { study, out, quiet, restart, from_step } => run(&study, &out, quiet, restart.zip(from_step)),
    }
}

fn run(study: &PathBuf, out: &PathBuf, quiet: bool, restart: Option<(PathBuf, usize)>) -> ExitCode {
    let loaded = match stimshell::study::load(study) {
        Ok(l) => l,
        Err(e) => {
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
        let line = format!("step {:>4}  {} = {:.6e}  ds {:.3e}  newton {:>2}  {}", p.step, p.name, p.parameter, p.ds, p.iterations, p.kind);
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
    let result = stimshell::runner::run_with(&loaded, out, &mut log, &opts);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match result {
        Ok(s) => {
            if !quiet {
                eprintln!(
                    "{}: {} steps, {} events, {} equations, {:.2} s; results in {}",
                    s.status,
                    s.steps.len(),
                    s.events.len(),
                    s.timing.equations,
                    s.timing.total_s,
                    out.join("result.json").display()
                );
            }
            if s.status == "completed" { ExitCode::SUCCESS } else { ExitCode::from(1) }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
