//! Results in the paper's form, and the pages to see them: the data of finished runs ([`RunSummary`], one
//! [`GenerationRow`] per generation, the metrics of a gait as [`GaitSummary`]), `generations.csv` (here),
//! `summary.md` ([`summary`]: Tables 2 and 3), `fitness.svg` ([`figure`]: Figure 2), the replay page of a
//! gait ([`replay`]), the results page `index.html` ([`results_page`]) and the best-parameter files
//! `best.fmu` and `best.ssp` ([`best_files`]). Every function here renders what it is given; which files a
//! session folder holds is [`crate::session`]'s concern.

pub mod best_files;
pub mod figure;
pub mod gait_timeline;
pub mod replay;
pub mod results_page;
pub mod summary;

use std::path::Path;

use crate::method::Method;
use anyhow::{Context, Result};
use plant::metrics::GaitMetrics;
use serde::{Deserialize, Deserializer, Serialize};

pub use figure::{fitness_svg, fitness_svg_text};
pub use summary::{EngineCheck, summary_markdown};

/// A fall as people read it: "fell at 0.78 s: pitch 46.3 deg (limit 40 deg)".
pub fn fall_text(fall: &plant::metrics::Fall, limits: &plant::metrics::FallDetector) -> String {
    use plant::metrics::FallReason;
    let what = match fall.reason {
        FallReason::TrunkTooLow(z) => format!(
            "trunk {z:.3} m above the ground (limit {} m)",
            limits.min_trunk_height
        ),
        FallReason::Roll(r) => format!(
            "roll {:.1} deg (limit {} deg)",
            r.to_degrees(),
            limits.max_roll.to_degrees().round()
        ),
        FallReason::Pitch(p) => format!(
            "pitch {:.1} deg (limit {} deg)",
            p.to_degrees(),
            limits.max_pitch.to_degrees().round()
        ),
    };
    format!("fell at {:.2} s: {what}", fall.time)
}

/// The gait metrics a report shows for a chromosome. A metric the plant does not give is NaN, written as
/// `null` in JSON and read back as NaN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaitSummary {
    /// Forward velocity (m/s).
    #[serde(deserialize_with = "nan_if_null")]
    pub velocity: f64,
    /// Vibration (g).
    #[serde(deserialize_with = "nan_if_null")]
    pub vibration: f64,
    /// Mean wide stability margin (mm).
    #[serde(deserialize_with = "nan_if_null")]
    pub wsm: f64,
    /// Mean classic static margin (mm).
    #[serde(deserialize_with = "nan_if_null")]
    pub static_margin: f64,
    /// Fitness (lower is better).
    #[serde(deserialize_with = "nan_if_null")]
    pub fitness: f64,
    /// Whether the robot fell.
    pub fell: bool,
}

impl GaitSummary {
    /// The summary of measured metrics with their fitness.
    pub fn of(m: &GaitMetrics, fitness: f64) -> GaitSummary {
        GaitSummary {
            velocity: m.velocity,
            vibration: m.vibration,
            wsm: m.wsm_mean,
            static_margin: m.static_margin_mean,
            fitness,
            fell: m.fall.is_some(),
        }
    }
}

/// A number written by serde_json, which writes NaN as `null`.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Serde of a [`Method`] by its lower-case name ([`Method::name`]), as the result
/// files (`generations.csv`, `best.json`, the finished runs of `checkpoint.json`) write it.
pub mod method_by_name {
    use crate::method::Method;
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes the name.
    pub fn serialize<S: Serializer>(m: &Method, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(m.name())
    }

    /// Reads a name.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Method, D::Error> {
        let name = String::deserialize(d)?;
        Method::from_name(&name).ok_or_else(|| {
            D::Error::custom(format!(
                "unknown method '{name}': expected tournament or repair"
            ))
        })
    }
}

/// One row of `generations.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRow {
    /// Run index, 0-based in the checkpoint; `generations.csv` shows it counted from 1, like every output.
    pub run: usize,
    /// The constraint-handling method (`tournament` or `repair` in the file).
    #[serde(with = "method_by_name")]
    pub method: Method,
    /// Generation (0 = initial population).
    pub generation: usize,
    /// Best fitness in the population (empty if nothing feasible).
    pub best: Option<f64>,
    /// Mean fitness of the feasible members.
    pub mean: Option<f64>,
    /// Worst fitness of the feasible members.
    pub worst: Option<f64>,
    /// Share of feasible members.
    pub feasible_share: f64,
    /// Simulations run in this run so far.
    pub simulations: u64,
    /// Wall time of this run so far (s).
    pub wall_time_s: f64,
}

