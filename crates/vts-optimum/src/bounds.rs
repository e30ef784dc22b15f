//! The bounds CSV (`cargo xtask bounds`): one [`BoundsRow`] per task, written and read with
//! `csv` so that its columns exist once, and the [`Summary`] printed beside it.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vts_env::{EnvConfig, Task, evaluation_tasks};

use crate::search::{Optimum, SearchConfig, optima};

/// The columns of the bounds CSV, in order.
pub const BOUNDS_COLUMNS: [&str; 6] = [
    "task_id",
    "lower_bound_s",
    "plan_time_s",
    "plan_actions",
    "fewest_actions",
    "found",
];

/// One row of the bounds CSV: the optimum of one task of an evaluation set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundsRow {
    /// The task's index in the seeded evaluation set (the `task_id` of `eval.csv`).
    pub task_id: u64,
    /// The closed-form lower bound on the time to the goal, in seconds (`inf` when the agent
    /// cannot move).
    pub lower_bound_s: f64,
    /// The time of the shortest plan found, in seconds; empty when none reached the goal.
    pub plan_time_s: Option<f64>,
    /// The number of actions the shortest plan takes; empty when none reached the goal.
    pub plan_actions: Option<u32>,
    /// The fewest actions of any plan found that reaches the goal; empty when none did.
    pub fewest_actions: Option<u32>,
    /// Whether the search found a plan that reaches the goal.
    pub found: bool,
}

impl BoundsRow {
    /// The row of task `task_id` from its optimum.
    pub fn of(task_id: u64, optimum: &Optimum) -> BoundsRow {
        BoundsRow {
            task_id,
            lower_bound_s: optimum.lower_bound_s,
            plan_time_s: optimum.best.as_ref().map(|b| b.time_s),
            plan_actions: optimum.best.as_ref().map(|b| b.actions as u32),
            fewest_actions: optimum.fewest_actions.map(|f| f as u32),
            found: optimum.found(),
        }
    }
}

/// A bounds CSV could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing failed, or a row does not fit the format.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
    /// The header is not [`BOUNDS_COLUMNS`].
    #[error("{}: the header is {found:?}, not {:?}", path.display(), BOUNDS_COLUMNS)]
    Header {
        /// The file.
        path: PathBuf,
        /// The header found.
        found: Vec<String>,
    },
}

/// The environment a run was trained and evaluated in: the `[env]` table of its resolved
/// configuration (a run's `config.toml`, or `configs/<algo>.toml`), the default for the keys it
/// leaves out, and the default environment when it has no `[env]` table.
///
/// ```
/// let run: toml::Table = "algo = \"moseac\"\n[env]\nsurface = \"snow\"\n".parse().unwrap();
/// assert_eq!(vts_optimum::run_env(&run).unwrap().mu(), 0.28);
/// let err = vts_optimum::run_env(&"[env]\nmas = 1.0".parse().unwrap()).unwrap_err();
/// assert!(err.contains("mas"), "{err}");
/// ```
pub fn run_env(config: &toml::Table) -> Result<EnvConfig, String> {
    let env: EnvConfig = match config.get("env") {
        Some(table) => table
            .clone()
            .try_into()
            .map_err(|e| format!("its [env] table: {e}"))?,
        None => EnvConfig::default(),
    };
    env.validate()
        .map_err(|e| format!("its [env] table: {e}"))?;
    Ok(env)
}

/// The optimum of the evaluation set `evaluation_tasks(seed, n, config)`, the tasks `vts eval
/// --seed SEED --tasks N` evaluates a run on (with the run's environment), one row per task in
/// order, searched on `threads` threads.
///
/// # Panics
///
/// As [`optima`](crate::optima) does.
pub fn evaluation_bounds(
    seed: u64,
    n: usize,
    config: &EnvConfig,
    search: &SearchConfig,
    threads: usize,
) -> Vec<BoundsRow> {
    let tasks: Vec<Task> = evaluation_tasks(seed, n, config);
    optima(&tasks, config, search, threads)
        .iter()
        .enumerate()
        .map(|(i, o)| BoundsRow::of(i as u64, o))
        .collect()
}

/// Writes `rows` to `out` (a file or standard output) with a header.
pub fn write_bounds<W: std::io::Write>(out: W, rows: &[BoundsRow]) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    for row in rows {
        w.serialize(row)?;
    }
    if rows.is_empty() {
        w.write_record(BOUNDS_COLUMNS)?;
    }
    w.flush()?;
    Ok(())
}

