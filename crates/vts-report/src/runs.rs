//! The runs of a results folder as the report sees them: each `runs/<algo>__seed<k>/` read
//! through `vts-run` ([`Run`]), and the finished ones grouped by algorithm in the paper's order.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use vts_run::{Algo, EvalRow, MetricsRow, Status};

/// One run folder as loaded.
#[derive(Debug, Clone)]
pub struct Run {
    /// The folder's name, such as `moseac__seed0`.
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// The algorithm, from `config.toml` or else from the folder's name.
    pub algo: String,
    /// The seed, from `config.toml` or else from the folder's name.
    pub seed: Option<i64>,
    /// What the `status` file says.
    pub status: Status,
    /// The resolved configuration, if it reads.
    pub config: Option<toml::Table>,
    /// The rows of `metrics.csv` (none if it is missing or does not read).
    pub metrics: Vec<MetricsRow>,
    /// The rows of `eval.csv`, if the run was evaluated.
    pub eval: Option<Vec<EvalRow>>,
}

impl Run {
    /// The configured budget, in environment steps.
    pub fn total_steps(&self) -> Option<i64> {
        self.config
            .as_ref()?
            .get("total_steps")
            .and_then(toml::Value::as_integer)
    }

    /// Whether training completed its steps.
    pub fn finished(&self) -> bool {
        self.status == Status::Finished
    }
}

/// One algorithm's finished runs: its name and its runs, by seed.
pub type Group<'a> = (String, Vec<&'a Run>);

/// The sort key of an algorithm name: the paper's order, then others by name.
pub fn algo_rank(name: &str) -> (usize, String) {
    let rank = name
        .parse::<Algo>()
        .ok()
        .map_or(Algo::ALL.len(), |a| a as usize);
    (rank, name.to_owned())
}

