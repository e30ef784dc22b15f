//! `cargo xtask experiments`: the paper's Section 5 as one command.
//!
//! Five training runs (MOSEAC, SEAC, CTCO, SAC at 20 Hz and SAC at 60 Hz, times `--seeds`), each a
//! `vts train` process in `<out>/runs/<algo>__seed<k>/`, then `vts eval` of every trained policy
//! on the same seeded evaluation tasks, then the report of [`crate::report`]. A [`Profile`] sets
//! the budget; every value it sets is printed at the start and saved in `<out>/experiments.json`
//! (a [`Manifest`]) so that the report can name it.
//!
//! Rerunning is idempotent: a finished run is skipped (only its evaluation is run if
//! `eval.csv` is missing), an interrupted run with a checkpoint is resumed with
//! `vts train --resume`, and the rest start afresh. One failed run is reported and the others go
//! on. `--emit slurm` writes a job-array script instead of running anything.

mod pool;
mod slurm;
pub mod sweep;

use std::fmt;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
pub use sweep::{Axis, Point};
pub use vts_run::Algo;
// `vts eval` writes to EVAL_PARTIAL first, renamed to EVAL once complete, so that an
// interrupted evaluation is never taken for a finished one.
use vts_run::files::{self, EVAL_PARTIAL};

/// Environment steps per run in the `quick` profile: with five runs on two cores at roughly
/// 90-100 environment steps per second each (one gradient step per environment step), the
/// matrix, evaluation and report take about six minutes. Change this one number to resize the
/// smoke run.
pub const QUICK_STEPS: u64 = 12_000;

/// Environment steps per run in the `quick` profile before the first gradient step (and of
/// uniform random actions): 5 episodes of `env.max_steps`, as in the configs.
const QUICK_LEARNING_STARTS: u64 = 2_500;

/// Environment steps between the training evaluations of the `quick` profile (one row of
/// `metrics.csv` each).
const QUICK_EVAL_EVERY: u64 = 1_000;

/// Environment steps between checkpoints in the `quick` profile, so that an interrupted run
/// loses at most this much.
const QUICK_CHECKPOINT_EVERY: u64 = 4_000;

/// Environment steps per run in the `short` profile: a tenth of the paper's budget.
const SHORT_STEPS: u64 = 300_000;

/// Environment steps per run in the `converge` profile: where the shipped run met the targets
/// (MOSEAC 97.7% success, 3.01 actions and 1.27 s over the tasks both solve, at 2.13e6 steps;
/// docs/results/converge-2m), with a little margin. At 7e5 steps, where the published code's
/// curves reach an average return near +480, MOSEAC solved only 74%. Two runs at a time train at
/// about 150 environment steps per second each on two otherwise idle cores, so the profile takes
/// about four hours: more than one sitting, which it survives by resuming bit for bit
/// (docs/experiments.md).
const CONVERGE_STEPS: u64 = 2_200_000;

/// Environment steps between checkpoints in the `converge` profile: an interrupted run loses at
/// most a minute or two.
const CONVERGE_CHECKPOINT_EVERY: u64 = 10_000;

/// Environment steps between the training evaluations of the `converge` profile.
const CONVERGE_EVAL_EVERY: u64 = 5_000;

/// The actor, critic and temperature learning rate of the `converge` profile: the published
/// code's 2e-4 (`main.py`, `--a_lr`, `--c_lr`), not the paper's table's 3e-5.
const CONVERGE_LR: &str = "2e-4";

/// Environment steps per run in the `paper` profile: the paper's Section 5 trains 3e6.
pub const PAPER_STEPS: u64 = 3_000_000;

/// The number of evaluation tasks every trained policy is evaluated on (the paper's 300).
pub const EVAL_TASKS: u32 = 300;

/// The seed of the evaluation tasks; the same seed gives every algorithm the same tasks.
pub const EVAL_SEED: u64 = 2024;

/// The one task every algorithm's example trajectory is drawn on: agent at (-0.6, -0.6), goal at
/// (0.6, 0.5), obstacle at the origin, so the straight line to the goal grazes the obstacle.
pub const ROLLOUT_TASK: &str = "-0.6,-0.6,0.6,0.5,0.0,0.0";

