//! `optimizer bench`: the wall time of one GA run per method.

use std::time::Instant;

use anyhow::{Result, bail};

use evo::ga::GaConfig;
use gaitopt::evaluate::{EvalSetup, choose_duration};
use gaitopt::session::{self, Checkpoint, RunControl, Settings};

use super::read_urdf;
use crate::cli::{BenchArgs, DEFAULT_ENGINE, MethodArg};

/// Times one run per method and prints the wall times.
pub fn run(a: BenchArgs) -> Result<()> {
    let (duration, duration_source) = choose_duration(a.duration, a.ssp.as_deref())?;
    let urdf = read_urdf(a.plant.urdf.as_deref())?;
    let fitness = a.fitness.fitness()?;
    let Some(fmu) = a.ssp.clone().or(a.fmu.clone()) else {
        bail!("give the FMU with --fmu FILE or the system with --ssp FILE");
    };
    let engine = a.plant.engine.unwrap_or(DEFAULT_ENGINE);
    let ev = EvalSetup {
        ssp: a.ssp.clone(),
        rigid_abductors: a.plant.rigid_abductors,
        per_leg_multibodies: a.plant.per_leg_multibodies,
        urdf: urdf.clone(),
        isolate: a.isolate,
        ..EvalSetup::new(fmu, duration, engine)
    }
    .build(a.threads)?;
    println!(
        "GA bench: population {} x {} generations, {duration} s evaluations (duration from {}), {} thread(s)",
        a.population,
        a.generations,
        duration_source.text(),
        ev.workers()
    );
    for method in MethodArg::methods(&a.method)? {
        let dir = tempfile::tempdir()?;
        let ck = Checkpoint::new(Settings {
            fmu: a.ssp.clone().or(a.fmu.clone()).unwrap_or_default(),
            ssp: a.ssp.clone(),
            methods: vec![method],
            runs: 1,
            ga: GaConfig {
                population: a.population,
                generations: a.generations,
                seed: a.seed,
                ..GaConfig::default()
            },
            duration,
            duration_source: Some(duration_source),
            seed_gait: false,
            rigid_abductors: a.plant.rigid_abductors,
            per_leg_multibodies: a.plant.per_leg_multibodies,
            engine,
            urdf: urdf.clone(),
            metrics: Default::default(),
            fitness,
            gait: None,
            bounds: ev
                .parameter_specs()
                .iter()
                .map(|p| (p.min, p.max))
                .collect(),
            fixed: vec![],
            cmaes: None,
            engine_check: false,
        });
        let sims0 = ev.tally().simulations;
        let t0 = Instant::now();
        session::run(dir.path(), ck, ev.as_ref(), None, &RunControl::default())?;
        let wall = t0.elapsed().as_secs_f64();
        let sims = ev.tally().simulations - sims0;
        println!(
            "{:<10} {wall:8.1} s wall, {sims} simulations, {:.3} s per simulation ({:.1} simulated s per wall s)",
            method.name(),
            wall / sims.max(1) as f64,
            sims as f64 * duration / wall
        );
    }
    Ok(())
}
