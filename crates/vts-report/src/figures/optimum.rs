//! Policy time against the optimal plan's time: one dot per solved task, one colour per
//! algorithm, and the diagonal where a policy would be as quick as the best plan found.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use vts_plot::{FONT, render};

use super::palette::algorithm_colour;
use super::style::{AXIS_DESC_SIZE, Glyph, LEGEND_WIDTH, TICK_SIZE, TITLE_SIZE, draw_legend};

/// One algorithm's dots: its label and, per task it solved, `(plan time, policy time)` in
/// seconds.
pub type OptimumSeries = (String, Vec<(f64, f64)>);

/// Draws the policy's time (y) against the best plan's time (x) on each task, one colour per
/// algorithm, with the diagonal y = x (as quick as the plan) and the line y = 2 x, writing
/// `stem.svg` and `stem.png` (900 x 700 px). Both axes start at zero.
pub fn optimum_scatter(series: &[OptimumSeries], stem: &Path) -> Result<()> {
    let finite = |&(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
    if series.iter().all(|(_, pts)| !pts.iter().any(finite)) {
        bail!("no solved task with a plan to plot for {}", stem.display());
    }
    render(
        stem,
        (900, 700),
        |root| draw(root, series),
        |root| draw(root, series),
    )
}

/// Draws the figure on one backend.
fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, series: &[OptimumSeries]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    // From zero, so that a dot's height reads as a multiple of the plan's time; the policy's
    // axis is taller (policies take longer), so the two axes have their own ranges.
    let top = |f: fn(&(f64, f64)) -> f64| {
        let m = series
            .iter()
            .flat_map(|(_, pts)| pts.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(f)
            .fold(0.0f64, f64::max);
        if m > 0.0 { m * 1.04 } else { 1.0 }
    };
    let (x_hi, y_hi) = (top(|p| p.0), top(|p| p.1));
    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption("Policy time against the best plan's", (FONT, TITLE_SIZE))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..x_hi, 0.0..y_hi)?;
    chart
        .configure_mesh()
        .x_desc("best plan found (s)")
        .y_desc("policy (s, mean over seeds)")
        .x_label_formatter(&|v| format!("{v:.1}"))
        .y_label_formatter(&|v| format!("{v:.1}"))
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .max_light_lines(1)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;
    let grey = RGBColor(90, 90, 90);
    let light = RGBColor(170, 170, 170);
    // y = x, as quick as the plan, and y = 2 x, twice as long, each up to the frame.
    for (k, colour) in [(1.0, grey), (2.0, light)] {
        let x_end = x_hi.min(y_hi / k);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (x_end, k * x_end)],
            colour.stroke_width(2),
        )))?;
    }
    let mut entries = Vec::new();
    for (i, (name, pts)) in series.iter().enumerate() {
        let colour = algorithm_colour(name, i);
        chart.draw_series(
            pts.iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|&(x, y)| Circle::new((x, y), 3, colour.mix(0.55).filled())),
        )?;
        entries.push((Glyph::Dot(colour), format!("{name} (n={})", pts.len())));
    }
    entries.push((Glyph::Note, String::new()));
    entries.push((Glyph::Line(grey), "as quick as".to_owned()));
    entries.push((Glyph::More, "the best plan".to_owned()));
    entries.push((Glyph::Line(light), "twice as long".to_owned()));
    entries.push((Glyph::Note, "one dot a task".to_owned()));
    entries.push((Glyph::Note, "the algorithm solved".to_owned()));
    draw_legend(&legend, 80, &entries)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scatter_is_drawn_and_an_empty_one_refused() {
        let dir = std::env::temp_dir().join(format!("vts-report-optimum-{}", std::process::id()));
        let stem = dir.join("optimum");
        let series = vec![
            ("moseac".to_owned(), vec![(0.6, 0.9), (0.7, 1.1)]),
            ("seac".to_owned(), vec![(0.6, 1.0), (f64::NAN, 1.0)]),
        ];
        optimum_scatter(&series, &stem).unwrap();
        assert!(dir.join("optimum.svg").is_file() && dir.join("optimum.png").is_file());
        let empty = vec![("moseac".to_owned(), Vec::new())];
        let err = optimum_scatter(&empty, &stem).unwrap_err().to_string();
        assert!(err.starts_with("no solved task"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
