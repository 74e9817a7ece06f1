//! The progress line of a session ([`progress_line`]) and how long the session still takes: the ETA
//! estimator ([`EtaEstimator`]).
//!
//! The estimator works on the session's own clock, fed one finished generation at a time, and never reads
//! the wall clock itself, so it can be tested on a simulated clock and restored from a checkpoint (it is
//! serialised there, and a resumed session's clock continues from the elapsed time stored in it).
//!
//! # The estimate
//! The work still to do is counted in *simulated seconds*, which follows both things that make
//! generations differ: the number of simulations per generation (the feasible share, under the tournament
//! method, and copies of earlier chromosomes, which are not simulated again) and how long each runs (a
//! fall ends a simulation early). In the first run, every generation still to come is expected to need
//! what recent generations needed (the mean of the last three, or the last one if it needed more: early
//! in a run the demand rises as the feasible share grows and fewer gaits fall). From the second run on,
//! the generations still to come are expected to need what the same generations of the previous run
//! needed, so the cheap start of a new run does not shrink the estimate. The work is divided by the
//! session's throughput, simulated seconds per wall second over the whole session, which the per-step
//! cost of the plant keeps nearly constant. Until the last few predictions of the session's total time
//! agree (or a tenth of the generations is done), the estimate says "estimating" instead of a number.

use serde::{Deserialize, Serialize};

/// In the first run, generations whose simulated seconds are averaged for the ones still to come.
const WINDOW: usize = 3;
/// A number is shown once this many consecutive predictions of the session's total time agree...
const STABLE_COUNT: usize = 3;
/// ...within this relative spread (max - min over their mean).
const STABLE_SPREAD: f64 = 0.2;
/// A number is shown anyway once this share of the generations is done (and at least [`STABLE_COUNT`]).
const SHOW_AFTER_SHARE: f64 = 0.1;

/// The ETA estimator of a session (see the module documentation). Serialisable, so a checkpoint keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EtaEstimator {
    /// Generations in the whole session (all methods and runs).
    pub total_generations: u64,
    /// Generations per run.
    pub generations_per_run: u64,
    /// Generations finished, in this process and before a resume.
    pub done_generations: u64,
    /// Wall time of the session so far (s), across resumes.
    pub elapsed_s: f64,
    /// Simulated plant time the session has run so far (s).
    pub simulated_s: f64,
    /// Simulated seconds of each generation of the run in progress.
    current: Vec<f64>,
    /// Simulated seconds of each generation of the last finished run (empty in the first run).
    previous: Vec<f64>,
    /// Predicted total wall time of the session after each of the last [`STABLE_COUNT`] generations.
    predictions: Vec<f64>,
    /// Once stable, a number is shown from then on.
    settled: bool,
}

/// What [`EtaEstimator::remaining`] says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Eta {
    /// Not enough is known yet for a number that will hold.
    Estimating,
    /// Wall seconds still to go.
    Remaining(f64),
    /// Every generation is done.
    Done,
}

impl EtaEstimator {
    /// A new session of `total_generations` generations in runs of `generations_per_run`, nothing done yet.
    pub fn new(total_generations: u64, generations_per_run: u64) -> EtaEstimator {
        EtaEstimator {
            total_generations,
            generations_per_run: generations_per_run.max(1),
            done_generations: 0,
            elapsed_s: 0.0,
            simulated_s: 0.0,
            current: vec![],
            previous: vec![],
            predictions: vec![],
            settled: false,
        }
    }

    /// Adds wall time spent outside generations (e.g. simulating the hand-tuned gait or re-simulating a
    /// run's best gait), so the session's clock and throughput include it.
    pub fn add_time(&mut self, wall_s: f64, simulated_s: f64) {
        self.elapsed_s += wall_s.max(0.0);
        self.simulated_s += simulated_s.max(0.0);
    }

