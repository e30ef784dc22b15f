//! The paper's figures, drawn from the training metrics and evaluation results of the runs.
//!
//! Every figure is written twice next to each other, as an SVG and as a PNG, from an output path
//! stem such as `out_dir/training_return` (giving `training_return.svg` and
//! `training_return.png`), with `vts-plot`'s [`render`] and its shipped font, the same code that
//! draws the `vts rollout --svg` trajectory.
//!
//! The statistics behind the figures (the mean and 95% band over seeds, the Gaussian kernel
//! density estimate with Silverman's bandwidth, and the box-plot quartiles) are plain functions
//! here so that they can be tested without drawing anything.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use vts_plot::{FONT, render};

// ---------------------------------------------------------------------------------------------
// Input files
// ---------------------------------------------------------------------------------------------

pub use vts_run::{EvalRow, MetricsRow};

/// Loads a run's `metrics.csv` (`vts_run::read_metrics`); empty `alpha_m`, `alpha_eps`,
/// `critic_loss` and `actor_loss` cells become `None`.
///
/// The error names the file and the line of the first row that cannot be read.
pub fn load_metrics(path: &Path) -> Result<Vec<MetricsRow>> {
    Ok(vts_run::read_metrics(path)?)
}

/// Loads a run's `eval.csv` (`vts_run::read_eval`), one row per evaluation task.
///
/// The error names the file and the line of the first row that cannot be read.
pub fn load_eval(path: &Path) -> Result<Vec<EvalRow>> {
    Ok(vts_run::read_eval(path)?)
}

// ---------------------------------------------------------------------------------------------
// Colours
// ---------------------------------------------------------------------------------------------

/// Colours for series that are not one of the paper's algorithms (Okabe-Ito, then greys).
const FALLBACK_COLOURS: [RGBColor; 6] = [
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(153, 153, 153),
    RGBColor(170, 120, 60),
    RGBColor(120, 60, 170),
    RGBColor(90, 130, 40),
];

/// The colour of an algorithm in every figure: moseac, seac, ctco, sac-20hz and sac-60hz have
/// fixed colour-blind-safe colours (Okabe-Ito); other labels get a colour from their position.
///
/// Labels are matched case-insensitively, ignoring `-`, `_` and spaces, and a label that starts
/// with a known name (such as `moseac seed 1`) gets that name's colour.
pub fn algorithm_colour(label: &str, index: usize) -> RGBColor {
    let key: String = label
        .chars()
        .filter(|c| !matches!(c, '-' | '_' | ' '))
        .flat_map(char::to_lowercase)
        .collect();
    // Longest names first so that "moseac" is not taken for "seac" or "sac".
    let known: [(&str, RGBColor); 5] = [
        ("sac20hz", RGBColor(230, 159, 0)),
        ("sac60hz", RGBColor(204, 121, 167)),
        ("moseac", RGBColor(213, 94, 0)),
        ("seac", RGBColor(0, 114, 178)),
        ("ctco", RGBColor(0, 158, 115)),
    ];
    known
        .iter()
        .find(|(name, _)| key.starts_with(name))
        .map(|(_, c)| *c)
        .unwrap_or(FALLBACK_COLOURS[index % FALLBACK_COLOURS.len()])
}

// ---------------------------------------------------------------------------------------------
// Statistics
// ---------------------------------------------------------------------------------------------

/// The mean over seeds at one training step, with its 95% confidence band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandPoint {
    /// The environment step.
    pub step: f64,
    /// The mean over the seeds that have a finite value at this step.
    pub mean: f64,
    /// The mean minus 1.96 standard errors (equal to the mean with a single seed).
    pub lo: f64,
    /// The mean plus 1.96 standard errors (equal to the mean with a single seed).
    pub hi: f64,
    /// The number of seeds that contributed.
    pub n: usize,
}

