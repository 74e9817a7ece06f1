//! `--isolate`: every evaluation worker's FMU instance lives in a child process, so a third-party FMU that
//! crashes or hangs fails one chromosome instead of the whole optimizer.
//!
//! The parent ([`IsolatedPool`]) keeps one child per evaluation thread. A child is this program re-executed
//! with a hidden subcommand ([`WorkerCommand`]) that builds the same evaluator in-process and runs [`serve`]:
//! it reads one chromosome per line on stdin and answers one line on stdout, plain numbers as the hex of their
//! IEEE bits (so results are bit for bit those of an in-process run). The GA never learns of it:
//! [`IsolatedEvaluator`] is a [`GaitEvaluator`] like the in-process one, on the same thread pool.
//!
//! Failures, each reported as a failed chromosome whose message names the FMU call (the importer marks the
//! call in progress, [`fmi_import::current_call`]):
//! - a crash (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT): the child's signal handler writes the call to stderr
//!   and dies of the signal; the parent sees the pipe close and the signal;
//! - a hang: a watchdog thread in the child ends it when one FMU call runs longer than the limit sent with
//!   the request, naming the call (or when no FMU call starts for that long during an evaluation: the
//!   co-simulation calls the FMU every step, so the plant is stuck); the parent kills a child that does not
//!   answer at all within [`BACKSTOP_FACTOR`] limits plus [`CALIBRATION_LIMIT`] (a wedged process);
//!
//! and the worker is restarted for the next chromosome. The limit is derived from measured evaluation
//! times: [`LIMIT_FACTOR`] times the longest successful evaluation so far (the first is a calibration run of
//! the FMU's start values when the pool starts), at least [`MIN_LIMIT`].

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use cosim::{MasterConfig, ParameterSpec};
use evo::EvalError;
use fmi_import::Fmu;
use plant::metrics::GaitMetrics;

use super::local::open_cpg_fmu;
use super::metrics_codec;
use super::pool::WorkerPool;
use super::{GaitEvaluator, GaitModel, Tally};

/// A single FMU call may take this many times the longest evaluation measured so far...
pub const LIMIT_FACTOR: f64 = 10.0;
/// ... but is allowed at least this long (s).
pub const MIN_LIMIT: f64 = 2.0;
/// The calibration run (the FMU's start values, when the pool starts) may take this long (s).
pub const CALIBRATION_LIMIT: f64 = 600.0;
/// The parent kills a worker that has not answered within this many limits plus [`CALIBRATION_LIMIT`]
/// (a last resort: the worker's own watchdog ends a stalled evaluation after one limit).
pub const BACKSTOP_FACTOR: f64 = 100.0;

/// The back end of `--isolate`: the co-simulation of [`super::CoSimEvaluator`], each evaluation in a child
/// process of [`IsolatedPool`], on this process's evaluation threads.
pub struct IsolatedEvaluator {
    fmu: Arc<Fmu>,
    specs: Vec<ParameterSpec>,
    duration: f64,
    pool: WorkerPool,
    isolated: IsolatedPool,
}

impl IsolatedEvaluator {
    /// Every evaluation of the CPG FMU `fmu_path` runs in a child process started by `worker` (which must
    /// build the same co-simulation there, with `master`'s duration, and call [`serve`]): an FMU that crashes
    /// or hangs fails its chromosome, not the run. This process opens the FMU (reads its model description,
    /// loads the library) but never instantiates it. Starts with one calibration evaluation of the FMU's
    /// start values, which sets the time limit on FMU calls. `threads = 0` uses every core.
    pub fn new(
        fmu_path: &Path,
        master: MasterConfig,
        threads: usize,
        worker: WorkerCommand,
    ) -> Result<IsolatedEvaluator> {
        let (fmu, specs) = open_cpg_fmu(fmu_path)?;
        let pool = WorkerPool::new(threads)?;
        let start: Vec<f64> = specs.iter().map(ParameterSpec::start_or_middle).collect();
        Ok(IsolatedEvaluator {
            fmu,
            specs,
            duration: master.duration,
            pool,
            isolated: IsolatedPool::new(worker, &start)?,
        })
    }

    /// The FMU, as this process opened it.
    pub fn fmu(&self) -> &Arc<Fmu> {
        &self.fmu
    }

    /// The child processes.
    pub fn isolated(&self) -> &IsolatedPool {
        &self.isolated
    }
}

