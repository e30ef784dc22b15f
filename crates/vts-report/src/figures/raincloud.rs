//! Figure 2: raincloud plots of the evaluation results (a half-violin of the Gaussian kernel
//! density, a box plot and the jittered points per algorithm), with the statistics they draw:
//! quartiles and whiskers ([`box_stats`]), Silverman's bandwidth and the density estimate.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use vts_plot::{FONT, render};

use super::palette::algorithm_colour;
use super::style::{
    AXIS_DESC_SIZE, Glyph, LEGEND_WIDTH, TICK_SIZE, TITLE_SIZE, draw_legend, format_tick, padded,
    tint,
};
use crate::stats::{mean, mean_sd};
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
        mean: mean(&v),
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
    let (_, sd) = mean_sd(&v);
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

    for (gi, ((name, _), cloud)) in groups.iter().zip(clouds).enumerate() {
        draw_group(&mut chart, gi, algorithm_colour(name, gi), cloud)?;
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

/// Layout of one group around its position i: rain on the left, box in the middle, cloud on
/// the right.
const RAIN: (f64, f64) = (-0.42, -0.12);
const BOX_HALF: f64 = 0.05;
const CLOUD: (f64, f64) = (0.09, 0.44);

/// Draws group `gi` at x = gi: its cloud (a half violin scaled to a common width), its rain (every
/// value, jittered sideways) and its box (quartiles, whiskers, median and mean).
fn draw_group<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    gi: usize,
    colour: RGBColor,
    cloud: &Cloud,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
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
    fn jitter_is_reproducible_and_in_the_unit_interval() {
        assert!(jitter(1, 2) >= 0.0 && jitter(1, 2) < 1.0);
        assert_eq!(jitter(1, 2), jitter(1, 2));
    }
}
