//! `vts eval`: a run's checkpoint (beside a running `vts train` too) or a policy file, on the
//! seeded evaluation tasks, into `eval.csv`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use baselines::Trainer;
use clap::Args;
use clap::builder::RangedU64ValueParser;
use vts_run::EvalAverages;
use vts_run::files::{CHECKPOINT, EVAL};

use crate::{Failure, rundir};

/// Arguments of `vts eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// The run directory: evaluates its checkpoint.
    #[arg(long, required_unless_present = "policy")]
    run: Option<PathBuf>,
    /// A checkpoint file instead of the run's checkpoint.ckpt.
    #[arg(long, requires = "run")]
    checkpoint: Option<PathBuf>,
    /// A policy file (`vts export`) instead of a run: the same evaluation, acting through
    /// vts-policy without libtorch, gives the same CSV as the checkpoint it came from.
    #[arg(long, conflicts_with_all = ["run", "checkpoint"])]
    policy: Option<PathBuf>,
    /// The number of tasks, from 1 to 100000 (`vts_run::protocol::MAX_EVAL_TASKS`).
    #[arg(long, default_value_t = vts_run::protocol::EVAL_TASKS as usize, value_parser = RangedU64ValueParser::<usize>::new().range(1..=vts_run::protocol::MAX_EVAL_TASKS as u64))]
    tasks: usize,
    /// Seed of the evaluation set: the same seed gives the same tasks for every algorithm. From 0
    /// to 9223372036854775807, as a run's `train.eval_seed`.
    #[arg(long, default_value_t = vts_run::protocol::EVAL_SEED, value_parser = clap::value_parser!(u64).range(..=vts_run::protocol::MAX_SEED))]
    seed: u64,
    /// Output CSV (default <run>/eval.csv; with --policy FILE, FILE's name with .eval.csv).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Threads for libtorch, 1 to 64 (evaluation only acts, on the host: 1 is plenty).
    #[arg(long, default_value_t = 1, value_parser = RangedU64ValueParser::<usize>::new().range(1..=64))]
    threads: usize,
    /// Evaluate in an environment changed from the run's: one key of its `[env]` table
    /// (repeatable), such as `collision=endpoint` (the published code's contact test) or
    /// `surface=sunny`. The tasks are the run's own (drawn from its environment), the policy and
    /// the scaling of its inputs the run's; its outputs in [-1, 1] map onto the changed
    /// environment's duration and force ranges (`t_min`, `t_max`, `max_force`). Needs --out, so
    /// that the run's own evaluation stays its own.
    #[arg(long = "env", value_name = "KEY=VALUE", requires = "out")]
    envs: Vec<String>,
}

/// `vts eval`.
///
/// It takes no lock: a `vts train` may be writing the run meanwhile. The checkpoint is only ever
/// replaced by a rename, so the file read (whole, once) is the newest complete checkpoint, and
/// the writer goes on undisturbed. Beside a writer, the default output is
/// `eval_step<N>.csv` for the checkpoint of step N, so the run's final `eval.csv` is never a
/// mid-run one.
pub fn eval(args: EvalArgs) -> Result<(), Failure> {
    if let Some(out) = &args.out {
        let input = args.policy.clone().or_else(|| args.checkpoint.clone());
        let ckpt = args.run.as_ref().map(|r| r.join(CHECKPOINT));
        let inputs: Vec<&Path> = input
            .iter()
            .chain(ckpt.iter())
            .map(|p| p.as_path())
            .collect();
        vts_run::output::check_output("--out", out, &inputs).map_err(Failure::input)?;
    }
    if let Some(path) = &args.policy {
        return eval_policy(path, &args);
    }
    let run = args
        .run
        .as_ref()
        .expect("clap requires --run without --policy");
    let ckpt = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| run.join(CHECKPOINT));
    let live = rundir::writer(run);
    let kind = crate::envs::kind_of_run(run)
        .map_err(|e| Failure::input(anyhow!("--run {}: {e}", run.display())))?;
    if kind == baselines::EnvKind::Pendulum {
        if !args.envs.is_empty() {
            return Err(Failure::input(anyhow!(
                "--env: a pendulum run evaluates in its own environment only"
            )));
        }
        let mut trainer: Trainer<baselines::PendulumSection> =
            Trainer::resume(&ckpt).map_err(Failure::input)?;
        trainer.set_threads(args.threads).map_err(Failure::input)?;
        let results = trainer.evaluate(&trainer.tasks(args.seed, args.tasks))?;
        let step = trainer.env_steps();
        let out = args.out.clone().unwrap_or_else(|| match &live {
            Some(_) => run.join(vts_run::files::eval_at(step)),
            None => run.join(EVAL),
        });
        return write_results(&out, &results, args.seed);
    }
    let mut trainer = load_beside(&ckpt, live.is_some(), args.checkpoint.is_some())?;
    trainer.set_threads(args.threads).map_err(Failure::input)?;
    let results = if args.envs.is_empty() {
        let tasks = vts_env::evaluation_tasks(args.seed, args.tasks, &trainer.config().env);
        trainer.evaluate(&tasks)?
    } else {
        let (mut evaluator, tasks) = changed_for_eval(trainer.config(), &args)?;
        trainer.evaluate_in(&mut evaluator, &tasks)?
    };
    let step = trainer.env_steps();
    let out = args.out.clone().unwrap_or_else(|| match &live {
        Some(_) => run.join(vts_run::files::eval_at(step)),
        None => run.join(EVAL),
    });
    if let Some(w) = &live {
        let pid = w.pid.map_or_else(String::new, |p| format!(" (pid {p})"));
        eprintln!(
            "`vts train`{pid} is writing {}: evaluating its newest complete checkpoint, of step {step}",
            run.display()
        );
    }
    write_results(&out, &results, args.seed)
}

