//! The shipped policies: trained policy files committed with their evaluation, which the main
//! job evaluates again on the user's machine before it trains anything, so that its report
//! opens with the paper's comparison from converged policies and a reproducibility check.
//!
//! A folder of shipped policies holds, per training run, `<name>.safetensors` (`vts export`) and
//! `<name>.eval.csv` (what `vts eval --policy <name>.safetensors` wrote when it was shipped),
//! where the name is the algorithm for seed 0 (`moseac`) and the run's name for another seed
//! (`moseac__seed1`); the seed itself is read from the run configuration the file carries, and
//! an algorithm's seeds pool as in a results folder. `cargo xtask experiments` evaluates each
//! file again into `<out>/shipped/<name>.eval.csv`, copies the committed evaluation beside it
//! as `<name>.committed.eval.csv`, and records what
//! it did in `<out>/shipped/shipped.json` ([`ShippedManifest`], whose format this module
//! owns). [`load`] reads that folder back for the report, so `cargo xtask report` rebuilds the
//! section from the results folder alone.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use vts_run::{EvalRow, Status, read_eval};

use crate::comparison::Comparisons;
use crate::evaluation::{EvalSummary, SolvedByAll, eval_summaries, solved_by_all, solved_by_most};
use crate::markdown::f3;
use crate::runs::{Run, algo_rank, by_algo};

/// The folder of a results folder that holds the shipped policies' evaluation.
pub const SHIPPED: &str = "shipped";
/// The record of that evaluation, in [`SHIPPED`].
pub const SHIPPED_MANIFEST: &str = "shipped.json";

/// What `cargo xtask experiments` evaluated of a folder of shipped policies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShippedManifest {
    /// The folder of policy files, as the user named it (relative to the workspace when it is
    /// inside it).
    pub source: String,
    /// The evaluation tasks per policy.
    pub tasks: u32,
    /// The seed of the evaluation tasks.
    pub seed: u64,
    /// The policies evaluated, by file name.
    pub policies: Vec<ShippedPolicy>,
    /// The files that could not be read or evaluated, with why.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<ShippedFailure>,
}

/// A shipped file that could not be evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShippedFailure {
    /// The file's name in the source folder.
    pub file: String,
    /// Why, as the error said it.
    pub error: String,
}

/// One shipped policy file and where its evaluations are.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShippedPolicy {
    /// The policy file's name in the source folder.
    pub file: String,
    /// The algorithm that trained it, from the file's metadata.
    pub algorithm: String,
    /// The environment step of the checkpoint it was exported from, from the file's metadata.
    pub env_step: u64,
    /// The seed of the run that trained it, from the run configuration the file carries (0 in a
    /// record that names none: every policy shipped before seeds were recorded is of seed 0).
    #[serde(default)]
    pub seed: u64,
    /// The commit of the `vts` that exported it, if the file records one.
    pub commit: Option<String>,
    /// The fresh evaluation's file name in [`SHIPPED`].
    pub eval: String,
    /// The committed evaluation's copy in [`SHIPPED`], if the source folder had one.
    pub committed_eval: Option<String>,
}

impl ShippedManifest {
    /// Reads `<dir>/shipped/shipped.json`, if there is one.
    pub fn load(dir: &Path) -> Result<Option<ShippedManifest>> {
        let path = dir.join(SHIPPED).join(SHIPPED_MANIFEST);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let m = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a record of shipped policies", path.display()))?;
        Ok(Some(m))
    }

