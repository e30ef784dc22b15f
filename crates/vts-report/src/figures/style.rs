//! What every figure shares: font sizes, the legend column and its glyphs, tints, tick and step
//! labels, and padded axis ranges.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use vts_plot::FONT;

/// Font sizes shared by all figures, in pixels.
pub const TITLE_SIZE: u32 = 26;
/// The size of axis descriptions.
pub const AXIS_DESC_SIZE: u32 = 20;
/// The size of tick labels.
pub const TICK_SIZE: u32 = 18;
/// The size of legend text.
pub const LEGEND_SIZE: u32 = 17;
/// The width of the legend column to the right of the plots.
pub const LEGEND_WIDTH: u32 = 215;

/// The opaque colour of `c` laid over white with opacity `a`, so grid lines do not show
/// through.
pub fn tint(c: RGBColor, a: f64) -> RGBColor {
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
pub fn format_steps(v: f64) -> String {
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
pub fn format_tick(v: f64, span: f64) -> String {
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
pub fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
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
pub enum Glyph {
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

/// The glyph of a series averaged over `seeds` seeds: a band (mean and 95% CI) over several, a
/// line for one.
pub fn seed_glyph(seeds: usize, colour: RGBColor) -> Glyph {
    if seeds > 1 {
        Glyph::Band(colour)
    } else {
        Glyph::Line(colour)
    }
}

/// The legend entry of a series named `name` averaged over `seeds` seeds: its glyph
/// ([`seed_glyph`]) and `name (1 seed)` or `name (N seeds)`.
pub fn seed_entry(name: &str, seeds: usize, colour: RGBColor) -> (Glyph, String) {
    let label = if seeds == 1 {
        format!("{name} (1 seed)")
    } else {
        format!("{name} ({seeds} seeds)")
    };
    (seed_glyph(seeds, colour), label)
}

/// The legend's notes on what a line and a band over seeds show, when any series has more than
/// one seed (`max_seeds`).
pub fn push_seed_notes(entries: &mut Vec<(Glyph, String)>, max_seeds: usize) {
    if max_seeds > 1 {
        entries.push((Glyph::Note, String::new()));
        entries.push((Glyph::Note, "line: mean over seeds".to_owned()));
        entries.push((Glyph::Note, "band: 95% CI of the mean".to_owned()));
        entries.push((Glyph::Note, "(mean ± 1.96 SE)".to_owned()));
    }
}

/// Draws legend entries top to bottom in a legend column, wrapping nothing (keep texts short).
pub fn draw_legend<DB: DrawingBackend>(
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_and_ticks_format_compactly() {
        assert_eq!(format_steps(0.0), "0");
        assert_eq!(format_steps(20_000.0), "20k");
        assert_eq!(format_steps(1_500_000.0), "1.5M");
        assert_eq!(format_tick(0.5, 1.0), "0.5");
        assert_eq!(format_tick(-0.0001, 1.0), "0.0");
    }

    #[test]
    fn ranges_are_padded_and_a_flat_one_is_widened() {
        assert_eq!(padded(0.0, 10.0, 0.1), (-1.0, 11.0));
        assert_eq!(padded(2.0, 2.0, 0.1), (1.5, 2.5));
        assert_eq!(padded(f64::NAN, 1.0, 0.1), (0.0, 1.0));
        assert_eq!(tint(RGBColor(0, 0, 0), 0.5), RGBColor(128, 128, 128));
        assert_eq!(tint(RGBColor(10, 20, 30), 1.0), RGBColor(10, 20, 30));
    }
}
