//! A picture of one episode's trajectory: where the agent went and how long it held each action.
//!
//! [`trajectory`] draws the world square with equal aspect, the start, the goal, the obstacle to
//! scale, the path, and one marker per action whose area is proportional to the action's
//! duration, so that long and short time steps stand out.

use std::path::Path;

use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::FONT;

/// The layout of one task, in world coordinates (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryTask {
    /// Half the side of the square world `[-world_half, world_half]^2`.
    pub world_half: f64,
    /// The agent's start position.
    pub agent: [f64; 2],
    /// The goal position.
    pub goal: [f64; 2],
    /// The centre of the obstacle.
    pub obstacle: [f64; 2],
    /// The distance from the obstacle's centre at which the agent counts as having hit it.
    pub contact_radius: f64,
}

/// The outcome of one action of an episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    /// The agent's x position at the end of the action.
    pub x: f64,
    /// The agent's y position at the end of the action.
    pub y: f64,
    /// How long the action was commanded for, in seconds (the marker's area).
    pub duration: f64,
    /// The seconds that passed: the duration, or less on the step that an event ended (the
    /// environment's elapsed time, the measure of an evaluation's `time_s`; the legend's time).
    pub elapsed: f64,
}

/// The side of the square plotting area in pixels.
const SIDE: u32 = 620;
/// The margin around the chart in pixels.
const MARGIN: u32 = 15;
/// The height of the x tick labels and description in pixels.
const X_AREA: u32 = 55;
/// The width of the y tick labels and description in pixels.
const Y_AREA: u32 = 70;
/// The height of the title strip in pixels.
const TITLE_H: u32 = 50;
/// The width of the legend column in pixels.
const LEGEND_W: u32 = 250;
/// The marker radius in pixels of an action held for [`REF_DURATION`] seconds.
const REF_RADIUS: f64 = 14.0;
/// The duration in seconds whose marker has radius [`REF_RADIUS`].
const REF_DURATION: f64 = 1.0;

/// The marker radius in pixels for an action held `duration` seconds: the marker's area is
/// proportional to the duration (at least one pixel, so that very short actions stay visible).
fn marker_radius(duration: f64) -> i32 {
    let d = if duration.is_finite() {
        duration.max(0.0)
    } else {
        0.0
    };
    (REF_RADIUS * (d / REF_DURATION).sqrt()).round().max(1.0) as i32
}

/// Draws one episode's trajectory to `path`: an SVG, or a PNG when `path` ends in `.png`.
///
/// The world square `[-w, w]^2` is drawn with equal aspect; the start is a black square, the
/// goal a green disc in a ring and the obstacle a red disc of the contact radius, to scale.
/// The path joins the start and the position after each action, and each action gets a marker
/// whose area is proportional to how long it was held, with 0.1 s and 1.0 s reference markers in
/// the legend. Points outside the world are drawn clipped at its edge.
pub fn trajectory(
    path: &Path,
    task: &TrajectoryTask,
    points: &[TrajectoryPoint],
    title: &str,
) -> Result<()> {
    if !(task.world_half.is_finite() && task.world_half > 0.0) {
        bail!(
            "cannot draw {}: the world half-size {} is not positive",
            path.display(),
            task.world_half
        );
    }
    let size = (
        MARGIN + Y_AREA + SIDE + MARGIN + LEGEND_W,
        TITLE_H + MARGIN + SIDE + X_AREA + MARGIN,
    );
    crate::render_one(
        path,
        size,
        |root| draw_trajectory(root, task, points, title),
        |root| draw_trajectory(root, task, points, title),
    )
}

/// The colours of the picture.
const RED: RGBColor = RGBColor(200, 30, 30);
const GREEN: RGBColor = RGBColor(0, 150, 60);
const PATH_BLUE: RGBColor = RGBColor(0, 90, 170);

