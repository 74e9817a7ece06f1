//! The gait problem of the paper: 7 CPG parameters, 8 posture constraints with their repair, and the fitness.
//!
//! Pure and cheap: no simulation here. The evaluator ([`crate::evaluate`]) runs the co-simulation and hands
//! the measured metrics to [`Fitness::of_metrics`].
//!
//! # Constraints (ours; the paper says only that there are 8 on OFL, OHL, KFL, KHL)
//! For the fore and the hind leg, at both ends of the hip sweep (`O - A` and `O + A`, `A = sqrt(mu)`) with the
//! knee at its stance angle `K`, the hip-to-ground height `h` of a leg standing on its paw must satisfy
//! `h_min <= h <= h_max`: the trunk clears the ground and the paw still reaches it. 2 legs x 2 ends x 2 bounds
//! = 8 constraints, each normalised by `h_max - h_min`. The heights come from the robot's URDF
//! ([`LegGeometry::from_robot`]: the J2 + J3 joint origins give the knee, the paw sphere the paw; on the
//! ERS-7 the numbers of `models/README.md`). `h_min`/`h_max` are calibrated on the ERS-7 so that a uniform
//! sample of Table 1's box is about 25 % feasible (the paper's 4.2x time ratio between its two methods
//! suggests about that share); another robot gets them scaled by its leg length ([`GaitProblem::for_robot`]).
//!
//! # Repair
//! The paper's repair changes only O and K. Ours moves each infeasible leg pair's (O, K) to the nearest feasible
//! point (distance normalised by the bounds) on a fine grid, then polishes by bisection toward the original
//! point; the amplitude and frequency are left alone. Because `h_min` is low enough for a straight leg to
//! clear it even at a 60 deg sweep, every amplitude in the bounds has a feasible (O, K).

use plant::UrdfSource;
use plant::metrics::GaitMetrics;
use plant::model::RobotSpec;

use evo::{Problem, RepairError};

/// The CPG FMU's Enumeration parameter choosing the gait it starts in (`walk`, the crawl, by default).
pub const GAIT_PARAMETER: &str = "gait";

/// The gait a session optimizes (`--gait NAME`), resolved against the FMU's `gait` parameter: its item name
/// and value.
///
/// What changes for a gait other than the paper's crawl (`walk`), and what does not:
/// - **the same bounds** (Table 1, the FMU's declared ranges): at the two-beat gaits' duty factor 0.5 the
///   period is `2 pi / omega_sw`, so Table 1's omega_sw of 1-12 rad/s gives strides of 6.3 s down to 0.52 s
///   (the crawl's 12.6-1.05 s); faster strides come from the `drive` input, not from the tuned parameters;
/// - **the same 8 posture constraints**: they bound the hip height of a leg standing on its paw at both ends of
///   its sweep, geometry that holds whatever the phase relations between the legs;
/// - **the same fitness terms**, `--min-static-margin` included: the CPG commands two legs in stance at a time
///   in a trot, but the paws do not follow that exactly (measured on the tree engine, the best trot of the
///   30 x 15 study in the README, "Gaits in the optimizer": paw duty factors 0.62-0.81, a mean static margin
///   of 22 mm), so a static-margin floor is not impossible for a two-beat gait and is left to the user.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SessionGait {
    /// The item name (`trot`).
    pub name: String,
    /// Its value in the FMU's Enumeration (2).
    pub value: i32,
}

/// Names of the 7 optimised parameters, in chromosome order (the FMU's variable names).
pub const PARAMETERS: [&str; 7] = ["muFL", "OFL", "muHL", "OHL", "omega_sw", "KFL", "KHL"];

/// Table 1 of the paper, decoded (see `shared/reference/paper.md`).
pub const TABLE1_BOUNDS: [(f64, f64); 7] = [
    (1e-4, 3600.0),
    (-40.0, 20.0),
    (1e-4, 3600.0),
    (-20.0, 40.0),
    (1.0, 12.0),
    (-30.0, 127.0),
    (5.0, 127.0),
];

const MU_F: usize = 0;
const O_F: usize = 1;
const MU_H: usize = 2;
const O_H: usize = 3;
const K_F: usize = 5;
const K_H: usize = 6;

/// Leg geometry in the sagittal plane (m), read from the robot's URDF ([`LegGeometry::from_robot`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegGeometry {
    /// Knee (J3 axis) relative to hip (J1 axis), x forward, z up, at zero joint angles.
    pub knee: (f64, f64),
    /// Paw centre relative to knee at zero joint angles.
    pub paw: (f64, f64),
    /// Paw sphere radius.
    pub paw_radius: f64,
    /// +1 if positive J1/J3 rotate the paw backward (axis +y, hind legs), -1 if forward (axis -y, fore legs).
    pub axis_sign: f64,
}

