//! The run directory: one format, written by `vts` and read by the research tooling.
//!
//! A run is one directory:
//!
//! | file | written by | holds |
//! |---|---|---|
//! | `config.toml` | `vts train` | the resolved configuration, every key |
//! | `metrics.csv` | `vts train`, one [`MetricsRow`] per evaluation | the training curves |
//! | `eval.csv` | `vts eval`, one [`EvalRow`] per task | the final evaluation |
//! | `eval_step<N>.csv` | `vts eval` beside a running `vts train` | the evaluation of the checkpoint of step N |
//! | `policy.safetensors` | `vts export` | the deterministic policy, for `vts-policy` |
//! | `status` | `vts train` ([`Status`]) | running, finished, stopped or failed, and why |
//! | `checkpoint.ckpt`, `checkpoint.prev.ckpt` | `vts train` | the newest checkpoint and the one before |
//! | `lock` | `vts train` | the advisory lock of the process writing the run (readers take none) |
//! | `stdout.log` | `cargo xtask experiments` | the `vts` processes' output |
//! | `train.log` | `vts train` | the log |
//! | `events.out.tfevents.vts` | `vts train` | the same curves and more, for TensorBoard |
//!
//! A matrix of runs is a folder holding `runs/<algo>__seed<k>/` ([`run_name`]); a sweep's holds
//! one such folder per point, `sweep/<key>=<value>__.../` ([`sweep::point_dir`]).
//!
//! This crate owns all of it: the file names ([`files`]), the columns of the two CSV files as
//! serde structs written and read with `csv` (so a column list exists once), the words of the
//! status file, and the names of the algorithms ([`Algo`]) and presets ([`Preset`]). It has no libtorch: `vts` writes runs
//! through it and `cargo xtask report` reads them through it.
//!
//! ```
//! use vts_run::{MetricsRow, MetricsWriter, read_metrics};
//! let dir = std::env::temp_dir().join(format!("vts-run-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join(vts_run::files::METRICS);
//! let row = MetricsRow { step: 5000, success_rate: 0.8, alpha_m: Some(1.01), ..MetricsRow::default() };
//! MetricsWriter::create(&path).unwrap().write(&row).unwrap();
//! assert_eq!(read_metrics(&path).unwrap(), vec![row]);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod algo;
pub mod output;
mod preset;
mod rows;
mod status;
pub mod sweep;

pub use algo::Algo;
pub use preset::Preset;
pub use rows::{
    EVAL_COLUMNS, EvalAverages, EvalRow, METRICS_COLUMNS, MetricsRow, MetricsWriter,
    last_metrics_step, read_eval, read_metrics, truncate_metrics, write_eval,
};
pub use status::Status;

use std::path::{Path, PathBuf};

/// The evaluation protocol every algorithm is evaluated under: the paper's 300 tasks, drawn from
/// one seed so that every algorithm gets the same tasks.
pub mod protocol {
    /// The number of evaluation tasks (the paper's 300).
    pub const EVAL_TASKS: u32 = 300;
    /// The seed of the evaluation tasks.
    pub const EVAL_SEED: u64 = 2024;
    /// The most tasks one evaluation may have (`vts eval --tasks`, `train.eval_episodes`):
    /// a thousand times the paper's 300, checked before any task is drawn, so that a typo
    /// cannot ask for terabytes. Each task and its result row take well under a kilobyte.
    pub const MAX_EVAL_TASKS: u32 = 100_000;
    /// The largest seed a run can record (`--seed`, `seed`, `train.eval_seed`): TOML's largest
    /// integer, `i64::MAX`, since a run's `config.toml` holds its seeds.
    pub const MAX_SEED: u64 = i64::MAX as u64;
}

/// The folder name of one run of a matrix: `<algo>__seed<k>` (`moseac__seed0`).
pub fn run_name(algo: &str, seed: u32) -> String {
    format!("{algo}__seed{seed}")
}

