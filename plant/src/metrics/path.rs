//! Where the robot went: heading, yaw rate, lateral drift and the turning radius of its path, from the same
//! samples as the gait metrics, in running sums (no allocation).
//!
//! - **heading**: the trunk's yaw change since the first sample, unwrapped (rad, positive to the left:
//!   counterclockwise seen from above);
//! - **yaw rate**: heading / duration (rad/s);
//! - **lateral drift**: the trunk origin's displacement to the left of the initial heading (m), and per second;
//! - **turning radius**: of the circle fitted to the trunk's path by Taubin's algebraic fit (Taubin 1991, in
//!   Chernov's Newton form, "Circular and linear regression", 2010), from running moments up to the fourth
//!   order, in the frame of the first sample. The trunk sways sideways within every stride, by centimetres
//!   against the few decimetres a 12 s evaluation walks, and a circle fitted to every sample follows the sway
//!   (measured on the tree engine, the straight crawl over 8 s: a radius of 1.1 m). So the path is the trunk's
//!   position averaged over each stride (between two touch-downs of FL's steps, see
//!   [`crate::metrics::ContactPhases`]), one point a stride, over which the sway cancels; Taubin's fit of those
//!   points is also free of the bias Kåsa's simpler fit has on short noisy arcs. Fewer than three strides give
//!   no circle: curvature 0, radius infinite; a straight path gives a curvature of 0 up to rounding. The
//!   curvature is signed like a turn: positive when the path goes round its centre counterclockwise (a left
//!   turn walking forward), from the sign of the area it sweeps.

use crate::Sensors;

/// Heading, yaw rate, drift and the path's curvature over the samples of an evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathMetrics {
    /// Yaw change since the first sample, unwrapped (rad, positive left).
    pub heading: f64,
    /// Mean yaw rate (rad/s); 0 with fewer than two samples.
    pub yaw_rate: f64,
    /// Displacement to the left of the initial heading (m).
    pub lateral_drift: f64,
    /// Displacement along the initial heading (m).
    pub forward: f64,
    /// Signed curvature of the fitted circle (1/m, positive left); about 0 for a straight path, exactly 0 with
    /// fewer than three samples.
    pub curvature: f64,
    /// `1 / |curvature|` (m); huge or infinite for a straight path.
    pub turning_radius: f64,
    /// Time between the first and the last sample (s).
    pub duration: f64,
}

/// Running sums of the path; fed by [`crate::metrics::MetricsRecorder`].
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PathRecorder {
    /// First sample: time, x, y, yaw.
    origin: Option<[f64; 4]>,
    /// Last sample's time and yaw (wrapped, as sensed).
    last_time: f64,
    last_yaw: f64,
    /// Unwrapped yaw change since the first sample.
    heading: f64,
    /// Last position in the first sample's heading frame.
    last: [f64; 2],
    /// Twice the area swept by the path around the first sample (positive counterclockwise): the sign of
    /// the turn whichever way the robot walks.
    swept: f64,
    /// Raw moments of the stride-averaged positions in that frame.
    moments: Moments,
    /// Sums of the positions since the last stride boundary, and their count.
    stride_sum: [f64; 2],
    stride_n: f64,
}

impl PathRecorder {
    /// Takes a sample; `stride_ended` says FL's step ended at it, closing the stride's average.
    pub(super) fn record(&mut self, s: &Sensors, stride_ended: bool) {
        let [x, y, _] = s.trunk_position;
        let yaw = s.orientation[2];
        let first = self.origin.is_none();
        let [t0, x0, y0, yaw0] = *self.origin.get_or_insert([s.time, x, y, yaw]);
        if !first {
            let d = yaw - self.last_yaw;
            self.heading += d - std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        }
        self.last_time = s.time - t0;
        self.last_yaw = yaw;
        // In the frame of the first sample: x forward along its heading, y to its left.
        let (sin, cos) = yaw0.sin_cos();
        let (dx, dy) = (x - x0, y - y0);
        let p = [dx * cos + dy * sin, -dx * sin + dy * cos];
        self.swept += self.last[0] * p[1] - self.last[1] * p[0];
        self.last = p;
        self.stride_sum[0] += p[0];
        self.stride_sum[1] += p[1];
        self.stride_n += 1.0;
        if stride_ended {
            let n = self.stride_n;
            self.moments
                .add([self.stride_sum[0] / n, self.stride_sum[1] / n]);
            self.stride_sum = [0.0; 2];
            self.stride_n = 0.0;
        }
    }

    pub(super) fn finish(&self) -> PathMetrics {
        let duration = self.last_time;
        let curvature = self.moments.taubin_curvature() * self.swept.signum();
        PathMetrics {
            heading: self.heading,
            yaw_rate: if duration > 0.0 {
                self.heading / duration
            } else {
                0.0
            },
            lateral_drift: self.last[1],
            forward: self.last[0],
            curvature,
            turning_radius: 1.0 / curvature.abs(),
            duration,
        }
    }
}

