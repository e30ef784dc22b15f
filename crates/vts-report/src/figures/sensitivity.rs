//! The sensitivity figure of a sweep: one metric against the swept values, a line of means per
//! algorithm with its 95% band over seeds (the data from [`crate::sensitivity`]).

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use vts_plot::{FONT, render};

use super::palette::algorithm_colour;
use super::style::{
    AXIS_DESC_SIZE, LEGEND_WIDTH, TICK_SIZE, TITLE_SIZE, draw_legend, format_tick, padded,
    push_seed_notes, seed_entry,
};
use crate::sensitivity::{Band, PointResult, SweepMetric, series};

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
        entries.push(seed_entry(name, seeds, colour));
    }
    push_seed_notes(&mut entries, max_seeds);
    draw_legend(&legend, 80, &entries)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use vts_run::sweep::Point;

    #[test]
    fn a_figure_without_an_evaluated_point_is_refused() {
        let empty = PointResult {
            point: Point {
                sets: vec![("reward.psi".into(), "1e-3".into())],
            },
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
