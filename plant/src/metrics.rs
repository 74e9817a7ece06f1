//! Gait metrics over one evaluation, computed from [`Sensors`] samples (every 30 ms by default),
//! as defined in the project's reference (`paper.md`, section 3):
//!
//! - **velocity**: displacement of the trunk origin along the initial heading (the yaw of the
//!   first sample, projected on the ground plane) divided by the time between the first and the
//!   last sample (m/s);
//! - **vibration**: the sum over x, y, z of the (population) standard deviation of the trunk's
//!   linear acceleration, in g (9.80665 m/s^2); a constant offset such as gravity does not change
//!   it;
//! - **WSM** (wide stability margin): the signed distance (mm, positive inside) from the ground
//!   projection of the centre of mass to the convex hull of the ground projections of all four
//!   paws, averaged over the samples; the minimum over the samples is reported too;
//! - **static margin**: the same with only the paws in contact; samples with fewer than three
//!   paws in contact have a degenerate support (a segment, a point) and count with the negative
//!   distance to it; samples with no paw in contact are skipped;
//! - **duty factor** per leg: the fraction of samples in which the paw touches the ground;
//! - **fall**: the first sample in which the trunk is below a height or |roll| or |pitch| is past
//!   a limit; [`MetricsRecorder::record`] then returns the [`Fall`] so the caller stops early;
//! - **path** ([`PathMetrics`], [`MetricsRecorder::path`]): heading, yaw rate, lateral drift and the turning
//!   radius of the trunk's path;
//! - **contact phases** ([`ContactPhases`], [`MetricsRecorder::contact_phases`]): stride period and each leg's
//!   lift-off lag behind FL, measured from the paw contacts.
//!
//! Those are the defaults. [`MetricDefinition`] selects other definitions, for comparing the metrics' scale with
//! the paper's: variance instead of standard deviation, the acceleration's magnitude instead of its axes, the
//! WSM over the paws in contact, the CoM shifted along the trunk's heading. (Where the acceleration is measured and
//! how it is filtered are the plant's `PlantConfig::imu_point` and `accel_window_steps`.)
//!
//! The recorder keeps running sums only: recording a sample never allocates.

// Index loops over legs and axes read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use crate::{JointTargets, Plant, PlantError, STANDARD_GRAVITY, Sensors};

mod path;
mod phases;

pub use path::PathMetrics;
pub use phases::ContactPhases;

/// A 2-D point (m or any unit; the functions are unit-agnostic).
pub type Point2 = [f64; 2];

/// Twice the signed area of the triangle (o, a, b): positive if o -> a -> b turns left.
fn cross(o: Point2, a: Point2, b: Point2) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Distance from `p` to the segment `a`-`b`.
pub fn distance_to_segment(p: Point2, a: Point2, b: Point2) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Convex hull of up to 8 points, counter-clockwise, without collinear points (Andrew's
/// monotone chain). Writes the hull into `out` and returns its vertex count (0 for no points,
/// 1 or 2 for a degenerate hull). Points beyond the eighth are ignored.
pub fn convex_hull(points: &[Point2], out: &mut [Point2; 8]) -> usize {
    let n = points.len().min(8);
    let mut pts = [[0.0; 2]; 8];
    pts[..n].copy_from_slice(&points[..n]);
    let pts = &mut pts[..n];
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    if n <= 1 {
        out[..n].copy_from_slice(pts);
        return n;
    }
    let mut hull = [[0.0; 2]; 17];
    let mut k = 0;
    for &p in pts.iter() {
        while k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
            k -= 1;
        }
        hull[k] = p;
        k += 1;
    }
    let lower = k + 1;
    for &p in pts.iter().rev().skip(1) {
        while k >= lower && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
            k -= 1;
        }
        hull[k] = p;
        k += 1;
    }
    // The last point repeats the first.
    let m = (k - 1).max(1);
    // All points identical: the hull is that point.
    let m = if m == 2 && hull[0] == hull[1] { 1 } else { m };
    out[..m].copy_from_slice(&hull[..m]);
    m
}

