//! The error every optimizer of the crate stops with: invalid settings, a broken problem definition, an evaluator
//! that breaks its contract, or a checkpoint that does not fit.

use thiserror::Error;

use crate::RepairError;

/// Errors that stop an optimizer (the GA, CMA-ES, NSGA-II): invalid settings, a broken problem definition, an
/// evaluator that breaks its contract, or a checkpoint that does not fit.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimizerError {
    /// A setting (of [`GaConfig`](crate::ga::GaConfig), [`CmaesConfig`](crate::cmaes::CmaesConfig) or
    /// [`Nsga2Config`](crate::nsga2::Nsga2Config)) has an unusable value.
    #[error("invalid optimizer setting `{field}`: {reason}")]
    InvalidConfig {
        /// Name of the setting.
        field: &'static str,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// The problem has no variables.
    #[error(
        "the problem has no variables: Problem::bounds() must return at least one (lower, upper) pair"
    )]
    NoVariables,
    /// A variable's bounds are not finite or are reversed.
    #[error(
        "variable {index} has bounds ({lower}, {upper}): bounds must be finite with lower <= upper; fix Problem::bounds()"
    )]
    InvalidBounds {
        /// Index of the variable.
        index: usize,
        /// Lower bound given.
        lower: f64,
        /// Upper bound given.
        upper: f64,
    },
    /// An initial chromosome has the wrong number of genes or a non-finite gene.
    #[error(
        "initial chromosome {index} is unusable: {reason}; give {expected} finite values, one per problem variable"
    )]
    InvalidInitial {
        /// Index of the chromosome in the given list.
        index: usize,
        /// Number of variables of the problem.
        expected: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// More initial chromosomes than the population holds.
    #[error(
        "{given} initial chromosomes were given but the population holds only {population}; give fewer"
    )]
    TooManyInitial {
        /// Number given.
        given: usize,
        /// Population size.
        population: usize,
    },
    /// A constraint function returned NaN or an infinity.
    #[error(
        "constraint {constraint} is not finite ({value}) at x = {x:?}; Problem::constraints must return finite values"
    )]
    NonFiniteConstraint {
        /// Index of the constraint.
        constraint: usize,
        /// The value returned.
        value: f64,
        /// The chromosome.
        x: Vec<f64>,
    },
    /// The Repair method was chosen but the problem cannot repair.
    #[error("constraint handling method Repair: {source}")]
    Repair {
        /// The problem's reason.
        #[from]
        source: RepairError,
    },
    /// Problem::repair returned Ok but the chromosome is still infeasible.
    #[error(
        "Problem::repair returned a chromosome that is still infeasible (total violation {violation:e}) at x = {x:?}; the repair procedure must reach g_j(x) <= 0 for all j inside the bounds"
    )]
    RepairLeftInfeasible {
        /// Total violation after repair and bound projection.
        violation: f64,
        /// The repaired chromosome.
        x: Vec<f64>,
    },
    /// The evaluator returned a different number of results than chromosomes it was given.
    #[error(
        "the evaluator returned {got} results for a batch of {expected} chromosomes; it must return one per chromosome, in order"
    )]
    EvaluatorLength {
        /// Batch size.
        expected: usize,
        /// Number of results returned.
        got: usize,
    },
    /// A checkpoint does not belong to this configuration or problem.
    #[error(
        "the checkpoint does not fit this run: {reason}; resume with the settings the checkpoint was written with"
    )]
    StateMismatch {
        /// What differs.
        reason: String,
    },
    /// The optimization has already ended; nothing is left to do.
    #[error(
        "the optimization has already finished ({reason}); to continue it, resume with a larger budget, more restarts or a lower target"
    )]
    Finished {
        /// Why it ended.
        reason: String,
    },
    /// A multi-objective evaluator returned a result with the wrong number of objectives.
    #[error(
        "the evaluator returned {got} objective values for a chromosome, but it declares {expected}; it must return one value per objective"
    )]
    ObjectiveCount {
        /// Number of objectives declared.
        expected: usize,
        /// Number of values returned.
        got: usize,
    },
}
