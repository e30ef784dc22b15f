//! Each algorithm against the optimum of its evaluation tasks: where the optimum comes from
//! ([`load`]: the results folder's `bounds.csv` when there is one, else `vts-optimum` run on
//! the tasks and environment the runs were evaluated on), and how far the policies are from it
//! ([`against`]) over the tasks each solved and over the tasks MOSEAC and SEAC both solved.
//!
//! Computing it here is the default because the report then needs nothing but the runs: the
//! tasks are `evaluation_tasks(seed, n, env)` with the seed the manifest records (`eval
//! --seed`), `n` the tasks `eval.csv` holds and `env` the `[env]` table of each run's
//! `config.toml`, exactly what `vts eval` used, and the search takes seconds. A `bounds.csv`
//! (`cargo xtask bounds --out DIR/bounds.csv`) takes precedence, for a longer search than the
//! default; the report says which it used.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::{Arc, Mutex};

use serde::Serialize;
use vts_optimum::{BoundsRow, SearchConfig, evaluation_bounds, lower_bound, read_bounds, run_env};

use crate::comparison::solved_pairs;
use crate::evaluation::{per_task_means, solved_tasks};
use crate::manifest::{EVAL_SEED, Manifest};
use crate::report::context::Figure;
use crate::runs::{Group, Run};
use crate::stats::mean;

/// The file in a results folder whose rows, when present, are the optimum the report uses.
pub const BOUNDS_FILE: &str = "bounds.csv";

/// The optimum of one set of tasks, by task id.
pub type TaskOptima = BTreeMap<u64, BoundsRow>;

/// The optimum of each algorithm's evaluation tasks, and where it comes from.
#[derive(Debug, Clone, Default)]
pub struct Optima {
    /// Where the numbers come from, as a sentence.
    pub source: String,
    /// Per algorithm, the optimum of its tasks, or why there is none.
    pub by_algo: BTreeMap<String, Result<Arc<TaskOptima>, String>>,
}

/// The evaluation seed the manifest records (`eval --seed`), else the matrix's default.
fn eval_seed(manifest: Option<&Manifest>) -> u64 {
    manifest
        .and_then(|m| m.settings.iter().find(|s| s.key == "eval --seed"))
        .and_then(|s| s.value.parse().ok())
        .unwrap_or(EVAL_SEED)
}

/// Optima already computed in this process, by environment, seed and number of tasks: a
/// sweep's points usually share them.
type Memo = Mutex<Vec<((String, u64, usize), Arc<TaskOptima>)>>;
static MEMO: Memo = Mutex::new(Vec::new());

