//! The run's configuration ([`RunConfig`], a whole `configs/<algo>.toml`) and the training loop's
//! own section ([`LoopConfig`], `[train]`): parsing and checking the whole, each section by its
//! owner.

use serde::{Deserialize, Serialize, de::DeserializeOwned};
use vts_env::EnvConfig;
pub use vts_run::Algo;

use crate::EnvSpec;
use crate::action::ActionConfig;
use crate::envspec::TaskOf;
use crate::error::ConfigError;
use crate::reward::RewardConfig;

/// What a time-limit cut stores in the replay buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Truncation {
    /// Not terminal: the target bootstraps from the next state (only reaching the goal or the
    /// obstacle ends the world).
    #[default]
    Bootstrap,
    /// Terminal, as the published code stores it (`main.py`: `dead = terminated or truncated`).
    Terminal,
}

impl Truncation {
    /// Whether the replay buffer stores a transition as terminal (no bootstrap), given whether
    /// the episode `terminated` (goal or obstacle) or was `truncated` (the time limit).
    ///
    /// ```
    /// use baselines::Truncation;
    /// assert!(!Truncation::Bootstrap.stored_terminal(false, true));
    /// assert!(Truncation::Terminal.stored_terminal(false, true));
    /// assert!(Truncation::Bootstrap.stored_terminal(true, false));
    /// ```
    pub fn stored_terminal(self, terminated: bool, truncated: bool) -> bool {
        match self {
            Truncation::Bootstrap => terminated,
            Truncation::Terminal => terminated || truncated,
        }
    }
}

/// How the random actions of the warm-up (`train.random_steps`) are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Warmup {
    /// Every policy output uniform in [-1, 1]: durations uniform over [t_min, t_max], forces over
    /// [-max_force, max_force].
    #[default]
    Uniform,
    /// As the published code draws them from its environment's action space, Box(-6, 6)
    /// (`main.py`, `t < start_steps`): forces uniform in [-6, 6] N, and a duration of
    /// max(t_min, |U(-6, 6)| / 100) seconds, so in [0.01, 0.06] s (a sixth of them exactly
    /// t_min). The first output is the duration when the action has one.
    Published,
}

/// The training loop's schedule (Algorithm 1 of the paper), over an environment whose tasks are
/// `T` (the kinematics task's [`vts_env::Task`] unless said).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[serde(bound(serialize = "T: Serialize", deserialize = "T: DeserializeOwned"))]
pub struct LoopConfig<T = vts_env::Task> {
    /// Environment steps (decisions) of uniformly random actions at the start (5 * max_steps).
    /// Any count: 0 acts on the policy from the first step, and a count past `total_steps` acts
    /// at random throughout.
    pub random_steps: u64,
    /// Environment steps before the first gradient step (5 * max_steps). Any count: the first
    /// update comes after at least one stored transition (sampling is with replacement), and a
    /// count past `total_steps` trains nothing, as a short smoke run may want.
    pub learning_starts: u64,
    /// Environment steps between update blocks (k_update), at least 1.
    pub update_every: u64,
    /// Gradient steps per update block (update_every of them: one per environment step), at
    /// least 1: with none the policy never learns.
    pub gradient_steps: u64,
    /// Divide the observation's last-force components by max_force, so every input is O(1).
    pub normalize_obs: bool,
    /// Environment steps between evaluations, at least 1.
    pub eval_every: u64,
    /// Episodes per evaluation (deterministic policy, fixed tasks), from 1 to
    /// [`vts_run::protocol::MAX_EVAL_TASKS`].
    pub eval_episodes: usize,
    /// Seed of the tasks evaluations run on.
    pub eval_seed: u64,
    /// Environment steps between checkpoints, at least 1.
    pub checkpoint_every: u64,
    /// Train on these explicit tasks, drawn uniformly at each reset; empty means a fresh random
    /// task every episode (the paper's setting). Each one a task the environment can start (for
    /// the kinematics task: every point finite and inside the world).
    pub tasks: Vec<T>,
    /// What a time-limit cut stores: `bootstrap` or `terminal`.
    pub truncation: Truncation,
    /// How the warm-up's random actions are drawn: `uniform` or `published`.
    pub warmup: Warmup,
}