/// Signed distance from `p` to the boundary of the convex polygon `poly` (vertices in either
/// winding): positive inside, negative outside. A polygon of 1 or 2 vertices (a point, a
/// segment) has no inside: the result is minus the distance to it. Returns NaN for no vertices.
pub fn signed_distance_to_convex_polygon(p: Point2, poly: &[Point2]) -> f64 {
    let n = poly.len();
    match n {
        0 => return f64::NAN,
        1 => {
            let d = [p[0] - poly[0][0], p[1] - poly[0][1]];
            return -(d[0] * d[0] + d[1] * d[1]).sqrt();
        }
        2 => return -distance_to_segment(p, poly[0], poly[1]),
        _ => {}
    }
    let mut area2 = 0.0;
    for i in 0..n {
        area2 += cross([0.0, 0.0], poly[i], poly[(i + 1) % n]);
    }
    let winding = if area2 >= 0.0 { 1.0 } else { -1.0 };
    let mut inside = true;
    let mut dmin = f64::INFINITY;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if winding * cross(a, b, p) < 0.0 {
            inside = false;
        }
        dmin = dmin.min(distance_to_segment(p, a, b));
    }
    if inside { dmin } else { -dmin }
}

/// Signed stability margin (m) of a ground point `com` for the support formed by `paws`
/// (ground projections): the signed distance to their convex hull.
pub fn stability_margin(com: Point2, paws: &[Point2]) -> f64 {
    let mut hull = [[0.0; 2]; 8];
    let m = convex_hull(paws, &mut hull);
    signed_distance_to_convex_polygon(com, &hull[..m])
}

/// Why an evaluation was stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FallReason {
    /// The trunk origin went below the height threshold (value in m).
    TrunkTooLow(f64),
    /// |roll| went past the limit (value in rad).
    Roll(f64),
    /// |pitch| went past the limit (value in rad).
    Pitch(f64),
}

/// A detected fall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fall {
    /// What was past its threshold.
    pub reason: FallReason,
    /// Simulation time of the sample that showed it (s).
    pub time: f64,
}

/// Fall detector thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallDetector {
    /// Minimum trunk origin height (m). Default 0.07 (standing: 0.144; trunk box half height
    /// 0.045, so lying on the belly puts the origin at about 0.045).
    pub min_trunk_height: f64,
    /// Maximum |roll| (rad). Default 40 deg.
    pub max_roll: f64,
    /// Maximum |pitch| (rad). Default 40 deg.
    pub max_pitch: f64,
}

impl Default for FallDetector {
    fn default() -> Self {
        Self {
            min_trunk_height: 0.07,
            max_roll: 40f64.to_radians(),
            max_pitch: 40f64.to_radians(),
        }
    }
}

impl FallDetector {
    /// Checks one sample.
    pub fn check(&self, s: &Sensors) -> Option<Fall> {
        let [roll, pitch, _] = s.orientation;
        let reason = if s.trunk_position[2] < self.min_trunk_height {
            FallReason::TrunkTooLow(s.trunk_position[2])
        } else if roll.abs() > self.max_roll {
            FallReason::Roll(roll)
        } else if pitch.abs() > self.max_pitch {
            FallReason::Pitch(pitch)
        } else {
            return None;
        };
        Some(Fall {
            reason,
            time: s.time,
        })
    }
}

/// The statistic of the trunk acceleration that [`GaitMetrics::vibration`] reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VibrationStatistic {
    /// Population standard deviation (g). The default.
    #[default]
    StandardDeviation,
    /// Population variance (g^2).
    Variance,
}

/// Which acceleration signal the statistic is taken of.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VibrationAxes {
    /// Each of x, y, z separately, summed. The default.
    #[default]
    SumOfAxes,
    /// The magnitude of the acceleration vector (gravity excluded).
    Magnitude,
}