/// A policy file given as `--policy`, ready to act in the run it carries.
pub(crate) struct PolicyRun {
    /// The policy, acting through vts-policy.
    pub(crate) policy: vts_policy::Policy,
    /// The evaluation loop of the run configuration the file carries.
    pub(crate) evaluator: baselines::Evaluator,
    /// The run's reward scheme, in the state the file carries.
    pub(crate) reward: baselines::Reward,
}

/// Reads the policy file `path` (`--policy`) and builds what acting with it needs; every error
/// names the flag and the file.
pub(crate) fn open_policy(path: &Path) -> Result<PolicyRun, Failure> {
    let bad =
        |e: &dyn std::fmt::Display| Failure::input(anyhow!("--policy {}: {e}", path.display()));
    let file = vts_policy::PolicyFile::read(path).map_err(|e| match e {
        // The error names the file already.
        vts_policy::PolicyError::Io { .. } => Failure::input(anyhow!("--policy: {e}")),
        e => bad(&e),
    })?;
    let (config, reward) = baselines::policy_run(&file).map_err(|e| bad(&e))?;
    let policy = vts_policy::Policy::new(file).map_err(|e| bad(&e))?;
    let evaluator = baselines::Evaluator::new(config).map_err(|e| bad(&e))?;
    Ok(PolicyRun {
        policy,
        evaluator,
        reward,
    })
}

/// `vts eval --policy`: the evaluation of `vts eval --run`, its policy a policy file acting
/// through `vts-policy`, in the run configuration and under the reward scheme's state that the
/// file carries.
fn eval_policy(path: &Path, args: &EvalArgs) -> Result<(), Failure> {
    if let Some(out) = eval_pendulum_policy(path, args)? {
        return out;
    }
    let PolicyRun {
        mut policy,
        mut evaluator,
        reward,
    } = open_policy(path)?;
    let tasks = if args.envs.is_empty() {
        vts_env::evaluation_tasks(args.seed, args.tasks, &evaluator.config().env)
    } else {
        let (changed, tasks) = changed_for_eval(evaluator.config(), args)?;
        evaluator = changed;
        tasks
    };
    policy_into_eval_csv(&mut evaluator, &tasks, &reward, &mut policy, path, args)
}

/// The evaluation loop of `config` with each `--env KEY=VALUE` of `envs` set in its `[env]`
/// table, said on stderr (`doing` in the changed environment), after checking that every task
/// of `tasks` fits the changed environment (`which(i)` names task i in the error); every error
/// names the flags.
pub(crate) fn changed_env(
    config: &baselines::RunConfig,
    envs: &[String],
    tasks: &[vts_env::Task],
    which: impl Fn(usize) -> String,
    doing: &str,
) -> Result<baselines::Evaluator, Failure> {
    let flags = crate::overrides::env_flags(envs);
    let changed = crate::overrides::with_env(config, envs).map_err(Failure::input)?;
    for (i, task) in tasks.iter().enumerate() {
        task.validate(&changed.env).map_err(|e| {
            Failure::input(anyhow!(
                "{flags}: {} does not fit the changed environment: {e}",
                which(i)
            ))
        })?;
    }
    let evaluator =
        baselines::Evaluator::new(changed).map_err(|e| Failure::input(anyhow!("{flags}: {e}")))?;
    eprintln!("{doing} in the run's environment changed by {flags}");
    Ok(evaluator)
}

