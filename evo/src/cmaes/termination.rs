//! When one CMA-ES run has converged or stalled and should end (so that a restart can begin): pycma's
//! termination criteria with its default tolerances, evaluated after every update.

use serde::{Deserialize, Serialize};

use super::Distribution;

/// Why a run ended. Several can hold at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StopReason {
    /// The run's iteration limit (pycma's `maxiter`).
    MaxIterations,
    /// The fitness values of the population and of the recent best are all within `tolfun`.
    TolFun,
    /// The recent best fitness values are all within `tolfunhist`.
    TolFunHist,
    /// Every coordinate's standard deviation and `sigma p_c` are below `tolx`.
    TolX,
    /// Some coordinate's standard deviation grew by more than `tolfacupx` over the initial step size.
    TolFacUpX,
    /// `sigma / max(D)` grew by more than `tolupsigma` over the initial step size.
    TolUpSigma,
    /// The condition number of C exceeds `tolconditioncov`.
    ConditionCov,
    /// Adding 0.1 standard deviations along a principal axis leaves the mean unchanged.
    NoEffectAxis,
    /// Adding 0.2 standard deviations in a coordinate leaves the mean unchanged.
    NoEffectCoord,
    /// Neither the best nor the median fitness improved over the stagnation period.
    Stagnation,
    /// The best and the 75th-percentile member have the same fitness for more than `tolflatfitness`
    /// iterations.
    FlatFitness,
    /// The covariance matrix stopped being positive definite or finite (numerical breakdown).
    NotPositiveDefinite,
}

impl StopReason {
    /// pycma's name of the criterion (`es.stop()` keys).
    pub fn name(self) -> &'static str {
        match self {
            StopReason::MaxIterations => "maxiter",
            StopReason::TolFun => "tolfun",
            StopReason::TolFunHist => "tolfunhist",
            StopReason::TolX => "tolx",
            StopReason::TolFacUpX => "tolfacupx",
            StopReason::TolUpSigma => "tolupsigma",
            StopReason::ConditionCov => "tolconditioncov",
            StopReason::NoEffectAxis => "noeffectaxis",
            StopReason::NoEffectCoord => "noeffectcoord",
            StopReason::Stagnation => "tolstagnation",
            StopReason::FlatFitness => "tolflatfitness",
            StopReason::NotPositiveDefinite => "notpositivedefinite",
        }
    }
}

/// Termination tolerances of one run (pycma's defaults; `tolx` is in genotype units, fractions of the bound
/// range, so 1e-12 stands for pycma's absolute 1e-11 on a range of 10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Tolerances {
    /// `tolfun`. Default 1e-11.
    pub fun: f64,
    /// `tolfunhist`. Default 1e-12.
    pub fun_hist: f64,
    /// `tolx`, relative to the bound range. Default 1e-12.
    pub x: f64,
    /// `tolfacupx`. Default 1e3.
    pub fac_up_x: f64,
    /// `tolupsigma`. Default 1e20.
    pub up_sigma: f64,
    /// `tolconditioncov`. Default 1e14.
    pub condition_cov: f64,
    /// `tolflatfitness`: iterations with flat fitness tolerated. Default 1.
    pub flat_fitness: usize,
    /// `tolstagnation` in iterations; `None` means pycma's `100 + 100 n^1.5 / lambda`. Default `None`.
    pub stagnation: Option<usize>,
    /// Iterations per run (`maxiter`); `None` means pycma's `100 + 150 (n + 3)^2 / sqrt(lambda)` with the first
    /// run's population (kept for the large runs of IPOP and BIPOP, as pycma does). Default `None`.
    pub max_iterations: Option<usize>,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            fun: 1e-11,
            fun_hist: 1e-12,
            x: 1e-12,
            fac_up_x: 1e3,
            up_sigma: 1e20,
            condition_cov: 1e14,
            flat_fitness: 1,
            stagnation: None,
            max_iterations: None,
        }
    }
}

/// Longest history of best and median fitness kept for the stagnation test (pycma's 2e4 entries).
const STAGNATION_HISTORY: usize = 20_000;

/// The fitness histories of one run that the termination tests read. Fitness here is Deb's penalized
/// fitness `F(x)` of the ranked members (their objective if feasible).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Best fitness of the most recent iterations, newest first (`10 + 30 n / lambda` of them).
    pub recent_best: Vec<f64>,
    /// Best fitness of every fifth iteration, newest first.
    pub best_history: Vec<f64>,
    /// Median fitness of every fifth iteration, newest first.
    pub median_history: Vec<f64>,
    /// Consecutive iterations with flat fitness.
    pub flat_iterations: usize,
    /// Best fitness of this run so far.
    pub best: Option<f64>,
    /// Evaluations of this run when its best was found.
    pub best_at_evaluations: u64,
}