/// The mean and 95% band (mean ± 1.96 standard errors, with the sample standard deviation) of
/// several seeds' `(step, value)` series, on the steps that all seeds share.
///
/// Seeds logged at different steps share fewer steps; when fewer than two steps are common, the
/// seeds are linearly interpolated onto the steps of the first seed that lie inside every
/// seed's range instead. Non-finite values are left out of the statistics at their step.
pub fn mean_band(seeds: &[Vec<(f64, f64)>]) -> Vec<BandPoint> {
    let mut sorted: Vec<Vec<(f64, f64)>> = seeds
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| {
            let mut s: Vec<(f64, f64)> = s.iter().copied().filter(|p| p.0.is_finite()).collect();
            s.sort_by(|a, b| a.0.total_cmp(&b.0));
            s
        })
        .filter(|s| !s.is_empty())
        .collect();
    if sorted.is_empty() {
        return Vec::new();
    }
    let first = sorted.remove(0);
    let others = sorted;
    let lookup = |s: &[(f64, f64)], step: f64| -> Option<f64> {
        s.binary_search_by(|p| p.0.total_cmp(&step))
            .ok()
            .map(|i| s[i].1)
    };
    let common: Vec<f64> = first
        .iter()
        .map(|p| p.0)
        .filter(|&step| others.iter().all(|s| lookup(s, step).is_some()))
        .collect();
    let columns: Vec<(f64, Vec<f64>)> = if common.len() >= 2 || others.is_empty() {
        common
            .iter()
            .map(|&step| {
                let mut vals = vec![lookup(&first, step).unwrap_or(f64::NAN)];
                vals.extend(others.iter().filter_map(|s| lookup(s, step)));
                (step, vals)
            })
            .collect()
    } else {
        let lo = others.iter().map(|s| s[0].0).fold(first[0].0, f64::max);
        let hi = others
            .iter()
            .map(|s| s[s.len() - 1].0)
            .fold(first[first.len() - 1].0, f64::min);
        first
            .iter()
            .filter(|p| p.0 >= lo && p.0 <= hi)
            .map(|p| {
                let mut vals = vec![p.1];
                vals.extend(others.iter().map(|s| interpolate(s, p.0)));
                (p.0, vals)
            })
            .collect()
    };
    columns
        .into_iter()
        .filter_map(|(step, vals)| {
            let vals: Vec<f64> = vals.into_iter().filter(|v| v.is_finite()).collect();
            let n = vals.len();
            if n == 0 {
                return None;
            }
            let mean = vals.iter().sum::<f64>() / n as f64;
            let half = if n >= 2 {
                let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
                1.96 * (var / n as f64).sqrt()
            } else {
                0.0
            };
            Some(BandPoint {
                step,
                mean,
                lo: mean - half,
                hi: mean + half,
                n,
            })
        })
        .collect()
}

/// The linear interpolation of a series sorted by step at `step` (clamped to its ends).
fn interpolate(s: &[(f64, f64)], step: f64) -> f64 {
    match s.binary_search_by(|p| p.0.total_cmp(&step)) {
        Ok(i) => s[i].1,
        Err(0) => s[0].1,
        Err(i) if i >= s.len() => s[s.len() - 1].1,
        Err(i) => {
            let (x0, y0) = s[i - 1];
            let (x1, y1) = s[i];
            y0 + (y1 - y0) * (step - x0) / (x1 - x0)
        }
    }
}

/// The `p`-quantile (0 ≤ p ≤ 1) of sorted finite data, interpolating linearly between order
/// statistics (Hyndman and Fan's type 7, the default of R and NumPy).
fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let i = h.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
}

/// The five numbers a box plot draws, plus the mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxStats {
    /// The lower whisker: the smallest value at or above the first quartile minus 1.5 IQR.
    pub whisker_lo: f64,
    /// The first quartile.
    pub q1: f64,
    /// The median.
    pub median: f64,
    /// The third quartile.
    pub q3: f64,
    /// The upper whisker: the largest value at or below the third quartile plus 1.5 IQR.
    pub whisker_hi: f64,
    /// The arithmetic mean.
    pub mean: f64,
    /// The number of finite values.
    pub n: usize,
}

/// The box-plot statistics of the finite values of `xs` (quartiles by linear interpolation,
/// whiskers at the most extreme data within 1.5 IQR of the box), or `None` if there are none.
pub fn box_stats(xs: &[f64]) -> Option<BoxStats> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q1 = quantile_sorted(&v, 0.25);
    let median = quantile_sorted(&v, 0.5);
    let q3 = quantile_sorted(&v, 0.75);
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let whisker_lo = v.iter().copied().find(|&x| x >= lo_fence).unwrap_or(q1);
    let whisker_hi = v
        .iter()
        .rev()
        .copied()
        .find(|&x| x <= hi_fence)
        .unwrap_or(q3);
    Some(BoxStats {
        whisker_lo,
        q1,
        median,
        q3,
        whisker_hi,
        mean: v.iter().sum::<f64>() / v.len() as f64,
        n: v.len(),
    })
}

