//! The gait family of the CPG: each gait's phase relations and duty factor, settling from random initial
//! states, transitions (settling time, no set-point step above steady walking's), the drive's hysteresis, and
//! the drive's and the turn's effect on the rhythm. Measured values are printed (`--nocapture`).

use cpg::cpg::{Cpg, CpgOutputs, relation_error};
use cpg::gaits::Gait;
use cpg::legs::N_LEGS;
use cpg::params::{CpgInputs, CpgParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 1e-3;

fn steps(seconds: f64) -> usize {
    (seconds / DT).round() as usize
}

fn commanded(gait: Gait) -> CpgInputs {
    CpgInputs {
        gait_command: gait.value(),
        ..CpgInputs::NEUTRAL
    }
}

/// The largest change of any hip and of any knee set point between two consecutive steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Steps {
    hip: f64,
    knee: f64,
}

impl Steps {
    fn add(&mut self, a: &CpgOutputs, b: &CpgOutputs) {
        for leg in 0..N_LEGS {
            self.hip = self.hip.max((b.hip[leg] - a.hip[leg]).abs());
            self.knee = self.knee.max((b.knee[leg] - a.knee[leg]).abs());
        }
    }

    fn max(self, o: Steps) -> Steps {
        Steps {
            hip: self.hip.max(o.hip),
            knee: self.knee.max(o.knee),
        }
    }
}

/// Largest set-point steps of a gait in steady locked walking over three cycles.
fn steady_steps(p: CpgParams, gait: Gait) -> Steps {
    let mut cpg = Cpg::new(CpgParams { gait, ..p });
    let mut out = Steps::default();
    let mut prev = cpg.outputs();
    for _ in 0..steps(3.0 * p.rhythm(gait).period()) {
        cpg.step(DT);
        let o = cpg.outputs();
        out.add(&prev, &o);
        prev = o;
    }
    out
}

/// Runs `cpg` for `seconds` and returns the time after which the relations of `gait` stay within `tol`
/// (None if they are not within it at the end), and the largest set-point steps.
fn settle(cpg: &mut Cpg, gait: Gait, seconds: f64, tol: f64) -> (Option<f64>, Steps) {
    let target = cpg.params().pattern(gait);
    let mut since = None;
    let mut worst = Steps::default();
    let mut prev = cpg.outputs();
    for k in 1..=steps(seconds) {
        cpg.step(DT);
        let o = cpg.outputs();
        worst.add(&prev, &o);
        prev = o;
        if relation_error(&cpg.cycle_fractions(), &target) < tol {
            since.get_or_insert(k as f64 * DT);
        } else {
            since = None;
        }
    }
    (since, worst)
}

#[test]
fn each_gait_starts_locked_with_its_lags_and_duty_factor() {
    for gait in Gait::ALL {
        let p = CpgParams {
            gait,
            ..CpgParams::default()
        };
        let pattern = p.pattern(gait);
        let period = p.rhythm(gait).period();
        let mut cpg = Cpg::new(p);
        assert!(relation_error(&cpg.cycle_fractions(), &pattern) < 1e-9);
        // Lift-off times of each leg over four cycles, from the stance flags.
        let mut prev = cpg.outputs();
        let mut lift_offs = vec![vec![]; N_LEGS];
        let mut stance = [0usize; N_LEGS];
        let n = steps(4.0 * period);
        for k in 1..=n {
            cpg.step(DT);
            let o = cpg.outputs();
            assert!(
                relation_error(&cpg.cycle_fractions(), &pattern) < 0.02,
                "{gait:?} at step {k}"
            );
            assert_eq!(o.gait, gait);
            for leg in 0..N_LEGS {
                if prev.stance[leg] && !o.stance[leg] {
                    lift_offs[leg].push(k as f64 * DT);
                }
                stance[leg] += usize::from(o.stance[leg]);
            }
            prev = o;
        }
        let fl = &lift_offs[0];
        let measured_period = (fl[fl.len() - 1] - fl[fl.len() - 2]) / period;
        assert!(
            (measured_period - 1.0).abs() < 0.01,
            "{gait:?}: period ratio {measured_period}"
        );
        for leg in 0..N_LEGS {
            let duty = stance[leg] as f64 / n as f64;
            assert!(
                (duty - pattern.duty_factor).abs() < 0.02,
                "{gait:?} leg {leg}: duty {duty}"
            );
            let t0 = fl[1];
            let next = lift_offs[leg].iter().find(|&&t| t >= t0 - 1e-9).unwrap();
            let lag = (next - t0) / period;
            assert!(
                (lag - pattern.lift_off_delay[leg]).abs() < 0.02,
                "{gait:?} leg {leg}: lag {lag}, want {}",
                pattern.lift_off_delay[leg]
            );
        }
    }
}