/// What the termination tests need to know about one iteration.
pub struct Iteration<'a> {
    /// Penalized fitness of the ranked members that have one, best first.
    pub fitness: &'a [f64],
    /// True when the best and the member at 75 % of the ranking compare equal.
    pub flat: bool,
    /// Evaluations made in this run so far.
    pub evaluations: u64,
}

impl Progress {
    /// Records one iteration (after `distribution.iteration` was advanced).
    pub fn record(&mut self, distribution: &Distribution, lambda: usize, it: &Iteration) {
        let n = distribution.dimension() as f64;
        if it.flat {
            self.flat_iterations += 1;
        } else {
            self.flat_iterations = 0;
        }
        let Some(&best) = it.fitness.first() else {
            return;
        };
        if self.best.is_none_or(|b| best < b) {
            self.best = Some(best);
            self.best_at_evaluations = it.evaluations;
        }
        self.recent_best.insert(0, best);
        let recent_len = (10.0 + 30.0 * n / lambda as f64).floor() as usize;
        self.recent_best.truncate(recent_len.max(1));
        if distribution.iteration.is_multiple_of(5) {
            self.best_history.insert(0, best);
            self.median_history.insert(0, median(it.fitness));
            self.best_history.truncate(STAGNATION_HISTORY);
            self.median_history.truncate(STAGNATION_HISTORY);
        }
    }

    /// Every criterion that holds after this iteration (empty: the run goes on).
    pub fn check(
        &self,
        d: &Distribution,
        lambda: usize,
        max_iterations: f64,
        tol: &Tolerances,
        it: &Iteration,
    ) -> Vec<StopReason> {
        let n = d.dimension();
        let mut stop = Vec::new();
        let mut add = |holds: bool, reason| {
            if holds {
                stop.push(reason);
            }
        };
        add(
            d.iteration as f64 >= max_iterations,
            StopReason::MaxIterations,
        );
        let stds = d.coordinate_stds();
        add(
            stds.iter().any(|&s| s > d.sigma0 * tol.fac_up_x),
            StopReason::TolFacUpX,
        );
        add(
            stds.iter().all(|&s| s < tol.x)
                && d.path_c.iter().all(|&p| (d.sigma * p).abs() < tol.x),
            StopReason::TolX,
        );
        let history_range = range(&self.recent_best);
        add(
            it.fitness.len() >= 2 && range(it.fitness) < tol.fun && history_range < tol.fun,
            StopReason::TolFun,
        );
        add(
            self.recent_best.len() > 9 && history_range < tol.fun_hist,
            StopReason::TolFunHist,
        );
        add(self.stagnated(d, lambda, tol, it), StopReason::Stagnation);
        let max_axis = d.axis_lengths.iter().copied().fold(0.0, f64::max);
        add(
            d.sigma / max_axis > d.sigma0 * tol.up_sigma,
            StopReason::TolUpSigma,
        );
        add(
            d.mean.iter().zip(&stds).any(|(&m, &s)| m == m + 0.2 * s),
            StopReason::NoEffectCoord,
        );
        let axis = d.iteration % n;
        add(
            (0..n).all(|i| {
                let shift = 0.1 * d.sigma * d.axis_lengths[axis] * d.eigenvectors[i * n + axis];
                d.mean[i] == d.mean[i] + shift
            }),
            StopReason::NoEffectAxis,
        );
        add(d.condition() > tol.condition_cov, StopReason::ConditionCov);
        add(
            self.flat_iterations > tol.flat_fitness,
            StopReason::FlatFitness,
        );
        stop
    }

    /// pycma's `tolstagnation`: after enough iterations, and with this run's best found more than half a
    /// stagnation period ago, the median of the newest `l` best (and median) values is not better than the
    /// median of the `l` before them.
    fn stagnated(&self, d: &Distribution, lambda: usize, tol: &Tolerances, it: &Iteration) -> bool {
        let nf = d.dimension() as f64;
        let lambda_f = lambda as f64;
        let period = tol
            .stagnation
            .map_or(100.0 + 100.0 * nf.powf(1.5) / lambda_f, |s| s as f64)
            .floor();
        let len = self.best_history.len();
        let l = (period / 10.0).max(len as f64 / 10.0);
        let iterations = d.iteration as f64;
        if l > iterations {
            return false;
        }
        let l = l as usize;
        let since_best = it.evaluations.saturating_sub(self.best_at_evaluations) as f64 / lambda_f;
        iterations > nf * (5.0 + 100.0 / lambda_f)
            && since_best > period / 2.0
            && len > 100
            && 2 * l < len
            && median(&self.median_history[..l]) >= median(&self.median_history[l..2 * l])
            && median(&self.best_history[..l]) >= median(&self.best_history[l..2 * l])
    }
}

/// Largest minus smallest value (infinite when empty).
fn range(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::INFINITY;
    }
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    hi - lo
}

/// Median of values (sorted or not).
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let i = v.len() / 2;
    if v.is_empty() {
        f64::NAN
    } else if v.len() % 2 == 1 {
        v[i]
    } else {
        0.5 * (v[i - 1] + v[i])
    }
}