/// Why a URDF's legs do not fit the planar leg model of the constraints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{urdf}: {problem}; the gait constraints need each leg's J1 and J3 to turn about the trunk's y axis (axis 0 1 0 or 0 -1 0), joint origins without rotation (rpy 0 0 0), and left and right legs alike (see README: your own robot)"
)]
pub struct GeometryError {
    /// The URDF (file name or label).
    pub urdf: String,
    /// What does not fit.
    pub problem: String,
}

fn rotate_y(phi: f64, (x, z): (f64, f64)) -> (f64, f64) {
    let (s, c) = phi.sin_cos();
    (x * c + z * s, -x * s + z * c)
}

impl LegGeometry {
    /// The sagittal geometry of leg `leg` ([`plant::LEGS`] order) of a checked robot description:
    /// the knee is the sum of the J2 and J3 joint origins, the paw the paw sphere's centre in the lower leg,
    /// the sign that of J1's axis. Refuses legs the planar model cannot describe.
    pub fn from_robot(
        spec: &RobotSpec,
        urdf: &str,
        leg: usize,
    ) -> Result<LegGeometry, GeometryError> {
        let fail = |problem: String| GeometryError {
            urdf: urdf.to_string(),
            problem,
        };
        let joints = &spec.joints[leg];
        let urdf_joint = |j: usize| &spec.robot.joints[joints[j].urdf_index];
        for (j, joint) in joints.iter().enumerate() {
            let rpy = urdf_joint(j).origin.rpy.0;
            if rpy != [0.0; 3] {
                return Err(fail(format!("joint {} has origin rpy {rpy:?}", joint.name)));
            }
        }
        let axis_y = |j: usize| -> Result<f64, GeometryError> {
            let a = urdf_joint(j).axis.xyz.0;
            if a[0] == 0.0 && a[2] == 0.0 && a[1].abs() == 1.0 {
                Ok(a[1])
            } else {
                Err(fail(format!("joint {} has axis {a:?}", joints[j].name)))
            }
        };
        let sign = axis_y(0)?;
        if axis_y(2)? != sign {
            return Err(fail(format!(
                "joints {} and {} turn in opposite senses",
                joints[0].name, joints[2].name
            )));
        }
        let o2 = urdf_joint(1).origin.xyz.0;
        let o3 = urdf_joint(2).origin.xyz.0;
        let paw = &spec.paws[leg];
        Ok(LegGeometry {
            knee: (o2[0] + o3[0], o2[2] + o3[2]),
            paw: (paw.center[0], paw.center[2]),
            paw_radius: paw.radius,
            axis_sign: sign,
        })
    }

    /// The fore (FL) and hind (HL) leg geometry of a robot, checked against the right legs (FR, HR) so that
    /// one offset and knee angle per girdle describe both of its legs.
    pub fn girdles(
        spec: &RobotSpec,
        urdf: &str,
    ) -> Result<(LegGeometry, LegGeometry), GeometryError> {
        let [fl, fr, hl, hr] = [0, 1, 2, 3].map(|leg| LegGeometry::from_robot(spec, urdf, leg));
        let (fl, fr, hl, hr) = (fl?, fr?, hl?, hr?);
        for (l, r, names) in [(fl, fr, "FL and FR"), (hl, hr, "HL and HR")] {
            let far = [
                l.knee.0 - r.knee.0,
                l.knee.1 - r.knee.1,
                l.paw.0 - r.paw.0,
                l.paw.1 - r.paw.1,
                l.paw_radius - r.paw_radius,
                l.axis_sign - r.axis_sign,
            ]
            .iter()
            .any(|d| d.abs() > 1e-6);
            if far {
                return Err(GeometryError {
                    urdf: urdf.to_string(),
                    problem: format!("legs {names} differ in the sagittal plane ({l:?} vs {r:?})"),
                });
            }
        }
        Ok((fl, hl))
    }

    /// Height of the hip above the ground when the leg stands on its paw, for J1 = `hip_deg` and
    /// J3 = `knee_deg` (J2 = 0), trunk level.
    pub fn hip_height(&self, hip_deg: f64, knee_deg: f64) -> f64 {
        let phi1 = self.axis_sign * hip_deg.to_radians();
        let phi3 = self.axis_sign * knee_deg.to_radians();
        let (px, pz) = rotate_y(phi3, self.paw);
        let (_, z) = rotate_y(phi1, (self.knee.0 + px, self.knee.1 + pz));
        -z + self.paw_radius
    }
}