/// Sums of `x^i y^j` over the samples, `i + j <= 4` as the fit needs them.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    n: f64,
    x: f64,
    y: f64,
    xx: f64,
    xy: f64,
    yy: f64,
    xxx: f64,
    xxy: f64,
    xyy: f64,
    yyy: f64,
    xxxx: f64,
    xxyy: f64,
    yyyy: f64,
}

/// The means of the fit about the centroid (`X = x - mean x`, `Z = X^2 + Y^2`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Central {
    xx: f64,
    xy: f64,
    yy: f64,
    xz: f64,
    yz: f64,
    zz: f64,
}

impl Moments {
    fn add(&mut self, [x, y]: [f64; 2]) {
        let (x2, y2) = (x * x, y * y);
        self.n += 1.0;
        self.x += x;
        self.y += y;
        self.xx += x2;
        self.xy += x * y;
        self.yy += y2;
        self.xxx += x2 * x;
        self.xxy += x2 * y;
        self.xyy += x * y2;
        self.yyy += y2 * y;
        self.xxxx += x2 * x2;
        self.xxyy += x2 * y2;
        self.yyyy += y2 * y2;
    }

    /// The central means from the raw sums (binomial expansion about the centroid).
    fn central(&self) -> Central {
        let n = self.n;
        let (mx, my) = (self.x / n, self.y / n);
        let (exx, exy, eyy) = (self.xx / n, self.xy / n, self.yy / n);
        let (exxx, exxy, exyy, eyyy) = (self.xxx / n, self.xxy / n, self.xyy / n, self.yyy / n);
        let xx = exx - mx * mx;
        let xy = exy - mx * my;
        let yy = eyy - my * my;
        let x3 = exxx - 3.0 * mx * exx + 2.0 * mx * mx * mx;
        let y3 = eyyy - 3.0 * my * eyy + 2.0 * my * my * my;
        let xy2 = exyy - 2.0 * my * exy - mx * eyy + 2.0 * mx * my * my;
        let x2y = exxy - 2.0 * mx * exy - my * exx + 2.0 * my * mx * mx;
        let x4 = self.xxxx / n - 4.0 * mx * exxx + 6.0 * mx * mx * exx - 3.0 * mx.powi(4);
        let y4 = self.yyyy / n - 4.0 * my * eyyy + 6.0 * my * my * eyy - 3.0 * my.powi(4);
        let x2y2 = self.xxyy / n - 2.0 * my * exxy - 2.0 * mx * exyy
            + my * my * exx
            + mx * mx * eyy
            + 4.0 * mx * my * exy
            - 3.0 * mx * mx * my * my;
        Central {
            xx,
            xy,
            yy,
            xz: x3 + xy2,
            yz: y3 + x2y,
            zz: x4 + 2.0 * x2y2 + y4,
        }
    }

