//! The environments the command line trains on, selected by `[env] kind`
//! ([`baselines::EnvKind`]): what `vts` needs of each beside [`baselines::EnvSpec`].

use std::path::Path;

use anyhow::Result;
use baselines::{Algo, EnvKind, EnvSpec, PendulumSection, Preset, RunConfig, TaskOf};
use toml::Value;
use vts_env::EnvConfig;

/// An environment `vts train` runs: how a new run's configuration is resolved, and what the step
/// log writes of an episode's task.
pub trait CliEnv: EnvSpec {
    /// Its `[env] kind`.
    const KIND: EnvKind;

    /// A new run's configuration: the shipped file of `algo`, a preset, `--config`, `--set` and
    /// the flags' own keys (`extra`).
    fn resolve(
        algo: Algo,
        preset: Preset,
        file: Option<&Path>,
        sets: &[String],
        extra: &[(&str, Value)],
    ) -> Result<RunConfig<Self>>;

    /// The step log's task columns (`agent_x` .. `obstacle_y`), where it has them.
    fn step_log_task(task: &TaskOf<Self>) -> Option<[f64; 6]>;
}

impl CliEnv for EnvConfig {
    const KIND: EnvKind = EnvKind::Kinematics;

    fn resolve(
        algo: Algo,
        preset: Preset,
        file: Option<&Path>,
        sets: &[String],
        extra: &[(&str, Value)],
    ) -> Result<RunConfig> {
        crate::overrides::resolve(algo, preset, file, sets, extra)
    }

    fn step_log_task(t: &vts_env::Task) -> Option<[f64; 6]> {
        Some([
            t.agent[0],
            t.agent[1],
            t.goal[0],
            t.goal[1],
            t.obstacle[0],
            t.obstacle[1],
        ])
    }
}

impl CliEnv for PendulumSection {
    const KIND: EnvKind = EnvKind::Pendulum;

    fn resolve(
        algo: Algo,
        preset: Preset,
        file: Option<&Path>,
        sets: &[String],
        extra: &[(&str, Value)],
    ) -> Result<RunConfig<Self>> {
        crate::overrides::resolve_pendulum(algo, preset, file, sets, extra)
    }

    fn step_log_task(_: &vts_pendulum::PendulumState) -> Option<[f64; 6]> {
        None
    }
}

/// The environment of the run in `dir`, from its `config.toml` (a run without one is taken for
/// the kinematics task's, whose loading then says what is missing).
pub fn kind_of_run(dir: &Path) -> Result<EnvKind, baselines::ConfigError> {
    match std::fs::read_to_string(dir.join(vts_run::files::CONFIG)) {
        Ok(text) => EnvKind::of_toml(&text),
        Err(_) => Ok(EnvKind::Kinematics),
    }
}

/// Parses `--env-kind`, naming the valid kinds on a bad one.
pub fn parse_kind(s: &str) -> Result<EnvKind, String> {
    EnvKind::from_name(s).map_err(|e| e.to_string())
}
