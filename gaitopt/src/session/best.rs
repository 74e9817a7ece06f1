//! `best.json`: the best gait of a session, as the session writes it and `optimizer simulate --params` and
//! `optimizer replay` read it. Files from before a field existed still read (see the field's default).

use std::path::{Path, PathBuf};

use crate::method::Method;
use anyhow::{Context, Result};
use plant::Engine;
use serde::{Deserialize, Deserializer, Serialize};

use crate::files::{BEST_JSON_LIMIT, read_json};
use crate::report::{GaitSummary, method_by_name};

/// The best gait of a session, as written to `best.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestGait {
    /// Constraint-handling method that found it (`tournament` or `repair` in the file).
    #[serde(with = "method_by_name")]
    pub method: Method,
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
    /// Reads a best.json written by the optimizer (at most [`BEST_JSON_LIMIT`] bytes); an error names the
    /// file and the field.
    pub fn read(path: &Path) -> Result<BestGait> {
        let best: BestGait = read_json(path, BEST_JSON_LIMIT, "best.json").context(
            "a best.json of this optimizer has \"method\", \"run\", \"seed\", \"fitness\", \"parameters\", \"metrics\" and \"fmu\"",
        )?;
        best.parameter_values()
            .with_context(|| format!("{} is not a best.json of this optimizer", path.display()))?;
        Ok(best)
    }

    /// The parameter values, by FMU variable name (an error names a value that is not a finite number).
    pub fn parameter_values(&self) -> Result<Vec<(String, f64)>> {
        self.parameters
            .iter()
            .map(|(k, v)| {
                let x = v
                    .as_f64()
                    .filter(|x| x.is_finite())
                    .with_context(|| format!("field parameters.{k}: {v} is not a finite number"))?;
                Ok((k.clone(), x))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    //! Hostile and mistaken best.json files (issue 25), as `simulate --params` and `replay` read them.

    use super::*;
    use serde_json::{Value, json};

    fn best() -> Value {
        json!({
            "method": "repair",
            "run": 1,
            "seed": 0,
            "fitness": 0.2,
            "parameters": {"muFL": 900.0, "omega_sw": 6.0},
            "metrics": {"velocity": 0.05, "vibration": 0.3, "wsm": 40.0, "static_margin": 2.0,
                        "fitness": 0.2, "fell": false},
            "fmu": "cpg.fmu",
            "engine": "tree"
        })
    }

    fn read_error(text: &[u8]) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("best.json");
        std::fs::write(&path, text).unwrap();
        let e = format!("{:#}", BestGait::read(&path).unwrap_err());
        assert!(e.contains("best.json"), "names the file: {e}");
        e
    }

    #[test]
    fn a_best_json_reads() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("best.json");
        std::fs::write(&path, best().to_string()).unwrap();
        let b = BestGait::read(&path).unwrap();
        assert_eq!(
            b.parameter_values().unwrap(),
            vec![("muFL".to_string(), 900.0), ("omega_sw".to_string(), 6.0)]
        );
    }

    #[test]
    fn a_parameter_that_is_no_finite_number_is_refused_naming_it() {
        for bad in [Value::Null, json!("900"), json!([1])] {
            let mut b = best();
            b["parameters"]["muFL"] = bad.clone();
            let e = read_error(b.to_string().as_bytes());
            assert!(
                e.contains("field parameters.muFL") && e.contains("is not a finite number"),
                "{bad}: {e}"
            );
        }
        let text = best().to_string().replace("900.0", "NaN");
        let e = read_error(text.as_bytes());
        assert!(e.contains("field parameters.muFL"), "{e}");
    }

    #[test]
    fn fields_of_the_wrong_type_or_missing_are_named() {
        let mut b = best();
        b["engine"] = json!("warp");
        let e = read_error(b.to_string().as_bytes());
        assert!(
            e.contains("field engine") && e.contains("expected \"tree\" or \"rapier\""),
            "{e}"
        );
        let mut b = best();
        b["metrics"]["fell"] = json!(0);
        let e = read_error(b.to_string().as_bytes());
        assert!(e.contains("field metrics.fell"), "{e}");
        let mut b = best();
        b.as_object_mut().unwrap().remove("fitness");
        let e = read_error(b.to_string().as_bytes());
        assert!(e.contains("missing field `fitness`"), "{e}");
    }

    #[test]
    fn a_best_json_larger_than_the_optimizer_writes_is_refused() {
        let mut text = best().to_string().into_bytes();
        text.resize(BEST_JSON_LIMIT as usize + 1, b' ');
        let e = read_error(&text);
        assert!(e.contains("more than a best.json can be"), "{e}");
    }
}
