//! `optimizer`: tune a CPG FMU's crawl gait on the ERS-7 plant with a genetic algorithm.
//!
//! ```text
//! optimizer --fmu cpg.fmu [--method tournament|repair|both] [--population 50] [--generations 50] [--runs 1]
//!           [--seed N] [--duration 12] [--seed-gait] [--threads N] [--out DIR] [--resume DIR]
//! optimizer simulate --fmu cpg.fmu [--set muFL=900 ...] [--params best.json] [--duration 12] [--csv FILE]
//! optimizer bench --fmu cpg.fmu [--population 50] [--generations 50] [--duration 12]
//! ```

mod cli;
mod commands;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Simulate(a)) => commands::simulate::run(a),
        Some(Command::Bench(a)) => commands::bench::run(a),
        Some(Command::IsolatedWorker(a)) => commands::isolated_worker(a),
        None => commands::optimize::run(cli.optimize),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
