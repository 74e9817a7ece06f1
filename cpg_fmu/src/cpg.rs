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
//! delays of the gait the network is in ([`crate::gaits`]; the walk's are FL 0, HR 0.25, FR 0.5, HL 0.75).
//! Because stance and swing run at different speeds, a constant *rotation* between oscillators (the textbook
//! coupling `R(theta_ij)`) does not give constant *time* lags: it pulls the duty factor and the period away from
//! their design values (measured: duty 0.53 and period -21% at k = 0.5, omega_sw = 1). This coupling attracts
//! each leg to where the gait puts it in time, so it vanishes on the designed gait and any k > 0 locks it
//! without distorting amplitude, period or duty factor.
//!
//! Stance is the slow half of the cycle (`z > 0`): `u` sweeps from `+A` to `-A`, i.e. the paw moves backward.
//! The hip set point in the ERS-7 joint convention is `O + s_i u` with `s = +1` for the fore legs (J1 positive
//! swings the paw forward) and `s = -1` for the hind legs (J1 positive swings the paw backward), so the offsets
//! `O` are joint angles and Table 1's mirrored bounds (fore [-40, 20], hind [-20, 40]) mean the same range of paw
//! positions for both girdles. The knee (J3) is held at the stance angle `K` and flexed by
//! `knee_swing_lift * max(0, -z / A)` during swing (smooth, peaking mid-swing).
//!
//! # Commands ([`CpgInputs`])
//! - **drive** `d` (0..1), a brainstem-like speed command after Ijspeert et al. 2007 (salamander: frequency and
//!   amplitude linear in the drive, gaits switched at drive thresholds) and Matos, Santos and Pinto 2009 (the
//!   same for a quadruped, walk at low drive and trot above): `omega_sw(d) = omega_sw (1 + g_f d)` and
//!   `A(d) = sqrt(mu) (1 + g_a d)`. The tuned parameters are the gait at zero drive, so drive 0 (its start value)
//!   is exactly the open-loop CPG of the paper. The coupling strength scales with the frequency factor too, so
//!   the phase locking keeps pace with the rhythm (the same coupling per cycle at any drive). The drive's gait
//!   switches are in [`crate::transition`].
//! - **turn** `c` (-1..1, positive to the left, i.e. a positive yaw rate): differential stride length, the left
//!   legs' hip amplitude times `1 - g_t c` and the right legs' times `1 + g_t c` (the inner legs take shorter
//!   steps, as a tracked vehicle's inner track runs slower), plus an optional offset shift of
//!   `turn_offset_gain * c` degrees moving the left paws' strokes forward and the right ones' backward (0 by
//!   default; README "Turning" has the measurement that chose the amplitude asymmetry).
//! - **gait_command**: switches gait directly ([`crate::transition`]).
//!
//! Integration is explicit Euler at a fixed internal step.

// Index loops over legs read like the equations.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;

use crate::gaits::{Gait, GaitPattern};
use crate::legs::{HIP_SIGN, N_LEGS, SIDE};
use crate::params::{CpgInputs, CpgParams, Rhythm};
use crate::transition::GaitControl;

/// Lift-off delay of each leg as a fraction of the period, relative to FL: the walk (crawl) sequence FL-HR-FR-HL.
pub const LIFT_OFF_DELAY: [f64; N_LEGS] = crate::gaits::GAITS[0].pattern.lift_off_delay;

/// What the commands make of the parameters at one instant: the rhythm's frequency, the coupling, each leg's
/// amplitude and offset.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Modulation {
    /// Swing frequency (rad/s).
    omega_sw: f64,
    /// Coupling strength (1/s).
    coupling: f64,
    /// Amplitude squared of each leg (deg^2).
    mu: [f64; N_LEGS],
    /// Hip offset of each leg (deg, J1 convention).
    offset: [f64; N_LEGS],
}

impl Modulation {
    fn of(p: &CpgParams, c: &CpgInputs) -> Modulation {
        // With neutral commands every factor below is exactly 1 and every shift exactly 0, so the products
        // leave the parameters' bits as they are.
        let frequency = 1.0 + p.drive.frequency_gain * c.drive;
        let drive_amplitude = 1.0 + p.drive.amplitude_gain * c.drive;
        let mut mu = [0.0; N_LEGS];
        let mut offset = [0.0; N_LEGS];
        for leg in 0..N_LEGS {
            let scale = drive_amplitude * (1.0 - SIDE[leg] * p.turn.amplitude_gain * c.turn);
            mu[leg] = p.mu(leg) * (scale * scale);
            offset[leg] = p.offset(leg) + HIP_SIGN[leg] * SIDE[leg] * p.turn.offset_gain * c.turn;
        }
        Modulation {
            omega_sw: p.omega_sw * frequency,
            coupling: p.coupling * frequency,
            mu,
            offset,
        }
    }
}