/// The gait problem's settings.
#[derive(Debug, Clone)]
pub struct GaitProblem {
    /// Parameter bounds in chromosome order ([`PARAMETERS`]).
    pub bounds: Vec<(f64, f64)>,
    /// Lowest allowed hip height (m).
    pub h_min: f64,
    /// Highest allowed hip height (m).
    pub h_max: f64,
    /// Fore leg geometry (from the URDF).
    pub fore: LegGeometry,
    /// Hind leg geometry (from the URDF).
    pub hind: LegGeometry,
}

/// Lowest hip height on the ERS-7 (m): the trunk box (0.09 m tall, centred on the hips) keeps about 5 mm of
/// ground clearance. With `ERS7_H_MAX` this leaves 26 % of a uniform sample of Table 1's box feasible
/// (measured on 20 000 samples) and every amplitude up to 60 deg repairable. Other robots get it scaled by
/// their leg length ([`GaitProblem::for_robot`]).
pub const ERS7_H_MIN: f64 = 0.05;
/// Highest hip height on the ERS-7 (m): a little above the highest its legs reach (0.152 m, hind leg with a
/// slightly bent knee), so a sweep whose paw cannot reach the ground when the other legs stand is excluded.
pub const ERS7_H_MAX: f64 = 0.155;

/// Mean straight-leg hip height of the fore and hind legs (m): the robot's leg length for the constraints.
fn straight_leg_height(fore: &LegGeometry, hind: &LegGeometry) -> f64 {
    0.5 * (fore.hip_height(0.0, 0.0) + hind.hip_height(0.0, 0.0))
}

fn ers7_girdles() -> (LegGeometry, LegGeometry) {
    let label = UrdfSource::Ers7.label().display().to_string();
    let spec = UrdfSource::Ers7
        .load()
        .expect("the built-in ERS-7 URDF is checked by the tests");
    LegGeometry::girdles(&spec, &label).expect("the built-in ERS-7 URDF fits the leg model")
}

impl Default for GaitProblem {
    /// The problem on the built-in ERS-7 with Table 1's bounds.
    fn default() -> Self {
        let (fore, hind) = ers7_girdles();
        GaitProblem {
            bounds: TABLE1_BOUNDS.to_vec(),
            h_min: ERS7_H_MIN,
            h_max: ERS7_H_MAX,
            fore,
            hind,
        }
    }
}

impl GaitProblem {
    /// The problem on another robot (Table 1's bounds; set `bounds` after): the leg geometry from its URDF,
    /// and the ERS-7's hip-height band scaled by the ratio of its straight-leg hip height to the ERS-7's, so
    /// that a uniformly scaled ERS-7 has the same feasible joint angles. On the ERS-7 the ratio is exactly 1.
    pub fn for_robot(spec: &RobotSpec, urdf: &str) -> Result<GaitProblem, GeometryError> {
        let (fore, hind) = LegGeometry::girdles(spec, urdf)?;
        let (ers7_fore, ers7_hind) = ers7_girdles();
        let scale = straight_leg_height(&fore, &hind) / straight_leg_height(&ers7_fore, &ers7_hind);
        if !(scale.is_finite() && scale > 0.0) {
            return Err(GeometryError {
                urdf: urdf.to_string(),
                problem: format!(
                    "the straight legs would put the hips {:.4} m above the ground",
                    straight_leg_height(&fore, &hind)
                ),
            });
        }
        Ok(GaitProblem {
            bounds: TABLE1_BOUNDS.to_vec(),
            h_min: ERS7_H_MIN * scale,
            h_max: ERS7_H_MAX * scale,
            fore,
            hind,
        })
    }

    /// The two hip heights (both ends of the sweep) of one girdle.
    fn heights(leg: &LegGeometry, mu: f64, offset: f64, knee: f64) -> [f64; 2] {
        let a = mu.max(0.0).sqrt();
        [
            leg.hip_height(offset - a, knee),
            leg.hip_height(offset + a, knee),
        ]
    }

    fn girdle_constraints(&self, leg: &LegGeometry, mu: f64, o: f64, k: f64, g: &mut [f64]) {
        let scale = self.h_max - self.h_min;
        for (i, h) in Self::heights(leg, mu, o, k).into_iter().enumerate() {
            g[2 * i] = (self.h_min - h) / scale;
            g[2 * i + 1] = (h - self.h_max) / scale;
        }
    }

