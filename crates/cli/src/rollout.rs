//! `vts rollout`: a scenario, step by step, as JSON lines; the tool for debugging a task.

use std::path::PathBuf;

use anyhow::{Context, anyhow, bail};
use clap::Args;
use serde::Serialize;
use vts_core::{Action, Event, VtsEnv};
use vts_env::{Collision, EnvConfig, KinematicsEnv, Surface, Task};

use crate::Failure;
use vts_plot::{TrajectoryPoint, TrajectoryTask};

/// Arguments of `vts rollout`.
#[derive(Args)]
pub struct RolloutArgs {
    /// The task: agent, goal and obstacle positions in metres, AX,AY,GX,GY,OX,OY; for a
    /// pendulum run or policy, the start state THETA,THETADOT (radians, rad/s).
    #[arg(long, allow_hyphen_values = true)]
    task: String,
    /// A CSV file of actions, one `duration,fx,fy` per line (seconds, newtons).
    #[arg(long, required_unless_present_any = ["run", "policy"], conflicts_with_all = ["run", "policy"])]
    actions: Option<PathBuf>,
    /// A run directory: roll out its trained policy (deterministic) instead of a file.
    #[arg(long, conflicts_with = "policy")]
    run: Option<PathBuf>,
    /// A policy file (`vts export`): roll out its deterministic policy, through vts-policy, in
    /// the run configuration it carries; the same steps as `--run` on its checkpoint.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// The surface (ice, snow, rain, sunny, or a friction coefficient); actions mode only.
    #[arg(long, conflicts_with_all = ["run", "policy"])]
    surface: Option<Surface>,
    /// swept or endpoint contact detection; actions mode only.
    #[arg(long, conflicts_with_all = ["run", "policy"])]
    collision: Option<Collision>,
    /// Truncate after this many actions (at least 1); actions mode only.
    #[arg(long, conflicts_with_all = ["run", "policy"], value_parser = clap::value_parser!(u32).range(1..))]
    max_steps: Option<u32>,
    /// Roll out in an environment changed from the run's: one key of its `[env]` table
    /// (repeatable), such as `collision=endpoint` or `surface=sunny`, as in `vts eval --env`;
    /// with --run or --policy only (actions mode takes --surface, --collision, --max-steps).
    #[arg(long = "env", value_name = "KEY=VALUE", conflicts_with = "actions")]
    envs: Vec<String>,
    /// Draw the trajectory to this SVG (or .png) file.
    #[arg(long)]
    svg: Option<PathBuf>,
}

#[derive(Serialize)]
struct Line {
    step: u64,
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
    task_reward: f64,
    elapsed: f64,
    event: Event,
    terminated: bool,
    truncated: bool,
}

pub(crate) fn parse_task(text: &str) -> anyhow::Result<Task> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|e| anyhow!("--task {text:?}: {s:?} is not a number ({e})"))
        })
        .collect::<anyhow::Result<_>>()?;
    if v.len() != 6 {
        bail!(
            "--task takes six numbers AX,AY,GX,GY,OX,OY (metres), got {}",
            v.len()
        );
    }
    Ok(Task {
        agent: [v[0], v[1]],
        goal: [v[2], v[3]],
        obstacle: [v[4], v[5]],
    })
}

/// The longest `--actions` file read, in bytes: about 2.8 million of the shortest lines
/// (`0,0,0`), thousands of times any episode's step limit; a longer file (or a device without
/// end, `/dev/zero`) is refused before it fills the memory.
pub(crate) const MAX_ACTIONS_BYTES: u64 = 16 << 20;

fn read_actions(path: &PathBuf) -> anyhow::Result<Vec<Action>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("--actions {}", path.display()))?;
    let text = read_at_most(file, MAX_ACTIONS_BYTES)
        .with_context(|| format!("--actions {}", path.display()))?;
    parse_actions(&text, &path.display().to_string())
}

/// The text of `reader`, refused past `limit` bytes or when it is not UTF-8.
pub(crate) fn read_at_most(reader: impl std::io::Read, limit: u64) -> anyhow::Result<String> {
    use std::io::Read;
    let mut bytes = Vec::new();
    reader.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        bail!("longer than {limit} bytes, the most an actions file may hold");
    }
    String::from_utf8(bytes).map_err(|e| anyhow!("not UTF-8 text ({e})"))
}

