//! [`ConfigError`]: why a run's configuration cannot run, whichever section or layer found it.

use vts_env::TaskError;

/// A configuration that cannot run. Every message is one line that names the key at fault by
/// its full dotted path (`sac.tau`, `reward.t_min`, `train.tasks[0]`) and says what would be
/// valid, so that a user can fix the file without reading code.
///
/// A section's own check (`EnvConfig::validate`, `SacConfig::validate`, ...) reports its key
/// relative to the section as a [`vts_core::ConfigError`]; [`ConfigError::Section`] adds the
/// section's name. The error inside a variant is part of its message rather than its
/// [`source`](std::error::Error::source), so that a caller printing the chain of causes (`{:#}`
/// of `anyhow`) does not say it twice.
///
/// ```
/// use baselines::ConfigError;
/// let psi = vts_core::ConfigError::new("psi", "a finite number >= 0", -1);
/// let e = ConfigError::Section { section: "reward", error: psi };
/// assert_eq!(e.to_string(), "reward.psi must be a finite number >= 0, got -1");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A key of a section out of its range, as the section's own check found it.
    #[error("{section}.{error}")]
    Section {
        /// The section, as spelt in TOML (`env`, `sac`, `train`, `reward`, `action`).
        section: &'static str,
        /// The error, its key relative to the section.
        error: vts_core::ConfigError,
    },
    /// A top-level key out of its range (`total_steps`).
    #[error("{0}")]
    TopLevel(vts_core::ConfigError),
    /// An explicit training task (`train.tasks`) that is not finite and inside the world.
    #[error("train.tasks[{index}]: {error}")]
    Task {
        /// Its position in the list, from 0.
        index: usize,
        /// What is wrong with it.
        error: TaskError,
    },
    /// An explicit training task (`train.tasks`) that the environment cannot start, in its
    /// [`EnvSpec::validate_task`](crate::EnvSpec::validate_task)'s words.
    #[error("train.tasks[{index}]: {message}")]
    InvalidTask {
        /// Its position in the list, from 0.
        index: usize,
        /// What is wrong with it, and what would be valid.
        message: String,
    },
    /// A value the TOML parser refused (a negative count, a word where a number belongs, a
    /// missing or unknown key), at the dotted key of the value at fault.
    #[error("{key}: {message}")]
    Parse {
        /// The dotted key (`env.max_steps`, `reward.form` for an unknown variant of a tagged
        /// section's key, which serde reports at the section's header), or the section when
        /// no key of it can be named.
        key: String,
        /// The parser's message, its type names in words (`expected an integer >= 0`).
        message: String,
    },
    /// TOML the parser refused where no key can be named (a syntax error), in the parser's
    /// words.
    #[error(transparent)]
    Toml(toml::de::Error),
    /// A key that a layer (a preset, `--config`, `--set`) sets but the table under it does not
    /// have.
    #[error("unknown key `{key}` (valid keys in {}: {})", table_name(.table), .valid.join(", "))]
    UnknownKey {
        /// The key's full dotted path.
        key: String,
        /// The dotted path of the table it was looked for in, empty for the top level.
        table: String,
        /// The keys that table has.
        valid: Vec<String>,
    },
    /// A preset whose switches do not apply to the configuration they are laid over.
    #[error("preset {preset}: {error}")]
    Preset {
        /// The preset's name.
        preset: &'static str,
        /// Why its switches do not apply.
        error: Box<ConfigError>,
    },
}

impl ConfigError {
    /// Wraps a section's error with the section's name, for `map_err`:
    /// `env.validate().map_err(ConfigError::section("env"))`.
    pub fn section(section: &'static str) -> impl FnOnce(vts_core::ConfigError) -> Self {
        move |error| Self::Section { section, error }
    }
}

/// A table's dotted path as a message names it: `[sac]`, or `the top level`.
fn table_name(path: &str) -> String {
    if path.is_empty() {
        "the top level".to_owned()
    } else {
        format!("[{path}]")
    }
}
