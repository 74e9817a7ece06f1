//! Evaluation on MPI ranks (cargo feature `mpi`; `mpirun -n N optimizer --mpi ...`).
//!
//! Rank 0 runs the session (GA, checkpoints, result files) on an [`MpiEvaluator`]: a [`GaitEvaluator`] like
//! any other, whose batches go into one queue. Rank 0's own worker threads take tasks
//! from that queue directly; every other rank serves ([`Mpi::serve`]) with its own worker threads, each with
//! its own FMU instance and plant, and rank 0's main thread feeds it one task per free thread (pull-based:
//! a rank gets a new chromosome when it returns a result, so fast and slow evaluations balance). A worker
//! rank sends back the metrics, bit for bit; rank 0 scores them like its own. Several runs of a session can
//! fill the queue at once (see [`crate::session`]).
//!
//! Faults: every worker rank says it is alive at least once a second; rank 0 ends the job (MPI_Abort, exit
//! status 3) with a message naming the rank when one is silent for longer than [`FaultLimits::silence`], or
//! holds a task for longer than [`FaultLimits::evaluation`] derived from the longest evaluation measured so
//! far. When the launcher ends the job first (mpirun does as soon as a rank dies), rank 0 names the ranks of
//! its node whose process is gone. The checkpoint is written atomically after every generation, so it stays
//! intact either way.
//!
//! Only rank 0's main thread calls MPI (`MPI_THREAD_FUNNELED`), through the thin layer in `mpi/link.rs`.

mod link;
mod wire;

use std::collections::{HashMap, VecDeque};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use cosim::ParameterSpec;
use evo::EvalError;
use mpi::Threading;
use plant::metrics::GaitMetrics;

use super::pool::{SimulationCounts, simulate_caught};
use super::{EvalSetup, GaitEvaluator, GaitModel, Scene, Tally};
use link::Link;
use wire::Msg;

/// How long rank 0 waits before it declares a worker rank lost.
#[derive(Debug, Clone, Copy)]
pub struct FaultLimits {
    /// Time for every rank to open the FMU and build its plants.
    pub startup: Duration,
    /// Longest silence of a worker rank (it says it is alive every second).
    pub silence: Duration,
    /// Shortest limit for one evaluation; the limit is this or 20 times the longest evaluation measured
    /// so far, whichever is longer.
    pub evaluation: Duration,
}

impl Default for FaultLimits {
    fn default() -> Self {
        FaultLimits {
            startup: Duration::from_secs(120),
            silence: Duration::from_secs(10),
            evaluation: Duration::from_secs(60),
        }
    }
}

/// How often a worker rank says it is alive when it has nothing else to say.
const ALIVE_EVERY: Duration = Duration::from_secs(1);
/// Sleeps of an idle polling loop (rank 0's main thread, a worker's main thread): from the shortest after
/// a message, doubling while nothing happens, up to the longest. Short enough to add well under 1 % to a
/// 30-60 ms evaluation, long enough that idle loops cost about 1 % of a core.
const POLL_MIN: Duration = Duration::from_micros(50);
const POLL_MAX: Duration = Duration::from_millis(1);
/// Rank 0 serves every message of the job: its loop backs off only to this.
const POLL_MAX_ROOT: Duration = Duration::from_micros(200);

/// MPI, initialized for this process (finalized when dropped).
pub struct Mpi {
    link: Link,
    launched: bool,
    // Declared after `link`: MPI_Finalize runs when this is dropped, after the communicator.
    _universe: mpi::environment::Universe,
}

impl Mpi {
    /// Initializes MPI (as a singleton of one rank when not started by a launcher).
    pub fn init() -> Result<Mpi> {
        // Before MPI_Init, which sets some of these variables in a singleton too.
        let launched = [
            "OMPI_COMM_WORLD_SIZE",
            "PMI_SIZE",
            "PMIX_RANK",
            "SLURM_STEP_ID",
        ]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
        let Some((universe, _threading)) = mpi::initialize_with_threading(Threading::Funneled)
        else {
            bail!("MPI was already initialized in this process");
        };
        let world = universe.world();
        Ok(Mpi {
            link: Link::new(world),
            launched,
            _universe: universe,
        })
    }

    /// This process's rank.
    pub fn rank(&self) -> usize {
        self.link.rank()
    }

    /// Number of ranks.
    pub fn size(&self) -> usize {
        self.link.size()
    }