/// Which paws span the polygon of [`GaitMetrics::wsm_mean`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WsmSupport {
    /// All four paws, in the air or not (the wide stability margin). The default.
    #[default]
    AllPaws,
    /// Only the paws in contact (then the WSM equals the static margin; samples without contact are skipped).
    ContactPaws,
}

/// How the gait metrics are defined. The default is the definition of the module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MetricDefinition {
    /// Standard deviation or variance.
    pub vibration_statistic: VibrationStatistic,
    /// Per axis or magnitude.
    pub vibration_axes: VibrationAxes,
    /// The support polygon of the WSM.
    pub wsm_support: WsmSupport,
    /// Shift (m) of the centre of mass along the trunk's heading before the margins are taken, e.g. to stand for a
    /// robot whose head is further forward than the model's. Default 0.
    pub com_shift: f64,
}

/// Recorder settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsConfig {
    /// Time between samples (s). Default 0.03.
    pub sample_interval: f64,
    /// Fall thresholds.
    pub fall: FallDetector,
    /// The definitions of vibration and WSM. Default: the module's.
    pub definition: MetricDefinition,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            sample_interval: 0.03,
            fall: FallDetector::default(),
            definition: MetricDefinition::default(),
        }
    }
}

/// The metrics of one evaluation. See the module documentation for the definitions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitMetrics {
    /// Time between the first and the last sample (s).
    pub duration: f64,
    /// Forward velocity along the initial heading (m/s).
    pub velocity: f64,
    /// Sum of the standard deviations of trunk acceleration on x, y, z (g), or what
    /// [`MetricsConfig::definition`] selects.
    pub vibration: f64,
    /// Mean wide stability margin (mm) (all paws, unless [`MetricsConfig::definition`] says otherwise).
    pub wsm_mean: f64,
    /// Minimum wide stability margin (mm).
    pub wsm_min: f64,
    /// Mean classic static margin, paws in contact only (mm); NaN if no sample had a contact.
    pub static_margin_mean: f64,
    /// Minimum classic static margin (mm); NaN if no sample had a contact.
    pub static_margin_min: f64,
    /// Fraction of samples with each paw in contact, [`crate::LEGS`] order.
    pub duty_factor: [f64; 4],
    /// Number of samples recorded.
    pub samples: usize,
    /// The fall that ended the evaluation, if any.
    pub fall: Option<Fall>,
}

/// Running mean and variance (Welford).
#[derive(Clone, Copy, Debug, Default)]
struct Welford {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Welford {
    fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }
    fn var(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.m2 / self.n as f64).max(0.0)
        }
    }
    fn std(&self) -> f64 {
        self.var().sqrt()
    }
}

/// Accumulates [`Sensors`] samples into [`GaitMetrics`]. Feed it every
/// [`MetricsConfig::sample_interval`] (use [`MetricsRecorder::is_due`]); it never allocates.
#[derive(Clone, Debug)]
pub struct MetricsRecorder {
    cfg: MetricsConfig,
    first: Option<Sensors>,
    last: Option<Sensors>,
    samples: usize,
    accel: [Welford; 3],
    accel_magnitude: Welford,
    wsm_n: usize,
    wsm_sum: f64,
    wsm_min: f64,
    sm_sum: f64,
    sm_min: f64,
    sm_n: usize,
    contacts: [usize; 4],
    fall: Option<Fall>,
    path: path::PathRecorder,
    phases: phases::PhaseRecorder,
}

impl MetricsRecorder {
    /// A recorder with the given settings.
    pub fn new(cfg: MetricsConfig) -> Self {
        Self {
            cfg,
            first: None,
            last: None,
            samples: 0,
            accel: [Welford::default(); 3],
            accel_magnitude: Welford::default(),
            wsm_n: 0,
            wsm_sum: 0.0,
            wsm_min: f64::INFINITY,
            sm_sum: 0.0,
            sm_min: f64::INFINITY,
            sm_n: 0,
            contacts: [0; 4],
            fall: None,
            path: path::PathRecorder::default(),
            phases: phases::PhaseRecorder::default(),
        }
    }