/// Draws the trajectory picture on one backend: the title, the world with the episode in it,
/// and the legend beside.
fn draw_trajectory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &TrajectoryTask,
    points: &[TrajectoryPoint],
    title: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (title_area, body) = root.split_vertically(TITLE_H);
    let title_style = TextStyle::from((FONT, 22).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    let w_px = root.dim_in_pixel().0 as i32;
    title_area.draw(&Text::new(
        title.to_owned(),
        (w_px / 2, TITLE_H as i32 / 2 + 4),
        title_style,
    ))?;
    let (plot, legend) = body.split_horizontally(MARGIN + Y_AREA + SIDE + MARGIN);
    draw_world(&plot, task, points)?;
    draw_legend(&legend, points)?;
    root.present()?;
    Ok(())
}

/// The chart: the world's edge, the obstacle to scale, the path with one marker per action, and
/// the start and the goal on top.
fn draw_world<DB: DrawingBackend>(
    plot: &DrawingArea<DB, Shift>,
    task: &TrajectoryTask,
    points: &[TrajectoryPoint],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let w = task.world_half;
    let mut chart = ChartBuilder::on(plot)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(-w..w, -w..w)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 17))
        .axis_desc_style((FONT, 20))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(220, 220, 220))
        .draw()?;

    // The world's edge.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(-w, -w), (w, w)],
        RGBColor(60, 60, 60).stroke_width(2),
    )))?;
    let clamp = |v: f64| v.clamp(-w, w);
    // The obstacle: a disc of the contact radius, in world units so it is to scale.
    let r = task.contact_radius.max(0.0);
    let disc: Vec<(f64, f64)> = (0..96)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 96.0;
            (
                clamp(task.obstacle[0] + r * a.cos()),
                clamp(task.obstacle[1] + r * a.sin()),
            )
        })
        .collect();
    chart.draw_series(std::iter::once(Polygon::new(
        disc.clone(),
        RED.mix(0.3).filled(),
    )))?;
    let mut outline = disc;
    outline.push(outline[0]);
    chart.draw_series(std::iter::once(PathElement::new(
        outline,
        RED.stroke_width(2),
    )))?;
    chart.draw_series(std::iter::once(Cross::new(
        (clamp(task.obstacle[0]), clamp(task.obstacle[1])),
        4,
        RED.stroke_width(2),
    )))?;

    // The path, from the start through the position after each action.
    let mut line = vec![(clamp(task.agent[0]), clamp(task.agent[1]))];
    line.extend(
        points
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .map(|p| (clamp(p.x), clamp(p.y))),
    );
    chart.draw_series(std::iter::once(PathElement::new(
        line,
        PATH_BLUE.mix(0.8).stroke_width(2),
    )))?;
    // One marker per action, its area proportional to the action's duration: a translucent
    // disc, then its outline.
    for style in [PATH_BLUE.mix(0.25).filled(), PATH_BLUE.stroke_width(1)] {
        chart.draw_series(
            points
                .iter()
                .filter(|p| p.x.is_finite() && p.y.is_finite())
                .map(|p| Circle::new((clamp(p.x), clamp(p.y)), marker_radius(p.duration), style)),
        )?;
    }
    // Start and goal on top.
    let start = (clamp(task.agent[0]), clamp(task.agent[1]));
    let goal = (clamp(task.goal[0]), clamp(task.goal[1]));
    chart.draw_series(std::iter::once(
        EmptyElement::at(start) + Rectangle::new([(-6, -6), (6, 6)], BLACK.filled()),
    ))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at(goal) + Circle::new((0, 0), 8, GREEN.filled()),
    ))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at(goal) + Circle::new((0, 0), 11, GREEN.stroke_width(2)),
    ))?;
    Ok(())
}

