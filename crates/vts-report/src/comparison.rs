//! The paired comparison of MOSEAC against SEAC on one evaluation column ([`compare`]): the
//! per-task means over seeds of both, on the tasks of a [`Basis`], through
//! [`crate::stats::paired`].

use std::collections::BTreeSet;

use serde::Serialize;
use vts_run::EvalRow;

use crate::evaluation::{per_task_means, solved_tasks};
use crate::runs::{Group, Run};
use crate::stats::{self, PairedStats};

/// The outcome of one paired comparison of MOSEAC against SEAC.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Comparison {
    /// The statistics, on this many tasks.
    Done {
        /// The number of paired tasks.
        tasks: usize,
        /// The statistics of MOSEAC (`a`) against SEAC (`b`).
        #[serde(flatten)]
        stats: PairedStats,
    },
    /// Why there are none.
    Missing {
        /// Why, as a clause of a sentence.
        missing: String,
    },
}

/// The tasks a paired comparison of MOSEAC against SEAC runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// Every task both were evaluated on, crashed and timed-out ones at their full cost.
    AllTasks,
    /// The tasks every seed of MOSEAC and every seed of SEAC solved: the paper's basis.
    SolvedByBoth,
}

/// MOSEAC against SEAC on energy and time over both bases, from one set of groups.
#[derive(Debug, Clone)]
pub struct Comparisons {
    /// Energy over all tasks: the verdict's basis.
    pub energy: Comparison,
    /// Time over all tasks: the verdict's basis.
    pub time: Comparison,
    /// Energy over the tasks both solved: the paper's basis.
    pub energy_solved: Comparison,
    /// Time over the tasks both solved: the paper's basis.
    pub time_solved: Comparison,
    /// The number of tasks every seed of MOSEAC and of SEAC solved, if both were evaluated.
    pub both_solved: Option<usize>,
}

