//! Checks every optimizer of the crate makes of its settings, of the problem and of the evaluator's answers.

use std::fmt::Debug;

use rand::Rng;

use crate::{
    EvalFailure, Evaluator, Individual, Objective, OptimizerError, Problem, total_violation,
};

/// `Ok` if `value` is a probability in [0, 1]; else an [`OptimizerError::InvalidConfig`] naming `field`.
fn probability(field: &'static str, value: f64) -> Result<(), OptimizerError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(OptimizerError::InvalidConfig {
            field,
            reason: format!("{value} is not a probability; give a value in [0, 1]"),
        })
    }
}

/// `Ok` if `value` is a usable SBX or polynomial-mutation distribution index (finite, >= 0).
fn distribution_index(field: &'static str, value: f64) -> Result<(), OptimizerError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(OptimizerError::InvalidConfig {
            field,
            reason: format!(
                "{value} is not a distribution index; give a finite value >= 0 (typically 2 to 100)"
            ),
        })
    }
}

/// `Ok` if a generational optimizer's population (at least 2, for tournaments) and number of generations (at
/// least 1) are usable.
pub(crate) fn population_and_generations(
    population: usize,
    generations: usize,
) -> Result<(), OptimizerError> {
    if population < 2 {
        return Err(OptimizerError::InvalidConfig {
            field: "population",
            reason: format!("{population} is too small; a tournament needs at least 2 individuals"),
        });
    }
    if generations < 1 {
        return Err(OptimizerError::InvalidConfig {
            field: "generations",
            reason: "0 generations would not even evaluate the initial population; give at least 1"
                .into(),
        });
    }
    Ok(())
}

/// `Ok` if SBX's and polynomial mutation's settings are usable (probabilities in [0, 1], distribution indices
/// finite and >= 0).
pub(crate) fn variation_settings(
    crossover_prob: f64,
    crossover_var_prob: f64,
    mutation_prob: Option<f64>,
    eta_c: f64,
    eta_m: f64,
) -> Result<(), OptimizerError> {
    probability("crossover_prob", crossover_prob)?;
    probability("crossover_var_prob", crossover_var_prob)?;
    if let Some(p) = mutation_prob {
        probability("mutation_prob", p)?;
    }
    distribution_index("eta_c", eta_c)?;
    distribution_index("eta_m", eta_m)
}

/// `Ok` if a checkpoint's settings `recorded` equal `comparable` (the given settings `given` with the fields a
/// resume may change copied from the checkpoint).
pub(crate) fn same_settings<T: PartialEq + Debug>(
    comparable: &T,
    recorded: &T,
    given: &T,
) -> Result<(), OptimizerError> {
    if comparable == recorded {
        Ok(())
    } else {
        Err(OptimizerError::StateMismatch {
            reason: format!(
                "the checkpoint was written with {recorded:?} but the run was given {given:?}"
            ),
        })
    }
}

/// A point drawn uniformly in the box (one draw per variable, in order), clamped against rounding.
pub(crate) fn uniform_in_box<R: Rng + ?Sized>(bounds: &[(f64, f64)], rng: &mut R) -> Vec<f64> {
    let mut x: Vec<f64> = bounds
        .iter()
        .map(|&(lower, upper)| lower + rng.random::<f64>() * (upper - lower))
        .collect();
    crate::ga::clamp_to_bounds(&mut x, bounds);
    x
}

/// `Ok` if there is at least one variable and every `(lower, upper)` pair is finite with `lower <= upper`.
pub(crate) fn check_bounds(bounds: &[(f64, f64)]) -> Result<(), OptimizerError> {
    if bounds.is_empty() {
        return Err(OptimizerError::NoVariables);
    }
    for (index, &(lower, upper)) in bounds.iter().enumerate() {
        if !(lower.is_finite() && upper.is_finite() && lower <= upper) {
            return Err(OptimizerError::InvalidBounds {
                index,
                lower,
                upper,
            });
        }
    }
    Ok(())
}

