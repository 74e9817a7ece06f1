//! `optimizer simulate`: one gait on the plant, its metrics, optionally its trajectory as CSV.

use std::time::Instant;

use anyhow::{Context, Result, bail};

use sim::metrics::GaitMetrics;

use super::{evaluator, ssp_evaluator, ssp_evaluator_with};
use crate::cli::{ExchangeArg, SimulateArgs, parse_assignments};

/// The `parameters` of a best.json.
fn best_json_parameters(a: &SimulateArgs) -> Result<Vec<(String, f64)>> {
    let mut values: Vec<(String, f64)> = vec![];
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
    }
    Ok(values)
}

/// Simulates the gait the arguments describe and prints its metrics.
pub fn run(a: SimulateArgs) -> Result<()> {
    if a.duration.is_nan() || a.duration <= 0.0 {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    if let Some(ssp) = a.ssp.clone() {
        return run_ssp(&a, &ssp);
    }
    let fmu = a
        .fmu
        .clone()
        .context("give the FMU with --fmu FILE or the system with --ssp FILE")?;
    let mut values = best_json_parameters(&a)?;
    values.extend(parse_assignments(&a.set)?);
    let ev = evaluator(&fmu, a.duration, 1, &values, a.plant)?;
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
    let names: Vec<&str> = ev
        .parameter_specs()
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    report(&a, &names, &x, &metrics, ev.fitness_of(&metrics), wall);
    Ok(())
}

/// Prints the parameters and metrics (the same for `--fmu` and `--ssp`).
fn report(
    a: &SimulateArgs,
    names: &[&str],
    x: &[f64],
    metrics: &GaitMetrics,
    fitness: f64,
    wall: f64,
) {
    println!("parameters:");
    for (p, v) in names.iter().zip(x) {
        println!("  {p:<9} {v}");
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
    if metrics.duty_factor.iter().all(|d| d.is_finite()) {
        println!(
            "  duty factor (paw contact) FL {:.3}  FR {:.3}  HL {:.3}  HR {:.3}",
            metrics.duty_factor[0],
            metrics.duty_factor[1],
            metrics.duty_factor[2],
            metrics.duty_factor[3]
        );
    } else {
        println!("  duty factor (paw contact) n/a (the plant has no contact_XX outputs)");
    }
    match metrics.fall {
        None => println!("  fall               no"),
        Some(f) => println!(
            "  fall               yes, at {:.2} s: {:?}",
            f.time, f.reason
        ),
    }
    // The exact values too, so a best.json (and the --ssp path) can be checked against a re-simulation.
    println!("  fitness            {fitness:.4}  (exactly {fitness:?})");
    println!(
        "  exact              velocity {:?} vibration {:?} wsm {:?}",
        metrics.velocity, metrics.vibration, metrics.wsm_mean
    );
    eprintln!(
        "simulated {:.1} s in {:.2} s wall ({:.1}x real time)",
        metrics.duration,
        wall,
        metrics.duration / wall
    );
    if let Some(p) = &a.csv {
        eprintln!("trajectory: {}", p.display());
    }
}

/// `simulate --ssp`: the system's gait component gets the gait parameters (from `--params`, `--set
/// COMPONENT.NAME=VALUE` or its start values), the other `--set` values go to their components, and the
/// metrics are the plant component's outputs. The CSV has every output connector the SSD declares.
fn run_ssp(a: &SimulateArgs, path: &std::path::Path) -> Result<()> {
    let json = best_json_parameters(a)?;
    let mut sets: Vec<(String, String)> = vec![];
    for s in &a.set {
        let (k, v) = s
            .split_once('=')
            .with_context(|| format!("'{s}' is not COMPONENT.NAME=VALUE"))?;
        sets.push((k.trim().to_string(), v.trim().to_string()));
    }
    // Which component holds the gait parameters: open once without the --set values to find out.
    let probe = ssp_evaluator(path, a.duration, 1, &[], a.plant)?;
    let gait = probe.gait_component().to_string();
    let specs = probe.parameter_specs().to_vec();
    drop(probe);
    let mut x = vec![];
    for p in &specs {
        let full = format!("{gait}.{}", p.name);
        let from_set = sets.iter().rev().find(|(k, _)| *k == full).map(|(_, v)| {
            v.parse::<f64>()
                .with_context(|| format!("--set {full}={v}: not a number"))
        });
        let value = match from_set {
            Some(v) => v?,
            None => json
                .iter()
                .rev()
                .find(|(k, _)| *k == p.name || *k == full)
                .map(|(_, v)| *v)
                .or(p.start)
                .unwrap_or(0.5 * (p.min + p.max)),
        };
        x.push(value);
    }
    let gait_names: Vec<String> = specs.iter().map(|p| format!("{gait}.{}", p.name)).collect();
    let mut fixed: Vec<(String, String)> = json
        .iter()
        .filter(|(k, _)| k.contains('.') && !gait_names.contains(k))
        .map(|(k, v)| (k.clone(), format!("{v}")))
        .collect();
    fixed.extend(sets.into_iter().filter(|(k, _)| !gait_names.contains(k)));
    let exchange = match a.exchange {
        ExchangeArg::Jacobi => sim::ssp::Exchange::Jacobi,
        ExchangeArg::GaussSeidel => sim::ssp::Exchange::GaussSeidel,
    };
    let ev = ssp_evaluator_with(path, a.duration, 1, &fixed, a.plant, a.step, exchange)?;
    eprintln!(
        "system {}: gait parameters of '{}', metrics from '{}', {} s steps, {:?} exchange",
        path.display(),
        ev.gait_component(),
        ev.plant_component(),
        ev.step(),
        exchange
    );
    let t0 = Instant::now();
    let metrics = match &a.csv {
        None => ev.simulate_with_duty_factors(&x)?,
        Some(csv_path) => {
            let mut w = csv::Writer::from_path(csv_path)
                .with_context(|| format!("creating {}", csv_path.display()))?;
            let mut header = vec!["time".to_string()];
            header.extend(ev.recorded());
            w.write_record(&header)?;
            let mut err = None;
            let mut row: Vec<String> = Vec::with_capacity(header.len());
            let m = ev.simulate_observed(&x, &mut |t, v| {
                row.clear();
                row.push(format!("{t:.3}"));
                for x in v {
                    row.push(format!("{x:.6}"));
                }
                if let Err(e) = w.write_record(&row) {
                    err.get_or_insert(e);
                }
            })?;
            if let Some(e) = err {
                return Err(e).with_context(|| format!("writing {}", csv_path.display()));
            }
            w.flush()?;
            m
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let names: Vec<&str> = specs.iter().map(|p| p.name.as_str()).collect();
    report(a, &names, &x, &metrics, ev.fitness_of(&metrics), wall);
    Ok(())
}
