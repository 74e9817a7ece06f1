//! The gait the paws actually made: stride period and phase relations measured from paw contacts (the duty
//! factors are [`crate::metrics::GaitMetrics::duty_factor`]), from the same samples as the gait metrics, in
//! running sums with fixed-size buffers (no allocation).
//!
//! A **step** of a paw is a time out of contact (a swing) at least 0.4 times as long as that paw's recent
//! swings: a hind paw of the ERS-7's crawl also unloads for 90-120 ms in mid-stance while its diagonal
//! partner swings, against 390 ms of real swing, and such a blip is not a step. The reference is the longest
//! of the paw's swings, decaying by 20 % a swing so that it follows a drive that shortens the swings (the
//! first swing always counts). A **stride** is the time between two steps of FL. Each leg's lag is the time
//! from the lift-off of FL's step to the lift-off of that leg's step, as a fraction of the stride that holds
//! it; the lags are averaged on the circle (0.99 and 0.01 average to 0, not 0.5), and the length of their
//! mean vector (1: every stride the same, 0: no relation) says how steady the relation was. At the default
//! 30 ms sampling a lift-off is resolved to 0.03 s, about 1.5 % of the paper's crawl period.

use std::f64::consts::TAU;

use crate::Sensors;

/// Stride period and phase relations measured from paw contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPhases {
    /// Complete FL strides measured.
    pub strides: usize,
    /// Mean stride period (s); NaN without a complete stride.
    pub stride_period: f64,
    /// Each leg's lift-off lag behind FL, as a fraction of the stride (0..1; FL is 0), [`crate::LEGS`] order;
    /// NaN for a leg that never lifted off within a stride.
    pub lag: [f64; 4],
    /// Mean resultant length of each leg's lags (0..1): 1 when every stride had the same lag.
    pub lag_coherence: [f64; 4],
}

/// A swing shorter than this fraction of the paw's reference swing is a blip, not a step.
const STEP_FRACTION: f64 = 0.4;
/// How much of the reference swing is left after each swing.
const REFERENCE_DECAY: f64 = 0.8;
/// FL lift-offs kept to place the other legs' steps in their strides, and steps a leg may have waiting for
/// FL's next lift-off.
const KEPT: usize = 4;

/// Running sums of the contact phases; fed by [`crate::metrics::MetricsRecorder`].
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PhaseRecorder {
    /// Whether each paw was in contact at the previous sample, and since when it is not.
    in_contact: [bool; 4],
    swing_start: [Option<f64>; 4],
    /// Each paw's reference swing duration (s).
    reference: [f64; 4],
    /// The last lift-offs of FL's steps, oldest first (`fl_n` of them).
    fl: [f64; KEPT],
    fl_n: usize,
    /// Steps of the other legs whose stride is not known yet (FL has not stepped again since).
    waiting: [[f64; KEPT]; 4],
    waiting_n: [usize; 4],
    strides: usize,
    period_sum: f64,
    /// Sums of cos and sin of 2 pi lag, and their count, per leg.
    lag_cos: [f64; 4],
    lag_sin: [f64; 4],
    lag_n: [usize; 4],
}

impl PhaseRecorder {
    /// Takes a sample; true if FL touched down at it at the end of a step (a stride boundary).
    pub(super) fn record(&mut self, s: &Sensors) -> bool {
        let mut fl_stepped = false;
        for leg in 0..4 {
            let contact = s.paw_contact[leg];
            if self.in_contact[leg] && !contact {
                self.swing_start[leg] = Some(s.time);
            } else if contact && let Some(start) = self.swing_start[leg].take() {
                fl_stepped |= self.swing_ended(leg, start, s.time - start) && leg == 0;
            }
            self.in_contact[leg] = contact;
        }
        fl_stepped
    }

    /// A paw touched down after a swing of `duration` s that began at `start`; true if it was a step.
    fn swing_ended(&mut self, leg: usize, start: f64, duration: f64) -> bool {
        let is_step = duration >= STEP_FRACTION * self.reference[leg];
        self.reference[leg] = duration.max(REFERENCE_DECAY * self.reference[leg]);
        if !is_step {
            return false;
        }
        if leg == 0 {
            self.fl_stepped(start);
        } else if !self.place(leg, start) && self.waiting_n[leg] < KEPT {
            self.waiting[leg][self.waiting_n[leg]] = start;
            self.waiting_n[leg] += 1;
        }
        true
    }

    /// FL stepped at `lift_off`: a stride ended, and the steps waiting for it find their stride.
    fn fl_stepped(&mut self, lift_off: f64) {
        if self.fl_n > 0 {
            self.strides += 1;
            self.period_sum += lift_off - self.fl[self.fl_n - 1];
        }
        if self.fl_n == KEPT {
            self.fl.copy_within(1.., 0);
            self.fl_n -= 1;
        }
        self.fl[self.fl_n] = lift_off;
        self.fl_n += 1;
        self.add_lag(0, 0.0);
        for leg in 1..4 {
            let waiting = self.waiting[leg];
            let n = self.waiting_n[leg];
            self.waiting_n[leg] = 0;
            for &start in &waiting[..n] {
                if !self.place(leg, start) && self.waiting_n[leg] < KEPT {
                    self.waiting[leg][self.waiting_n[leg]] = start;
                    self.waiting_n[leg] += 1;
                }
            }
        }
    }

    /// Adds the lag of a step of `leg` lifting off at `start` if FL's lift-offs before and after it are
    /// known; false if the stride is not complete yet. A step before FL's first kept lift-off is dropped.
    fn place(&mut self, leg: usize, start: f64) -> bool {
        let fl = &self.fl[..self.fl_n];
        let Some(after) = fl.iter().position(|&t| t > start) else {
            return false;
        };
        if after > 0 {
            let (t0, t1) = (fl[after - 1], fl[after]);
            self.add_lag(leg, (start - t0) / (t1 - t0));
        }
        true
    }