impl GenerationRow {
    /// Checks a row read from a file: the fitness statistics finite where present, the feasible share in
    /// [0, 1], the wall time a finite number of seconds (an error names the field).
    pub fn check(&self) -> anyhow::Result<()> {
        for (field, v) in [
            ("best", self.best),
            ("mean", self.mean),
            ("worst", self.worst),
        ] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                anyhow::bail!("{field} is {v}: a fitness is a finite number (or empty)");
            }
        }
        if !(0.0..=1.0).contains(&self.feasible_share) {
            anyhow::bail!(
                "feasible_share is {}: a share is between 0 and 1",
                self.feasible_share
            );
        }
        if !(self.wall_time_s.is_finite() && self.wall_time_s >= 0.0) {
            anyhow::bail!(
                "wall_time_s is {}: a wall time is a finite number of seconds",
                self.wall_time_s
            );
        }
        Ok(())
    }
}

/// Everything known about one finished (or partial) run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Run index.
    pub run: usize,
    /// The constraint-handling method (`tournament` or `repair` in the file).
    #[serde(with = "method_by_name")]
    pub method: Method,
    /// Per-generation rows.
    pub rows: Vec<GenerationRow>,
    /// Best chromosome (parameter name, value).
    pub best_params: Option<Vec<(String, f64)>>,
    /// Its metrics.
    pub best: Option<GaitSummary>,
    /// Its metrics re-simulated on the session's check engine (the other physics engine), if any.
    #[serde(default)]
    pub best_check: Option<GaitSummary>,
}

impl RunSummary {
    /// Best fitness at the end of the run.
    pub fn final_best(&self) -> Option<f64> {
        self.best.map(|b| b.fitness)
    }

    /// Wall time of the run (s).
    pub fn wall_time(&self) -> f64 {
        self.rows.last().map(|r| r.wall_time_s).unwrap_or(0.0)
    }
}

/// Writes `generations.csv` (runs numbered from 1).
pub fn write_generations_csv(path: &Path, runs: &[RunSummary]) -> Result<()> {
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    for run in runs {
        for row in &run.rows {
            // Runs are numbered from 1 in every file and message (the index stays 0-based inside).
            w.serialize(GenerationRow {
                run: row.run + 1,
                ..row.clone()
            })?;
        }
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A run of three generations of `method` whose best fitness ends at `fit`.
    pub(super) fn run(method: &str, run: usize, fit: f64) -> RunSummary {
        RunSummary {
            run,
            method: Method::from_name(method).unwrap(),
            rows: (0..3)
                .map(|g| GenerationRow {
                    run,
                    method: Method::from_name(method).unwrap(),
                    generation: g,
                    best: Some(fit + (2 - g) as f64 * 0.1),
                    mean: Some(fit + 0.5),
                    worst: Some(fit + 1.0),
                    feasible_share: 0.5,
                    simulations: 10 * (g as u64 + 1),
                    wall_time_s: 2.0 * (g as f64 + 1.0),
                })
                .collect(),
            best_params: Some(vec![("muFL".into(), 100.0)]),
            best: Some(GaitSummary {
                velocity: 0.05,
                vibration: 0.03,
                wsm: 20.0,
                static_margin: 10.0,
                fitness: fit,
                fell: false,
            }),
            best_check: None,
        }
    }

    #[test]
    fn falls_read_as_sentences() {
        use plant::metrics::{Fall, FallDetector, FallReason};
        let d = FallDetector::default();
        let f = |reason, time| fall_text(&Fall { reason, time }, &d);
        assert_eq!(
            f(FallReason::Pitch(46.3f64.to_radians()), 0.78),
            "fell at 0.78 s: pitch 46.3 deg (limit 40 deg)"
        );
        assert_eq!(
            f(FallReason::Roll(-0.75), 3.3),
            "fell at 3.30 s: roll -43.0 deg (limit 40 deg)"
        );
        assert_eq!(
            f(FallReason::TrunkTooLow(0.0612), 10.02),
            "fell at 10.02 s: trunk 0.061 m above the ground (limit 0.07 m)"
        );
    }

    #[test]
    fn svg_and_csv_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let runs = vec![run("tournament", 0, 0.2), run("tournament", 1, 0.4)];
        fitness_svg(&dir.path().join("f.svg"), &runs).unwrap();
        let svg = std::fs::read_to_string(dir.path().join("f.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("data-method=\"tournament\""));
        write_generations_csv(&dir.path().join("g.csv"), &runs).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("g.csv")).unwrap();
        assert_eq!(csv.lines().count(), 7);
        assert!(csv.starts_with(
            "run,method,generation,best,mean,worst,feasible_share,simulations,wall_time_s"
        ));
    }
}