/// The joint set points and gait phase the CPG produces at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpgOutputs {
    /// Hip (J1) set points, deg, ERS-7 joint convention, order FL, FR, HL, HR.
    pub hip: [f64; N_LEGS],
    /// Knee (J3) set points, deg.
    pub knee: [f64; N_LEGS],
    /// Whether each leg is in stance (`z > 0`).
    pub stance: [bool; N_LEGS],
    /// Each leg's phase in its gait cycle (rad, 0..2 pi): 0 at touch-down, `2 pi beta` at lift-off.
    pub phase: [f64; N_LEGS],
    /// The gait the network is in, or moving to.
    pub gait: Gait,
    /// Progress of the latest gait transition: 0 when it is commanded, 1 once the phase relations and duty
    /// factor are the new gait's (1 too when there has been none).
    pub transition: f64,
}

impl Default for CpgOutputs {
    fn default() -> Self {
        CpgOutputs {
            hip: [0.0; N_LEGS],
            knee: [0.0; N_LEGS],
            stance: [false; N_LEGS],
            phase: [0.0; N_LEGS],
            gait: Gait::Walk,
            transition: 1.0,
        }
    }
}

/// The oscillator network: parameters, commands and state. `Clone` is a complete snapshot.
#[derive(Debug, Clone, PartialEq)]
pub struct Cpg {
    params: CpgParams,
    inputs: CpgInputs,
    /// Which gait, and the move between gaits.
    gait: GaitControl,
    /// Excursion from the offset, `u = x - O` (deg).
    u: [f64; N_LEGS],
    /// Second oscillator variable (deg).
    z: [f64; N_LEGS],
    /// Time since start (s).
    time: f64,
}

/// Number of floats in [`Cpg::state`].
pub const N_STATE: usize = 2 * N_LEGS + 1 + crate::transition::N_CONTROL_STATE;

impl Cpg {
    /// A network with neutral commands, started on its limit cycle in the starting gait, locked: FL just
    /// lifting off, the other legs where the gait puts them, so outputs are periodic from t = 0 with no
    /// transient.
    pub fn new(params: CpgParams) -> Cpg {
        Cpg::with_inputs(params, CpgInputs::NEUTRAL)
    }

    /// Like [`Cpg::new`] with the commands' values at the start (the drive sets the starting rhythm).
    pub fn with_inputs(params: CpgParams, inputs: CpgInputs) -> Cpg {
        let mut cpg = Cpg {
            params,
            inputs,
            gait: GaitControl::new(&params, inputs.drive),
            u: [0.0; N_LEGS],
            z: [0.0; N_LEGS],
            time: 0.0,
        };
        cpg.reset();
        cpg
    }

