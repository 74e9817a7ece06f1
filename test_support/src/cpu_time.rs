//! The processor time of the calling thread, for tests that compare the cost of two inputs as a ratio
//! (never a timed assertion on one size). On a machine shared with other work, wall time counts the time
//! other processes ran: a task shorter than a scheduler time slice often runs undisturbed and a longer one
//! never does, so wall-time ratios of a short and a long task came out 3 to 10 times too large.

use std::time::Duration;

/// Processor time the calling thread has used so far (`CLOCK_THREAD_CPUTIME_ID`).
pub fn thread_cpu_time() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant Linux defines.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
}

/// The least processor time of `runs` calls of `f` (the least disturbed by caches shared with other work).
pub fn fastest(runs: usize, mut f: impl FnMut()) -> Duration {
    (0..runs.max(1))
        .map(|_| {
            let t = thread_cpu_time();
            f();
            thread_cpu_time() - t
        })
        .min()
        .expect("at least one run")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_work_and_not_sleep() {
        let slept = fastest(1, || std::thread::sleep(Duration::from_millis(50)));
        assert!(slept < Duration::from_millis(25), "{slept:?}");
        let mut x = 0u64;
        let busy = fastest(1, || {
            let t = std::time::Instant::now();
            while t.elapsed() < Duration::from_millis(50) {
                x = x.wrapping_add(1);
            }
        });
        assert!(busy > Duration::ZERO && x > 0, "{busy:?}");
    }
}