/// The optimum of the first `n` tasks of the evaluation set of `seed` in `env`, computed once
/// per process.
fn computed(env: &vts_env::EnvConfig, seed: u64, n: usize) -> Arc<TaskOptima> {
    let key = (format!("{env:?}"), seed, n);
    if let Some((_, o)) = MEMO
        .lock()
        .expect("the memo is never poisoned")
        .iter()
        .find(|(k, _)| *k == key)
    {
        return o.clone();
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let rows = evaluation_bounds(seed, n, env, &SearchConfig::default(), threads);
    let o = Arc::new(rows.into_iter().map(|r| (r.task_id, r)).collect());
    MEMO.lock()
        .expect("the memo is never poisoned")
        .push((key, Arc::clone(&o)));
    o
}

/// The optimum of every evaluated algorithm's tasks: read from `<dir>/bounds.csv` if present
/// and it holds that algorithm's tasks ([`check_file`]; a file that does not read, or was
/// written for other tasks, is noted and the optimum computed instead), else computed with
/// `vts-optimum` for each algorithm's evaluation seed, tasks and environment.
pub fn load(
    dir: &Path,
    manifest: Option<&Manifest>,
    groups: &[Group<'_>],
    notes: &mut Vec<String>,
) -> Optima {
    let path = dir.join(BOUNDS_FILE);
    let file: Option<Arc<TaskOptima>> = if path.exists() {
        match read_bounds(&path) {
            Ok(rows) => Some(Arc::new(rows.into_iter().map(|r| (r.task_id, r)).collect())),
            Err(e) => {
                notes.push(format!(
                    "{BOUNDS_FILE}: {e}; the optimum was computed instead"
                ));
                None
            }
        }
    } else {
        None
    };
    let seed = eval_seed(manifest);
    let (mut read, mut computed_for) = (Vec::new(), Vec::new());
    let by_algo = groups
        .iter()
        .map(|(algo, runs)| {
            let optima = algo_tasks(runs).map(|(env, n)| match &file {
                Some(rows) => match check_file(rows, &env, seed, n) {
                    Ok(()) => {
                        read.push(algo.as_str());
                        Arc::clone(rows)
                    }
                    Err(why) => {
                        notes.push(format!(
                            "{BOUNDS_FILE} does not hold the tasks {algo} was evaluated on ({why}: \
                             was it written with another `--seed` or `--config`?); its optimum \
                             was computed instead"
                        ));
                        computed_for.push(algo.as_str());
                        computed(&env, seed, n)
                    }
                },
                None => {
                    computed_for.push(algo.as_str());
                    computed(&env, seed, n)
                }
            });
            (algo.clone(), optima)
        })
        .collect();
    let search = SearchConfig::default();
    let computed_sentence = format!(
        "computed by `vts-optimum` on the tasks of `vts eval --seed {seed}` in each run's \
         environment (its `config.toml`), plans of up to {} actions (`cargo xtask bounds` writes \
         the same as a CSV)",
        search.max_actions
    );
    let source = match (read.is_empty(), computed_for.is_empty()) {
        (false, true) => format!(
            "The optimum is read from `{BOUNDS_FILE}` in the results folder (`cargo xtask \
             bounds`), for every algorithm."
        ),
        (false, false) => format!(
            "The optimum is read from `{BOUNDS_FILE}` in the results folder (`cargo xtask \
             bounds`) for {}, and {computed_sentence} for {}.",
            read.join(", "),
            computed_for.join(", ")
        ),
        (true, _) => format!("The optimum is {computed_sentence}."),
    };
    Optima { source, by_algo }
}

/// Whether the rows of a bounds file are those of the first `n` tasks of `vts eval --seed
/// SEED` in `env`: each task is there and its lower bound, which depends on nothing but the
/// task and the environment, is the one [`lower_bound`] gives (to 1e-9 s, relative above 1 s,
/// so that a file written on another machine, whose libm may round `hypot` otherwise, still
/// reads). The bound reads only mass, force, speed, friction, gravity and the contact radius:
/// a file written for another collision test, duration range or step limit passes. The search
/// settings are the file's own: a longer search is why one writes it.
pub fn check_file(
    rows: &TaskOptima,
    env: &vts_env::EnvConfig,
    seed: u64,
    n: usize,
) -> Result<(), String> {
    for (id, task) in (0u64..).zip(vts_env::evaluation_tasks(seed, n, env)) {
        let want = lower_bound(&task, env);
        let row = rows
            .get(&id)
            .ok_or_else(|| format!("it has no row for task {id}"))?;
        let got = row.lower_bound_s;
        // An infinite bound (the agent cannot move) matches only itself.
        let same =
            got == want || (want.is_finite() && (got - want).abs() <= 1e-9 * want.abs().max(1.0));
        if !same {
            return Err(format!(
                "task {id}'s lower bound is {got} s in it, {want} s on those tasks"
            ));
        }
    }
    Ok(())
}

/// The environment of an algorithm's first evaluated run (every seed of a matrix shares it)
/// and the number of tasks its runs were evaluated on.
fn algo_tasks(runs: &[&Run]) -> Result<(vts_env::EnvConfig, usize), String> {
    let evaluated: Vec<&&Run> = runs.iter().filter(|r| r.eval.is_some()).collect();
    let first = evaluated.first().ok_or("not evaluated")?;
    let env = match &first.config {
        Some(c) => run_env(c).map_err(|e| format!("{}: config.toml: {e}", first.name))?,
        None => {
            return Err(format!(
                "{}: no config.toml to take the environment from",
                first.name
            ));
        }
    };
    let n = evaluated
        .iter()
        .filter_map(|r| r.eval.as_ref())
        .flatten()
        .map(|row| row.task_id + 1)
        .max()
        .unwrap_or(0) as usize;
    Ok((env, n))
}

/// One task: the policy (means over seeds) beside the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskGap {
    /// The task's id in the evaluation set.
    pub task_id: u64,
    /// The policy's time, in seconds, the mean over seeds.
    pub policy_time_s: f64,
    /// The best plan's time, in seconds.
    pub plan_time_s: f64,
    /// The lower bound, in seconds.
    pub lower_bound_s: f64,
    /// The policy's actions, the mean over seeds.
    pub policy_actions: f64,
    /// The fewest actions of a plan found.
    pub fewest_actions: f64,
}

impl TaskGap {
    /// The policy's time over the best plan's.
    pub fn time_ratio(&self) -> f64 {
        self.policy_time_s / self.plan_time_s
    }

    /// The policy's actions less the fewest.
    pub fn extra_actions(&self) -> f64 {
        self.policy_actions - self.fewest_actions
    }
}

/// One algorithm against the optimum over a set of tasks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlgoGap {
    /// The algorithm.
    pub algo: String,
    /// The tasks, in id order: solved (by every seed) and with a plan found.
    pub tasks: Vec<TaskGap>,
}

