use std::fmt;
use std::str::FromStr;

use moseac_sched::MoseacConfig;
use serde::{Deserialize, Serialize};
use vts_env::EnvConfig;
pub use vts_run::Algo;

/// `configs/<algo>.toml`: the `paper` preset of `algo`, every key written out.
pub fn paper_toml(algo: Algo) -> &'static str {
    match algo {
        Algo::Moseac => include_str!("../../../configs/moseac.toml"),
        Algo::Seac => include_str!("../../../configs/seac.toml"),
        Algo::Ctco => include_str!("../../../configs/ctco.toml"),
        Algo::Sac20Hz => include_str!("../../../configs/sac-20hz.toml"),
        Algo::Sac60Hz => include_str!("../../../configs/sac-60hz.toml"),
    }
}

/// The `paper` preset of `algo` as a configuration: [`Preset::Paper`]`.config(algo)`, which
/// cannot fail for the shipped files.
///
/// ```
/// use baselines::{Algo, paper_config};
/// let cfg = paper_config(Algo::Moseac);
/// assert_eq!((cfg.algo, cfg.sac.actor_lr), (Algo::Moseac, 3e-5));
/// ```
pub fn paper_config(algo: Algo) -> RunConfig {
    RunConfig::from_toml(paper_toml(algo)).expect("the shipped presets are valid")
}

/// Where a run's values come from: the paper as written, or the authors' published code as it
/// ran. A preset is a set of config switches laid over `configs/<algo>.toml` (which is the
/// `paper` preset); `docs/algorithms.md` lists every switch with both values and their sources.
///
/// ```
/// use baselines::{Algo, Preset};
/// let p: Preset = "published".parse().unwrap();
/// let cfg = p.config(Algo::Moseac).unwrap();
/// assert_eq!(cfg.sac.actor_lr, 2e-4);
/// assert_eq!(Preset::Paper.config(Algo::Moseac).unwrap(), baselines::paper_config(Algo::Moseac));
/// assert!("code".parse::<Preset>().unwrap_err().contains("published"));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's tables and definitions as written (`configs/<algo>.toml`).
    #[default]
    Paper,
    /// What the authors' code (github alpaficia/MOSEAC) ran, where it differs from the paper
    /// (`configs/published/<algo>.toml` over the paper preset).
    Published,
}

impl Preset {
    /// Both presets, the default first.
    pub const ALL: [Preset; 2] = [Preset::Paper, Preset::Published];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Published => "published",
        }
    }

    /// The switches this preset lays over `configs/<algo>.toml`, as TOML (empty for `paper`).
    pub fn overlay_toml(self, algo: Algo) -> &'static str {
        match (self, algo) {
            (Preset::Paper, _) => "",
            (Preset::Published, Algo::Moseac) => {
                include_str!("../../../configs/published/moseac.toml")
            }
            (Preset::Published, Algo::Seac) => include_str!("../../../configs/published/seac.toml"),
            (Preset::Published, Algo::Ctco) => include_str!("../../../configs/published/ctco.toml"),
            (Preset::Published, Algo::Sac20Hz) => {
                include_str!("../../../configs/published/sac-20hz.toml")
            }
            (Preset::Published, Algo::Sac60Hz) => {
                include_str!("../../../configs/published/sac-60hz.toml")
            }
        }
    }

    /// `algo`'s configuration under this preset, as a TOML table (for further layering).
    pub fn table(self, algo: Algo) -> Result<toml::Table, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(paper_toml(algo)).expect("the shipped presets are valid TOML");
        let over: toml::Table = toml::from_str(self.overlay_toml(algo))
            .map_err(|e| ConfigError(format!("preset {self}: {e}")))?;
        merge(&mut table, over, "").map_err(|e| ConfigError(format!("preset {self}: {}", e.0)))?;
        Ok(table)
    }

    /// `algo`'s full configuration under this preset.
    pub fn config(self, algo: Algo) -> Result<RunConfig, ConfigError> {
        let table = self.table(algo)?;
        RunConfig::from_toml(&toml::to_string(&table).expect("a TOML table serialises"))
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
                format!("unknown preset {s:?}; valid: {}", names.join(", "))
            })
    }
}

/// Merges the TOML table `over` into `base`, key by key; `path` is the dotted path of `base`
/// (empty at the top). A section whose `kind` changes (switching `[reward]` from `moseac` to
/// `task`, say) is replaced whole, since the old kind's keys would not belong to the new one. A key
/// `base` does not have is an error naming it and the valid keys.
pub fn merge(base: &mut toml::Table, over: toml::Table, path: &str) -> Result<(), ConfigError> {
    use toml::Value;
    for (key, value) in over {
        let full = if path.is_empty() {
            key.clone()
        } else {
            format!("{path}.{key}")
        };
        match (base.get_mut(&key), value) {
            (Some(Value::Table(b)), Value::Table(o)) => {
                if o.get("kind").is_some_and(|k| Some(k) != b.get("kind")) {
                    *b = o;
                } else {
                    merge(b, o, &full)?;
                }
            }
            (Some(slot), value) => *slot = value,
            (None, _) => {
                let known: Vec<&str> = base.keys().map(String::as_str).collect();
                let section = if path.is_empty() {
                    "the top level".to_owned()
                } else {
                    format!("[{path}]")
                };
                return Err(ConfigError(format!(
                    "unknown key `{full}` (valid keys in {section}: {})",
                    known.join(", ")
                )));
            }
        }
    }
    Ok(())
}