#[test]
fn every_gait_settles_from_random_initial_states_within_three_cycles() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for (gait, omega_sw) in Gait::ALL
        .into_iter()
        .flat_map(|g| [1.0, 6.0, 12.0].map(|w| (g, w)))
    {
        let p = CpgParams {
            gait,
            omega_sw,
            ..CpgParams::default()
        };
        let period = p.rhythm(gait).period();
        let mut slowest: f64 = 0.0;
        for trial in 0..25 {
            let mut cpg = Cpg::new(p);
            // Anywhere in a disc of 1.5 amplitudes, phases and amplitudes independent per leg.
            let mut u = [0.0; N_LEGS];
            let mut z = [0.0; N_LEGS];
            for leg in 0..N_LEGS {
                let a = p.amplitude(leg) * 1.5 * rng.random::<f64>().sqrt();
                let phi = rng.random_range(0.0..std::f64::consts::TAU);
                (u[leg], z[leg]) = (a * phi.cos(), a * phi.sin());
            }
            cpg.set_oscillators(u, z);
            // Settled means within 0.1 rad from then on, checked over two more cycles.
            let (since, _) = settle(&mut cpg, gait, 5.0 * period, 0.1);
            let cycles = since.map_or(f64::INFINITY, |t| t / period);
            assert!(
                cycles <= 3.0,
                "{gait:?} at omega_sw {omega_sw} trial {trial}: settled after {cycles} cycles"
            );
            slowest = slowest.max(cycles);
        }
        println!(
            "{gait:?} at omega_sw {omega_sw}: 25 random initial states, slowest within 0.1 rad after {slowest:.2} cycles"
        );
    }
}

#[test]
fn transitions_settle_within_two_cycles_and_step_no_further_than_steady_walking() {
    for omega_sw in [3.0, 6.0, 12.0] {
        for from in Gait::ALL {
            for to in Gait::ALL.into_iter().filter(|&g| g != from) {
                let p = CpgParams {
                    gait: from,
                    omega_sw,
                    ..CpgParams::default()
                };
                // Two cycles of the shorter period: the stricter reading of "two cycles".
                let cycle = p.rhythm(from).period().min(p.rhythm(to).period());
                let mut cpg = Cpg::new(p);
                for _ in 0..steps(1.3 * p.rhythm(from).period()) {
                    cpg.step(DT);
                }
                cpg.set_inputs(commanded(to));
                let (since, worst) = settle(&mut cpg, to, 6.0 * cycle, 0.1);
                let cycles = since.map_or(f64::INFINITY, |t| t / cycle);
                assert!(
                    cycles <= 2.0,
                    "omega {omega_sw} {from:?} -> {to:?}: settled after {cycles} cycles"
                );
                assert!(!cpg.gait_control().in_transition(), "the transition ended");
                let steady = steady_steps(p, from).max(steady_steps(p, to));
                assert!(
                    worst.hip <= steady.hip * (1.0 + 1e-4)
                        && worst.knee <= steady.knee * (1.0 + 1e-4),
                    "omega {omega_sw} {from:?} -> {to:?}: steps {worst:?} against steady {steady:?}"
                );
                if omega_sw == 6.0 {
                    println!(
                        "{from:?} -> {to:?}: within 0.1 rad after {cycles:.2} cycles; largest steps hip {:.5} knee \
                         {:.5} deg (steady {:.5} / {:.5})",
                        worst.hip, worst.knee, steady.hip, steady.knee
                    );
                }
            }
        }
    }
}