impl AlgoGap {
    fn mean_of(&self, f: impl Fn(&TaskGap) -> f64) -> f64 {
        mean(&self.tasks.iter().map(f).collect::<Vec<_>>())
    }

    /// The mean of policy time over plan time.
    pub fn time_ratio(&self) -> f64 {
        self.mean_of(TaskGap::time_ratio)
    }

    /// The mean of the policy's actions less the fewest.
    pub fn extra_actions(&self) -> f64 {
        self.mean_of(TaskGap::extra_actions)
    }

    /// The mean policy time, in seconds.
    pub fn policy_time(&self) -> f64 {
        self.mean_of(|t| t.policy_time_s)
    }

    /// The mean plan time, in seconds.
    pub fn plan_time(&self) -> f64 {
        self.mean_of(|t| t.plan_time_s)
    }

    /// The mean lower bound, in seconds.
    pub fn lower_bound(&self) -> f64 {
        self.mean_of(|t| t.lower_bound_s)
    }

    /// The mean policy actions.
    pub fn policy_actions(&self) -> f64 {
        self.mean_of(|t| t.policy_actions)
    }

    /// The mean fewest actions.
    pub fn fewest_actions(&self) -> f64 {
        self.mean_of(|t| t.fewest_actions)
    }

    /// The fewest actions a controller acting every `duration` seconds can take on these tasks,
    /// the mean over tasks: an episode of time t takes ceil(t / duration) such actions (the last
    /// one cut at the event, docs/env.md), at least one, and no controller's t is below the
    /// lower bound.
    pub fn fewest_fixed_rate_actions(&self, duration: f64) -> f64 {
        self.mean_of(|t| (t.lower_bound_s / duration).ceil().max(1.0))
    }

    /// The `k` tasks furthest from the optimum in time (the largest time ratios; ties by id).
    pub fn furthest(&self, k: usize) -> Vec<&TaskGap> {
        let mut v: Vec<&TaskGap> = self.tasks.iter().collect();
        v.sort_by(|a, b| b.time_ratio().total_cmp(&a.time_ratio()));
        v.truncate(k);
        v
    }
}

/// The policies against the optimum, as the section shows them.
#[derive(Debug, Clone)]
pub struct AgainstOptimum {
    /// Where the optimum comes from, as a sentence.
    pub source: String,
    /// Each evaluated algorithm over the tasks it solved, in the paper's order; or why not.
    pub solved: Vec<(String, Result<AlgoGap, String>)>,
    /// MOSEAC and SEAC over the tasks both solved (with a plan found), or why not.
    pub pairs: Result<[AlgoGap; 2], String>,
    /// Tasks solved by a policy on which the search found no plan (it then missed the optimum's
    /// plan, not the other way round), per algorithm.
    pub unplanned: BTreeMap<String, usize>,
    /// The figure of policy time against plan time.
    pub figure: Option<Figure>,
}