    /// Whether a launcher (mpirun, mpiexec, srun) started this process.
    pub fn launched(&self) -> bool {
        self.launched
    }

    /// Rank 0, when it cannot start a session (bad arguments, say): tells the worker ranks to finish.
    pub fn stop_workers(&self) {
        for r in 1..self.size() {
            self.link.send(r, &Msg::Stop);
        }
    }

    /// A worker rank (not 0): receives the evaluation settings from rank 0, evaluates the chromosomes it
    /// is sent on `threads` threads (0 = one per core) until rank 0 says stop.
    pub fn serve(&self, threads: usize) -> Result<()> {
        let Some(setup) = self.receive_setup()? else {
            return Ok(());
        };
        let ev = serde_json::from_slice::<EvalSetup>(&setup)
            .context("reading rank 0's evaluation setup")
            .and_then(|s| s.build(threads));
        let ev: Arc<dyn GaitEvaluator> = match ev {
            Ok(ev) => Arc::from(ev),
            Err(e) => {
                self.link.send(0, &Msg::Failed(format!("{e:#}")));
                while !matches!(self.link.try_recv(), Some((0, Ok(Msg::Stop)))) {
                    std::thread::sleep(Duration::from_millis(1));
                }
                return Err(e);
            }
        };
        let slots = ev.workers();
        let threads = RankThreads::start(ev, slots);
        self.link.send(
            0,
            &Msg::Ready {
                slots: slots as u32,
                pid: std::process::id(),
                host: host_name(),
            },
        );
        let served = self.serve_tasks(&threads, slots);
        threads.finish();
        served
    }

    /// A worker rank's first message from rank 0: the evaluation setup (JSON), or `None` if rank 0 says stop
    /// first.
    fn receive_setup(&self) -> Result<Option<Vec<u8>>> {
        loop {
            match self.link.try_recv() {
                Some((0, Ok(Msg::Setup(json)))) => return Ok(Some(json)),
                Some((0, Ok(Msg::Stop))) => return Ok(None),
                Some((from, Ok(m))) => bail!("rank {from} sent {m:?} before the setup"),
                Some((_, Err(e))) => return Err(e.into()),
                None => std::thread::sleep(Duration::from_millis(1)),
            }
        }
    }