#[test]
fn a_switch_during_a_transition_starts_from_where_the_relations_are() {
    let p = CpgParams::default();
    let mut cpg = Cpg::new(p);
    cpg.set_inputs(commanded(Gait::Trot));
    let mut prev = cpg.outputs();
    let mut worst = Steps::default();
    for _ in 0..300 {
        cpg.step(DT);
        let o = cpg.outputs();
        worst.add(&prev, &o);
        prev = o;
    }
    assert!(cpg.outputs().transition < 1.0);
    cpg.set_inputs(commanded(Gait::Bound));
    assert_eq!(
        cpg.outputs().gait,
        Gait::Trot,
        "the switch happens at the next step"
    );
    let (since, more) = settle(&mut cpg, Gait::Bound, 4.0, 0.1);
    let period = p.rhythm(Gait::Bound).period();
    assert!(since.unwrap() <= 2.0 * period, "{since:?}");
    let steady = steady_steps(p, Gait::Walk).max(steady_steps(p, Gait::Bound));
    let worst = worst.max(more);
    assert!(
        worst.hip <= steady.hip * (1.0 + 1e-4),
        "{worst:?} {steady:?}"
    );
}

#[test]
fn the_drive_switches_walk_and_trot_with_hysteresis() {
    let p = CpgParams::default();
    let mut cpg = Cpg::new(p);
    // Ramp 0 -> 1 -> 0 over 20 s; note the drive at every switch.
    let mut switches = vec![];
    let n = steps(20.0);
    let mut last = cpg.gait();
    for k in 0..n {
        let s = k as f64 / n as f64;
        let drive = 1.0 - (2.0 * s - 1.0).abs();
        cpg.set_inputs(CpgInputs {
            drive,
            ..CpgInputs::NEUTRAL
        });
        cpg.step(DT);
        if cpg.gait() != last {
            last = cpg.gait();
            switches.push((last, drive));
        }
    }
    assert_eq!(switches.len(), 2, "{switches:?}");
    let (up, down) = (switches[0], switches[1]);
    assert_eq!(up.0, Gait::Trot);
    assert!((up.1 - p.drive.walk_to_trot).abs() < 1e-3, "{up:?}");
    assert_eq!(down.0, Gait::Walk);
    assert!((down.1 - p.drive.trot_to_walk()).abs() < 1e-3, "{down:?}");
    // Back and forth inside the band: no switch.
    let mut cpg = Cpg::new(p);
    for k in 0..steps(10.0) {
        let drive = 0.45 + 0.04 * (k as f64 * DT * 3.0).sin();
        cpg.set_inputs(CpgInputs {
            drive,
            ..CpgInputs::NEUTRAL
        });
        cpg.step(DT);
        assert_eq!(cpg.gait(), Gait::Walk);
    }
}

/// Period (from FL's lift-offs) and per-leg hip amplitude over the last of `cycles` cycles.
fn measure(cpg: &mut Cpg, seconds: f64) -> (f64, [f64; N_LEGS]) {
    let mut prev = cpg.outputs();
    let mut lift_offs = vec![];
    let n = steps(seconds);
    let mut lo = [f64::MAX; N_LEGS];
    let mut hi = [f64::MIN; N_LEGS];
    for k in 1..=n {
        cpg.step(DT);
        let o = cpg.outputs();
        if prev.stance[0] && !o.stance[0] {
            lift_offs.push(k as f64 * DT);
        }
        if k > n / 2 {
            for leg in 0..N_LEGS {
                lo[leg] = lo[leg].min(o.hip[leg]);
                hi[leg] = hi[leg].max(o.hip[leg]);
            }
        }
        prev = o;
    }
    let period = lift_offs[lift_offs.len() - 1] - lift_offs[lift_offs.len() - 2];
    (period, std::array::from_fn(|leg| (hi[leg] - lo[leg]) / 2.0))
}

