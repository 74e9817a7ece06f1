//! Standard test problems for the optimizers, with the definitions pycma (`cma.ff`) and pymoo
//! (`pymoo.problems`) use, so results can be compared with theirs: the scalable unconstrained functions
//! sphere, ellipsoid, Rosenbrock and Rastrigin; the constrained problems g06 and g09 of Michalewicz and Koziel;
//! and the multi-objective ZDT1, ZDT2, ZDT3 and DTLZ2.

use std::f64::consts::PI;

use crate::{EvalError, Evaluator, MultiEvaluator, Problem, RepairError};

/// A scalable unconstrained test function (minimum 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    /// `sum x_i^2`, minimum at 0.
    Sphere,
    /// `sum 10^(6 (i - 1) / (n - 1)) x_i^2` (condition number 1e6), minimum at 0.
    Ellipsoid,
    /// `sum 100 (x_i^2 - x_(i+1))^2 + (1 - x_i)^2`, minimum at (1, ..., 1).
    Rosenbrock,
    /// `10 n + sum x_i^2 - 10 cos(2 pi x_i)`, minimum at 0, about 10^n local minima in the usual box.
    Rastrigin,
}

impl Function {
    /// The function's value at `x`.
    pub fn value(self, x: &[f64]) -> f64 {
        let n = x.len();
        match self {
            Function::Sphere => x.iter().map(|v| v * v).sum(),
            Function::Ellipsoid => x
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let exponent = if n > 1 {
                        6.0 * i as f64 / (n - 1) as f64
                    } else {
                        0.0
                    };
                    10f64.powf(exponent) * v * v
                })
                .sum(),
            Function::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[0] * w[0] - w[1]).powi(2) + (1.0 - w[0]).powi(2))
                .sum(),
            Function::Rastrigin => {
                10.0 * n as f64
                    + x.iter()
                        .map(|v| v * v - 10.0 * (2.0 * PI * v).cos())
                        .sum::<f64>()
            }
        }
    }

    /// Its name in the benchmark tables (`sphere`, `ellipsoid`, `rosenbrock`, `rastrigin`).
    pub fn name(self) -> &'static str {
        match self {
            Function::Sphere => "sphere",
            Function::Ellipsoid => "ellipsoid",
            Function::Rosenbrock => "rosenbrock",
            Function::Rastrigin => "rastrigin",
        }
    }

    /// The function named `name` (see [`Function::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Function::Sphere,
            Function::Ellipsoid,
            Function::Rosenbrock,
            Function::Rastrigin,
        ]
        .into_iter()
        .find(|f| f.name() == name)
    }
}

/// A [`Function`] in `n` dimensions on a box, as a [`Problem`] and [`Evaluator`].
#[derive(Debug, Clone, PartialEq)]
pub struct Unconstrained {
    /// The function.
    pub function: Function,
    bounds: Vec<(f64, f64)>,
}

impl Unconstrained {
    /// `function` in `n` dimensions on `[lower, upper]^n`.
    pub fn new(function: Function, n: usize, lower: f64, upper: f64) -> Self {
        Self {
            function,
            bounds: vec![(lower, upper); n],
        }
    }
}

impl Problem for Unconstrained {
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn constraints(&self, _x: &[f64], _g: &mut [f64]) {}
    fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
        Err(RepairError::Unsupported)
    }
}

impl Evaluator for Unconstrained {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        batch.iter().map(|x| Ok(self.function.value(x))).collect()
    }
}

/// g06: min (x1 - 10)^3 + (x2 - 20)^3 on 13 <= x1 <= 100, 0 <= x2 <= 100, with
/// g1 = 100 - (x1 - 5)^2 - (x2 - 5)^2 <= 0 and g2 = (x1 - 6)^2 + (x2 - 5)^2 - 82.81 <= 0: a thin crescent whose
/// tip is the optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct G06;

impl G06 {
    /// The known optimum, at (14.095, 0.84296).
    pub const OPTIMUM: f64 = -6961.81388;
}