    /// A worker rank's loop: hands rank 0's tasks to `threads` (with `slots` of them) and sends back their
    /// results, and says it is alive, until rank 0 says stop.
    fn serve_tasks(&self, threads: &RankThreads, slots: usize) -> Result<()> {
        let mut last_sent = Instant::now();
        // Tasks on this rank's threads. Rank 0 sends a task only for a free thread, and stop only when no
        // task is out, so while every thread is busy nothing can arrive: wait for a result then.
        let mut running = 0usize;
        let mut idle = POLL_MIN;
        loop {
            while let Some((from, m)) = self.link.try_recv() {
                match m? {
                    Msg::Task { id, x } if from == 0 => {
                        threads.tasks.send((id, x)).expect("worker threads run");
                        running += 1;
                    }
                    Msg::Stop if from == 0 => return Ok(()),
                    m => bail!("rank {from} sent an unexpected {m:?}"),
                }
            }
            let wait = if running >= slots {
                ALIVE_EVERY.saturating_sub(last_sent.elapsed())
            } else {
                idle
            };
            match threads.done.recv_timeout(wait) {
                Ok(done) => {
                    self.link.send(0, &done);
                    last_sent = Instant::now();
                    running = running.saturating_sub(1);
                    // The next task comes right back.
                    idle = POLL_MIN;
                }
                Err(mpsc::RecvTimeoutError::Timeout) => idle = (idle * 2).min(POLL_MAX),
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    bail!("the evaluation threads of this rank ended")
                }
            }
            if last_sent.elapsed() >= ALIVE_EVERY {
                self.link.send(0, &Msg::Alive);
                last_sent = Instant::now();
            }
        }
    }

    /// Rank 0: sends `setup` to every worker rank, waits until all are ready, then runs `session` (in a
    /// thread of its own) with an [`MpiEvaluator`] over every rank's workers, `root_threads` of them on
    /// rank 0 evaluating with `local` (which also simulates the session's single chromosomes). This thread
    /// feeds the worker ranks until `session` returns, then tells them to stop. On a fault it prints what
    /// happened and `hint` and ends the job.
    pub fn lead<T: Send>(
        &self,
        setup: &EvalSetup,
        local: &dyn GaitEvaluator,
        root_threads: usize,
        limits: FaultLimits,
        hint: &str,
        session: impl FnOnce(&dyn GaitEvaluator) -> T + Send,
    ) -> Result<T> {
        let json = serde_json::to_vec(setup)?;
        for r in 1..self.size() {
            self.link.send(r, &Msg::Setup(json.clone()));
        }
        let mut ranks = self.wait_ready(limits, hint)?;
        let remote_slots: usize = ranks.iter().map(|r| r.slots).sum();
        let hub = Hub::new(local.duration());
        let ev = MpiEvaluator {
            local,
            hub: &hub,
            ranks: self.size(),
            workers: root_threads + remote_slots,
        };
        if ev.workers == 0 {
            self.stop_workers();
            bail!(
                "no evaluation threads: give rank 0 some with --mpi-root-threads, or start more ranks"
            );
        }
        let done = AtomicBool::new(false);
        let stats = std::thread::scope(|scope| {
            for _ in 0..root_threads {
                scope.spawn(|| hub.local_worker(local));
            }
            let (ev, done) = (&ev, &done);
            let out = scope.spawn(move || {
                let out = session(ev);
                done.store(true, Ordering::SeqCst);
                out
            });
            let stats = self.feed(&hub, &mut ranks, done, limits, hint);
            hub.close();
            (out.join(), stats)
        });
        self.stop_workers();
        let (out, stats) = stats;
        let out = out.unwrap_or_else(|p| std::panic::resume_unwind(p));
        if stats.tasks > 0 {
            eprintln!(
                "MPI: {} evaluations on {} worker rank(s): {:.1} ms per evaluation on average, {:.0} us of \
                 messaging and waiting for rank 0 per evaluation",
                stats.tasks,
                ranks.len(),
                1e3 * stats.compute_s / stats.tasks as f64,
                1e6 * (stats.round_trip_s - stats.compute_s).max(0.0) / stats.tasks as f64
            );
        }
        Ok(out)
    }

    /// Waits for every worker rank's `Ready`.
    fn wait_ready(&self, limits: FaultLimits, hint: &str) -> Result<Vec<Rank>> {
        let t0 = Instant::now();
        let mut ranks: Vec<Option<Rank>> = (1..self.size()).map(|_| None).collect();
        while ranks.iter().any(Option::is_none) {
            match self.link.try_recv() {
                Some((from, Ok(Msg::Ready { slots, pid, host }))) if from >= 1 => {
                    ranks[from - 1] = Some(Rank {
                        rank: from,
                        slots: slots as usize,
                        free: slots as usize,
                        pid,
                        host,
                        last_heard: Instant::now(),
                        tasks: HashMap::new(),
                    });
                }
                Some((from, Ok(Msg::Failed(m)))) => {
                    self.stop_workers();
                    bail!("MPI rank {from} could not set up its evaluator: {m}");
                }
                Some((_, Ok(Msg::Alive))) => {}
                Some((from, Ok(m))) => bail!("MPI rank {from} sent an unexpected {m:?}"),
                Some((_, Err(e))) => return Err(e.into()),
                None => std::thread::sleep(Duration::from_millis(1)),
            }
            if t0.elapsed() > limits.startup {
                let missing: Vec<String> = ranks
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| r.is_none())
                    .map(|(i, _)| (i + 1).to_string())
                    .collect();
                self.fault(
                    &format!(
                        "MPI rank(s) {} did not report ready within {:.0} s",
                        missing.join(", "),
                        limits.startup.as_secs_f64()
                    ),
                    hint,
                );
            }
        }
        Ok(ranks.into_iter().map(|r| r.expect("all ready")).collect())
    }

    /// Rank 0's main thread while the session runs: hands queued tasks to worker ranks with free threads,
    /// delivers their results, watches for faults.
    fn feed(
        &self,
        hub: &Hub,
        ranks: &mut [Rank],
        done: &AtomicBool,
        limits: FaultLimits,
        hint: &str,
    ) -> FeedStats {
        let term = Arc::new(AtomicBool::new(false));
        // Without the handler the launcher's SIGTERM ends rank 0 silently; failing to install it only loses
        // the message. (SIGINT stays with the session's Ctrl-C handler.)
        let _ = signal_hook::flag::register(signal_hook::consts::SIGTERM, term.clone());
        let _ = register_death_notice(ranks, hint);
        let mut feed = Feed::default();
        let mut idle = POLL_MIN;
        while !done.load(Ordering::SeqCst) {
            let received = self.deliver_results(hub, ranks, &mut feed, hint);
            let sent = self.hand_out_tasks(hub, ranks, &mut feed);
            self.check_ranks(ranks, &feed, limits, hint);
            if term.load(Ordering::SeqCst) {
                self.ended_from_outside(ranks, hint);
            }
            if received || sent {
                idle = POLL_MIN;
            } else {
                std::thread::sleep(idle);
                idle = (idle * 2).min(POLL_MAX_ROOT);
            }
        }
        feed.stats
    }

    /// Delivers every result that has arrived to its batch (and counts it); returns whether any message
    /// came.
    fn deliver_results(&self, hub: &Hub, ranks: &mut [Rank], feed: &mut Feed, hint: &str) -> bool {
        let mut any = false;
        while let Some((from, m)) = self.link.try_recv() {
            any = true;
            let Some(r) = from.checked_sub(1).and_then(|i| ranks.get_mut(i)) else {
                continue;
            };
            r.last_heard = Instant::now();
            match m {
                Ok(Msg::Done {
                    id,
                    seconds,
                    outcome,
                }) => {
                    let Some((task, sent)) = r.tasks.remove(&id) else {
                        continue;
                    };
                    r.free += 1;
                    feed.stats.tasks += 1;
                    feed.stats.compute_s += seconds;
                    feed.stats.round_trip_s += sent.elapsed().as_secs_f64();
                    feed.longest_eval = feed.longest_eval.max(seconds);
                    hub.remote
                        .ran_elsewhere(outcome.as_ref().ok(), hub.duration);
                    let _ = task
                        .reply
                        .send((task.index, outcome.map_err(EvalError::new)));
                }
                Ok(Msg::Alive) => {}
                Ok(m) => self.fault(&format!("MPI rank {from} sent an unexpected {m:?}"), hint),
                Err(e) => self.fault(&format!("MPI rank {from}: {e}"), hint),
            }
        }
        any
    }

    /// Sends queued tasks to the worker ranks' free threads; returns whether any was sent.
    fn hand_out_tasks(&self, hub: &Hub, ranks: &mut [Rank], feed: &mut Feed) -> bool {
        let mut any = false;
        for r in ranks.iter_mut() {
            while r.free > 0 {
                let Some(task) = hub.take() else { break };
                any = true;
                feed.next_id += 1;
                self.link.send(
                    r.rank,
                    &Msg::Task {
                        id: feed.next_id,
                        x: task.x.clone(),
                    },
                );
                r.free -= 1;
                r.tasks.insert(feed.next_id, (task, Instant::now()));
            }
        }
        any
    }

    /// Ends the job if a worker rank has been silent too long or holds a task too long.
    fn check_ranks(&self, ranks: &[Rank], feed: &Feed, limits: FaultLimits, hint: &str) {
        let longest_eval = feed.longest_eval;
        let eval_limit = limits.evaluation.as_secs_f64().max(20.0 * longest_eval);
        for r in ranks {
            let silent = r.last_heard.elapsed();
            if silent > limits.silence {
                self.fault(
                    &format!(
                        "MPI rank {} ({}) has been silent for {:.1} s (the limit is {:.0} s): it died or hangs",
                        r.rank,
                        r.describe(),
                        silent.as_secs_f64(),
                        limits.silence.as_secs_f64()
                    ),
                    hint,
                );
            }
            if let Some(age) = r.tasks.values().map(|(_, t)| t.elapsed()).max()
                && age.as_secs_f64() > eval_limit
            {
                self.fault(
                    &format!(
                        "MPI rank {} ({}) has not finished an evaluation in {:.0} s (the longest so far took \
                         {longest_eval:.2} s; the limit is {eval_limit:.0} s): it hangs",
                        r.rank,
                        r.describe(),
                        age.as_secs_f64()
                    ),
                    hint,
                );
            }
        }
    }

    /// The launcher's SIGTERM arrived: says so (unless the signal handler has named the dead ranks of this
    /// node) and ends this process.
    fn ended_from_outside(&self, ranks: &[Rank], hint: &str) -> ! {
        let here = host_name();
        let gone = ranks
            .iter()
            .any(|r| r.host == here && !Path::new(&format!("/proc/{}", r.pid)).exists());
        if !gone {
            eprintln!(
                "error: the MPI job was ended from outside (a rank on another node died, or the job was \
                 cancelled; the launcher's message names the rank). {hint}"
            );
        }
        std::process::exit(143);
    }

    /// Prints the fault and `hint`, then ends every rank.
    fn fault(&self, what: &str, hint: &str) -> ! {
        eprintln!("error: {what}. {hint}");
        self.link.abort(3)
    }
}