/// How the policy's output becomes an action.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ActionConfig {
    /// Duration and force: the policy outputs `[duration, fx, fy]`, each in `[-1, 1]`, mapped to
    /// `[t_min, t_max]` seconds and `[-max_force, max_force]` newtons (MOSEAC, SEAC).
    Variable {},
    /// Force only, held for a fixed duration (fixed-rate SAC).
    Fixed {
        /// The duration of every action, in seconds (1/20 or 1/60), within
        /// [env.t_min, env.t_max].
        duration: f64,
    },
    /// A CTCO option: a duration and `n_basis` radial-basis weights per force axis, executed as
    /// base steps of `dt` seconds.
    Ctco {
        /// Radial basis functions per force axis, at least 1.
        n_basis: usize,
        /// The base step, in seconds (the env's t_min), within [env.t_min, env.t_max].
        dt: f64,
        /// How the option's base-step rewards add up.
        #[serde(default)]
        option_reward: OptionReward,
    },
}

/// How a CTCO option's reward is made from the rewards r_i of its base steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OptionReward {
    /// `sum_i gamma^i r_i`: the discrete-time return of the option.
    #[default]
    Sum,
    /// `sum_i dt_i gamma^i r_i`, dt_i the time base step i lasted (dt, or less when a contact
    /// ends it): the CTCO authors' continuous-time integral of the reward over the option, in
    /// reward-seconds (Karimi et al., 2023). The +-500 of a goal or crash shrink with it.
    Integral,
}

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

/// The reward the learner trains on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum RewardConfig {
    /// MOSEAC's adaptive reward (Definitions 1-5).
    Moseac(MoseacConfig),
    /// SEAC's linear reward.
    Seac(SeacConfig),
    /// The environment's task reward alone.
    Task {},
}

/// The training loop's schedule (Algorithm 1 of the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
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
    /// Episodes per evaluation (deterministic policy, fixed tasks), at least 1.
    pub eval_episodes: usize,
    /// Seed of the tasks evaluations run on.
    pub eval_seed: u64,
    /// Environment steps between checkpoints, at least 1.
    pub checkpoint_every: u64,
    /// Train on these explicit tasks, drawn uniformly at each reset; empty means a fresh random
    /// task every episode (the paper's setting). Every point finite and inside the world.
    pub tasks: Vec<vts_env::Task>,
    /// What a time-limit cut stores: `bootstrap` or `terminal`.
    pub truncation: Truncation,
    /// How the warm-up's random actions are drawn: `uniform` or `published`.
    pub warmup: Warmup,
}

impl Default for LoopConfig {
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

impl LoopConfig {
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
        if self.eval_episodes == 0 {
            return Err(vts_core::ConfigError::new(
                "eval_episodes",
                "an integer >= 1",
                0,
            ));
        }
        Ok(())
    }
}

/// SEAC's linear reward (Wang and Beltrame, 2024): `w_task * R_t - w_energy - w_time * T` on
/// every step, T the commanded duration in seconds.
///
/// SEAC is sensitive to these weights; the defaults (MOSEAC's initial alpha_eps for the energy
/// weight, the published SEAC code's time gain) are not tuned for this environment.
///
/// ```
/// use baselines::SeacConfig;
/// use vts_core::{RewardParts, RewardScheme};
/// let r = SeacConfig::default();
/// let p = RewardParts { task_reward: 0.3, duration: 0.5, elapsed: 0.5, terminal: false };
/// assert!((r.reward(&p) - (0.3 - 0.1 - 0.5)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeacConfig {
    /// Weight of the task reward (dimensionless).
    pub w_task: f64,
    /// Penalty per action (the energy cost), in reward units.
    pub w_energy: f64,
    /// Penalty per second of commanded duration, in reward units per second.
    pub w_time: f64,
}

impl Default for SeacConfig {
    fn default() -> Self {
        Self {
            w_task: 1.0,
            w_energy: 0.1,
            w_time: 1.0,
        }
    }
}

impl SeacConfig {
    /// Checks the weights as a reward: the task reward weighted up, the two costs taken away.
    /// A non-positive `w_task` leaves nothing to learn or inverts the task, and a negative cost
    /// pays the agent for more or longer actions, the opposite of what SEAC's penalties are for
    /// (Wang and Beltrame, 2024). The error names the key relative to `[reward]`.
    pub fn validate(&self) -> Result<(), vts_core::ConfigError> {
        use vts_core::ConfigError as E;
        if !(self.w_task.is_finite() && self.w_task > 0.0) {
            return Err(E::new("w_task", "a finite number > 0", self.w_task));
        }
        for (key, v) in [("w_energy", self.w_energy), ("w_time", self.w_time)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(E::new(key, "a finite number >= 0", v));
            }
        }
        Ok(())
    }
}

