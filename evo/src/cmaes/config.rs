//! CMA-ES settings.

use serde::{Deserialize, Serialize};

use super::Tolerances;
use crate::ConstraintHandling;
use crate::OptimizerError;

/// How a run that has converged (or stalled) is followed by another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Restarts {
    /// One run only.
    None,
    /// IPOP-CMA-ES (Auger & Hansen 2005): every restart doubles the population, from a new random mean.
    Ipop,
    /// BIPOP-CMA-ES (Hansen 2009): restarts alternate between the IPOP regime of growing populations and
    /// runs with a small population and a small step size, such that both regimes spend about the same
    /// number of evaluations (pycma's `bipop=True`).
    Bipop,
}

/// All CMA-ES settings. [`CmaesConfig::default`] gives Hansen's defaults; when deserialized, missing fields
/// take their default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CmaesConfig {
    /// Population size lambda of the first run; `None` means `4 + floor(3 ln n)` (9 for n = 7). Default `None`.
    pub population: Option<usize>,
    /// Initial step size as a fraction of each variable's bound range (the genotype is scaled by the ranges,
    /// so this is one number for all variables). Default 0.25 (pycma's advice: about a quarter of the
    /// domain).
    pub sigma0: f64,
    /// Mean of the first run (inside the bounds); `None` draws it uniformly in the box. Restarts always draw
    /// a new uniformly random mean. Default `None`.
    pub initial_mean: Option<Vec<f64>>,
    /// Active CMA: the worst half of the population gets negative weights in the covariance update. Default
    /// `true` (pycma's `CMA_active`).
    pub active: bool,
    /// Restart scheme. Default [`Restarts::Bipop`].
    pub restarts: Restarts,
    /// Restarts in the large-population regime after the first run (pycma's `restarts`; BIPOP's small
    /// runs do not count). Default 9.
    pub max_restarts: usize,
    /// Budget: the run stops once this many objective evaluations have been made (the last generation is
    /// cut to fit). `None`: no budget. Default `None`.
    pub max_evaluations: Option<u64>,
    /// Stops as soon as a feasible objective value at or below this is found. Default `None`.
    pub target: Option<f64>,
    /// Per-coordinate standard deviation limit as a fraction of the bound range (pycma's
    /// `maxstd_boundrange`). Default 1/3.
    pub max_std: f64,
    /// How the problem's inequality constraints are handled. Default [`ConstraintHandling::Tournament`]: Deb's
    /// rules in the ranking (infeasible samples are not evaluated and rank after all feasible ones by their
    /// violation). [`ConstraintHandling::Repair`]: infeasible samples are repaired, evaluated, and their
    /// repaired point is fed back as the sampled step (clipped in Mahalanobis length, Hansen 2011's injection).
    pub method: ConstraintHandling,
    /// Termination criteria of each run.
    pub tolerances: Tolerances,
    /// Seed of the random number generator. Default 0.
    pub seed: u64,
    /// Index of the independent run: runs with the same seed and different `run` use independent random
    /// streams. Default 0.
    pub run: u64,
}

impl Default for CmaesConfig {
    fn default() -> Self {
        Self {
            population: None,
            sigma0: 0.25,
            initial_mean: None,
            active: true,
            restarts: Restarts::Bipop,
            max_restarts: 9,
            max_evaluations: None,
            target: None,
            max_std: 1.0 / 3.0,
            method: ConstraintHandling::Tournament,
            tolerances: Tolerances::default(),
            seed: 0,
            run: 0,
        }
    }
}

fn positive(field: &'static str, value: f64, what: &str) -> Result<(), OptimizerError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(OptimizerError::InvalidConfig {
            field,
            reason: format!("{value} is not usable; give a finite value > 0 ({what})"),
        })
    }
}

impl CmaesConfig {
    /// Checks every setting; the error names the first bad one and what is accepted.
    pub fn validate(&self) -> Result<(), OptimizerError> {
        if let Some(lambda) = self.population
            && lambda < 2
        {
            return Err(OptimizerError::InvalidConfig {
                field: "population",
                reason: format!(
                    "{lambda} is too small; CMA-ES needs at least 2 samples per generation (leave it unset for 4 + 3 ln n)"
                ),
            });
        }
        positive(
            "sigma0",
            self.sigma0,
            "a fraction of the bound range, typically 0.1 to 0.5",
        )?;
        if self.max_std.is_nan() || self.max_std <= 0.0 {
            return Err(OptimizerError::InvalidConfig {
                field: "max_std",
                reason: format!(
                    "{} is not usable; give a fraction of the bound range > 0 (inf for no limit)",
                    self.max_std
                ),
            });
        }
        if self.max_evaluations == Some(0) {
            return Err(OptimizerError::InvalidConfig {
                field: "max_evaluations",
                reason: "a budget of 0 evaluations leaves nothing to do; give at least 1".into(),
            });
        }
        if self.target.is_some_and(f64::is_nan) {
            return Err(OptimizerError::InvalidConfig {
                field: "target",
                reason: "NaN is not a target; give a number or leave it unset".into(),
            });
        }
        let t = &self.tolerances;
        for (field, value) in [
            ("tolerances.fun", t.fun),
            ("tolerances.fun_hist", t.fun_hist),
            ("tolerances.x", t.x),
            ("tolerances.fac_up_x", t.fac_up_x),
            ("tolerances.up_sigma", t.up_sigma),
            ("tolerances.condition_cov", t.condition_cov),
        ] {
            if value.is_nan() || value < 0.0 {
                return Err(OptimizerError::InvalidConfig {
                    field,
                    reason: format!("{value} is not a tolerance; give a value >= 0"),
                });
            }
        }
        Ok(())
    }
}
