//! Commands over time: values for the FMU's inputs during an evaluation (a drive ramp or step, a turn, a gait
//! switch), so one evaluation can cross a gait transition or walk a curve.
//!
//! A [`Profile`] is a list of breakpoints `(t, v)`: linear in between, held before the first and after the
//! last; two breakpoints at the same time make a step (the later value from that time on). An Integer or
//! Enumeration input takes the value of the last breakpoint at or before `t` (no interpolation between
//! integers). The master sets each scheduled input before the step from `t` (and at `t = 0` before
//! `fmi2ExitInitializationMode`, so the FMU starts with it), only when its value changed: no allocation and at
//! most one `fmi2SetReal` / `fmi2SetInteger` per input and step.
//!
//! Text form ([`Profile::from_str`], what the command line takes):
//! - `0.5`: constant;
//! - `0.2:0.8@6`: 0.2, stepping to 0.8 at 6 s;
//! - `0.2:0.8@2-8`: 0.2 until 2 s, a ramp to 0.8 at 8 s, then 0.8;
//! - `0=0.2,6=0.8,8=0.3`: breakpoints `time=value`, linear in between.

use std::str::FromStr;

/// A command's value over time (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Breakpoints, by time (equal times allowed: a step).
    points: Vec<(f64, f64)>,
}

/// A profile that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ProfileError(String);

impl Profile {
    /// The same value at all times.
    pub fn constant(value: f64) -> Result<Profile, ProfileError> {
        Profile::from_points(vec![(0.0, value)])
    }

    /// `from` until `at`, `to` from then on.
    pub fn step(from: f64, to: f64, at: f64) -> Result<Profile, ProfileError> {
        Profile::from_points(vec![(at, from), (at, to)])
    }

    /// `from` until `start`, linear to `to` at `end`, `to` after.
    pub fn ramp(from: f64, to: f64, start: f64, end: f64) -> Result<Profile, ProfileError> {
        if end <= start || end.is_nan() || start.is_nan() {
            return Err(ProfileError(format!(
                "a ramp must end after it starts: {start} s to {end} s"
            )));
        }
        Profile::from_points(vec![(start, from), (end, to)])
    }

    /// Breakpoints `(t, v)`: at least one, finite, times not decreasing and not negative.
    pub fn from_points(points: Vec<(f64, f64)>) -> Result<Profile, ProfileError> {
        if points.is_empty() {
            return Err(ProfileError("a profile needs at least one value".into()));
        }
        for (i, &(t, v)) in points.iter().enumerate() {
            if !(t.is_finite() && v.is_finite()) {
                return Err(ProfileError(format!(
                    "breakpoint {} ({t} s, {v}) is not a pair of finite numbers",
                    i + 1
                )));
            }
            if t < 0.0 {
                return Err(ProfileError(format!(
                    "breakpoint {} is at {t} s: times start at 0",
                    i + 1
                )));
            }
            if i > 0 && t < points[i - 1].0 {
                return Err(ProfileError(format!(
                    "breakpoint {} ({t} s) comes before the one ahead of it ({} s): list them in time order",
                    i + 1,
                    points[i - 1].0
                )));
            }
        }
        Ok(Profile { points })
    }

    /// The breakpoints.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// The value at `t`: linear between breakpoints, held outside, the later value at a step.
    pub fn value_at(&self, t: f64) -> f64 {
        let p = &self.points;
        // The first breakpoint after t.
        let next = p.partition_point(|&(tp, _)| tp <= t);
        match next {
            0 => p[0].1,
            n if n == p.len() => p[n - 1].1,
            n => {
                let (t0, v0) = p[n - 1];
                let (t1, v1) = p[n];
                v0 + (v1 - v0) * (t - t0) / (t1 - t0)
            }
        }
    }

    /// The value at `t` held from breakpoint to breakpoint (for Integer inputs): that of the last breakpoint at
    /// or before `t`, the first before it.
    pub fn held_at(&self, t: f64) -> f64 {
        let p = &self.points;
        let next = p.partition_point(|&(tp, _)| tp <= t);
        p[next.saturating_sub(1)].1
    }

    /// The smallest and largest value the profile takes.
    pub fn range(&self) -> (f64, f64) {
        self.points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, v)| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Whether every value is a whole number (what an Integer input can take).
    pub fn is_integral(&self) -> bool {
        self.points.iter().all(|&(_, v)| v.fract() == 0.0)
    }
}

fn number(s: &str, what: &str, whole: &str) -> Result<f64, ProfileError> {
    s.trim().parse::<f64>().map_err(|_| {
        ProfileError(format!(
            "`{s}` in `{whole}` is not a number ({what}); profiles read `0.5`, `0.2:0.8@6` (a step at 6 s), \
             `0.2:0.8@2-8` (a ramp from 2 s to 8 s) or `0=0.2,6=0.8` (breakpoints time=value)"
        ))
    })
}