/// On the launcher's SIGTERM, writes at once (in the signal handler, before the launcher's SIGKILL and
/// before this process's threads get a core on a loaded node) which ranks of this node have no process any
/// more. Only async-signal-safe calls: `access` on `/proc/PID` and `write` of messages prepared here.
fn register_death_notice(ranks: &[Rank], hint: &str) -> std::io::Result<()> {
    let here = host_name();
    let notices: Vec<(std::ffi::CString, Vec<u8>)> = ranks
        .iter()
        .filter(|r| r.host == here)
        .filter_map(|r| {
            let path = std::ffi::CString::new(format!("/proc/{}", r.pid)).ok()?;
            let msg = format!(
                "error: MPI rank {} ({}) has died; the launcher is ending the job. {hint}\n",
                r.rank,
                r.describe()
            );
            Some((path, msg.into_bytes()))
        })
        .collect();
    let written = Arc::new(AtomicBool::new(false));
    let action = move || {
        if written.swap(true, Ordering::SeqCst) {
            return;
        }
        for (path, msg) in &notices {
            // SAFETY: access(2) and write(2) are async-signal-safe; the buffers live as long as the handler.
            unsafe {
                if libc::access(path.as_ptr(), libc::F_OK) != 0 {
                    libc::write(2, msg.as_ptr().cast(), msg.len());
                }
            }
        }
    };
    // SAFETY: the action only makes async-signal-safe calls and touches no lock or allocation.
    unsafe { signal_hook::low_level::register(signal_hook::consts::SIGTERM, action) }.map(|_| ())
}

