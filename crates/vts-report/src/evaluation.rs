//! The evaluation of one algorithm pooled over its seeds: per-task means, the tasks every seed
//! solved, and the summary row of the report's evaluation table ([`EvalSummary`]); and of the
//! evaluated algorithms on the same tasks, those every one solved ([`SolvedByAll`]).

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;
use vts_run::EvalRow;

use crate::runs::{Group, Run};
use crate::stats::mean_sd;

/// One column of the evaluation, averaged over seeds task by task: the `(task_id, mean)` pairs
/// of the tasks every seed evaluated.
pub fn per_task_means(runs: &[&Run], value: fn(&EvalRow) -> f64) -> BTreeMap<u64, f64> {
    let evals: Vec<&Vec<EvalRow>> = runs.iter().filter_map(|r| r.eval.as_ref()).collect();
    let mut sums: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for e in &evals {
        for row in e.iter() {
            let s = sums.entry(row.task_id).or_insert((0.0, 0));
            s.0 += value(row);
            s.1 += 1;
        }
    }
    sums.into_iter()
        .filter(|(_, (_, n))| *n == evals.len())
        .map(|(k, (s, n))| (k, s / n as f64))
        .collect()
}

/// The tasks every evaluated run of `runs` solved: with several seeds, a task counts as solved
/// by an algorithm only if each of its seeds reached the goal on it.
pub fn solved_tasks(runs: &[&Run]) -> BTreeSet<u64> {
    let evals: Vec<&Vec<EvalRow>> = runs.iter().filter_map(|r| r.eval.as_ref()).collect();
    let mut solved: BTreeMap<u64, usize> = BTreeMap::new();
    for row in evals.iter().flat_map(|e| e.iter()).filter(|r| r.success) {
        *solved.entry(row.task_id).or_insert(0) += 1;
    }
    solved
        .into_iter()
        .filter(|&(_, n)| !evals.is_empty() && n == evals.len())
        .map(|(k, _)| k)
        .collect()
}

/// One algorithm's evaluation over the tasks, pooled over seeds: `success_rate` is the share of
/// (seed, task) episodes that reached the goal.
#[derive(Debug, Clone, Serialize)]
pub struct EvalSummary {
    /// The evaluated seeds.
    pub seeds: usize,
    /// The distinct tasks evaluated.
    pub tasks: usize,
    /// The share of (seed, task) episodes that reached the goal.
    pub success_rate: f64,
    /// The tasks every seed solved.
    pub tasks_solved: usize,
    /// The share of (seed, task) episodes that hit the obstacle.
    pub crash_rate: f64,
    /// The mean number of actions per episode.
    pub energy_mean: f64,
    /// The sample SD of the number of actions per episode.
    pub energy_sd: f64,
    /// The mean episode time, in seconds.
    pub time_mean: f64,
    /// The sample SD of the episode time, in seconds.
    pub time_sd: f64,
    /// The mean episode return (the algorithm's own reward).
    pub return_mean: f64,
    /// The mean episode return of the task reward alone.
    pub task_return_mean: f64,
}