/// The given initial chromosomes clamped to the bounds, after checking that each has one finite value per
/// variable (the error names the first bad one by its index).
pub(crate) fn checked_initial(
    chromosomes: Vec<Vec<f64>>,
    bounds: &[(f64, f64)],
) -> Result<Vec<Vec<f64>>, OptimizerError> {
    let mut initial = Vec::with_capacity(chromosomes.len());
    for (index, mut x) in chromosomes.into_iter().enumerate() {
        let reason = if x.len() != bounds.len() {
            Some(format!("it has {} values", x.len()))
        } else {
            x.iter()
                .find(|v| !v.is_finite())
                .map(|bad| format!("it contains {bad}"))
        };
        if let Some(reason) = reason {
            return Err(OptimizerError::InvalidInitial {
                index,
                expected: bounds.len(),
                reason,
            });
        }
        crate::ga::clamp_to_bounds(&mut x, bounds);
        initial.push(x);
    }
    Ok(initial)
}

/// Total violation of `x` (`g` is scratch space of length [`Problem::n_constraints`]), after checking that the
/// problem returned finite constraint values.
pub(crate) fn checked_violation<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    g: &mut [f64],
) -> Result<f64, OptimizerError> {
    g.iter_mut().for_each(|v| *v = 0.0);
    problem.constraints(x, g);
    if let Some((constraint, &value)) = g.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(OptimizerError::NonFiniteConstraint {
            constraint,
            value,
            x: x.to_vec(),
        });
    }
    Ok(total_violation(g))
}

/// `Ok` if the evaluator answered a batch of `expected` chromosomes with `got` results.
pub(crate) fn evaluator_length(expected: usize, got: usize) -> Result<(), OptimizerError> {
    if expected == got {
        Ok(())
    } else {
        Err(OptimizerError::EvaluatorLength { expected, got })
    }
}

/// Evaluates the members `which` (indices into `members`) in one batch and sets their objective: the value, or
/// [`Objective::Failed`] for an error or a non-finite value. Returns the failures, in batch order.
pub(crate) fn evaluate_members<E: Evaluator + ?Sized>(
    evaluator: &E,
    members: &mut [Individual],
    which: &[usize],
) -> Result<Vec<EvalFailure>, OptimizerError> {
    let batch: Vec<Vec<f64>> = which.iter().map(|&i| members[i].x.clone()).collect();
    let results = evaluator.evaluate(&batch);
    evaluator_length(batch.len(), results.len())?;
    let mut failures = Vec::new();
    for (&i, result) in which.iter().zip(results) {
        let member = &mut members[i];
        member.objective = match result {
            Ok(f) if f.is_finite() => Objective::Value(f),
            Ok(f) => {
                failures.push(EvalFailure {
                    x: member.x.clone(),
                    message: format!("objective is not finite ({f})"),
                });
                Objective::Failed
            }
            Err(e) => {
                failures.push(EvalFailure {
                    x: member.x.clone(),
                    message: e.message,
                });
                Objective::Failed
            }
        };
    }
    Ok(failures)
}

/// Serde for an `f64` that may be infinite or NaN (JSON has no such numbers): finite values as numbers, the
/// others as the strings "inf", "-inf" and "nan". Use with `#[serde(with = "crate::checks::non_finite")]`.
pub(crate) mod non_finite {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `value` as a number, or as "inf", "-inf" or "nan".
    pub fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        if value.is_finite() {
            serializer.serialize_f64(*value)
        } else if value.is_nan() {
            serializer.serialize_str("nan")
        } else if *value > 0.0 {
            serializer.serialize_str("inf")
        } else {
            serializer.serialize_str("-inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum NumberOrWord {
        Number(f64),
        Word(String),
    }

    /// Reads a number, or "inf", "-inf" or "nan".
    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        match NumberOrWord::deserialize(deserializer)? {
            NumberOrWord::Number(v) => Ok(v),
            NumberOrWord::Word(w) => match w.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                other => Err(serde::de::Error::custom(format!(
                    "`{other}` is not a number; expected a number, \"inf\", \"-inf\" or \"nan\""
                ))),
            },
        }
    }
}