/// The name of this node.
fn host_name() -> String {
    mpi::environment::processor_name().unwrap_or_else(|_| "?".into())
}

/// Rank 0's view of a worker rank.
struct Rank {
    rank: usize,
    slots: usize,
    free: usize,
    pid: u32,
    host: String,
    last_heard: Instant,
    /// Tasks sent and not answered, by id, with the time they were sent.
    tasks: HashMap<u64, (Task, Instant)>,
}

impl Rank {
    fn describe(&self) -> String {
        format!("pid {} on {}", self.pid, self.host)
    }
}

/// What rank 0's feeding loop keeps between its steps.
#[derive(Default)]
struct Feed {
    stats: FeedStats,
    /// The longest evaluation a worker rank has measured so far (s).
    longest_eval: f64,
    /// The id of the last task sent.
    next_id: u64,
}

/// Timing of the worker ranks' evaluations.
#[derive(Default)]
struct FeedStats {
    tasks: u64,
    /// Sum of the evaluation times the workers measured.
    compute_s: f64,
    /// Sum of the times from sending a task to receiving its result on rank 0.
    round_trip_s: f64,
}

/// What a task's reply carries: its index in the batch and the chromosome's metrics.
type Reply = (usize, Result<GaitMetrics, EvalError>);

/// One chromosome of a batch, and where its result goes.
struct Task {
    index: usize,
    x: Vec<f64>,
    reply: mpsc::Sender<Reply>,
}

/// The queue of rank 0: the GA's batches (from every run in progress) in, tasks out to rank 0's own
/// threads and, through the main thread, to the worker ranks.
struct Hub {
    queue: Mutex<(VecDeque<Task>, bool)>,
    wake: Condvar,
    /// What the worker ranks simulated.
    remote: SimulationCounts,
    /// Simulated seconds per evaluation.
    duration: f64,
}

impl Hub {
    fn new(duration: f64) -> Hub {
        Hub {
            queue: Mutex::new((VecDeque::new(), false)),
            wake: Condvar::new(),
            remote: SimulationCounts::default(),
            duration,
        }
    }

    fn push(&self, tasks: impl IntoIterator<Item = Task>) {
        self.queue.lock().expect("not poisoned").0.extend(tasks);
        self.wake.notify_all();
    }

    /// A task for a worker rank, if one is waiting.
    fn take(&self) -> Option<Task> {
        self.queue.lock().expect("not poisoned").0.pop_front()
    }

    fn close(&self) {
        self.queue.lock().expect("not poisoned").1 = true;
        self.wake.notify_all();
    }