impl FromStr for Profile {
    type Err = ProfileError;

    fn from_str(s: &str) -> Result<Profile, ProfileError> {
        let s = s.trim();
        if s.contains('=') {
            let points = s
                .split(',')
                .map(|pair| {
                    let (t, v) = pair.split_once('=').ok_or_else(|| {
                        ProfileError(format!(
                            "`{pair}` in `{s}` is not a breakpoint `time=value`"
                        ))
                    })?;
                    Ok((number(t, "a time", s)?, number(v, "a value", s)?))
                })
                .collect::<Result<Vec<_>, ProfileError>>()?;
            return Profile::from_points(points);
        }
        let Some((values, when)) = s.split_once('@') else {
            return Profile::constant(number(s, "a value", s)?);
        };
        let (from, to) = values.split_once(':').ok_or_else(|| {
            ProfileError(format!(
                "`{s}`: a step or a ramp reads `FROM:TO@TIME` or `FROM:TO@START-END`"
            ))
        })?;
        let (from, to) = (number(from, "a value", s)?, number(to, "a value", s)?);
        match when.split_once('-') {
            Some((a, b)) => {
                Profile::ramp(from, to, number(a, "a time", s)?, number(b, "a time", s)?)
            }
            None => Profile::step(from, to, number(when, "a time", s)?),
        }
    }
}

/// Which inputs an evaluation drives, and how: `(input name, profile)` pairs, resolved against the FMU when
/// the master takes them ([`crate::CoSimulation::set_schedule`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct InputSchedule {
    entries: Vec<(String, Profile)>,
}

impl InputSchedule {
    /// No inputs driven: the FMU's start values hold.
    pub fn new() -> InputSchedule {
        InputSchedule::default()
    }

    /// Drives input `name` by `profile` (replacing an earlier profile for it).
    pub fn with(mut self, name: &str, profile: Profile) -> InputSchedule {
        self.entries.retain(|(n, _)| n != name);
        self.entries.push((name.to_string(), profile));
        self
    }

    /// Whether no input is driven.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The `(input name, profile)` pairs.
    pub fn entries(&self) -> &[(String, Profile)] {
        &self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_ramps_and_breakpoints() {
        let step: Profile = "0.2:0.8@6".parse().unwrap();
        assert_eq!(
            [5.999, 6.0, 100.0].map(|t| step.value_at(t)),
            [0.2, 0.8, 0.8]
        );
        let ramp: Profile = "0.2:0.8@2-8".parse().unwrap();
        assert_eq!(ramp.value_at(0.0), 0.2);
        assert!((ramp.value_at(5.0) - 0.5).abs() < 1e-12);
        assert_eq!(ramp.value_at(9.0), 0.8);
        let pts: Profile = "0=0.2, 6=0.8, 8=0.3".parse().unwrap();
        assert!((pts.value_at(3.0) - 0.5).abs() < 1e-12);
        assert!((pts.value_at(7.0) - 0.55).abs() < 1e-12);
        assert_eq!(pts.range(), (0.2, 0.8));
        assert_eq!("0.5".parse::<Profile>().unwrap().value_at(3.0), 0.5);
    }

    #[test]
    fn integer_inputs_hold_from_breakpoint_to_breakpoint() {
        let p: Profile = "0=1,4=2,8=4".parse().unwrap();
        assert_eq!(
            [0.0, 3.9, 4.0, 7.99, 8.0, 20.0].map(|t| p.held_at(t)),
            [1.0, 1.0, 2.0, 2.0, 4.0, 4.0]
        );
        assert!(p.is_integral());
        assert!(!"0=1,4=2.5".parse::<Profile>().unwrap().is_integral());
        let before: Profile = "3=2".parse().unwrap();
        assert_eq!(before.held_at(0.0), 2.0);
    }

    #[test]
    fn bad_profiles_are_refused_with_what_to_write() {
        for (bad, words) in [
            ("fast", "not a number"),
            ("0.2:0.8@x", "not a number"),
            ("0.2@6", "FROM:TO@TIME"),
            ("0.2:0.8@8-2", "must end after"),
            ("0=0.2,6", "time=value"),
            ("6=0.2,1=0.5", "time order"),
            ("-1=0.5", "start at 0"),
            ("nan", "finite"),
        ] {
            let e = bad.parse::<Profile>().unwrap_err().to_string();
            assert!(e.contains(words), "{bad}: {e}");
        }
    }

    #[test]
    fn a_schedule_drives_each_input_once() {
        let s = InputSchedule::new()
            .with("drive", Profile::constant(0.3).unwrap())
            .with("turn", Profile::constant(0.1).unwrap())
            .with("drive", Profile::constant(0.6).unwrap());
        assert_eq!(s.entries().len(), 2);
        assert_eq!(s.entries()[1].1.value_at(0.0), 0.6);
    }
}