impl GaitEvaluator for IsolatedEvaluator {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        &self.specs
    }

    fn duration(&self) -> f64 {
        self.duration
    }

    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        Ok(self
            .pool
            .counted(true, self.duration, || self.isolated.simulate(x))?)
    }

    fn simulate_batch(&self, batch: &[Vec<f64>]) -> Vec<Result<GaitMetrics, EvalError>> {
        self.pool.simulate_batch(self, batch)
    }

    fn workers(&self) -> usize {
        self.pool.threads()
    }

    fn tally(&self) -> Tally {
        self.pool.counts().tally()
    }

    fn model(&self) -> GaitModel {
        GaitModel::Fmu(self.fmu.archive_path().to_path_buf())
    }
}

/// How to start a worker: this program and the arguments of its hidden worker subcommand.
#[derive(Debug, Clone)]
pub struct WorkerCommand {
    /// The executable (normally `std::env::current_exe()`).
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
    /// Temporary files the arguments name, deleted when the last copy of the command is dropped.
    pub keep: Vec<std::sync::Arc<tempfile::TempPath>>,
}

/// Why an isolated evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IsolatedError {
    /// The simulation itself failed (the FMU returned an error, ...): the worker is fine.
    #[error("{0}")]
    Simulation(String),
    /// The worker process died.
    #[error(
        "the FMU crashed its isolated worker process ({signal}) {call}; the worker was restarted{detail}"
    )]
    Crashed {
        /// The signal or exit status.
        signal: String,
        /// "in fmi2DoStep", or where it was.
        call: String,
        /// The worker's last words.
        detail: String,
    },
    /// An FMU call did not return in time.
    #[error(
        "the FMU call {call} did not return within {limit:.1} s ({factor} x the longest evaluation, \
         {longest:.2} s, at least {MIN_LIMIT} s): the worker was stopped and restarted",
        factor = LIMIT_FACTOR
    )]
    Hung {
        /// The call, e.g. fmi2DoStep.
        call: String,
        /// The limit (s).
        limit: f64,
        /// The longest evaluation measured so far (s).
        longest: f64,
    },
    /// The worker could not be started or spoke nonsense.
    #[error("isolated worker: {0}")]
    Worker(String),
}

struct Worker {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
    stderr: Arc<Mutex<Vec<String>>>,
}

impl Worker {
    fn spawn(cmd: &WorkerCommand, ready_within: f64) -> Result<Worker> {
        let mut child = Command::new(&cmd.program)
            .args(&cmd.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("starting the isolated worker {}", cmd.program.display()))?;
        let stdin = child.stdin.take().context("worker stdin")?;
        let stdout = child.stdout.take().context("worker stdout")?;
        let err = child.stderr.take().context("worker stderr")?;
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(vec![]));
        let sink = stderr.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines() {
                let Ok(line) = line else { break };
                let mut v = sink.lock().unwrap_or_else(|p| p.into_inner());
                v.push(line);
                if v.len() > 50 {
                    v.remove(0);
                }
            }
        });
        let mut w = Worker {
            child,
            stdin,
            lines,
            stderr,
        };
        match w.lines.recv_timeout(Duration::from_secs_f64(ready_within)) {
            Ok(l) if l == "ready" => Ok(w),
            Ok(l) => bail!("the isolated worker said '{l}' instead of 'ready'"),
            Err(_) => {
                let _ = w.child.kill();
                let _ = w.child.wait();
                std::thread::sleep(Duration::from_millis(50));
                bail!(
                    "the isolated worker did not start: {}",
                    w.last_words().trim_start_matches("; ")
                )
            }
        }
    }

    fn last_words(&self) -> String {
        let v = self.stderr.lock().unwrap_or_else(|p| p.into_inner());
        if v.is_empty() {
            String::new()
        } else {
            format!("; it said: {}", v.join(" | "))
        }
    }

    fn report(&self, prefix: &str) -> Option<String> {
        let v = self.stderr.lock().unwrap_or_else(|p| p.into_inner());
        v.iter()
            .rev()
            .find_map(|l| l.strip_prefix(prefix).map(|s| s.trim().to_string()))
    }

    fn kill(mut self) -> String {
        let _ = self.child.kill();
        match self.child.wait() {
            Ok(s) => describe_exit(s),
            Err(e) => format!("unknown status: {e}"),
        }
    }
}

