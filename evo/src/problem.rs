//! What every optimizer of this crate works on: the search space and its cheap constraints ([`Problem`]) and
//! the expensive objective ([`Evaluator`]), with the two ways one of them can fail for one chromosome.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The search space and its constraints: cheap, analytical, no simulation.
pub trait Problem: Sync {
    /// `(lower, upper)` bounds of every variable; the length is the number of variables.
    fn bounds(&self) -> &[(f64, f64)];
    /// Number of inequality constraints.
    fn n_constraints(&self) -> usize;
    /// Writes `g_j(x)` into `g` (length [`Problem::n_constraints`]); `g_j(x) <= 0` means satisfied. Values should
    /// be normalized so that no constraint dominates the total violation by its units.
    fn constraints(&self, x: &[f64], g: &mut [f64]);
    /// Moves an infeasible `x` to a feasible one (used by [`ConstraintHandling::Repair`], which calls it only for
    /// infeasible chromosomes, then clamps the result to the bounds and checks that it is feasible);
    /// `Err(RepairError::Unsupported)` if the problem has no repair.
    fn repair(&self, x: &mut [f64]) -> Result<(), RepairError>;
}

/// The expensive objective (minimized).
///
/// The GA hands it a whole batch so an implementation can spread it over threads (rayon) or machines. Only
/// chromosomes that satisfy every constraint are ever passed in. It must return one result per chromosome, in
/// order; the result must not depend on the order or grouping of evaluation if runs are to be reproducible.
pub trait Evaluator: Sync {
    /// Evaluates every chromosome of `batch`; an `Err` (or a non-finite value) marks that chromosome as failed.
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>>;
}

/// Several expensive objectives at once (all minimized), for multi-objective optimizers such as
/// [`Nsga2`](crate::nsga2::Nsga2).
///
/// As with [`Evaluator`], only feasible chromosomes are passed in, one result per chromosome is returned, in
/// order, and a result must not depend on the order or grouping of evaluation.
pub trait MultiEvaluator: Sync {
    /// Number of objectives; every successful result holds exactly this many values.
    fn n_objectives(&self) -> usize;
    /// Evaluates every chromosome of `batch`; an `Err` (or a non-finite value) marks that chromosome as failed.
    fn evaluate_objectives(&self, batch: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalError>>;
}

/// Sum of positive constraint values `sum_j max(0, g_j)`.
pub fn total_violation(g: &[f64]) -> f64 {
    g.iter().map(|&v| v.max(0.0)).sum()
}

/// Why [`Problem::repair`](crate::Problem::repair) could not move a chromosome into the feasible region.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RepairError {
    /// The problem has no repair procedure.
    #[error(
        "this problem has no repair procedure; use the Tournament constraint handling method instead of Repair"
    )]
    Unsupported,
    /// The repair procedure exists but failed for this chromosome.
    #[error("repair failed: {0}")]
    Failed(String),
}

/// Why one objective evaluation failed (for example, a simulation that diverged).
///
/// A failed evaluation does not stop the GA: the chromosome is ranked below every other one and the message is
/// reported with the generation's statistics (e.g. [`GenerationStats::failures`](crate::ga::GenerationStats::failures)).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{message}")]
pub struct EvalError {
    /// Human-readable reason, e.g. "simulation produced NaN at t = 3.2 s".
    pub message: String,
}

impl EvalError {
    /// An evaluation error with the given message.
    pub fn new(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
        }
    }
}

/// One failed objective evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalFailure {
    /// The chromosome whose evaluation failed.
    pub x: Vec<f64>,
    /// The evaluator's message (or "objective is not finite (NaN)" for a non-finite value).
    pub message: String,
}

/// How infeasible chromosomes are handled (by the GA, CMA-ES and NSGA-II alike). Ordered as declared (repair
/// before tournament), which is also the order of their names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum ConstraintHandling {
    /// Every infeasible new chromosome is moved into the feasible region by [`Problem::repair`] and then
    /// evaluated like any other.
    Repair,
    /// Deb's (2000) rules: infeasible chromosomes are never evaluated; they rank after every feasible one, by
    /// their total violation ([`deb_compare`](crate::deb_compare)). The GA's tournaments compete through
    /// `F(x) = f_max + sum_j max(0, g_j(x))` (see [`penalized_fitness`](crate::ga::penalized_fitness)), which
    /// picks the same winners.
    Tournament,
}

impl ConstraintHandling {
    /// Both methods in the paper's order (tournament first, as in its tables and figure).
    pub const ALL: [ConstraintHandling; 2] =
        [ConstraintHandling::Tournament, ConstraintHandling::Repair];

    /// Lower-case name, as on a command line and in result files: `tournament`, `repair`.
    pub fn name(self) -> &'static str {
        match self {
            ConstraintHandling::Tournament => "tournament",
            ConstraintHandling::Repair => "repair",
        }
    }

    /// The method of a lower-case name ([`ConstraintHandling::name`]).
    pub fn from_name(name: &str) -> Option<ConstraintHandling> {
        ConstraintHandling::ALL
            .into_iter()
            .find(|m| m.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_have_their_file_names_and_the_papers_order() {
        assert_eq!(
            ConstraintHandling::ALL.map(ConstraintHandling::name),
            ["tournament", "repair"]
        );
        for m in ConstraintHandling::ALL {
            assert_eq!(ConstraintHandling::from_name(m.name()), Some(m));
        }
        assert_eq!(ConstraintHandling::from_name("Tournament"), None);
        assert!(ConstraintHandling::Repair < ConstraintHandling::Tournament);
    }
}