impl Problem for G06 {
    fn bounds(&self) -> &[(f64, f64)] {
        &[(13.0, 100.0), (0.0, 100.0)]
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        g[0] = -(x[0] - 5.0).powi(2) - (x[1] - 5.0).powi(2) + 100.0;
        g[1] = (x[0] - 6.0).powi(2) + (x[1] - 5.0).powi(2) - 82.81;
    }
    fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
        Err(RepairError::Unsupported)
    }
}

impl Evaluator for G06 {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        batch
            .iter()
            .map(|x| Ok((x[0] - 10.0).powi(3) + (x[1] - 20.0).powi(3)))
            .collect()
    }
}

/// g09: 7 variables in [-10, 10], 4 nonlinear inequality constraints (two active at the optimum).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct G09;

impl G09 {
    /// The known optimum.
    pub const OPTIMUM: f64 = 680.6300574;
}

impl Problem for G09 {
    fn bounds(&self) -> &[(f64, f64)] {
        &[(-10.0, 10.0); 7]
    }
    fn n_constraints(&self) -> usize {
        4
    }
    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        g[0] = -127.0
            + 2.0 * x[0].powi(2)
            + 3.0 * x[1].powi(4)
            + x[2]
            + 4.0 * x[3].powi(2)
            + 5.0 * x[4];
        g[1] = -282.0 + 7.0 * x[0] + 3.0 * x[1] + 10.0 * x[2].powi(2) + x[3] - x[4];
        g[2] = -196.0 + 23.0 * x[0] + x[1].powi(2) + 6.0 * x[5].powi(2) - 8.0 * x[6];
        g[3] =
            4.0 * x[0].powi(2) + x[1].powi(2) - 3.0 * x[0] * x[1] + 2.0 * x[2].powi(2) + 5.0 * x[5]
                - 11.0 * x[6];
    }
    fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
        Err(RepairError::Unsupported)
    }
}

impl Evaluator for G09 {
    fn evaluate(&self, batch: &[Vec<f64>]) -> Vec<Result<f64, EvalError>> {
        batch
            .iter()
            .map(|x| {
                Ok((x[0] - 10.0).powi(2)
                    + 5.0 * (x[1] - 12.0).powi(2)
                    + x[2].powi(4)
                    + 3.0 * (x[3] - 11.0).powi(2)
                    + 10.0 * x[4].powi(6)
                    + 7.0 * x[5].powi(2)
                    + x[6].powi(4)
                    - 4.0 * x[5] * x[6]
                    - 10.0 * x[5]
                    - 8.0 * x[6])
            })
            .collect()
    }
}

/// A multi-objective test problem with pymoo's default size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MultiObjective {
    /// ZDT1 (30 variables in [0, 1]): convex front `f2 = 1 - sqrt(f1)`.
    Zdt1,
    /// ZDT2 (30 variables): concave front `f2 = 1 - f1^2`.
    Zdt2,
    /// ZDT3 (30 variables): five disconnected pieces of `f2 = 1 - sqrt(f1) - f1 sin(10 pi f1)`.
    Zdt3,
    /// DTLZ2 with 3 objectives and 10 variables (pymoo's default): the front is the unit sphere's positive
    /// octant.
    Dtlz2,
}