/// The name of the file, in the output folder, that records what `experiments` ran.
pub const MANIFEST: &str = "experiments.json";

/// The budget of a matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// A smoke-scale run: the whole matrix, evaluation and report in about six minutes on two
    /// cores; it cannot reproduce the paper's numbers.
    Quick,
    /// A tenth of the paper's budget (3e5 environment steps per run).
    Short,
    /// MOSEAC and SEAC to convergence on two cores (2.2e6 environment steps per run, about
    /// four hours, resumable; the published learning rates); run it with `--algos moseac,seac`.
    Converge,
    /// The paper's budget (3e6 environment steps per run) with the configs as they are.
    Paper,
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Profile::Quick => "quick",
            Profile::Short => "short",
            Profile::Converge => "converge",
            Profile::Paper => "paper",
        })
    }
}

/// One value a profile sets, as printed at the start and written into the report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Setting {
    /// The name: a `vts train` flag such as `--steps`, a dotted config key passed with `--set`,
    /// or an evaluation parameter.
    pub key: String,
    /// The value, as passed on the command line.
    pub value: String,
    /// Why the profile sets it, in a few words.
    pub note: String,
}

/// Everything a profile fixes about each run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Budget {
    /// Environment steps per run (`vts train --steps`).
    pub steps: u64,
    /// Config overrides, each passed as `vts train --set key=value`.
    pub overrides: Vec<(String, String)>,
    /// The number of evaluation tasks (`vts eval --tasks`).
    pub eval_tasks: u32,
    /// The seed of the evaluation tasks (`vts eval --seed`).
    pub eval_seed: u64,
    /// The configuration preset every run starts from (`vts train --preset`).
    pub preset: Preset,
}

/// Where the runs' values come from, as `vts train --preset` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's tables and definitions as written (configs/<algo>.toml).
    #[default]
    Paper,
    /// What the authors' published code ran (configs/published/<algo>.toml over it).
    Published,
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Preset::Paper => "paper",
            Preset::Published => "published",
        })
    }
}

impl Profile {
    /// The budget of this profile.
    pub fn budget(self) -> Budget {
        let steps = match self {
            Profile::Quick => QUICK_STEPS,
            Profile::Short => SHORT_STEPS,
            Profile::Converge => CONVERGE_STEPS,
            Profile::Paper => PAPER_STEPS,
        };
        let overrides = match self {
            Profile::Quick => [
                ("train.random_steps", QUICK_LEARNING_STARTS),
                ("train.learning_starts", QUICK_LEARNING_STARTS),
                ("train.eval_every", QUICK_EVAL_EVERY),
                ("train.checkpoint_every", QUICK_CHECKPOINT_EVERY),
            ]
            .map(|(k, v)| (k, v.to_string()))
            .to_vec(),
            Profile::Converge => vec![
                ("train.eval_every", CONVERGE_EVAL_EVERY.to_string()),
                (
                    "train.checkpoint_every",
                    CONVERGE_CHECKPOINT_EVERY.to_string(),
                ),
                // The published code's learning rates: with the paper's 3e-5, learning is slower
                // per step (docs/experiments.md, "converge").
                ("sac.actor_lr", CONVERGE_LR.into()),
                ("sac.critic_lr", CONVERGE_LR.into()),
                ("sac.entropy.auto.lr", CONVERGE_LR.into()),
            ],
            Profile::Short | Profile::Paper => Vec::new(),
        };
        Budget {
            steps,
            overrides: overrides
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
            eval_tasks: EVAL_TASKS,
            eval_seed: EVAL_SEED,
            preset: Preset::Paper,
        }
    }

