//! The search distribution `N(m, sigma^2 C)` of one CMA-ES run in genotype space, and its update from a ranked
//! population (Hansen's tutorial, equations 38-47, with the active update of equation 46).

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

use super::StrategyParameters;

/// Mean, step size, covariance and evolution paths of one run, with the eigendecomposition `C = B D^2 B^T`
/// used for sampling. Matrices are row-major `n x n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Distribution {
    /// Distribution mean `m` (genotype).
    pub mean: Vec<f64>,
    /// Step size `sigma` (genotype units: fractions of the bound range).
    pub sigma: f64,
    /// Step size this run started with.
    pub sigma0: f64,
    /// Covariance matrix `C`.
    pub covariance: Vec<f64>,
    /// Evolution path of the rank-one update, `p_c`.
    pub path_c: Vec<f64>,
    /// Conjugate evolution path of the step-size adaptation, `p_sigma`.
    pub path_sigma: Vec<f64>,
    /// Eigenvectors of `C` (column `j` is the `j`-th), `B`.
    pub eigenvectors: Vec<f64>,
    /// Square roots of the eigenvalues of `C` (axis lengths), `D`.
    pub axis_lengths: Vec<f64>,
    /// Iterations (updates) completed in this run.
    pub iteration: usize,
}

/// Why an update was refused: the covariance matrix lost positive definiteness or became non-finite (a
/// numerical breakdown, treated as the end of the run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPositiveDefinite;

impl Distribution {
    /// `N(mean, sigma0^2 I)`.
    pub fn new(mean: Vec<f64>, sigma0: f64) -> Self {
        let n = mean.len();
        let identity: Vec<f64> = (0..n * n)
            .map(|k| if k / n == k % n { 1.0 } else { 0.0 })
            .collect();
        Self {
            mean,
            sigma: sigma0,
            sigma0,
            covariance: identity.clone(),
            path_c: vec![0.0; n],
            path_sigma: vec![0.0; n],
            eigenvectors: identity,
            axis_lengths: vec![1.0; n],
            iteration: 0,
        }
    }

    /// Number of variables.
    pub fn dimension(&self) -> usize {
        self.mean.len()
    }