    /// Back to the initial state of [`Cpg::with_inputs`] with the current parameters and commands.
    pub fn reset(&mut self) {
        let p = self.params;
        self.gait = GaitControl::new(&p, self.inputs.drive);
        let m = Modulation::of(&p, &self.inputs);
        let pattern = p.pattern(p.gait);
        let rhythm = Rhythm {
            omega_sw: m.omega_sw,
            duty_factor: pattern.duty_factor,
        };
        let t = rhythm.period();
        let t_swing = PI / rhythm.omega_sw;
        for leg in 0..N_LEGS {
            // Time since this leg's last lift-off, on the ideal (sharp-switch) cycle.
            let since = ((1.0 - pattern.lift_off_delay[leg]) * t) % t;
            let phase = if since < t_swing {
                PI + rhythm.omega_sw * since
            } else {
                rhythm.omega_stance() * (since - t_swing)
            };
            let a = m.mu[leg].sqrt();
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

    /// The commands in effect.
    pub fn inputs(&self) -> &CpgInputs {
        &self.inputs
    }

    /// New commands, in effect from the next step (the outputs' offsets follow the turn at once).
    pub fn set_inputs(&mut self, inputs: CpgInputs) {
        self.inputs = inputs;
    }

    /// Time integrated so far (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The gait the network is in or moving to.
    pub fn gait(&self) -> Gait {
        self.gait.selected()
    }

    /// The gait selection and the transition in progress.
    pub fn gait_control(&self) -> &GaitControl {
        &self.gait
    }

    /// The phase relations and duty factor the coupling attracts the legs to now (mid-transition: on the way
    /// from one gait's to the next's).
    pub fn pattern(&self) -> GaitPattern {
        self.gait.pattern(&self.params)
    }

    /// The rhythm now: the drive's swing frequency and the current duty factor.
    pub fn rhythm(&self) -> Rhythm {
        Rhythm {
            omega_sw: Modulation::of(&self.params, &self.inputs).omega_sw,
            duty_factor: self.pattern().duty_factor,
        }
    }

    /// One explicit Euler step of `dt` seconds.
    pub fn step(&mut self, dt: f64) {
        self.gait.select(&self.params, &self.inputs);
        let m = Modulation::of(&self.params, &self.inputs);
        let pattern = self.gait.pattern(&self.params);
        let p = &self.params;
        let beta = pattern.duty_factor;
        let rhythm = Rhythm {
            omega_sw: m.omega_sw,
            duty_factor: beta,
        };
        let transition = self.gait.in_transition();
        let limit = self.gait.limits_speed();
        let coupling = if transition {
            m.coupling.max(p.transition_coupling / rhythm.period())
        } else {
            m.coupling
        };
        let omega_st = m.omega_sw * (1.0 - beta) / beta;
        let mut cycle_fraction = [0.0; N_LEGS];
        for (leg, f) in cycle_fraction.iter_mut().enumerate() {
            *f = fraction_at(self.z[leg].atan2(self.u[leg]), beta);
        }
        let mut du = [0.0; N_LEGS];
        let mut dz = [0.0; N_LEGS];
        for i in 0..N_LEGS {
            let mu = m.mu[i];
            let a_i = mu.sqrt();
            let (u, z) = (self.u[i], self.z[i]);
            // The leg's own rhythm: a Hopf oscillator switching between stance and swing frequency.
            let r2 = u * u + z * z;
            let alpha = p.alpha0 / mu;
            let b = p.b0 / a_i;
            let omega = omega_st / ((-b * z).exp() + 1.0) + m.omega_sw / ((b * z).exp() + 1.0);
            let growth = alpha * (mu - r2);
            du[i] = growth * u - omega * z;
            dz[i] = growth * z + omega * u;
            // The coupling to the other legs: toward where the gait's phase relations put this leg.
            if coupling > 0.0 {
                let (mut cu, mut cz) = (0.0, 0.0);
                for j in 0..N_LEGS {
                    if j == i {
                        continue;
                    }
                    // Where leg i should be, given leg j: the same point of the cycle, delayed in time.
                    let delay = pattern.lift_off_delay[i] - pattern.lift_off_delay[j];
                    let tau = cycle_fraction[j] - delay;
                    let (s, c) = phase_at(tau, beta).sin_cos();
                    cu += a_i * c - u;
                    cz += a_i * s - z;
                }
                du[i] += coupling * cu;
                dz[i] += coupling * cz;
            }
            // Further per-leg terms (sensory feedback) add to (du, dz) here, before the speed limit.
            if transition {
                (du[i], dz[i]) = no_faster_than_steady_swing(m.omega_sw * a_i, du[i], dz[i]);
            } else if limit {
                (du[i], dz[i]) = no_hurry_past_own_rhythm(u, z, omega, du[i], dz[i]);
            }
        }
        for i in 0..N_LEGS {
            self.u[i] += dt * du[i];
            self.z[i] += dt * dz[i];
        }
        self.time += dt;
        if transition {
            let error = relation_error(&self.cycle_fractions(), &pattern);
            self.gait.advance(&self.params, dt, rhythm.period(), error);
        }
    }

    /// Each leg's fraction of its gait cycle elapsed since touch-down (0..1), with the current duty factor.
    pub fn cycle_fractions(&self) -> [f64; N_LEGS] {
        let beta = self.pattern().duty_factor;
        let mut f = [0.0; N_LEGS];
        for leg in 0..N_LEGS {
            f[leg] = fraction_at(self.z[leg].atan2(self.u[leg]), beta);
        }
        f
    }

    /// Joint set points, stance flags, phases and gait for the current state and commands.
    pub fn outputs(&self) -> CpgOutputs {
        let p = &self.params;
        let m = Modulation::of(p, &self.inputs);
        let fractions = self.cycle_fractions();
        let mut out = CpgOutputs {
            gait: self.gait.selected(),
            transition: self.gait.progress(),
            ..CpgOutputs::default()
        };
        for leg in 0..N_LEGS {
            let a = m.mu[leg].sqrt();
            let swing = (-self.z[leg] / a).max(0.0);
            out.hip[leg] = m.offset[leg] + HIP_SIGN[leg] * self.u[leg];
            out.knee[leg] = p.knee(leg) + p.knee_swing_lift * swing;
            out.stance[leg] = self.z[leg] > 0.0;
            out.phase[leg] = 2.0 * PI * fractions[leg];
        }
        out
    }

    /// The complete changeable state as floats, for snapshots: `[u_FL, z_FL, u_FR, z_FR, ...]`, the time, then
    /// the gait control's state ([`GaitControl::to_floats`]). The parameters and commands are not in it.
    pub fn state(&self) -> [f64; N_STATE] {
        let mut s = [0.0; N_STATE];
        for leg in 0..N_LEGS {
            s[2 * leg] = self.u[leg];
            s[2 * leg + 1] = self.z[leg];
        }
        s[2 * N_LEGS] = self.time;
        s[2 * N_LEGS + 1..].copy_from_slice(&self.gait.to_floats());
        s
    }

    /// Restores a state produced by [`Cpg::state`]; refuses one whose gait control part is not a valid state
    /// (the oscillator part is any finite numbers).
    pub fn set_state(&mut self, s: &[f64; N_STATE]) -> Result<(), String> {
        if let Some(bad) = s[..=2 * N_LEGS].iter().find(|v| !v.is_finite()) {
            return Err(format!(
                "the oscillator state has a non-finite value ({bad})"
            ));
        }
        self.gait = GaitControl::from_floats(&s[2 * N_LEGS + 1..])?;
        for leg in 0..N_LEGS {
            self.u[leg] = s[2 * leg];
            self.z[leg] = s[2 * leg + 1];
        }
        self.time = s[2 * N_LEGS];
        Ok(())
    }

    /// Places every leg at its own point `(u, z)` (deg), e.g. a random initial state; keeps the gait control.
    pub fn set_oscillators(&mut self, u: [f64; N_LEGS], z: [f64; N_LEGS]) {
        self.u = u;
        self.z = z;
    }
}

/// The speed limit of a gait transition: no leg's oscillator moves faster than in its steady swing.
///
/// A transition shifts the legs' phases against each other. Left to the coupling alone, the legs that must
/// gain phase would swing faster than any leg swings in steady walking, and a far target pulls the state
/// across the cycle: set-point steps larger than the gait ever makes. With this limit the speed of `(u, z)`
/// stays within `omega_sw A`, the speed of the steady swing, so no hip set point moves faster than
/// `omega_sw A` and no knee faster than `knee_swing_lift omega_sw`, the steady gait's largest rates; the
/// relations are then restored mostly by the leading legs waiting. It holds during a transition; after it
/// [`no_hurry_past_own_rhythm`] does.
fn no_faster_than_steady_swing(max_speed: f64, du: f64, dz: f64) -> (f64, f64) {
    let speed = (du * du + dz * dz).sqrt();
    if speed <= max_speed {
        return (du, dz);
    }
    let f = max_speed / speed;
    (du * f, dz * f)
}

/// The speed limit after a transition: the coupling may slow a leg, never hurry it past its own rhythm.
///
/// Once a transition has settled (within 0.01 rad of the new relations), the coupling corrects what is left;
/// a leg that is behind would otherwise catch up faster than it ever swings, a set-point step a little larger
/// than the steady gait's (measured: 0.02 % at omega_sw 3). Here the tangential speed of `(u, z)` never
/// exceeds the oscillator's own `omega r`, so what is left is closed by the leading legs waiting; the radial
/// pull toward the amplitude passes untouched. A cap on the whole speed, as during the transition, would not
/// do here: in the two-beat gaits every leg runs at about that speed all the cycle, so a cap would leave the
/// coupling no speed to correct with, and the last 0.01 rad would stay. It holds from the first switch on, so
/// a network that never switched is exactly the paper's.
fn no_hurry_past_own_rhythm(u: f64, z: f64, omega: f64, du: f64, dz: f64) -> (f64, f64) {
    let r2 = u * u + z * z;
    if r2 <= 0.0 {
        return (du, dz);
    }
    let r = r2.sqrt();
    // Tangential speed (counterclockwise, the direction of the rhythm) and its excess over omega r.
    let tangential = (-z * du + u * dz) / r;
    let excess = tangential - omega * r;
    if excess <= 0.0 {
        return (du, dz);
    }
    (du + excess * z / r, dz - excess * u / r)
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

/// How far the legs are from a gait's phase relations: the largest, over the legs, of the distance (rad, on
/// the cycle: `2 pi` times a cycle fraction, 0..pi) between each leg's lag behind FL and the gait's lift-off
/// delay for it. `fractions` are the legs' cycle fractions ([`Cpg::cycle_fractions`]).
pub fn relation_error(fractions: &[f64; N_LEGS], pattern: &GaitPattern) -> f64 {
    let mut worst: f64 = 0.0;
    for leg in 1..N_LEGS {
        let lag = fractions[0] - fractions[leg];
        let off = lag - pattern.lift_off_delay[leg];
        let wrapped = off - off.round();
        worst = worst.max((2.0 * PI * wrapped).abs());
    }
    worst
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
        a.set_inputs(CpgInputs {
            gait_command: Gait::Trot.value(),
            ..CpgInputs::NEUTRAL
        });
        for _ in 0..300 {
            a.step(1e-3);
        }
        let s = a.state();
        let mut b = Cpg::new(CpgParams::default());
        b.set_inputs(*a.inputs());
        b.set_state(&s).unwrap();
        for _ in 0..500 {
            a.step(1e-3);
            b.step(1e-3);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn a_snapshot_with_a_broken_gait_state_is_refused() {
        let a = Cpg::new(CpgParams::default());
        let mut s = a.state();
        s[0] = f64::NAN;
        assert!(a.clone().set_state(&s).is_err());
        for at in 2 * N_LEGS + 1..N_STATE {
            for v in [f64::NAN, -7.0, 1e300] {
                let mut s = a.state();
                s[at] = v;
                assert!(a.clone().set_state(&s).is_err(), "field {at} = {v}");
            }
        }
    }

    #[test]
    fn after_a_transition_the_limit_only_removes_hurry() {
        // On the unit circle at phase 0 the rhythm moves along +z at omega.
        assert_eq!(
            no_hurry_past_own_rhythm(1.0, 0.0, 2.0, 0.5, 1.0),
            (0.5, 1.0)
        );
        assert_eq!(
            no_hurry_past_own_rhythm(1.0, 0.0, 2.0, 0.5, 3.0),
            (0.5, 2.0)
        );
        // Radial and backward parts pass untouched.
        assert_eq!(
            no_hurry_past_own_rhythm(0.0, 2.0, 1.0, -5.0, 0.3),
            (-2.0, 0.3)
        );
        assert_eq!(
            no_hurry_past_own_rhythm(0.0, 0.0, 1.0, 4.0, 4.0),
            (4.0, 4.0)
        );
    }

    #[test]
    fn the_speed_limit_keeps_the_direction() {
        assert_eq!(no_faster_than_steady_swing(2.0, 0.6, 0.8), (0.6, 0.8));
        let (du, dz) = no_faster_than_steady_swing(2.0, 3.0, -4.0);
        assert!(
            (du - 1.2).abs() < 1e-15 && (dz + 1.6).abs() < 1e-15,
            "{du} {dz}"
        );
        assert_eq!(no_faster_than_steady_swing(1.0, 0.0, 0.0), (0.0, 0.0));
    }

    #[test]
    fn relation_error_is_zero_on_the_pattern_and_wraps() {
        let walk = Gait::Walk.row().pattern;
        // FL at 0.6 of its cycle: the others lag by their delays.
        let f = [0.6, 0.1, 0.85, 0.35];
        assert!(relation_error(&f, &walk) < 1e-12);
        let off = [0.6, 0.1, 0.85, 0.35 + 0.01];
        assert!((relation_error(&off, &walk) - 2.0 * PI * 0.01).abs() < 1e-9);
        let trot = Gait::Trot.row().pattern;
        assert!((relation_error(&f, &trot) - 2.0 * PI * 0.25).abs() < 1e-9);
    }
}
