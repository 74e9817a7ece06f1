//! `best.json`: the best gait of a session, as the session writes it and `optimizer simulate --params` and
//! `optimizer replay` read it. Files from before a field existed still read (see the field's default).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use evo::ga::ConstraintHandling;
use plant::Engine;
use serde::{Deserialize, Deserializer, Serialize};

use crate::report::{GaitSummary, method_by_name};

/// The best gait of a session, as written to `best.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestGait {
    /// Constraint-handling method that found it (`tournament` or `repair` in the file).
    #[serde(with = "method_by_name")]
    pub method: ConstraintHandling,
    /// Run number, counted from 1 as in every output (progress, `summary.md`, `generations.csv`).
    pub run: usize,
    /// The session's seed.
    pub seed: u64,
    /// Fitness (lower is better).
    pub fitness: f64,
    /// Parameter values by FMU variable name.
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Metrics of the gait.
    pub metrics: GaitSummary,
    /// The FMU optimized.
    pub fmu: PathBuf,
    /// The physics engine the metrics are from (`optimizer simulate --params` uses it). A best.json without it
    /// is from before the engine was recorded: Rapier.
    #[serde(
        default = "Engine::before_the_choice",
        deserialize_with = "engine_by_name"
    )]
    pub engine: Engine,
    /// Plant with rigid abductors.
    #[serde(default)]
    pub rigid_abductors: bool,
    /// Plant with one multibody per leg (Rapier only).
    #[serde(default)]
    pub per_leg_multibodies: bool,
    /// Its metrics re-simulated on the other engine, if the session checked them.
    #[serde(default)]
    pub check: Option<EngineMetrics>,
    /// The gait the CPG ran (`optimizer --gait`; `simulate --params` starts the CPG in it); absent: the
    /// FMU's start value, the crawl.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<crate::gait::SessionGait>,
}

/// Metrics of a gait on a named engine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EngineMetrics {
    /// The engine.
    pub engine: Engine,
    /// The metrics.
    pub metrics: GaitSummary,
}

/// The engine of a best.json, with an error that names the field and the choices.
fn engine_by_name<'de, D: Deserializer<'de>>(d: D) -> Result<Engine, D::Error> {
    let value = serde_json::Value::deserialize(d)?;
    value.as_str().and_then(Engine::from_name).ok_or_else(|| {
        serde::de::Error::custom(format!(
            "\"engine\" is {value}, expected \"tree\" or \"rapier\""
        ))
    })
}

impl BestGait {
    /// Reads a best.json written by the optimizer.
    pub fn read(path: &Path) -> Result<BestGait> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a best.json of this optimizer (it needs \"method\", \"run\", \"seed\", \"fitness\", \"parameters\", \"metrics\" and \"fmu\")",
                path.display()
            )
        })
    }

    /// The parameter values, by FMU variable name (an error names a value that is not a number).
    pub fn parameter_values(&self) -> Result<Vec<(String, f64)>> {
        self.parameters
            .iter()
            .map(|(k, v)| {
                let v = v
                    .as_f64()
                    .with_context(|| format!("parameter {k} is not a number"))?;
                Ok((k.clone(), v))
            })
            .collect()
    }
}
