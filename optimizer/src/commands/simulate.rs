//! `optimizer simulate`: one gait on the plant, its metrics, optionally its trajectory as CSV and its replay
//! page (`--replay FILE.html`), both from the same observed frames.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use optimizer::report::replay::ReplayRecorder;
use optimizer::session::{PlantEngine, replay_header};
use sim::master::Frame;

use super::evaluator;
use crate::cli::{SimulateArgs, parse_assignments};

/// Simulates the gait the arguments describe and prints its metrics.
pub fn run(a: SimulateArgs) -> Result<()> {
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
    values.extend(parse_assignments(&a.set)?);
    if a.duration.is_nan() || a.duration <= 0.0 {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    let ev = evaluator(&a.fmu, a.duration, 1, &values, a.plant)?;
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
    if let Some(p) = &a.replay {
        // Fail before the simulation, not after it.
        let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
        if parent.is_some_and(|d| !d.is_dir()) {
            bail!(
                "cannot write the replay page {}: its folder does not exist (create it or choose another --replay FILE.html)",
                p.display()
            );
        }
    }
    let t0 = Instant::now();
    let mut csv = match &a.csv {
        None => None,
        Some(path) => Some(CsvTrajectory::create(path)?),
    };
    let mut replay = match &a.replay {
        None => None,
        Some(_) => Some(ReplayRecorder::new(
            &ev.robot_spec()?,
            ev.plant_config().dt,
            a.duration,
        )),
    };
    let metrics = if csv.is_none() && replay.is_none() {
        ev.simulate(&x)?
    } else {
        ev.simulate_observed(&x, &mut |f| {
            if let Some(c) = csv.as_mut() {
                c.observe(f);
            }
            if let Some(r) = replay.as_mut() {
                r.observe(f);
            }
        })?
    };
    if let (Some(c), Some(path)) = (csv, &a.csv) {
        c.finish()
            .with_context(|| format!("writing {}", path.display()))?;
    }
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
    if let (Some(rec), Some(path)) = (replay, &a.replay) {
        let source = match (&a.params, a.set.is_empty()) {
            (Some(p), _) => format!("parameters from {}", p.display()),
            (None, false) => "the FMU's start values with --set".to_string(),
            (None, true) => "the FMU's start values".to_string(),
        };
        let title = format!("Gait replay: {}", a.fmu.display());
        let subtitle = format!(
            "{source}; {} engine; {} s at 1 ms, frames every 10 ms",
            match a.plant.engine {
                PlantEngine::Rapier => "Rapier",
                PlantEngine::Tree => "tree",
            },
            a.duration
        );
        let header = replay_header(&ev, &x, &metrics, &title, &subtitle);
        rec.write_html(path, &header)?;
        eprintln!("replay page: {}", path.display());
    }
    Ok(())
}

/// `--csv`: one row per 1 ms step (time, set points, angles, trunk pose, CoM, contacts).
struct CsvTrajectory {
    w: csv::Writer<std::fs::File>,
    row: Vec<String>,
    err: Option<csv::Error>,
}

impl CsvTrajectory {
    fn create(path: &Path) -> Result<CsvTrajectory> {
        let mut w =
            csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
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
        w.write_record(&header)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(CsvTrajectory {
            w,
            row: Vec::with_capacity(header.len()),
            err: None,
        })
    }

    fn observe(&mut self, f: &Frame) {
        let row = &mut self.row;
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
        if let Err(e) = self.w.write_record(&*row) {
            self.err.get_or_insert(e);
        }
    }

    fn finish(mut self) -> Result<()> {
        if let Some(e) = self.err {
            return Err(e.into());
        }
        self.w.flush()?;
        Ok(())
    }
}