/// Silverman's rule-of-thumb bandwidth `0.9 · min(sd, IQR/1.34) · n^(-1/5)` for the finite
/// values of `xs`.
///
/// When the IQR is zero (as for integer data where most values are equal) the standard
/// deviation is used alone; `None` means the data have no spread at all (or fewer than two
/// values) and a caller must choose a bandwidth itself.
pub fn silverman_bandwidth(xs: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 2 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let iqr = quantile_sorted(&v, 0.75) - quantile_sorted(&v, 0.25);
    let spread = if iqr > 0.0 { sd.min(iqr / 1.34) } else { sd };
    let h = 0.9 * spread * n.powf(-0.2);
    (h.is_finite() && h > 0.0).then_some(h)
}

/// The Gaussian kernel density estimate of the finite values of `xs` with bandwidth `h`,
/// evaluated at each point of `grid`; it integrates to one over the real line.
pub fn gaussian_kde(xs: &[f64], h: f64, grid: &[f64]) -> Vec<f64> {
    let data: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if data.is_empty() || h <= 0.0 || !h.is_finite() {
        return vec![0.0; grid.len()];
    }
    let norm = 1.0 / (data.len() as f64 * h * (2.0 * std::f64::consts::PI).sqrt());
    grid.iter()
        .map(|&g| {
            norm * data
                .iter()
                .map(|&x| (-0.5 * ((g - x) / h).powi(2)).exp())
                .sum::<f64>()
        })
        .collect()
}

