//! The sensitivity of a sweep: each point's final evaluation, per algorithm, as the mean over
//! seeds with its 95% band ([`Band`]), and the figure of one metric against the swept values.
//!
//! A seed's numbers come from its `eval.csv` ([`SeedResult::of`]): the share of evaluation tasks
//! it solved, and its mean energy and time over the tasks it solved (the paper's basis: a failed
//! task's 500 actions would swamp the mean of the solved ones). A seed that solved nothing has
//! no energy or time; the band of that metric leaves it out and says how many seeds remain.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use vts_plot::{FONT, render};

use crate::figures::algorithm_colour;
use crate::figures::style::{
    AXIS_DESC_SIZE, LEGEND_WIDTH, TICK_SIZE, TITLE_SIZE, draw_legend, format_tick, padded,
    push_seed_notes, seed_glyph,
};
use crate::runs::{Group, Run, algo_rank};
use crate::stats::mean_var;
use crate::sweep::Point;

/// One evaluated seed's final numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedResult {
    /// The share of its evaluation tasks that reached the goal.
    pub success_rate: f64,
    /// Its mean number of actions over the tasks it solved (NaN if it solved none).
    pub energy: f64,
    /// Its mean episode time over the tasks it solved, in seconds (NaN if it solved none).
    pub time_s: f64,
}

impl SeedResult {
    /// The numbers of an evaluated run, or `None` if it has no evaluation rows.
    pub fn of(run: &Run) -> Option<SeedResult> {
        let eval = run.eval.as_ref().filter(|e| !e.is_empty())?;
        let solved: Vec<_> = eval.iter().filter(|r| r.success).collect();
        let mean = |f: fn(&vts_run::EvalRow) -> f64| {
            if solved.is_empty() {
                f64::NAN
            } else {
                solved.iter().map(|r| f(r)).sum::<f64>() / solved.len() as f64
            }
        };
        Some(SeedResult {
            success_rate: solved.len() as f64 / eval.len() as f64,
            energy: mean(|r| r.energy),
            time_s: mean(|r| r.time_s),
        })
    }
}

/// The mean over seeds of one number and its 95% band, mean ± 1.96 standard errors with the
/// sample standard deviation, as the training curves' bands are.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// The mean of the finite values.
    pub mean: f64,
    /// The lower end of the band (the mean with a single seed).
    pub lo: f64,
    /// The upper end of the band (the mean with a single seed).
    pub hi: f64,
    /// The number of seeds with a finite value.
    pub n: usize,
}

impl Band {
    /// The band of the finite values in `xs`, or `None` if there are none.
    pub fn of(xs: &[f64]) -> Option<Band> {
        let xs: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
        if xs.is_empty() {
            return None;
        }
        let (mean, var) = mean_var(&xs);
        let n = xs.len();
        let half = if n >= 2 {
            1.96 * (var / n as f64).sqrt()
        } else {
            0.0
        };
        Some(Band {
            mean,
            lo: mean - half,
            hi: mean + half,
            n,
        })
    }
}

/// The metrics the sensitivity figures and table show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepMetric {
    /// The share of evaluation tasks solved.
    Success,
    /// Actions per solved task (the paper's energy).
    Energy,
    /// Seconds per solved task.
    Time,
}

impl SweepMetric {
    /// Every metric, in the report's order.
    pub const ALL: [SweepMetric; 3] = [Self::Success, Self::Energy, Self::Time];

    /// The figure's file stem under `figures/`.
    pub fn stem(self) -> &'static str {
        match self {
            Self::Success => "sweep_success",
            Self::Energy => "sweep_energy",
            Self::Time => "sweep_time",
        }
    }

    /// The figure's title.
    pub fn title(self) -> &'static str {
        match self {
            Self::Success => "Final success rate",
            Self::Energy => "Actions per solved task (energy)",
            Self::Time => "Time per solved task",
        }
    }

    /// The y axis's label.
    pub fn axis_label(self) -> &'static str {
        match self {
            Self::Success => "success rate",
            Self::Energy => "actions",
            Self::Time => "seconds",
        }
    }

    /// The metric of one seed.
    pub fn value(self, s: &SeedResult) -> f64 {
        match self {
            Self::Success => s.success_rate,
            Self::Energy => s.energy,
            Self::Time => s.time_s,
        }
    }
}

/// One algorithm at one point: its evaluated seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AlgoAtPoint {
    /// The algorithm, as `vts` names it.
    pub algo: String,
    /// Each evaluated seed's numbers.
    pub seeds: Vec<SeedResult>,
}