/// Loads every run folder under `runs_dir`, noting what cannot be read.
pub fn load_runs(runs_dir: &Path, notes: &mut Vec<String>) -> Result<Vec<Run>> {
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
        let (dir_algo, dir_seed) = vts_run::parse_run_name(&name);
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
            vts_run::read_metrics(&metrics_path).unwrap_or_else(|e| {
                notes.push(format!("{name}: {:#}", anyhow::Error::from(e)));
                Vec::new()
            })
        } else {
            Vec::new()
        };
        let eval_path = dir.join(vts_run::files::EVAL);
        let eval = if eval_path.exists() {
            vts_run::read_eval(&eval_path)
                .map_err(|e| notes.push(format!("{name}: {:#}", anyhow::Error::from(e))))
                .ok()
        } else {
            None
        };
        runs.push(Run {
            status: Status::read(&dir),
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
pub fn by_algo(runs: &[Run]) -> Vec<Group<'_>> {
    let mut map: BTreeMap<(usize, String), Vec<&Run>> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.finished()) {
        map.entry(algo_rank(&r.algo)).or_default().push(r);
    }
    map.into_iter().map(|((_, name), v)| (name, v)).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    /// Writes `runs` as finished, evaluated run folders under `runs_dir`.
    pub(crate) fn write_runs(runs_dir: &std::path::Path, runs: &[Run]) {
        for run in runs {
            let d = runs_dir.join(&run.name);
            std::fs::create_dir_all(&d).unwrap();
            let config = toml::to_string(run.config.as_ref().unwrap()).unwrap();
            std::fs::write(d.join(vts_run::files::CONFIG), config).unwrap();
            vts_run::Status::Finished.write(&d).unwrap();
            let mut w = vts_run::MetricsWriter::create(&d.join(vts_run::files::METRICS)).unwrap();
            for row in &run.metrics {
                w.write(row).unwrap();
            }
            vts_run::write_eval(&d.join(vts_run::files::EVAL), run.eval.as_ref().unwrap()).unwrap();
        }
    }

    /// A finished run of `algo` and `seed` with these evaluation rows `(task, success, energy,
    /// time)` and a budget of `steps`, as if loaded from a folder.
    pub(crate) fn run(algo: &str, seed: i64, steps: i64, eval: &[(u64, bool, f64, f64)]) -> Run {
        let config: toml::Table = format!(
            "algo = \"{algo}\"\nseed = {seed}\ntotal_steps = {steps}\n[sac]\nhidden = [256, 256]\n"
        )
        .parse()
        .unwrap();
        Run {
            name: format!("{algo}__seed{seed}"),
            dir: PathBuf::from(format!("runs/{algo}__seed{seed}")),
            algo: algo.to_owned(),
            seed: Some(seed),
            status: Status::Finished,
            config: Some(config),
            metrics: vec![MetricsRow {
                step: steps as u64,
                wall_time_s: 42.4,
                avg_return: 12.5,
                success_rate: 0.75,
                temperature: 0.2,
                critic_loss: Some(0.5),
                ..MetricsRow::default()
            }],
            eval: Some(
                eval.iter()
                    .map(|&(task_id, success, energy, time_s)| EvalRow {
                        task_id,
                        success,
                        crash: false,
                        energy,
                        time_s,
                        episode_return: 45.0 - energy,
                        task_return: if success { 45.0 } else { 0.0 },
                    })
                    .collect(),
            ),
        }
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

    #[test]
    fn groups_hold_only_finished_runs_in_the_papers_order() {
        let mut stopped = run("moseac", 1, 100, &[]);
        stopped.status = Status::Stopped;
        let runs = vec![
            run("seac", 0, 100, &[]),
            run("moseac", 0, 100, &[]),
            stopped,
            run("moseac", 2, 100, &[]),
        ];
        let groups = by_algo(&runs);
        let names: Vec<(&str, Vec<&str>)> = groups
            .iter()
            .map(|(a, rs)| (a.as_str(), rs.iter().map(|r| r.name.as_str()).collect()))
            .collect();
        assert_eq!(
            names,
            [
                ("moseac", vec!["moseac__seed0", "moseac__seed2"]),
                ("seac", vec!["seac__seed0"])
            ]
        );
    }

    #[test]
    fn loading_reads_config_status_and_rows_and_notes_what_does_not_read() {
        let root = std::env::temp_dir().join(format!("vts-report-runs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let good = root.join("seac__seed3");
        let bad = root.join("odd");
        std::fs::create_dir_all(&good).unwrap();
        std::fs::create_dir_all(&bad).unwrap();
        std::fs::write(
            good.join("config.toml"),
            "algo = \"seac\"\nseed = 3\ntotal_steps = 9\n",
        )
        .unwrap();
        std::fs::write(good.join("status"), "finished\n").unwrap();
        std::fs::write(
            good.join("eval.csv"),
            "task_id,success,crash,energy,time_s,return,task_return\n0,1,0,3,0.92,40.5,45\n",
        )
        .unwrap();
        std::fs::write(bad.join("config.toml"), "algo = ").unwrap();
        std::fs::write(bad.join("eval.csv"), "task_id\nx\n").unwrap();
        let mut notes = Vec::new();
        let runs = load_runs(&root, &mut notes).unwrap();
        assert_eq!(runs.len(), 2);
        let seac = &runs[0];
        assert_eq!((seac.algo.as_str(), seac.seed), ("seac", Some(3)));
        assert!(seac.finished());
        assert_eq!(seac.total_steps(), Some(9));
        assert_eq!(seac.eval.as_ref().map(Vec::len), Some(1));
        let odd = &runs[1];
        assert_eq!((odd.algo.as_str(), odd.seed), ("odd", None));
        assert_eq!(odd.status, Status::Missing);
        assert!(odd.eval.is_none());
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(
            notes[0].starts_with("odd: config.toml does not parse"),
            "{notes:?}"
        );
        assert!(
            notes[1].starts_with("odd: ") && notes[1].contains("eval.csv"),
            "{notes:?}"
        );
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn loads_csv_with_empty_cells() {
        let dir = std::env::temp_dir().join(format!("vts-report-rows-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let metrics = dir.join("metrics.csv");
        std::fs::write(
            &metrics,
            "step,wall_time_s,avg_return,avg_task_return,avg_energy,avg_time_s,success_rate,\
             crash_rate,alpha_m,alpha_eps,temperature,critic_loss,actor_loss\n\
             0,0.5,-10,-8,12,1.2,0,0.1,,,1,,\n\
             1000,9.5,20,25,4,0.9,0.8,0.05,1.0,0.01,0.2,0.5,-3.0\n",
        )
        .unwrap();
        let rows = vts_run::read_metrics(&metrics).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].alpha_m, None);
        assert_eq!(rows[0].critic_loss, None);
        assert_eq!(rows[1].alpha_eps, Some(0.01));
        assert_eq!(
            crate::figures::alpha_points(&rows),
            vec![(1000.0, 1.0, 0.01)]
        );

        let eval = dir.join("eval.csv");
        std::fs::write(
            &eval,
            "task_id,success,crash,energy,time_s,return,task_return\n\
             0,1,0,3,0.92,40.5,45\n\
             1,0,1,5,1.1,-500,-500\n",
        )
        .unwrap();
        let rows = vts_run::read_eval(&eval).unwrap();
        assert!(rows[0].success && !rows[0].crash);
        assert_eq!(rows[1].episode_return, -500.0);

        // A bad cell names the file and the line.
        std::fs::write(
            &eval,
            "task_id,success,crash,energy,time_s,return,task_return\n\
             0,1,0,3,0.92,40.5,45\n\
             1,2,0,x,1.1,-500,-500\n",
        )
        .unwrap();
        let err = vts_run::read_eval(&eval).unwrap_err().to_string();
        assert!(err.contains("eval.csv") && err.contains("line 3"), "{err}");
        // A missing column is named.
        std::fs::write(&eval, "task_id,success,energy\n0,1,3\n").unwrap();
        let err = vts_run::read_eval(&eval).unwrap_err().to_string();
        assert!(err.contains("crash") && err.contains("line 1"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