/// A deterministic pseudo-random number in [0, 1) from two indices (SplitMix64), used to jitter
/// points reproducibly.
fn jitter(a: u64, b: u64) -> f64 {
    let mut z = a
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(b)
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

// ---------------------------------------------------------------------------------------------
// Drawing helpers
// ---------------------------------------------------------------------------------------------

/// Font sizes shared by all figures, in pixels.
const TITLE_SIZE: u32 = 26;
/// The size of axis descriptions.
const AXIS_DESC_SIZE: u32 = 20;
/// The size of tick labels.
const TICK_SIZE: u32 = 18;
/// The size of legend text.
const LEGEND_SIZE: u32 = 17;
/// The width of the legend column to the right of the plots.
const LEGEND_WIDTH: u32 = 215;

/// The opaque colour of `c` laid over white with opacity `a`, so grid lines do not show
/// through.
fn tint(c: RGBColor, a: f64) -> RGBColor {
    let mix = |v: u8| (255.0 - a * (255.0 - f64::from(v))).round() as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

/// Removes trailing zeros (and a trailing point) from a decimal number.
fn trim_zeros(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// Formats an environment step count compactly: 500, 20k, 1.5M.
fn format_steps(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 {
        format!("{}M", trim_zeros(format!("{:.2}", v / 1e6)))
    } else if a >= 1e3 {
        format!("{}k", trim_zeros(format!("{:.1}", v / 1e3)))
    } else {
        format!("{v:.0}")
    }
}

/// Formats a tick value with as many decimals as an axis spanning `span` needs.
fn format_tick(v: f64, span: f64) -> String {
    let step = (span / 5.0).abs();
    let decimals = if step >= 1.0 || step == 0.0 || !step.is_finite() {
        0
    } else {
        ((-step.log10()).ceil() as usize).min(6)
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// A range around `[lo, hi]` padded by `pad` of its width (or by one unit when it is empty).
fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let w = hi - lo;
    if w <= f64::EPSILON * hi.abs().max(1.0) {
        let d = (hi.abs() * 0.1).max(0.5);
        (lo - d, hi + d)
    } else {
        (lo - pad * w, hi + pad * w)
    }
}

/// One legend entry in the legend column.
enum Glyph {
    /// A line segment in a colour.
    Line(RGBColor),
    /// A filled band in a colour, with its middle line.
    Band(RGBColor),
    /// A filled, translucent circle in a colour (a data point).
    Dot(RGBColor),
    /// A white circle with a black outline (a mean).
    Mean,
    /// A box with a median line.
    Boxed,
    /// No glyph: a note in grey.
    Note,
    /// No glyph: the continuation of the entry above, aligned with its text.
    More,
}

/// Draws legend entries top to bottom in a legend column, wrapping nothing (keep texts short).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[(Glyph, String)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let font = (FONT, LEGEND_SIZE).into_font();
    let text = TextStyle::from(font.clone())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let note = TextStyle::from(font)
        .color(&RGBColor(80, 80, 80))
        .pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = top;
    for (glyph, label) in entries {
        match glyph {
            Glyph::Line(c) => {
                area.draw(&PathElement::new(vec![(8, y), (38, y)], c.stroke_width(3)))?;
            }
            Glyph::Band(c) => {
                area.draw(&Rectangle::new(
                    [(8, y - 8), (38, y + 8)],
                    c.mix(0.25).filled(),
                ))?;
                area.draw(&PathElement::new(vec![(8, y), (38, y)], c.stroke_width(3)))?;
            }
            Glyph::Dot(c) => {
                for dx in [15, 23, 31] {
                    area.draw(&Circle::new((dx, y), 3, c.mix(0.6).filled()))?;
                }
            }
            Glyph::Mean => {
                area.draw(&Circle::new((23, y), 5, WHITE.filled()))?;
                area.draw(&Circle::new((23, y), 5, BLACK.stroke_width(1)))?;
            }
            Glyph::Boxed => {
                area.draw(&Rectangle::new(
                    [(16, y - 9), (30, y + 9)],
                    BLACK.stroke_width(1),
                ))?;
                area.draw(&PathElement::new(
                    vec![(16, y + 2), (30, y + 2)],
                    BLACK.stroke_width(3),
                ))?;
            }
            Glyph::Note | Glyph::More => {}
        }
        let (x, style) = match glyph {
            Glyph::Note => (8, &note),
            _ => (46, &text),
        };
        if matches!(glyph, Glyph::More) {
            y -= 6;
        }
        area.draw(&Text::new(label.clone(), (x, y), style.clone()))?;
        y += 26;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Figure 1: training curves
// ---------------------------------------------------------------------------------------------

/// Which training metric a training-curve figure shows against environment steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The average episode return, penalties included (the paper's Fig. 1a).
    Return,
    /// The average episode return of the task reward alone.
    TaskReturn,
    /// The average number of actions per episode, the paper's energy (Fig. 1b).
    Energy,
    /// The average episode duration in seconds.
    Time,
    /// The fraction of episodes that reached the goal.
    SuccessRate,
    /// The fraction of episodes that hit the obstacle.
    CrashRate,
}

impl Metric {
    /// The axis description of the metric, with its unit.
    pub fn axis_label(self) -> &'static str {
        match self {
            Metric::Return => "average return",
            Metric::TaskReturn => "average task return",
            Metric::Energy => "actions per episode",
            Metric::Time => "episode time (s)",
            Metric::SuccessRate => "success rate (fraction of episodes)",
            Metric::CrashRate => "crash rate (fraction of episodes)",
        }
    }

    /// The figure title for the metric.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Return => "Average return during training",
            Metric::TaskReturn => "Average task return during training",
            Metric::Energy => "Energy (actions per episode) during training",
            Metric::Time => "Episode time during training",
            Metric::SuccessRate => "Success rate during training",
            Metric::CrashRate => "Crash rate during training",
        }
    }

    /// The value of the metric in one row of `metrics.csv`.
    pub fn value(self, row: &MetricsRow) -> f64 {
        match self {
            Metric::Return => row.avg_return,
            Metric::TaskReturn => row.avg_task_return,
            Metric::Energy => row.avg_energy,
            Metric::Time => row.avg_time_s,
            Metric::SuccessRate => row.success_rate,
            Metric::CrashRate => row.crash_rate,
        }
    }
}

/// One algorithm's training curve: its label and one `(step, value)` series per seed.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSeries {
    /// The algorithm's name, such as `moseac` or `sac-20hz`; it picks the colour.
    pub label: String,
    /// One series of `(environment step, value)` per seed.
    pub seeds: Vec<Vec<(f64, f64)>>,
}

impl CurveSeries {
    /// The curve of one metric from each seed's loaded `metrics.csv`.
    pub fn from_metrics(
        label: impl Into<String>,
        runs: &[Vec<MetricsRow>],
        metric: Metric,
    ) -> Self {
        CurveSeries {
            label: label.into(),
            seeds: runs
                .iter()
                .map(|rows| {
                    rows.iter()
                        .map(|r| (r.step as f64, metric.value(r)))
                        .collect()
                })
                .collect(),
        }
    }
}