impl AlgoAtPoint {
    /// The band of one metric over the seeds.
    pub fn band(&self, metric: SweepMetric) -> Option<Band> {
        let xs: Vec<f64> = self.seeds.iter().map(|s| metric.value(s)).collect();
        Band::of(&xs)
    }
}

/// One point of the sweep and what each algorithm's seeds reached there.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// The point.
    pub point: Point,
    /// The algorithms with at least one evaluated, finished seed, in the paper's order.
    pub algos: Vec<AlgoAtPoint>,
}

impl PointResult {
    /// The results of one point from its finished runs grouped by algorithm.
    pub fn of(point: &Point, groups: &[Group<'_>]) -> PointResult {
        let mut algos: Vec<AlgoAtPoint> = groups
            .iter()
            .map(|(algo, runs)| AlgoAtPoint {
                algo: algo.clone(),
                seeds: runs.iter().filter_map(|r| SeedResult::of(r)).collect(),
            })
            .filter(|a| !a.seeds.is_empty())
            .collect();
        algos.sort_by_key(|a| algo_rank(&a.algo));
        PointResult {
            point: point.clone(),
            algos,
        }
    }

    /// The point's values alone, for an axis tick: `1e-3`, or `1e-3, 2e-4` on a grid.
    pub fn tick(&self) -> String {
        self.point
            .sets
            .iter()
            .map(|(_, v)| v.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// One algorithm's line across the points: (point index, band) where it has one.
fn series(points: &[PointResult], metric: SweepMetric) -> Vec<(String, Vec<(usize, Band)>)> {
    let mut names: Vec<String> = points
        .iter()
        .flat_map(|p| p.algos.iter().map(|a| a.algo.clone()))
        .collect();
    names.sort_by_key(|n| algo_rank(n));
    names.dedup();
    names
        .into_iter()
        .map(|name| {
            let line = points
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    let a = p.algos.iter().find(|a| a.algo == name)?;
                    Some((i, a.band(metric)?))
                })
                .collect();
            (name, line)
        })
        .collect()
}

/// Draws one metric against the sweep's points (`stem.svg` and `stem.png`): the points evenly
/// spaced in the sweep's order with their values as ticks, one line of means per algorithm and
/// its 95% band over seeds. `axis` names the x axis (the swept keys).
pub fn figure(points: &[PointResult], metric: SweepMetric, axis: &str, stem: &Path) -> Result<()> {
    let lines = series(points, metric);
    if lines.iter().all(|(_, l)| l.is_empty()) {
        bail!("no evaluated point to plot for {}", stem.display());
    }
    let ticks: Vec<String> = points.iter().map(PointResult::tick).collect();
    render(
        stem,
        (1000, 600),
        |root| draw(root, &lines, &ticks, metric, axis),
        |root| draw(root, &lines, &ticks, metric, axis),
    )
}

/// Draws the sensitivity figure on one backend.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    lines: &[(String, Vec<(usize, Band)>)],
    ticks: &[String],
    metric: SweepMetric,
    axis: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let bands = lines.iter().flat_map(|(_, l)| l.iter().map(|(_, b)| b));
    let (mut y0, mut y1) = (f64::MAX, f64::MIN);
    for b in bands {
        y0 = y0.min(b.lo);
        y1 = y1.max(b.hi);
    }
    let (y0, y1) = if metric == SweepMetric::Success {
        let (lo, hi) = padded(y0.max(0.0), y1.min(1.0), 0.08);
        (lo.max(0.0), hi.min(1.0).max(lo + 0.05))
    } else {
        padded(y0, y1, 0.08)
    };
    let n = ticks.len();
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption(metric.title(), (FONT, TITLE_SIZE))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), y0..y1)?;
    let span = y1 - y0;
    chart
        .configure_mesh()
        .x_desc(axis)
        .y_desc(metric.axis_label())
        .x_labels(n.max(2) * 2 + 1)
        .x_label_formatter(&|v| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                ticks[i as usize].clone()
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| format_tick(*v, span))
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .disable_x_mesh()
        .max_light_lines(1)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    let mut entries = Vec::new();
    let mut max_seeds = 0;
    for (k, (name, line)) in lines.iter().enumerate() {
        if line.is_empty() {
            continue;
        }
        let colour = algorithm_colour(name, k);
        let seeds = line.iter().map(|(_, b)| b.n).max().unwrap_or(1);
        max_seeds = max_seeds.max(seeds);
        if seeds > 1 {
            let mut poly: Vec<(f64, f64)> = line.iter().map(|(i, b)| (*i as f64, b.hi)).collect();
            poly.extend(line.iter().rev().map(|(i, b)| (*i as f64, b.lo)));
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                colour.mix(0.2).filled(),
            )))?;
        }
        chart.draw_series(LineSeries::new(
            line.iter().map(|(i, b)| (*i as f64, b.mean)),
            colour.stroke_width(2),
        ))?;
        chart.draw_series(
            line.iter()
                .map(|(i, b)| Circle::new((*i as f64, b.mean), 5, colour.filled())),
        )?;
        let label = if seeds == 1 {
            format!("{name} (1 seed)")
        } else {
            format!("{name} ({seeds} seeds)")
        };
        entries.push((seed_glyph(seeds, colour), label));
    }
    push_seed_notes(&mut entries, max_seeds);
    draw_legend(&legend, 80, &entries)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runs::by_algo;
    use crate::runs::tests::run;

    fn point(psi: &str) -> Point {
        Point {
            sets: vec![("reward.psi".into(), psi.into())],
        }
    }

    #[test]
    fn a_seed_counts_its_solved_share_and_its_means_over_the_solved_tasks() {
        let r = run(
            "moseac",
            0,
            10,
            &[
                (0, true, 3.0, 1.0),
                (1, true, 5.0, 2.0),
                (2, false, 500.0, 25.0),
                (3, false, 500.0, 25.0),
            ],
        );
        let s = SeedResult::of(&r).unwrap();
        assert_eq!((s.success_rate, s.energy, s.time_s), (0.5, 4.0, 1.5));
        let none = SeedResult::of(&run("moseac", 0, 10, &[(0, false, 500.0, 25.0)])).unwrap();
        assert_eq!(none.success_rate, 0.0);
        assert!(none.energy.is_nan() && none.time_s.is_nan());
        let mut unevaluated = run("moseac", 0, 10, &[]);
        assert!(SeedResult::of(&unevaluated).is_none());
        unevaluated.eval = None;
        assert!(SeedResult::of(&unevaluated).is_none());
    }

    #[test]
    fn the_band_is_the_mean_and_1_96_standard_errors_of_the_finite_values() {
        // 1 and 3: mean 2, sample SD sqrt(2), standard error 1.
        let b = Band::of(&[1.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((b.mean, b.n), (2.0, 2));
        assert!((b.lo - 0.04).abs() < 1e-12 && (b.hi - 3.96).abs() < 1e-12);
        let one = Band::of(&[5.0]).unwrap();
        assert_eq!((one.lo, one.mean, one.hi, one.n), (5.0, 5.0, 5.0, 1));
        assert!(Band::of(&[f64::NAN]).is_none() && Band::of(&[]).is_none());
    }

    #[test]
    fn a_point_pools_each_algorithms_seeds_and_the_lines_skip_what_is_missing() {
        let runs_a = [
            run("seac", 0, 10, &[(0, true, 4.0, 2.0), (1, true, 6.0, 2.0)]),
            run(
                "moseac",
                0,
                10,
                &[(0, true, 3.0, 1.0), (1, false, 500.0, 25.0)],
            ),
            run("moseac", 1, 10, &[(0, true, 5.0, 3.0), (1, true, 5.0, 3.0)]),
        ];
        let runs_b = [run("moseac", 0, 10, &[(0, false, 500.0, 25.0)])];
        let a = PointResult::of(&point("1e-3"), &by_algo(&runs_a));
        let b = PointResult::of(&point("1e-2"), &by_algo(&runs_b));
        assert_eq!(
            a.algos.iter().map(|x| x.algo.as_str()).collect::<Vec<_>>(),
            ["moseac", "seac"]
        );
        let m = a.algos[0].band(SweepMetric::Success).unwrap();
        assert_eq!((m.mean, m.n), (0.75, 2));
        assert_eq!(a.algos[0].band(SweepMetric::Energy).unwrap().mean, 4.0);
        assert_eq!(a.tick(), "1e-3");
        let lines = series(&[a, b], SweepMetric::Energy);
        // MOSEAC solved nothing at the second point: no energy there; SEAC did not run there.
        assert_eq!(lines[0].0, "moseac");
        assert_eq!(lines[0].1.iter().map(|(i, _)| *i).collect::<Vec<_>>(), [0]);
        assert_eq!(lines[1].0, "seac");
        assert_eq!(lines[1].1.len(), 1);
        let success = series(
            &[PointResult::of(&point("1e-2"), &by_algo(&runs_b))],
            SweepMetric::Success,
        );
        assert_eq!(success[0].1[0].1.mean, 0.0);
    }

    #[test]
    fn a_figure_without_an_evaluated_point_is_refused() {
        let empty = PointResult {
            point: point("1e-3"),
            algos: Vec::new(),
        };
        let err = figure(
            &[empty],
            SweepMetric::Success,
            "reward.psi",
            Path::new("nowhere/sweep_success"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("no evaluated point"), "{err}");
    }
}