    /// Forgets all samples (same settings).
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }

    /// The settings.
    pub fn config(&self) -> &MetricsConfig {
        &self.cfg
    }

    /// Whether a sample is due at simulation step `step` of length `dt` (samples at t = 0,
    /// interval, 2 interval, ... rounded to the nearest step).
    pub fn is_due(&self, step: u64, dt: f64) -> bool {
        let every = (self.cfg.sample_interval / dt).round().max(1.0) as u64;
        step.is_multiple_of(every)
    }

    /// Records one sample. Returns the fall if this sample shows one (or one was already
    /// detected): the caller should stop the evaluation. Samples after a fall are ignored.
    pub fn record(&mut self, s: &Sensors) -> Option<Fall> {
        if self.fall.is_some() {
            return self.fall;
        }
        if self.first.is_none() {
            self.first = Some(*s);
        }
        self.last = Some(*s);
        self.samples += 1;
        let mut mag2 = 0.0;
        for k in 0..3 {
            let a = s.trunk_acceleration[k] / STANDARD_GRAVITY;
            self.accel[k].push(a);
            mag2 += a * a;
        }
        self.accel_magnitude.push(mag2.sqrt());
        let def = self.cfg.definition;
        let yaw = s.orientation[2];
        let com = [
            s.com[0] + def.com_shift * yaw.cos(),
            s.com[1] + def.com_shift * yaw.sin(),
        ];
        let paws: [Point2; 4] =
            std::array::from_fn(|i| [s.paw_position[i][0], s.paw_position[i][1]]);
        if def.wsm_support == WsmSupport::AllPaws {
            let wsm = stability_margin(com, &paws) * 1000.0;
            self.wsm_sum += wsm;
            self.wsm_min = self.wsm_min.min(wsm);
            self.wsm_n += 1;
        }
        let mut support = [[0.0; 2]; 4];
        let mut n = 0;
        for leg in 0..4 {
            if s.paw_contact[leg] {
                support[n] = paws[leg];
                n += 1;
                self.contacts[leg] += 1;
            }
        }
        if n > 0 {
            let sm = stability_margin(com, &support[..n]) * 1000.0;
            self.sm_sum += sm;
            self.sm_min = self.sm_min.min(sm);
            self.sm_n += 1;
            if def.wsm_support == WsmSupport::ContactPaws {
                self.wsm_sum += sm;
                self.wsm_min = self.wsm_min.min(sm);
                self.wsm_n += 1;
            }
        }
        let stride_ended = self.phases.record(s);
        self.path.record(s, stride_ended);
        self.fall = self.cfg.fall.check(s);
        self.fall
    }

    /// Heading, yaw rate, drift and turning radius of the samples so far.
    pub fn path(&self) -> PathMetrics {
        self.path.finish()
    }

    /// Stride period and phase relations of the paw contacts so far.
    pub fn contact_phases(&self) -> ContactPhases {
        self.phases.finish()
    }

    /// The metrics of the samples so far. With no samples every value is 0 (margins NaN).
    pub fn finish(&self) -> GaitMetrics {
        let (Some(first), Some(last)) = (self.first, self.last) else {
            return GaitMetrics {
                duration: 0.0,
                velocity: 0.0,
                vibration: 0.0,
                wsm_mean: f64::NAN,
                wsm_min: f64::NAN,
                static_margin_mean: f64::NAN,
                static_margin_min: f64::NAN,
                duty_factor: [0.0; 4],
                samples: 0,
                fall: None,
            };
        };
        let duration = last.time - first.time;
        let yaw = first.orientation[2];
        let heading = [yaw.cos(), yaw.sin()];
        let dx = last.trunk_position[0] - first.trunk_position[0];
        let dy = last.trunk_position[1] - first.trunk_position[1];
        let velocity = if duration > 0.0 {
            (dx * heading[0] + dy * heading[1]) / duration
        } else {
            0.0
        };
        let n = self.samples as f64;
        let (sm_mean, sm_min) = if self.sm_n > 0 {
            (self.sm_sum / self.sm_n as f64, self.sm_min)
        } else {
            (f64::NAN, f64::NAN)
        };
        let def = self.cfg.definition;
        let vibration = match (def.vibration_axes, def.vibration_statistic) {
            (VibrationAxes::SumOfAxes, VibrationStatistic::StandardDeviation) => {
                self.accel.iter().map(Welford::std).sum()
            }
            (VibrationAxes::SumOfAxes, VibrationStatistic::Variance) => {
                self.accel.iter().map(Welford::var).sum()
            }
            (VibrationAxes::Magnitude, VibrationStatistic::StandardDeviation) => {
                self.accel_magnitude.std()
            }
            (VibrationAxes::Magnitude, VibrationStatistic::Variance) => self.accel_magnitude.var(),
        };
        let (wsm_mean, wsm_min) = if self.wsm_n > 0 {
            (self.wsm_sum / self.wsm_n as f64, self.wsm_min)
        } else {
            (f64::NAN, f64::NAN)
        };
        GaitMetrics {
            duration,
            velocity,
            vibration,
            wsm_mean,
            wsm_min,
            static_margin_mean: sm_mean,
            static_margin_min: sm_min,
            duty_factor: std::array::from_fn(|i| self.contacts[i] as f64 / n),
            samples: self.samples,
            fall: self.fall,
        }
    }
}