/// Draws training curves of one metric against environment steps, one colour per algorithm,
/// writing `stem.svg` and `stem.png` (1000 × 600 px).
///
/// With more than one seed, the line is the mean over seeds and the shaded band is the mean ±
/// 1.96 standard errors on the steps all seeds share (see [`mean_band`]); with one seed it is
/// that seed's curve.
pub fn training_curves(runs: &[CurveSeries], y: Metric, stem: &Path) -> Result<()> {
    let bands: Vec<(usize, &CurveSeries, Vec<BandPoint>)> = runs
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r, mean_band(&r.seeds)))
        .filter(|(_, _, b)| !b.is_empty())
        .collect();
    if bands.is_empty() {
        bail!(
            "no data to plot for {} (every series is empty)",
            stem.display()
        );
    }
    render(
        stem,
        (1000, 600),
        |root| draw_training(root, &bands, y),
        |root| draw_training(root, &bands, y),
    )
}

/// Draws the training-curve figure on one backend.
fn draw_training<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    bands: &[(usize, &CurveSeries, Vec<BandPoint>)],
    metric: Metric,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all = bands.iter().flat_map(|(_, _, b)| b.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in all {
        x0 = x0.min(p.step);
        x1 = x1.max(p.step);
        y0 = y0.min(p.lo);
        y1 = y1.max(p.hi);
    }
    let x0 = x0.min(0.0);
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let (y0, y1) = padded(y0, y1, 0.05);

    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption(metric.title(), (FONT, TITLE_SIZE))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let span = y1 - y0;
    chart
        .configure_mesh()
        .x_desc("environment steps")
        .y_desc(metric.axis_label())
        .x_label_formatter(&|v| format_steps(*v))
        .y_label_formatter(&|v| format_tick(*v, span))
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .max_light_lines(1)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    let mut entries = Vec::new();
    let mut max_seeds = 0;
    for (i, series, band) in bands {
        let colour = algorithm_colour(&series.label, *i);
        let seeds = band.iter().map(|p| p.n).max().unwrap_or(1);
        max_seeds = max_seeds.max(seeds);
        if seeds > 1 {
            let mut poly: Vec<(f64, f64)> = band.iter().map(|p| (p.step, p.hi)).collect();
            poly.extend(band.iter().rev().map(|p| (p.step, p.lo)));
            chart.draw_series(std::iter::once(Polygon::new(
                poly,
                colour.mix(0.2).filled(),
            )))?;
        }
        chart.draw_series(LineSeries::new(
            band.iter().map(|p| (p.step, p.mean)),
            colour.stroke_width(2),
        ))?;
        let label = if seeds == 1 {
            format!("{} (1 seed)", series.label)
        } else {
            format!("{} ({seeds} seeds)", series.label)
        };
        entries.push((
            if seeds > 1 {
                Glyph::Band(colour)
            } else {
                Glyph::Line(colour)
            },
            label,
        ));
    }
    if max_seeds > 1 {
        entries.push((Glyph::Note, String::new()));
        entries.push((Glyph::Note, "line: mean over seeds".to_owned()));
        entries.push((Glyph::Note, "band: 95% CI of the mean".to_owned()));
        entries.push((Glyph::Note, "(mean ± 1.96 SE)".to_owned()));
    }
    draw_legend(&legend, 80, &entries)?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Figure 2: raincloud plots of the evaluation results
// ---------------------------------------------------------------------------------------------

/// One group's drawing data for a raincloud plot.
struct Cloud {
    /// The finite values.
    values: Vec<f64>,
    /// The box-plot statistics, if there are values.
    stats: Option<BoxStats>,
    /// The density curve as `(value, density)` pairs.
    density: Vec<(f64, f64)>,
}

/// Draws one raincloud per algorithm (a half-violin of the Gaussian kernel density, a box plot
/// and the jittered data points), like the paper's Fig. 2, writing `stem.svg` and `stem.png`
/// (1000 × 600 px).
///
/// Each group is an algorithm's label and its per-task values, such as the number of actions or
/// the episode time over the evaluation tasks; `y_label` describes them with their unit. The
/// density uses Silverman's bandwidth, falling back to 2% of the axis range when a group has no
/// spread; it is cut half a bandwidth beyond the extreme values and scaled so that every violin
/// has the same width. Points are jittered only
/// sideways, deterministically, so their values stay exact.
pub fn raincloud(groups: &[(String, Vec<f64>)], y_label: &str, stem: &Path) -> Result<()> {
    if groups.is_empty() {
        bail!("no groups to plot for {}", stem.display());
    }
    let clouds = build_clouds(groups);
    render(
        stem,
        (1000, 600),
        |root| draw_raincloud(root, groups, &clouds, y_label),
        |root| draw_raincloud(root, groups, &clouds, y_label),
    )
}

/// Computes the statistics and density curves of every group.
fn build_clouds(groups: &[(String, Vec<f64>)]) -> Vec<Cloud> {
    let finite: Vec<Vec<f64>> = groups
        .iter()
        .map(|(_, v)| v.iter().copied().filter(|x| x.is_finite()).collect())
        .collect();
    let (lo, hi) = finite
        .iter()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) };
    finite
        .into_iter()
        .map(|values| {
            let stats = box_stats(&values);
            let density = match stats {
                None => Vec::new(),
                Some(_) => {
                    let h = silverman_bandwidth(&values).unwrap_or(0.02 * span);
                    // The density is cut half a bandwidth beyond the data, so that integer
                    // counts show no mass far below the smallest count.
                    let a = values.iter().copied().fold(f64::MAX, f64::min) - 0.5 * h;
                    let b = values.iter().copied().fold(f64::MIN, f64::max) + 0.5 * h;
                    let grid: Vec<f64> =
                        (0..=240).map(|k| a + (b - a) * k as f64 / 240.0).collect();
                    let d = gaussian_kde(&values, h, &grid);
                    grid.into_iter().zip(d).collect()
                }
            };
            Cloud {
                values,
                stats,
                density,
            }
        })
        .collect()
}

