//! One training loop for MOSEAC and the four algorithms the paper compares it with: SAC at a fixed
//! 20 Hz and 60 Hz, SEAC and CTCO.
//!
//! Each noun owns its configuration section, the checks of that section and what it does, in a
//! module of its own:
//!
//! - `run`: [`RunConfig`], a whole `configs/<algo>.toml`, which parses the file and checks each
//!   section by asking its owner; the training loop's own `[train]` section ([`LoopConfig`]); and
//!   [`Algo`] (from `vts-run`, which owns the run directory's names), the registry.
//! - `action` and `reward`: what separates the algorithms, [`ActionConfig`] (`[action]`) and
//!   [`RewardConfig`] (`[reward]`), with [`Reward`], the scheme a run trains under. MOSEAC is the
//!   variable action with `moseac-sched`'s reward; SEAC the same action with [`SeacConfig`]'s
//!   linear reward; fixed-rate SAC a force held for 1/20 or 1/60 s with the task reward; CTCO an
//!   option of radial-basis force profiles run as base steps ([`rbf_profile`], [`base_steps`], in
//!   `decision`, which executes one decision of any of them).
//! - `preset`: where the values come from. [`paper_config`] loads `configs/<name>.toml`, which
//!   holds every value of a [`RunConfig`] as the paper gives it; a [`Preset`] is `paper` (that
//!   file) or `published` (the authors' code as it ran, laid over it with [`merge`]), and
//!   [`PresetConfig::config`] gives an algorithm's configuration under either.
//! - `error`: [`ConfigError`], why a configuration cannot run, one enum for every section and
//!   layer. It wraps a section's own [`vts_core::ConfigError`] with the section's name, so each
//!   message names the key by its dotted path (`sac.tau`, `reward.t_min`) and what is valid.
//! - `trainer`: [`Trainer`], Algorithm 1 of the paper (act, step, store, update every `k_update`
//!   steps with as many gradient steps, scheduler check), checkpoints that resume bit for bit,
//!   and the deterministic policy exported as a `vts-policy` file ([`Trainer::export_policy`],
//!   with [`action_mapping`]; [`policy_run`] reads one's configuration back).
//! - `envspec`: [`EnvSpec`], the `[env]` section as the loop sees it (the durations, the control
//!   scale, the step limit, the observation's scaling) and how it builds the environment, a
//!   [`vts_core::TaskEnv`]. The loop, the evaluator and the checkpoints are generic over it, the
//!   paper's kinematics task ([`vts_env::EnvConfig`]) by default; `pendulum` holds Gymnasium's
//!   `Pendulum-v1` as one, [`PendulumSection`] (`[env] kind = "pendulum"`).
//! - `evaluate`: [`Evaluator`], a deterministic policy's episodes on given tasks, one loop for
//!   the learner and for a policy file, so both give the same [`EpisodeResult`]s.
//!
//! The design decision a newcomer asks about: the algorithms are configurations of one loop, not
//! five programs. Everything they share (the learner, replay, the schedule of updates, evaluation,
//! checkpoints) is one piece of code, so a difference in results comes from the action
//! parameterisation and the reward, the two things the paper compares.
//!
//! ```no_run
//! use baselines::{Algo, Trainer};
//! let mut cfg = baselines::paper_config(Algo::Moseac);
//! cfg.total_steps = 5_000;
//! let mut trainer = Trainer::new(cfg).unwrap();
//! while !trainer.finished() {
//!     trainer.step().unwrap();
//! }
//! let results = trainer.evaluate(&trainer.eval_tasks()).unwrap();
//! println!("success rate {}", baselines::averages(&results).success_rate);
//! ```

mod action;
mod decision;
mod envspec;
mod error;
mod evaluate;
mod pendulum;
mod preset;
mod reward;
mod run;
mod trainer;

pub use action::{ActionConfig, OptionReward};
pub use decision::{Outcome, base_steps, execute, execute_in, rbf_profile, relu6_duration};
pub use envspec::{EnvKind, EnvSpec, TaskOf};
pub use error::ConfigError;
pub use evaluate::{EpisodeResult, Evaluator, PolicyFn, averages, eval_rows};
pub use pendulum::PendulumSection;
pub use preset::{Preset, PresetConfig, merge, paper_config, paper_toml, pendulum_toml};
pub use reward::{Reward, RewardConfig, SeacConfig};
pub use run::{Algo, LoopConfig, RunConfig, Truncation, Warmup};
pub use trainer::{
    Arithmetic, Decision, StepReport, TrainError, Trainer, action_mapping, mapping_of, policy_run,
    policy_run_of,
};