impl ActionConfig {
    /// Checks the parameterisation against the environment `env` it acts in; the error names the
    /// key relative to `[action]`.
    pub fn validate(&self, env: &EnvConfig) -> Result<(), vts_core::ConfigError> {
        let within = |key: &'static str, d: f64| {
            if d.is_finite() && d >= env.t_min && d <= env.t_max {
                Ok(())
            } else {
                Err(vts_core::ConfigError::new(
                    key,
                    &format!(
                        "in [env.t_min, env.t_max] = [{}, {}] seconds",
                        env.t_min, env.t_max
                    ),
                    d,
                ))
            }
        };
        match *self {
            ActionConfig::Variable {} => Ok(()),
            ActionConfig::Fixed { duration } => within("duration", duration),
            ActionConfig::Ctco { n_basis, dt, .. } => {
                if n_basis == 0 {
                    return Err(vts_core::ConfigError::new("n_basis", "an integer >= 1", 0));
                }
                within("dt", dt)
            }
        }
    }
}

/// Everything one training run needs: `configs/<algo>.toml` holds one of these in full.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The algorithm this configuration is a preset of (names the run).
    pub algo: Algo,
    /// Seeds the learner, the exploration, the replay sampling and the training tasks.
    pub seed: u64,
    /// Environment steps (decisions) to train for, at least 1.
    pub total_steps: u64,
    /// The environment.
    pub env: EnvConfig,
    /// The learner.
    pub sac: sac::SacConfig,
    /// The training loop.
    #[serde(default)]
    pub train: LoopConfig,
    /// The reward.
    pub reward: RewardConfig,
    /// The action parameterisation.
    pub action: ActionConfig,
}

/// A configuration that cannot run; the message names the key and what would be valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// A TOML error as one line naming the dotted key of the value at fault (`sac.batch_size:
/// invalid value: integer `-1`, expected an integer >= 0`). The text is often not the user's
/// (`vts train` writes the merged layers out again), so its line numbers would mislead.
fn toml_error(text: &str, e: &toml::de::Error) -> ConfigError {
    let message = e
        .message()
        .trim()
        .replace("expected usize", "expected an integer >= 0")
        .replace("expected u64", "expected an integer >= 0")
        .replace("expected u32", "expected an integer in [0, 4294967295]")
        .replace("expected f64", "expected a number");
    match e.span().and_then(|span| key_at(text, span.start)) {
        Some(key) => ConfigError(format!("{key}: {message}")),
        None => ConfigError(e.to_string()),
    }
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

impl RunConfig {
    /// Parses and validates a complete configuration. A value of the wrong type (a negative
    /// count, a word where a number belongs) is an error naming its dotted key, as
    /// [`RunConfig::validate`]'s are.
    ///
    /// ```
    /// use baselines::{Algo, RunConfig};
    /// let text = baselines::paper_toml(Algo::Moseac).replace("max_steps = 500", "max_steps = -1");
    /// let err = RunConfig::from_toml(&text).unwrap_err().0;
    /// assert!(err.starts_with("env.max_steps: invalid value: integer `-1`"), "{err}");
    /// ```
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let cfg: RunConfig = toml::from_str(text).map_err(|e| toml_error(text, &e))?;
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
    /// assert_eq!(cfg.validate().unwrap_err().0, "sac.tau must be in (0, 1], got 1.5");
    /// ```
    pub fn validate(&self) -> Result<(), ConfigError> {
        let err = |s: String| Err(ConfigError(s));
        if self.total_steps == 0 {
            return err("total_steps must be an integer >= 1 (environment steps), got 0".into());
        }
        self.env
            .validate()
            .map_err(|e| ConfigError(e.in_section("env")))?;
        self.sac
            .validate()
            .map_err(|e| ConfigError(e.in_section("sac")))?;
        self.train
            .validate()
            .map_err(|e| ConfigError(e.in_section("train")))?;
        for (i, task) in self.train.tasks.iter().enumerate() {
            task.validate(&self.env)
                .map_err(|e| ConfigError(format!("train.tasks[{i}]: {e}")))?;
        }
        match self.reward {
            RewardConfig::Moseac(m) => {
                m.validate()
                    .map_err(|e| ConfigError(e.in_section("reward")))?;
                if m.t_min != self.env.t_min {
                    return err(format!(
                        "reward.t_min must be equal to env.t_min ({}) seconds, got {}",
                        self.env.t_min, m.t_min
                    ));
                }
            }
            RewardConfig::Seac(s) => {
                s.validate()
                    .map_err(|e| ConfigError(e.in_section("reward")))?;
            }
            RewardConfig::Task {} => {}
        }
        self.action
            .validate(&self.env)
            .map_err(|e| ConfigError(e.in_section("action")))
    }

    /// The number of policy outputs for this action parameterisation.
    pub fn action_dim(&self) -> usize {
        match self.action {
            ActionConfig::Variable {} => 3,
            ActionConfig::Fixed { .. } => 2,
            ActionConfig::Ctco { n_basis, .. } => 1 + 2 * n_basis,
        }
    }

    /// The configuration as TOML, every value written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a RunConfig serialises to TOML")
    }
}