/// Draws the raincloud figure on one backend.
fn draw_raincloud<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    groups: &[(String, Vec<f64>)],
    clouds: &[Cloud],
    y_label: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (mut y0, mut y1) = (f64::MAX, f64::MIN);
    for c in clouds {
        for &v in &c.values {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
        for &(v, _) in &c.density {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
    }
    let (y0, y1) = padded(y0, y1, 0.04);
    let n = groups.len();
    let counts: Vec<usize> = clouds.iter().map(|c| c.values.len()).collect();
    let same_n = counts.windows(2).all(|w| w[0] == w[1]);
    let title = if same_n {
        format!("Evaluation over {} tasks: {y_label}", counts[0])
    } else {
        format!("Evaluation: {y_label}")
    };
    let names: Vec<String> = groups
        .iter()
        .zip(&counts)
        .map(|((name, _), &k)| {
            if same_n {
                name.clone()
            } else {
                format!("{name} (n={k})")
            }
        })
        .collect();

    let (plot, legend) = root.split_horizontally(root.dim_in_pixel().0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, (FONT, TITLE_SIZE))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(-0.6..(n as f64 - 0.4), y0..y1)?;
    let span = y1 - y0;
    let label_of = |v: &f64| {
        let r = v.round();
        if (v - r).abs() < 1e-6 && r >= 0.0 && (r as usize) < n {
            names[r as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n.max(2))
        .x_label_formatter(&label_of)
        .y_label_formatter(&|v| format_tick(*v, span))
        .x_desc("algorithm")
        .y_desc(y_label)
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, AXIS_DESC_SIZE))
        .max_light_lines(1)
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()?;

    // Layout of one group around its position i: rain on the left, box in the middle, cloud on
    // the right.
    const RAIN: (f64, f64) = (-0.42, -0.12);
    const BOX_HALF: f64 = 0.05;
    const CLOUD: (f64, f64) = (0.09, 0.44);
    for (gi, ((name, _), cloud)) in groups.iter().zip(clouds).enumerate() {
        let colour = algorithm_colour(name, gi);
        let x = gi as f64;
        // The cloud: a half violin scaled to a common width.
        let dmax = cloud.density.iter().map(|p| p.1).fold(0.0, f64::max);
        if dmax > 0.0 {
            let w = CLOUD.1 - CLOUD.0;
            let mut poly: Vec<(f64, f64)> = cloud
                .density
                .iter()
                .map(|&(v, d)| (x + CLOUD.0 + w * d / dmax, v))
                .collect();
            poly.push((x + CLOUD.0, cloud.density[cloud.density.len() - 1].0));
            poly.push((x + CLOUD.0, cloud.density[0].0));
            chart.draw_series(std::iter::once(Polygon::new(
                poly.clone(),
                tint(colour, 0.35).filled(),
            )))?;
            poly.push(poly[0]);
            chart.draw_series(std::iter::once(PathElement::new(
                poly,
                colour.stroke_width(1),
            )))?;
        }
        // The rain: every value, jittered sideways.
        let rain = cloud.values.iter().enumerate().map(|(k, &v)| {
            let j = jitter(gi as u64, k as u64);
            Circle::new(
                (x + RAIN.0 + (RAIN.1 - RAIN.0) * j, v),
                2,
                colour.mix(0.45).filled(),
            )
        });
        chart.draw_series(rain)?;
        // The box.
        if let Some(s) = cloud.stats {
            let line = BLACK.stroke_width(1);
            chart.draw_series([
                PathElement::new(vec![(x, s.q3), (x, s.whisker_hi)], line),
                PathElement::new(vec![(x, s.q1), (x, s.whisker_lo)], line),
                PathElement::new(
                    vec![
                        (x - BOX_HALF * 0.6, s.whisker_hi),
                        (x + BOX_HALF * 0.6, s.whisker_hi),
                    ],
                    line,
                ),
                PathElement::new(
                    vec![
                        (x - BOX_HALF * 0.6, s.whisker_lo),
                        (x + BOX_HALF * 0.6, s.whisker_lo),
                    ],
                    line,
                ),
            ])?;
            chart.draw_series([
                Rectangle::new(
                    [(x - BOX_HALF, s.q1), (x + BOX_HALF, s.q3)],
                    tint(colour, 0.3).filled(),
                ),
                Rectangle::new([(x - BOX_HALF, s.q1), (x + BOX_HALF, s.q3)], line),
            ])?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - BOX_HALF, s.median), (x + BOX_HALF, s.median)],
                BLACK.stroke_width(3),
            )))?;
            chart.draw_series(std::iter::once(Circle::new(
                (x, s.mean),
                4,
                ShapeStyle::from(&WHITE).filled(),
            )))?;
            chart.draw_series(std::iter::once(Circle::new((x, s.mean), 4, line)))?;
        }
    }

    let grey = RGBColor(110, 110, 110);
    let entries = vec![
        (Glyph::Dot(grey), "tasks, one dot each".to_owned()),
        (Glyph::More, "(jittered sideways)".to_owned()),
        (Glyph::Boxed, "median and quartiles,".to_owned()),
        (Glyph::More, "whiskers at 1.5 IQR".to_owned()),
        (Glyph::Mean, "mean".to_owned()),
        (Glyph::Band(grey), "density (Gaussian".to_owned()),
        (Glyph::More, "KDE, Silverman)".to_owned()),
    ];
    draw_legend(&legend, 80, &entries)?;
    root.present()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// MOSEAC's coefficient schedule