impl<T> Default for LoopConfig<T> {
    fn default() -> Self {
        Self {
            random_steps: 2500,
            learning_starts: 2500,
            update_every: 50,
            gradient_steps: 50,
            normalize_obs: true,
            eval_every: 1000,
            eval_episodes: 5,
            eval_seed: 1_000_003,
            checkpoint_every: 10_000,
            tasks: Vec::new(),
            truncation: Truncation::Bootstrap,
            warmup: Warmup::Uniform,
        }
    }
}

impl<T> LoopConfig<T> {
    /// Checks the schedule's counts; the error names the key relative to `[train]`. The explicit
    /// `tasks` need the environment, so [`RunConfig::validate`] checks them.
    pub fn validate(&self) -> Result<(), vts_core::ConfigError> {
        for (key, v) in [
            ("update_every", self.update_every),
            ("gradient_steps", self.gradient_steps),
            ("eval_every", self.eval_every),
            ("checkpoint_every", self.checkpoint_every),
        ] {
            if v == 0 {
                return Err(vts_core::ConfigError::new(key, "an integer >= 1", 0));
            }
        }
        let max_tasks = vts_run::protocol::MAX_EVAL_TASKS as usize;
        if !(1..=max_tasks).contains(&self.eval_episodes) {
            return Err(vts_core::ConfigError::new(
                "eval_episodes",
                &format!("an integer >= 1 and <= {max_tasks} (episodes)"),
                self.eval_episodes,
            ));
        }
        Ok(())
    }
}

/// Everything one training run needs: `configs/<algo>.toml` holds one of these in full. `C` is
/// the environment's section, the paper's kinematics task ([`EnvConfig`]) unless said.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[serde(bound = "C: EnvSpec")]
pub struct RunConfig<C: EnvSpec = EnvConfig> {
    /// The algorithm this configuration is a preset of (names the run).
    pub algo: Algo,
    /// Seeds the learner, the exploration, the replay sampling and the training tasks.
    pub seed: u64,
    /// Environment steps (decisions) to train for, at least 1.
    pub total_steps: u64,
    /// The environment.
    pub env: C,
    /// The learner.
    pub sac: sac::SacConfig,
    /// The training loop.
    #[serde(default)]
    pub train: LoopConfig<TaskOf<C>>,
    /// The reward.
    pub reward: RewardConfig,
    /// The action parameterisation.
    pub action: ActionConfig,
}

/// A TOML error as one line naming the dotted key of the value at fault (`sac.batch_size:
/// invalid value: integer `-1`, expected an integer >= 0`). The text is often not the user's
/// (`vts train` writes the merged layers out again), so its line numbers would mislead.
fn toml_error(text: &str, e: toml::de::Error) -> ConfigError {
    let message = e
        .message()
        .trim()
        .replace("expected usize", "expected an integer >= 0")
        .replace("expected u64", "expected an integer >= 0")
        .replace("expected u32", "expected an integer in [0, 4294967295]")
        .replace("expected f64", "expected a number");
    let message = vts_core::shorten_numbers(&message);
    match e.span().and_then(|span| key_at(text, span.start)) {
        Some(key) => {
            // serde reads a tagged section (`[reward]`) whole before it picks the variant, so
            // an unknown variant of one of its keys is reported at the section's header.
            let key = message
                .strip_prefix("unknown variant `")
                .and_then(|rest| rest.split('`').next())
                .and_then(|variant| variant_key(text, &key, variant))
                .unwrap_or(key);
            ConfigError::Parse { key, message }
        }
        None => ConfigError::Toml(e),
    }
}

