//! `optimizer simulate`: one gait on the plant, its metrics, optionally its trajectory as CSV.

use std::time::Instant;

use anyhow::{Context, Result, bail};

use super::evaluator;
use crate::cli::{SimulateArgs, parse_assignments};
use optimizer::session::PlantEngine;

/// Simulates the gait the arguments describe and prints its metrics.
pub fn run(a: SimulateArgs) -> Result<()> {
    let mut values: Vec<(String, f64)> = vec![];
    let mut plant = a.plant;
    if let Some(p) = &a.params {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        let best: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{} is not JSON", p.display()))?;
        let params = best
            .get("parameters")
            .and_then(|v| v.as_object())
            .with_context(|| {
                format!(
                    "{} has no \"parameters\" object (is it a best.json?)",
                    p.display()
                )
            })?;
        for (k, v) in params {
            let v = v
                .as_f64()
                .with_context(|| format!("{}: parameter {k} is not a number", p.display()))?;
            values.push((k.clone(), v));
        }
        // The plant the gait was optimized on, unless the command line says otherwise. A best.json without an
        // engine is from before it was recorded, when every session ran on Rapier.
        if plant.engine.is_none() {
            let engine = match best.get("engine") {
                None => PlantEngine::before_the_choice(),
                Some(e) => serde_json::from_value(e.clone()).with_context(|| {
                    format!(
                        "{}: \"engine\" is {e}, expected \"tree\" or \"rapier\"",
                        p.display()
                    )
                })?,
            };
            plant.engine = Some(engine);
        }
        let flag = |name: &str| best.get(name).and_then(|v| v.as_bool()).unwrap_or(false);
        plant.rigid_abductors |= flag("rigid_abductors");
        plant.per_leg_multibodies |= flag("per_leg_multibodies");
    }
    values.extend(parse_assignments(&a.set)?);
    if a.duration.is_nan() || a.duration <= 0.0 {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    let ev = evaluator(
        &a.fmu,
        a.duration,
        1,
        &values,
        plant,
        &a.metrics.choice()?,
        a.metrics.fitness()?,
    )?;
    eprintln!(
        "plant: {} engine{}{}",
        plant.engine.unwrap_or_default().name(),
        if plant.rigid_abductors {
            ", rigid abductors"
        } else {
            ""
        },
        if plant.per_leg_multibodies {
            ", per-leg multibodies"
        } else {
            ""
        }
    );
    // The chromosome is the FMU's start values; the --set/--params values are applied before it, so put them
    // into the chromosome too.
    let x: Vec<f64> = ev
        .parameter_specs()
        .iter()
        .map(|p| {
            values
                .iter()
                .rev()
                .find(|(k, _)| *k == p.name)
                .map(|(_, v)| *v)
                .or(p.start)
                .unwrap_or(0.5 * (p.min + p.max))
        })
        .collect();
    let t0 = Instant::now();
    let metrics = match &a.csv {
        None => ev.simulate(&x)?,
        Some(path) => {
            let mut w = csv::Writer::from_path(path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut header = vec!["time".to_string()];
            for kind in ["target", "angle"] {
                for j in ["hip", "knee"] {
                    for leg in sim::plant::LEGS {
                        header.push(format!("{kind}_{j}_{leg}"));
                    }
                }
            }
            for h in [
                "trunk_x", "trunk_y", "trunk_z", "roll", "pitch", "yaw", "com_x", "com_y",
            ] {
                header.push(h.into());
            }
            for leg in sim::plant::LEGS {
                header.push(format!("contact_{leg}"));
            }
            w.write_record(&header)?;
            let mut err = None;
            let mut row: Vec<String> = Vec::with_capacity(header.len());
            let m = ev.simulate_observed(&x, &mut |f| {
                row.clear();
                row.push(format!("{:.3}", f.time));
                for j in [f.targets, f.angles] {
                    for v in j.hip.iter().chain(j.knee.iter()) {
                        row.push(format!("{:.6}", v));
                    }
                }
                let s = f.sensors;
                for v in s
                    .trunk_position
                    .iter()
                    .chain(s.orientation.iter())
                    .chain(s.com[..2].iter())
                {
                    row.push(format!("{:.6}", v));
                }
                for c in s.paw_contact {
                    row.push(if c { "1".into() } else { "0".into() });
                }
                if let Err(e) = w.write_record(&row) {
                    err.get_or_insert(e);
                }
            })?;
            if let Some(e) = err {
                return Err(e).with_context(|| format!("writing {}", path.display()));
            }
            w.flush()?;
            m
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let fitness = ev.fitness_of(&metrics);
    println!("parameters:");
    for (p, v) in ev.parameter_specs().iter().zip(&x) {
        println!("  {:<9} {v}", p.name);
    }
    println!(
        "metrics over {:.2} s (sampled every 30 ms):",
        metrics.duration
    );
    println!("  velocity           {:.4} m/s", metrics.velocity);
    println!("  vibration          {:.4} g", metrics.vibration);
    println!(
        "  WSM mean / min     {:.2} / {:.2} mm",
        metrics.wsm_mean, metrics.wsm_min
    );
    println!(
        "  static margin mean / min  {:.2} / {:.2} mm",
        metrics.static_margin_mean, metrics.static_margin_min
    );
    println!(
        "  duty factor (paw contact) FL {:.3}  FR {:.3}  HL {:.3}  HR {:.3}",
        metrics.duty_factor[0],
        metrics.duty_factor[1],
        metrics.duty_factor[2],
        metrics.duty_factor[3]
    );
    match metrics.fall {
        None => println!("  fall               no"),
        Some(f) => println!(
            "  fall               yes, at {:.2} s: {:?}",
            f.time, f.reason
        ),
    }
    // The exact value too, so a best.json can be checked against a re-simulation.
    println!("  fitness            {fitness:.4}  (exactly {fitness:?})");
    eprintln!(
        "simulated {:.1} s in {:.2} s wall ({:.1}x real time)",
        a.duration,
        wall,
        a.duration / wall
    );
    if let Some(p) = &a.csv {
        eprintln!("trajectory: {}", p.display());
    }
    Ok(())
}
