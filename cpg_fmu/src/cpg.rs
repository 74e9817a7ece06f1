//! The Central Pattern Generator: four coupled Hopf oscillators, one per hip (FL, FR, HL, HR).
//!
//! Plain, safe Rust: this module knows nothing of FMI. Angles are in degrees, as in the paper.
//!
//! Each leg `i` has a Hopf oscillator with state `(x_i, z_i)`; `u_i = x_i - O_i` is the hip's excursion:
//!
//! ```text
//! du/dt = alpha (mu - r^2) u - omega z + coupling_u        r^2 = u^2 + z^2
//! dz/dt = alpha (mu - r^2) z + omega u + coupling_z        amplitude sqrt(mu)
//! omega = omega_st / (exp(-b z) + 1) + omega_sw / (exp(b z) + 1),   omega_st = omega_sw (1 - beta) / beta
//! alpha = alpha0 / mu,  b = b0 / sqrt(mu)                  (the unit-amplitude model mapped onto degrees)
//! coupling_i = k * sum_{j != i} ( A_i [cos phi_ij, sin phi_ij] - [u_i, z_i] )
//! phi_ij = phase_at(fraction_at(atan2(z_j, u_j)) - (d_i - d_j))
//! ```
//!
//! `fraction_at` maps an oscillator's geometric phase to the fraction of the gait cycle elapsed (stance takes the
//! fraction `beta` of the cycle but half of the phase circle), `phase_at` is its inverse and `d` are the lift-off
//! delays (FL 0, HR 0.25, FR 0.5, HL 0.75). Because stance and swing run at different speeds, a constant
//! *rotation* between oscillators (the textbook coupling `R(theta_ij)`) does not give constant *time* lags: it
//! pulls the duty factor and the period away from their design values (measured: duty 0.53 and period -21% at
//! k = 0.5, omega_sw = 1). This coupling attracts each leg to where the crawl puts it in time, so it vanishes on
//! the designed gait and any k > 0 locks it without distorting amplitude, period or duty factor.
//!
//! Stance is the slow half of the cycle (`z > 0`): `u` sweeps from `+A` to `-A`, i.e. the paw moves backward.
//! The hip set point in the ERS-7 joint convention is `O + s_i u` with `s = +1` for the fore legs (J1 positive
//! swings the paw forward) and `s = -1` for the hind legs (J1 positive swings the paw backward), so the offsets
//! `O` are joint angles and Table 1's mirrored bounds (fore [-40, 20], hind [-20, 40]) mean the same range of paw
//! positions for both girdles. The knee (J3) is held at the stance angle `K` and flexed by
//! `knee_swing_lift * max(0, -z / A)` during swing (smooth, peaking mid-swing).
//!
//! Integration is explicit Euler at a fixed internal step.

// Index loops over legs read like the equations.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;

/// Number of legs.
pub const N_LEGS: usize = 4;
/// Leg names in the order used everywhere: fore left, fore right, hind left, hind right.
pub const LEG_NAMES: [&str; N_LEGS] = ["FL", "FR", "HL", "HR"];
/// Lift-off delay of each leg as a fraction of the period, relative to FL: the crawl sequence FL-HR-FR-HL.
pub const LIFT_OFF_DELAY: [f64; N_LEGS] = [0.0, 0.5, 0.75, 0.25];
/// Sign mapping the oscillator's excursion onto J1 so that stance moves the paw backward.
pub const HIP_SIGN: [f64; N_LEGS] = [1.0, 1.0, -1.0, -1.0];

/// Is leg `i` a fore leg?
pub fn is_fore(leg: usize) -> bool {
    leg < 2
}

/// Everything that shapes the gait. Angles in degrees, frequencies in rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpgParams {
    /// Fore-leg hip amplitude squared (deg^2): amplitude = sqrt(mu).
    pub mu_fore: f64,
    /// Hind-leg hip amplitude squared (deg^2).
    pub mu_hind: f64,
    /// Fore-leg hip offset (deg, J1 convention).
    pub offset_fore: f64,
    /// Hind-leg hip offset (deg, J1 convention).
    pub offset_hind: f64,
    /// Fore-leg knee stance angle (deg).
    pub knee_fore: f64,
    /// Hind-leg knee stance angle (deg).
    pub knee_hind: f64,
    /// Swing frequency (rad/s); the period is `pi/omega_st + pi/omega_sw`.
    pub omega_sw: f64,
    /// Duty factor beta: the fraction of the period a leg is in stance.
    pub duty_factor: f64,
    /// Amplitude convergence rate, normalised (1/s): `alpha = alpha0 / mu`.
    pub alpha0: f64,
    /// Steepness of the stance/swing frequency switch, normalised: `b = b0 / sqrt(mu)`.
    pub b0: f64,
    /// Coupling strength k (1/s).
    pub coupling: f64,
    /// Extra knee flexion at mid-swing (deg).
    pub knee_swing_lift: f64,
}

