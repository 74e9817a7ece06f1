//! Which gait the network is in, and how it moves from one gait to the next.
//!
//! # Selection
//! The network starts in the `gait` parameter's gait. Afterwards the last command wins:
//! - `gait_command` 1..4 holds that gait for as long as it is set (0, its start value, hands the choice back);
//! - while `gait_command` is 0, the drive switches walk -> trot when it rises to `drive_walk_to_trot` and
//!   trot -> walk when it falls below `drive_walk_to_trot - drive_hysteresis`. The gap is the hysteresis of
//!   animal walk-trot transitions (Aoi et al. 2013; the drive thresholds of Matos, Santos and Pinto 2009): a
//!   drive that lingers near one threshold does not switch back and forth. The drive's gait switches are
//!   events, crossings of a threshold: a drive that starts above `drive_walk_to_trot` leaves the starting gait
//!   alone, so `gait = bound` with any drive bounds until the drive crosses a threshold or a command comes.
//!   The trigger's state (above or below) starts from the drive at initialization (between the thresholds:
//!   "above" if the starting gait is the trot) and follows the drive even while a command holds a gait, so
//!   releasing the command does not fire a stale crossing.
//!
//! # Transition
//! A switch moves the phase relations (lift-off delays) and the duty factor from where they are to the new
//! gait's over `transition_cycles` gait cycles, along a smoothstep `3 s^2 - 2 s^3` so that they start and stop
//! without a kink; each delay moves the short way round the cycle. The coupling pulls the legs after the
//! moving relations. Until the legs are within [`SETTLED`] of the new relations the network is *in
//! transition*: the coupling is at least `transition_coupling` per gait cycle, so a transition takes the same
//! number of cycles at any frequency (the steady coupling `coupling` is per second). From the first switch on,
//! no leg moves faster than in its steady swing ([`crate::cpg`]'s speed limit), so no set point steps further
//! than steady walking ever does, during a transition or in the corrections after it. A network that has never
//! switched is exactly the paper's. A switch during a transition starts from the relations reached.

use crate::gaits::{Gait, GaitPattern};
use crate::legs::N_LEGS;
use crate::params::{CpgInputs, CpgParams};

/// How close to the new gait's relations the legs must come for a transition to end (rad, see
/// [`crate::cpg::relation_error`]): ten times closer than the 0.1 rad the legs are required to settle to.
pub const SETTLED: f64 = 0.01;

/// Number of floats in [`GaitControl::to_floats`].
pub const N_CONTROL_STATE: usize = 5 + N_LEGS + 1;

/// The gait selection and the transition in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitControl {
    /// The gait commanded last: the network is in it or on its way to it.
    selected: Gait,
    /// The drive's trigger: above the walk-to-trot threshold since it last crossed one.
    drive_high: bool,
    /// Whether a switch has happened (the speed limit holds from then on).
    switched: bool,
    /// In transition: switched and not yet within [`SETTLED`] of the new relations.
    transitioning: bool,
    /// Where the blend in progress started: the relations and duty factor at the switch (None when no blend is
    /// in progress).
    from: Option<GaitPattern>,
    /// Progress of the transition, 0..1 (1: done, or none).
    progress: f64,
}

impl GaitControl {
    /// Locked in the starting gait, the trigger set from the drive at initialization.
    pub fn new(p: &CpgParams, drive: f64) -> GaitControl {
        let d = &p.drive;
        let drive_high = if drive >= d.walk_to_trot {
            true
        } else if drive < d.trot_to_walk() {
            false
        } else {
            p.gait == Gait::Trot
        };
        GaitControl {
            selected: p.gait,
            drive_high,
            switched: false,
            transitioning: false,
            from: None,
            progress: 1.0,
        }
    }

    /// The gait commanded last.
    pub fn selected(&self) -> Gait {
        self.selected
    }

    /// Progress of the latest transition (1: done, or none yet).
    pub fn progress(&self) -> f64 {
        self.progress
    }

    /// Whether a transition is in progress: from a switch until the legs have settled to the new relations.
    pub fn in_transition(&self) -> bool {
        self.transitioning
    }

    /// Whether the speed limit holds: from the first switch on.
    pub fn limits_speed(&self) -> bool {
        self.switched
    }

    /// Reads the commands at the start of a step: a gait command, or a drive crossing a threshold, may begin
    /// a transition.
    pub fn select(&mut self, p: &CpgParams, c: &CpgInputs) {
        let crossed = self.drive_trigger(p, c.drive);
        let wanted = Gait::from_value(c.gait_command).or(crossed);
        if let Some(gait) = wanted
            && gait != self.selected
        {
            let from = self.pattern(p);
            self.selected = gait;
            self.switched = true;
            self.transitioning = true;
            (self.from, self.progress) = if p.transition_cycles > 0.0 {
                (Some(from), 0.0)
            } else {
                (None, 1.0)
            };
        }
    }

