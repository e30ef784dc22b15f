//! `cargo xtask report DIR`: the report of a results folder, rebuilt from its finished runs.
//!
//! It reads every `DIR/runs/<algo>__seed<k>/` (its `config.toml`, `status`, `metrics.csv` and
//! `eval.csv`), draws the figures into `DIR/figures/` with [`crate::figures`], runs the paired
//! statistics of MOSEAC against SEAC with [`crate::stats::paired`] (the paper's Tables 3-5), and
//! writes `DIR/report.md` and the headline numbers in `DIR/summary.json`.
//!
//! The paired statistics are run twice: over every evaluation task ([`Basis::AllTasks`], failed
//! tasks at their full cost) and over the tasks both algorithms solved ([`Basis::SolvedByBoth`],
//! the basis of the paper's means: 3.12 actions with SD 0.42 leaves no room for a single
//! 500-action timeout). The verdict rests on the first; why is argued at [`verdict`].
//!
//! Nothing missing stops the report: a figure that cannot be drawn, an algorithm that did not
//! finish, or statistics that are undefined (all differences zero) is said so in the report.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::{Context, Result};
use serde::Serialize;

use crate::experiments::{
    self, Algo, EVAL_SEED, EVAL_TASKS, MANIFEST, Manifest, PAPER_STEPS, Profile, ROLLOUT_TASK,
    RunStatus,
};
use crate::figures::{self, CurveSeries, EvalRow, Metric, MetricsRow};
use crate::stats::{self, PairedStats};

/// The arguments of `cargo xtask report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The results folder, as `cargo xtask experiments --out` wrote it (holding `runs/`).
    pub dir: PathBuf,
    /// The vts binary that draws the example trajectories [default: target/release/vts when it
    /// exists; without one, or when this path does not run, the trajectories are left out and the
    /// report says so].
    #[arg(long)]
    pub vts: Option<PathBuf>,
}

impl Args {
    /// Checks that `DIR` is a results folder; the error names the argument and what it accepts.
    pub fn validate(&self) -> Result<()> {
        let dir = self.dir.display();
        if !self.dir.is_dir() {
            anyhow::bail!(
                "DIR {dir}: must be a results folder (the --out of `cargo xtask experiments`), \
                 but there is no folder there"
            );
        }
        if !self.dir.join("runs").is_dir() {
            anyhow::bail!(
                "DIR {dir}: must be a results folder holding runs/ (the --out of `cargo xtask \
                 experiments`), but it has no runs/"
            );
        }
        Ok(())
    }
}

/// Runs `cargo xtask report DIR`.
pub fn run(root: &Path, args: Args) -> Result<()> {
    args.validate()?;
    let vts = args.vts.or_else(|| {
        let v = experiments::default_vts(root);
        v.exists().then_some(v)
    });
    let path = build(root, &args.dir, vts.as_deref())?;
    eprintln!("report: {}", path.display());
    Ok(())
}

/// The paper's headline numbers (Section 5, Tables 3-5): mean (SD) per task and the Wilcoxon
/// z and one-sided p for "MOSEAC lower".
struct PaperRow {
    quantity: &'static str,
    moseac: (f64, f64),
    seac: (f64, f64),
    z: f64,
    p: f64,
}

/// The paper's energy and time rows, in that order.
const PAPER: [PaperRow; 2] = [
    PaperRow {
        quantity: "energy (actions per task)",
        moseac: (3.120, 0.424),
        seac: (3.193, 0.451),
        z: -1.823,
        p: 0.020,
    },
    PaperRow {
        quantity: "time (s per task)",
        moseac: (0.905, 0.125),
        seac: (0.935, 0.127),
        z: -2.669,
        p: 0.004,
    },
];

/// The significance level of the one-sided test for "MOSEAC lower".
const ALPHA: f64 = 0.05;

/// The success rate on the evaluation tasks (pooled over seeds) from which both MOSEAC and SEAC
/// count as trained to the task, so that a budget below the paper's is reported as a plain note
/// rather than a warning that the run is no evidence.
const SOLVED_RATE: f64 = 0.95;

/// One run folder as loaded.
struct Run {
    name: String,
    dir: PathBuf,
    algo: String,
    seed: Option<i64>,
    status: RunStatus,
    config: Option<toml::Table>,
    metrics: Vec<MetricsRow>,
    eval: Option<Vec<EvalRow>>,
}

impl Run {
    /// The configured budget, in environment steps.
    fn total_steps(&self) -> Option<i64> {
        self.config
            .as_ref()?
            .get("total_steps")
            .and_then(toml::Value::as_integer)
    }

    fn finished(&self) -> bool {
        self.status == RunStatus::Finished
    }
}

/// The sort key of an algorithm name: the paper's order, then others by name.
fn algo_rank(name: &str) -> (usize, String) {
    let rank = name
        .parse::<Algo>()
        .ok()
        .map_or(Algo::ALL.len(), |a| a as usize);
    (rank, name.to_owned())
}