/// The dotted key under the table `table` of `text` that holds the enum variant `variant`: a
/// `key = "variant"` line, a `key = { variant = ... }` inline table, or a `[table.key]` subtable
/// with a `variant = ...` line. `None` when no line of the table matches.
fn variant_key(text: &str, table: &str, variant: &str) -> Option<String> {
    let inside = |t: &str| t == table || t.strip_prefix(table).is_some_and(|r| r.starts_with('.'));
    let mut current: Option<&str> = None;
    for line in text.lines().map(str::trim) {
        if let Some(h) = line.strip_prefix('[') {
            current = h
                .split(']')
                .next()
                .map(|h| h.trim_start_matches('[').trim());
            continue;
        }
        let Some(t) = current.filter(|t| inside(t)) else {
            continue;
        };
        let Some((key, value)) = line.split_once('=') else {
            continue;
        };
        let (key, value) = (key.trim().trim_matches('"'), value.trim());
        let quoted = [format!("\"{variant}\""), format!("'{variant}'")];
        if quoted.iter().any(|q| value == q) {
            return Some(format!("{t}.{key}"));
        }
        let inline = value
            .strip_prefix('{')
            .and_then(|v| v.split('=').next())
            .map(|v| v.trim().trim_matches('"'));
        if inline == Some(variant) {
            return Some(format!("{t}.{key}"));
        }
        if key == variant && t != table {
            return Some(t.to_owned());
        }
    }
    None
}

/// The dotted key whose value holds byte `offset` of `text`: the last `[table]` header before
/// it and the key of its line, or the table itself when the offset is on its header (serde
/// reports a tagged section's errors there, as `[reward]`). `None` for any other line.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let header = |l: &str| {
        l.trim()
            .strip_prefix('[')
            .and_then(|h| h.split(']').next())
            .map(|h| h.trim_start_matches('[').trim().to_owned())
            .filter(|h| !h.is_empty())
    };
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    if let Some(table) = header(line) {
        return Some(table);
    }
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('#') {
        return None;
    }
    Some(match text[..line_start].lines().rev().find_map(header) {
        Some(table) => format!("{table}.{key}"),
        None => key.to_owned(),
    })
}

/// `text` with `reward.t_min` set to the environment's shortest duration, when the reward is
/// MOSEAC's and does not give it: the environment's `t_min` is the one owner of the value
/// (Definition 2's `R_tau = t_min / t`). `None` when there is nothing to add, or when the text
/// or its `[env]` does not parse (the caller's parse then names the fault).
fn with_reward_t_min<C: EnvSpec>(text: &str) -> Option<String> {
    let mut table: toml::Table = toml::from_str(text).ok()?;
    let env: C = table.get("env")?.clone().try_into().ok()?;
    env.validate().ok()?;
    let reward = table.get_mut("reward")?.as_table_mut()?;
    if reward.get("kind")?.as_str()? != "moseac" || reward.contains_key("t_min") {
        return None;
    }
    reward.insert("t_min".to_owned(), env.durations().min().into());
    Some(toml::to_string(&table).expect("a TOML table serialises"))
}

impl RunConfig {
    /// [`RunConfig::parse`] for the paper's kinematics task, whose `[env]` is [`EnvConfig`]; a
    /// configuration of another environment (`[env] kind`, [`crate::EnvKind`]) is an error
    /// naming `env.kind`.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        match crate::EnvKind::of_toml(text) {
            Ok(crate::EnvKind::Kinematics) => {
                let mut table: toml::Table = toml::from_str(text).map_err(ConfigError::Toml)?;
                let said = table
                    .get_mut("env")
                    .and_then(toml::Value::as_table_mut)
                    .and_then(|env| env.remove("kind"));
                // `kind = "kinematics"` says what no `kind` says.
                match said {
                    Some(_) => {
                        Self::parse(&toml::to_string(&table).expect("a TOML table serialises"))
                    }
                    None => Self::parse(text),
                }
            }
            Err(ConfigError::Toml(_)) => Self::parse(text),
            Ok(other) => Err(ConfigError::Parse {
                key: "env.kind".to_owned(),
                message: format!(
                    "{:?} is not the kinematics task: read it as a run of that environment",
                    other.name()
                ),
            }),
            Err(e) => Err(e),
        }
    }
}