    fn girdle_feasible(&self, leg: &LegGeometry, mu: f64, o: f64, k: f64) -> bool {
        let mut g = [0.0; 4];
        self.girdle_constraints(leg, mu, o, k, &mut g);
        g.iter().all(|v| *v <= 0.0)
    }

    /// Moves (O, K) of one girdle to the nearest feasible point; `None` if there is none.
    fn repair_girdle(
        &self,
        leg: &LegGeometry,
        mu: f64,
        (o, k): (f64, f64),
        o_bounds: (f64, f64),
        k_bounds: (f64, f64),
    ) -> Option<(f64, f64)> {
        if self.girdle_feasible(leg, mu, o, k) {
            return Some((o, k));
        }
        const N: usize = 120;
        let (ro, rk) = (o_bounds.1 - o_bounds.0, k_bounds.1 - k_bounds.0);
        let mut best: Option<(f64, (f64, f64))> = None;
        for i in 0..=N {
            let oi = o_bounds.0 + ro * i as f64 / N as f64;
            for j in 0..=N {
                let kj = k_bounds.0 + rk * j as f64 / N as f64;
                let d = ((oi - o) / ro).powi(2) + ((kj - k) / rk).powi(2);
                if best.is_some_and(|(bd, _)| bd <= d) {
                    continue;
                }
                if self.girdle_feasible(leg, mu, oi, kj) {
                    best = Some((d, (oi, kj)));
                }
            }
        }
        let (_, (mut fo, mut fk)) = best?;
        // Polish: move from the feasible grid point toward the original while it stays feasible.
        let (mut lo, mut hi) = (0.0f64, 1.0f64); // fraction of the way back to the original
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            let (mo, mk) = (fo + (o - fo) * mid, fk + (k - fk) * mid);
            if self.girdle_feasible(leg, mu, mo, mk) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        fo += (o - fo) * lo;
        fk += (k - fk) * lo;
        Some((fo, fk))
    }
}