/// Each evaluated algorithm's evaluation of `groups`, pooled over seeds ([`eval_summary`]).
pub fn eval_summaries(groups: &[Group<'_>]) -> BTreeMap<String, EvalSummary> {
    groups
        .iter()
        .filter_map(|(algo, rs)| Some((algo.clone(), eval_summary(rs)?)))
        .collect()
}

/// The evaluation of `runs` pooled over seeds, or `None` if none was evaluated.
pub fn eval_summary(runs: &[&Run]) -> Option<EvalSummary> {
    let rows: Vec<&EvalRow> = runs
        .iter()
        .filter_map(|r| r.eval.as_ref())
        .flatten()
        .collect();
    if rows.is_empty() {
        return None;
    }
    // Mean and SD of the finite values of one column.
    let stat = |f: fn(&EvalRow) -> f64| {
        let xs: Vec<f64> = rows
            .iter()
            .map(|r| f(r))
            .filter(|x| x.is_finite())
            .collect();
        mean_sd(&xs)
    };
    let frac =
        |f: fn(&EvalRow) -> bool| rows.iter().filter(|r| f(r)).count() as f64 / rows.len() as f64;
    let (energy_mean, energy_sd) = stat(|r| r.energy);
    let (time_mean, time_sd) = stat(|r| r.time_s);
    Some(EvalSummary {
        seeds: runs.iter().filter(|r| r.eval.is_some()).count(),
        tasks: rows
            .iter()
            .map(|r| r.task_id)
            .collect::<BTreeSet<_>>()
            .len(),
        success_rate: frac(|r| r.success),
        tasks_solved: solved_tasks(runs).len(),
        crash_rate: frac(|r| r.crash),
        energy_mean,
        energy_sd,
        time_mean,
        time_sd,
        return_mean: stat(|r| r.episode_return).0,
        task_return_mean: stat(|r| r.task_return).0,
    })
}

/// Energy and time of each evaluated algorithm over the same tasks: those that every seed of
/// every evaluated algorithm solved (or every one but those in `left_out`). The pooled
/// evaluation counts each failure at its cost, which depends on the action rate (500 actions
/// are 25 s at 20 Hz and up to 500 s with durations of up to 1 s), so its means do not compare
/// across rates; these do.
#[derive(Debug, Clone, Serialize)]
pub struct SolvedByAll {
    /// The tasks every seed of every algorithm of `algorithms` solved.
    pub tasks: usize,
    /// Each algorithm's means over them, in the groups' order.
    pub algorithms: Vec<OnSolvedTasks>,
    /// The evaluated algorithms left out ([`solved_by_most`]); empty in [`solved_by_all`].
    pub left_out: Vec<LeftOut>,
}

/// An algorithm [`solved_by_most`] left out, and why: it solved fewer than [`FEW_SOLVED`] of
/// its tasks.
#[derive(Debug, Clone, Serialize)]
pub struct LeftOut {
    /// The algorithm.
    pub algo: String,
    /// The tasks every one of its seeds solved.
    pub solved: usize,
    /// The tasks every one of its seeds was evaluated on.
    pub tasks: usize,
}

/// `names` as a list in words: `a`, `a and b`, `a, b and c`.
fn in_words(names: &[String]) -> String {
    match names {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

impl SolvedByAll {
    /// `""` without [`SolvedByAll::left_out`], else `" but ctco"` (`" but ctco and sac-60hz"`),
    /// each algorithm named by `name`.
    pub fn but(&self, name: impl Fn(&str) -> String) -> String {
        if self.left_out.is_empty() {
            return String::new();
        }
        let names: Vec<String> = self.left_out.iter().map(|a| name(&a.algo)).collect();
        format!(" but {}", in_words(&names))
    }

    /// `""` without [`SolvedByAll::left_out`], else why they are left out: `" (ctco solved 27
    /// of the 300 tasks it was evaluated on, fewer than half, and is left out: ...)"`.
    pub fn why_left_out(&self) -> String {
        let each: Vec<String> = self
            .left_out
            .iter()
            .map(|a| {
                format!(
                    "{} solved {} of the {} tasks it was evaluated on",
                    a.algo, a.solved, a.tasks
                )
            })
            .collect();
        let share = format!("{:.0}%", 100.0 * FEW_SOLVED);
        match each.len() {
            0 => String::new(),
            1 => format!(
                " ({}, fewer than {share}, and is left out: with it the others would be \
                 compared on its few tasks only.)",
                each[0]
            ),
            _ => format!(
                " ({}, each fewer than {share}; they are left out: with them the others would \
                 be compared on their few tasks only.)",
                in_words(&each)
            ),
        }
    }
}

/// One algorithm over the tasks of a [`SolvedByAll`]: per task the mean over seeds, then the
/// mean and sample SD over the tasks.
#[derive(Debug, Clone, Serialize)]
pub struct OnSolvedTasks {
    /// The algorithm.
    pub algo: String,
    /// The mean number of actions per task.
    pub energy_mean: f64,
    /// Their sample SD.
    pub energy_sd: f64,
    /// The mean episode time, in seconds.
    pub time_mean: f64,
    /// Its sample SD.
    pub time_sd: f64,
}

/// The share of its evaluated tasks below which an algorithm is left out of
/// [`solved_by_most`]: one that solves fewer than half of them would shrink the tasks all
/// solve to its few, and the others' comparison with them.
pub const FEW_SOLVED: f64 = 0.5;

/// The groups with an evaluation.
fn evaluated<'g, 'a>(groups: &'g [Group<'a>]) -> Vec<&'g Group<'a>> {
    groups
        .iter()
        .filter(|(_, runs)| {
            runs.iter()
                .any(|r| r.eval.as_ref().is_some_and(|e| !e.is_empty()))
        })
        .collect()
}

/// The algorithms of `groups` that were evaluated, over the tasks every one of them solved, or
/// `None` with fewer than two, or when the two are MOSEAC and SEAC: the paper's statistics
/// compare those on the tasks both solved already.
pub fn solved_by_all(groups: &[Group<'_>]) -> Option<SolvedByAll> {
    over_common_tasks(&evaluated(groups), Vec::new())
}

/// As [`solved_by_all`], over the evaluated algorithms that each solved at least
/// [`FEW_SOLVED`] of the tasks they were evaluated on; `None` when none solved fewer (the
/// table would be [`solved_by_all`]'s) or when fewer than two, or MOSEAC and SEAC alone, are
/// left.
pub fn solved_by_most(groups: &[Group<'_>]) -> Option<SolvedByAll> {
    let mut kept = Vec::new();
    let mut few = Vec::new();
    for group in evaluated(groups) {
        let (algo, runs) = group;
        let tasks = per_task_means(runs, |e| e.energy).len();
        let solved = solved_tasks(runs).len();
        // No task that every seed evaluated counts as too few: it would empty the common set.
        if tasks > 0 && solved as f64 >= FEW_SOLVED * tasks as f64 {
            kept.push(group);
        } else {
            few.push(LeftOut {
                algo: algo.clone(),
                solved,
                tasks,
            });
        }
    }
    if few.is_empty() {
        return None;
    }
    over_common_tasks(&kept, few)
}

/// `evaluated` over the tasks every one of them solved ([`solved_by_all`]'s rule for `None`).
fn over_common_tasks(evaluated: &[&Group<'_>], left_out: Vec<LeftOut>) -> Option<SolvedByAll> {
    let names: Vec<&str> = evaluated.iter().map(|(a, _)| a.as_str()).collect();
    if names.len() < 2 || names == ["moseac", "seac"] {
        return None;
    }
    let common = evaluated
        .iter()
        .map(|(_, runs)| solved_tasks(runs))
        .reduce(|a, b| a.intersection(&b).copied().collect())
        .unwrap_or_default();
    let algorithms = evaluated
        .iter()
        .map(|(algo, runs)| {
            let over = |value: fn(&EvalRow) -> f64| -> Vec<f64> {
                let means = per_task_means(runs, value);
                common
                    .iter()
                    .filter_map(|t| means.get(t).copied())
                    .collect()
            };
            let (energy_mean, energy_sd) = mean_sd(&over(|e| e.energy));
            let (time_mean, time_sd) = mean_sd(&over(|e| e.time_s));
            OnSolvedTasks {
                algo: algo.clone(),
                energy_mean,
                energy_sd,
                time_mean,
                time_sd,
            }
        })
        .collect();
    Some(SolvedByAll {
        tasks: common.len(),
        algorithms,
        left_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::tests::run;

    #[test]
    fn per_task_means_average_over_seeds_on_the_tasks_every_seed_evaluated() {
        let a = run("moseac", 0, 10, &[(0, true, 3.0, 1.0), (1, true, 5.0, 1.0)]);
        let b = run("moseac", 1, 10, &[(0, true, 4.0, 1.0)]);
        let means = per_task_means(&[&a, &b], |r| r.energy);
        assert_eq!(means.into_iter().collect::<Vec<_>>(), [(0, 3.5)]);
    }

    #[test]
    fn a_task_is_solved_only_if_every_seed_solved_it() {
        let a = run("seac", 0, 10, &[(0, true, 3.0, 1.0), (1, true, 3.0, 1.0)]);
        let b = run(
            "seac",
            1,
            10,
            &[(0, true, 3.0, 1.0), (1, false, 500.0, 25.0)],
        );
        assert_eq!(solved_tasks(&[&a, &b]), BTreeSet::from([0]));
        assert!(solved_tasks(&[]).is_empty());
    }

    #[test]
    fn summary_pools_seeds_and_counts_failures_at_their_cost() {
        let a = run("seac", 0, 10, &[(0, true, 2.0, 1.0), (1, true, 4.0, 2.0)]);
        let b = run("seac", 1, 10, &[(0, true, 3.0, 1.0), (1, false, 7.0, 3.0)]);
        let s = eval_summary(&[&a, &b]).unwrap();
        assert_eq!((s.seeds, s.tasks, s.tasks_solved), (2, 2, 1));
        assert_eq!(s.success_rate, 0.75);
        assert_eq!(s.crash_rate, 0.0);
        // Energies 2, 4, 3, 7: mean 4, sample variance 14 / 3.
        assert_eq!(s.energy_mean, 4.0);
        assert!((s.energy_sd - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.time_mean, 1.75);
        assert_eq!(s.task_return_mean, 45.0 * 3.0 / 4.0);
        let mut unevaluated = run("seac", 2, 10, &[]);
        unevaluated.eval = None;
        assert!(eval_summary(&[&unevaluated]).is_none());
    }

    /// Eight tasks, those of `solved` reached (1 action and 1 s each), the others timed out.
    fn solving(algo: &str, seed: i64, solved: &[u64]) -> Run {
        let rows: Vec<(u64, bool, f64, f64)> = (0..8)
            .map(|t| {
                let ok = solved.contains(&t);
                (t, ok, if ok { 1.0 } else { 500.0 }, 1.0)
            })
            .collect();
        run(algo, seed, 10, &rows)
    }

    #[test]
    fn an_algorithm_whose_seeds_together_solve_fewer_than_half_is_left_out() {
        let all: Vec<u64> = (0..8).collect();
        let runs = vec![
            solving("moseac", 0, &all),
            solving("seac", 0, &all),
            solving("sac-20hz", 0, &all[..7]),
            // CTCO's two seeds reach the goal in 11 of 16 episodes (69%), but both on only
            // tasks 3, 4 and 5: 3 of 8 solved, fewer than half.
            solving("ctco", 0, &all[..6]),
            solving("ctco", 1, &all[3..]),
        ];
        let groups = crate::runs::by_algo(&runs);
        assert_eq!(solved_by_all(&groups).unwrap().tasks, 3);
        let most = solved_by_most(&groups).unwrap();
        assert_eq!(most.tasks, 7);
        let algos: Vec<&str> = most.algorithms.iter().map(|a| a.algo.as_str()).collect();
        assert_eq!(algos, ["moseac", "seac", "sac-20hz"]);
        let left = &most.left_out[0];
        assert_eq!(
            (left.algo.as_str(), left.solved, left.tasks),
            ("ctco", 3, 8)
        );
        assert_eq!(most.but(str::to_owned), " but ctco");
        // Its seeds solving tasks 0-5 and 1-6 (5 of 8 by both), it stays: no second table.
        let runs = [
            &runs[..3],
            &[
                solving("ctco", 0, &all[..6]),
                solving("ctco", 1, &all[1..7]),
            ],
        ]
        .concat();
        assert!(solved_by_most(&crate::runs::by_algo(&runs)).is_none());
    }

    #[test]
    fn no_second_table_leaves_only_moseac_and_seac_and_none_is_empty_from_no_evaluation() {
        let all: Vec<u64> = (0..8).collect();
        let mut runs = vec![
            solving("moseac", 0, &all),
            solving("seac", 0, &all),
            solving("ctco", 0, &all[..2]),
        ];
        // MOSEAC and SEAC alone would be left: the statistics sections compare them.
        assert!(solved_by_most(&crate::runs::by_algo(&runs)).is_none());
        // A fixed-rate SAC whose seeds evaluated no task in common counts as solving too few
        // (0 of 0), so it does not empty the others' common tasks.
        runs.push(solving("sac-20hz", 0, &all));
        runs.push(solving("sac-60hz", 0, &all));
        let mut apart = solving("sac-60hz", 1, &all);
        for row in apart.eval.as_mut().unwrap() {
            row.task_id += 100;
        }
        runs.push(apart);
        let groups = crate::runs::by_algo(&runs);
        let most = solved_by_most(&groups).unwrap();
        let left: Vec<(&str, usize, usize)> = most
            .left_out
            .iter()
            .map(|a| (a.algo.as_str(), a.solved, a.tasks))
            .collect();
        assert_eq!(left, [("ctco", 2, 8), ("sac-60hz", 0, 0)]);
        assert_eq!(most.tasks, 8);
        assert_eq!(most.but(str::to_owned), " but ctco and sac-60hz");
    }
}