impl AgainstOptimum {
    /// Nothing to show, and why.
    pub fn missing(why: &str) -> AgainstOptimum {
        AgainstOptimum {
            source: why.to_owned(),
            solved: Vec::new(),
            pairs: Err(why.to_owned()),
            unplanned: BTreeMap::new(),
            figure: None,
        }
    }
}

/// An algorithm's gaps on `tasks` (those of them with a plan), or `None` for tasks the search
/// found no plan for, counted in `unplanned`.
fn gaps(
    runs: &[&Run],
    tasks: &BTreeSet<u64>,
    optima: &TaskOptima,
    unplanned: &mut usize,
) -> Vec<TaskGap> {
    let time = per_task_means(runs, |r| r.time_s);
    let actions = per_task_means(runs, |r| r.energy);
    let mut out = Vec::new();
    for t in tasks {
        let (Some(&policy_time_s), Some(&policy_actions)) = (time.get(t), actions.get(t)) else {
            continue;
        };
        match optima.get(t) {
            Some(BoundsRow {
                plan_time_s: Some(plan),
                fewest_actions: Some(fewest),
                lower_bound_s,
                ..
            }) => out.push(TaskGap {
                task_id: *t,
                policy_time_s,
                plan_time_s: *plan,
                lower_bound_s: *lower_bound_s,
                policy_actions,
                fewest_actions: f64::from(*fewest),
            }),
            _ => *unplanned += 1,
        }
    }
    out
}

