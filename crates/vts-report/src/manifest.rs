//! What a matrix ran: the manifest `experiments.json` ([`Manifest`]), its [`Profile`] and
//! [`Preset`], the evaluation protocol every matrix shares, and where it ran (commit, machine).
//!
//! `cargo xtask experiments` writes the manifest and the report reads it, so both take its
//! format from here; what a profile sets for `vts train` (its budget) belongs to the runner.

use std::fmt;
use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use vts_run::sweep::Axis;

/// The name of the file, in the output folder, that records what `experiments` ran.
pub const MANIFEST: &str = "experiments.json";

/// The seed of the evaluation tasks; the same seed gives every algorithm the same tasks.
pub use vts_run::protocol::EVAL_SEED;

/// The one task every algorithm's example trajectory is drawn on: agent at (-0.6, -0.6), goal at
/// (0.6, 0.5), obstacle at the origin, so the straight line to the goal grazes the obstacle.
pub const ROLLOUT_TASK: &str = "-0.6,-0.6,0.6,0.5,0.0,0.0";

/// The budget of a matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// A smoke-scale run: the whole matrix, evaluation and report in about six minutes on two
    /// cores; it cannot reproduce the paper's numbers.
    Quick,
    /// A tenth of the paper's budget (3e5 environment steps per run).
    Short,
    /// The paper's budget (3e6 environment steps per run) at the published learning rates, with
    /// which MOSEAC and SEAC converge: the five runs take 12 to 31 hours on two cores, resumable.
    Converge,
    /// The paper's budget (3e6 environment steps per run) with the configs as they are.
    Paper,
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Profile::Quick => "quick",
            Profile::Short => "short",
            Profile::Converge => "converge",
            Profile::Paper => "paper",
        })
    }
}

/// Where the runs' values come from, as `vts train --preset` names it.
pub use vts_run::Preset;

/// One value a profile sets, as printed at the start and written into the report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Setting {
    /// The name: a `vts train` flag such as `--steps`, a dotted config key passed with `--set`,
    /// or an evaluation parameter.
    pub key: String,
    /// The value, as passed on the command line.
    pub value: String,
    /// Why the profile sets it, in a few words.
    pub note: String,
}

/// What `experiments` ran, saved as `<out>/experiments.json` for the report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// The profile's name.
    pub profile: Profile,
    /// The configuration preset every run started from (`vts train --preset`); absent in
    /// manifests older than presets, which ran the paper's.
    #[serde(default)]
    pub preset: Preset,
    /// Every value the profile sets.
    pub settings: Vec<Setting>,
    /// The algorithms, as `vts` names them.
    pub algos: Vec<String>,
    /// Seeds per algorithm.
    pub seeds: u32,
    /// Runs at a time.
    pub jobs: u64,
    /// The commit of the workspace when the matrix started.
    pub commit: String,
    /// The machine the matrix ran on.
    pub machine: String,
    /// When the matrix started, in seconds since the Unix epoch.
    pub started_unix_s: u64,
    /// The wall-clock time of the whole matrix in seconds, once it has ended.
    pub wall_time_s: Option<f64>,
    /// Whether this folder was prepared for a scheduler (`--emit slurm`) rather than run here.
    pub emitted: bool,
    /// The swept keys and their values (`--sweep`); empty for the plain matrix.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sweep: Vec<Axis>,
}

impl Manifest {
    /// Reads `<dir>/experiments.json`, if there is one.
    pub fn load(dir: &Path) -> Result<Option<Manifest>> {
        let path = dir.join(MANIFEST);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let m = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a manifest (it only describes the matrix: move it aside and run \
                 again; the run folders under {} keep their own config.toml and checkpoints)",
                path.display(),
                dir.display()
            )
        })?;
        Ok(Some(m))
    }

    /// Writes `<dir>/experiments.json`, through a temporary file renamed into place
    /// ([`vts_run::write_atomically`]), so that a crash leaves the old manifest or the new one.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST);
        // The error names the path.
        Ok(vts_run::write_atomically(
            &path,
            &(serde_json::to_string_pretty(self)? + "\n"),
        )?)
    }
}

/// The workspace's commit, marked when the working tree has uncommitted changes.
pub fn commit(root: &Path) -> String {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    match git(&["rev-parse", "HEAD"]) {
        Some(head) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{head} (with uncommitted changes)")
            } else {
                head
            }
        }
        None => "unknown (not a git checkout, or no commit yet)".into(),
    }
}

/// The machine in a few words: CPU model, logical cores and memory.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_owned())
        })
        .unwrap_or_else(|| format!("unknown CPU ({})", std::env::consts::ARCH));
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemTotal:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
    });
    match mem {
        Some(kib) => format!(
            "{cpu}, {cores} cores, {:.0} GiB memory",
            kib / 1024.0 / 1024.0
        ),
        None => format!("{cpu}, {cores} cores"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(profile: Profile, preset: Preset) -> Manifest {
        Manifest {
            profile,
            preset,
            settings: vec![Setting {
                key: "--steps".into(),
                value: "12000".into(),
                note: "smoke scale".into(),
            }],
            algos: vec!["moseac".into(), "seac".into()],
            seeds: 2,
            jobs: 2,
            commit: "abc".into(),
            machine: "a machine".into(),
            started_unix_s: 7,
            wall_time_s: Some(12.5),
            emitted: false,
            sweep: Vec::new(),
        }
    }

    #[test]
    fn a_saved_manifest_loads_back_and_a_missing_one_is_none() {
        let dir = std::env::temp_dir().join(format!("vts-report-manifest-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert!(Manifest::load(&dir).unwrap().is_none());
        manifest(Profile::Converge, Preset::Published)
            .save(&dir)
            .unwrap();
        let back = Manifest::load(&dir).unwrap().unwrap();
        assert_eq!(
            (back.profile, back.preset, back.seeds, back.wall_time_s),
            (Profile::Converge, Preset::Published, 2, Some(12.5))
        );
        assert_eq!(back.settings[0].value, "12000");
        let text = std::fs::read_to_string(dir.join(MANIFEST)).unwrap();
        assert!(text.contains("\"profile\": \"converge\""), "{text}");
        std::fs::write(dir.join(MANIFEST), "{").unwrap();
        let err = format!("{:#}", Manifest::load(&dir).unwrap_err());
        assert!(err.contains("is not a manifest"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn manifests_older_than_presets_read_as_the_papers() {
        let mut v = serde_json::to_value(manifest(Profile::Quick, Preset::Published)).unwrap();
        v.as_object_mut().unwrap().remove("preset");
        let m: Manifest = serde_json::from_value(v).unwrap();
        assert_eq!(m.preset, Preset::Paper);
    }

    #[test]
    fn names_are_the_lowercase_words_of_the_command_line() {
        let names: Vec<String> = [
            Profile::Quick,
            Profile::Short,
            Profile::Converge,
            Profile::Paper,
        ]
        .iter()
        .map(|p| {
            let json = serde_json::to_string(p).unwrap();
            assert_eq!(json, format!("\"{p}\""));
            p.to_string()
        })
        .collect();
        assert_eq!(names, ["quick", "short", "converge", "paper"]);
        assert_eq!(Preset::Published.to_string(), "published");
    }
}
