//! The strategy parameters of one CMA-ES run: recombination weights and learning rates, as a function of the
//! dimension `n` and the population size `lambda`, with the defaults of Hansen's tutorial ("The CMA Evolution
//! Strategy: A Tutorial", arXiv:1604.00772, Table 1 and equations 49-55), which pycma uses too.

use serde::{Deserialize, Serialize};

/// The default population size `4 + 3 ln n` before rounding down (pycma keeps it real-valued and multiplies
/// it by the IPOP factor before rounding, so the second run of n = 7 has 19, not 18, members).
pub fn default_population_real(n: usize) -> f64 {
    4.0 + 3.0 * (n as f64).ln()
}

/// The default population size `lambda = 4 + floor(3 ln n)` (9 for n = 7, 12 for n = 20).
pub fn default_population(n: usize) -> usize {
    default_population_real(n).floor() as usize
}

/// `E||N(0, I)||`, the expected length of an `n`-dimensional standard normal vector (tutorial's approximation).
pub fn expected_normal_length(n: usize) -> f64 {
    let n = n as f64;
    n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n))
}

/// Weights and learning rates of a run (tutorial Table 1).
///
/// pycma 4.5 differs in three details, none of which changes the method: its `c_sigma` is
/// `(mu_eff + 2) / (n + mu_eff + 3)` (0.377 instead of 0.326 for n = 7), its `c_1` carries a factor
/// `min(1, lambda / 6)` (1 for every default population) and its `d_sigma` grows faster for `mu_eff > n`. The
/// cross-check against pycma (evo/benchmarks/compare_pycma.py) measures the effect on evaluations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategyParameters {
    /// Population size lambda.
    pub lambda: usize,
    /// Number of parents mu = floor(lambda / 2): the members with positive weight.
    pub mu: usize,
    /// Recombination weights `w_1 >= ... >= w_lambda`: the first `mu` positive and summing to 1, the rest
    /// negative (active CMA, scaled as in the tutorial's equation 53) or zero (active CMA off).
    pub weights: Vec<f64>,
    /// Variance effective selection mass of the positive weights, `mu_eff = 1 / sum w_i^2`.
    pub mueff: f64,
    /// Learning rate of the rank-one evolution path `p_c`.
    pub cc: f64,
    /// Learning rate of the step-size evolution path `p_sigma`.
    pub cs: f64,
    /// Learning rate of the rank-one update of C.
    pub c1: f64,
    /// Learning rate of the rank-mu update of C.
    pub cmu: f64,
    /// Damping of the step-size update.
    pub damps: f64,
    /// `E||N(0, I)||`.
    pub chi_n: f64,
}

impl StrategyParameters {
    /// The tutorial's defaults for dimension `n >= 1` and population `lambda >= 2`; `active` keeps the negative
    /// weights of the worst `lambda - mu` members (active CMA), otherwise they are zero.
    pub fn new(n: usize, lambda: usize, active: bool) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let positive_sum: f64 = raw[..mu].iter().sum();
        let mueff = positive_sum * positive_sum / raw[..mu].iter().map(|w| w * w).sum::<f64>();
        let negative = &raw[mu..];
        let negative_sum: f64 = negative.iter().map(|w| w.abs()).sum();
        let negative_squares: f64 = negative.iter().map(|w| w * w).sum();
        let mueff_minus = if negative_squares > 0.0 {
            negative_sum * negative_sum / negative_squares
        } else {
            0.0
        };

        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let alpha_cov = 2.0;
        let c1 = alpha_cov / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(
            alpha_cov * (0.25 + mueff + 1.0 / mueff - 2.0)
                / ((nf + 2.0).powi(2) + alpha_cov * mueff / 2.0),
        );
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;

        // Negative weights (equation 53): scaled so that the covariance stays positive definite and the
        // negative update does not outweigh the positive one.
        let alpha_mu_minus = 1.0 + c1 / cmu;
        let alpha_mueff_minus = 1.0 + 2.0 * mueff_minus / (mueff + 2.0);
        let alpha_posdef_minus = (1.0 - c1 - cmu) / (nf * cmu);
        let negative_scale = alpha_mu_minus
            .min(alpha_mueff_minus)
            .min(alpha_posdef_minus);
        let weights = raw
            .iter()
            .enumerate()
            .map(|(i, &w)| {
                if i < mu {
                    w / positive_sum
                } else if active && negative_sum > 0.0 {
                    negative_scale * w / negative_sum
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            lambda,
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n: expected_normal_length(n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// n = 7: lambda 9, mu 4, and the weights, mu_eff, c_c, c_1 and c_mu pycma 4.5 gives for
    /// `CMAEvolutionStrategy(7 * [0], 1)` (`es.sp.weights`, `es.sp.weights.mueff`, `es.sp.cc`, `es.sp.c1`,
    /// `es.sp.cmu`). pycma's c_sigma and d_sigma differ from the tutorial's: see [`StrategyParameters`].
    #[test]
    fn defaults_for_seven_variables_match_pycma() {
        let p = StrategyParameters::new(7, default_population(7), true);
        assert_eq!(p.lambda, 9);
        assert_eq!(p.mu, 4);
        let pycma_weights = [
            0.49373837748434096,
            0.2810968324806433,
            0.15670950255807004,
            0.0684552874769457,
            0.0,
            -0.20933714843937815,
            -0.3863291855439,
            -0.539646661824266,
            -0.6748822601397502,
        ];
        for (w, want) in p.weights.iter().zip(pycma_weights) {
            assert!((w - want).abs() < 1e-12, "{:?}", p.weights);
        }
        assert!((p.mueff - 2.8406104297170542).abs() < 1e-12);
        assert!((p.cc - 0.3730062293365141).abs() < 1e-12);
        assert!((p.c1 - 0.027882099260254246).abs() < 1e-12);
        assert!((p.cmu - 0.034414049027791466).abs() < 1e-12);
        // Tutorial: c_sigma = (mu_eff + 2) / (n + mu_eff + 5), d_sigma = 1 + c_sigma here (mu_eff < n + 2).
        assert!((p.cs - (p.mueff + 2.0) / (7.0 + p.mueff + 5.0)).abs() < 1e-15);
        assert!((p.damps - 1.0 - p.cs).abs() < 1e-12);
        assert_eq!(default_population(20), 12);
    }

    #[test]
    fn inactive_weights_are_zero_beyond_mu() {
        let p = StrategyParameters::new(7, 9, false);
        assert!(p.weights[4..].iter().all(|&w| w == 0.0));
    }
}