fn describe_exit(s: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match s.signal() {
        Some(sig) => {
            let name = match sig {
                libc::SIGSEGV => "SIGSEGV",
                libc::SIGBUS => "SIGBUS",
                libc::SIGFPE => "SIGFPE",
                libc::SIGILL => "SIGILL",
                libc::SIGABRT => "SIGABRT",
                libc::SIGKILL => "SIGKILL",
                _ => "",
            };
            format!("signal {sig} {name}").trim_end().to_string()
        }
        None => format!("exit status {}", s.code().unwrap_or(-1)),
    }
}

/// The parent side: one child per evaluation thread, restarted after a failure.
pub struct IsolatedPool {
    cmd: WorkerCommand,
    idle: Mutex<Vec<Worker>>,
    /// Bits of the longest successful evaluation (s).
    longest: AtomicU64,
    restarts: AtomicU64,
}

impl IsolatedPool {
    /// Starts one worker and calibrates the limit with one evaluation of `calibration` (the FMU's start
    /// values); an error names what failed.
    pub fn new(cmd: WorkerCommand, calibration: &[f64]) -> Result<IsolatedPool> {
        let first = Worker::spawn(&cmd, CALIBRATION_LIMIT)?;
        let pool = IsolatedPool {
            cmd,
            idle: Mutex::new(vec![first]),
            longest: AtomicU64::new(0f64.to_bits()),
            restarts: AtomicU64::new(0),
        };
        pool.run(calibration, CALIBRATION_LIMIT).with_context(|| {
            format!(
                "--isolate: the calibration run with the FMU's start values {calibration:?} failed, so no \
                 time limit can be derived from it"
            )
        })?;
        Ok(pool)
    }

    /// The longest successful evaluation so far (s).
    pub fn longest_evaluation(&self) -> f64 {
        f64::from_bits(self.longest.load(Ordering::Relaxed))
    }

    /// The current limit on one FMU call (s).
    pub fn limit(&self) -> f64 {
        (LIMIT_FACTOR * self.longest_evaluation()).max(MIN_LIMIT)
    }

    /// Workers restarted after a crash or a hang.
    pub fn restarts(&self) -> u64 {
        self.restarts.load(Ordering::Relaxed)
    }

    /// Simulates chromosome `x` in a worker.
    pub fn simulate(&self, x: &[f64]) -> Result<GaitMetrics, IsolatedError> {
        self.run(x, self.limit())
    }

    /// Evaluates `x` in an idle worker (or a new one) under the per-call `limit`.
    fn run(&self, x: &[f64], limit: f64) -> Result<GaitMetrics, IsolatedError> {
        let taken = self.idle.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let mut w = match taken {
            Some(w) => w,
            None => Worker::spawn(&self.cmd, CALIBRATION_LIMIT.max(BACKSTOP_FACTOR * limit))
                .map_err(|e| IsolatedError::Worker(format!("{e:#}")))?,
        };
        let mut line = format!("eval {:016x}", limit.to_bits());
        for v in x {
            line.push_str(&format!(" {:016x}", v.to_bits()));
        }
        line.push('\n');
        let t0 = Instant::now();
        if let Err(e) = w
            .stdin
            .write_all(line.as_bytes())
            .and_then(|()| w.stdin.flush())
        {
            return Err(self.failed(w, format!("writing to the worker: {e}")));
        }
        // The worker's watchdog ends a stalled evaluation itself; this is the last resort if the worker is
        // wedged as a whole (stopped, say).
        let patience = Duration::from_secs_f64(BACKSTOP_FACTOR * limit + CALIBRATION_LIMIT);
        match w.lines.recv_timeout(patience) {
            Ok(reply) => self.answered(w, &reply, t0.elapsed().as_secs_f64()),
            Err(RecvTimeoutError::Disconnected) => Err(self.died(w, limit)),
            Err(RecvTimeoutError::Timeout) => {
                let status = w.kill();
                self.restarts.fetch_add(1, Ordering::Relaxed);
                Err(IsolatedError::Worker(format!(
                    "the worker did not answer within {:.1} s (its watchdog did not fire either); killed \
                     ({status}) and restarted",
                    patience.as_secs_f64()
                )))
            }
        }
    }