/// The actions of an `--actions` file's `text`, the file named `name` in errors.
pub(crate) fn parse_actions(text: &str, name: &str) -> anyhow::Result<Vec<Action>> {
    let mut actions = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || (i == 0 && line.starts_with("duration")) {
            continue;
        }
        let at = || format!("{name} line {}: {raw:?}", i + 1);
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| anyhow!("{}: not a number ({e}); expected duration,fx,fy", at()))?;
        if v.len() != 3 {
            bail!("{}: {} values; expected duration,fx,fy", at(), v.len());
        }
        if v.iter().any(|x| !x.is_finite()) {
            bail!("{}: NaN or infinite value; actions must be finite", at());
        }
        actions.push(Action::new(v[0], vec![v[1], v[2]]));
    }
    Ok(actions)
}

fn print_line(
    env: &KinematicsEnv,
    step: u64,
    task_reward: f64,
    elapsed: f64,
    event: Event,
    terminated: bool,
    truncated: bool,
) {
    let [x, y] = env.position();
    let [vx, vy] = env.velocity();
    let line = Line {
        step,
        x,
        y,
        vx,
        vy,
        task_reward,
        elapsed,
        event,
        terminated,
        truncated,
    };
    crate::stdout::line(&serde_json::to_string(&line).expect("a rollout line serialises"));
}

/// Prints one decision of a policy's rollout and keeps its point for the figure.
fn decision(
    env: &KinematicsEnv,
    out: &baselines::Outcome,
    step: u64,
    points: &mut Vec<TrajectoryPoint>,
) {
    print_line(
        env,
        step,
        out.task_reward,
        out.elapsed,
        out.event,
        out.terminated,
        out.truncated,
    );
    let [x, y] = env.position();
    points.push(TrajectoryPoint {
        x,
        y,
        duration: out.duration,
        elapsed: out.elapsed,
    });
}

/// The evaluation loop of `config` with the `--env` changes `envs`, `task` checked to fit it.
fn changed_env(
    config: &baselines::RunConfig,
    envs: &[String],
    task: Task,
) -> Result<baselines::Evaluator, Failure> {
    crate::eval::changed_env(
        config,
        envs,
        &[task],
        |_| "--task".to_owned(),
        "rolling out",
    )
}

