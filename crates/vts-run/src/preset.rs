//! Where a run's values come from, by the names `vts train --preset` and a matrix's
//! `experiments.json` record.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// Where a run's values come from: the paper as written, or the authors' published code as it
/// ran. What each preset sets is the `baselines` crate's (`configs/<algo>.toml` and
/// `configs/published/<algo>.toml`); this is only the name.
///
/// ```
/// use vts_run::Preset;
/// assert_eq!("published".parse::<Preset>(), Ok(Preset::Published));
/// assert_eq!(Preset::default().to_string(), "paper");
/// assert!("code".parse::<Preset>().unwrap_err().contains("paper, published"));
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

    /// The name: `paper` or `published`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::Published => "published",
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;

    /// Reads a name; an unknown one is an error listing the valid ones.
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
