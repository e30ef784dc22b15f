//! Where a run's values come from: the shipped `configs/<algo>.toml` ([`paper_toml`]), the
//! [`Preset`]s laid over them, and [`merge`], which lays one TOML layer over another.

use crate::error::ConfigError;
use crate::run::{Algo, RunConfig};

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

/// `configs/pendulum/<algo>.toml`: `algo` on Gymnasium's Pendulum-v1 (`[env] kind =
/// "pendulum"`), for MOSEAC, SEAC and SAC at 20 Hz (Pendulum's own rate); `None` for the others.
///
/// ```
/// use baselines::{Algo, PendulumSection, RunConfig};
/// let text = baselines::pendulum_toml(Algo::Moseac).unwrap();
/// assert_eq!(RunConfig::<PendulumSection>::parse(text).unwrap().env.0.max_torque, 2.0);
/// assert!(baselines::pendulum_toml(Algo::Ctco).is_none());
/// ```
pub fn pendulum_toml(algo: Algo) -> Option<&'static str> {
    match algo {
        Algo::Moseac => Some(include_str!("../../../configs/pendulum/moseac.toml")),
        Algo::Seac => Some(include_str!("../../../configs/pendulum/seac.toml")),
        Algo::Sac20Hz => Some(include_str!("../../../configs/pendulum/sac-20hz.toml")),
        Algo::Ctco | Algo::Sac60Hz => None,
    }
}

/// The `paper` preset of `algo` as a configuration: `Preset::Paper.config(algo)`, which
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

pub use vts_run::Preset;

/// What a [`Preset`] sets: the switches it lays over `configs/<algo>.toml` (which is the `paper`
/// preset), and an algorithm's whole configuration under it. `docs/algorithms.md` lists every
/// switch with both values and their sources.
///
/// ```
/// use baselines::{Algo, Preset, PresetConfig};
/// let p: Preset = "published".parse().unwrap();
/// let cfg = p.config(Algo::Moseac).unwrap();
/// assert_eq!(cfg.sac.actor_lr, 2e-4);
/// assert_eq!(Preset::Paper.config(Algo::Moseac).unwrap(), baselines::paper_config(Algo::Moseac));
/// ```
pub trait PresetConfig {
    /// The switches this preset lays over `configs/<algo>.toml`, as TOML (empty for `paper`).
    fn overlay_toml(self, algo: Algo) -> &'static str;
    /// `algo`'s configuration under this preset, as a TOML table (for further layering).
    fn table(self, algo: Algo) -> Result<toml::Table, ConfigError>;
    /// `algo`'s full configuration under this preset.
    fn config(self, algo: Algo) -> Result<RunConfig, ConfigError>;
}

impl PresetConfig for Preset {
    fn overlay_toml(self, algo: Algo) -> &'static str {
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

    fn table(self, algo: Algo) -> Result<toml::Table, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(paper_toml(algo)).expect("the shipped presets are valid TOML");
        let in_preset = |error| ConfigError::Preset {
            preset: self.name(),
            error: Box::new(error),
        };
        let over: toml::Table =
            toml::from_str(self.overlay_toml(algo)).map_err(|e| in_preset(ConfigError::Toml(e)))?;
        merge(&mut table, over, "").map_err(in_preset)?;
        Ok(table)
    }

    fn config(self, algo: Algo) -> Result<RunConfig, ConfigError> {
        let table = self.table(algo)?;
        RunConfig::from_toml(&toml::to_string(&table).expect("a TOML table serialises"))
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
                // A section that changes its kind (an internally tagged enum, `kind = "..."`),
                // or a one-key table that names another variant (an externally tagged enum:
                // `check_every = { episodes = 10 }` over `{ env_steps = 50 }`, `entropy =
                // { fixed = { alpha = 0.1 } }` over `{ auto = {...} }`), is replaced whole. A
                // section holding only its `kind` is not a variant: a key added to it stays an
                // unknown key.
                let other_kind = o.get("kind").is_some_and(|k| Some(k) != b.get("kind"));
                let other_variant = b.len() == 1
                    && o.len() == 1
                    && !b.contains_key("kind")
                    && b.keys().next() != o.keys().next();
                if other_kind || other_variant {
                    *b = o;
                } else {
                    merge(b, o, &full)?;
                }
            }
            (Some(slot), value) => *slot = value,
            (None, _) if full == "reward.t_min" => {
                return Err(ConfigError::Parse {
                    key: full,
                    message: "is not a key of its own: MOSEAC's t_min (R_tau = t_min / t) is the \
                              environment's shortest duration, env.t_min; set that instead"
                        .to_owned(),
                });
            }
            (None, _) => {
                return Err(ConfigError::UnknownKey {
                    key: full,
                    table: path.to_owned(),
                    valid: base.keys().cloned().collect(),
                });
            }
        }
    }
    Ok(())
}