    /// The drive's hysteresis: the gait a threshold crossing calls for, if the drive crossed one.
    fn drive_trigger(&mut self, p: &CpgParams, drive: f64) -> Option<Gait> {
        if !self.drive_high && drive >= p.drive.walk_to_trot {
            self.drive_high = true;
            Some(Gait::Trot)
        } else if self.drive_high && drive < p.drive.trot_to_walk() {
            self.drive_high = false;
            Some(Gait::Walk)
        } else {
            None
        }
    }

    /// The relations and duty factor the coupling attracts the legs to now. Exactly the selected gait's once
    /// the transition is complete.
    pub fn pattern(&self, p: &CpgParams) -> GaitPattern {
        let to = p.pattern(self.selected);
        let Some(from) = self.from else {
            return to;
        };
        let s = self.progress;
        let w = s * s * (3.0 - 2.0 * s);
        // Each delay the short way round the cycle.
        let lift_off_delay = std::array::from_fn(|leg| {
            let d = to.lift_off_delay[leg] - from.lift_off_delay[leg];
            from.lift_off_delay[leg] + (d - d.round()) * w
        });
        GaitPattern {
            lift_off_delay,
            duty_factor: from.duty_factor + (to.duty_factor - from.duty_factor) * w,
        }
    }

    /// Moves a transition on by `dt` seconds of a cycle lasting `period` seconds; `error` is how far the legs
    /// are from the relations of [`GaitControl::pattern`] ([`crate::cpg::relation_error`]). Once the relations
    /// are the new gait's and the legs within [`SETTLED`] of them, the transition is over.
    pub fn advance(&mut self, p: &CpgParams, dt: f64, period: f64, error: f64) {
        if self.from.is_some() {
            self.progress = (self.progress + dt / (p.transition_cycles * period)).min(1.0);
            if self.progress >= 1.0 {
                self.from = None;
            }
        } else if error < SETTLED {
            self.transitioning = false;
        }
    }

    /// The state as floats: selected gait's value, trigger, switched, in transition, progress, then the blend's
    /// starting relations (FL..HR delays and duty factor; all 0 when no blend is in progress).
    pub fn to_floats(&self) -> [f64; N_CONTROL_STATE] {
        let mut s = [0.0; N_CONTROL_STATE];
        s[0] = self.selected.value() as f64;
        s[1] = f64::from(u8::from(self.drive_high));
        s[2] = f64::from(u8::from(self.switched));
        s[3] = f64::from(u8::from(self.transitioning));
        s[4] = self.progress;
        if let Some(from) = self.from {
            s[5..5 + N_LEGS].copy_from_slice(&from.lift_off_delay);
            s[5 + N_LEGS] = from.duty_factor;
        }
        s
    }

    /// Rebuilds a state from [`GaitControl::to_floats`], refusing values no run can reach.
    pub fn from_floats(s: &[f64]) -> Result<GaitControl, String> {
        if s.len() != N_CONTROL_STATE {
            return Err(format!(
                "a gait control state has {N_CONTROL_STATE} values, not {}",
                s.len()
            ));
        }
        let selected = Some(s[0])
            .filter(|v| v.fract() == 0.0 && v.abs() < 1e9)
            .and_then(|v| Gait::from_value(v as i32))
            .ok_or_else(|| format!("the selected gait {} is not a gait's value (1..4)", s[0]))?;
        let flag = |v: f64, what: &str| match v {
            0.0 => Ok(false),
            1.0 => Ok(true),
            _ => Err(format!("{what} must be 0 or 1, got {v}")),
        };
        let drive_high = flag(s[1], "the drive trigger")?;
        let switched = flag(s[2], "the switched flag")?;
        let transitioning = flag(s[3], "the transition flag")?;
        if transitioning && !switched {
            return Err(
                "a transition in progress without a switch is not a state any run reaches".into(),
            );
        }
        let progress = s[4];
        if !(0.0..=1.0).contains(&progress) {
            return Err(format!(
                "the transition progress must lie in [0, 1], got {progress}"
            ));
        }
        let from = if progress < 1.0 {
            Some(blend_start(&s[5..])?)
        } else if s[5..].iter().all(|v| *v == 0.0) {
            None
        } else {
            return Err("a completed transition has no starting relations: they must be 0".into());
        };
        Ok(GaitControl {
            selected,
            drive_high,
            switched,
            transitioning,
            from,
            progress,
        })
    }
}