/// Writes `rows` to the file at `path`.
pub fn write_bounds_file(path: &Path, rows: &[BoundsRow]) -> Result<(), Error> {
    let err = |source| Error::Csv {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::create(path).map_err(|e| err(e.into()))?;
    write_bounds(file, rows).map_err(err)
}

/// Reads the bounds CSV at `path`, checking its header.
pub fn read_bounds(path: &Path) -> Result<Vec<BoundsRow>, Error> {
    let err = |source| Error::Csv {
        path: path.to_owned(),
        source,
    };
    let mut r = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(err)?;
    let header: Vec<String> = r
        .headers()
        .map_err(err)?
        .iter()
        .map(str::to_owned)
        .collect();
    if header != BOUNDS_COLUMNS {
        return Err(Error::Header {
            path: path.to_owned(),
            found: header,
        });
    }
    r.deserialize().collect::<Result<_, _>>().map_err(err)
}

/// The headline numbers of a set of rows, as `cargo xtask bounds` prints them.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// The number of tasks.
    pub tasks: usize,
    /// The tasks with a plan found.
    pub found: usize,
    /// The mean lower bound over the tasks with a plan, in seconds.
    pub mean_lower_bound_s: f64,
    /// The mean plan time over the tasks with a plan, in seconds.
    pub mean_plan_time_s: f64,
    /// The mean of the fewest actions over the tasks with a plan.
    pub mean_fewest_actions: f64,
    /// The number of tasks whose fewest actions is 1, 2, ... (index 0 is one action).
    pub fewest_histogram: Vec<usize>,
    /// The tasks whose plan time is within 1 ms of the lower bound: solved exactly.
    pub exact: usize,
}

impl Summary {
    /// The summary of `rows`.
    pub fn of(rows: &[BoundsRow]) -> Summary {
        let with: Vec<&BoundsRow> = rows.iter().filter(|r| r.plan_time_s.is_some()).collect();
        let mean = |f: &dyn Fn(&BoundsRow) -> f64| {
            if with.is_empty() {
                f64::NAN
            } else {
                with.iter().map(|r| f(r)).sum::<f64>() / with.len() as f64
            }
        };
        let mut fewest_histogram = Vec::new();
        for f in with.iter().filter_map(|r| r.fewest_actions) {
            let i = (f as usize).max(1) - 1;
            if fewest_histogram.len() <= i {
                fewest_histogram.resize(i + 1, 0);
            }
            fewest_histogram[i] += 1;
        }
        Summary {
            tasks: rows.len(),
            found: with.len(),
            mean_lower_bound_s: mean(&|r| r.lower_bound_s),
            mean_plan_time_s: mean(&|r| r.plan_time_s.unwrap_or(f64::NAN)),
            mean_fewest_actions: mean(&|r| f64::from(r.fewest_actions.unwrap_or(0))),
            fewest_histogram,
            exact: with
                .iter()
                .filter(|r| r.plan_time_s.is_some_and(|t| t - r.lower_bound_s <= 1e-3))
                .count(),
        }
    }
}

impl fmt::Display for Summary {
    /// A few lines: plans found, the means, the distribution of the fewest actions.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "tasks: {}, plan found: {}", self.tasks, self.found)?;
        writeln!(
            f,
            "mean lower bound {:.3} s, mean plan time {:.3} s (ratio {:.3}), mean fewest actions {:.3}",
            self.mean_lower_bound_s,
            self.mean_plan_time_s,
            self.mean_plan_time_s / self.mean_lower_bound_s,
            self.mean_fewest_actions
        )?;
        let hist: Vec<String> = self
            .fewest_histogram
            .iter()
            .enumerate()
            .map(|(i, n)| format!("{} action{}: {n}", i + 1, if i == 0 { "" } else { "s" }))
            .collect();
        writeln!(f, "fewest actions: {}", hist.join(", "))?;
        write!(
            f,
            "plan time within 1 ms of the lower bound (optimal): {} tasks",
            self.exact
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<BoundsRow> {
        vec![
            BoundsRow {
                task_id: 0,
                lower_bound_s: 0.5,
                plan_time_s: Some(0.6),
                plan_actions: Some(2),
                fewest_actions: Some(1),
                found: true,
            },
            BoundsRow {
                task_id: 1,
                lower_bound_s: 0.7,
                plan_time_s: Some(0.7),
                plan_actions: Some(2),
                fewest_actions: Some(2),
                found: true,
            },
            BoundsRow {
                task_id: 2,
                lower_bound_s: f64::INFINITY,
                plan_time_s: None,
                plan_actions: None,
                fewest_actions: None,
                found: false,
            },
        ]
    }

    #[test]
    fn rows_round_trip_through_the_file_with_the_documented_header() {
        let dir = std::env::temp_dir().join(format!("vts-optimum-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bounds.csv");
        write_bounds_file(&path, &rows()).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().next().unwrap(), BOUNDS_COLUMNS.join(","));
        assert_eq!(text.lines().nth(3).unwrap(), "2,inf,,,,false");
        assert_eq!(read_bounds(&path).unwrap(), rows());
        std::fs::write(&path, "task_id,lower_bound_s\n0,1.0\n").unwrap();
        let err = read_bounds(&path).unwrap_err().to_string();
        assert!(err.contains("the header is"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_summary_counts_the_tasks_with_a_plan() {
        let s = Summary::of(&rows());
        assert_eq!((s.tasks, s.found, s.exact), (3, 2, 1));
        assert!((s.mean_plan_time_s - 0.65).abs() < 1e-12);
        assert!((s.mean_lower_bound_s - 0.6).abs() < 1e-12);
        assert_eq!(s.mean_fewest_actions, 1.5);
        assert_eq!(s.fewest_histogram, vec![1, 1]);
        let text = s.to_string();
        assert!(
            text.contains("fewest actions: 1 action: 1, 2 actions: 1"),
            "{text}"
        );
    }
}
