//! How long an evaluation simulates: `--duration`, else an SSP system's DefaultExperiment, else
//! [`DEFAULT_DURATION`]; and where the value came from ([`DurationSource`]), which the summary says.

use std::path::Path;

use anyhow::{Context, Result, bail};
use fmi_import::ssp::Ssp;
use serde::{Deserialize, Serialize};

/// Where a session's or a simulation's duration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DurationSource {
    /// `--duration`.
    Option,
    /// The program's default (12 s).
    ProgramDefault,
    /// The `DefaultExperiment` of the SSP system's `SystemStructure.ssd` (stopTime - startTime).
    SystemDefaultExperiment,
}

impl DurationSource {
    /// For people, after the duration: "(--duration)", "(the SSD's DefaultExperiment)".
    pub fn text(self) -> &'static str {
        match self {
            DurationSource::Option => "--duration",
            DurationSource::ProgramDefault => "the default",
            DurationSource::SystemDefaultExperiment => "the SSD's DefaultExperiment",
        }
    }
}

/// The duration when neither `--duration` nor an SSP system's DefaultExperiment gives one (s).
pub const DEFAULT_DURATION: f64 = 12.0;

/// Checks a duration: a positive number of seconds, at least one sensor period (the metrics need two
/// samples).
pub fn check_duration(duration: f64) -> Result<()> {
    let period = plant::metrics::MetricsConfig::default().sample_interval;
    if !(duration.is_finite() && duration > 0.0) {
        bail!("--duration must be a positive number of seconds, got {duration}");
    }
    if duration < period {
        bail!(
            "--duration {duration} s is shorter than one sensor period ({period} s): the metrics compare samples taken every {period} s, so give at least --duration {period}"
        );
    }
    Ok(())
}

/// The simulated time an SSP system's `SystemStructure.ssd` asks for: its DefaultExperiment's stopTime -
/// startTime (startTime 0 when absent), `None` without a stopTime. The SSD reader has refused a start
/// after the stop. The difference is rounded to the nanosecond, so that the decimal times of the file give
/// the decimal duration they mean (1.6 - 1 is 0.6, not 0.6000000000000001).
pub fn system_duration(ssp: &Ssp) -> Option<f64> {
    ssp.default_stop_time()
        .map(|stop| ((stop - ssp.default_start_time()) * 1e9).round() / 1e9)
}

/// The duration of a command or a new session: `given` (`--duration`) if any; else, with an SSP system
/// `ssp` (opened here to read its SSD), its DefaultExperiment's ([`system_duration`]); else
/// [`DEFAULT_DURATION`]. Checked with [`check_duration`]; an SSD's duration that fails the check is
/// refused naming the file.
pub fn choose_duration(given: Option<f64>, ssp: Option<&Path>) -> Result<(f64, DurationSource)> {
    if let Some(d) = given {
        check_duration(d)?;
        return Ok((d, DurationSource::Option));
    }
    let Some(path) = ssp else {
        return Ok((DEFAULT_DURATION, DurationSource::ProgramDefault));
    };
    if !path.exists() {
        bail!(
            "{} does not exist: `cargo xtask fmu` writes the crawl system to target/fmu/crawl.ssp",
            path.display()
        );
    }
    let system = Ssp::open(path).with_context(|| format!("opening {}", path.display()))?;
    match system_duration(&system) {
        None => Ok((DEFAULT_DURATION, DurationSource::ProgramDefault)),
        Some(d) => {
            check_duration(d).with_context(|| {
                format!(
                    "{}: the DefaultExperiment of its SystemStructure.ssd (stopTime - startTime = {d} s) \
                     cannot be the duration; give one with --duration",
                    path.display()
                )
            })?;
            Ok((d, DurationSource::SystemDefaultExperiment))
        }
    }
}