    /// One of rank 0's evaluation threads: takes tasks until the hub closes.
    fn local_worker(&self, ev: &dyn GaitEvaluator) {
        loop {
            let task = {
                let mut q = self.queue.lock().expect("not poisoned");
                loop {
                    if let Some(t) = q.0.pop_front() {
                        break t;
                    }
                    if q.1 {
                        return;
                    }
                    q = self.wake.wait(q).expect("not poisoned");
                }
            };
            let _ = task.reply.send((task.index, simulate_caught(ev, &task.x)));
        }
    }
}

/// The threads of a worker rank, each simulating the tasks it is handed with the rank's back end.
struct RankThreads {
    tasks: mpsc::Sender<(u64, Vec<f64>)>,
    done: mpsc::Receiver<Msg>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl RankThreads {
    /// `slots` threads simulating with `ev`; each answers a task with its [`Msg::Done`].
    fn start(ev: Arc<dyn GaitEvaluator>, slots: usize) -> RankThreads {
        let (tasks, task_rx) = mpsc::channel::<(u64, Vec<f64>)>();
        let task_rx = Arc::new(Mutex::new(task_rx));
        let (done_tx, done) = mpsc::channel::<Msg>();
        let threads = (0..slots)
            .map(|_| {
                let (ev, rx, tx) = (ev.clone(), task_rx.clone(), done_tx.clone());
                std::thread::spawn(move || {
                    loop {
                        let next = rx.lock().expect("not poisoned").recv();
                        let Ok((id, x)) = next else { break };
                        let t0 = Instant::now();
                        let outcome = simulate_caught(ev.as_ref(), &x);
                        let done = Msg::Done {
                            id,
                            seconds: t0.elapsed().as_secs_f64(),
                            outcome: outcome.map_err(|e| e.message),
                        };
                        if tx.send(done).is_err() {
                            break;
                        }
                    }
                })
            })
            .collect();
        RankThreads {
            tasks,
            done,
            threads,
        }
    }

    /// Ends the threads once their tasks are done.
    fn finish(self) {
        drop(self.tasks);
        for t in self.threads {
            let _ = t.join();
        }
    }
}

/// The evaluator of rank 0: every batch is spread over the threads of all ranks; single chromosomes are
/// simulated by rank 0's own back end.
pub struct MpiEvaluator<'a> {
    local: &'a dyn GaitEvaluator,
    hub: &'a Hub,
    ranks: usize,
    workers: usize,
}

impl GaitEvaluator for MpiEvaluator<'_> {
    fn parameter_specs(&self) -> &[ParameterSpec] {
        self.local.parameter_specs()
    }

    fn duration(&self) -> f64 {
        self.local.duration()
    }

    fn simulate(&self, x: &[f64]) -> Result<GaitMetrics> {
        self.local.simulate(x)
    }

    fn simulate_batch(&self, batch: &[Vec<f64>]) -> Vec<Result<GaitMetrics, EvalError>> {
        let (tx, rx) = mpsc::channel();
        self.hub
            .push(batch.iter().enumerate().map(|(index, x)| Task {
                index,
                x: x.clone(),
                reply: tx.clone(),
            }));
        drop(tx);
        let mut out: Vec<Option<Result<GaitMetrics, EvalError>>> =
            batch.iter().map(|_| None).collect();
        for (index, r) in rx.iter() {
            out[index] = Some(r);
        }
        // Every task is answered unless the job ends (then this process ends with it).
        out.into_iter()
            .map(|r| {
                r.unwrap_or_else(|| {
                    Err(EvalError::new(
                        "internal error: an MPI evaluation got no answer; please report this bug",
                    ))
                })
            })
            .collect()
    }

    fn workers(&self) -> usize {
        self.workers.max(1)
    }

    fn tally(&self) -> Tally {
        self.local.tally() + self.hub.remote.tally()
    }

    fn describe(&self) -> String {
        format!(
            "{} MPI rank(s), {} worker thread(s)",
            self.ranks, self.workers
        )
    }

    fn model(&self) -> GaitModel {
        self.local.model()
    }

    fn scene(&self) -> Option<Scene> {
        self.local.scene()
    }

    fn simulate_observed(
        &self,
        x: &[f64],
        observer: &mut dyn FnMut(&cosim::Frame),
    ) -> Result<GaitMetrics> {
        self.local.simulate_observed(x, observer)
    }
}