impl MultiObjective {
    /// Its name in the benchmark tables (`zdt1`, `zdt2`, `zdt3`, `dtlz2`).
    pub fn name(self) -> &'static str {
        match self {
            MultiObjective::Zdt1 => "zdt1",
            MultiObjective::Zdt2 => "zdt2",
            MultiObjective::Zdt3 => "zdt3",
            MultiObjective::Dtlz2 => "dtlz2",
        }
    }

    /// The problem named `name` (see [`MultiObjective::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        [
            MultiObjective::Zdt1,
            MultiObjective::Zdt2,
            MultiObjective::Zdt3,
            MultiObjective::Dtlz2,
        ]
        .into_iter()
        .find(|p| p.name() == name)
    }

    /// The objective values at `x`.
    pub fn values(self, x: &[f64]) -> Vec<f64> {
        match self {
            MultiObjective::Dtlz2 => dtlz2(x, 3),
            zdt => {
                let f1 = x[0];
                let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (x.len() - 1) as f64;
                let r = f1 / g;
                let h = match zdt {
                    MultiObjective::Zdt1 => 1.0 - r.sqrt(),
                    MultiObjective::Zdt2 => 1.0 - r * r,
                    _ => 1.0 - r.sqrt() - r * (10.0 * PI * f1).sin(),
                };
                vec![f1, g * h]
            }
        }
    }

    /// Number of objectives.
    pub fn objectives(self) -> usize {
        match self {
            MultiObjective::Dtlz2 => 3,
            _ => 2,
        }
    }

    fn variables(self) -> usize {
        match self {
            MultiObjective::Dtlz2 => 10,
            _ => 30,
        }
    }

    /// The problem as a [`Problem`] and [`MultiEvaluator`].
    pub fn problem(self) -> MultiObjectiveProblem {
        MultiObjectiveProblem {
            kind: self,
            bounds: vec![(0.0, 1.0); self.variables()],
        }
    }
}

/// DTLZ2 with `m` objectives: `f_i = (1 + g) prod cos(x_j pi / 2) [sin(x_(m-i) pi / 2)]`,
/// `g = sum_(j >= m) (x_j - 0.5)^2`.
fn dtlz2(x: &[f64], m: usize) -> Vec<f64> {
    let g: f64 = x[m - 1..].iter().map(|v| (v - 0.5).powi(2)).sum();
    (0..m)
        .map(|i| {
            let mut f = 1.0 + g;
            for xj in &x[..m - 1 - i] {
                f *= (xj * PI / 2.0).cos();
            }
            if i > 0 {
                f *= (x[m - 1 - i] * PI / 2.0).sin();
            }
            f
        })
        .collect()
}

/// A [`MultiObjective`] problem on its box.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiObjectiveProblem {
    /// Which problem.
    pub kind: MultiObjective,
    bounds: Vec<(f64, f64)>,
}

impl Problem for MultiObjectiveProblem {
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn constraints(&self, _x: &[f64], _g: &mut [f64]) {}
    fn repair(&self, _x: &mut [f64]) -> Result<(), RepairError> {
        Err(RepairError::Unsupported)
    }
}

impl MultiEvaluator for MultiObjectiveProblem {
    fn n_objectives(&self) -> usize {
        self.kind.objectives()
    }
    fn evaluate_objectives(&self, batch: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalError>> {
        batch.iter().map(|x| Ok(self.kind.values(x))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert_eq!(Function::Sphere.value(&[1.0, 2.0]), 5.0);
        assert_eq!(Function::Rosenbrock.value(&[1.0; 5]), 0.0);
        assert!(Function::Rastrigin.value(&[0.0; 7]).abs() < 1e-12);
        assert!((Function::Ellipsoid.value(&[1.0, 0.0, 1.0]) - 1e6 - 1.0).abs() < 1e-6);
        let mut g = [0.0; 2];
        G06.constraints(&[14.095, 0.84296], &mut g);
        assert!(g.iter().all(|v| v.abs() < 1e-2), "{g:?}");
        // A point of ZDT1's front (g = 1) and of DTLZ2's (x_j = 0.5 for j >= 3): on the unit sphere.
        let mut x = vec![0.0; 30];
        x[0] = 0.25;
        assert_eq!(MultiObjective::Zdt1.values(&x), vec![0.25, 0.5]);
        let mut x = vec![0.5; 10];
        x[0] = 0.3;
        x[1] = 0.7;
        let f = MultiObjective::Dtlz2.values(&x);
        assert!(
            (f.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12,
            "{f:?}"
        );
    }
}