    /// Every value this profile sets, with the reason, for the printout and the report.
    pub fn settings(self) -> Vec<Setting> {
        let b = self.budget();
        let mut out = vec![Setting {
            key: "--steps".into(),
            value: b.steps.to_string(),
            note: match self {
                Profile::Quick => format!(
                    "environment steps per run, {:.1}% of the paper's {PAPER_STEPS}: smoke scale",
                    100.0 * b.steps as f64 / PAPER_STEPS as f64
                ),
                Profile::Short => "environment steps per run, a tenth of the paper's".into(),
                Profile::Converge => {
                    "environment steps per run: the published curves reach +480 by 700k".into()
                }
                Profile::Paper => "environment steps per run, the paper's budget".into(),
            },
        }];
        for (k, v) in &b.overrides {
            let note = match k.as_str() {
                "train.random_steps" => "uniform random actions first (environment steps)",
                "train.learning_starts" => "environment steps before the first update",
                "train.eval_every" => "environment steps between training evaluations",
                "train.checkpoint_every" => "environment steps between checkpoints",
                "sac.actor_lr" | "sac.critic_lr" | "sac.entropy.auto.lr" => {
                    "the published code's learning rate (main.py); the paper's 3e-5 learns slower per step"
                }
                _ => "",
            };
            out.push(Setting {
                key: format!("--set {k}"),
                value: v.clone(),
                note: note.into(),
            });
        }
        if b.overrides.is_empty() {
            out.push(Setting {
                key: "--set".into(),
                value: "(none)".into(),
                note: "every other value as the preset sets it".into(),
            });
        } else {
            out.push(Setting {
                key: "other values".into(),
                value: "the preset's".into(),
                note: "configs/<algo>.toml, and configs/published/<algo>.toml over it under --preset published".into(),
            });
        }
        out.push(Setting {
            key: "eval --tasks".into(),
            value: b.eval_tasks.to_string(),
            note: "evaluation tasks per trained policy, as in the paper".into(),
        });
        out.push(Setting {
            key: "eval --seed".into(),
            value: b.eval_seed.to_string(),
            note: "the same tasks for every algorithm".into(),
        });
        out.push(Setting {
            key: "train --threads".into(),
            value: "1".into(),
            note: "one libtorch thread per run".into(),
        });
        out
    }
}

/// What `--emit` writes instead of running the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// A Slurm job-array script, one array task per run.
    Slurm,
}

/// The arguments of `cargo xtask experiments`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The budget: quick (smoke scale, about six minutes on two cores), short (3e5 steps per
    /// run) or paper (3e6 steps per run, the paper's).
    #[arg(long, value_enum, default_value_t = Profile::Quick)]
    pub profile: Profile,
    /// Where every run's values come from: paper (as written) or published (the authors' code).
    #[arg(long, value_enum, default_value_t = Preset::Paper)]
    pub preset: Preset,
    /// The algorithms to train, comma-separated, at least one (a name twice counts once): moseac,
    /// seac, ctco, sac-20hz, sac-60hz.
    #[arg(long, value_delimiter = ',', default_values_t = Algo::ALL, value_parser = str::parse::<Algo>)]
    pub algos: Vec<Algo>,
    /// Seeds per algorithm (0..K); with K > 1 the curves show the mean and a 95% band and the
    /// statistics use per-task means over seeds.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub seeds: u32,
    /// Runs at a time, each on one libtorch thread, at least 1 [default: the number of cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub jobs: Option<u64>,
    /// The output folder, made if missing [default: results/<profile>/ in the workspace].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a job script for a cluster's scheduler instead of running anything.
    #[arg(long, value_enum)]
    pub emit: Option<Emit>,
    /// Use this vts binary instead of building `cargo build --release -p cli`; it must exist,
    /// except with `--emit`, whose script runs it on another machine.
    #[arg(long)]
    pub vts: Option<PathBuf>,
    /// Repeat the matrix at each value of a config key: `--sweep reward.psi=1e-4,1e-3,1e-2`
    /// (any key `vts train --set` takes; several flags make a grid). Each point's runs go to
    /// `<out>/sweep/<key>=<value>/runs/`, and the report gains the sensitivity section.
    #[arg(long = "sweep", value_name = "KEY=V1,V2,...", value_parser = str::parse::<Axis>)]
    pub sweep: Vec<Axis>,
}