/// [`changed_env`] for `vts eval --env`, with the run's own evaluation tasks (drawn from its
/// environment, so that task k is the run's task k).
fn changed_for_eval(
    config: &baselines::RunConfig,
    args: &EvalArgs,
) -> Result<(baselines::Evaluator, Vec<vts_env::Task>), Failure> {
    let tasks = vts_env::evaluation_tasks(args.seed, args.tasks, &config.env);
    let evaluator = changed_env(
        config,
        &args.envs,
        &tasks,
        |id| format!("task {id} of the run's evaluation set (seed {})", args.seed),
        "evaluating the run's tasks",
    )?;
    Ok((evaluator, tasks))
}

/// Writes an evaluation's rows to `out` and its summary to stderr.
/// The policy file at `path` evaluated on `tasks` by `evaluator`, written to `--out` (beside
/// the file by default).
fn policy_into_eval_csv<C: baselines::EnvSpec>(
    evaluator: &mut baselines::Evaluator<C>,
    tasks: &[baselines::TaskOf<C>],
    reward: &baselines::Reward,
    policy: &mut vts_policy::Policy,
    path: &Path,
    args: &EvalArgs,
) -> Result<(), Failure> {
    let results = evaluator.evaluate(tasks, reward, &mut |obs| {
        Ok(policy.act_normalised(obs)?.to_vec())
    })?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| vts_run::files::eval_of_policy(path));
    write_results(&out, &results, args.seed)
}

fn write_results(
    out: &Path,
    results: &[baselines::EpisodeResult],
    seed: u64,
) -> Result<(), Failure> {
    let rows = baselines::eval_rows(results);
    vts_run::write_eval(out, &rows)?;
    let s = EvalAverages::of(&rows);
    eprintln!(
        "{} tasks (seed {}): success {:.1}%, crash {:.1}%, energy {:.3} actions, time {:.3} s, return {:.2} -> {}",
        results.len(),
        seed,
        100.0 * s.success_rate,
        100.0 * s.crash_rate,
        s.avg_energy,
        s.avg_time_s,
        s.avg_return,
        out.display()
    );
    Ok(())
}

/// Loads the checkpoint at `ckpt` for evaluation. Beside a writer (`live`) the file can be
/// missing for an instant, between the two renames that replace it, so a missing file is waited
/// for, up to a second; any other failure (a damaged file, a bad configuration) counts at once,
/// since a replacement is atomic and the read takes the file whole.
/// `given`: the path came from `--checkpoint` (else from `--run`), for the error's hint.
pub(crate) fn load_beside<C: baselines::EnvSpec>(
    ckpt: &Path,
    live: bool,
    given: bool,
) -> Result<Trainer<C>, Failure> {
    let start = Instant::now();
    while live && !ckpt.exists() && start.elapsed() < std::time::Duration::from_secs(1) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    if !ckpt.exists() {
        let hint = if given {
            "--checkpoint names no file"
        } else {
            "is --run a run directory?"
        };
        return Err(Failure::input(anyhow!(
            "no checkpoint at {} ({hint})",
            ckpt.display()
        )));
    }
    Trainer::resume(ckpt).map_err(Failure::input)
}

/// `vts eval --policy` of a policy file trained on the pendulum (its configuration's `[env] kind
/// = "pendulum"`): the evaluation of its run, in its own environment. `None` for a file of the
/// kinematics task, which [`open_policy`] reads.
fn eval_pendulum_policy(
    path: &Path,
    args: &EvalArgs,
) -> Result<Option<Result<(), Failure>>, Failure> {
    let bad =
        |e: &dyn std::fmt::Display| Failure::input(anyhow!("--policy {}: {e}", path.display()));
    let Ok(file) = vts_policy::PolicyFile::read(path) else {
        // open_policy says why.
        return Ok(None);
    };
    if baselines::EnvKind::of_toml(&file.info.config_toml) != Ok(baselines::EnvKind::Pendulum) {
        return Ok(None);
    }
    if !args.envs.is_empty() {
        return Err(Failure::input(anyhow!(
            "--env: a pendulum policy evaluates in its own environment only"
        )));
    }
    let (config, reward) =
        baselines::policy_run_of::<baselines::PendulumSection>(&file).map_err(|e| bad(&e))?;
    let mut policy = vts_policy::Policy::new(file).map_err(|e| bad(&e))?;
    let mut evaluator = baselines::Evaluator::new(config).map_err(|e| bad(&e))?;
    let tasks = evaluator.tasks(args.seed, args.tasks);
    Ok(Some(policy_into_eval_csv(
        &mut evaluator,
        &tasks,
        &reward,
        &mut policy,
        path,
        args,
    )))
}
