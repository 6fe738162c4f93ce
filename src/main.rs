//! `stimshell` command line: validate and run study files.

use clap::{Parser, Subcommand};
use std::io::IsTerminal;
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
        Command::Run { study, out, quiet } => run(&study, &out, quiet),
    }
}

fn run(study: &PathBuf, out: &PathBuf, quiet: bool) -> ExitCode {
    let loaded = match stimshell::study::load(study) {
        Ok(l) => l,
        Err(e) => {
            eprint!("{e}");
            return ExitCode::from(2);
        }
    };
    let tty = std::io::stderr().is_terminal();
    let mut log = |line: &str| {
        if !quiet {
            // A terminal gets the same lines; a progress bar comes with the continuation driver.
            let _ = tty;
            eprintln!("{line}");
        }
    };
    match stimshell::runner::run(&loaded, out, &mut log) {
        Ok(s) => {
            log(&format!(
                "{}: {} steps, {} equations, {:.2} s; results in {}",
                s.status,
                s.steps.len(),
                s.timing.equations,
                s.timing.total_s,
                out.join("result.json").display()
            ));
            if s.status == "completed" { ExitCode::SUCCESS } else { ExitCode::from(1) }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