/// Loads every run folder under `runs_dir`, noting what cannot be read.
fn load_runs(runs_dir: &Path, notes: &mut Vec<String>) -> Result<Vec<Run>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(runs_dir)
        .with_context(|| format!("cannot list {}", runs_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let mut runs = Vec::new();
    for dir in dirs {
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let config = match std::fs::read_to_string(dir.join(vts_run::files::CONFIG)) {
            Ok(text) => match text.parse::<toml::Table>() {
                Ok(t) => Some(t),
                Err(e) => {
                    notes.push(format!("{name}: config.toml does not parse: {e}"));
                    None
                }
            },
            Err(_) => None,
        };
        let (dir_algo, dir_seed) = match name.split_once("__seed") {
            Some((a, s)) => (a.to_owned(), s.parse().ok()),
            None => (name.clone(), None),
        };
        let algo = config
            .as_ref()
            .and_then(|c| c.get("algo")?.as_str().map(str::to_owned))
            .unwrap_or(dir_algo);
        let seed = config
            .as_ref()
            .and_then(|c| c.get("seed")?.as_integer())
            .or(dir_seed);
        let metrics_path = dir.join(vts_run::files::METRICS);
        let metrics = if metrics_path.exists() {
            figures::load_metrics(&metrics_path).unwrap_or_else(|e| {
                notes.push(format!("{name}: {e:#}"));
                Vec::new()
            })
        } else {
            Vec::new()
        };
        let eval_path = dir.join(vts_run::files::EVAL);
        let eval = if eval_path.exists() {
            figures::load_eval(&eval_path)
                .map_err(|e| notes.push(format!("{name}: {e:#}")))
                .ok()
        } else {
            None
        };
        runs.push(Run {
            status: RunStatus::read(&dir),
            name,
            dir,
            algo,
            seed,
            config,
            metrics,
            eval,
        });
    }
    runs.sort_by_key(|r| (algo_rank(&r.algo), r.seed));
    Ok(runs)
}

/// The finished runs of each algorithm, in the paper's order.
fn by_algo(runs: &[Run]) -> Vec<(String, Vec<&Run>)> {
    let mut map: BTreeMap<(usize, String), Vec<&Run>> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.finished()) {
        map.entry(algo_rank(&r.algo)).or_default().push(r);
    }
    map.into_iter().map(|((_, name), v)| (name, v)).collect()
}

/// One column of the evaluation, averaged over seeds task by task: the `(task_id, mean)` pairs
/// of the tasks every seed evaluated.
fn per_task_means(runs: &[&Run], value: fn(&EvalRow) -> f64) -> BTreeMap<u64, f64> {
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

/// The outcome of one paired comparison of MOSEAC against SEAC.
#[derive(Serialize)]
#[serde(untagged)]
enum Comparison {
    /// The statistics, on this many tasks.
    Done {
        tasks: usize,
        #[serde(flatten)]
        stats: PairedStats,
    },
    /// Why there are none.
    Missing { missing: String },
}

impl Comparison {
    /// Whether MOSEAC's mean is lower and the one-sided p below [`ALPHA`].
    fn verdict(&self) -> Option<(bool, bool)> {
        match self {
            Comparison::Done { stats, .. } => Some((
                stats.descriptives.a.mean < stats.descriptives.b.mean,
                stats.wilcoxon.p_less < ALPHA,
            )),
            Comparison::Missing { .. } => None,
        }
    }
}

/// The tasks every evaluated run of `runs` solved: with several seeds, a task counts as solved
/// by an algorithm only if each of its seeds reached the goal on it.
fn solved_tasks(runs: &[&Run]) -> BTreeSet<u64> {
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

/// The tasks a paired comparison of MOSEAC against SEAC runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Basis {
    /// Every task both were evaluated on, crashed and timed-out ones at their full cost.
    AllTasks,
    /// The tasks every seed of MOSEAC and every seed of SEAC solved: the paper's basis.
    SolvedByBoth,
}

/// MOSEAC's and SEAC's finished and evaluated runs, or why one of them has none.
fn moseac_and_seac<'a>(
    groups: &[(String, Vec<&'a Run>)],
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

/// The number of tasks every seed of MOSEAC and every seed of SEAC solved, if both were
/// evaluated.
fn solved_by_both(groups: &[(String, Vec<&Run>)]) -> Option<usize> {
    let (m, s) = moseac_and_seac(groups).ok()?;
    Some(solved_tasks(&m).intersection(&solved_tasks(&s)).count())
}

/// Pairs MOSEAC's and SEAC's per-task means (over seeds) of one column on the tasks of `basis`
/// and tests them.
fn compare(groups: &[(String, Vec<&Run>)], value: fn(&EvalRow) -> f64, basis: Basis) -> Comparison {
    let (m, s) = match moseac_and_seac(groups) {
        Ok(pair) => pair,
        Err(missing) => return Comparison::Missing { missing },
    };
    let keep: Option<BTreeSet<u64>> = match basis {
        Basis::AllTasks => None,
        Basis::SolvedByBoth => Some(
            solved_tasks(&m)
                .intersection(&solved_tasks(&s))
                .copied()
                .collect(),
        ),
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

/// Escapes text for a markdown table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// A number with three decimals, or `n/a`.
fn f3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "n/a".into()
    }
}

/// A p-value: three decimals, or scientific notation below 0.001.
fn pval(p: f64) -> String {
    if p.is_finite() && p < 1e-3 {
        format!("{p:.2e}")
    } else {
        f3(p)
    }
}

/// Mean and sample SD of finite values.
fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    let sd = if xs.len() > 1 {
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    (mean, sd)
}

/// Flattens a TOML table into dotted keys and their TOML text.
fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => {
                out.insert(key, other.to_string());
            }
        }
    }
}

/// A figure, drawn or not.
struct Figure {
    title: String,
    /// The file to show, relative to the report.
    file: String,
    /// Why it is missing, if it is.
    missing: Option<String>,
}