    fn add_lag(&mut self, leg: usize, lag: f64) {
        let (sin, cos) = (TAU * lag).sin_cos();
        self.lag_cos[leg] += cos;
        self.lag_sin[leg] += sin;
        self.lag_n[leg] += 1;
    }

    pub(super) fn finish(&self) -> ContactPhases {
        let mut lag = [f64::NAN; 4];
        let mut lag_coherence = [f64::NAN; 4];
        if self.strides > 0 {
            for leg in 0..4 {
                let n = self.lag_n[leg] as f64;
                if n > 0.0 {
                    let (c, s) = (self.lag_cos[leg] / n, self.lag_sin[leg] / n);
                    lag[leg] = (s.atan2(c) / TAU).rem_euclid(1.0);
                    lag_coherence[leg] = (c * c + s * s).sqrt();
                }
            }
        }
        ContactPhases {
            strides: self.strides,
            stride_period: if self.strides > 0 {
                self.period_sum / self.strides as f64
            } else {
                f64::NAN
            },
            lag,
            lag_coherence,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Paws in contact but for the swing fraction `1 - duty` of each `period`, leg `i` lifting off
    /// `delays[i]` periods after FL; sampled every 30 ms for `secs`.
    fn walk(period: f64, duty: f64, delays: [f64; 4], secs: f64) -> ContactPhases {
        let mut p = PhaseRecorder::default();
        for k in 0..=(secs / 0.03) as usize {
            let t = k as f64 * 0.03;
            let contact = std::array::from_fn(|leg| {
                // Time since this leg's lift-off, in periods; the first lift-off at 0.5 s.
                let since = ((t - 0.5) / period - delays[leg]).rem_euclid(1.0);
                since >= 1.0 - duty
            });
            p.record(&Sensors {
                time: t,
                paw_contact: contact,
                ..Sensors::default()
            });
        }
        p.finish()
    }

    #[test]
    fn the_crawl_and_the_trot_give_their_lags() {
        for (delays, duty) in [([0.0, 0.5, 0.75, 0.25], 0.75), ([0.0, 0.5, 0.5, 0.0], 0.5)] {
            let m = walk(2.1, duty, delays, 12.0);
            // Lift-offs from 0.5 s every 2.1 s; a step counts at its touch-down, the trot's last after 12 s.
            assert_eq!(m.strides, if duty == 0.75 { 5 } else { 4 }, "{m:?}");
            assert!((m.stride_period - 2.1).abs() < 0.03, "{m:?}");
            for leg in 0..4 {
                let d = m.lag[leg] - delays[leg];
                // 30 ms sampling over a 2.1 s stride: within 0.015, on the circle.
                assert!((d - d.round()).abs() < 0.016, "leg {leg}: {m:?}");
                assert!(m.lag_coherence[leg] > 0.99, "{m:?}");
            }
        }
    }

    #[test]
    fn without_strides_the_phases_are_unknown() {
        let m = walk(20.0, 0.75, [0.0, 0.5, 0.75, 0.25], 5.0);
        assert_eq!(m.strides, 0);
        assert!(m.stride_period.is_nan() && m.lag.iter().all(|l| l.is_nan()));
    }

    #[test]
    fn a_hind_paw_unloading_in_mid_stance_is_not_a_step() {
        // The ERS-7's crawl: HL also leaves the ground for 120 ms in the middle of its stance (measured).
        let mut p = PhaseRecorder::default();
        for k in 0..=(12.0 / 0.03) as usize {
            let t = k as f64 * 0.03;
            let phase = |delay: f64| ((t - 0.5) / 2.1 - delay).rem_euclid(1.0);
            let swing = |delay: f64| phase(delay) >= 0.75;
            let hl_blip = (0.3..0.357).contains(&phase(0.75));
            p.record(&Sensors {
                time: t,
                paw_contact: [
                    !swing(0.0),
                    !swing(0.5),
                    !(swing(0.75) || hl_blip),
                    !swing(0.25),
                ],
                ..Sensors::default()
            });
        }
        let m = p.finish();
        assert!((m.stride_period - 2.1).abs() < 0.03, "{m:?}");
        let d = m.lag[2] - 0.75;
        assert!((d - d.round()).abs() < 0.016, "{m:?}");
        assert!(m.lag_coherence[2] > 0.99, "{m:?}");
    }

    #[test]
    fn the_steps_follow_a_drive_that_halves_the_period() {
        let mut p = PhaseRecorder::default();
        let mut t = 0.0;
        let mut cycle_start = 0.0;
        // Trot: 3 strides of 2 s, then 8 of 1 s.
        for period in [2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0] {
            while t < cycle_start + period {
                let f = (t - cycle_start) / period;
                let fl = !(0.5..1.0).contains(&f);
                let fr = !(0.0..0.5).contains(&f);
                p.record(&Sensors {
                    time: t,
                    paw_contact: [fl, fr, fr, fl],
                    ..Sensors::default()
                });
                t += 0.01;
            }
            cycle_start += period;
        }
        let m = p.finish();
        // Eleven steps of FL, the last not yet ended: ten steps, nine strides (one of them 1.5 s long, from
        // the slow rhythm into the fast one), none lost when the swings halved.
        assert_eq!(m.strides, 9, "{m:?}");
        assert!((m.stride_period - 11.5 / 9.0).abs() < 0.01, "{m:?}");
        for (leg, want) in [(1, 0.5), (2, 0.5), (3, 0.0)] {
            let d = m.lag[leg] - want;
            assert!((d - d.round()).abs() < 0.02, "leg {leg}: {m:?}");
        }
    }
}