/// The legend column: what each mark means, the two reference markers, and the episode's
/// actions, time and range of durations.
fn draw_legend<DB: DrawingBackend>(
    legend: &DrawingArea<DB, Shift>,
    points: &[TrajectoryPoint],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let font = (FONT, 16).into_font();
    let text = TextStyle::from(font.clone())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let note = TextStyle::from(font)
        .color(&RGBColor(70, 70, 70))
        .pos(Pos::new(HPos::Left, VPos::Center));
    let (x0, tx) = (24, 50);
    let mut y = MARGIN as i32 + 20;
    legend.draw(&Rectangle::new(
        [(x0 - 6, y - 6), (x0 + 6, y + 6)],
        BLACK.filled(),
    ))?;
    legend.draw(&Text::new("start", (tx, y), text.clone()))?;
    y += 30;
    legend.draw(&Circle::new((x0, y), 8, GREEN.filled()))?;
    legend.draw(&Circle::new((x0, y), 11, GREEN.stroke_width(2)))?;
    legend.draw(&Text::new("goal", (tx, y), text.clone()))?;
    y += 30;
    legend.draw(&Circle::new((x0, y), 10, RED.mix(0.3).filled()))?;
    legend.draw(&Circle::new((x0, y), 10, RED.stroke_width(2)))?;
    legend.draw(&Text::new("obstacle (contact", (tx, y - 9), text.clone()))?;
    legend.draw(&Text::new("radius, to scale)", (tx, y + 9), text.clone()))?;
    y += 38;
    legend.draw(&PathElement::new(
        vec![(x0 - 14, y), (x0 + 14, y)],
        PATH_BLUE.stroke_width(2),
    ))?;
    legend.draw(&Text::new("path", (tx, y), text.clone()))?;
    y += 34;
    legend.draw(&Text::new(
        "marker = one action;",
        (x0 - 14, y),
        note.clone(),
    ))?;
    y += 20;
    legend.draw(&Text::new(
        "area ∝ its duration:",
        (x0 - 14, y),
        note.clone(),
    ))?;
    for d in [0.1, 1.0] {
        let r = marker_radius(d);
        y += 12 + r.max(8);
        legend.draw(&Circle::new((x0, y), r, PATH_BLUE.mix(0.25).filled()))?;
        legend.draw(&Circle::new((x0, y), r, PATH_BLUE.stroke_width(1)))?;
        legend.draw(&Text::new(format!("{d:.1} s"), (tx, y), text.clone()))?;
        y += r.max(8);
    }
    let durations = || points.iter().map(|p| p.duration).filter(|d| d.is_finite());
    let total: f64 = points.iter().map(|p| p.elapsed).sum();
    y += 34;
    legend.draw(&Text::new(
        format!("actions: {}", points.len()),
        (x0 - 14, y),
        note.clone(),
    ))?;
    y += 22;
    legend.draw(&Text::new(
        format!("time: {total:.2} s"),
        (x0 - 14, y),
        note.clone(),
    ))?;
    if let (Some(lo), Some(hi)) = (durations().reduce(f64::min), durations().reduce(f64::max)) {
        y += 22;
        legend.draw(&Text::new(
            format!("steps: {lo:.2}–{hi:.2} s"),
            (x0 - 14, y),
            note,
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marker_area_follows_duration() {
        assert_eq!(marker_radius(REF_DURATION), REF_RADIUS as i32);
        // A hundredth of the duration is a tenth of the radius, but never below one pixel.
        assert_eq!(marker_radius(0.01 * REF_DURATION), 1);
        assert!(marker_radius(0.1) < marker_radius(0.5));
        assert_eq!(marker_radius(f64::NAN), 1);
    }

    #[test]
    fn writes_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("trajectory-test-{}", std::process::id()));
        let task = TrajectoryTask {
            world_half: 1.0,
            agent: [-0.5, -0.5],
            goal: [0.5, 0.5],
            obstacle: [0.0, 0.0],
            contact_radius: 0.1,
        };
        let points = [
            TrajectoryPoint {
                x: -0.2,
                y: -0.3,
                duration: 0.5,
                elapsed: 0.5,
            },
            // The last action, cut short by the goal after 0.03 of its 0.05 s.
            TrajectoryPoint {
                x: 0.4,
                y: 0.5,
                duration: 0.05,
                elapsed: 0.03,
            },
        ];
        for name in ["t.svg", "t.png"] {
            let path = dir.join(name);
            trajectory(&path, &task, &points, "test").unwrap();
            assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        }
        let svg = std::fs::read_to_string(dir.join("t.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("start"));
        // The time is the seconds that passed, as an evaluation counts them, not the commanded.
        assert!(svg.contains("time: 0.53 s"), "{svg}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
