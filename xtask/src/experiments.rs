//! `cargo xtask experiments`: the paper's Section 5 as one command.
//!
//! Five training runs (MOSEAC, SEAC, CTCO, SAC at 20 Hz and SAC at 60 Hz, times `--seeds`), each a
//! `vts train` process in `<out>/runs/<algo>__seed<k>/`, then `vts eval` of every trained policy
//! on the same seeded evaluation tasks, then the report of [`vts_report::build`]. A [`Profile`]
//! sets the budget ([`budget`]); every value it sets is printed at the start and saved in
//! `<out>/experiments.json` (a [`Manifest`], whose format `vts-report` owns) so that the report
//! can name it.
//!
//! Rerunning is idempotent: a finished run is skipped (only its evaluation is run if
//! `eval.csv` is missing), an interrupted run with a checkpoint is resumed with
//! `vts train --resume`, and the rest start afresh. One failed run is reported and the others go
//! on. `--emit slurm` writes a job-array script instead of running anything.

mod pool;
mod slurm;

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use vts_report::{EVAL_SEED, EVAL_TASKS, Manifest, PAPER_STEPS, Preset, Profile, Setting};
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

/// The budget of a profile.
pub fn budget(profile: Profile) -> Budget {
    let steps = match profile {
        Profile::Quick => QUICK_STEPS,
        Profile::Short => SHORT_STEPS,
        Profile::Converge => CONVERGE_STEPS,
        Profile::Paper => PAPER_STEPS,
    };
    let overrides = match profile {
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

/// Every value a profile sets, with the reason, for the printout and the report.
pub fn settings(profile: Profile) -> Vec<Setting> {
    let b = budget(profile);
    let mut out = vec![Setting {
        key: "--steps".into(),
        value: b.steps.to_string(),
        note: match profile {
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
}

impl Args {
    /// Checks what clap cannot: the values that refer to files, and that some algorithm is left.
    /// The error names the flag and what it accepts.
    pub fn validate(&self) -> Result<()> {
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

pub use vts_run::Status as RunStatus;

/// The run folder name of one algorithm and seed.
pub fn run_name(algo: Algo, seed: u32) -> String {
    format!("{}__seed{seed}", algo.name())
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
    dir: PathBuf,
    start: Start,
}

impl PlannedRun {
    fn name(&self) -> String {
        run_name(self.algo, self.seed)
    }
}

/// The `vts train` arguments of a fresh run.
fn train_args(algo: Algo, seed: u32, dir: &Path, budget: &Budget) -> Vec<String> {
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
    for (k, v) in &budget.overrides {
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

/// Decides how each run begins from what its folder holds.
fn plan(runs_dir: &Path, algos: &[Algo], seeds: u32) -> Vec<PlannedRun> {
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
        ..budget(profile)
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

    let mut settings = settings(profile);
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
    eprintln!(
        "experiments: profile {profile}, {} algorithm(s) x {} seed(s) = {} run(s), {jobs} at a \
         time, into {}",
        algos.len(),
        args.seeds,
        algos.len() * args.seeds as usize,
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
        commit: vts_report::commit(root),
        machine: vts_report::machine(),
        started_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        wall_time_s: None,
        emitted: args.emit.is_some(),
    };
    let runs = plan(&out.join("runs"), &algos, args.seeds);

    if let Some(Emit::Slurm) = args.emit {
        let vts = args.vts.clone().unwrap_or_else(|| default_vts(root));
        manifest.save(&out)?;
        return slurm::emit(&out, &vts, &runs, &budget, profile);
    }

    warn_on_budget_mismatch(&runs, &budget);
    let vts = match &args.vts {
        Some(v) => v.clone(),
        None => build_vts(root)?,
    };
    manifest.save(&out)?;

    let outcomes = pool::run_all(&vts, &runs, &budget, jobs as usize);
    manifest.wall_time_s = Some(started.elapsed().as_secs_f64());
    manifest.save(&out)?;

    eprintln!("writing the report");
    let report = vts_report::build(root, &out, Some(&vts));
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
    crate::cargo::run(root, &["build", "--release", "-p", "cli"])?;
    let vts = default_vts(root);
    if !vts.exists() {
        bail!(
            "cargo build --release -p cli succeeded but {} does not exist",
            vts.display()
        );
    }
    Ok(vts)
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
        let q = budget(Profile::Quick);
        assert_eq!(q.steps, QUICK_STEPS);
        assert!(
            q.overrides
                .iter()
                .any(|(k, _)| k == "train.learning_starts")
        );
        let p = budget(Profile::Paper);
        assert_eq!(p.steps, 3_000_000);
        assert!(p.overrides.is_empty());
        assert_eq!(budget(Profile::Short).steps, 300_000);
        // Every override is printed.
        let s = settings(Profile::Quick);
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
