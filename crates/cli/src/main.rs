//! `vts`: train, evaluate and roll out variable time step agents.
//!
//! One run is one directory (`runs/<env>__<algo>__<seed>__<timestamp>` unless `--run-dir`
//! names it) holding the resolved `config.toml`, `metrics.csv`, `train.log`, `checkpoint.ckpt`
//! (and `checkpoint.prev.ckpt`, the one before it), a `status` file and a `lock` file (one
//! process writes a run: see `rundir`); `vts export` adds `policy.safetensors`, the
//! deterministic policy for `vts-policy`. Exit codes: 0 success (and a reader of standard output
//! that closed the pipe, as `vts rollout | head -1`), 2 bad input (a directory another process
//! holds, and an output path that would replace an input, included), 1 failure during the run
//! (a full disk included, in every command: see [`DISK_FULL`]).

mod bench;
mod board;
mod envs;
mod eval;
mod export;
#[cfg(test)]
mod fuzz;
mod logging;
mod overrides;
mod peak;
mod rollout;
mod rundir;
mod stdout;
mod steplog;
mod train;

use std::path::PathBuf;
use std::process::ExitCode;

use baselines::Algo;
use clap::{Parser, Subcommand};

/// Train, evaluate and roll out variable time step agents (MOSEAC, SEAC, CTCO, fixed-rate SAC).
#[derive(Parser)]
#[command(name = "vts", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train an agent: configs/<algo>.toml, then --config, then --set; or --resume a run.
    Train(train::TrainArgs),
    /// Evaluate a trained policy (a run's checkpoint, or a policy file) deterministically on the
    /// seeded evaluation set, one CSV row per task.
    Eval(eval::EvalArgs),
    /// Write a run's deterministic policy as one safetensors file, which vts-policy loads and
    /// acts on without libtorch: `vts export --run RUN` writes RUN/policy.safetensors.
    Export(export::ExportArgs),
    /// Roll out actions from a CSV file (or a trained policy) on one task, one JSON line per step.
    Rollout(rollout::RolloutArgs),
    /// Measure the SAC update, action selection, the env step and training throughput.
    Bench(bench::BenchArgs),
    /// Print the configuration `vts train` would run with these flags (every key), or its error.
    Config(overrides::ConfigArgs),
}

/// An error and the exit code it maps to.
#[derive(Debug)]
pub struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    /// Bad input: a flag, a key, a value, a file. Exit code 2.
    pub fn input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
        }
    }

    /// A failure during the run. Exit code 1.
    pub fn run(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 1,
            error: error.into(),
        }
    }
}

/// The exit code of a write that found the disk full (ENOSPC, or a quota), in every command: a
/// failure during the run (1), not bad input, whatever file it was writing. The message says
/// the disk is full and which file; the file it would have replaced is left as it was.
pub const DISK_FULL: u8 = 1;

impl Failure {
    /// A write of `what` that failed: a full disk exits with [`DISK_FULL`], any other error as
    /// bad input (an output path that cannot be written: a missing folder, no permission).
    pub fn write(what: &str, error: std::io::Error) -> Self {
        if is_disk_full(&error) {
            Self {
                code: DISK_FULL,
                error: anyhow::anyhow!("{what}: the disk is full ({error}); nothing was replaced"),
            }
        } else {
            Self::input(anyhow::anyhow!("{what}: {error}"))
        }
    }
}

/// Whether `error` is a full disk or an exceeded quota.
fn is_disk_full(error: &std::io::Error) -> bool {
    matches!(
        error.kind(),
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
    )
}

/// `?` on an anyhow error in the middle of a run.
impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        Self::run(error)
    }
}

/// `?` on a run directory's file that cannot be read or written.
impl From<vts_run::Error> for Failure {
    fn from(error: vts_run::Error) -> Self {
        Self::run(error)
    }
}

/// `?` on a training error in the middle of a run.
impl From<baselines::TrainError> for Failure {
    fn from(error: baselines::TrainError) -> Self {
        Self::run(error)
    }
}

fn main() -> ExitCode {
    sac::tune_allocator();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Train(args) => train::train(args),
        Command::Eval(args) => eval::eval(args),
        Command::Export(args) => export::export(args),
        Command::Rollout(args) => rollout::rollout(args),
        Command::Bench(args) => bench::bench(args),
        Command::Config(args) => overrides::print_config(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

/// Parses an algorithm name for clap.
fn parse_algo(s: &str) -> Result<Algo, String> {
    s.parse()
}

/// Parses `--preset`, naming the valid presets on a bad one.
fn parse_preset(s: &str) -> Result<baselines::Preset, String> {
    s.parse()
}

/// The default directory for runs.
fn runs_dir() -> PathBuf {
    PathBuf::from("runs")
}