/// Runs one evaluation on `plant`: reset, then for `duration` seconds call `control(t,
/// &mut targets)` before every step (t = time at the start of the step), sample the sensors
/// when due, and stop early on a fall. A convenience for tests, benchmarks and simple callers;
/// the co-simulation master runs its own loop.
pub fn evaluate(
    plant: &mut Plant,
    duration: f64,
    cfg: &MetricsConfig,
    mut control: impl FnMut(f64, &mut JointTargets),
) -> Result<GaitMetrics, PlantError> {
    plant.reset();
    let dt = plant.config().dt;
    let steps = (duration / dt).round() as u64;
    let mut rec = MetricsRecorder::new(*cfg);
    let mut targets = plant.targets();
    for k in 0..=steps {
        if rec.is_due(k, dt) && rec.record(&plant.sense()).is_some() {
            break;
        }
        if k == steps {
            break;
        }
        control(plant.time(), &mut targets);
        plant.set_targets(&targets)?;
        plant.step()?;
    }
    Ok(rec.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: [Point2; 4] = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]];

    #[test]
    fn centre_of_square_is_half_side() {
        let d = stability_margin([0.0, 0.0], &SQUARE);
        assert!((d - 0.1).abs() < 1e-12, "{d}");
        // Off centre, inside: nearest edge.
        let d = stability_margin([0.07, 0.02], &SQUARE);
        assert!((d - 0.03).abs() < 1e-12, "{d}");
    }

    #[test]
    fn outside_is_negative() {
        let d = stability_margin([0.15, 0.0], &SQUARE);
        assert!((d + 0.05).abs() < 1e-12, "{d}");
        // Beyond a corner: distance to the corner.
        let d = stability_margin([0.13, 0.14], &SQUARE);
        assert!((d + 0.05).abs() < 1e-12, "{d}");
    }

    #[test]
    fn winding_and_order_do_not_matter() {
        let cw: Vec<Point2> = SQUARE.iter().rev().copied().collect();
        let crossed = [SQUARE[0], SQUARE[2], SQUARE[1], SQUARE[3]];
        for poly in [&cw[..], &crossed[..]] {
            let d = stability_margin([0.05, 0.0], poly);
            assert!((d - 0.05).abs() < 1e-12, "{d}");
        }
        // signed_distance on a clockwise polygon directly.
        let d = signed_distance_to_convex_polygon([0.0, 0.0], &cw);
        assert!((d - 0.1).abs() < 1e-12);
    }

    #[test]
    fn triangle_and_degenerate_supports() {
        let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        // Incentre of the right triangle with legs 1: r = (a + b - c) / 2.
        let r = (2.0 - 2f64.sqrt()) / 2.0;
        let d = stability_margin([r, r], &tri);
        assert!((d - r).abs() < 1e-12, "{d}");
        // Two paws: a segment, always <= 0.
        let d = stability_margin([0.5, 0.3], &[[0.0, 0.0], [1.0, 0.0]]);
        assert!((d + 0.3).abs() < 1e-12, "{d}");
        // Collinear four points collapse to a segment.
        let pts = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.0], [0.25, 0.0]];
        let mut hull = [[0.0; 2]; 8];
        assert_eq!(convex_hull(&pts, &mut hull), 2);
        // One point.
        let d = stability_margin([3.0, 4.0], &[[0.0, 0.0]]);
        assert!((d + 5.0).abs() < 1e-12);
        assert!(stability_margin([0.0, 0.0], &[]).is_nan());
    }

    #[test]
    fn hull_drops_inner_points() {
        let pts = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]];
        let mut hull = [[0.0; 2]; 8];
        let m = convex_hull(&pts, &mut hull);
        assert_eq!(m, 4);
        assert!(!hull[..m].contains(&[1.0, 0.5]));
    }

    fn sample(t: f64, x: f64, acc: [f64; 3]) -> Sensors {
        Sensors {
            time: t,
            trunk_position: [x, 0.0, 0.14],
            trunk_acceleration: acc,
            com: [x, 0.0, 0.14],
            paw_position: [
                [x + 0.1, 0.05, 0.017],
                [x + 0.1, -0.05, 0.017],
                [x - 0.1, 0.05, 0.017],
                [x - 0.1, -0.05, 0.017],
            ],
            paw_contact: [true, true, true, false],
            ..Default::default()
        }
    }

    #[test]
    fn constant_acceleration_gives_zero_vibration_and_known_velocity() {
        let mut r = MetricsRecorder::new(MetricsConfig::default());
        for i in 0..=400 {
            let t = i as f64 * 0.03;
            // 0.05 m/s forward; constant acceleration (gravity-like offset included).
            assert!(r.record(&sample(t, 0.05 * t, [0.3, -0.2, 9.8])).is_none());
        }
        let m = r.finish();
        assert!(m.vibration.abs() < 1e-9, "{}", m.vibration);
        assert!((m.velocity - 0.05).abs() < 1e-9, "{}", m.velocity);
        assert!((m.duration - 12.0).abs() < 1e-9);
        // CoM at the centre of a 0.2 x 0.1 rectangle: WSM 50 mm every sample.
        assert!((m.wsm_mean - 50.0).abs() < 1e-6, "{}", m.wsm_mean);
        assert!((m.wsm_min - 50.0).abs() < 1e-6);
        // Three paws in contact (FL, FR, HL): triangle, CoM on its hypotenuse -> margin 0.
        assert!(
            m.static_margin_mean.abs() < 1e-6,
            "{}",
            m.static_margin_mean
        );
        assert_eq!(m.duty_factor, [1.0, 1.0, 1.0, 0.0]);
        assert_eq!(m.samples, 401);
    }

    #[test]
    fn alternating_acceleration_gives_known_vibration() {
        let mut r = MetricsRecorder::new(MetricsConfig::default());
        for i in 0..100 {
            let a = if i % 2 == 0 { 1.0 } else { -1.0 } * STANDARD_GRAVITY;
            r.record(&sample(i as f64 * 0.03, 0.0, [a, 0.0, 2.0 * a]));
        }
        // std of +-1 g is 1 g on x, 2 g on z.
        let v = r.finish().vibration;
        assert!((v - 3.0).abs() < 1e-9, "{v}");
    }

    #[test]
    fn velocity_follows_initial_heading() {
        let mut r = MetricsRecorder::new(MetricsConfig::default());
        let yaw = 90f64.to_radians();
        for i in 0..=10 {
            let mut s = sample(i as f64 * 0.1, 0.0, [0.0; 3]);
            s.orientation[2] = yaw;
            // Moving along +y (= forward for this heading) at 0.2 m/s and along x at 1 m/s.
            s.trunk_position = [i as f64 * 0.1, i as f64 * 0.02, 0.14];
            r.record(&s);
        }
        let v = r.finish().velocity;
        assert!((v - 0.2).abs() < 1e-9, "{v}");
    }

    #[test]
    fn fall_is_detected_and_stops_recording() {
        let mut r = MetricsRecorder::new(MetricsConfig::default());
        assert!(r.record(&sample(0.0, 0.0, [0.0; 3])).is_none());
        let mut s = sample(0.03, 0.0, [0.0; 3]);
        s.orientation[0] = 50f64.to_radians();
        let f = r.record(&s).expect("roll 50 deg is a fall");
        assert!(matches!(f.reason, FallReason::Roll(_)));
        assert_eq!(f.time, 0.03);
        let mut low = sample(0.06, 0.0, [0.0; 3]);
        low.trunk_position[2] = 0.03;
        assert_eq!(r.record(&low), Some(f));
        assert_eq!(r.finish().samples, 2);
        assert_eq!(r.finish().fall, Some(f));
        let d = FallDetector::default();
        assert!(matches!(
            d.check(&low).map(|f| f.reason),
            Some(FallReason::TrunkTooLow(_))
        ));
        let mut pitched = sample(0.0, 0.0, [0.0; 3]);
        pitched.orientation[1] = -0.8;
        assert!(matches!(
            d.check(&pitched).map(|f| f.reason),
            Some(FallReason::Pitch(_))
        ));
    }

    #[test]
    fn vibration_and_wsm_definitions() {
        let def = |d: MetricDefinition| {
            let mut r = MetricsRecorder::new(MetricsConfig {
                definition: d,
                ..MetricsConfig::default()
            });
            for i in 0..100 {
                // +-3 g on x and +-4 g on z, in phase: magnitude 5 g every sample.
                let a = if i % 2 == 0 { 1.0 } else { -1.0 } * STANDARD_GRAVITY;
                r.record(&sample(i as f64 * 0.03, 0.0, [3.0 * a, 0.0, 4.0 * a]));
            }
            r.finish()
        };
        let sd = def(MetricDefinition::default());
        assert!((sd.vibration - 7.0).abs() < 1e-9, "{}", sd.vibration);
        let var = def(MetricDefinition {
            vibration_statistic: VibrationStatistic::Variance,
            ..Default::default()
        });
        assert!((var.vibration - 25.0).abs() < 1e-9, "{}", var.vibration);
        // The magnitude is a constant 5 g: no vibration at all.
        let mag = def(MetricDefinition {
            vibration_axes: VibrationAxes::Magnitude,
            ..Default::default()
        });
        assert!(mag.vibration.abs() < 1e-9, "{}", mag.vibration);
        // Contact paws FL, FR, HL: the CoM is on the triangle's hypotenuse (margin 0), 50 mm inside the
        // rectangle of all four.
        assert!((sd.wsm_mean - 50.0).abs() < 1e-6);
        let contact = def(MetricDefinition {
            wsm_support: WsmSupport::ContactPaws,
            ..Default::default()
        });
        assert!(contact.wsm_mean.abs() < 1e-6, "{}", contact.wsm_mean);
        assert_eq!(contact.wsm_mean, contact.static_margin_mean);
        // CoM 70 mm forward (heading +x): 30 mm from the front edge of the 200 x 100 mm rectangle.
        let shifted = def(MetricDefinition {
            com_shift: 0.07,
            ..Default::default()
        });
        assert!(
            (shifted.wsm_mean - 30.0).abs() < 1e-6,
            "{}",
            shifted.wsm_mean
        );
    }

    #[test]
    fn due_every_30_steps() {
        let r = MetricsRecorder::new(MetricsConfig::default());
        let due: Vec<u64> = (0..100).filter(|&k| r.is_due(k, 0.001)).collect();
        assert_eq!(due, vec![0, 30, 60, 90]);
    }
}