impl Default for CpgParams {
    fn default() -> Self {
        CpgParams::HAND_TUNED
    }
}

impl CpgParams {
    /// A hand-tuned crawl that walks on the ERS-7 plant: the FMU's start values.
    pub const HAND_TUNED: CpgParams = CpgParams {
        mu_fore: 225.0,
        mu_hind: 225.0,
        offset_fore: -5.0,
        offset_hind: 5.0,
        knee_fore: 30.0,
        knee_hind: 30.0,
        omega_sw: 6.0,
        duty_factor: 0.75,
        alpha0: 5.0,
        b0: 100.0,
        coupling: 1.0,
        knee_swing_lift: 25.0,
    };

    /// Stance frequency `omega_sw (1 - beta) / beta`.
    pub fn omega_stance(&self) -> f64 {
        self.omega_sw * (1.0 - self.duty_factor) / self.duty_factor
    }

    /// The gait period `pi / omega_st + pi / omega_sw` (s).
    pub fn period(&self) -> f64 {
        PI / self.omega_stance() + PI / self.omega_sw
    }

    fn mu(&self, leg: usize) -> f64 {
        if is_fore(leg) {
            self.mu_fore
        } else {
            self.mu_hind
        }
    }

    /// Hip amplitude of a leg (deg).
    pub fn amplitude(&self, leg: usize) -> f64 {
        self.mu(leg).sqrt()
    }

    /// Hip offset of a leg (deg).
    pub fn offset(&self, leg: usize) -> f64 {
        if is_fore(leg) {
            self.offset_fore
        } else {
            self.offset_hind
        }
    }

    /// Knee stance angle of a leg (deg).
    pub fn knee(&self, leg: usize) -> f64 {
        if is_fore(leg) {
            self.knee_fore
        } else {
            self.knee_hind
        }
    }

    /// Checks the values the equations cannot work with (not the optimiser's bounds).
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("mu_fore", self.mu_fore),
            ("mu_hind", self.mu_hind),
            ("omega_sw", self.omega_sw),
            ("alpha0", self.alpha0),
            ("b0", self.b0),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive finite number, got {v}"));
            }
        }
        if !(self.duty_factor > 0.0 && self.duty_factor < 1.0) {
            return Err(format!(
                "duty_factor must lie strictly between 0 and 1, got {}",
                self.duty_factor
            ));
        }
        if !(self.coupling.is_finite() && self.coupling >= 0.0) {
            return Err(format!("coupling must be >= 0, got {}", self.coupling));
        }
        Ok(())
    }
}

/// The joint set points and gait phase the CPG produces at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CpgOutputs {
    /// Hip (J1) set points, deg, ERS-7 joint convention, order FL, FR, HL, HR.
    pub hip: [f64; N_LEGS],
    /// Knee (J3) set points, deg.
    pub knee: [f64; N_LEGS],
    /// Whether each leg is in stance (`z > 0`).
    pub stance: [bool; N_LEGS],
}

/// The oscillator network: parameters plus state. `Clone` is a complete snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct Cpg {
    params: CpgParams,
    /// Excursion from the offset, `u = x - O` (deg).
    u: [f64; N_LEGS],
    /// Second oscillator variable (deg).
    z: [f64; N_LEGS],
    /// Time since start (s).
    time: f64,
}

impl Cpg {
    /// A network started on its limit cycle at the phase-locked crawl: FL just lifting off, the other legs
    /// where the crawl puts them, so outputs are periodic from t = 0 with no transient.
    pub fn new(params: CpgParams) -> Cpg {
        let mut cpg = Cpg {
            params,
            u: [0.0; N_LEGS],
            z: [0.0; N_LEGS],
            time: 0.0,
        };
        cpg.reset();
        cpg
    }

    /// Back to the initial state of [`Cpg::new`] with the current parameters.
    pub fn reset(&mut self) {
        let p = self.params;
        let t = p.period();
        let t_swing = PI / p.omega_sw;
        for leg in 0..N_LEGS {
            // Time since this leg's last lift-off, on the ideal (sharp-switch) cycle.
            let since = ((1.0 - LIFT_OFF_DELAY[leg]) * t) % t;
            let phase = if since < t_swing {
                PI + p.omega_sw * since
            } else {
                p.omega_stance() * (since - t_swing)
            };
            let a = p.amplitude(leg);
            self.u[leg] = a * phase.cos();
            self.z[leg] = a * phase.sin();
        }
        self.time = 0.0;
    }

