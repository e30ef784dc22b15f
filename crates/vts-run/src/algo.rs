//! The algorithms of the paper's Section 5, by the names a run records.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// An algorithm, as `vts train --algo` and a run's `config.toml` name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Algo {
    /// MOSEAC: the duration is an action dimension; the adaptive reward of `moseac-sched`.
    #[serde(rename = "moseac")]
    Moseac,
    /// SEAC: the duration is an action dimension; a fixed linear reward.
    #[serde(rename = "seac")]
    Seac,
    /// CTCO: options of a duration and radial-basis force profiles.
    #[serde(rename = "ctco")]
    Ctco,
    /// SAC at a fixed 20 Hz.
    #[serde(rename = "sac-20hz")]
    Sac20Hz,
    /// SAC at a fixed 60 Hz.
    #[serde(rename = "sac-60hz")]
    Sac60Hz,
}

impl Algo {
    /// Every algorithm, in the paper's order.
    pub const ALL: [Algo; 5] = [
        Algo::Moseac,
        Algo::Seac,
        Algo::Ctco,
        Algo::Sac20Hz,
        Algo::Sac60Hz,
    ];

    /// The name: `moseac`, `seac`, `ctco`, `sac-20hz` or `sac-60hz`.
    pub fn name(self) -> &'static str {
        match self {
            Algo::Moseac => "moseac",
            Algo::Seac => "seac",
            Algo::Ctco => "ctco",
            Algo::Sac20Hz => "sac-20hz",
            Algo::Sac60Hz => "sac-60hz",
        }
    }
}

impl fmt::Display for Algo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Algo {
    type Err = String;

    /// Reads a name; an unknown one is an error listing the valid ones.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Algo::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Algo::ALL.iter().map(|a| a.name()).collect();
                format!("unknown algorithm {s:?}; valid: {}", names.join(", "))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_text_and_serde() {
        for a in Algo::ALL {
            assert_eq!(a.name().parse::<Algo>(), Ok(a));
            #[derive(Serialize, Deserialize)]
            struct Row {
                algo: Algo,
            }
            let mut w = csv::Writer::from_writer(Vec::new());
            w.serialize(Row { algo: a }).unwrap();
            let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
            assert_eq!(text, format!("algo\n{}\n", a.name()));
        }
        let err = "sac".parse::<Algo>().unwrap_err();
        assert!(err.contains("sac-20hz") && err.contains("\"sac\""), "{err}");
    }
}