/// `vts rollout`.
pub fn rollout(args: RolloutArgs) -> Result<(), Failure> {
    if let Some(done) = pendulum_rollout(&args)? {
        return Ok(done);
    }
    if let Some(svg) = &args.svg {
        let ckpt = args
            .run
            .as_ref()
            .map(|r| r.join(vts_run::files::CHECKPOINT));
        let inputs: Vec<&std::path::Path> = [&args.actions, &args.policy, &ckpt]
            .into_iter()
            .flatten()
            .map(|p| p.as_path())
            .collect();
        vts_run::output::check_output("--svg", svg, &inputs).map_err(Failure::input)?;
    }
    let task = parse_task(&args.task).map_err(Failure::input)?;
    let mut points = Vec::new();
    let env_cfg;
    let mut title = "actions from file".to_owned();
    if let Some(run) = &args.run {
        let ckpt = run.join(vts_run::files::CHECKPOINT);
        let mut trainer: baselines::Trainer =
            baselines::Trainer::load(&ckpt).map_err(Failure::input)?;
        let mut step = 0;
        let mut on_decision = |env: &KinematicsEnv, out: &baselines::Outcome| {
            step += 1;
            decision(env, out, step, &mut points);
        };
        if args.envs.is_empty() {
            env_cfg = trainer.config().env.clone();
            task.validate(&env_cfg).map_err(Failure::input)?;
            trainer.rollout(task, &mut on_decision)?;
        } else {
            let mut changed = changed_env(trainer.config(), &args.envs, task)?;
            env_cfg = changed.config().env.clone();
            trainer.rollout_in(&mut changed, task, &mut on_decision)?;
        }
    } else if let Some(path) = &args.policy {
        let crate::eval::PolicyRun {
            mut policy,
            mut evaluator,
            reward,
        } = crate::eval::open_policy(path)?;
        if args.envs.is_empty() {
            task.validate(&evaluator.config().env)
                .map_err(Failure::input)?;
        } else {
            evaluator = changed_env(evaluator.config(), &args.envs, task)?;
        }
        env_cfg = evaluator.config().env.clone();
        let info = policy.info();
        title = format!("policy of {}, step {}", info.algorithm, info.env_step);
        let mut step = 0;
        evaluator.rollout(
            task,
            &reward,
            &mut |obs| Ok(policy.act_normalised(obs)?.to_vec()),
            &mut |env, out| {
                step += 1;
                decision(env, out, step, &mut points);
            },
        )?;
    } else {
        let mut cfg = EnvConfig::default();
        if let Some(s) = args.surface {
            cfg.surface = s;
        }
        if let Some(c) = args.collision {
            cfg.collision = c;
        }
        if let Some(n) = args.max_steps {
            cfg.max_steps = n;
        }
        cfg.validate().map_err(|e| Failure::input(anyhow!("{e}")))?;
        task.validate(&cfg).map_err(Failure::input)?;
        let actions = read_actions(
            args.actions
                .as_ref()
                .expect("clap requires --actions, --run or --policy"),
        )
        .map_err(Failure::input)?;
        let mut env = KinematicsEnv::new(cfg.clone()).map_err(Failure::input)?;
        env.reset_to(task);
        for (i, a) in actions.iter().enumerate() {
            let s = env
                .step(a)
                .map_err(|e| Failure::input(anyhow!("action {}: {e}", i + 1)))?;
            print_line(
                &env,
                i as u64 + 1,
                s.parts.task_reward,
                s.parts.elapsed,
                s.event,
                s.terminated,
                s.truncated,
            );
            let [x, y] = env.position();
            points.push(TrajectoryPoint {
                x,
                y,
                duration: s.parts.duration,
                elapsed: s.parts.elapsed,
            });
            if s.done() {
                break;
            }
        }
        env_cfg = cfg;
    }
    if let Some(path) = &args.svg {
        let t = TrajectoryTask {
            world_half: env_cfg.world_half_extent,
            agent: task.agent,
            goal: task.goal,
            obstacle: task.obstacle,
            contact_radius: env_cfg.contact_radius,
        };
        let name = |p: &PathBuf| {
            p.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        };
        if let Some(run) = &args.run {
            title = format!("policy of {}", name(run));
        }
        if !args.envs.is_empty() {
            title = format!("{title}, {}", crate::overrides::env_flags(&args.envs));
        }
        vts_plot::trajectory(path, &t, &points, &title).map_err(Failure::run)?;
    }
    Ok(())
}

/// One decision of a pendulum rollout, as a line of JSON.
#[derive(serde::Serialize)]
struct PendulumLine {
    step: u64,
    /// The angle after the decision, in radians (0 upright).
    theta: f64,
    /// The angular velocity after the decision, in rad/s.
    thetadot: f64,
    /// The duration held, in seconds.
    duration: f64,
    /// The torque held, in N m (before the environment's clamp).
    torque: f64,
    task_reward: f64,
    elapsed: f64,
    terminated: bool,
    truncated: bool,
}

/// A pendulum's start state from `--task THETA,THETADOT` (radians, rad/s), or the error naming
/// the flag; whether the environment can start there is its own check (`validate_task`).
pub(crate) fn parse_pendulum_start(text: &str) -> anyhow::Result<vts_pendulum::PendulumState> {
    let numbers: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow!("--task {text}: {e}"))?;
    let [theta, thetadot] = numbers[..] else {
        anyhow::bail!(
            "--task {text}: a pendulum's start is THETA,THETADOT (radians, rad/s), got {} numbers",
            numbers.len()
        );
    };
    Ok(vts_pendulum::PendulumState { theta, thetadot })
}