    /// The step `y = B D z` of a standard normal vector `z` (a sample is `m + sigma y`).
    pub fn step(&self, z: &[f64]) -> Vec<f64> {
        let n = self.dimension();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| self.eigenvectors[i * n + j] * self.axis_lengths[j] * z[j])
                    .sum()
            })
            .collect()
    }

    /// `C^(-1/2) y = B D^-1 B^T y`.
    pub fn whiten(&self, y: &[f64]) -> Vec<f64> {
        let n = self.dimension();
        let b = &self.eigenvectors;
        let projected: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| b[i * n + j] * y[i]).sum::<f64>() / self.axis_lengths[j])
            .collect();
        (0..n)
            .map(|i| (0..n).map(|j| b[i * n + j] * projected[j]).sum())
            .collect()
    }

    /// Mahalanobis length `||C^(-1/2) y||` of a step.
    pub fn mahalanobis_length(&self, y: &[f64]) -> f64 {
        norm(&self.whiten(y))
    }

    /// Condition number of `C` (ratio of its largest to smallest eigenvalue).
    pub fn condition(&self) -> f64 {
        let (lo, hi) = min_max(&self.axis_lengths);
        (hi / lo).powi(2)
    }

    /// Standard deviation `sigma sqrt(C_ii)` of every coordinate.
    pub fn coordinate_stds(&self) -> Vec<f64> {
        let n = self.dimension();
        (0..n)
            .map(|i| self.sigma * self.covariance[i * n + i].sqrt())
            .collect()
    }

    /// One iteration's update from the steps `y_i = (x_i - m) / sigma` of the population, best first.
    ///
    /// Mean (cm = 1), the two evolution paths with the stall `h_sigma`, the covariance with its rank-one,
    /// rank-mu and active (negative-weight) terms, and the step size by cumulative step-size adaptation with its
    /// change of `ln sigma` limited to 1 per iteration (as pycma does). Afterwards no coordinate's standard
    /// deviation exceeds `max_std` (pycma's `maxstd`, 1/3 of the bound range by default): a coordinate above it
    /// is scaled down in `C` and `p_c`, which keeps `C` positive definite.
    pub fn update(
        &mut self,
        params: &StrategyParameters,
        ranked_steps: &[Vec<f64>],
        max_std: f64,
    ) -> Result<(), NotPositiveDefinite> {
        let n = self.dimension();
        let nf = n as f64;
        let weights = &params.weights[..ranked_steps.len()];
        let mut y_w = vec![0.0; n];
        for (w, y) in weights.iter().zip(ranked_steps).take(params.mu) {
            for (acc, yi) in y_w.iter_mut().zip(y) {
                *acc += w * yi;
            }
        }
        for (m, yw) in self.mean.iter_mut().zip(&y_w) {
            *m += self.sigma * yw;
        }

        let whitened = self.whiten(&y_w);
        let cs = params.cs;
        let ps_gain = (cs * (2.0 - cs) * params.mueff).sqrt();
        for (p, v) in self.path_sigma.iter_mut().zip(&whitened) {
            *p = (1.0 - cs) * *p + ps_gain * v;
        }
        let ps_length = norm(&self.path_sigma);
        let generations = (self.iteration + 1) as f64;
        let h_sigma = ps_length / (1.0 - (1.0 - cs).powf(2.0 * generations)).sqrt()
            < (1.4 + 2.0 / (nf + 1.0)) * params.chi_n;
        let cc = params.cc;
        let pc_gain = if h_sigma {
            (cc * (2.0 - cc) * params.mueff).sqrt()
        } else {
            0.0
        };
        for (p, yw) in self.path_c.iter_mut().zip(&y_w) {
            *p = (1.0 - cc) * *p + pc_gain * yw;
        }

        // w°_i: negative weights rescaled by n / ||C^-1/2 y_i||^2 (equation 46), before C changes.
        let effective: Vec<f64> = weights
            .iter()
            .zip(ranked_steps)
            .map(|(&w, y)| {
                if w >= 0.0 {
                    w
                } else {
                    let l2 = self.mahalanobis_length(y).powi(2);
                    if l2 > 0.0 { w * nf / l2 } else { 0.0 }
                }
            })
            .collect();
        let stall = if h_sigma { 0.0 } else { cc * (2.0 - cc) };
        let weight_sum: f64 = weights.iter().sum();
        let decay = 1.0 + params.c1 * stall - params.c1 - params.cmu * weight_sum;
        for i in 0..n {
            for j in i..n {
                let mut c = decay * self.covariance[i * n + j]
                    + params.c1 * self.path_c[i] * self.path_c[j];
                for (w, y) in effective.iter().zip(ranked_steps) {
                    c += params.cmu * w * y[i] * y[j];
                }
                self.covariance[i * n + j] = c;
                self.covariance[j * n + i] = c;
            }
        }

        let log_change = (cs / params.damps * (ps_length / params.chi_n - 1.0)).min(1.0);
        self.sigma *= log_change.exp();
        self.limit_coordinate_stds(max_std);
        self.iteration += 1;
        self.decompose()
    }

    /// Scales every coordinate whose standard deviation exceeds `max_std` down to it (in `C` and `p_c`).
    fn limit_coordinate_stds(&mut self, max_std: f64) {
        let n = self.dimension();
        let factors: Vec<f64> = self
            .coordinate_stds()
            .iter()
            .map(|&s| if s > max_std { max_std / s } else { 1.0 })
            .collect();
        if factors.iter().all(|&f| f == 1.0) {
            return;
        }
        for i in 0..n {
            for j in 0..n {
                self.covariance[i * n + j] *= factors[i] * factors[j];
            }
            self.path_c[i] *= factors[i];
        }
    }

    /// Recomputes `B` and `D` from `C`.
    fn decompose(&mut self) -> Result<(), NotPositiveDefinite> {
        let n = self.dimension();
        if !self.sigma.is_finite() || self.covariance.iter().any(|c| !c.is_finite()) {
            return Err(NotPositiveDefinite);
        }
        let eigen = SymmetricEigen::new(DMatrix::from_row_slice(n, n, &self.covariance));
        if eigen
            .eigenvalues
            .iter()
            .any(|&v| !(v > 0.0 && v.is_finite()))
        {
            return Err(NotPositiveDefinite);
        }
        for i in 0..n {
            for j in 0..n {
                self.eigenvectors[i * n + j] = eigen.eigenvectors[(i, j)];
            }
        }
        for (d, v) in self.axis_lengths.iter_mut().zip(eigen.eigenvalues.iter()) {
            *d = v.sqrt();
        }
        Ok(())
    }
}

/// Euclidean length.
pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}
