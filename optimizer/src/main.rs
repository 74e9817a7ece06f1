//! `optimizer`: tune a CPG FMU's crawl gait on the ERS-7 plant with a genetic algorithm.
//!
//! ```text
//! optimizer --fmu cpg.fmu [--method tournament|repair|both] [--population 50] [--generations 50] [--runs 1]
//!           [--seed N] [--duration 12] [--seed-gait] [--threads N] [--out DIR] [--resume DIR]
//!           [--engine rapier|tree] [--urdf FILE] [--vibration-weight W ...]
//! optimizer simulate --fmu cpg.fmu [--set muFL=900 ...] [--params best.json] [--duration 12] [--csv FILE]
//!           [--replay FILE.html]
//! optimizer bench --fmu cpg.fmu [--population 50] [--generations 50] [--duration 12]
//! optimizer replay RESULTS_DIR [--fmu cpg.fmu] [--engine tree]
//! ```
//!
//! Ctrl-C stops a session after the generation in progress is saved (exit status 130) and prints the
//! `--resume` command that continues it.

mod cli;
mod commands;

use std::process::ExitCode;

use cli::Command;

fn main() -> ExitCode {
    let parsed = cli::parse_from(std::env::args_os()).unwrap_or_else(|e| e.exit());
    let cli = parsed.cli;
    let result = match cli.command {
        Some(Command::Simulate(a)) => commands::simulate::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Bench(a)) => commands::bench::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Replay(a)) => commands::replay::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::IsolatedWorker(a)) => {
            commands::isolated_worker(a).map(|()| ExitCode::SUCCESS)
        }
        None => commands::optimize::run(cli.optimize, &parsed.given),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