    /// The worker answered `reply` after `wall` seconds: a result (it goes back to the idle ones and the
    /// longest evaluation is updated), a failed simulation (it goes back too), or nonsense (it is killed).
    fn answered(&self, w: Worker, reply: &str, wall: f64) -> Result<GaitMetrics, IsolatedError> {
        let result = parse_reply(reply);
        match &result {
            Ok(_) => {
                let _ = self
                    .longest
                    .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |b| {
                        (wall > f64::from_bits(b)).then_some(wall.to_bits())
                    });
                self.idle.lock().unwrap_or_else(|p| p.into_inner()).push(w);
            }
            Err(IsolatedError::Simulation(_)) => {
                self.idle.lock().unwrap_or_else(|p| p.into_inner()).push(w);
            }
            Err(_) => {
                let _ = w.kill();
                self.restarts.fetch_add(1, Ordering::Relaxed);
            }
        }
        result
    }

    /// The worker died during an evaluation under `limit`: why, from its signal handler's or watchdog's last
    /// words on stderr.
    fn died(&self, mut w: Worker, limit: f64) -> IsolatedError {
        let status = w.child.wait().map(describe_exit).unwrap_or_default();
        std::thread::sleep(Duration::from_millis(20));
        self.restarts.fetch_add(1, Ordering::Relaxed);
        if let Some(hang) = w.report("gaitfmu-isolate: hang in ") {
            let call = hang.split_whitespace().next().unwrap_or("?").to_string();
            return IsolatedError::Hung {
                call,
                limit,
                longest: self.longest_evaluation(),
            };
        }
        if let Some(stall) = w.report("gaitfmu-isolate: stall: ") {
            return IsolatedError::Worker(format!(
                "the evaluation stalled outside the FMU ({stall}): the worker was stopped and \
                 restarted"
            ));
        }
        let call = w
            .report("gaitfmu-isolate: crashed ")
            .unwrap_or_else(|| "(no report from the worker)".into());
        let detail = w.last_words();
        IsolatedError::Crashed {
            signal: status,
            call,
            detail,
        }
    }

    fn failed(&self, w: Worker, what: String) -> IsolatedError {
        let status = w.kill();
        self.restarts.fetch_add(1, Ordering::Relaxed);
        IsolatedError::Worker(format!("{what} ({status}); restarted"))
    }
}