    /// Current parameters.
    pub fn params(&self) -> &CpgParams {
        &self.params
    }

    /// Changes parameters without touching the oscillator state (the network converges to the new cycle).
    /// The state is rescaled when an amplitude changes so the hip stays on its new limit cycle.
    pub fn set_params(&mut self, params: CpgParams) {
        for leg in 0..N_LEGS {
            let old = self.params.amplitude(leg);
            let new = params.amplitude(leg);
            if old > 0.0 && old != new {
                self.u[leg] *= new / old;
                self.z[leg] *= new / old;
            }
        }
        self.params = params;
    }

    /// Time integrated so far (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// One explicit Euler step of `dt` seconds.
    pub fn step(&mut self, dt: f64) {
        let p = &self.params;
        let omega_st = p.omega_stance();
        let beta = p.duty_factor;
        let mut cycle_fraction = [0.0; N_LEGS];
        for (leg, f) in cycle_fraction.iter_mut().enumerate() {
            *f = fraction_at(self.z[leg].atan2(self.u[leg]), beta);
        }
        let mut du = [0.0; N_LEGS];
        let mut dz = [0.0; N_LEGS];
        for i in 0..N_LEGS {
            let mu = p.mu(i);
            let a_i = mu.sqrt();
            let (u, z) = (self.u[i], self.z[i]);
            let r2 = u * u + z * z;
            let alpha = p.alpha0 / mu;
            let b = p.b0 / a_i;
            let omega = omega_st / ((-b * z).exp() + 1.0) + p.omega_sw / ((b * z).exp() + 1.0);
            let growth = alpha * (mu - r2);
            du[i] = growth * u - omega * z;
            dz[i] = growth * z + omega * u;
            if p.coupling > 0.0 {
                let (mut cu, mut cz) = (0.0, 0.0);
                for j in 0..N_LEGS {
                    if j == i {
                        continue;
                    }
                    // Where leg i should be, given leg j: the same point of the cycle, delayed in time.
                    let tau = cycle_fraction[j] - (LIFT_OFF_DELAY[i] - LIFT_OFF_DELAY[j]);
                    let (s, c) = phase_at(tau, beta).sin_cos();
                    cu += a_i * c - u;
                    cz += a_i * s - z;
                }
                du[i] += p.coupling * cu;
                dz[i] += p.coupling * cz;
            }
        }
        for i in 0..N_LEGS {
            self.u[i] += dt * du[i];
            self.z[i] += dt * dz[i];
        }
        self.time += dt;
    }

    /// Joint set points and stance flags for the current state.
    pub fn outputs(&self) -> CpgOutputs {
        let p = &self.params;
        let mut out = CpgOutputs::default();
        for leg in 0..N_LEGS {
            let a = p.amplitude(leg);
            let swing = (-self.z[leg] / a).max(0.0);
            out.hip[leg] = p.offset(leg) + HIP_SIGN[leg] * self.u[leg];
            out.knee[leg] = p.knee(leg) + p.knee_swing_lift * swing;
            out.stance[leg] = self.z[leg] > 0.0;
        }
        out
    }

    /// The raw oscillator state `[u_FL, z_FL, u_FR, z_FR, ...]` and time, for snapshots.
    pub fn state(&self) -> ([f64; 2 * N_LEGS], f64) {
        let mut s = [0.0; 2 * N_LEGS];
        for leg in 0..N_LEGS {
            s[2 * leg] = self.u[leg];
            s[2 * leg + 1] = self.z[leg];
        }
        (s, self.time)
    }

    /// Restores a state produced by [`Cpg::state`].
    pub fn set_state(&mut self, s: &[f64; 2 * N_LEGS], time: f64) {
        for leg in 0..N_LEGS {
            self.u[leg] = s[2 * leg];
            self.z[leg] = s[2 * leg + 1];
        }
        self.time = time;
    }
}

/// Fraction of the gait cycle elapsed since touch-down (0..1) at geometric phase `phase` (rad, any range),
/// on the ideal cycle: stance (`0 <= phase < pi`) takes the fraction `beta`, swing the rest.
pub fn fraction_at(phase: f64, beta: f64) -> f64 {
    let phase = phase.rem_euclid(2.0 * PI);
    if phase < PI {
        beta * phase / PI
    } else {
        beta + (1.0 - beta) * (phase - PI) / PI
    }
}

