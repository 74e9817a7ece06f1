//! The CPG's parameters (what a gait is tuned by: amplitudes, offsets, knee angles, frequency, duty factors, the
//! drive and turn laws) and its inputs (the commands it takes while it runs).

use std::f64::consts::PI;

use crate::gaits::{GAITS, Gait, GaitPattern, N_GAITS};
use crate::legs::is_fore;

/// How the drive command sets the rhythm and switches gait (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    /// `g_f`: relative increase of the swing frequency (and of the coupling) per unit drive.
    pub frequency_gain: f64,
    /// `g_a`: relative increase of the hip amplitudes per unit drive.
    pub amplitude_gain: f64,
    /// The walk changes to a trot when the drive rises to this value.
    pub walk_to_trot: f64,
    /// The trot changes back to a walk when the drive falls below `walk_to_trot - hysteresis`.
    pub hysteresis: f64,
}

/// How the turn command steers (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnParams {
    /// `g_t`: relative hip amplitude change per unit turn (left legs shorter for a left turn).
    pub amplitude_gain: f64,
    /// Shift of the hip offsets per unit turn (deg; left paws' strokes forward for a left turn).
    pub offset_gain: f64,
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
    /// Swing frequency at zero drive (rad/s); the period is `pi/omega_st + pi/omega_sw`.
    pub omega_sw: f64,
    /// Duty factor beta of each gait (the fraction of the period a leg is in stance), indexed by
    /// [`Gait::index`]; the walk's is the paper's duty factor.
    pub duty_factors: [f64; N_GAITS],
    /// Amplitude convergence rate, normalised (1/s): `alpha = alpha0 / mu`.
    pub alpha0: f64,
    /// Steepness of the stance/swing frequency switch, normalised: `b = b0 / sqrt(mu)`.
    pub b0: f64,
    /// Coupling strength k (1/s) at zero drive.
    pub coupling: f64,
    /// Extra knee flexion at mid-swing (deg).
    pub knee_swing_lift: f64,
    /// The gait the network starts in, locked.
    pub gait: Gait,
    /// How long a gait transition moves the phase relations, in gait cycles (0: the coupling alone).
    pub transition_cycles: f64,
    /// The coupling during a transition, per gait cycle: `k = max(coupling, transition_coupling / period)`.
    pub transition_coupling: f64,
    /// The drive command's effect.
    pub drive: DriveParams,
    /// The turn command's effect.
    pub turn: TurnParams,
}

impl Default for CpgParams {
    fn default() -> Self {
        CpgParams::HAND_TUNED
    }
}

const fn default_duty_factors() -> [f64; N_GAITS] {
    let g = GAITS;
    [
        g[0].pattern.duty_factor,
        g[1].pattern.duty_factor,
        g[2].pattern.duty_factor,
        g[3].pattern.duty_factor,
    ]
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
        duty_factors: default_duty_factors(),
        alpha0: 5.0,
        b0: 100.0,
        coupling: 1.0,
        knee_swing_lift: 25.0,
        gait: Gait::Walk,
        transition_cycles: 0.5,
        transition_coupling: 6.0,
        drive: DriveParams {
            frequency_gain: 1.0,
            amplitude_gain: 0.0,
            walk_to_trot: 0.5,
            hysteresis: 0.1,
        },
        turn: TurnParams {
            amplitude_gain: 0.5,
            offset_gain: 0.0,
        },
    };

    /// Stance frequency `omega_sw (1 - beta) / beta` at zero drive in the walk.
    pub fn omega_stance(&self) -> f64 {
        self.rhythm(Gait::Walk).omega_stance()
    }

    /// The walk's period at zero drive (s).
    pub fn period(&self) -> f64 {
        self.rhythm(Gait::Walk).period()
    }

    /// The rhythm of a gait at zero drive.
    pub fn rhythm(&self, gait: Gait) -> Rhythm {
        Rhythm {
            omega_sw: self.omega_sw,
            duty_factor: self.duty_factors[gait.index()],
        }
    }

    /// A gait's phase relations with the duty factor these parameters give it.
    pub fn pattern(&self, gait: Gait) -> GaitPattern {
        GaitPattern {
            lift_off_delay: gait.row().pattern.lift_off_delay,
            duty_factor: self.duty_factors[gait.index()],
        }
    }

    /// Hip amplitude squared of a leg at zero drive and turn (deg^2).
    pub fn mu(&self, leg: usize) -> f64 {
        if is_fore(leg) {
            self.mu_fore
        } else {
            self.mu_hind
        }
    }

    /// Hip amplitude of a leg at zero drive and turn (deg).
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
        for (gait, beta) in Gait::ALL.iter().zip(self.duty_factors) {
            if !(beta > 0.0 && beta < 1.0) {
                return Err(format!(
                    "the duty factor of the {} must lie strictly between 0 and 1, got {beta}",
                    gait.name()
                ));
            }
        }
        let non_negative = [
            ("coupling", self.coupling),
            ("transition_cycles", self.transition_cycles),
            ("transition_coupling", self.transition_coupling),
            ("drive_frequency_gain", self.drive.frequency_gain),
            ("drive_amplitude_gain", self.drive.amplitude_gain),
            ("drive_hysteresis", self.drive.hysteresis),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be >= 0, got {v}"));
            }
        }
        if !(self.turn.amplitude_gain >= 0.0 && self.turn.amplitude_gain < 1.0) {
            return Err(format!(
                "turn_amplitude_gain must lie in [0, 1) so that a full turn leaves the inner legs an amplitude, got {}",
                self.turn.amplitude_gain
            ));
        }
        if !self.turn.offset_gain.is_finite() {
            return Err(format!(
                "turn_offset_gain must be finite, got {}",
                self.turn.offset_gain
            ));
        }
        Ok(())
    }
}

impl DriveParams {
    /// The drive below which a trot changes back to a walk.
    pub fn trot_to_walk(&self) -> f64 {
        self.walk_to_trot - self.hysteresis
    }
}

/// Swing frequency and duty factor: what sets the speed of each half of the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rhythm {
    /// Swing frequency (rad/s).
    pub omega_sw: f64,
    /// Duty factor beta.
    pub duty_factor: f64,
}

impl Rhythm {
    /// Stance frequency `omega_sw (1 - beta) / beta`.
    pub fn omega_stance(&self) -> f64 {
        self.omega_sw * (1.0 - self.duty_factor) / self.duty_factor
    }

    /// The period `pi / omega_st + pi / omega_sw` (s).
    pub fn period(&self) -> f64 {
        PI / self.omega_stance() + PI / self.omega_sw
    }
}

/// The commands the network takes while it runs (the FMU's inputs).
///
/// Each is neutral at its default: drive 0, turn 0, no gait command give the open-loop CPG of the paper.
/// Further inputs (sensory feedback) belong here, each with a neutral default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CpgInputs {
    /// Speed command, 0..1.
    pub drive: f64,
    /// Steering command, -1 (right) .. 1 (left).
    pub turn: f64,
    /// 0: the drive chooses the gait; 1..4: hold that gait ([`Gait::value`]).
    pub gait_command: i32,
}

impl Default for CpgInputs {
    fn default() -> Self {
        CpgInputs::NEUTRAL
    }
}

impl CpgInputs {
    /// The start values: no drive, straight ahead, no gait command.
    pub const NEUTRAL: CpgInputs = CpgInputs {
        drive: 0.0,
        turn: 0.0,
        gait_command: 0,
    };
}