impl<C: EnvSpec> RunConfig<C> {
    /// Parses and validates a complete configuration. A value of the wrong type (a negative
    /// count, a word where a number belongs) is an error naming its dotted key, as
    /// [`RunConfig::validate`]'s are.
    ///
    /// ```
    /// use baselines::{Algo, RunConfig};
    /// let text = baselines::paper_toml(Algo::Moseac).replace("max_steps = 500", "max_steps = -1");
    /// let err = RunConfig::<vts_env::EnvConfig>::parse(&text).unwrap_err().to_string();
    /// assert!(err.starts_with("env.max_steps: invalid value: integer `-1`"), "{err}");
    /// ```
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let derived = with_reward_t_min::<C>(text);
        let text = derived.as_deref().unwrap_or(text);
        let cfg: RunConfig<C> = toml::from_str(text).map_err(|e| toml_error(text, e))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every section and how they fit together; the error names the first bad key by its
    /// full dotted path (`sac.tau`, `env.t_min`, `reward.psi`), its valid range and the value
    /// given.
    ///
    /// ```
    /// use baselines::Algo;
    /// let mut cfg = baselines::paper_config(Algo::Moseac);
    /// cfg.sac.tau = 1.5;
    /// assert_eq!(cfg.validate().unwrap_err().to_string(), "sac.tau must be in (0, 1], got 1.5");
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.total_steps == 0 {
            return Err(ConfigError::TopLevel(vts_core::ConfigError::new(
                "total_steps",
                "an integer >= 1 (environment steps)",
                0,
            )));
        }
        self.env.validate().map_err(ConfigError::section("env"))?;
        self.sac.validate().map_err(ConfigError::section("sac"))?;
        self.train
            .validate()
            .map_err(ConfigError::section("train"))?;
        for (index, task) in self.train.tasks.iter().enumerate() {
            self.env.validate_task(index, task)?;
        }
        self.reward
            .validate(&self.env)
            .map_err(ConfigError::section("reward"))?;
        self.action
            .validate(&self.env)
            .map_err(ConfigError::section("action"))?;
        // relu6 is the published code's duration head: only a variable action's first output
        // is a duration it can map.
        if self.sac.first_squash == sac::FirstSquash::Relu6
            && !matches!(self.action, ActionConfig::Variable {})
        {
            return Err(ConfigError::section("sac")(vts_core::ConfigError::new(
                "first_squash",
                "\"tanh\" (\"relu6\" maps a duration: it needs action.kind = \"variable\")",
                "\"relu6\"",
            )));
        }
        Ok(())
    }

    /// The number of policy outputs for this action parameterisation.
    pub fn action_dim(&self) -> usize {
        self.action.dim_for(self.env.control_dim())
    }

    /// The observation length of the environment (11 for the kinematics task).
    pub fn env_obs_dim(&self) -> usize {
        self.env.obs_dim()
    }

    /// The same run in another environment, `env`: every other section as it is but MOSEAC's
    /// `reward.t_min`, which follows the new environment's shortest duration, and no explicit
    /// training tasks (those were the old environment's). Checked as
    /// [`RunConfig::validate`] checks.
    ///
    /// ```
    /// use baselines::Algo;
    /// let mut cfg = baselines::paper_config(Algo::Moseac);
    /// cfg.env.max_force = 50.0;
    /// let moved = cfg.clone().with_env(vts_env::EnvConfig::default()).unwrap();
    /// assert_eq!((moved.env.max_force, moved.sac, moved.reward), (100.0, cfg.sac, cfg.reward));
    /// ```
    pub fn with_env<D: EnvSpec>(self, env: D) -> Result<RunConfig<D>, ConfigError> {
        let t = self.train;
        // Its durations exist only once it is valid.
        env.validate().map_err(ConfigError::section("env"))?;
        let env_t_min = env.durations().min();
        let config = RunConfig {
            algo: self.algo,
            seed: self.seed,
            total_steps: self.total_steps,
            env,
            sac: self.sac,
            train: LoopConfig {
                random_steps: t.random_steps,
                learning_starts: t.learning_starts,
                update_every: t.update_every,
                gradient_steps: t.gradient_steps,
                normalize_obs: t.normalize_obs,
                eval_every: t.eval_every,
                eval_episodes: t.eval_episodes,
                eval_seed: t.eval_seed,
                checkpoint_every: t.checkpoint_every,
                tasks: Vec::new(),
                truncation: t.truncation,
                warmup: t.warmup,
            },
            reward: self.reward.following(env_t_min),
            action: self.action,
        };
        config.validate()?;
        Ok(config)
    }

    /// The configuration as TOML, every value written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a RunConfig serialises to TOML")
    }
}