impl Args {
    /// Checks what clap cannot: the values that refer to files, and that some algorithm is left.
    /// The error names the flag and what it accepts.
    pub fn validate(&self) -> Result<()> {
        sweep::validate(&self.sweep)?;
        if self.algos.is_empty() {
            bail!(
                "--algos: name at least one of {}",
                Algo::ALL.map(Algo::name).join(", ")
            );
        }
        if let Some(out) = &self.out
            && out.exists()
            && !out.is_dir()
        {
            bail!(
                "--out {}: must be a folder (or a path to make one at), but it is a file",
                out.display()
            );
        }
        if let Some(vts) = &self.vts
            && self.emit.is_none()
            && !vts.is_file()
        {
            bail!(
                "--vts {}: must be an existing vts binary (build one with `cargo build --release \
                 -p cli`, or leave --vts out)",
                vts.display()
            );
        }
        Ok(())
    }
}

/// What `experiments` ran, saved as `<out>/experiments.json` for the report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// The profile's name.
    pub profile: Profile,
    /// The configuration preset every run started from (`vts train --preset`); absent in
    /// manifests older than presets, which ran the paper's.
    #[serde(default)]
    pub preset: Preset,
    /// Every value the profile sets.
    pub settings: Vec<Setting>,
    /// The algorithms, as `vts` names them.
    pub algos: Vec<String>,
    /// Seeds per algorithm.
    pub seeds: u32,
    /// Runs at a time.
    pub jobs: u64,
    /// The commit of the workspace when the matrix started.
    pub commit: String,
    /// The machine the matrix ran on.
    pub machine: String,
    /// When the matrix started, in seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// The wall-clock time of the whole matrix in seconds, once it has ended.
    pub wall_time_s: Option<f64>,
    /// Whether this folder was prepared for a scheduler (`--emit slurm`) rather than run here.
    pub emitted: bool,
    /// The swept keys and their values (`--sweep`); empty for the plain matrix.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sweep: Vec<Axis>,
}

impl Manifest {
    /// Reads `<dir>/experiments.json`, if there is one.
    pub fn load(dir: &Path) -> Result<Option<Manifest>> {
        let path = dir.join(MANIFEST);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let m = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a manifest", path.display()))?;
        Ok(Some(m))
    }