impl Drop for IsolatedPool {
    fn drop(&mut self) {
        for w in self
            .idle
            .get_mut()
            .unwrap_or_else(|p| p.into_inner())
            .drain(..)
        {
            // Closing stdin ends the worker's loop; kill in case it is stuck.
            drop(w.stdin);
            let mut child = w.child;
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

fn hex(v: f64) -> String {
    format!("{:016x}", v.to_bits())
}

fn unhex(s: &str) -> Option<f64> {
    u64::from_str_radix(s, 16).ok().map(f64::from_bits)
}

/// The metrics as one line of numbers (see [`parse_reply`]).
fn encode(m: &GaitMetrics) -> String {
    let mut s = "ok".to_string();
    for v in metrics_codec::to_numbers(m) {
        s.push(' ');
        s.push_str(&hex(v));
    }
    s
}

fn parse_reply(line: &str) -> Result<GaitMetrics, IsolatedError> {
    if let Some(msg) = line.strip_prefix("err ") {
        return Err(IsolatedError::Simulation(msg.replace(" \\n ", "\n")));
    }
    let bad = || IsolatedError::Worker(format!("unreadable reply '{line}'"));
    let nums: Vec<f64> = line
        .strip_prefix("ok ")
        .ok_or_else(bad)?
        .split(' ')
        .map(|w| unhex(w).ok_or_else(bad))
        .collect::<Result<_, _>>()?;
    metrics_codec::from_numbers(&nums).ok_or_else(bad)
}

// ---------------------------------------------------------------------------------------------------------
// The child side.

/// Bits of the current per-call limit (s), read by the watchdog.
static LIMIT_BITS: AtomicU64 = AtomicU64::new(0);
/// Whether an evaluation is in progress (the watchdog also catches a stall outside FMU calls then).
static EVALUATING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_fatal_signal(sig: libc::c_int) {
    let (seq, name) = fmi_import::current_call::current();
    let (a, b): (&[u8], &[u8]) = if seq % 2 == 1 {
        (b"gaitfmu-isolate: crashed in ", name.as_bytes())
    } else {
        (
            b"gaitfmu-isolate: crashed outside any FMU call (after ",
            name.as_bytes(),
        )
    };
    // SAFETY: write(2), signal(2) and raise(3) are async-signal-safe; the buffers are static or 'static.
    unsafe {
        libc::write(2, a.as_ptr() as *const libc::c_void, a.len());
        libc::write(2, b.as_ptr() as *const libc::c_void, b.len());
        if seq % 2 == 0 {
            libc::write(2, b")".as_ptr() as *const libc::c_void, 1);
        }
        libc::write(2, b"\n".as_ptr() as *const libc::c_void, 1);
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
    }
}

fn install_crash_reporter() {
    for sig in [
        libc::SIGSEGV,
        libc::SIGBUS,
        libc::SIGFPE,
        libc::SIGILL,
        libc::SIGABRT,
    ] {
        // SAFETY: installs a handler that only does async-signal-safe work.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_fatal_signal as *const () as usize;
            sa.sa_flags = libc::SA_ONSTACK;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

fn start_watchdog() {
    std::thread::spawn(|| {
        let mut seen = (u64::MAX, Instant::now());
        loop {
            std::thread::sleep(Duration::from_millis(20));
            let (seq, name) = fmi_import::current_call::current();
            let evaluating = EVALUATING.load(Ordering::Relaxed);
            if seq != seen.0 || (seq % 2 == 0 && !evaluating) {
                seen = (seq, Instant::now());
                continue;
            }
            let limit = f64::from_bits(LIMIT_BITS.load(Ordering::Relaxed));
            let ran = seen.1.elapsed().as_secs_f64();
            if limit > 0.0 && ran > limit {
                if seq % 2 == 1 {
                    eprintln!(
                        "gaitfmu-isolate: hang in {name} for {ran:.1} s (limit {limit:.1} s)"
                    );
                } else {
                    // The co-simulation calls the FMU every step: no call for this long is a stall
                    // elsewhere (the plant).
                    eprintln!(
                        "gaitfmu-isolate: stall: no FMU call for {ran:.1} s (limit {limit:.1} s) \
                         after {name} returned"
                    );
                }
                // SAFETY: ends the process at once; the FMU is stuck in a call and cannot be unwound.
                unsafe { libc::_exit(70) };
            }
        }
    });
}

/// The worker's loop: `simulate` evaluates one chromosome in this process. Reads requests from stdin until
/// it closes; see the module docs for the protocol.
pub fn serve(simulate: impl Fn(&[f64]) -> Result<GaitMetrics>) -> Result<()> {
    install_crash_reporter();
    start_watchdog();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    writeln!(out, "ready")?;
    out.flush()?;
    for line in std::io::stdin().lock().lines() {
        let line = line.context("reading a request")?;
        let mut words = line.split(' ');
        if words.next() != Some("eval") {
            bail!("unknown request '{line}'");
        }
        let nums: Vec<f64> = words
            .map(|w| unhex(w).with_context(|| format!("'{w}' in '{line}' is not a hex f64")))
            .collect::<Result<_>>()?;
        let Some((limit, x)) = nums.split_first() else {
            bail!("empty request");
        };
        LIMIT_BITS.store(limit.to_bits(), Ordering::Relaxed);
        EVALUATING.store(true, Ordering::Relaxed);
        let result = simulate(x);
        EVALUATING.store(false, Ordering::Relaxed);
        let reply = match result {
            Ok(m) => encode(&m),
            Err(e) => format!("err {}", format!("{e:#}").replace('\n', " \\n ")),
        };
        writeln!(out, "{reply}")?;
        out.flush()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::metrics::{Fall, FallReason};

    #[test]
    fn metrics_cross_the_pipe_bit_for_bit() {
        let m = GaitMetrics {
            duration: 11.97,
            velocity: 0.1 + 0.2,
            vibration: f64::MIN_POSITIVE,
            wsm_mean: -3.5,
            wsm_min: f64::NAN,
            static_margin_mean: f64::INFINITY,
            static_margin_min: -0.0,
            duty_factor: [0.1, 0.2, 0.3, 0.75],
            samples: 400,
            fall: Some(Fall {
                reason: FallReason::Pitch(0.7),
                time: 3.25,
            }),
        };
        let back = parse_reply(&encode(&m)).unwrap();
        assert_eq!(format!("{back:?}"), format!("{m:?}"));
        assert_eq!(back.velocity.to_bits(), m.velocity.to_bits());
        assert!(back.wsm_min.is_nan());
        let e = parse_reply("err the FMU said no \\n twice").unwrap_err();
        assert_eq!(
            e,
            IsolatedError::Simulation("the FMU said no\ntwice".into())
        );
        assert!(matches!(
            parse_reply("ok 12"),
            Err(IsolatedError::Worker(_))
        ));
    }
}
