//! Plotting for moseac-rs, shared by the `vts` binary and the report: the shipped font, figures
//! written as SVG and PNG, and the trajectory figure.
//!
//! Text is set in DejaVu Sans, shipped in `assets/fonts` and registered with plotters on first use
//! ([`ensure_font`]), so the bitmap backend needs no system fonts and a figure looks the same on
//! every machine.

mod trajectory;

pub use trajectory::{TrajectoryPoint, TrajectoryTask, trajectory};

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The font every figure is set in: DejaVu Sans, shipped with the repository.
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name under which the shipped font is registered with plotters: use it in every
/// text style, `(FONT, 18).into_font()`.
pub const FONT: &str = "sans-serif";

/// Registers the shipped font with plotters, once per process.
pub fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("the shipped font assets/fonts/DejaVuSans.ttf could not be registered with plotters")
    }
}

/// Creates the folder `path` goes in, if it has one.
fn create_parent(path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the folder {}", parent.display()))?;
    }
    Ok(())
}

/// The SVG and PNG paths for an output stem (`figures/training_return` gives
/// `figures/training_return.svg` and `.png`), with the parent folder created.
fn output_paths(stem: &Path) -> Result<(PathBuf, PathBuf)> {
    create_parent(stem)?;
    let with = |ext: &str| {
        let mut s = OsString::from(stem.as_os_str());
        s.push(ext);
        PathBuf::from(s)
    };
    Ok((with(".svg"), with(".png")))
}

/// Draws on an SVG of `size` at `path` and writes it; errors name the file.
fn draw_svg(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    let root = SVGBackend::new(path, size).into_drawing_area();
    draw(&root).with_context(|| format!("cannot draw {}", path.display()))?;
    root.present()
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Draws on a PNG of `size` at `path` and writes it; errors name the file.
fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    draw(&root).with_context(|| format!("cannot draw {}", path.display()))?;
    root.present()
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Draws one figure with both backends, writing `stem.svg` and `stem.png` side by side. The two
/// closures are the same drawing code, once per backend (a closure cannot be generic over it).
pub fn render(
    stem: &Path,
    size: (u32, u32),
    svg: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    png: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    ensure_font()?;
    let (svg_path, png_path) = output_paths(stem)?;
    draw_svg(&svg_path, size, svg)?;
    draw_png(&png_path, size, png)
}

/// Draws one figure to `path`: a PNG when it ends in `.png`, else an SVG; the parent folder is
/// created.
pub fn render_one(
    path: &Path,
    size: (u32, u32),
    svg: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    png: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    ensure_font()?;
    create_parent(path)?;
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        draw_png(path, size, png)
    } else {
        draw_svg(path, size, svg)
    }
}