/// The algorithm and seed in a run folder's name made by [`run_name`]; a name of another form
/// is all algorithm, with no seed.
///
/// ```
/// assert_eq!(vts_run::parse_run_name("sac-20hz__seed3"), ("sac-20hz".to_owned(), Some(3)));
/// assert_eq!(vts_run::parse_run_name("my-run"), ("my-run".to_owned(), None));
/// ```
pub fn parse_run_name(name: &str) -> (String, Option<i64>) {
    match name.split_once("__seed") {
        Some((algo, seed)) => (algo.to_owned(), seed.parse().ok()),
        None => (name.to_owned(), None),
    }
}

/// Writes `text` to `path` through a temporary file beside it (its extension replaced by `tmp`:
/// `config.tmp` for `config.toml`), on the disk before it is renamed into place, so a reader, a
/// crash of the process or one of the machine sees the old file or the new one, never half of
/// one or an empty one; a failed write removes the temporary file. A device (`/dev/null`) is
/// written in place ([`output::write_bytes`]).
pub fn write_atomically(path: &Path, text: &str) -> Result<(), Error> {
    output::write_bytes(path, text.as_bytes(), "tmp").map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// Makes a rename into the directory of `path` durable (its directory entry on the disk), as far
/// as the platform allows: a directory that cannot be opened or synced (not every file system
/// or platform can) is left to the operating system, as before the rename's file was.
pub(crate) fn sync_parent(path: &Path) {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && let Ok(d) = std::fs::File::open(dir)
    {
        let _ = d.sync_all();
    }
}

/// The names of the files in a run directory.
pub mod files {
    /// The resolved configuration.
    pub const CONFIG: &str = "config.toml";
    /// The training curves.
    pub const METRICS: &str = "metrics.csv";
    /// The final evaluation, one row per task.
    pub const EVAL: &str = "eval.csv";
    /// Where `cargo xtask experiments` has `vts eval` write first, renamed to [`EVAL`] when
    /// complete, so an interrupted evaluation never counts.
    pub const EVAL_PARTIAL: &str = "eval.partial.csv";
    /// The file `vts eval --run` writes by default while a `vts train` is writing the run: the
    /// evaluation of the checkpoint of environment step `step`, beside (never instead of) the
    /// final [`EVAL`].
    pub fn eval_at(step: u64) -> String {
        format!("eval_step{step}.csv")
    }
    /// The deterministic policy of the run's checkpoint, one safetensors file: what `vts
    /// export --run` writes by default (its format is `vts-policy`'s).
    pub const POLICY: &str = "policy.safetensors";
    /// Where `vts eval --policy FILE` writes by default: beside the file, named after it
    /// (`policy.eval.csv` for `policy.safetensors`), never over the run's [`EVAL`].
    pub fn eval_of_policy(policy: &std::path::Path) -> std::path::PathBuf {
        policy.with_extension("eval.csv")
    }
    /// The run's state.
    pub const STATUS: &str = "status";
    /// The newest checkpoint.
    pub const CHECKPOINT: &str = "checkpoint.ckpt";
    /// The checkpoint before the newest, kept until the newest is durable and after.
    pub const PREVIOUS_CHECKPOINT: &str = "checkpoint.prev.ckpt";
    /// A newest checkpoint that failed its checksum, moved aside when a resume fell back.
    pub const DAMAGED_CHECKPOINT: &str = "checkpoint.damaged.ckpt";
    /// The advisory lock of the process using the run.
    pub const LOCK: &str = "lock";
    /// The training log.
    pub const TRAIN_LOG: &str = "train.log";
    /// Where `cargo xtask experiments` (and its Slurm script) appends the `vts` processes'
    /// stdout and stderr.
    pub const STDOUT_LOG: &str = "stdout.log";
    /// The TensorBoard event file (`tensorboard --logdir` on the run, or on a folder of runs).
    /// TensorBoard reads any file whose name holds `tfevents`; one fixed name lets a resumed run
    /// go on in the same file.
    pub const EVENTS: &str = "events.out.tfevents.vts";
}

/// A run directory's file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A CSV file has a row or header that does not fit its format.
    #[error("{}: line {line}: {why}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The 1-based line (1 is the header); 0 where unknown.
        line: u64,
        /// What is wrong.
        why: String,
    },
}