    /// Writes `<dir>/experiments.json`.
    fn save(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST);
        std::fs::write(&path, serde_json::to_string_pretty(self)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

pub use vts_run::Status as RunStatus;

/// The run folder name of one algorithm and seed.
pub fn run_name(algo: Algo, seed: u32) -> String {
    format!("{}__seed{seed}", algo.name())
}

/// The folder, under the output folder, that holds the `runs/` of a point: the output folder
/// itself for the plain matrix, `sweep/<key>=<value>__...` for a sweep's point.
pub fn point_dir(out: &Path, point: &Point) -> PathBuf {
    if point.sets.is_empty() {
        out.to_owned()
    } else {
        out.join("sweep").join(&point.suffix()[2..])
    }
}

/// How a planned run begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// Training and evaluation are both done.
    Done,
    /// Training finished; only the evaluation is missing.
    EvalOnly,
    /// An interrupted run with a checkpoint: `vts train --resume`.
    Resume,
    /// Nothing usable: a fresh `vts train`.
    Fresh,
}

/// One run of the matrix.
#[derive(Debug, Clone)]
struct PlannedRun {
    algo: Algo,
    seed: u32,
    /// The sweep's point (empty for the plain matrix).
    point: Point,
    dir: PathBuf,
    start: Start,
}

impl PlannedRun {
    fn name(&self) -> String {
        format!("{}{}", run_name(self.algo, self.seed), self.point.suffix())
    }
}

/// The `vts train` arguments of a fresh run: the profile's values, then the point's.
fn train_args(run: &PlannedRun, budget: &Budget) -> Vec<String> {
    let (algo, seed, dir) = (run.algo, run.seed, &run.dir);
    let mut args = vec![
        "train".to_owned(),
        "--algo".into(),
        algo.name().into(),
        "--seed".into(),
        seed.to_string(),
        "--steps".into(),
        budget.steps.to_string(),
        "--run-dir".into(),
        dir.display().to_string(),
        "--threads".into(),
        "1".into(),
        "--preset".into(),
        budget.preset.to_string(),
    ];
    for (k, v) in budget.overrides.iter().chain(&run.point.sets) {
        args.push("--set".into());
        args.push(format!("{k}={v}"));
    }
    args
}

/// The `vts train` arguments that resume an interrupted run.
fn resume_args(dir: &Path) -> Vec<String> {
    vec![
        "train".into(),
        "--resume".into(),
        dir.display().to_string(),
        "--threads".into(),
        "1".into(),
    ]
}

/// The `vts eval` arguments of a trained run.
fn eval_args(dir: &Path, budget: &Budget) -> Vec<String> {
    vec![
        "eval".into(),
        "--run".into(),
        dir.display().to_string(),
        "--tasks".into(),
        budget.eval_tasks.to_string(),
        "--seed".into(),
        budget.eval_seed.to_string(),
        "--out".into(),
        dir.join(EVAL_PARTIAL).display().to_string(),
    ]
}

/// Decides how each run begins from what its folder holds: every point, algorithm and seed.
fn plan(out_dir: &Path, points: &[Point], algos: &[Algo], seeds: u32) -> Vec<PlannedRun> {
    let mut out = Vec::new();
    for point in points {
        out.extend(plan_point(
            &point_dir(out_dir, point).join("runs"),
            point,
            algos,
            seeds,
        ));
    }
    out
}

fn plan_point(runs_dir: &Path, point: &Point, algos: &[Algo], seeds: u32) -> Vec<PlannedRun> {
    let mut out = Vec::new();
    for &algo in algos {
        for seed in 0..seeds {
            let dir = runs_dir.join(run_name(algo, seed));
            let start = match RunStatus::read(&dir) {
                RunStatus::Finished if dir.join(files::EVAL).exists() => Start::Done,
                RunStatus::Finished => Start::EvalOnly,
                // `vts train` keeps the checkpoint before the newest beside it, and resumes
                // from that one if the newest is damaged or (after a crash between the renames
                // of a write) missing.
                _ if dir.join(files::CHECKPOINT).exists()
                    || dir.join(files::PREVIOUS_CHECKPOINT).exists() =>
                {
                    Start::Resume
                }
                _ => Start::Fresh,
            };
            out.push(PlannedRun {
                algo,
                seed,
                point: point.clone(),
                dir,
                start,
            });
        }
    }
    out
}

/// Warns about finished runs whose configured budget is not this profile's (an `--out` folder
/// reused across profiles): they are kept, and the report shows their own budget.
fn warn_on_budget_mismatch(runs: &[PlannedRun], budget: &Budget) {
    for r in runs
        .iter()
        .filter(|r| matches!(r.start, Start::Done | Start::EvalOnly))
    {
        let steps = std::fs::read_to_string(r.dir.join(files::CONFIG))
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .and_then(|t| t.get("total_steps").and_then(toml::Value::as_integer));
        if let Some(steps) = steps
            && steps != budget.steps as i64
        {
            eprintln!(
                "warning: {} finished with total_steps = {steps}, not this profile's {}; it is \
                 kept (delete {} to retrain it)",
                r.name(),
                budget.steps,
                r.dir.display()
            );
        }
    }
}

/// Runs `cargo xtask experiments`.
pub fn run(root: &Path, args: Args) -> Result<()> {
    args.validate()?;
    let started = Instant::now();
    let profile = args.profile;
    let budget = Budget {
        preset: args.preset,
        ..profile.budget()
    };
    let mut algos = args.algos.clone();
    algos.sort();
    algos.dedup();
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get() as u64));
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| root.join("results").join(profile.to_string()));
    std::fs::create_dir_all(out.join("runs"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    let out = std::fs::canonicalize(&out)?;
    // The folder's runs resume or are kept on their own config, so another preset would mix the
    // two under one report.
    if let Some(old) = Manifest::load(&out)?
        && old.preset != args.preset
        && std::fs::read_dir(out.join("runs"))?.next().is_some()
    {
        bail!(
            "{} holds runs of --preset {}, not {}: use another --out, or the same preset to \
             continue them",
            out.display(),
            old.preset,
            args.preset
        );
    }

    let mut settings = profile.settings();
    settings.insert(
        0,
        Setting {
            key: "--preset".into(),
            value: args.preset.to_string(),
            note: match args.preset {
                Preset::Paper => "the paper as written (configs/<algo>.toml)".into(),
                Preset::Published => {
                    "the authors' code as it ran (configs/published/<algo>.toml)".into()
                }
            },
        },
    );
    for axis in &args.sweep {
        settings.push(Setting {
            key: format!("--sweep {}", axis.key),
            value: axis.values.join(","),
            note: "the matrix runs at each value (a grid with several --sweep)".into(),
        });
    }
    let n_points = sweep::grid(&args.sweep).len();
    eprintln!(
        "experiments: profile {profile}, {} algorithm(s) x {} seed(s){} = {} run(s), {jobs} at \
         a time, into {}",
        algos.len(),
        args.seeds,
        if args.sweep.is_empty() {
            String::new()
        } else {
            format!(" x {n_points} sweep point(s)")
        },
        algos.len() * args.seeds as usize * n_points,
        out.display()
    );
    eprintln!(
        "  algorithms: {}",
        algos
            .iter()
            .map(|a| a.name())
            .collect::<Vec<_>>()
            .join(", ")
    );
    for s in &settings {
        eprintln!("  {:<28} {:<20} {}", s.key, s.value, s.note);
    }

    let mut manifest = Manifest {
        profile,
        preset: args.preset,
        settings,
        algos: algos.iter().map(|a| a.name().to_owned()).collect(),
        seeds: args.seeds,
        jobs,
        commit: commit(root),
        machine: machine(),
        started_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        wall_time_s: None,
        emitted: args.emit.is_some(),
        sweep: args.sweep.clone(),
    };
    let points = sweep::grid(&args.sweep);
    for p in &points[..] {
        std::fs::create_dir_all(point_dir(&out, p).join("runs"))
            .with_context(|| format!("cannot create {}", point_dir(&out, p).display()))?;
    }
    let runs = plan(&out, &points, &algos, args.seeds);

    if let Some(Emit::Slurm) = args.emit {
        let vts = args.vts.clone().unwrap_or_else(|| default_vts(root));
        // The script's binary may be another machine's; check the points where it runs here.
        if vts.is_file() {
            check_points(&vts, &points, &algos, &budget)?;
        }
        manifest.save(&out)?;
        return slurm::emit(&out, &vts, &runs, &budget, profile);
    }

    warn_on_budget_mismatch(&runs, &budget);
    let vts = match &args.vts {
        Some(v) => v.clone(),
        None => build_vts(root)?,
    };
    check_points(&vts, &points, &algos, &budget)?;
    manifest.save(&out)?;

    let outcomes = pool::run_all(&vts, &runs, &budget, jobs as usize);
    manifest.wall_time_s = Some(started.elapsed().as_secs_f64());
    manifest.save(&out)?;

    eprintln!("writing the report");
    let report = crate::report::build(root, &out, Some(&vts));
    let failed: Vec<String> = runs
        .iter()
        .zip(&outcomes)
        .filter_map(|(r, o)| o.as_ref().err().map(|e| format!("{}: {e:#}", r.name())))
        .collect();
    match &report {
        Ok(path) => eprintln!("report: {}", path.display()),
        Err(e) => eprintln!("error: the report could not be written: {e:#}"),
    }
    if !failed.is_empty() {
        bail!(
            "{} of {} run(s) failed (the report shows what finished):\n  {}",
            failed.len(),
            runs.len(),
            failed.join("\n  ")
        );
    }
    report.map(|_| ())
}

/// Checks, before any run starts, that `vts train` accepts every point of a sweep for every
/// algorithm (`vts config` resolves and validates without training), so a mistyped key or an
/// out-of-range value stops the matrix at once with `vts`'s own message.
fn check_points(vts: &Path, points: &[Point], algos: &[Algo], budget: &Budget) -> Result<()> {
    for point in points.iter().filter(|p| !p.sets.is_empty()) {
        for algo in algos {
            let mut cmd = Command::new(vts);
            cmd.args(["config", "--algo", algo.name(), "--preset"])
                .arg(budget.preset.to_string());
            for (k, v) in budget.overrides.iter().chain(&point.sets) {
                cmd.arg("--set").arg(format!("{k}={v}"));
            }
            let out = cmd
                .output()
                .with_context(|| format!("running {} config", vts.display()))?;
            if !out.status.success() {
                bail!(
                    "--sweep: the point {} is not a valid {} configuration: {}",
                    point.label(),
                    algo.name(),
                    String::from_utf8_lossy(&out.stderr)
                        .trim()
                        .trim_start_matches("error: ")
                );
            }
        }
    }
    Ok(())
}

/// Where `cargo build --release -p cli` puts the `vts` binary.
pub fn default_vts(root: &Path) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || root.join("target"),
        |t| {
            let t = PathBuf::from(t);
            if t.is_absolute() { t } else { root.join(t) }
        },
    );
    target
        .join("release")
        .join(format!("vts{}", std::env::consts::EXE_SUFFIX))
}

