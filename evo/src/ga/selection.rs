//! Deb's penalized fitness F(x) and binary tournament selection.

use std::cmp::Ordering;

use rand::Rng;

use crate::{Individual, Objective, deb_compare};

/// `f_max`: the worst (largest) objective among the feasible, successfully evaluated members; 0 if none.
pub fn worst_feasible(population: &[Individual]) -> f64 {
    population
        .iter()
        .filter_map(Individual::value)
        .reduce(f64::max)
        .unwrap_or(0.0)
}

/// Deb's penalized fitness `F(x)` of every member.
///
/// `F(x) = f(x)` for a feasible member and `f_max + sum_j max(0, g_j(x))` for an infeasible one, with
/// `f_max` = [`worst_feasible`] of this population (0 if nothing is feasible). A failed evaluation has no
/// fitness (`None`). Binary tournaments on `F` pick the same winners as [`deb_compare`].
pub fn penalized_fitness(population: &[Individual]) -> Vec<Option<f64>> {
    let f_max = worst_feasible(population);
    population
        .iter()
        .map(|ind| match ind.objective {
            Objective::Failed => None,
            _ => Some(ind.value().unwrap_or(f_max + ind.violation)),
        })
        .collect()
}

/// Binary tournament: draws two distinct members uniformly and returns the index of the winner by
/// [`deb_compare`] (the first drawn on a tie). A population of one returns 0.
pub fn binary_tournament<R: Rng + ?Sized>(population: &[Individual], rng: &mut R) -> usize {
    let n = population.len();
    if n < 2 {
        return 0;
    }
    let a = rng.random_range(0..n);
    let mut b = rng.random_range(0..n - 1);
    if b >= a {
        b += 1;
    }
    if deb_compare(&population[b], &population[a]) == Ordering::Less {
        b
    } else {
        a
    }
}