/// Draws every figure into `fig_dir`.
fn draw_figures(groups: &[(String, Vec<&Run>)], fig_dir: &Path, vts: Option<&Path>) -> Vec<Figure> {
    let mut figs = Vec::new();
    let mut add = |title: &str, stem: &str, result: Result<()>| {
        figs.push(Figure {
            title: title.to_owned(),
            file: format!("figures/{stem}.svg"),
            missing: result.err().map(|e| format!("{e:#}")),
        });
    };
    let curves = [
        (
            Metric::Return,
            "training_return",
            "Average return vs environment steps (paper's Fig. 1a)",
        ),
        (
            Metric::Energy,
            "training_energy",
            "Average energy (actions per episode) vs environment steps (paper's Fig. 1b)",
        ),
        (
            Metric::Time,
            "training_time",
            "Average episode time vs environment steps",
        ),
        (
            Metric::TaskReturn,
            "training_task_return",
            "Average task return (no penalties) vs environment steps",
        ),
        (
            Metric::SuccessRate,
            "training_success",
            "Success rate vs environment steps",
        ),
        (
            Metric::CrashRate,
            "training_crash",
            "Crash rate vs environment steps",
        ),
    ];
    for (metric, stem, title) in curves {
        let series: Vec<CurveSeries> = groups
            .iter()
            .map(|(algo, runs)| {
                let m: Vec<Vec<MetricsRow>> = runs.iter().map(|r| r.metrics.clone()).collect();
                CurveSeries::from_metrics(algo.clone(), &m, metric)
            })
            .collect();
        add(
            title,
            stem,
            figures::training_curves(&series, metric, &fig_dir.join(stem)),
        );
    }
    let alpha: Vec<figures::AlphaSeries> = groups
        .iter()
        .filter(|(a, _)| a == "moseac")
        .flat_map(|(_, runs)| runs.iter())
        .map(|r| {
            let label = match r.seed {
                Some(s) => format!("moseac seed {s}"),
                None => r.name.clone(),
            };
            (label, figures::alpha_points(&r.metrics))
        })
        .collect();
    add(
        "MOSEAC's alpha_m and alpha_eps over training",
        "alpha_schedule",
        if alpha.is_empty() {
            Err(anyhow::anyhow!("no finished MOSEAC run"))
        } else {
            figures::alpha_schedule(&alpha, &fig_dir.join("alpha_schedule"))
        },
    );
    for (value, stem, label, title) in [
        (
            (|r: &EvalRow| r.energy) as fn(&EvalRow) -> f64,
            "energy_raincloud",
            "energy (actions per task)",
            "Energy over the evaluation tasks (paper's Fig. 2a)",
        ),
        (
            |r: &EvalRow| r.time_s,
            "time_raincloud",
            "time per task (s)",
            "Time over the evaluation tasks (paper's Fig. 2b)",
        ),
    ] {
        let data: Vec<(String, Vec<f64>)> = groups
            .iter()
            .map(|(algo, runs)| {
                (
                    algo.clone(),
                    per_task_means(runs, value).into_values().collect(),
                )
            })
            .filter(|(_, v): &(String, Vec<f64>)| !v.is_empty())
            .collect();
        add(
            title,
            stem,
            if data.is_empty() {
                Err(anyhow::anyhow!("no evaluated run"))
            } else {
                figures::raincloud(&data, label, &fig_dir.join(stem))
            },
        );
    }
    for (algo, runs) in groups {
        let stem = format!("trajectory_{algo}");
        let result = match vts {
            None => Err(anyhow::anyhow!(
                "no vts binary (build it with `cargo build --release -p cli`, or pass --vts)"
            )),
            Some(v) if !v.exists() => Err(anyhow::anyhow!("{} does not exist", v.display())),
            Some(v) => rollout(v, &runs[0].dir, &fig_dir.join(format!("{stem}.svg"))),
        };
        add(
            &format!(
                "{algo}: example trajectory on the task {ROLLOUT_TASK} (agent x, y, goal x, y, obstacle x, y)"
            ),
            &stem,
            result,
        );
    }
    figs
}