#[test]
fn the_drive_sets_frequency_and_amplitude() {
    let mut p = CpgParams::default();
    p.drive.amplitude_gain = 0.4;
    for drive in [0.2, 0.45] {
        let mut cpg = Cpg::with_inputs(
            p,
            CpgInputs {
                drive,
                ..CpgInputs::NEUTRAL
            },
        );
        let omega = p.omega_sw * (1.0 + p.drive.frequency_gain * drive);
        let want_period = 4.0 * std::f64::consts::PI / omega;
        let (period, amp) = measure(&mut cpg, 6.0 * want_period);
        assert!(
            (period / want_period - 1.0).abs() < 0.01,
            "drive {drive}: period {period} vs {want_period}"
        );
        for (leg, a) in amp.iter().enumerate() {
            let want = p.amplitude(leg) * (1.0 + 0.4 * drive);
            assert!(
                (a / want - 1.0).abs() < 0.01,
                "drive {drive} leg {leg}: amplitude {a} vs {want}"
            );
        }
    }
}

#[test]
fn a_left_turn_shortens_the_left_strides_and_lengthens_the_right() {
    let p = CpgParams::default();
    let turn = 0.6;
    let mut cpg = Cpg::with_inputs(
        p,
        CpgInputs {
            turn,
            ..CpgInputs::NEUTRAL
        },
    );
    let (period, amp) = measure(&mut cpg, 4.0 * p.period());
    assert!(
        (period / p.period() - 1.0).abs() < 0.01,
        "the turn leaves the rhythm alone: {period}"
    );
    let g = p.turn.amplitude_gain;
    for (leg, side) in [(0, 1.0), (1, -1.0), (2, 1.0), (3, -1.0)] {
        let want = p.amplitude(leg) * (1.0 - side * g * turn);
        assert!(
            (amp[leg] / want - 1.0).abs() < 0.01,
            "leg {leg}: {} vs {want}",
            amp[leg]
        );
    }
    // The relations hold while turning.
    assert!(relation_error(&cpg.cycle_fractions(), &p.pattern(Gait::Walk)) < 0.02);
}

#[test]
fn a_turn_offset_gain_shifts_the_strokes_of_the_two_sides_apart() {
    let mut p = CpgParams::default();
    p.turn.offset_gain = 8.0;
    p.turn.amplitude_gain = 0.0;
    let turn = -0.5;
    let cpg = Cpg::with_inputs(
        p,
        CpgInputs {
            turn,
            ..CpgInputs::NEUTRAL
        },
    );
    let straight = Cpg::new(p);
    let (a, b) = (cpg.outputs(), straight.outputs());
    // Paw forward is +J1 for the fore legs and -J1 for the hind legs; a right turn (-) moves the right paws'
    // strokes forward by 4 deg and the left ones' backward.
    let shift = [-4.0, 4.0, 4.0, -4.0];
    for (leg, want) in shift.iter().enumerate() {
        assert!((a.hip[leg] - b.hip[leg] - want).abs() < 1e-9, "leg {leg}");
    }
}

#[test]
fn after_a_transition_the_coupling_closes_what_is_left() {
    // The transition ends within 0.01 rad; the plain coupling (and its no-hurry limit) takes the rest. The
    // two-beat gaits lock exactly (the walk keeps a periodic 0.02 rad from the ideal cycle, see steady runs).
    for drive in [0.0, 0.8] {
        for to in [Gait::Trot, Gait::Pace, Gait::Bound] {
            let p = CpgParams::default();
            let mut cpg = Cpg::new(p);
            cpg.set_inputs(CpgInputs {
                drive,
                gait_command: to.value(),
                ..CpgInputs::NEUTRAL
            });
            let period = cpg.rhythm().period();
            for _ in 0..steps(2.0 * p.period()) {
                cpg.step(DT);
            }
            assert!(!cpg.gait_control().in_transition());
            let settled = relation_error(&cpg.cycle_fractions(), &p.pattern(to));
            for _ in 0..steps(6.0 * period) {
                cpg.step(DT);
            }
            let later = relation_error(&cpg.cycle_fractions(), &p.pattern(to));
            assert!(
                later < 1e-3,
                "drive {drive} {to:?}: {settled} -> {later} rad"
            );
        }
    }
}
