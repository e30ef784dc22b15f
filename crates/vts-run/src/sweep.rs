//! A sweep's grid (`cargo xtask experiments --sweep KEY=V1,V2,...`): its axes as the manifest
//! records them, its points, and the folder each point's runs live in.
//!
//! Each `--sweep` flag is one [`Axis`] (a dotted key `vts train --set` accepts, and its values);
//! several flags make the [`grid`] of every combination, in the order given. A point's runs live
//! in `sweep/<key>=<value>__.../runs/<algo>__seed<k>/` ([`point_dir`]), and each passes the
//! point's values to `vts train` as `--set key=value`, after the profile's own, so a sweep may
//! also move a value the profile sets. The runner plans and starts the runs; the report reads
//! them back through the same layout.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One swept key and its values.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Axis {
    /// The dotted config key, as `vts train --set` takes it (`reward.psi`).
    pub key: String,
    /// Its values, as typed (`1e-4`), in order.
    pub values: Vec<String>,
}

impl FromStr for Axis {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let example = "e.g. --sweep reward.psi=1e-4,1e-3,1e-2";
        let Some((key, values)) = s.split_once('=') else {
            return Err(format!("expected KEY=V1,V2,..., {example}"));
        };
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("{key:?} is not a dotted config key, {example}"));
        }
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_owned()).collect();
        if values.iter().any(String::is_empty) {
            return Err(format!("{key}: an empty value in {s:?}, {example}"));
        }
        // A value names a folder, so it keeps to the characters of a number or a word.
        if let Some(bad) = values.iter().find(|v| {
            !v.chars()
                .all(|c| c.is_ascii_alphanumeric() || "._+-".contains(c))
        }) {
            return Err(format!(
                "{key}: the value {bad:?} has a character other than letters, digits and . _ + - \
                 (each value names the runs' folders)"
            ));
        }
        for (i, v) in values.iter().enumerate() {
            if values[..i].contains(v) {
                return Err(format!("{key}: the value {v} is given twice"));
            }
        }
        Ok(Self {
            key: key.to_owned(),
            values,
        })
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.values.join(","))
    }
}

/// One point of the grid: a value for every axis. The plain matrix is the empty point.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Point {
    /// (key, value) for each axis, in the axes' order.
    pub sets: Vec<(String, String)>,
}

impl Point {
    /// `reward.psi=1e-3, sac.actor_lr=2e-4`, or "" for the plain matrix.
    pub fn label(&self) -> String {
        self.sets
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// What the point adds to a run's folder name: `__reward.psi=1e-3` per axis.
    pub fn suffix(&self) -> String {
        self.sets
            .iter()
            .map(|(k, v)| format!("__{k}={v}"))
            .collect()
    }
}

/// The folder, under the output folder, that holds the `runs/` of a point: the output folder
/// itself for the plain matrix, `sweep/<key>=<value>__...` for a sweep's point.
pub fn point_dir(out: &Path, point: &Point) -> PathBuf {
    if point.sets.is_empty() {
        out.to_owned()
    } else {
        out.join("sweep").join(&point.suffix()[2..])
    }
}

/// Checks that no key is swept twice; the error names the key.
pub fn validate(axes: &[Axis]) -> Result<(), String> {
    for (i, a) in axes.iter().enumerate() {
        if axes[..i].iter().any(|b| b.key == a.key) {
            return Err(format!(
                "--sweep {}: the key is swept twice; give all its values in one --sweep",
                a.key
            ));
        }
    }
    Ok(())
}

/// Every point of the grid, the first axis varying slowest; one empty point without axes.
pub fn grid(axes: &[Axis]) -> Vec<Point> {
    let mut points = vec![Point::default()];
    for axis in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                axis.values.iter().map(move |v| {
                    let mut sets = p.sets.clone();
                    sets.push((axis.key.clone(), v.clone()));
                    Point { sets }
                })
            })
            .collect();
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_parses_and_prints_back() {
        let a: Axis = "reward.psi=1e-4, 1e-3,1e-2".parse().unwrap();
        assert_eq!(a.key, "reward.psi");
        assert_eq!(a.values, ["1e-4", "1e-3", "1e-2"]);
        assert_eq!(a.to_string(), "reward.psi=1e-4,1e-3,1e-2");
    }

    #[test]
    fn bad_axes_are_refused_saying_why() {
        for (text, says) in [
            ("reward.psi", "expected KEY=V1,V2"),
            ("=1,2", "not a dotted config key"),
            ("reward..psi=1", "not a dotted config key"),
            ("reward.psi=1,,2", "an empty value"),
            ("reward.psi=", "an empty value"),
            ("sac.hidden=[64 64]", "has a character other than"),
            ("env.surface=../x", "has a character other than"),
            ("reward.psi=1,2,1", "the value 1 is given twice"),
        ] {
            let err = text.parse::<Axis>().expect_err(text);
            assert!(err.contains(says), "{text}: {err}");
        }
        let twice = [
            "reward.psi=1".parse().unwrap(),
            "reward.psi=2".parse().unwrap(),
        ];
        let err = validate(&twice).unwrap_err();
        assert!(err.contains("swept twice"), "{err}");
    }

    #[test]
    fn the_grid_is_every_combination_first_axis_slowest() {
        assert_eq!(grid(&[]), [Point::default()]);
        let axes: Vec<Axis> = ["reward.psi=1e-3,1e-2", "sac.actor_lr=2e-4,3e-5,1e-3"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        let points = grid(&axes);
        assert_eq!(points.len(), 6);
        assert_eq!(points[0].label(), "reward.psi=1e-3, sac.actor_lr=2e-4");
        assert_eq!(points[2].label(), "reward.psi=1e-3, sac.actor_lr=1e-3");
        assert_eq!(points[3].label(), "reward.psi=1e-2, sac.actor_lr=2e-4");
        assert_eq!(points[5].suffix(), "__reward.psi=1e-2__sac.actor_lr=1e-3");
        let mut labels: Vec<String> = points.iter().map(Point::label).collect();
        labels.dedup();
        assert_eq!(labels.len(), 6);
    }
}
