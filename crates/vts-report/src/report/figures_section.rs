//! The report's figures: which ones it draws from the runs ([`draw`]), and the section that
//! shows them or says why one is missing.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use vts_run::{EvalRow, MetricsRow};

use super::context::{Figure, Report};
use crate::comparison::solved_pairs;
use crate::evaluation::per_task_means;
use crate::figures::{self, CurveSeries, Metric};
use crate::manifest::ROLLOUT_TASK;
use crate::markdown::cell;
use crate::runs::Group;

/// The training curves: the metric, the file stem and the heading.
const CURVES: [(Metric, &str, &str); 6] = [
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

/// Draws every figure into `fig_dir`: the training curves, MOSEAC's coefficients, the
/// rainclouds of the evaluation, and each algorithm's example trajectory (with `vts`).
pub fn draw(groups: &[Group<'_>], fig_dir: &Path, vts: Option<&Path>) -> Vec<Figure> {
    let mut figs = Vec::new();
    let mut add = |title: &str, stem: &str, result: Result<()>| {
        figs.push(Figure {
            title: title.to_owned(),
            file: format!("figures/{stem}.svg"),
            missing: result.err().map(|e| format!("{e:#}")),
        });
    };
    for (metric, stem, title) in CURVES {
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
    // The same over the tasks both MOSEAC and SEAC solved, the paper's basis: on all tasks a
    // few 500-action timeouts stretch the axis and flatten the solved tasks' distribution.
    let solved = solved_pairs(groups);
    for (value, stem, label, title) in [
        (
            (|r: &EvalRow| r.energy) as fn(&EvalRow) -> f64,
            "energy_raincloud_solved",
            "energy (actions per task)",
            "Energy over the tasks both MOSEAC and SEAC solved (the paper's basis)",
        ),
        (
            |r: &EvalRow| r.time_s,
            "time_raincloud_solved",
            "time per task (s)",
            "Time over the tasks both MOSEAC and SEAC solved (the paper's basis)",
        ),
    ] {
        let result = match &solved {
            Err(why) => Err(anyhow::anyhow!("{why}")),
            Ok(tasks) if tasks.is_empty() => Err(anyhow::anyhow!("no task solved by both")),
            Ok(tasks) => {
                let data: Vec<(String, Vec<f64>)> = groups
                    .iter()
                    .filter(|(algo, _)| algo == "moseac" || algo == "seac")
                    .map(|(algo, runs)| {
                        let means = per_task_means(runs, value);
                        let kept = tasks.iter().filter_map(|t| means.get(t).copied());
                        (algo.clone(), kept.collect())
                    })
                    .collect();
                figures::raincloud(&data, label, &fig_dir.join(stem))
            }
        };
        add(title, stem, result);
    }
    for (algo, runs) in groups {
        let stem = format!("trajectory_{algo}");
        let result = match vts {
            None => Err(anyhow::anyhow!(
                "no vts binary (build it with `cargo build --release -p cli`, or pass --vts)"
            )),
            Some(v) if !v.exists() => Err(anyhow::anyhow!("{} does not exist", v.display())),
            Some(v) => figures::rollout(v, &runs[0].dir, &fig_dir.join(format!("{stem}.svg"))),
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

/// `## Figures`: each figure under its heading, or why it was not drawn.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "## Figures\n");
    let _ = writeln!(
        w,
        "Each figure is in `figures/` as SVG and PNG (trajectories SVG only).\n"
    );
    for f in &r.figures {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    #[test]
    fn every_figure_is_drawn_or_says_why_not() {
        let dir = std::env::temp_dir().join(format!("vts-report-figures-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let runs = runs(12_000);
        let groups = crate::runs::by_algo(&runs);
        let figs = draw(&groups, &dir, None);
        let names: Vec<&str> = figs.iter().map(|f| f.file.as_str()).collect();
        assert_eq!(
            names,
            [
                "figures/training_return.svg",
                "figures/training_energy.svg",
                "figures/training_time.svg",
                "figures/training_task_return.svg",
                "figures/training_success.svg",
                "figures/training_crash.svg",
                "figures/alpha_schedule.svg",
                "figures/energy_raincloud.svg",
                "figures/time_raincloud.svg",
                "figures/energy_raincloud_solved.svg",
                "figures/time_raincloud_solved.svg",
                "figures/trajectory_moseac.svg",
                "figures/trajectory_seac.svg",
            ]
        );
        // One metrics row with no alpha values: the schedule has nothing to plot.
        let missing: Vec<(&str, &str)> = figs
            .iter()
            .filter_map(|f| Some((f.file.as_str(), f.missing.as_deref()?)))
            .collect();
        assert_eq!(missing.len(), 3, "{missing:?}");
        assert!(
            missing[0].1.starts_with("no alpha values to plot"),
            "{missing:?}"
        );
        assert!(missing[1].1.starts_with("no vts binary"), "{missing:?}");
        for stem in [
            "training_return",
            "energy_raincloud",
            "time_raincloud",
            "energy_raincloud_solved",
            "time_raincloud_solved",
        ] {
            for ext in ["svg", "png"] {
                assert!(dir.join(format!("{stem}.{ext}")).is_file(), "{stem}.{ext}");
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_section_shows_a_drawn_figure_and_says_why_one_is_not() {
        let (runs, m) = (runs(12_000), manifest());
        let mut r = report(&runs, &m);
        r.figures = vec![
            Figure {
                title: "Energy | over tasks".into(),
                file: "figures/energy_raincloud.svg".into(),
                missing: None,
            },
            Figure {
                title: "moseac: example trajectory".into(),
                file: "figures/trajectory_moseac.svg".into(),
                missing: Some("no vts binary".into()),
            },
        ];
        let mut md = String::new();
        write(&r, &mut md);
        assert!(
            md.contains(
                "### Energy | over tasks\n\n![Energy \\| over tasks](figures/energy_raincloud.svg)\n"
            ),
            "{md}"
        );
        assert!(
            md.contains("### moseac: example trajectory\n\ntrajectory not drawn: no vts binary\n"),
            "{md}"
        );
    }
}
