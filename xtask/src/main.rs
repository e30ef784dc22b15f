//! Project tasks for moseac-rs, run as `cargo xtask <task>`: a dispatcher from the command line
//! to one module per task.
//!
//! xtask links no libtorch: it provisions libtorch on a bare machine (`setup`) and drives the
//! `vts` binary as processes (`experiments`), so it builds before libtorch exists. The
//! statistics, figures and report are the `vts-report` library and the optimum of a task the
//! `vts-optimum` library; `stats`, `report` and `bounds` only parse their arguments and call them.

mod bench;
mod bounds;
mod campaign;
mod cargo;
mod cpu_levels;
mod experiments;
mod fuzz;
mod py;
mod python;
mod repeat;
mod report;
mod setup;
mod slurm_check;
mod stats;
mod test;

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Project tasks for moseac-rs.
#[derive(Parser)]
#[command(name = "cargo xtask", bin_name = "cargo xtask")]
struct Cli {
    #[command(subcommand)]
    task: Option<Task>,
}

#[derive(Subcommand)]
enum Task {
    /// Make libtorch 2.15 available to the build (idempotent; downloads torch from PyPI if needed).
    Setup,
    /// Set up, then run every test, clippy with -D warnings and rustfmt --check.
    Test {
        /// Run the tests this many times (1 to 1000) and name every test that ever failed;
        /// clippy and rustfmt still run once, after.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
        repeat: u32,
        /// Instead of the whole suite, run the tests of sac, vts-policy, baselines, cli and the
        /// end-to-end tests once per CPU level, as other CPUs would (comma-separated; none named: all):
        /// native, host-baseline, aten-default, mkl-sse4-2, mkl-avx2, mkl-avx512, oldest.
        #[arg(long, value_enum, value_delimiter = ',', num_args = 0.., value_name = "LEVELS", conflicts_with = "repeat")]
        cpu_levels: Option<Vec<cpu_levels::Level>>,
    },
    /// Run the fuzz tests (policy files, checkpoints, --set, rollout's --task and --actions) for
    /// more cases than the test suite's.
    Fuzz(fuzz::Args),
    /// Wilcoxon signed-rank, Shapiro-Wilk and descriptives of two paired columns of a CSV.
    Stats(stats::Args),
    /// Train the paper's Section 5 matrix, evaluate it on the same tasks and write the report.
    Experiments(experiments::Args),
    /// A matrix of long runs in the background, resumed across sessions and kept at its
    /// milestones: `campaign start DIR --algos moseac,seac --seeds 1,2`, `campaign status DIR`.
    Campaign(campaign::Args),
    /// Rebuild a results folder's report (figures, statistics, report.md) from its finished runs.
    Report(report::Args),
    /// The optimum of each evaluation task as a CSV: a lower bound on the time to the goal and
    /// the best plan of a few actions found by search (docs/optimum.md).
    Bounds(bounds::Args),
    /// Print the speed figures: SAC update (1 and 2 threads) against sgemm, action, env step, training.
    Bench(bench::Args),
    /// Run the `--emit slurm` script under a local one-node Slurm: a two-run matrix, one task
    /// stopped as at the time limit and one killed, resubmitted, compared and reported.
    SlurmCheck(slurm_check::Args),
    /// Build the Python package vts-env (crates/vts-env-py, a Gymnasium environment) and install
    /// it into .venv.
    Py,
}

fn main() {
    let cli = Cli::parse();
    let Some(task) = cli.task else {
        use clap::CommandFactory;
        Cli::command().print_help().expect("help prints");
        return;
    };
    if let Err(e) = run(task) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(task: Task) -> Result<()> {
    let root = workspace_root();
    match task {
        Task::Setup => {
            setup::run(&root)?;
            python::run(&root).map(|_| ())
        }
        Task::Test {
            repeat,
            cpu_levels: None,
        } => test::run(&root, repeat),
        Task::Test {
            cpu_levels: Some(levels),
            ..
        } => test::run_levels(&root, &cpu_levels::chosen(&levels)),
        Task::Fuzz(args) => fuzz::run(&root, args),
        Task::Stats(args) => stats::run(args),
        Task::Experiments(args) => experiments::run(&root, args),
        Task::Campaign(args) => campaign::run(&root, args),
        Task::Report(args) => report::run(&root, args),
        Task::Bounds(args) => bounds::run(args),
        Task::Bench(args) => bench::run(&root, args),
        Task::SlurmCheck(args) => slurm_check::run(&root, args),
        Task::Py => py::run(&root),
    }
}

/// The workspace root: xtask lives one level below it.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask is inside the workspace")
        .to_owned()
}