    /// One generation finished: it took `wall_s` of wall time and simulated `simulated_s` of plant time.
    pub fn record_generation(&mut self, wall_s: f64, simulated_s: f64) {
        self.add_time(wall_s, simulated_s);
        self.done_generations += 1;
        self.current.push(simulated_s.max(0.0));
        if self.current.len() as u64 >= self.generations_per_run {
            self.previous = std::mem::take(&mut self.current);
        }
        if let Some(left) = self.predict() {
            self.predictions.push(self.elapsed_s + left);
            if self.predictions.len() > STABLE_COUNT {
                self.predictions.remove(0);
            }
        }
        if !self.settled {
            let share = self.done_generations as f64 / self.total_generations.max(1) as f64;
            let generations = self.current.len() + self.previous.len();
            let enough = share >= SHOW_AFTER_SHARE && generations >= STABLE_COUNT;
            self.settled = self.is_stable() || (enough && self.predict().is_some());
        }
    }

    /// Raises the number of generations of the session (runs added on resume).
    pub fn set_total_generations(&mut self, total: u64) {
        self.total_generations = total.max(self.done_generations);
    }

    /// Simulated seconds the generations still to run will need.
    fn demand_left(&self) -> Option<f64> {
        let left = self.total_generations.saturating_sub(self.done_generations);
        let per_run = self.generations_per_run as usize;
        if self.previous.len() == per_run {
            // The rest of this run as the same generations of the last run, then whole runs like it.
            let pos = self.current.len();
            let this_run: f64 = self.previous[pos.min(per_run)..].iter().sum();
            let left_after = left.saturating_sub((per_run - pos) as u64);
            let whole: f64 = self.previous.iter().sum();
            return Some(this_run + whole * left_after as f64 / per_run as f64);
        }
        let recent = &self.current[self.current.len().saturating_sub(WINDOW)..];
        let last = *recent.last()?;
        let mean = recent.iter().sum::<f64>() / recent.len() as f64;
        // Rising (the start of a run): the last generation plus the rise it showed over the mean.
        let per_generation = mean.max(last);
        Some(left as f64 * per_generation)
    }

    /// The raw prediction of the wall seconds still to go, `None` while nothing has been simulated.
    fn predict(&self) -> Option<f64> {
        if self.done_generations >= self.total_generations {
            return Some(0.0);
        }
        if self.simulated_s <= 0.0 || self.elapsed_s <= 0.0 {
            return None;
        }
        let throughput = self.simulated_s / self.elapsed_s; // simulated s per wall s
        Some(self.demand_left()? / throughput)
    }

    fn is_stable(&self) -> bool {
        if self.predictions.len() < STABLE_COUNT {
            return false;
        }
        let lo = self
            .predictions
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let hi = self.predictions.iter().cloned().fold(0.0, f64::max);
        let mean = self.predictions.iter().sum::<f64>() / self.predictions.len() as f64;
        mean > 0.0 && (hi - lo) / mean <= STABLE_SPREAD
    }

    /// The estimate of the wall time still to go.
    pub fn remaining(&self) -> Eta {
        if self.done_generations >= self.total_generations {
            return Eta::Done;
        }
        match self.predict() {
            Some(left) if self.settled => Eta::Remaining(left),
            _ => Eta::Estimating,
        }
    }

    /// "about 3m 20s left", "estimating time left", "done".
    pub fn remaining_text(&self) -> String {
        match self.remaining() {
            Eta::Estimating => "estimating time left".into(),
            Eta::Remaining(s) => format!("about {} left", duration_text(s)),
            Eta::Done => "done".into(),
        }
    }
}

/// A duration for people: "45 s", "3m 20s", "2h 05m".
pub fn duration_text(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{}m {:02}s", s / 60, s % 60)
    } else {
        let m = (s + 30) / 60;
        format!("{}h {:02}m", m / 60, m % 60)
    }
}

/// The median of the values (`None` if there are none).
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// What one progress line shows (see [`progress_line`]).
pub struct ProgressLine<'a> {
    /// Method name.
    pub method: &'a str,
    /// Run number (from 1).
    pub run: usize,
    /// Runs per method.
    pub runs: usize,
    /// Generation index (0 = initial population).
    pub generation: usize,
    /// Generations per run.
    pub generations: usize,
    /// Lowest fitness of the run so far.
    pub best_of_run: Option<f64>,
    /// Median fitness of the generation's feasible members.
    pub median: Option<f64>,
    /// Share of this generation's simulations in which the robot fell (`None`: none simulated).
    pub fallen: Option<f64>,
    /// Share of feasible members.
    pub feasible: f64,
    /// Simulations per wall second in this generation.
    pub simulations_per_s: f64,
    /// The session's clock and estimate.
    pub eta: &'a EtaEstimator,
}