/// Draws a trained policy's trajectory on [`ROLLOUT_TASK`] with `vts rollout --svg`.
fn rollout(vts: &Path, run: &Path, svg: &Path) -> Result<()> {
    let out = Command::new(vts)
        .arg("rollout")
        .arg("--run")
        .arg(run)
        .arg("--task")
        .arg(ROLLOUT_TASK)
        .arg("--svg")
        .arg(svg)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .with_context(|| format!("cannot start {}", vts.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        anyhow::bail!(
            "vts rollout failed ({}): {}",
            out.status,
            err.lines().last().unwrap_or("").trim()
        );
    }
    if !svg.exists() {
        anyhow::bail!("vts rollout exited 0 but wrote no {}", svg.display());
    }
    Ok(())
}

/// The headline numbers of a report, written as `summary.json`.
#[derive(Serialize)]
struct Summary {
    profile: Option<Profile>,
    commit: String,
    machine: String,
    runs: Vec<RunSummary>,
    evaluation: BTreeMap<String, EvalSummary>,
    moseac_vs_seac_energy: Comparison,
    moseac_vs_seac_time: Comparison,
    supports_paper_energy: Option<bool>,
    supports_paper_time: Option<bool>,
    /// MOSEAC's share of (seed, task) evaluation episodes that reached the goal.
    moseac_success_rate: Option<f64>,
    /// SEAC's share of (seed, task) evaluation episodes that reached the goal.
    seac_success_rate: Option<f64>,
    /// The tasks every seed of MOSEAC and every seed of SEAC solved.
    tasks_solved_by_both: Option<usize>,
    /// Energy over the tasks both solved (the paper's basis, not the verdict's).
    moseac_vs_seac_energy_solved: Comparison,
    /// Time over the tasks both solved (the paper's basis, not the verdict's).
    moseac_vs_seac_time_solved: Comparison,
    /// The comparison `supports_paper_*` rest on: always `all_tasks` (see [`verdict`]).
    verdict_basis: &'static str,
    /// Whether the budget was below the paper's and the policies do not both solve
    /// [`SOLVED_RATE`] of the tasks, so the report warns that the run is no evidence.
    budget_warning: bool,
}

/// One run's line in `summary.json`.
#[derive(Serialize)]
struct RunSummary {
    name: String,
    algo: String,
    seed: Option<i64>,
    status: String,
    steps: Option<u64>,
    total_steps: Option<i64>,
    wall_time_s: Option<f64>,
    evaluated_tasks: Option<usize>,
}

/// One algorithm's evaluation over the tasks, pooled over seeds: `success_rate` is the share of
/// (seed, task) episodes that reached the goal.
#[derive(Serialize)]
struct EvalSummary {
    seeds: usize,
    tasks: usize,
    success_rate: f64,
    /// The tasks every seed solved.
    tasks_solved: usize,
    crash_rate: f64,
    energy_mean: f64,
    energy_sd: f64,
    time_mean: f64,
    time_sd: f64,
    return_mean: f64,
    task_return_mean: f64,
}

fn eval_summary(runs: &[&Run]) -> Option<EvalSummary> {
    let rows: Vec<&EvalRow> = runs
        .iter()
        .filter_map(|r| r.eval.as_ref())
        .flatten()
        .collect();
    if rows.is_empty() {
        return None;
    }
    let col = |f: fn(&EvalRow) -> f64| rows.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let frac =
        |f: fn(&EvalRow) -> bool| rows.iter().filter(|r| f(r)).count() as f64 / rows.len() as f64;
    let (energy_mean, energy_sd) = mean_sd(&col(|r| r.energy));
    let (time_mean, time_sd) = mean_sd(&col(|r| r.time_s));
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
        return_mean: mean_sd(&col(|r| r.episode_return)).0,
        task_return_mean: mean_sd(&col(|r| r.task_return)).0,
    })
}

/// The report's verdict on the paper's two claims, from the all-task comparisons.
///
/// The verdict always rests on [`Basis::AllTasks`], never on [`Basis::SolvedByBoth`], and the
/// rule does not switch with the run's success rates. Keeping only the tasks both solved selects
/// tasks by the policies' own outcome: a policy that times out on the hard tasks has exactly
/// those dropped, and a 500-action timeout is the largest energy cost there is. Over all tasks
/// each failure counts at the cost it had, no task is chosen after the fact, and when both
/// policies solve every task the two comparisons are the same. The solved-pairs comparison is
/// what to hold beside the paper's means, which are over solved tasks, so the report gives it in
/// the headline and beside the paper's numbers, not as the verdict.
fn verdict(energy: &Comparison, time: &Comparison) -> &'static str {
    match (energy.verdict(), time.verdict()) {
        (Some((true, true)), Some((true, true))) => {
            "This run supports both of the paper's claims: MOSEAC uses significantly less energy and time than SEAC."
        }
        (Some((true, true)), _) => "This run supports the paper's claim on energy but not on time.",
        (_, Some((true, true))) => "This run supports the paper's claim on time but not on energy.",
        (None, None) => {
            "This run cannot test the paper's claims: MOSEAC and SEAC were not both trained and evaluated."
        }
        _ => "This run does not support the paper's claims on energy or time.",
    }
}

/// A success rate as a percentage, or `not evaluated`.
fn rate(x: Option<f64>) -> String {
    x.map_or("not evaluated".to_owned(), |r| format!("{:.1}%", 100.0 * r))
}

/// One sentence on the comparisons over the tasks both solved, for the headline.
fn solved_sentence(energy: &Comparison, time: &Comparison) -> String {
    let part = |c: &Comparison, unit: &str| match c {
        Comparison::Done { stats, .. } => format!(
            "MOSEAC {}{unit} against SEAC {}{unit} (one-sided p = {})",
            f3(stats.descriptives.a.mean),
            f3(stats.descriptives.b.mean),
            pval(stats.wilcoxon.p_less)
        ),
        Comparison::Missing { missing } => format!("no statistics ({missing})"),
    };
    let tasks = match (energy, time) {
        (Comparison::Done { tasks, .. }, _) | (_, Comparison::Done { tasks, .. }) => {
            format!("the {tasks} tasks both solved")
        }
        _ => "the tasks both solved".to_owned(),
    };
    format!(
        "Over {tasks} (the paper's basis), energy is {} and time {}.",
        part(energy, " actions"),
        part(time, " s")
    )
}

/// The plain sentence on one claim.
fn claim_sentence(quantity: &str, c: &Comparison) -> String {
    match c {
        Comparison::Missing { missing } => {
            format!("On {quantity} this run cannot say: {missing}.")
        }
        Comparison::Done { stats, tasks } => {
            let (a, b) = (stats.descriptives.a.mean, stats.descriptives.b.mean);
            let p = stats.wilcoxon.p_less;
            let (lower, sig) = (a < b, p < ALPHA);
            let nums = format!(
                "MOSEAC {} against SEAC {} over {tasks} tasks, one-sided Wilcoxon p = {}",
                f3(a),
                f3(b),
                pval(p)
            );
            match (lower, sig) {
                (true, true) => format!(
                    "On {quantity} this run **supports** the paper: MOSEAC is significantly lower ({nums})."
                ),
                (true, false) => format!(
                    "On {quantity} this run points the paper's way but **does not support** it: \
                     MOSEAC is lower, not significantly ({nums})."
                ),
                (false, _) => format!(
                    "On {quantity} this run **does not support** the paper: MOSEAC is not lower ({nums})."
                ),
            }
        }
    }
}