impl Problem for GaitProblem {
    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn n_constraints(&self) -> usize {
        8
    }

    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        self.girdle_constraints(&self.fore, x[MU_F], x[O_F], x[K_F], &mut g[0..4]);
        self.girdle_constraints(&self.hind, x[MU_H], x[O_H], x[K_H], &mut g[4..8]);
    }

    fn repair(&self, x: &mut [f64]) -> Result<(), RepairError> {
        let b = &self.bounds;
        for (leg, mu, oi, ki) in [(&self.fore, MU_F, O_F, K_F), (&self.hind, MU_H, O_H, K_H)] {
            match self.repair_girdle(leg, x[mu], (x[oi], x[ki]), b[oi], b[ki]) {
                Some((o, k)) => {
                    x[oi] = o;
                    x[ki] = k;
                }
                None => {
                    return Err(RepairError::Failed(format!(
                        "no offset/knee in the bounds keeps the {} hip between {} and {} m with amplitude {:.1} deg",
                        if leg.axis_sign < 0.0 { "fore" } else { "hind" },
                        self.h_min,
                        self.h_max,
                        x[mu].max(0.0).sqrt()
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Weights of the paper's fitness `f = Wa fa / fa_max + Wv v_min / v + Wwsm exp(-WSM / WSM_max)` (minimised), plus
/// an optional penalty for a mean static margin below a minimum (off by default).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Fitness {
    /// `Wa / fa_max` (1/g).
    pub vibration_weight: f64,
    /// `Wv * v_min` (m/s).
    pub velocity_weight: f64,
    /// `Wwsm`.
    pub wsm_weight: f64,
    /// `WSM_max` (mm).
    pub wsm_max: f64,
    /// Velocities below this (m/s) count as this in `v_min / v` (so standing still cannot divide by zero)...
    pub velocity_floor: f64,
    /// ...plus this many fitness units per m/s below the floor, so walking backward scores worse than standing.
    pub backward_slope: f64,
    /// Added to the fitness of a gait whose robot fell (plus the share of the evaluation it missed).
    pub fall_penalty: f64,
    /// If set: the smallest acceptable mean static margin (mm, paws in contact). A gait below it gets
    /// `static_margin_penalty` per mm short (a soft constraint: the margin is only known after simulating, so it
    /// cannot be one of the GA's pre-simulation constraints). Default none.
    pub min_static_margin: Option<f64>,
    /// Fitness units per mm of mean static margin below `min_static_margin`. Default 0.01 (a gait 10 mm short
    /// loses about what 0.16 g more vibration costs).
    pub static_margin_penalty: f64,
    /// If set (`--target-speed V`): reach this speed instead of the fastest one; the velocity term
    /// `velocity_weight / v` becomes `weight |v - V| / V`. Default none (the paper's fitness).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_speed: Option<SpeedTarget>,
}

/// A speed to reach (`--target-speed V`, `--target-speed-weight W`): with the vibration and stability terms
/// unchanged, the optimizer looks for the calmest, most stable gait at that speed rather than the fastest.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpeedTarget {
    /// The speed (m/s, positive).
    pub speed: f64,
    /// Fitness units per relative speed error: at the default 1, a gait 10 % off the target loses 0.1,
    /// about what 0.16 g more vibration costs (the vibration weight is 0.63 / g).
    pub weight: f64,
}

impl SpeedTarget {
    /// The weight when none is given.
    pub const DEFAULT_WEIGHT: f64 = 1.0;
}

impl Default for Fitness {
    /// Defaults that reproduce both rows of the paper's Table 3 from their metrics (0.2092 and 0.2733).
    fn default() -> Self {
        Fitness {
            vibration_weight: 0.63,
            velocity_weight: 0.0115,
            wsm_weight: 0.1,
            wsm_max: 25.0,
            velocity_floor: 0.002,
            backward_slope: 50.0,
            fall_penalty: 20.0,
            min_static_margin: None,
            static_margin_penalty: 0.01,
            target_speed: None,
        }
    }
}

/// A fitness weight that cannot be used: not finite, negative, or zero where it divides.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} {value}: {}", self.requirement())]
pub struct BadWeight {
    /// The field of [`Fitness`] (`wsm_max`).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// Whether it must be above 0 (it divides), rather than at least 0.
    pub positive: bool,
}

impl BadWeight {
    /// What the value must be.
    pub fn requirement(&self) -> String {
        format!(
            "must be a finite number {} (a negative weight would reward what the term penalises)",
            if self.positive {
                "above 0"
            } else {
                "of at least 0"
            }
        )
    }

    /// The command-line option of the field (`--wsm-max`).
    pub fn flag(&self) -> String {
        format!("--{}", self.field.replace('_', "-"))
    }
}

impl Fitness {
    /// Checks every weight: finite, at least 0 (`wsm_max` and `velocity_floor` above 0: they divide); the
    /// minimum static margin may be any finite number (a negative one tolerates an overhang).
    pub fn check(&self) -> Result<(), BadWeight> {
        let weights = [
            ("vibration_weight", self.vibration_weight, false),
            ("velocity_weight", self.velocity_weight, false),
            ("wsm_weight", self.wsm_weight, false),
            ("wsm_max", self.wsm_max, true),
            ("velocity_floor", self.velocity_floor, true),
            ("backward_slope", self.backward_slope, false),
            ("fall_penalty", self.fall_penalty, false),
            ("static_margin_penalty", self.static_margin_penalty, false),
        ];
        for (field, value, positive) in weights {
            if !value.is_finite() || value < 0.0 || (positive && value == 0.0) {
                return Err(BadWeight {
                    field,
                    value,
                    positive,
                });
            }
        }
        if let Some(t) = self.target_speed {
            for (field, value, positive) in [
                ("target_speed", t.speed, true),
                ("target_speed_weight", t.weight, false),
            ] {
                if !value.is_finite() || value < 0.0 || (positive && value == 0.0) {
                    return Err(BadWeight {
                        field,
                        value,
                        positive,
                    });
                }
            }
        }
        match self.min_static_margin {
            Some(m) if !m.is_finite() => Err(BadWeight {
                field: "min_static_margin",
                value: m,
                positive: false,
            }),
            _ => Ok(()),
        }
    }
}

/// The metrics the fitness reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitnessInputs {
    /// Forward velocity (m/s).
    pub velocity: f64,
    /// Vibration: sum of the standard deviations of trunk acceleration (g).
    pub vibration: f64,
    /// Mean wide stability margin (mm).
    pub wsm: f64,
    /// If the robot fell: the share of the evaluation time it did not complete (0..1).
    pub fell: Option<f64>,
    /// Mean static margin (mm), if any sample had a paw in contact.
    pub static_margin: Option<f64>,
}

impl FitnessInputs {
    /// The fitness function's view of the metrics of a `duration`-second evaluation.
    pub fn of_metrics(m: &GaitMetrics, duration: f64) -> FitnessInputs {
        FitnessInputs {
            velocity: m.velocity,
            vibration: m.vibration,
            wsm: m.wsm_mean,
            fell: m.fall.map(|f| (1.0 - f.time / duration).clamp(0.0, 1.0)),
            static_margin: Some(m.static_margin_mean).filter(|s| s.is_finite()),
        }
    }
}

impl Fitness {
    /// The fitness of the metrics of a `duration`-second evaluation (lower is better).
    pub fn of_metrics(&self, m: &GaitMetrics, duration: f64) -> f64 {
        self.of(&FitnessInputs::of_metrics(m, duration))
    }

    /// The fitness of a gait (lower is better).
    pub fn of(&self, m: &FitnessInputs) -> f64 {
        let v = m.velocity.max(self.velocity_floor);
        let backward = (self.velocity_floor - m.velocity).max(0.0);
        let speed = match self.target_speed {
            None => self.velocity_weight / v,
            Some(t) => t.weight * (m.velocity - t.speed).abs() / t.speed,
        };
        let mut f = self.vibration_weight * m.vibration
            + speed
            + self.backward_slope * backward
            + self.wsm_weight * (-m.wsm / self.wsm_max).exp();
        if let Some(missed) = m.fell {
            f += self.fall_penalty * (1.0 + missed);
        }
        if let Some(min) = self.min_static_margin {
            // No contact at all counts as the worst: far below any minimum.
            let sm = m
                .static_margin
                .unwrap_or(f64::NEG_INFINITY)
                .max(min - 1000.0);
            f += self.static_margin_penalty * (min - sm).max(0.0);
        }
        f
    }
}

/// Which metric definitions an optimization or a simulation uses: [`plant::metrics::MetricDefinition`] and the
/// plant's accelerometer (where and how filtered). The default is today's definition.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct MetricChoice {
    /// Vibration statistic and axes, WSM support, CoM shift.
    pub definition: plant::metrics::MetricDefinition,
    /// The accelerometer's point in the trunk frame (m); `None`: the trunk's centre of mass.
    pub imu_point: Option<[f64; 3]>,
    /// Box-filter window of the acceleration (steps); `None`: the plant's default (30, one sample interval).
    /// 1 is unfiltered (the velocity change over one step).
    pub accel_window_steps: Option<usize>,
}

impl MetricChoice {
    /// The largest CoM shift accepted (m).
    pub const MAX_COM_SHIFT: f64 = 0.5;

    /// Checks a choice read from a file as the command line's is checked: a filter window of at least one
    /// step, a finite CoM shift within [`Self::MAX_COM_SHIFT`], a finite accelerometer point.
    pub fn check(&self) -> anyhow::Result<()> {
        if self.accel_window_steps == Some(0) {
            anyhow::bail!("accel_window_steps is 0: the filter window must be at least 1 step");
        }
        let shift = self.definition.com_shift;
        if !shift.is_finite() || shift.abs() > Self::MAX_COM_SHIFT {
            anyhow::bail!(
                "definition.com_shift {shift} m: give a shift within {} m",
                Self::MAX_COM_SHIFT
            );
        }
        if let Some(p) = self.imu_point.filter(|p| !p.iter().all(|x| x.is_finite())) {
            anyhow::bail!("imu_point {p:?}: expected three finite numbers (m)");
        }
        Ok(())
    }

    /// Whether this is the default definition.
    pub fn is_default(&self) -> bool {
        *self == MetricChoice::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn ers7_geometry_from_the_urdf_is_models_readme() {
        // The numbers of models/README.md (the constants this module used before it read the URDF), bit for
        // bit, so the constraints and every result on the ERS-7 are unchanged.
        let p = GaitProblem::default();
        assert_eq!(
            p.fore,
            LegGeometry {
                knee: (0.009, -0.0695),
                paw: (-0.0019, -0.060),
                paw_radius: 0.017,
                axis_sign: -1.0,
            }
        );
        assert_eq!(
            p.hind,
            LegGeometry {
                knee: (-0.009, -0.0695),
                paw: (0.013, -0.0645),
                paw_radius: 0.017,
                axis_sign: 1.0,
            }
        );
        assert_eq!((p.h_min, p.h_max), (0.05, 0.155));
        let spec = UrdfSource::Ers7.load().unwrap();
        let q = GaitProblem::for_robot(&spec, "ers7").unwrap();
        assert_eq!(
            (q.h_min, q.h_max, q.fore, q.hind),
            (p.h_min, p.h_max, p.fore, p.hind)
        );
    }

    fn scaled_legs_urdf(factor: f64) -> String {
        // Every knee (J3) origin and paw sphere centre scaled: a robot with longer (or shorter) lower legs.
        let mut text = plant::ERS7_URDF.to_string();
        for (from, to) in [
            ("0.009 0.0047 -0.0695", (0.009, 0.0047, -0.0695)),
            ("0.009 -0.0047 -0.0695", (0.009, -0.0047, -0.0695)),
            ("-0.009 0.0047 -0.0695", (-0.009, 0.0047, -0.0695)),
            ("-0.009 -0.0047 -0.0695", (-0.009, -0.0047, -0.0695)),
            ("-0.0019 0 -0.06", (-0.0019, 0.0, -0.06)),
            ("0.013 0 -0.0645", (0.013, 0.0, -0.0645)),
        ] {
            let from = format!("xyz=\"{from}\"");
            assert!(text.contains(&from), "{from}");
            let s = |v: f64| v * factor;
            let y = to.1; // the lateral offset is not a leg length
            text = text.replace(&from, &format!("xyz=\"{} {} {}\"", s(to.0), y, s(to.2)));
        }
        text
    }

    #[test]
    fn longer_legs_change_the_derived_bounds() {
        let spec =
            plant::model::parse(&scaled_legs_urdf(1.5), std::path::Path::new("long.urdf")).unwrap();
        let p = GaitProblem::for_robot(&spec, "long.urdf").unwrap();
        let d = GaitProblem::default();
        // Knee 1.5x, paw 1.5x: the straight fore leg 1.5 * 0.1295 + 0.017 = 0.21125 m, hind
        // 1.5 * 0.134 + 0.017 = 0.218 m, against 0.1465 and 0.151 on the ERS-7.
        assert!((p.fore.hip_height(0.0, 0.0) - 0.21125).abs() < 1e-12);
        assert!((p.hind.hip_height(0.0, 0.0) - 0.218).abs() < 1e-12);
        let scale = (0.21125 + 0.218) / (0.1465 + 0.151);
        assert!((p.h_min - 0.05 * scale).abs() < 1e-12, "{}", p.h_min);
        assert!((p.h_max - 0.155 * scale).abs() < 1e-12, "{}", p.h_max);
        assert!(p.h_max > d.h_max * 1.4);
        // The hand-tuned gait's constraint values differ (same joint angles, other heights and band).
        let x = vec![225.0, -5.0, 225.0, 5.0, 6.0, 30.0, 30.0];
        let (mut g, mut gd) = ([0.0; 8], [0.0; 8]);
        p.constraints(&x, &mut g);
        d.constraints(&x, &mut gd);
        assert!(
            g.iter().zip(&gd).all(|(a, b)| (a - b).abs() > 1e-4),
            "{g:?} {gd:?}"
        );
    }

    #[test]
    fn legs_the_planar_model_cannot_describe_are_refused() {
        let text = plant::ERS7_URDF.replacen("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 1\"/>", 1);
        let spec = plant::model::parse(&text, std::path::Path::new("twisted.urdf")).unwrap();
        let e = GaitProblem::for_robot(&spec, "twisted.urdf")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("twisted.urdf") && e.contains("HL_J1") && e.contains("axis"),
            "{e}"
        );
    }

    #[test]
    fn standing_heights_match_the_ers7() {
        let GaitProblem {
            fore: fore_leg,
            hind: hind_leg,
            ..
        } = GaitProblem::default();
        // Knees at 30 deg: fore hip 0.139 m, hind 0.149 m; their mean is Webots' 0.144 m trunk height.
        let f = fore_leg.hip_height(0.0, 30.0);
        let h = hind_leg.hip_height(0.0, 30.0);
        assert!(((f + h) / 2.0 - 0.144).abs() < 0.002, "{f} {h}");
        // Straight legs: 0.149 m in the reference.
        let straight = (fore_leg.hip_height(0.0, 0.0) + hind_leg.hip_height(0.0, 0.0)) / 2.0;
        assert!((straight - 0.149).abs() < 0.003, "{straight}");
        // Swinging a straight leg either way lowers the hip, by the cosine of the angle (about).
        for leg in [fore_leg, hind_leg] {
            let h0 = leg.hip_height(0.0, 0.0) - leg.paw_radius;
            for a in [-30.0f64, 30.0] {
                let h = leg.hip_height(a, 0.0) - leg.paw_radius;
                assert!(
                    (h - h0 * a.to_radians().cos()).abs() < 0.005,
                    "{a}: {h} vs {h0}"
                );
            }
        }
    }

    #[test]
    fn table3_rows_reproduce_the_paper_fitness() {
        let fit = Fitness::default();
        let t = fit.of(&FitnessInputs {
            velocity: 0.0804,
            vibration: 0.0425,
            wsm: 23.288,
            fell: None,
            static_margin: None,
        });
        let r = fit.of(&FitnessInputs {
            velocity: 0.0500,
            vibration: 0.0233,
            wsm: 31.253,
            fell: None,
            static_margin: None,
        });
        assert!((t - 0.2088).abs() < 0.001, "{t}");
        assert!((r - 0.2727).abs() < 0.001, "{r}");
    }

    #[test]
    fn minimum_static_margin_penalizes_only_below_it() {
        let inputs = |sm: Option<f64>| FitnessInputs {
            velocity: 0.05,
            vibration: 0.1,
            wsm: 30.0,
            fell: None,
            static_margin: sm,
        };
        let plain = Fitness::default();
        let min = Fitness {
            min_static_margin: Some(5.0),
            ..Fitness::default()
        };
        assert_eq!(
            plain.of(&inputs(Some(-20.0))),
            plain.of(&inputs(Some(20.0)))
        );
        assert_eq!(min.of(&inputs(Some(8.0))), plain.of(&inputs(Some(8.0))));
        let short = min.of(&inputs(Some(-5.0))) - plain.of(&inputs(Some(-5.0)));
        assert!((short - 0.1).abs() < 1e-12, "{short}");
        assert!(min.of(&inputs(None)) > min.of(&inputs(Some(-100.0))));
    }

    #[test]
    fn standing_still_backward_and_falling_score_badly() {
        let fit = Fitness::default();
        let walk = fit.of(&FitnessInputs {
            velocity: 0.03,
            vibration: 0.05,
            wsm: 20.0,
            fell: None,
            static_margin: None,
        });
        let still = fit.of(&FitnessInputs {
            velocity: 0.0,
            vibration: 0.0,
            wsm: 40.0,
            fell: None,
            static_margin: None,
        });
        let back = fit.of(&FitnessInputs {
            velocity: -0.03,
            vibration: 0.0,
            wsm: 40.0,
            fell: None,
            static_margin: None,
        });
        let fell = fit.of(&FitnessInputs {
            velocity: 0.08,
            vibration: 0.05,
            wsm: 20.0,
            fell: Some(0.5),
            static_margin: None,
        });
        assert!(
            walk < still && still < back && back < fell,
            "{walk} {still} {back} {fell}"
        );
    }

    fn random_box(n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                TABLE1_BOUNDS
                    .iter()
                    .map(|(a, b)| rng.random_range(*a..=*b))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn about_a_quarter_of_the_box_is_feasible() {
        let p = GaitProblem::default();
        let xs = random_box(20000, 7);
        let mut g = [0.0; 8];
        let feasible = xs
            .iter()
            .filter(|x| {
                p.constraints(x, &mut g);
                g.iter().all(|v| *v <= 0.0)
            })
            .count() as f64
            / xs.len() as f64;
        assert!(
            (0.15..=0.35).contains(&feasible),
            "feasible share {feasible}"
        );
    }

    #[test]
    fn repair_gives_feasible_in_bounds_and_changes_only_o_and_k() {
        let p = GaitProblem::default();
        let mut g = [0.0; 8];
        let mut extremes = random_box(300, 11);
        extremes.push(vec![3600.0, -40.0, 3600.0, 40.0, 12.0, 127.0, 127.0]);
        extremes.push(vec![3600.0, 20.0, 3600.0, -20.0, 1.0, -30.0, 5.0]);
        extremes.push(vec![1e-4, 20.0, 1e-4, -20.0, 1.0, -30.0, 5.0]);
        for x in extremes {
            let mut y = x.clone();
            p.repair(&mut y).unwrap_or_else(|e| panic!("{x:?}: {e}"));
            p.constraints(&y, &mut g);
            assert!(g.iter().all(|v| *v <= 0.0), "{x:?} -> {y:?}: {g:?}");
            for i in 0..7 {
                let (a, b) = TABLE1_BOUNDS[i];
                assert!(a <= y[i] && y[i] <= b);
                if ![O_F, O_H, K_F, K_H].contains(&i) {
                    assert_eq!(x[i], y[i]);
                }
            }
        }
    }

    #[test]
    fn repair_leaves_a_feasible_chromosome_alone() {
        let p = GaitProblem::default();
        let x = vec![225.0, -5.0, 225.0, 5.0, 6.0, 30.0, 30.0];
        let mut g = [0.0; 8];
        p.constraints(&x, &mut g);
        assert!(g.iter().all(|v| *v <= 0.0), "{g:?}");
        let mut y = x.clone();
        p.repair(&mut y).unwrap();
        assert_eq!(x, y);
    }
}
