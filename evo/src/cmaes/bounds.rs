//! Bound handling that does not bias the search: CMA-ES samples an unbounded genotype, and every genotype is
//! mapped into the box by pycma's `BoundTransform` (its `BoxConstraintsLinQuadTransformation`, written here from
//! its documented definition): per variable, a periodic map that is the identity inside
//! `[lower + al, upper - au]`, quadratic in the margins `al`, `au` next to the bounds, and mirrored beyond them.
//! The strategy is updated with the genotypes it sampled, so a bound changes which phenotype is evaluated but
//! never the sampling distribution (no resampling, no penalty, no truncation of steps).
//!
//! The genotype is additionally scaled by the bound range: genotype coordinate `g_i` stands for the
//! phenotype `lower_i + (upper_i - lower_i) g_i` before the transformation, so one step size fits variables of
//! any range (pycma's `CMA_stds` option set to the ranges). The margins are pycma's,
//! `al = min((upper - lower) / 2, max(|lower|, 1) / 20)` and `au = min((upper - lower) / 2, max(|upper|, 1) / 20)`,
//! computed in phenotype units.

/// The map between genotypes (unbounded, scaled by the range) and phenotypes (inside the box).
#[derive(Debug, Clone, PartialEq)]
pub struct BoundTransform {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Width of the quadratic margin above `lower` (and of the mirrored one below it).
    margin_lower: Vec<f64>,
    /// Width of the quadratic margin below `upper`.
    margin_upper: Vec<f64>,
}

/// pycma's margin width for a bound (`linquad_margin_width`, its `margin_width2`).
fn margin_width(bound: f64) -> f64 {
    bound.abs().max(1.0) / 20.0
}

impl BoundTransform {
    /// The transformation for these finite `(lower, upper)` bounds with `lower <= upper`.
    pub fn new(bounds: &[(f64, f64)]) -> Self {
        let lower: Vec<f64> = bounds.iter().map(|b| b.0).collect();
        let upper: Vec<f64> = bounds.iter().map(|b| b.1).collect();
        let margin_lower = bounds
            .iter()
            .map(|&(l, u)| ((u - l) / 2.0).min(margin_width(l)))
            .collect();
        let margin_upper = bounds
            .iter()
            .map(|&(l, u)| ((u - l) / 2.0).min(margin_width(u)))
            .collect();
        Self {
            lower,
            upper,
            margin_lower,
            margin_upper,
        }
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.lower.len()
    }

    /// True when there are no variables.
    pub fn is_empty(&self) -> bool {
        self.lower.is_empty()
    }

    /// The phenotype (inside the box) of a genotype.
    pub fn to_phenotype(&self, genotype: &[f64]) -> Vec<f64> {
        genotype
            .iter()
            .enumerate()
            .map(|(i, &g)| {
                self.fold_into_box(i, self.lower[i] + (self.upper[i] - self.lower[i]) * g)
            })
            .collect()
    }

    /// The genotype in the invertible domain whose phenotype is `phenotype` (clamped into the box first).
    pub fn to_genotype(&self, phenotype: &[f64]) -> Vec<f64> {
        phenotype
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let range = self.upper[i] - self.lower[i];
                if range <= 0.0 {
                    0.5
                } else {
                    (self.unfold(i, x) - self.lower[i]) / range
                }
            })
            .collect()
    }

    /// pycma's transformation of one unscaled value `v` of variable `i` into `[lower, upper]`.
    fn fold_into_box(&self, i: usize, v: f64) -> f64 {
        let (lb, ub) = (self.lower[i], self.upper[i]);
        let (al, au) = (self.margin_lower[i], self.margin_upper[i]);
        if ub <= lb {
            return lb;
        }
        let mut v = v;
        // Shift by whole periods into [lb - 2 al - (ub - lb) / 2, ub + 2 au + (ub - lb) / 2].
        let start = lb - 2.0 * al - (ub - lb) / 2.0;
        let end = ub + 2.0 * au + (ub - lb) / 2.0;
        if v < start || v > end {
            let period = 2.0 * (ub - lb + al + au);
            v -= period * ((v - start) / period).floor();
        }
        // Mirror into the invertible domain [lb - al, ub + au].
        if v > ub + au {
            v -= 2.0 * (v - ub - au);
        }
        if v < lb - al {
            v += 2.0 * (lb - al - v);
        }
        // Quadratic near the bounds, identity in between.
        if v < lb + al {
            v = lb + (v - (lb - al)).powi(2) / (4.0 * al);
        }
        if v > ub - au {
            v = ub - (v - (ub + au)).powi(2) / (4.0 * au);
        }
        v.clamp(lb, ub)
    }

    /// The inverse of [`BoundTransform::fold_into_box`] on the invertible domain `[lower - al, upper + au]`.
    fn unfold(&self, i: usize, x: f64) -> f64 {
        let (lb, ub) = (self.lower[i], self.upper[i]);
        let (al, au) = (self.margin_lower[i], self.margin_upper[i]);
        let x = x.clamp(lb, ub);
        if x < lb + al {
            lb - al + 2.0 * (al * (x - lb)).sqrt()
        } else if x > ub - au {
            ub + au - 2.0 * (au * (ub - x)).sqrt()
        } else {
            x
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of pycma 4.5's `cma.boundary_handler.BoundTransform([[-5, 0, 1], [5, 1, 11]]).repair(v)` for
    /// the unscaled values `v` below (genotype `g = (v - lower) / (upper - lower)` here).
    #[test]
    fn matches_pycma_bound_transform() {
        let t = BoundTransform::new(&[(-5.0, 5.0), (0.0, 1.0), (1.0, 11.0)]);
        let cases: [([f64; 3], [f64; 3]); 4] = [
            ([0.0, 0.5, 6.0], [0.0, 0.5, 6.0]),
            ([-4.9, 0.02, 10.9], [-4.8775, 0.0245, 10.807954545454546]),
            (
                [-5.3, -0.2, 12.0],
                [-4.9975, 0.10000000000000003, 10.907954545454546],
            ),
            ([17.0, 3.7, -30.0], [-4.0, 0.6, 10.671590909090904]),
        ];
        for (v, want) in cases {
            let g: Vec<f64> = (0..3)
                .map(|i| (v[i] - t.lower[i]) / (t.upper[i] - t.lower[i]))
                .collect();
            let x = t.to_phenotype(&g);
            for i in 0..3 {
                assert!((x[i] - want[i]).abs() < 1e-12, "v {v:?}: {x:?} != {want:?}");
            }
        }
    }

    #[test]
    fn phenotypes_stay_in_the_box_and_the_inverse_round_trips() {
        let bounds = [(-5.0, 5.0), (0.0, 1.0), (13.0, 100.0), (2.0, 2.0)];
        let t = BoundTransform::new(&bounds);
        for k in 0..2000 {
            let g: Vec<f64> = (0..4)
                .map(|i| ((k * 7919 + i * 104729) % 4001) as f64 / 400.0 - 5.0)
                .collect();
            let x = t.to_phenotype(&g);
            for (xi, &(l, u)) in x.iter().zip(&bounds) {
                assert!((l..=u).contains(xi), "{g:?} -> {x:?}");
            }
            let back = t.to_phenotype(&t.to_genotype(&x));
            for i in 0..4 {
                assert!(
                    (back[i] - x[i]).abs() < 1e-9 * (1.0 + x[i].abs()),
                    "{x:?} -> {back:?}"
                );
            }
        }
    }
}
