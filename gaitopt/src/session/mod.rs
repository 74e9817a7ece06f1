//! An optimization session: methods x runs (the GA's or CMA-ES's) on the gait problem, with a checkpoint after every
//! generation, a progress line, and the result files of [`crate::report`].
//!
//! The rooms:
//! - [`settings`]: what defines the experiment ([`Settings`], kept in the checkpoint; an option that must
//!   survive `--resume` goes here);
//! - [`checkpoint`]: the checkpoint ([`Checkpoint`]: `checkpoint.json` and `runs/METHOD-RUN.json`);
//! - [`best`]: `best.json`'s schema ([`BestGait`]);
//! - `stepper`: a run's optimizer, whichever the method (started new or from its [`RunState`], stepped a
//!   generation at a time);
//! - [`runner`]: the run loop ([`run`]: each generation stepped, recorded, saved; each run finished);
//! - [`progress`]: the progress line and the ETA estimator;
//! - [`results`]: the result files of a session folder.
//!
//! The runs of a session are independent: several can be in progress at once (each in its own thread, all
//! evaluating through one [`crate::evaluate::GaitEvaluator`]), and every result file lists them in the
//! session's order.
//!
//! Files in the output folder:
//! - `checkpoint.json` and `runs/METHOD-RUN.json`: everything needed to continue (`--resume DIR`), written
//!   atomically after every generation, so a Ctrl-C or a kill loses at most the generations in progress
//!   (see [`Checkpoint`]);
//! - `generations.csv`, `summary.md`, `fitness.svg`, `best.json`, `best.fmu` (and with `--ssp` `best.ssp`),
//!   `best.html` (the replay page of the best gait; with both methods also `best-tournament.html` and
//!   `best-repair.html`; not with `--ssp`, whose plant is an FMU without link poses) and `index.html` (the
//!   results page), rewritten as runs finish.

pub mod best;
pub mod checkpoint;
pub mod progress;
pub mod results;
pub mod runner;
pub mod settings;
mod stepper;

pub use best::{BestGait, EngineMetrics};
pub use checkpoint::{CHECKPOINT, Checkpoint, CurrentRun, RunState};
pub use results::{Check, write_pages, write_results};
pub use runner::{RunControl, parallel_runs, run};
pub use settings::Settings;