/// One progress line (generations counted from 0, the initial population, as in `generations.csv`; runs
/// from 1): "tournament run 1/3, generation 12/49 | fitness (lower is better): best of run
/// 0.3412, generation median 0.3901 | fallen 4 % | feasible 100 % | 31.2 sim/s | 1m 05s, about 3m 20s left".
pub fn progress_line(p: &ProgressLine) -> String {
    let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.4}"));
    format!(
        "{} run {}/{}, generation {}/{} | fitness (lower is better): best of run {}, generation median {} | fallen {} | feasible {:.0} % | {:.1} sim/s | {} elapsed, {}",
        p.method,
        p.run,
        p.runs,
        p.generation,
        p.generations.saturating_sub(1),
        f(p.best_of_run),
        f(p.median),
        p.fallen
            .map_or("-".into(), |v| format!("{:.0} %", 100.0 * v)),
        100.0 * p.feasible,
        p.simulations_per_s,
        duration_text(p.eta.elapsed_s),
        p.eta.remaining_text()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn durations_read_well() {
        assert_eq!(duration_text(44.6), "45 s");
        assert_eq!(duration_text(200.0), "3m 20s");
        assert_eq!(duration_text(3600.0 * 5.0 + 4.0 * 60.0 + 40.0), "5h 05m");
        assert_eq!(duration_text(-3.0), "0 s");
    }

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&[3.0, 1.0, 20.0]), Some(3.0));
        assert_eq!(median(&[0.3, 0.4, 20.0, 21.0]), Some(10.2));
        assert_eq!(median(&[]), None);
    }

    /// One generation of a made-up session: (wall s, simulated s).
    type Generation = (f64, f64);

    /// A session of `runs` runs x `generations` generations of population 50 that behaves like the
    /// tournament method on the gait problem did in the recorded experiment (docs/experiment), on a
    /// simulated clock: generation 0 simulates only the feasible third of a random population and the
    /// feasible share then rises to about 95 % within five generations; at first almost every gait falls
    /// (which ends its 12 s simulation early, after 0.3-6 s), later 5 %; each simulation's wall cost is
    /// proportional to its simulated time with +-30 % noise, and the machine's speed drifts by 25 % over
    /// the session (other work on it). Generation wall times then go from about a fifth of the later
    /// ones to all of them, as recorded.
    fn made_up_session(runs: usize, generations: usize, seed: u64) -> Vec<Generation> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let total = runs * generations;
        let mut out = vec![];
        for run in 0..runs {
            for g in 0..generations {
                let feasible = (0.34 + 0.15 * g as f64).min(0.95);
                let fall_share = (0.9 - 0.12 * g as f64).max(0.05);
                let sims = (50.0 * feasible * rng.random_range(0.85..1.0)).round() as usize;
                let k = (run * generations + g) as f64 / total as f64;
                let slowness = 1.0 + 0.25 * (std::f64::consts::PI * k).sin();
                let (mut wall, mut simulated) = (0.02, 0.0); // GA work and checkpoint per generation
                for _ in 0..sims {
                    let t = if rng.random_bool(fall_share) {
                        rng.random_range(0.3..6.0)
                    } else {
                        12.0
                    };
                    simulated += t;
                    wall += t / 400.0 * slowness * rng.random_range(0.7..1.3);
                }
                out.push((wall, simulated));
            }
        }
        out
    }

    /// Runs the estimator over a made-up session; returns per generation (estimate, truth) after it.
    fn replay(session: &[Generation], generations: usize) -> Vec<(Eta, f64)> {
        let total: f64 = session.iter().map(|g| g.0).sum();
        let mut eta = EtaEstimator::new(session.len() as u64, generations as u64);
        let mut elapsed = 0.0;
        session
            .iter()
            .map(|&(wall, simulated)| {
                eta.record_generation(wall, simulated);
                elapsed += wall;
                (eta.remaining(), total - elapsed)
            })
            .collect()
    }

    #[test]
    fn after_a_tenth_of_the_run_the_estimate_stays_within_2x_of_the_truth() {
        for (runs, generations, seed) in
            [(1, 50, 1), (1, 50, 2), (2, 50, 3), (3, 20, 4), (1, 100, 5)]
        {
            let session = made_up_session(runs, generations, seed);
            let n = session.len();
            let out = replay(&session, generations);
            // The first generation says nothing: with a quarter of the simulations of later generations
            // it would promise a quarter of the time.
            assert_eq!(out[0].0, Eta::Estimating, "{runs}x{generations}");
            let mut worst: f64 = 1.0;
            for (i, (eta, truth)) in out.iter().enumerate() {
                if (i + 1) * 10 < n {
                    continue; // the first 10 %
                }
                match *eta {
                    Eta::Done => assert_eq!(i, n - 1),
                    Eta::Remaining(left) => {
                        let ratio = left / truth;
                        worst = worst.max(ratio.max(1.0 / ratio));
                        assert!(
                            (0.5..=2.0).contains(&ratio),
                            "{runs}x{generations} seed {seed}: after generation {} of {n} the estimate is {left:.1} s, the truth {truth:.1} s",
                            i + 1
                        );
                    }
                    Eta::Estimating => panic!(
                        "{runs}x{generations}: still estimating after generation {} of {n}",
                        i + 1
                    ),
                }
            }
            assert!(worst < 2.0);
        }
    }

    #[test]
    fn a_naive_per_generation_extrapolation_fails_the_same_session() {
        // The test above is not trivially passed: extrapolating the average wall time per generation so
        // far (what a plain progress bar does) is off by more than 2x after the first tenth of the run,
        // because the early generations simulate few, short-lived gaits.
        let session = made_up_session(1, 50, 1);
        let total: f64 = session.iter().map(|g| g.0).sum();
        let done = 5;
        let elapsed: f64 = session[..done].iter().map(|g| g.0).sum();
        let naive = elapsed / done as f64 * (session.len() - done) as f64;
        let truth = total - elapsed;
        assert!(naive < truth / 2.0, "naive {naive} truth {truth}");
    }

    #[test]
    fn a_resumed_session_continues_the_clock_and_the_estimate() {
        let session = made_up_session(1, 50, 7);
        let mut whole = EtaEstimator::new(50, 50);
        let mut first = EtaEstimator::new(50, 50);
        for (i, &(w, s)) in session.iter().enumerate() {
            whole.record_generation(w, s);
            if i < 20 {
                first.record_generation(w, s);
            }
        }
        // Through the checkpoint (JSON) and on.
        let json = serde_json::to_string(&first).unwrap();
        let mut resumed: EtaEstimator = serde_json::from_str(&json).unwrap();
        assert_eq!(resumed, first);
        let elapsed_20: f64 = session[..20].iter().map(|g| g.0).sum();
        assert!((resumed.elapsed_s - elapsed_20).abs() < 1e-9);
        assert!(matches!(resumed.remaining(), Eta::Remaining(_)));
        for &(w, s) in &session[20..] {
            resumed.record_generation(w, s);
        }
        assert_eq!(resumed.remaining(), Eta::Done);
        assert!((resumed.elapsed_s - whole.elapsed_s).abs() < 1e-9);
        let total: f64 = session.iter().map(|g| g.0).sum();
        assert!((resumed.elapsed_s - total).abs() < 1e-9);
    }

    #[test]
    fn nothing_simulated_is_still_estimating() {
        let mut eta = EtaEstimator::new(10, 10);
        assert_eq!(eta.remaining(), Eta::Estimating);
        eta.record_generation(0.1, 0.0);
        eta.record_generation(0.1, 0.0);
        assert_eq!(eta.remaining(), Eta::Estimating);
        assert_eq!(eta.remaining_text(), "estimating time left");
    }
}