    /// Writes `<dir>/shipped/shipped.json`, making the folder if needed.
    pub fn save(&self, dir: &Path) -> Result<()> {
        let folder = dir.join(SHIPPED);
        std::fs::create_dir_all(&folder)
            .with_context(|| format!("cannot create {}", folder.display()))?;
        let path = folder.join(SHIPPED_MANIFEST);
        std::fs::write(&path, serde_json::to_string_pretty(self)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// How a fresh evaluation of a policy compares with the committed one, task by task.
#[derive(Debug, Clone, PartialEq)]
pub struct Reproduction {
    /// The tasks of the committed evaluation.
    pub tasks: usize,
    /// The tasks whose fresh row equals the committed one in every column.
    pub equal: usize,
    /// The first task that differs, and how, as a clause.
    pub first_difference: Option<String>,
}

impl Reproduction {
    /// Whether the fresh evaluation is the committed one, row for row.
    pub fn holds(&self) -> bool {
        self.first_difference.is_none()
    }

    /// The outcome as a sentence about `what` (a policy's name).
    pub fn sentence(&self, what: &str) -> String {
        match &self.first_difference {
            None => format!(
                "{what}: reproduced, the same result as the committed evaluation on all {} tasks.",
                self.tasks
            ),
            Some(why) => format!(
                "{what}: NOT REPRODUCED: {} of the committed evaluation's {} tasks came out the \
                 same; first difference: {why}.",
                self.equal, self.tasks
            ),
        }
    }
}

/// Compares a fresh evaluation with the committed one: each committed task's row must come
/// out again, in every column, and no other task may appear.
pub fn reproduction(fresh: &[EvalRow], committed: &[EvalRow]) -> Reproduction {
    let by_task: BTreeMap<u64, &EvalRow> = fresh.iter().map(|r| (r.task_id, r)).collect();
    let mut equal = 0;
    let mut first_difference = None;
    for want in committed {
        match by_task.get(&want.task_id) {
            Some(got) if *got == want => equal += 1,
            Some(got) => {
                first_difference.get_or_insert_with(|| {
                    format!(
                        "task {}: success {} energy {} time {} s, committed success {} energy {} \
                         time {} s",
                        want.task_id,
                        u8::from(got.success),
                        got.energy,
                        got.time_s,
                        u8::from(want.success),
                        want.energy,
                        want.time_s
                    )
                });
            }
            None => {
                first_difference
                    .get_or_insert_with(|| format!("task {} was not evaluated", want.task_id));
            }
        }
    }
    if first_difference.is_none() && fresh.len() != committed.len() {
        first_difference = Some(format!(
            "{} tasks evaluated, {} committed",
            fresh.len(),
            committed.len()
        ));
    }
    Reproduction {
        tasks: committed.len(),
        equal,
        first_difference,
    }
}

/// A fresh evaluation held against the committed one, or why it could not be.
#[derive(Debug, Clone, PartialEq)]
pub enum Check {
    /// Compared task by task.
    Compared(Reproduction),
    /// No committed evaluation beside the file: nothing shows that this one is the shipped
    /// result.
    NoCommitted,
    /// The committed evaluation's copy could not be read, and why.
    Unreadable(String),
}

impl Check {
    /// Whether the committed evaluation came out again, row for row (never when there was none
    /// to compare with).
    pub fn holds(&self) -> bool {
        matches!(self, Check::Compared(r) if r.holds())
    }

    /// The outcome as a sentence about `what` (a policy's name).
    pub fn sentence(&self, what: &str) -> String {
        match self {
            Check::Compared(r) => r.sentence(what),
            Check::NoCommitted => format!(
                "{what}: NOT CHECKED: no committed evaluation beside it to hold this one against."
            ),
            Check::Unreadable(why) => {
                format!("{what}: NOT CHECKED: its committed evaluation cannot be read: {why}.")
            }
        }
    }
}

/// One shipped policy as the report shows it.
#[derive(Debug, Clone)]
pub struct ShippedView {
    /// The record of the policy.
    pub policy: ShippedPolicy,
    /// The fresh evaluation against the committed one.
    pub reproduction: Check,
}

/// The shipped policies' evaluation, read back and compared: MOSEAC against SEAC as the
/// matrix's own runs are compared, and each policy against its committed evaluation.
#[derive(Debug, Clone)]
pub struct Shipped {
    /// What was evaluated.
    pub manifest: ShippedManifest,
    /// Each policy that was evaluated, with its reproduction check, in the paper's order of
    /// their algorithms.
    pub policies: Vec<ShippedView>,
    /// Each algorithm's evaluation.
    pub evaluation: BTreeMap<String, EvalSummary>,
    /// MOSEAC against SEAC, as the matrix's own runs are compared.
    pub comparisons: Comparisons,
    /// The policies over the tasks every one solved, unless they are MOSEAC and SEAC alone.
    pub solved_by_all: Option<SolvedByAll>,
    /// The same without the policies that solved fewer than half of the tasks, when there are
    /// some ([`crate::evaluation::solved_by_most`]).
    pub solved_by_most: Option<SolvedByAll>,
}

impl Shipped {
    /// Whether every shipped file was evaluated and gave its committed evaluation again.
    pub fn reproduced(&self) -> bool {
        self.not_reproduced().is_empty()
    }

    /// Why the shipped result is not reproduced here, one clause per kind of failure (empty
    /// when it is): files that could not be evaluated, evaluations that differ from the
    /// committed ones, and evaluations with no readable committed one to compare with.
    pub fn not_reproduced(&self) -> Vec<String> {
        let count = |f: &dyn Fn(&Check) -> bool| {
            self.policies.iter().filter(|p| f(&p.reproduction)).count()
        };
        let differ = count(&|c| matches!(c, Check::Compared(r) if !r.holds()));
        let unchecked = count(&|c| !matches!(c, Check::Compared(_)));
        let mut why = Vec::new();
        if !self.manifest.failed.is_empty() {
            why.push(format!(
                "{} file(s) could not be evaluated",
                self.manifest.failed.len()
            ));
        }
        if differ > 0 {
            why.push(format!(
                "{differ} evaluation(s) differ from the committed one"
            ));
        }
        if unchecked > 0 {
            why.push(format!(
                "{unchecked} evaluation(s) had no readable committed one to compare with"
            ));
        }
        why
    }

    /// Each algorithm's evaluation in the paper's order (MOSEAC, SEAC, CTCO, SAC 20 Hz, SAC
    /// 60 Hz, then others by name).
    pub fn evaluations(&self) -> Vec<(&str, &EvalSummary)> {
        let mut v: Vec<(&str, &EvalSummary)> = self
            .evaluation
            .iter()
            .map(|(algo, e)| (algo.as_str(), e))
            .collect();
        v.sort_by_key(|(algo, _)| algo_rank(algo));
        v
    }

    /// The policies' training steps in words: "MOSEAC at 3,000,000 steps, SEAC at 2,000,000"
    /// (empty when none was evaluated).
    pub fn steps(&self) -> String {
        self.policies
            .iter()
            .map(|p| {
                format!(
                    "{} at {} steps",
                    display_name(&p.policy.algorithm),
                    thousands(p.policy.env_step)
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// An algorithm's name as the report writes it.
pub(crate) fn display_name(algo: &str) -> String {
    match algo {
        "moseac" | "seac" | "ctco" => algo.to_uppercase(),
        "sac-20hz" => "SAC 20 Hz".to_owned(),
        "sac-60hz" => "SAC 60 Hz".to_owned(),
        other => other.to_owned(),
    }
}

/// `n` with a comma between each group of three digits.
pub(crate) fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Reads `<dir>/shipped/` back ([`ShippedManifest`] and the evaluations it names), or `None`
/// when the folder has no record of shipped policies. A record that cannot be read is said in
/// `notes`; a policy whose evaluation cannot be read is left out and counted among the files
/// that could not be evaluated (`manifest.failed`).
pub fn load(dir: &Path, notes: &mut Vec<String>) -> Option<Shipped> {
    let mut manifest = match ShippedManifest::load(dir) {
        Ok(m) => m?,
        Err(e) => {
            notes.push(format!("{SHIPPED}/{SHIPPED_MANIFEST}: {e:#}"));
            return None;
        }
    };
    let folder = dir.join(SHIPPED);
    let mut runs = Vec::new();
    let mut policies = Vec::new();
    let mut unreadable = Vec::new();
    for p in &manifest.policies {
        let fresh = match read_eval(&folder.join(&p.eval)) {
            Ok(rows) => rows,
            Err(e) => {
                // Evaluated but unreadable now: as good as not evaluated.
                unreadable.push(ShippedFailure {
                    file: p.file.clone(),
                    error: format!("its evaluation {SHIPPED}/{} cannot be read: {e}", p.eval),
                });
                continue;
            }
        };
        let reproduction = match &p.committed_eval {
            None => Check::NoCommitted,
            Some(name) => match read_eval(&folder.join(name)) {
                Ok(committed) => Check::Compared(reproduction(&fresh, &committed)),
                Err(e) => Check::Unreadable(format!("{SHIPPED}/{name}: {e}")),
            },
        };
        runs.push(Run {
            name: p.file.clone(),
            dir: folder.clone(),
            algo: p.algorithm.clone(),
            seed: i64::try_from(p.seed).ok(),
            status: Status::Finished,
            config: None,
            metrics: Vec::new(),
            eval: Some(fresh),
        });
        policies.push(ShippedView {
            policy: p.clone(),
            reproduction,
        });
    }
    policies.sort_by_key(|p| algo_rank(&p.policy.algorithm));
    manifest.failed.extend(unreadable);
    let groups = by_algo(&runs);
    Some(Shipped {
        evaluation: eval_summaries(&groups),
        comparisons: Comparisons::of(&groups),
        solved_by_all: solved_by_all(&groups),
        solved_by_most: solved_by_most(&groups),
        manifest,
        policies,
    })
}

/// The lines `cargo xtask experiments` prints after evaluating the shipped policies: each
/// policy's success, the paper's comparison over the tasks both solved, and each
/// reproduction check.
pub fn summary_lines(s: &Shipped) -> Vec<String> {
    let mut lines = vec![format!(
        "shipped policies ({}), {} tasks of seed {}: {}",
        s.manifest.source,
        s.manifest.tasks,
        s.manifest.seed,
        if s.policies.is_empty() {
            "none could be evaluated".to_owned()
        } else {
            s.steps()
        }
    )];
    for (algo, e) in s.evaluations() {
        lines.push(format!(
            "  {}: success {:.1}%, {:.2} actions and {:.2} s a task",
            display_name(algo),
            100.0 * e.success_rate,
            e.energy_mean,
            e.time_mean
        ));
    }
    let c = &s.comparisons;
    if c.both_solved.is_some() {
        lines.push(format!(
            "  {}",
            crate::paper::solved_sentence(&c.energy_solved, &c.time_solved)
        ));
        let [energy, time] = &crate::paper::PAPER;
        lines.push(format!(
            "  the paper (3e6 steps): MOSEAC {} actions and {} s, SEAC {} actions and {} s",
            f3(energy.moseac.0),
            f3(time.moseac.0),
            f3(energy.seac.0),
            f3(time.seac.0)
        ));
    }
    let tables = [&s.solved_by_all, &s.solved_by_most];
    for common in tables.into_iter().flatten().filter(|c| c.tasks > 0) {
        let each: Vec<String> = common
            .algorithms
            .iter()
            .map(|a| {
                format!(
                    "{} {:.2} actions and {:.2} s",
                    display_name(&a.algo),
                    a.energy_mean,
                    a.time_mean
                )
            })
            .collect();
        lines.push(format!(
            "  over the {} tasks every policy{} solved: {}",
            common.tasks,
            common.but(display_name),
            each.join(", ")
        ));
    }
    for f in &s.manifest.failed {
        lines.push(format!("  {}: NOT EVALUATED: {}", f.file, f.error));
    }
    for p in &s.policies {
        lines.push(format!("  {}", p.reproduction.sentence(&p.policy.file)));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(task_id: u64, energy: f64) -> EvalRow {
        EvalRow {
            task_id,
            success: true,
            crash: false,
            energy,
            time_s: 1.25,
            episode_return: 40.0,
            task_return: 45.0,
        }
    }

    #[test]
    fn a_reproduction_holds_only_when_every_committed_row_comes_out_again() {
        let committed: Vec<EvalRow> = (0..4).map(|t| row(t, 3.0)).collect();
        let same = reproduction(&committed.clone(), &committed);
        assert!(same.holds());
        assert_eq!((same.tasks, same.equal), (4, 4));
        assert!(same.sentence("moseac.safetensors").contains("reproduced"));

        let mut changed = committed.clone();
        changed[2].energy = 4.0;
        let r = reproduction(&changed, &committed);
        assert!(!r.holds());
        assert_eq!(r.equal, 3);
        let s = r.sentence("seac.safetensors");
        assert!(s.contains("NOT REPRODUCED") && s.contains("3 of"), "{s}");
        assert!(s.contains("task 2: success 1 energy 4"), "{s}");

        let r = reproduction(&committed[..3], &committed);
        assert_eq!(
            r.first_difference.as_deref(),
            Some("task 3 was not evaluated")
        );
        let mut extra = committed.clone();
        extra.push(row(9, 3.0));
        let r = reproduction(&extra, &committed);
        assert_eq!((r.equal, r.holds()), (4, false));
        assert!(
            r.first_difference
                .unwrap()
                .contains("5 tasks evaluated, 4 committed")
        );
    }

    #[test]
    fn a_record_without_seeds_reads_as_seed_0() {
        let policy = |seed: &str| {
            format!(
                r#"{{"file": "moseac__seed1.safetensors", "algorithm": "moseac", "env_step": 1000000,
                  {seed} "commit": null, "eval": "moseac__seed1.eval.csv", "committed_eval": null}}"#
            )
        };
        let read = |json: String| serde_json::from_str::<ShippedPolicy>(&json).unwrap().seed;
        assert_eq!(read(policy("")), 0);
        assert_eq!(read(policy(r#""seed": 1,"#)), 1);
    }

    #[test]
    fn thousands_groups_digits() {
        assert_eq!(thousands(3_000_000), "3,000,000");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(12_345), "12,345");
    }
}