/// Inverse of [`fraction_at`]: the geometric phase (rad, 0..2 pi) at cycle fraction `fraction` (any range).
pub fn phase_at(fraction: f64, beta: f64) -> f64 {
    let f = fraction.rem_euclid(1.0);
    if f < beta {
        PI * f / beta
    } else {
        PI + PI * (f - beta) / (1.0 - beta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulates `secs` seconds at 1 ms and returns (hip, stance) traces.
    fn run(p: CpgParams, secs: f64) -> Vec<CpgOutputs> {
        let mut cpg = Cpg::new(p);
        let n = (secs / 1e-3).round() as usize;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            cpg.step(1e-3);
            out.push(cpg.outputs());
        }
        out
    }

    fn lift_offs(trace: &[CpgOutputs], leg: usize) -> Vec<f64> {
        let mut t = vec![];
        for k in 1..trace.len() {
            if trace[k - 1].stance[leg] && !trace[k].stance[leg] {
                t.push(k as f64 * 1e-3);
            }
        }
        t
    }

    #[test]
    fn amplitude_is_sqrt_mu_and_mean_is_offset() {
        let p = CpgParams {
            mu_fore: 400.0,
            mu_hind: 100.0,
            offset_fore: -10.0,
            offset_hind: 7.0,
            ..CpgParams::default()
        };
        let trace = run(p, 12.0);
        let tail = &trace[trace.len() / 2..];
        for leg in 0..N_LEGS {
            let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(lo, hi), o| {
                (lo.min(o.hip[leg]), hi.max(o.hip[leg]))
            });
            let amp = (hi - lo) / 2.0;
            let want = p.amplitude(leg);
            assert!(
                (amp / want - 1.0).abs() < 0.01,
                "leg {leg}: {amp} vs {want}"
            );
            assert!(((hi + lo) / 2.0 - p.offset(leg)).abs() < 0.5);
        }
    }

    #[test]
    fn period_duty_factor_and_crawl_sequence() {
        for omega_sw in [1.0, 6.0, 12.0] {
            let p = CpgParams {
                omega_sw,
                ..CpgParams::default()
            };
            let t = p.period();
            assert!((t - 4.0 * PI / omega_sw).abs() < 1e-12);
            let trace = run(p, 4.0 * t);
            let fl = lift_offs(&trace, 0);
            let measured = (fl[fl.len() - 1] - fl[fl.len() - 2]) / t;
            assert!(
                (measured - 1.0).abs() < 0.01,
                "omega {omega_sw}: period ratio {measured}"
            );
            let stance: usize = trace[trace.len() / 2..]
                .iter()
                .filter(|o| o.stance[1])
                .count();
            let duty = stance as f64 / (trace.len() - trace.len() / 2) as f64;
            assert!((duty - 0.75).abs() < 0.02, "duty {duty}");
            let last_fl = fl[fl.len() - 2];
            for leg in 1..N_LEGS {
                let next = lift_offs(&trace, leg)
                    .into_iter()
                    .find(|&x| x > last_fl)
                    .unwrap();
                let lag = (next - last_fl) / t;
                assert!(
                    (lag - LIFT_OFF_DELAY[leg]).abs() < 0.02,
                    "omega {omega_sw} leg {leg}: lag {lag}"
                );
            }
        }
    }

    #[test]
    fn knee_is_stance_angle_in_stance_and_lifted_in_swing() {
        let p = CpgParams::default();
        let trace = run(p, 3.0);
        let mut max_knee: f64 = 0.0;
        for o in &trace {
            if o.stance[0] {
                assert_eq!(o.knee[0], p.knee_fore);
            }
            max_knee = max_knee.max(o.knee[0]);
        }
        assert!((max_knee - p.knee_fore - p.knee_swing_lift).abs() < 0.5);
    }

    #[test]
    fn stance_moves_every_paw_backward() {
        // Fore J1 positive = paw forward, so in stance the fore hip angle decreases; hind J1 positive = paw
        // backward, so in stance the hind hip angle increases.
        let trace = run(CpgParams::default(), 3.0);
        for k in 1..trace.len() {
            for leg in 0..N_LEGS {
                if trace[k].stance[leg] && trace[k - 1].stance[leg] {
                    let d = trace[k].hip[leg] - trace[k - 1].hip[leg];
                    assert!(d * HIP_SIGN[leg] <= 1e-3, "leg {leg} at {k}: {d}");
                }
            }
        }
    }

    #[test]
    fn snapshot_restores_exactly() {
        let mut a = Cpg::new(CpgParams::default());
        for _ in 0..500 {
            a.step(1e-3);
        }
        let (s, t) = a.state();
        let mut b = Cpg::new(CpgParams::default());
        b.set_state(&s, t);
        for _ in 0..500 {
            a.step(1e-3);
            b.step(1e-3);
        }
        assert_eq!(a, b);
    }
}
