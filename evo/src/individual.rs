//! Members of a population and Deb's (2000) constraint-domination rules, shared by every optimizer of the crate.

use std::cmp::Ordering;

use serde::{Deserialize, Serialize};

/// What is known about a chromosome's objective.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Objective {
    /// The evaluator returned this finite objective value (minimized).
    Value(f64),
    /// Not evaluated because the chromosome is infeasible (Tournament method).
    NotEvaluated,
    /// The evaluator returned an error or a non-finite value. Such a chromosome ranks below every other one.
    Failed,
}

/// One member of a population.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// The chromosome (one gene per problem variable, inside the bounds).
    pub x: Vec<f64>,
    /// Total constraint violation `sum_j max(0, g_j(x))`; 0 means feasible.
    pub violation: f64,
    /// The objective, if evaluated.
    pub objective: Objective,
}

impl Individual {
    /// True when every constraint is satisfied (`g_j(x) <= 0` for all j).
    pub fn is_feasible(&self) -> bool {
        self.violation <= 0.0
    }

    /// The objective value if the chromosome is feasible and was evaluated successfully.
    pub fn value(&self) -> Option<f64> {
        match self.objective {
            Objective::Value(f) if self.is_feasible() => Some(f),
            _ => None,
        }
    }

    /// Rank class and key: (0, f) feasible and evaluated, (1, violation) infeasible, (2, 0) failed evaluation.
    fn rank_key(&self) -> (u8, f64) {
        match (self.objective, self.is_feasible()) {
            (Objective::Failed, _) => (2, 0.0),
            (Objective::Value(f), true) => (0, f),
            _ => (1, self.violation),
        }
    }
}

/// Compares two individuals by Deb's (2000) three rules; `Ordering::Less` means `a` is better.
///
/// 1. A feasible individual beats an infeasible one.
/// 2. Two feasible individuals: the lower objective wins.
/// 3. Two infeasible individuals: the lower total violation wins.
///
/// An individual whose evaluation failed ([`Objective::Failed`]) loses against every other one. Equal
/// individuals compare `Equal`.
pub fn deb_compare(a: &Individual, b: &Individual) -> Ordering {
    let (ca, ka) = a.rank_key();
    let (cb, kb) = b.rank_key();
    ca.cmp(&cb).then_with(|| ka.total_cmp(&kb))
}