/// Provisions libtorch and builds the release `vts`, returning its path.
pub fn build_vts(root: &Path) -> Result<PathBuf> {
    crate::setup::run(root)?;
    crate::cargo(root, &["build", "--release", "-p", "cli"])?;
    let vts = default_vts(root);
    if !vts.exists() {
        bail!(
            "cargo build --release -p cli succeeded but {} does not exist",
            vts.display()
        );
    }
    Ok(vts)
}

/// The workspace's commit, marked when the working tree has uncommitted changes.
pub fn commit(root: &Path) -> String {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    match git(&["rev-parse", "HEAD"]) {
        Some(head) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{head} (with uncommitted changes)")
            } else {
                head
            }
        }
        None => "unknown (not a git checkout, or no commit yet)".into(),
    }
}

/// The machine in a few words: CPU model, logical cores and memory.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_owned())
        })
        .unwrap_or_else(|| format!("unknown CPU ({})", std::env::consts::ARCH));
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
    });
    match mem {
        Some(kib) => format!(
            "{cpu}, {cores} cores, {:.0} GiB memory",
            kib / 1024.0 / 1024.0
        ),
        None => format!("{cpu}, {cores} cores"),
    }
}

/// The `step` of the last row of a `metrics.csv`, reading only the end of the file.
fn last_step(metrics: &Path) -> Option<u64> {
    use std::io::{Seek, SeekFrom};
    let mut f = std::fs::File::open(metrics).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(4096))).ok()?;
    let mut tail = String::new();
    f.read_to_string(&mut tail).ok()?;
    tail.lines()
        .rev()
        .filter(|l| !l.trim().is_empty())
        .find_map(|l| l.split(',').next()?.trim().parse().ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_budget_is_smoke_scale_and_paper_is_the_papers() {
        let q = Profile::Quick.budget();
        assert_eq!(q.steps, QUICK_STEPS);
        assert!(
            q.overrides
                .iter()
                .any(|(k, _)| k == "train.learning_starts")
        );
        let p = Profile::Paper.budget();
        assert_eq!(p.steps, 3_000_000);
        assert!(p.overrides.is_empty());
        assert_eq!(Profile::Short.budget().steps, 300_000);
        // Every override is printed.
        let s = Profile::Quick.settings();
        for (k, v) in &q.overrides {
            assert!(
                s.iter()
                    .any(|x| x.key.ends_with(k.as_str()) && &x.value == v)
            );
        }
    }

    /// `cargo xtask experiments ARGS`, parsed and validated as the command does.
    fn parse(args: &[&str]) -> Result<Args, String> {
        #[derive(clap::Parser)]
        struct Cli {
            #[command(flatten)]
            args: Args,
        }
        use clap::Parser as _;
        let cli = Cli::try_parse_from(std::iter::once("experiments").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        cli.args.validate().map_err(|e| format!("{e:#}"))?;
        Ok(cli.args)
    }

    #[test]
    fn out_of_range_flags_are_refused_naming_the_flag_and_range() {
        let scratch = std::env::temp_dir().join(format!("xtask-flags-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).unwrap();
        let file = scratch.join("a-file");
        std::fs::write(&file, "").unwrap();
        let file_arg = file.display().to_string();
        let missing = scratch.join("no-vts").display().to_string();
        let cases: [(&[&str], &[&str]); 10] = [
            (&["--seeds", "0"], &["--seeds", "not in 1.."]),
            (&["--seeds=-1"], &["--seeds"]),
            (&["--jobs", "0"], &["--jobs", "not in 1.."]),
            (&["--algos", ""], &["--algos", "moseac"]),
            (&["--algos", "moseac,"], &["--algos", "moseac"]),
            (&["--algos", "sac"], &["--algos", "sac-20hz"]),
            (&["--algos"], &["--algos"]),
            (&["--profile", "huge"], &["--profile", "quick"]),
            (&["--out", &file_arg], &["--out", "must be a folder"]),
            (
                &["--vts", &missing],
                &["--vts", "must be an existing vts binary"],
            ),
        ];
        for (args, says) in cases {
            let err = parse(args).expect_err(&format!("{args:?} was accepted"));
            for s in says {
                assert!(
                    err.contains(s),
                    "{args:?}: the error should say {s:?}: {err}"
                );
            }
        }
        // In range, and a --vts for another machine's script.
        let ok = parse(&["--seeds", "3", "--jobs", "1", "--algos", "seac,moseac,seac"]).unwrap();
        assert_eq!((ok.seeds, ok.jobs), (3, Some(1)));
        assert_eq!(ok.algos, [Algo::Seac, Algo::Moseac, Algo::Seac]);
        parse(&["--emit", "slurm", "--vts", &missing]).unwrap();
        parse(&["--vts", &file_arg]).unwrap();
        assert_eq!(parse(&[]).unwrap().algos, Algo::ALL);
        std::fs::remove_dir_all(&scratch).ok();
    }

    #[test]
    fn a_sweep_plans_every_point_in_its_own_folder_and_sets_its_values_last() {
        let out = Path::new("/scratch/sweep");
        let axes: Vec<Axis> = ["reward.psi=1e-3,1e-2", "train.eval_every=500"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        let points = sweep::grid(&axes);
        let runs = plan(out, &points, &[Algo::Moseac, Algo::Seac], 2);
        assert_eq!(runs.len(), 2 * 2 * 2);
        assert_eq!(
            runs[0].dir,
            out.join("sweep/reward.psi=1e-3__train.eval_every=500/runs/moseac__seed0")
        );
        assert_eq!(
            runs[7].name(),
            "seac__seed1__reward.psi=1e-2__train.eval_every=500"
        );
        // The point's value comes after the profile's own train.eval_every, so it wins.
        let args = train_args(&runs[7], &Profile::Quick.budget()).join(" ");
        let profile_at = args.find("--set train.eval_every=1000").unwrap();
        let point_at = args.find("--set train.eval_every=500").unwrap();
        assert!(profile_at < point_at, "{args}");
        assert!(args.contains("--set reward.psi=1e-2"), "{args}");
        // Without a sweep: one point, the plain layout.
        let plain = plan(out, &sweep::grid(&[]), &[Algo::Moseac], 1);
        assert_eq!(plain[0].dir, out.join("runs/moseac__seed0"));
        assert_eq!(plain[0].name(), "moseac__seed0");
        let err = parse(&["--sweep", "reward.psi=1", "--sweep", "reward.psi=2"]).unwrap_err();
        assert!(err.contains("swept twice"), "{err}");
        let err = parse(&["--sweep", "reward.psi"]).unwrap_err();
        assert!(
            err.contains("--sweep") && err.contains("KEY=V1,V2"),
            "{err}"
        );
    }

    #[test]
    fn last_step_reads_the_last_row() {
        let dir = std::env::temp_dir().join(format!("xtask-last-step-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("metrics.csv");
        assert_eq!(last_step(&f), None);
        std::fs::write(&f, "step,wall_time_s\n").unwrap();
        assert_eq!(last_step(&f), None);
        let mut text = "step,wall_time_s\n".to_owned();
        for i in 1..=500 {
            text.push_str(&format!("{},{}.5\n", i * 1000, i));
        }
        std::fs::write(&f, text).unwrap();
        assert_eq!(last_step(&f), Some(500_000));
        std::fs::remove_dir_all(&dir).ok();
    }
}
