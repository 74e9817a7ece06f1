//! Breeding a generation's offspring: selection, bounded SBX, bounded polynomial mutation and (optionally)
//! duplicate elimination, shared by the GA and NSGA-II, which differ only in how a parent is selected.

use std::collections::HashSet;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{MAX_MATING_ROUNDS, clamp_to_bounds, polynomial_mutation, sbx_crossover};

/// The variation operators' settings.
pub(crate) struct Variation {
    /// Probability that a pair of parents is crossed.
    pub crossover_prob: f64,
    /// Probability that each variable of a crossed pair is crossed.
    pub crossover_var_prob: f64,
    /// SBX distribution index.
    pub eta_c: f64,
    /// Polynomial mutation distribution index.
    pub eta_m: f64,
    /// Per-gene mutation probability.
    pub mutation_prob: f64,
    /// Breed again instead of keeping an exact copy of a parent or of an earlier child.
    pub eliminate_duplicates: bool,
}

/// `count` children of the chromosomes `parents`, each pair of parents picked by `select`.
///
/// Random numbers are drawn in a fixed order from `rng`: per mating, the two selections, the crossover
/// decision, the crossover's own draws, then the mutation of each child. With duplicate elimination, breeding
/// gives up looking for unique children after [`MAX_MATING_ROUNDS`] times `count` children and fills the rest
/// with duplicates.
pub(crate) fn breed(
    parents: &[&[f64]],
    mut select: impl FnMut(&mut ChaCha8Rng) -> usize,
    count: usize,
    bounds: &[(f64, f64)],
    variation: &Variation,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<f64>> {
    let dedupe = variation.eliminate_duplicates;
    let mut seen: HashSet<Vec<u64>> = if dedupe {
        parents.iter().map(|x| bit_key(x)).collect()
    } else {
        HashSet::new()
    };
    let max_children = count.saturating_mul(MAX_MATING_ROUNDS);
    let mut bred = 0usize;
    let mut out = Vec::with_capacity(count + 1);
    while out.len() < count {
        let a = select(rng);
        let b = select(rng);
        let (mut c1, mut c2) = if rng.random::<f64>() < variation.crossover_prob {
            sbx_crossover(
                parents[a],
                parents[b],
                bounds,
                variation.eta_c,
                variation.crossover_var_prob,
                rng,
            )
        } else {
            (parents[a].to_vec(), parents[b].to_vec())
        };
        for child in [&mut c1, &mut c2] {
            polynomial_mutation(child, bounds, variation.eta_m, variation.mutation_prob, rng);
            clamp_to_bounds(child, bounds);
        }
        for child in [c1, c2] {
            bred += 1;
            if out.len() < count && (!dedupe || bred > max_children || seen.insert(bit_key(&child)))
            {
                out.push(child);
            }
        }
    }
    out
}

/// Exact identity of a chromosome (with -0.0 and 0.0 identified), for duplicate elimination.
pub(crate) fn bit_key(x: &[f64]) -> Vec<u64> {
    x.iter().map(|&v| (v + 0.0).to_bits()).collect()
}