/// Rebuilds `<dir>/report.md`, `<dir>/summary.json` and `<dir>/figures/` from the runs under
/// `<dir>/runs/`, returning the report's path. `vts` draws the example trajectories; without it
/// the report says they were not drawn.
pub fn build(root: &Path, dir: &Path, vts: Option<&Path>) -> Result<PathBuf> {
    let mut notes = Vec::new();
    let manifest = match Manifest::load(dir) {
        Ok(m) => m,
        Err(e) => {
            notes.push(format!("{MANIFEST}: {e:#}"));
            None
        }
    };
    let runs = load_runs(&dir.join("runs"), &mut notes)?;
    let groups = by_algo(&runs);
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir)
        .with_context(|| format!("cannot create {}", fig_dir.display()))?;
    let figs = draw_figures(&groups, &fig_dir, vts);
    let energy = compare(&groups, |r| r.energy, Basis::AllTasks);
    let time = compare(&groups, |r| r.time_s, Basis::AllTasks);
    let energy_solved = compare(&groups, |r| r.energy, Basis::SolvedByBoth);
    let time_solved = compare(&groups, |r| r.time_s, Basis::SolvedByBoth);
    let both_solved = solved_by_both(&groups);
    let evaluation: BTreeMap<String, EvalSummary> = groups
        .iter()
        .filter_map(|(algo, rs)| Some((algo.clone(), eval_summary(rs)?)))
        .collect();
    let success = |algo: &str| evaluation.get(algo).map(|e| e.success_rate);
    let (moseac_rate, seac_rate) = (success("moseac"), success("seac"));
    let both_solve = [moseac_rate, seac_rate]
        .iter()
        .all(|r| r.is_some_and(|r| r >= SOLVED_RATE));

    let (commit, machine, when) = match &manifest {
        Some(m) => (
            m.commit.clone(),
            m.machine.clone(),
            "when the matrix started",
        ),
        None => (
            experiments::commit(root),
            experiments::machine(),
            "when this report was built",
        ),
    };

    let ve = energy.verdict();
    let vt = time.verdict();
    let all_tasks = match &energy {
        Comparison::Done { tasks, .. } => format!("all {tasks} tasks"),
        Comparison::Missing { .. } => "all tasks".to_owned(),
    };
    // Without both algorithms there is no comparison to rest on, nor any tasks both solved.
    let comparable = moseac_and_seac(&groups).is_ok();
    let overall = if comparable {
        format!(
            "{} The verdict rests on the comparison over {all_tasks}, crashed and timed-out \
             ones included, not on the tasks both solved.",
            verdict(&energy, &time)
        )
    } else {
        verdict(&energy, &time).to_owned()
    };

    let budgets: BTreeSet<i64> = runs.iter().filter_map(Run::total_steps).collect();
    let max_budget = budgets.iter().max().copied();
    let short_budget = max_budget.filter(|&b| b < PAPER_STEPS as i64);
    let budget_fraction = |b: i64| 100.0 * b as f64 / PAPER_STEPS as f64;
    let rates = format!("MOSEAC {}, SEAC {}", rate(moseac_rate), rate(seac_rate));
    // On less than the paper's budget the policies may be barely trained: say so in the headline
    // itself, not only further down, so that nobody quotes it as a replication. Once both solve
    // at least SOLVED_RATE of the tasks they are trained to the task, and the budget is a fact
    // to state, not a reason to dismiss the comparison.
    let warn_budget = short_budget.is_some() && !both_solve;
    let budget_sentence = match short_budget {
        Some(b) if both_solve => Some(format!(
            "These policies trained for {b} steps ({:.1}% of the paper's budget), and both \
             solve at least {:.0}% of the evaluation tasks.",
            budget_fraction(b),
            100.0 * SOLVED_RATE
        )),
        Some(b) => Some(format!(
            "But these policies trained for {b} steps ({:.1}% of the paper's budget) and \
             do not both solve {:.0}% of the evaluation tasks ({rates}), so this checks the \
             pipeline; it is no evidence for or against the paper.",
            budget_fraction(b),
            100.0 * SOLVED_RATE
        )),
        None => None,
    };
    let success_of = |algo: &str| match evaluation.get(algo) {
        Some(e) => format!("{} of {}", rate(Some(e.success_rate)), e.tasks),
        None => "not evaluated".to_owned(),
    };
    let mut headline = vec![
        format!(
            "Success on the evaluation tasks (pooled over seeds): MOSEAC {}, SEAC {}{}.",
            success_of("moseac"),
            success_of("seac"),
            both_solved.map_or(String::new(), |k| format!(
                "; both solved {k} tasks on every seed"
            )),
        ),
        overall.clone(),
    ];
    if comparable {
        headline.push(solved_sentence(&energy_solved, &time_solved));
    }
    headline.extend(budget_sentence);
    let headline = headline.join(" ");
    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# MOSEAC reproduction report\n");
    let _ = writeln!(
        w,
        "The paper's Section 5: MOSEAC, SEAC, CTCO and SAC at 20 Hz and 60 Hz trained on the \
         navigation task, then the paired evaluation of MOSEAC against SEAC on the same {EVAL_TASKS} \
         tasks (Appendix D). Rebuild this file with `cargo xtask report {}`.\n",
        dir.display()
    );
    match short_budget {
        Some(b) if both_solve => {
            let _ = writeln!(
                w,
                "> **Budget.** These runs trained for at most {b} environment steps each, \
                 {:.1}% of the paper's {PAPER_STEPS}. Both policies solve at least {:.0}% of \
                 the evaluation tasks ({rates}, pooled over seeds).\n",
                budget_fraction(b),
                100.0 * SOLVED_RATE
            );
        }
        Some(b) => {
            let _ = writeln!(
                w,
                "> **Budget warning.** These runs trained for at most {b} environment steps each, \
                 {:.1}% of the paper's {PAPER_STEPS}, and their success rates on the evaluation \
                 tasks are {rates} (pooled over seeds), not both at least {:.0}%. Policies that do not \
                 both solve the task reliably cannot reproduce the paper's numbers, so the figures \
                 and tests below check the pipeline end to end, not the paper's claims.\n",
                budget_fraction(b),
                100.0 * SOLVED_RATE
            );
        }
        None => {}
    }

    let _ = writeln!(
        w,
        "**Result:** {headline} See [the paper beside this run](#the-paper-beside-this-run).\n"
    );

    // What ran.
    let _ = writeln!(w, "## What ran\n");
    let _ = writeln!(w, "| | |\n| --- | --- |");
    match &manifest {
        Some(m) => {
            let _ = writeln!(w, "| profile | `{}` |", m.profile);
            // Manifests written before presets existed read as the paper's (serde default).
            // A profile may override some of the preset's values: say so where the preset is.
            let overridden = m
                .settings
                .iter()
                .any(|s| s.key.starts_with("--set ") && !s.key.starts_with("--set train."));
            let _ = writeln!(
                w,
                "| preset | `{}`{} |",
                m.preset,
                if overridden {
                    ", with the profile's `--set` overrides below"
                } else {
                    ""
                }
            );
            let _ = writeln!(w, "| algorithms | {} |", m.algos.join(", "));
            let _ = writeln!(w, "| seeds per algorithm | {} |", m.seeds);
            let _ = writeln!(w, "| runs at a time | {} |", m.jobs);
            if let Some(t) = m.wall_time_s {
                let _ = writeln!(w, "| wall time of the matrix | {:.0} s |", t);
            }
            if m.emitted {
                let _ = writeln!(w, "| where | prepared for Slurm (`--emit slurm`) |");
            }
        }
        None => {
            let _ = writeln!(w, "| profile | unknown (no {MANIFEST}) |");
        }
    }
    let _ = writeln!(w, "| commit | `{}` ({when}) |", cell(&commit));
    let _ = writeln!(w, "| machine | {} ({when}) |", cell(&machine));
    let _ = writeln!(
        w,
        "| evaluation | {EVAL_TASKS} tasks, `vts eval --seed {EVAL_SEED}`, the same for every algorithm |\n"
    );
    if let Some(m) = &manifest {
        let _ = writeln!(w, "Every value the `{}` profile sets:\n", m.profile);
        let _ = writeln!(w, "| Setting | Value | Why |\n| --- | --- | --- |");
        for s in &m.settings {
            let _ = writeln!(
                w,
                "| `{}` | `{}` | {} |",
                cell(&s.key),
                cell(&s.value),
                cell(&s.note)
            );
        }
        let _ = writeln!(w);
    }
    if let Some(m) = &manifest {
        let left_out: Vec<&str> = experiments::Algo::ALL
            .iter()
            .map(|a| a.name())
            .filter(|a| !m.algos.iter().any(|x| x == a))
            .collect();
        if !left_out.is_empty() {
            let _ = writeln!(
                w,
                "**Not run in this matrix:** {}. The paper trains every algorithm for \
                 {PAPER_STEPS} steps, and the published code's curves of CTCO and the fixed-rate \
                 SAC baselines need about that many to level off; this matrix says nothing about \
                 them.\n",
                left_out.join(", ")
            );
        }
    }
    let _ = writeln!(w, "### Runs\n");
    let _ = writeln!(
        w,
        "| Run | Status | Steps | Budget | Wall time (s) | Last eval: return | success | temperature | critic loss | actor loss | Evaluated tasks |"
    );
    let _ = writeln!(
        w,
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    let opt = |x: Option<f64>| x.map_or("".to_owned(), f3);
    let mut run_summaries = Vec::new();
    for r in &runs {
        let last = r.metrics.last();
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            cell(&r.name),
            cell(&r.status.label()),
            last.map_or(String::new(), |l| l.step.to_string()),
            r.total_steps().map_or(String::new(), |s| s.to_string()),
            last.map_or(String::new(), |l| format!("{:.0}", l.wall_time_s)),
            opt(last.map(|l| l.avg_return)),
            opt(last.map(|l| l.success_rate)),
            opt(last.map(|l| l.temperature)),
            opt(last.and_then(|l| l.critic_loss)),
            opt(last.and_then(|l| l.actor_loss)),
            r.eval
                .as_ref()
                .map_or("not evaluated".to_owned(), |e| e.len().to_string()),
        );
        run_summaries.push(RunSummary {
            name: r.name.clone(),
            algo: r.algo.clone(),
            seed: r.seed,
            status: r.status.label(),
            steps: last.map(|l| l.step),
            total_steps: r.total_steps(),
            wall_time_s: last.map(|l| l.wall_time_s),
            evaluated_tasks: r.eval.as_ref().map(Vec::len),
        });
    }
    if runs.is_empty() {
        let _ = writeln!(
            w,
            "| (no runs under {}) | | | | | | | | | | |",
            dir.join("runs").display()
        );
    }
    let _ = writeln!(w);

    // Hyperparameters.
    let _ = writeln!(w, "## Hyperparameters\n");
    let configs: Vec<(String, BTreeMap<String, String>)> = groups
        .iter()
        .filter_map(|(algo, rs)| {
            let c = rs.iter().find_map(|r| r.config.as_ref())?;
            let mut flat = BTreeMap::new();
            flat.insert("seed".to_owned(), String::new());
            flatten("", c, &mut flat);
            let seeds: Vec<String> = rs
                .iter()
                .filter_map(|r| r.seed.map(|s| s.to_string()))
                .collect();
            flat.insert("seed".to_owned(), seeds.join(", "));
            Some((algo.clone(), flat))
        })
        .collect();
    if configs.is_empty() {
        let _ = writeln!(w, "No finished run has a `config.toml`.\n");
    } else {
        let _ = writeln!(
            w,
            "From each finished run's resolved `config.toml` (the seeds of all its runs in the `seed` row).\n"
        );
        let keys: BTreeSet<&String> = configs.iter().flat_map(|(_, c)| c.keys()).collect();
        let _ = write!(w, "| Key |");
        for (a, _) in &configs {
            let _ = write!(w, " {a} |");
        }
        let _ = write!(w, "\n| --- |");
        for _ in &configs {
            let _ = write!(w, " --- |");
        }
        let _ = writeln!(w);
        for k in keys {
            let _ = write!(w, "| `{k}` |");
            for (_, c) in &configs {
                let _ = write!(w, " {} |", c.get(k).map_or("—".to_owned(), |v| cell(v)));
            }
            let _ = writeln!(w);
        }
        let _ = writeln!(w);
    }

    // Figures.
    let _ = writeln!(w, "## Figures\n");
    let _ = writeln!(
        w,
        "Each figure is in `figures/` as SVG and PNG (trajectories SVG only).\n"
    );
    for f in &figs {
        match &f.missing {
            None => {
                let _ = writeln!(w, "### {}\n\n![{}]({})\n", f.title, cell(&f.title), f.file);
            }
            Some(why) => {
                let kind = if f.file.contains("trajectory_") {
                    "trajectory"
                } else {
                    "figure"
                };
                let _ = writeln!(w, "### {}\n\n{kind} not drawn: {}\n", f.title, cell(why));
            }
        }
    }

    // Evaluation.
    let _ = writeln!(w, "## Evaluation on the {EVAL_TASKS} tasks\n");
    let _ = writeln!(
        w,
        "Pooled over seeds. Energy is the number of actions per task, time the episode's duration; \
         every task counts, crashed and timed-out ones included. Success is the share of \
         (seed, task) episodes that reached the goal; a task counts as solved only if every seed \
         solved it.\n"
    );
    let _ = writeln!(
        w,
        "| Algorithm | Seeds | Tasks | Success | Solved by every seed | Crash | Energy mean (SD) | Time mean (SD), s | Return | Task return |"
    );
    let _ = writeln!(
        w,
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for (algo, _) in &groups {
        if let Some(e) = evaluation.get(algo) {
            let _ = writeln!(
                w,
                "| {algo} | {} | {} | {} | {} | {} | {} ({}) | {} ({}) | {} | {} |",
                e.seeds,
                e.tasks,
                f3(e.success_rate),
                e.tasks_solved,
                f3(e.crash_rate),
                f3(e.energy_mean),
                f3(e.energy_sd),
                f3(e.time_mean),
                f3(e.time_sd),
                f3(e.return_mean),
                f3(e.task_return_mean)
            );
        } else {
            let _ = writeln!(w, "| {algo} | not evaluated | | | | | | | | |");
        }
    }
    let _ = writeln!(w);

    // Statistics.
    let seeds_note = if groups.iter().any(|(_, rs)| rs.len() > 1) {
        "per-task means over seeds"
    } else {
        "one seed each"
    };
    let solved_tasks_note = match both_solved {
        Some(k) => format!("the {k} tasks both solved"),
        None => "the tasks both solved".to_owned(),
    };
    for (basis, title, intro, e, t) in [
        (
            Basis::AllTasks,
            format!("MOSEAC against SEAC on {all_tasks} (the paper's Tables 3-5)"),
            "Every task both were evaluated on, crashed and timed-out ones at their full cost. \
             **The verdict rests on this comparison.**",
            &energy,
            &time,
        ),
        (
            Basis::SolvedByBoth,
            format!("MOSEAC against SEAC on {solved_tasks_note} (the paper's basis)"),
            "Only the tasks that every seed of MOSEAC and every seed of SEAC solved: the basis of \
             the paper's means. These tables are beside the verdict, not its basis: keeping the \
             solved tasks drops the ones a policy failed, which are its most expensive.",
            &energy_solved,
            &time_solved,
        ),
    ] {
        let _ = writeln!(w, "## {title}\n");
        let _ = writeln!(
            w,
            "{intro} Paired by task ({seeds_note}); differences are MOSEAC - SEAC, so a negative \
             z and a small one-sided p favour MOSEAC.\n"
        );
        let on = match basis {
            Basis::AllTasks => "all tasks",
            Basis::SolvedByBoth => "tasks both solved",
        };
        for (quantity, c) in [("Energy (actions per task)", e), ("Time (s per task)", t)] {
            let _ = writeln!(w, "### {quantity}, {on}\n");
            match c {
                Comparison::Done { stats: s, .. } => {
                    // The tables' own headings are one level down.
                    let _ = writeln!(
                        w,
                        "{}",
                        stats::markdown(s, "MOSEAC", "SEAC").replace("### ", "#### ")
                    );
                }
                Comparison::Missing { missing } => {
                    let _ = writeln!(w, "No statistics: {missing}.\n");
                }
            }
        }
    }

    // Paper beside ours.
    let _ = writeln!(w, "## The paper beside this run\n");
    let _ = writeln!(
        w,
        "| Quantity | | MOSEAC mean (SD) | SEAC mean (SD) | Wilcoxon z | one-sided p |\n| --- | --- | ---: | ---: | ---: | ---: |"
    );
    let solved_label = format!("this run, {solved_tasks_note}");
    let all_label = format!("this run, {all_tasks}");
    for (row, solved, all) in [
        (&PAPER[0], &energy_solved, &energy),
        (&PAPER[1], &time_solved, &time),
    ] {
        let _ = writeln!(
            w,
            "| {} | paper | {} ({}) | {} ({}) | {} | {} |",
            row.quantity,
            f3(row.moseac.0),
            f3(row.moseac.1),
            f3(row.seac.0),
            f3(row.seac.1),
            f3(row.z),
            f3(row.p)
        );
        for (label, c) in [(&solved_label, solved), (&all_label, all)] {
            match c {
                Comparison::Done { stats: s, .. } => {
                    let (a, b) = (&s.descriptives.a, &s.descriptives.b);
                    let _ = writeln!(
                        w,
                        "| | {label} | {} ({}) | {} ({}) | {} | {} |",
                        f3(a.mean),
                        f3(a.sd),
                        f3(b.mean),
                        f3(b.sd),
                        f3(s.wilcoxon.z),
                        pval(s.wilcoxon.p_less)
                    );
                }
                Comparison::Missing { .. } => {
                    let _ = writeln!(w, "| | {label} | n/a | n/a | n/a | n/a |");
                }
            }
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's means are over the tasks its policies solved (3.12 actions with SD 0.42 \
         cannot include a single 500-action timeout), so the row to hold beside them is this \
         run's tasks both solved; the all-task row counts every failure at its full cost, and the \
         verdict below rests on it. The paper's p-values are one-sided, quoted as published (for \
         energy, the normal approximation of its z = -1.823 would give 0.034); ours are the \
         one-sided p of the Wilcoxon test above, SciPy's method.\n"
    );
    let _ = writeln!(w, "**{overall}**\n");
    let _ = writeln!(w, "- {}", claim_sentence("energy", &energy));
    let _ = writeln!(w, "- {}", claim_sentence("time", &time));
    if comparable {
        let _ = writeln!(w, "- {}", solved_sentence(&energy_solved, &time_solved));
    }
    match short_budget {
        Some(b) if both_solve => {
            let _ = writeln!(
                w,
                "- The budget was {:.1}% of the paper's; both policies solve at least {:.0}% of the \
                 tasks ({rates}).",
                budget_fraction(b),
                100.0 * SOLVED_RATE
            );
        }
        Some(_) => {
            let _ = writeln!(
                w,
                "- The budget was smaller than the paper's and the policies do not both solve \
                 {:.0}% of the tasks ({rates}), so neither outcome says much about the paper itself.",
                100.0 * SOLVED_RATE
            );
        }
        None => {}
    }
    let _ = writeln!(w);

    if !notes.is_empty() {
        let _ = writeln!(w, "## Notes\n");
        for n in &notes {
            let _ = writeln!(w, "- {}", cell(n));
        }
        let _ = writeln!(w);
    }

    let report = dir.join("report.md");
    std::fs::write(&report, &md).with_context(|| format!("cannot write {}", report.display()))?;
    let summary = Summary {
        profile: manifest.as_ref().map(|m| m.profile),
        commit,
        machine,
        runs: run_summaries,
        evaluation,
        supports_paper_energy: ve.map(|(l, s)| l && s),
        supports_paper_time: vt.map(|(l, s)| l && s),
        moseac_vs_seac_energy: energy,
        moseac_vs_seac_time: time,
        moseac_success_rate: moseac_rate,
        seac_success_rate: seac_rate,
        tasks_solved_by_both: both_solved,
        moseac_vs_seac_energy_solved: energy_solved,
        moseac_vs_seac_time_solved: time_solved,
        verdict_basis: "all_tasks",
        budget_warning: warn_budget,
    };
    let path = dir.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dir_must_be_a_results_folder() {
        let scratch = std::env::temp_dir().join(format!("xtask-report-dir-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).unwrap();
        let args = |dir: PathBuf| Args { dir, vts: None };
        let err = |dir: PathBuf| format!("{:#}", args(dir).validate().unwrap_err());
        let missing = err(scratch.join("nowhere"));
        assert!(
            missing.starts_with("DIR ") && missing.contains("no folder there"),
            "{missing}"
        );
        let no_runs = err(scratch.clone());
        assert!(
            no_runs.starts_with("DIR ") && no_runs.contains("has no runs/"),
            "{no_runs}"
        );
        std::fs::create_dir_all(scratch.join("runs")).unwrap();
        args(scratch.clone()).validate().unwrap();
        std::fs::remove_dir_all(&scratch).ok();
    }

    #[test]
    fn flattening_gives_dotted_keys() {
        let t: toml::Table = "a = 1\n[sac]\nhidden = [256, 256]\n[sac.entropy.auto]\ninit = 0.12\n"
            .parse()
            .unwrap();
        let mut out = BTreeMap::new();
        flatten("", &t, &mut out);
        assert_eq!(out["a"], "1");
        assert_eq!(out["sac.hidden"], "[256, 256]");
        assert_eq!(out["sac.entropy.auto.init"], "0.12");
    }

    #[test]
    fn algorithms_sort_in_the_papers_order() {
        let mut names = vec!["sac-60hz", "zeta", "seac", "moseac", "ctco", "sac-20hz"];
        names.sort_by_key(|n| algo_rank(n));
        assert_eq!(
            names,
            ["moseac", "seac", "ctco", "sac-20hz", "sac-60hz", "zeta"]
        );
    }
}