impl Comparisons {
    /// The four comparisons and the count of tasks both solved, of `groups`.
    pub fn of(groups: &[Group<'_>]) -> Comparisons {
        Comparisons {
            energy: compare(groups, |r| r.energy, Basis::AllTasks),
            time: compare(groups, |r| r.time_s, Basis::AllTasks),
            energy_solved: compare(groups, |r| r.energy, Basis::SolvedByBoth),
            time_solved: compare(groups, |r| r.time_s, Basis::SolvedByBoth),
            both_solved: solved_by_both(groups),
        }
    }
}

/// MOSEAC's and SEAC's finished and evaluated runs, or why one of them has none.
pub fn moseac_and_seac<'a>(
    groups: &[Group<'a>],
) -> std::result::Result<(Vec<&'a Run>, Vec<&'a Run>), String> {
    let find = |name: &str| {
        groups
            .iter()
            .find(|(a, _)| a == name)
            .map(|(_, runs)| runs.iter().copied().filter(|r| r.eval.is_some()).collect())
            .unwrap_or_else(Vec::new)
    };
    let (m, s): (Vec<&Run>, Vec<&Run>) = (find("moseac"), find("seac"));
    if m.is_empty() || s.is_empty() {
        let which: Vec<&str> = [("MOSEAC", m.is_empty()), ("SEAC", s.is_empty())]
            .into_iter()
            .filter_map(|(n, e)| e.then_some(n))
            .collect();
        return Err(format!(
            "no finished and evaluated run of {}",
            which.join(" or ")
        ));
    }
    Ok((m, s))
}

/// The tasks every seed of MOSEAC and every seed of SEAC solved, or why there are none.
pub fn solved_pairs(groups: &[Group<'_>]) -> std::result::Result<BTreeSet<u64>, String> {
    let (m, s) = moseac_and_seac(groups)?;
    Ok(solved_tasks(&m)
        .intersection(&solved_tasks(&s))
        .copied()
        .collect())
}

/// The number of tasks every seed of MOSEAC and every seed of SEAC solved, if both were
/// evaluated.
pub fn solved_by_both(groups: &[Group<'_>]) -> Option<usize> {
    solved_pairs(groups).ok().map(|t| t.len())
}

/// Pairs MOSEAC's and SEAC's per-task means (over seeds) of one column on the tasks of `basis`
/// and tests them.
pub fn compare(groups: &[Group<'_>], value: fn(&EvalRow) -> f64, basis: Basis) -> Comparison {
    let (m, s) = match moseac_and_seac(groups) {
        Ok(pair) => pair,
        Err(missing) => return Comparison::Missing { missing },
    };
    let keep: Option<BTreeSet<u64>> = match basis {
        Basis::AllTasks => None,
        Basis::SolvedByBoth => solved_pairs(groups).ok(),
    };
    let (mm, sm) = (per_task_means(&m, value), per_task_means(&s, value));
    let shared: Vec<u64> = mm
        .keys()
        .filter(|k| sm.contains_key(k) && keep.as_ref().is_none_or(|t| t.contains(k)))
        .copied()
        .collect();
    let a: Vec<f64> = shared.iter().map(|k| mm[k]).collect();
    let b: Vec<f64> = shared.iter().map(|k| sm[k]).collect();
    match stats::paired(&a, &b) {
        Ok(stats) => Comparison::Done {
            tasks: shared.len(),
            stats,
        },
        Err(e) => Comparison::Missing {
            missing: format!(
                "the statistics are undefined on {} tasks: {e:#}",
                shared.len()
            ),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::{by_algo, tests::run};

    /// MOSEAC one action cheaper than SEAC on tasks 0..6 except 2 and 5, on which SEAC timed
    /// out; MOSEAC solved every task.
    fn runs() -> Vec<Run> {
        let energy = [3.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        let m: Vec<_> = (0..6).map(|t| (t, true, energy[t as usize], 1.0)).collect();
        let s: Vec<_> = (0..6)
            .map(|t| match t {
                2 | 5 => (t, false, 500.0, 25.0),
                _ => (t, true, energy[t as usize] + 1.0 + 0.1 * t as f64, 1.1),
            })
            .collect();
        vec![run("moseac", 0, 10, &m), run("seac", 0, 10, &s)]
    }

    #[test]
    fn all_tasks_keeps_the_failures_and_solved_by_both_drops_them() {
        let runs = runs();
        let groups = by_algo(&runs);
        let Comparison::Done { tasks, stats } = compare(&groups, |r| r.energy, Basis::AllTasks)
        else {
            panic!("no statistics on all tasks");
        };
        assert_eq!(tasks, 6);
        assert_eq!(stats.descriptives.b.n, 6);
        assert!(stats.descriptives.b.mean > 100.0, "the timeouts count");
        let Comparison::Done { tasks, stats } = compare(&groups, |r| r.energy, Basis::SolvedByBoth)
        else {
            panic!("no statistics on the tasks both solved");
        };
        assert_eq!(tasks, 4);
        assert_eq!(stats.descriptives.a.mean, (3.0 + 4.0 + 5.0 + 3.0) / 4.0);
        assert_eq!(solved_by_both(&groups), Some(4));
    }

    #[test]
    fn a_missing_algorithm_is_named() {
        let runs = vec![runs().remove(0)];
        let groups = by_algo(&runs);
        let Comparison::Missing { missing } = compare(&groups, |r| r.energy, Basis::AllTasks)
        else {
            panic!("statistics without SEAC");
        };
        assert_eq!(missing, "no finished and evaluated run of SEAC");
        assert_eq!(solved_by_both(&groups), None);
    }

    #[test]
    fn identical_columns_say_the_statistics_are_undefined() {
        let rows: Vec<_> = (0..5).map(|t| (t, true, 3.0, 1.0)).collect();
        let runs = vec![run("moseac", 0, 10, &rows), run("seac", 0, 10, &rows)];
        let groups = by_algo(&runs);
        let Comparison::Missing { missing } = compare(&groups, |r| r.time_s, Basis::AllTasks)
        else {
            panic!("statistics of zero differences");
        };
        assert!(
            missing.starts_with("the statistics are undefined on 5 tasks")
                && missing.contains("all 5 differences are zero"),
            "{missing}"
        );
    }
}
