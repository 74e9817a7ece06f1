//! Metrics as plain numbers, for the back ends whose simulations run in another process (`--isolate`'s
//! child processes, MPI worker ranks): [`to_numbers`] and [`from_numbers`] keep every bit.

use plant::metrics::{Fall, FallReason, GaitMetrics};

/// How many numbers [`to_numbers`] gives.
pub const COUNT: usize = 15;

/// The metrics as [`COUNT`] numbers: duration, velocity, vibration, WSM mean and min, static margin mean
/// and min, the four duty factors, the sample count, then the fall (kind 0 none, 1 trunk too low, 2 roll,
/// 3 pitch; its value; its time).
pub fn to_numbers(m: &GaitMetrics) -> [f64; COUNT] {
    let (kind, value, time) = match m.fall {
        None => (0.0, 0.0, 0.0),
        Some(Fall { reason, time }) => match reason {
            FallReason::TrunkTooLow(v) => (1.0, v, time),
            FallReason::Roll(v) => (2.0, v, time),
            FallReason::Pitch(v) => (3.0, v, time),
        },
    };
    [
        m.duration,
        m.velocity,
        m.vibration,
        m.wsm_mean,
        m.wsm_min,
        m.static_margin_mean,
        m.static_margin_min,
        m.duty_factor[0],
        m.duty_factor[1],
        m.duty_factor[2],
        m.duty_factor[3],
        m.samples as f64,
        kind,
        value,
        time,
    ]
}

/// The metrics of [`to_numbers`]' numbers; `None` if there are not [`COUNT`] of them or the fall kind is
/// not one of 0 to 3.
pub fn from_numbers(nums: &[f64]) -> Option<GaitMetrics> {
    let nums: &[f64; COUNT] = nums.try_into().ok()?;
    let fall = match nums[12] {
        0.0 => None,
        k => Some(Fall {
            reason: match k {
                1.0 => FallReason::TrunkTooLow(nums[13]),
                2.0 => FallReason::Roll(nums[13]),
                3.0 => FallReason::Pitch(nums[13]),
                _ => return None,
            },
            time: nums[14],
        }),
    };
    Some(GaitMetrics {
        duration: nums[0],
        velocity: nums[1],
        vibration: nums[2],
        wsm_mean: nums[3],
        wsm_min: nums[4],
        static_margin_mean: nums[5],
        static_margin_min: nums[6],
        duty_factor: [nums[7], nums[8], nums[9], nums[10]],
        samples: nums[11] as usize,
        fall,
    })
}