/// `vts rollout --run RUN` or `--policy FILE` of a pendulum run (its configuration's `[env] kind
/// = "pendulum"`), from the start state `--task THETA,THETADOT`: a line of JSON per decision.
/// `None` for a run or file of the kinematics task (and for actions mode), which the rest of
/// [`rollout`] plays.
fn pendulum_rollout(args: &RolloutArgs) -> Result<Option<()>, Failure> {
    use baselines::{EnvKind, PendulumSection};
    let policy_file = match (&args.run, &args.policy) {
        (Some(run), _) => {
            let kind = crate::envs::kind_of_run(run)
                .map_err(|e| Failure::input(anyhow!("--run {}: {e}", run.display())))?;
            if kind != EnvKind::Pendulum {
                return Ok(None);
            }
            None
        }
        (None, Some(path)) => match vts_policy::PolicyFile::read(path) {
            Ok(file) if EnvKind::of_toml(&file.info.config_toml) == Ok(EnvKind::Pendulum) => {
                Some(file)
            }
            _ => return Ok(None),
        },
        (None, None) => return Ok(None),
    };
    if args.svg.is_some() || !args.envs.is_empty() {
        return Err(Failure::input(anyhow!(
            "--svg and --env draw and change the kinematics task's world; a pendulum rollout has neither"
        )));
    }
    let start = parse_pendulum_start(&args.task).map_err(Failure::input)?;
    let mut step = 0;
    let mut on_decision = |env: &vts_pendulum::PendulumEnv, out: &baselines::Outcome| {
        step += 1;
        let s = env.state();
        let line = PendulumLine {
            step,
            theta: s.theta,
            thetadot: s.thetadot,
            duration: out.duration,
            torque: out.control.as_ref().map_or(f64::NAN, |c| c[0]),
            task_reward: out.task_reward,
            elapsed: out.elapsed,
            terminated: out.terminated,
            truncated: out.truncated,
        };
        crate::stdout::line(&serde_json::to_string(&line).expect("a rollout line serialises"));
    };
    let check = |cfg: &PendulumSection| {
        baselines::EnvSpec::validate_task(cfg, 0, &start).map_err(|e| {
            let why = match e {
                baselines::ConfigError::InvalidTask { message, .. } => message,
                other => other.to_string(),
            };
            Failure::input(anyhow!("--task {}: {why}", args.task))
        })
    };
    match policy_file {
        None => {
            let run = args.run.as_ref().expect("matched above");
            let mut trainer: baselines::Trainer<PendulumSection> =
                baselines::Trainer::resume(&run.join(vts_run::files::CHECKPOINT))
                    .map_err(Failure::input)?;
            check(&trainer.config().env)?;
            trainer.rollout(start, &mut on_decision)?;
        }
        Some(file) => {
            let path = args.policy.as_ref().expect("matched above");
            let bad = |e: &dyn std::fmt::Display| {
                Failure::input(anyhow!("--policy {}: {e}", path.display()))
            };
            let (config, reward) =
                baselines::policy_run_of::<PendulumSection>(&file).map_err(|e| bad(&e))?;
            check(&config.env)?;
            let mut policy = vts_policy::Policy::new(file).map_err(|e| bad(&e))?;
            let mut evaluator = baselines::Evaluator::new(config).map_err(|e| bad(&e))?;
            evaluator.rollout(
                start,
                &reward,
                &mut |obs| Ok(policy.act_normalised(obs)?.to_vec()),
                &mut on_decision,
            )?;
        }
    }
    Ok(Some(()))
}

#[cfg(test)]
mod tests {
    use super::read_at_most;

    #[test]
    fn an_actions_file_is_read_to_its_limit_and_no_further() {
        let limit = 64;
        let exact = "0.1,1,2\n".repeat(8);
        assert_eq!(read_at_most(exact.as_bytes(), limit).unwrap(), exact);
        let err = read_at_most(std::io::repeat(b'0'), limit).unwrap_err();
        assert!(err.to_string().contains("longer than 64 bytes"), "{err}");
        let err = read_at_most(&[0xff, 0xfe][..], limit).unwrap_err();
        assert!(err.to_string().contains("not UTF-8"), "{err}");
    }
}
