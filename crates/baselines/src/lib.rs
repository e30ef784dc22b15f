//! One training loop for MOSEAC and the four algorithms the paper compares it with: SAC at a fixed
//! 20 Hz and 60 Hz, SEAC and CTCO.
//!
//! - [`Algo`] (from `vts-run`, which owns the run directory's names): the registry;
//!   [`paper_config`] loads `configs/<name>.toml`, which holds every value of a [`RunConfig`] as
//!   the paper gives it.
//! - [`Preset`]: `paper` (that file) or `published` (the authors' code as it ran, laid over it
//!   with [`merge`]); [`Preset::config`] gives an algorithm's configuration under either.
//! - [`Trainer`]: Algorithm 1 of the paper (act, step, store, update every `k_update` steps with
//!   as many gradient steps, scheduler check), checkpoints that resume bit for bit, evaluation.
//! - [`ActionConfig`], [`RewardConfig`]: what separates the algorithms. MOSEAC is the variable
//!   action with `moseac-sched`'s reward; SEAC the same action with [`SeacConfig`]'s linear
//!   reward; fixed-rate SAC a force held for 1/20 or 1/60 s with the task reward; CTCO an option of
//!   radial-basis force profiles run as base steps ([`rbf_profile`], [`base_steps`]).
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
//! println!("success rate {}", baselines::EvalSummary::of(&results).success_rate);
//! ```

mod config;
mod decision;
mod reward;
mod trainer;

pub use config::{
    ActionConfig, Algo, ConfigError, LoopConfig, OptionReward, Preset, RewardConfig, RunConfig,
    SeacConfig, Truncation, Warmup, merge, paper_config, paper_toml,
};
pub use decision::{Outcome, base_steps, execute, rbf_profile};
pub use reward::Reward;
pub use trainer::{EpisodeResult, EvalSummary, StepReport, TrainError, Trainer};