    /// The curvature (unsigned) of Taubin's circle; 0 for fewer than three samples, a straight path or no fit.
    fn taubin_curvature(&self) -> f64 {
        if self.n < 3.0 {
            return 0.0;
        }
        let c = self.central();
        let mz = c.xx + c.yy;
        let cov_xy = c.xx * c.yy - c.xy * c.xy;
        let var_z = c.zz - mz * mz;
        let a3 = 4.0 * mz;
        let a2 = -3.0 * mz * mz - c.zz;
        let a1 = var_z * mz + 4.0 * cov_xy * mz - c.xz * c.xz - c.yz * c.yz;
        let a0 = c.xz * (c.xz * c.yy - c.yz * c.xy) + c.yz * (c.yz * c.xx - c.xz * c.xy)
            - var_z * cov_xy;
        // Newton's method from 0 on the characteristic polynomial: its smallest root.
        let (mut x, mut y) = (0.0, a0);
        for _ in 0..99 {
            let dy = a1 + x * (2.0 * a2 + 3.0 * a3 * x);
            let next = x - y / dy;
            if next == x || !next.is_finite() {
                break;
            }
            let ynext = a0 + next * (a1 + next * (a2 + next * a3));
            if ynext.abs() >= y.abs() {
                break;
            }
            (x, y) = (next, ynext);
        }
        let det = x * x - x * mz + cov_xy;
        if det == 0.0 || !det.is_finite() {
            return 0.0;
        }
        let cx = (c.xz * (c.yy - x) - c.yz * c.xy) / det / 2.0;
        let cy = (c.yz * (c.xx - x) - c.xz * c.xy) / det / 2.0;
        let r = (cx * cx + cy * cy + mz).sqrt();
        if r.is_finite() && r > 0.0 {
            1.0 / r
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64, x: f64, y: f64, yaw: f64) -> Sensors {
        Sensors {
            time: t,
            trunk_position: [x, y, 0.14],
            orientation: [0.0, 0.0, yaw],
            ..Sensors::default()
        }
    }

    /// A robot driving a circle of radius `r` (left if `r > 0`) at `v` m/s from (1, 2) heading `yaw0`, with
    /// a sideways sway of `sway` m over each stride of 0.99 s (33 samples), sampled every 30 ms for `secs`.
    fn circle(r: f64, v: f64, yaw0: f64, sway: f64, secs: f64) -> PathMetrics {
        let mut p = PathRecorder::default();
        let n = (secs / 0.03) as usize;
        for k in 0..=n {
            let t = k as f64 * 0.03;
            let a = v * t / r;
            // Centre to the left of the start for r > 0.
            let (lx, ly) = (r * a.sin(), r * (1.0 - a.cos()));
            let s = sway * (std::f64::consts::TAU * t / 0.99).sin();
            let (lx, ly) = (lx - s * a.sin(), ly + s * a.cos());
            let (sin, cos) = yaw0.sin_cos();
            let yaw = (yaw0 + a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            p.record(
                &at(t, 1.0 + lx * cos - ly * sin, 2.0 + lx * sin + ly * cos, yaw),
                k % 33 == 32,
            );
        }
        p.finish()
    }

    #[test]
    fn a_circle_gives_its_radius_heading_and_yaw_rate() {
        for (r, yaw0) in [(0.5, 0.3), (-0.8, 3.0), (2.0, -2.0)] {
            let m = circle(r, 0.05, yaw0, 0.0, 12.0);
            // A stride's average lies inside its arc by r d^2 / 24 (d: the arc's angle, 0.1 rad at r 0.5).
            assert!(
                (m.turning_radius - r.abs()).abs() < 1e-3 * r.abs(),
                "{r}: {m:?}"
            );
            assert!((m.curvature * r - 1.0).abs() < 1e-3, "{r}: {m:?}");
            // Through +-pi unwrapped: 0.6 m of arc is 1.2 rad at r 0.5.
            let want = 0.05 * 12.0 / r;
            assert!(
                (m.heading - want).abs() < 1e-9,
                "{r}: {} vs {want}",
                m.heading
            );
            assert!((m.yaw_rate - 0.05 / r).abs() < 1e-9);
        }
    }

    #[test]
    fn sway_moves_the_fitted_radius_little() {
        for (r, sway, secs) in [
            (0.6, 0.005, 12.0),
            (0.6, 0.01, 12.0),
            (0.5, 0.005, 6.0),
            (-1.0, 0.005, 12.0),
        ] {
            let m = circle(r, 0.04, 0.0, sway, secs);
            assert!(
                (m.turning_radius / r.abs() - 1.0).abs() < 0.005,
                "{r} {sway}: {m:?}"
            );
            assert_eq!(m.curvature.signum(), r.signum());
        }
    }

    #[test]
    fn central_moments_from_running_sums_equal_the_two_pass_ones() {
        let pts: Vec<[f64; 2]> = (0..50)
            .map(|k| {
                let t = k as f64 * 0.1;
                [
                    0.3 * t + 0.01 * (7.0 * t).sin(),
                    0.05 * t * t - 0.02 * (3.0 * t).cos(),
                ]
            })
            .collect();
        let mut m = Moments::default();
        pts.iter().for_each(|p| m.add(*p));
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        );
        let mean = |f: &dyn Fn(f64, f64) -> f64| {
            pts.iter().map(|p| f(p[0] - mx, p[1] - my)).sum::<f64>() / n
        };
        let want = Central {
            xx: mean(&|x, _| x * x),
            xy: mean(&|x, y| x * y),
            yy: mean(&|_, y| y * y),
            xz: mean(&|x, y| x * (x * x + y * y)),
            yz: mean(&|x, y| y * (x * x + y * y)),
            zz: mean(&|x, y| (x * x + y * y).powi(2)),
        };
        let got = m.central();
        for (a, b) in [
            (got.xx, want.xx),
            (got.xy, want.xy),
            (got.yy, want.yy),
            (got.xz, want.xz),
            (got.yz, want.yz),
            (got.zz, want.zz),
        ] {
            assert!(
                (a - b).abs() < 1e-12 * (1.0 + b.abs()),
                "{got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn a_straight_path_has_no_curvature_and_its_drift() {
        let mut p = PathRecorder::default();
        // Straight along a heading of 1 rad, drifting 0.1 m to the left of it over 10 s.
        for k in 0..=333 {
            let t = k as f64 * 0.03;
            let (f, l) = (0.04 * t, 0.01 * t);
            let (s, c) = 1.0f64.sin_cos();
            p.record(&at(t, f * c - l * s, f * s + l * c, 1.0), k % 33 == 32);
        }
        let m = p.finish();
        // Exactly collinear samples: only rounding is left of the curvature.
        assert!(m.curvature.abs() < 1e-9, "{m:?}");
        assert!(m.turning_radius > 1e9);
        assert!((m.lateral_drift - 0.0999).abs() < 1e-9, "{m:?}");
        assert!((m.forward - 0.3996).abs() < 1e-9, "{m:?}");
        assert_eq!(m.heading, 0.0);
    }

    #[test]
    fn too_few_samples_give_zeros() {
        let mut p = PathRecorder::default();
        assert_eq!(p.finish().curvature, 0.0);
        p.record(&at(0.0, 0.0, 0.0, 0.0), false);
        p.record(&at(0.03, 0.001, 0.0, 0.01), true);
        let m = p.finish();
        assert_eq!(m.curvature, 0.0);
        assert!((m.yaw_rate - 0.01 / 0.03).abs() < 1e-12);
    }
}