/// The starting relations of a blend in progress from their floats (FL..HR delays, duty factor).
fn blend_start(s: &[f64]) -> Result<GaitPattern, String> {
    let mut lift_off_delay = [0.0; N_LEGS];
    for (d, v) in lift_off_delay.iter_mut().zip(s) {
        if !(v.is_finite() && v.abs() <= 2.0) {
            return Err(format!(
                "the transition's starting lift-off delay {v} is not within [-2, 2] cycles"
            ));
        }
        *d = *v;
    }
    let duty_factor = s[N_LEGS];
    if !(duty_factor > 0.0 && duty_factor < 1.0) {
        return Err(format!(
            "the transition's starting duty factor must lie strictly between 0 and 1, got {duty_factor}"
        ));
    }
    Ok(GaitPattern {
        lift_off_delay,
        duty_factor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(drive: f64, gait_command: i32) -> CpgInputs {
        CpgInputs {
            drive,
            turn: 0.0,
            gait_command,
        }
    }

    #[test]
    fn the_drive_switches_with_hysteresis() {
        let p = CpgParams::default();
        let mut g = GaitControl::new(&p, 0.0);
        let mut seen = vec![];
        // Up to 0.45 (inside the band), to 0.55 (above), back to 0.45 (inside), to 0.35 (below).
        for d in [
            0.1, 0.45, 0.49, 0.5, 0.55, 0.45, 0.41, 0.39, 0.35, 0.45, 0.49,
        ] {
            g.select(&p, &inputs(d, 0));
            seen.push(g.selected());
        }
        use Gait::{Trot as T, Walk as W};
        assert_eq!(seen, [W, W, W, T, T, T, T, W, W, W, W]);
    }

    #[test]
    fn a_command_holds_its_gait_and_releasing_it_fires_no_stale_crossing() {
        let p = CpgParams::default();
        let mut g = GaitControl::new(&p, 0.0);
        g.select(&p, &inputs(0.0, Gait::Bound.value()));
        assert_eq!(g.selected(), Gait::Bound);
        // The drive crosses up while bound is held: no trot.
        g.select(&p, &inputs(0.8, Gait::Bound.value()));
        assert_eq!(g.selected(), Gait::Bound);
        // Released above the threshold: the crossing happened already, the bound stays.
        g.select(&p, &inputs(0.8, 0));
        assert_eq!(g.selected(), Gait::Bound);
        // The next crossing (down) acts.
        g.select(&p, &inputs(0.3, 0));
        assert_eq!(g.selected(), Gait::Walk);
    }

    #[test]
    fn the_trigger_starts_from_the_initial_drive() {
        let p = CpgParams::default();
        // A trot started inside the band counts as above: falling below the band walks.
        let trot = CpgParams {
            gait: Gait::Trot,
            ..p
        };
        let mut g = GaitControl::new(&trot, 0.45);
        g.select(&trot, &inputs(0.45, 0));
        assert_eq!(g.selected(), Gait::Trot);
        g.select(&trot, &inputs(0.39, 0));
        assert_eq!(g.selected(), Gait::Walk);
        // A walk started above the threshold stays a walk until the drive crosses again.
        let mut g = GaitControl::new(&p, 0.9);
        g.select(&p, &inputs(0.9, 0));
        assert_eq!(g.selected(), Gait::Walk);
    }

    #[test]
    fn the_blend_moves_the_short_way_and_ends_exactly_on_the_gait() {
        let p = CpgParams::default();
        let mut g = GaitControl::new(&p, 0.0);
        g.select(&p, &inputs(0.0, Gait::Trot.value()));
        assert_eq!(g.progress(), 0.0);
        assert_eq!(g.pattern(&p), p.pattern(Gait::Walk));
        g.advance(&p, 0.25, 1.0, 1.0);
        let mid = g.pattern(&p);
        // Walk -> trot: HL 0.75 -> 0.5 and HR 0.25 -> 0 move back by half of a quarter; the duty factor is
        // half way from 0.75 to 0.5.
        assert!((mid.lift_off_delay[2] - 0.625).abs() < 1e-12, "{mid:?}");
        assert!((mid.lift_off_delay[3] - 0.125).abs() < 1e-12, "{mid:?}");
        assert!((mid.duty_factor - 0.625).abs() < 1e-12);
        g.advance(&p, 0.3, 1.0, 1.0);
        assert!(g.in_transition(), "not settled yet");
        g.advance(&p, 0.001, 1.0, 0.5 * SETTLED);
        assert!(!g.in_transition());
        assert_eq!(g.progress(), 1.0);
        assert_eq!(g.pattern(&p), p.pattern(Gait::Trot));
    }

    #[test]
    fn float_round_trip_and_refusals() {
        let p = CpgParams::default();
        let mut g = GaitControl::new(&p, 0.0);
        g.select(&p, &inputs(0.0, Gait::Pace.value()));
        g.advance(&p, 0.3, 2.0, 1.0);
        let s = g.to_floats();
        assert_eq!(GaitControl::from_floats(&s).unwrap(), g);
        assert!(GaitControl::from_floats(&s[1..]).is_err());
        for (at, v) in [
            (0, 0.0),
            (0, 2.5),
            (1, 0.5),
            (2, 2.0),
            (2, 0.0),
            (3, 0.5),
            (4, 1.5),
            (5, 3.0),
            (9, 1.0),
        ] {
            let mut b = s;
            b[at] = v;
            assert!(GaitControl::from_floats(&b).is_err(), "field {at} = {v}");
        }
    }
}