// ---------------------------------------------------------------------------------------------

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
            let palette = [
                RGBColor(213, 94, 0),
                RGBColor(0, 114, 178),
                RGBColor(0, 158, 115),
                RGBColor(230, 159, 0),
                RGBColor(204, 121, 167),
                RGBColor(86, 180, 233),
                RGBColor(0, 0, 0),
            ];
            palette[i % palette.len()]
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kde_integrates_to_one() {
        let xs: Vec<f64> = (0..300).map(|i| (2 + i % 4) as f64).collect();
        let h = silverman_bandwidth(&xs).expect("the sample has spread");
        let grid: Vec<f64> = (0..=4000)
            .map(|k| -5.0 + 15.0 * k as f64 / 4000.0)
            .collect();
        let d = gaussian_kde(&xs, h, &grid);
        let dx = grid[1] - grid[0];
        let integral: f64 = d.windows(2).map(|w| 0.5 * (w[0] + w[1]) * dx).sum();
        assert!((integral - 1.0).abs() < 1e-3, "integral {integral}");
    }

    #[test]
    fn silverman_handles_degenerate_data() {
        assert_eq!(silverman_bandwidth(&[3.0; 50]), None);
        assert_eq!(silverman_bandwidth(&[3.0]), None);
        // Most values equal: the IQR is zero but the standard deviation is not.
        let mut xs = vec![3.0; 95];
        xs.extend([2.0, 4.0, 4.0, 5.0, 2.0]);
        let h = silverman_bandwidth(&xs).expect("the sample has spread");
        assert!(h > 0.0 && h < 1.0, "h = {h}");
        // Known value: sd of [1, 2, 3, 4, 5] is sqrt(2.5), IQR is 2, so min is 2 / 1.34.
        let h = silverman_bandwidth(&[1.0, 2.0, 3.0, 4.0, 5.0]).unwrap();
        let expect = 0.9 * (2.0f64 / 1.34).min(2.5f64.sqrt()) * 5f64.powf(-0.2);
        assert!((h - expect).abs() < 1e-12);
    }

    #[test]
    fn quartiles_of_a_known_sample() {
        let xs: Vec<f64> = (1..=9).map(f64::from).collect();
        let s = box_stats(&xs).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (3.0, 5.0, 7.0));
        assert_eq!((s.whisker_lo, s.whisker_hi), (1.0, 9.0));
        assert_eq!(s.mean, 5.0);
        // An outlier lies beyond the whisker.
        let s = box_stats(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (2.0, 3.0, 4.0));
        assert_eq!((s.whisker_lo, s.whisker_hi), (1.0, 4.0));
        // Interpolated quartiles of an even sample.
        let s = box_stats(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (1.75, 2.5, 3.25));
        assert!(box_stats(&[f64::NAN]).is_none());
    }

    #[test]
    fn band_of_known_series() {
        let a = vec![(0.0, 1.0), (10.0, 2.0), (20.0, 5.0)];
        let b = vec![(0.0, 3.0), (10.0, 4.0), (15.0, 9.0), (20.0, 5.0)];
        let band = mean_band(&[a.clone(), b]);
        // Step 15 is not shared.
        assert_eq!(
            band.iter().map(|p| p.step).collect::<Vec<_>>(),
            vec![0.0, 10.0, 20.0]
        );
        // Values 1 and 3: mean 2, sample sd sqrt(2), standard error 1.
        assert!((band[0].mean - 2.0).abs() < 1e-12);
        assert!((band[0].lo - 0.04).abs() < 1e-12);
        assert!((band[0].hi - 3.96).abs() < 1e-12);
        assert_eq!(band[0].n, 2);
        // Equal values: no spread.
        assert_eq!((band[2].lo, band[2].hi), (5.0, 5.0));
        // One seed: the band collapses onto the curve.
        let one = mean_band(&[a]);
        assert!(
            one.iter()
                .all(|p| p.lo == p.mean && p.hi == p.mean && p.n == 1)
        );
        // Seeds logged at different steps are interpolated.
        let c = vec![(0.0, 0.0), (10.0, 10.0)];
        let d = vec![(5.0, 5.0), (15.0, 15.0)];
        let band = mean_band(&[c, d]);
        assert_eq!(band.len(), 1);
        assert_eq!((band[0].step, band[0].mean), (10.0, 10.0));
    }

    #[test]
    fn loads_csv_with_empty_cells() {
        let dir = std::env::temp_dir().join(format!("figures-test-{}", std::process::id()));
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
        let rows = load_metrics(&metrics).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].alpha_m, None);
        assert_eq!(rows[0].critic_loss, None);
        assert_eq!(rows[1].alpha_eps, Some(0.01));
        assert_eq!(alpha_points(&rows), vec![(1000.0, 1.0, 0.01)]);

        let eval = dir.join("eval.csv");
        std::fs::write(
            &eval,
            "task_id,success,crash,energy,time_s,return,task_return\n\
             0,1,0,3,0.92,40.5,45\n\
             1,0,1,5,1.1,-500,-500\n",
        )
        .unwrap();
        let rows = load_eval(&eval).unwrap();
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
        let err = load_eval(&eval).unwrap_err().to_string();
        assert!(err.contains("eval.csv") && err.contains("line 3"), "{err}");
        // A missing column is named.
        std::fs::write(&eval, "task_id,success,energy\n0,1,3\n").unwrap();
        let err = load_eval(&eval).unwrap_err().to_string();
        assert!(err.contains("crash") && err.contains("line 1"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn steps_and_ticks_format_compactly() {
        assert_eq!(format_steps(0.0), "0");
        assert_eq!(format_steps(20_000.0), "20k");
        assert_eq!(format_steps(1_500_000.0), "1.5M");
        assert_eq!(format_tick(0.5, 1.0), "0.5");
        assert_eq!(format_tick(-0.0001, 1.0), "0.0");
    }

    #[test]
    fn colours_follow_the_algorithm() {
        assert_eq!(
            algorithm_colour("MOSEAC", 3),
            algorithm_colour("moseac seed 2", 0)
        );
        assert_ne!(algorithm_colour("moseac", 0), algorithm_colour("seac", 0));
        assert_ne!(
            algorithm_colour("sac-20hz", 0),
            algorithm_colour("SAC_60Hz", 0)
        );
        assert!(jitter(1, 2) >= 0.0 && jitter(1, 2) < 1.0);
        assert_eq!(jitter(1, 2), jitter(1, 2));
    }
}