/// Each algorithm against `optima` over the tasks it solved, and MOSEAC and SEAC over the tasks
/// both solved.
pub fn against(groups: &[Group<'_>], optima: &Optima) -> AgainstOptimum {
    let mut unplanned = BTreeMap::new();
    let mut solved = Vec::new();
    for (algo, runs) in groups {
        if runs.iter().all(|r| r.eval.is_none()) {
            continue;
        }
        let gap = match optima.by_algo.get(algo) {
            Some(Ok(o)) => {
                let n = unplanned.entry(algo.clone()).or_insert(0);
                Ok(AlgoGap {
                    algo: algo.clone(),
                    tasks: gaps(runs, &solved_tasks(runs), o, n),
                })
            }
            Some(Err(why)) => Err(why.clone()),
            None => Err("no optimum".to_owned()),
        };
        solved.push((algo.clone(), gap));
    }
    let pairs = solved_pairs(groups).and_then(|both| {
        let gap = |name: &str| -> Result<AlgoGap, String> {
            let (_, runs) = groups
                .iter()
                .find(|(a, _)| a == name)
                .ok_or_else(|| format!("no {name}"))?;
            let o = optima
                .by_algo
                .get(name)
                .ok_or_else(|| format!("no optimum for {name}"))?
                .clone()?;
            Ok(AlgoGap {
                algo: name.to_owned(),
                tasks: gaps(runs, &both, &o, &mut 0),
            })
        };
        let (m, s) = (gap("moseac")?, gap("seac")?);
        // The same tasks for both: those with a plan in both optima.
        let keep: BTreeSet<u64> = m
            .tasks
            .iter()
            .map(|t| t.task_id)
            .filter(|id| s.tasks.iter().any(|t| t.task_id == *id))
            .collect();
        let only = |g: AlgoGap| AlgoGap {
            tasks: g
                .tasks
                .into_iter()
                .filter(|t| keep.contains(&t.task_id))
                .collect(),
            ..g
        };
        Ok([only(m), only(s)])
    });
    AgainstOptimum {
        source: optima.source.clone(),
        solved,
        pairs,
        unplanned: unplanned.into_iter().filter(|(_, n)| *n > 0).collect(),
        figure: None,
    }
}

/// The dots of the figure: per algorithm, `(plan time, policy time)` on each task it solved.
pub fn scatter(against: &AgainstOptimum) -> Vec<crate::figures::OptimumSeries> {
    against
        .solved
        .iter()
        .filter_map(|(algo, gap)| {
            let g = gap.as_ref().ok()?;
            Some((
                algo.clone(),
                g.tasks
                    .iter()
                    .map(|t| (t.plan_time_s, t.policy_time_s))
                    .collect(),
            ))
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::report::context::tests::runs;
    use crate::runs::by_algo;

    /// The optimum of the hand-made matrix's 8 tasks: the bound 0.5 s, the plan 0.6 s + 0.02 s
    /// per task id, one action on even tasks and two on odd ones; no plan found for task 5.
    pub(crate) fn optima() -> Optima {
        let rows: TaskOptima = (0..8)
            .map(|t| {
                let found = t != 5;
                (
                    t,
                    BoundsRow {
                        task_id: t,
                        lower_bound_s: 0.5,
                        plan_time_s: found.then_some(0.6 + 0.02 * t as f64),
                        plan_actions: found.then_some(2),
                        fewest_actions: found.then_some(1 + (t % 2) as u32),
                        found,
                    },
                )
            })
            .collect();
        let shared = Arc::new(rows);
        Optima {
            source: "Hand-made.".into(),
            by_algo: ["moseac", "seac"]
                .iter()
                .map(|a| (a.to_string(), Ok(Arc::clone(&shared))))
                .collect(),
        }
    }

    #[test]
    fn each_algorithm_is_measured_on_the_tasks_it_solved_that_have_a_plan() {
        let runs = runs(12_000);
        let groups = by_algo(&runs);
        let a = against(&groups, &optima());
        let (name, m) = &a.solved[0];
        let m = m.as_ref().unwrap();
        assert_eq!(name, "moseac");
        // MOSEAC solved 8 tasks; task 5 has no plan.
        let ids: Vec<u64> = m.tasks.iter().map(|t| t.task_id).collect();
        assert_eq!(ids, [0, 1, 2, 3, 4, 6, 7]);
        assert_eq!(a.unplanned["moseac"], 1);
        // Task 0: 0.9 s against 0.6 s, 3 actions against 1.
        assert!((m.tasks[0].time_ratio() - 1.5).abs() < 1e-12);
        assert_eq!(m.tasks[0].extra_actions(), 2.0);
        let s = a.solved[1].1.as_ref().unwrap();
        assert_eq!(s.tasks.len(), 6, "SEAC failed task 7");
        // Pairs: the 7 tasks both solved less task 5.
        let [pm, ps] = a.pairs.as_ref().unwrap();
        assert_eq!(pm.tasks.len(), 6);
        assert_eq!(
            pm.tasks.iter().map(|t| t.task_id).collect::<Vec<_>>(),
            ps.tasks.iter().map(|t| t.task_id).collect::<Vec<_>>()
        );
        let plan = (0.6 + 0.62 + 0.64 + 0.66 + 0.68 + 0.72) / 6.0;
        assert!((pm.plan_time() - plan).abs() < 1e-12);
        assert!((pm.fewest_actions() - 8.0 / 6.0).abs() < 1e-12);
        assert_eq!(pm.lower_bound(), 0.5);
        // The furthest: the largest time ratio first.
        let far = m.furthest(2);
        assert!(far[0].time_ratio() >= far[1].time_ratio());
        assert_eq!(m.furthest(20).len(), 7);
        assert_eq!(scatter(&a)[0].1.len(), 7);
    }

    #[test]
    fn without_seac_there_are_no_pairs_and_a_missing_optimum_is_said() {
        let runs = vec![runs(12_000).remove(0)];
        let groups = by_algo(&runs);
        let mut o = optima();
        o.by_algo
            .insert("moseac".into(), Err("no config.toml".into()));
        let a = against(&groups, &o);
        assert_eq!(a.solved[0].1, Err("no config.toml".to_owned()));
        assert_eq!(
            a.pairs.unwrap_err(),
            "no finished and evaluated run of SEAC"
        );
    }

    #[test]
    fn the_seed_is_the_manifests_and_a_bounds_file_is_read_for_the_tasks_it_holds() {
        let mut m = crate::report::context::tests::manifest();
        assert_eq!(eval_seed(Some(&m)), EVAL_SEED);
        m.settings.push(crate::manifest::Setting {
            key: "eval --seed".into(),
            value: "7".into(),
            note: String::new(),
        });
        assert_eq!(eval_seed(Some(&m)), 7);
        let dir = std::env::temp_dir().join(format!("vts-report-bounds-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The hand-made matrix's 8 tasks are those of seed 7 in the default environment (its
        // config.toml has no [env]): a file holding their lower bounds is read for both.
        let env = vts_env::EnvConfig::default();
        let file_of = |seed: u64| -> Vec<BoundsRow> {
            (0u64..)
                .zip(vts_env::evaluation_tasks(seed, 8, &env))
                .map(|(task_id, task)| BoundsRow {
                    task_id,
                    lower_bound_s: lower_bound(&task, &env),
                    plan_time_s: Some(9.0),
                    plan_actions: Some(3),
                    fewest_actions: Some(3),
                    found: true,
                })
                .collect()
        };
        vts_optimum::write_bounds_file(&dir.join(BOUNDS_FILE), &file_of(7)).unwrap();
        let runs = runs(12_000);
        let groups = by_algo(&runs);
        let mut notes = Vec::new();
        let o = load(&dir, Some(&m), &groups, &mut notes);
        assert!(
            o.source.contains("read from `bounds.csv`") && o.source.contains("every algorithm"),
            "{}",
            o.source
        );
        let seac = o.by_algo["seac"].as_ref().unwrap();
        assert_eq!(seac.len(), 8);
        assert_eq!(seac[&3].plan_time_s, Some(9.0));
        assert!(notes.is_empty(), "{notes:?}");
        // Written for the tasks of another seed, or missing one, it is refused with the reason,
        // and the optimum computed (no plan is 9 s long).
        for (rows, why) in [
            (file_of(EVAL_SEED), "task 0's lower bound is"),
            (file_of(7)[..5].to_vec(), "it has no row for task 5"),
        ] {
            vts_optimum::write_bounds_file(&dir.join(BOUNDS_FILE), &rows).unwrap();
            let mut notes = Vec::new();
            let o = load(&dir, Some(&m), &groups, &mut notes);
            assert!(
                o.source.starts_with("The optimum is computed"),
                "{}",
                o.source
            );
            assert_eq!(notes.len(), 2, "{notes:?}");
            assert!(
                notes[0].contains("does not hold the tasks moseac was evaluated on")
                    && notes[0].contains(why),
                "{notes:?}"
            );
            assert_eq!(**o.by_algo["seac"].as_ref().unwrap(), *computed(&env, 7, 8));
        }
        // A file that holds one algorithm's tasks and not another's (SEAC evaluated on snow):
        // read for the first, computed for the second, and the sentence says which.
        vts_optimum::write_bounds_file(&dir.join(BOUNDS_FILE), &file_of(7)).unwrap();
        let mut snow = runs;
        let env_table: toml::Table = "surface = \"snow\"".parse().unwrap();
        snow[1]
            .config
            .as_mut()
            .unwrap()
            .insert("env".into(), env_table.into());
        let mut notes = Vec::new();
        let o = load(&dir, Some(&m), &by_algo(&snow), &mut notes);
        assert!(
            o.source
                .contains("`cargo xtask bounds`) for moseac, and computed")
                && o.source.ends_with("for seac."),
            "{}",
            o.source
        );
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(
            notes[0].contains("the tasks seac was evaluated on"),
            "{notes:?}"
        );
        assert_eq!(
            o.by_algo["moseac"].as_ref().unwrap()[&3].plan_time_s,
            Some(9.0)
        );
        let snowy = run_env(snow[1].config.as_ref().unwrap()).unwrap();
        assert_eq!(
            **o.by_algo["seac"].as_ref().unwrap(),
            *computed(&snowy, 7, 8)
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
