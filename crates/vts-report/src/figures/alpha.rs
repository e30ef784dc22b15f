//! MOSEAC's reward coefficients over training: `alpha_m` and `alpha_eps`, one line per run.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use vts_plot::{FONT, render};
use vts_run::MetricsRow;

use super::palette::{algorithm_colour, series_colour};
use super::style::{
    AXIS_DESC_SIZE, Glyph, LEGEND_WIDTH, TICK_SIZE, TITLE_SIZE, draw_legend, format_steps,
    format_tick, padded,
};

/// One run's coefficient schedule: its label and its `(environment step, alpha_m, alpha_eps)`
/// points.
pub type AlphaSeries = (String, Vec<(f64, f64, f64)>);

/// The `(step, alpha_m, alpha_eps)` rows of a MOSEAC run's metrics, leaving out rows where
/// either coefficient is missing.
pub fn alpha_points(rows: &[MetricsRow]) -> Vec<(f64, f64, f64)> {
    rows.iter()
        .filter_map(|r| Some((r.step as f64, r.alpha_m?, r.alpha_eps?)))
        .collect()
}

/// Draws MOSEAC's coefficients over training, `alpha_m` in the upper panel and `alpha_eps` in
/// the lower one, one line per series (such as one per seed), writing `stem.svg` and
/// `stem.png` (1000 × 720 px).
///
/// Each series is a label and its `(environment step, alpha_m, alpha_eps)` points; non-finite
/// values are skipped.
pub fn alpha_schedule(series: &[AlphaSeries], stem: &Path) -> Result<()> {
    if series.iter().all(|(_, pts)| pts.is_empty()) {
        bail!("no alpha values to plot for {}", stem.display());
    }
    render(
        stem,
        (1000, 720),
        |root| draw_alpha(root, series),
        |root| draw_alpha(root, series),
    )
}

/// Draws the coefficient-schedule figure on one backend.
fn draw_alpha<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[AlphaSeries],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root_t = root.margin(12, 0, 0, 0).titled(
        "MOSEAC reward coefficients during training",
        (FONT, TITLE_SIZE),
    )?;
    let (plots, legend) = root_t.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let panels = plots.split_evenly((2, 1));
    let (mut x0, mut x1) = (0.0f64, f64::MIN);
    for (_, pts) in series {
        for p in pts {
            if p.0.is_finite() {
                x0 = x0.min(p.0);
                x1 = x1.max(p.0);
            }
        }
    }
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let same_colour_labels = series.len() > 1
        && series
            .iter()
            .map(|(l, _)| algorithm_colour(l, 0))
            .collect::<Vec<_>>()
            .windows(2)
            .all(|w| w[0] == w[1]);
    let colour_of = |i: usize, label: &str| {
        if same_colour_labels {
            // Several runs of one algorithm (seeds): tell them apart.
            series_colour(i)
        } else {
            algorithm_colour(label, i)
        }
    };
    let descs = [
        "alpha_m (task-reward weight)",
        "alpha_eps (per-action penalty)",
    ];
    for (k, panel) in panels.iter().enumerate() {
        let pick = |p: &(f64, f64, f64)| if k == 0 { p.1 } else { p.2 };
        let (mut y0, mut y1) = (f64::MAX, f64::MIN);
        for (_, pts) in series {
            for p in pts {
                let v = pick(p);
                if v.is_finite() && p.0.is_finite() {
                    y0 = y0.min(v);
                    y1 = y1.max(v);
                }
            }
        }
        let (y0, y1) = padded(y0, y1, 0.06);
        let span = y1 - y0;
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(if k == 1 { 55 } else { 30 })
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let x_fmt = |v: &f64| format_steps(*v);
        let y_fmt = |v: &f64| format_tick(*v, span);
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(descs[k])
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, TICK_SIZE))
            .axis_desc_style((FONT, AXIS_DESC_SIZE - 2))
            .max_light_lines(1)
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215));
        if k == 1 {
            mesh.x_desc("environment steps");
        }
        mesh.draw()?;
        for (i, (label, pts)) in series.iter().enumerate() {
            let colour = colour_of(i, label);
            let line: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| p.0.is_finite() && pick(p).is_finite())
                .map(|p| (p.0, pick(p)))
                .collect();
            chart.draw_series(LineSeries::new(line, colour.stroke_width(2)))?;
        }
    }
    let entries: Vec<(Glyph, String)> = series
        .iter()
        .enumerate()
        .map(|(i, (label, _))| (Glyph::Line(colour_of(i, label)), label.clone()))
        .collect();
    draw_legend(&legend, 60, &entries)?;
    root.present()?;
    Ok(())
}
