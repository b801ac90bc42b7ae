//! SVG plots of homing runs in the point world.

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use cataglyph_pointworld::{RunOutcome, SimConfig};
use cataglyph_render::World;

/// An error while drawing.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// A chart of the floor plane in metres.
pub type FloorChart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart of the floor plane on `root`: `x` and `y` in metres, captioned,
/// with labelled axes and no grid.
pub fn floor_chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<FloorChart<'a, 'b>, DrawingAreaErrorKind<std::io::Error>> {
    let mut chart = ChartBuilder::on(root)
        .margin(10)
        .caption(caption, ("sans-serif", 16))
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .disable_mesh()
        .draw()?;
    Ok(chart)
}

/// Draws the room and the trajectories of `runs` (recorded) to an SVG file: each
/// start a circle, each goal a cross with its arrival radius, failed runs dashed
/// in grey-red.
pub fn trajectories_svg(
    path: &Path,
    config: &SimConfig,
    runs: &[RunOutcome],
) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let px_per_m = 560.0 / config.width.max(config.length);
    let size = (
        (config.width * px_per_m) as u32 + 80,
        (config.length * px_per_m) as u32 + 80,
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let caption = format!(
        "{} homing runs: {} features on {} wall(s)",
        config.signal.label(),
        config.features,
        config.walls
    );
    let mut chart =
        floor_chart(&root, &caption, 0.0..config.width, 0.0..config.length).map_err(|e| err(&e))?;
    let room = [
        (0.0, 0.0),
        (config.width, 0.0),
        (config.width, config.length),
        (0.0, config.length),
        (0.0, 0.0),
    ];
    chart
        .draw_series(LineSeries::new(room, BLACK.stroke_width(3)))
        .map_err(|e| err(&e))?;
    for (i, run) in runs.iter().enumerate() {
        let colour = if run.success() {
            Palette99::pick(i).to_rgba()
        } else {
            RGBColor(200, 80, 80).to_rgba()
        };
        let points: Vec<(f64, f64)> = run.trajectory.iter().map(|p| (p.x, p.y)).collect();
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(2)))
            .map_err(|e| err(&e))?;
        let goal_r = (config.arrival_radius * px_per_m).max(3.0) as i32;
        chart
            .draw_series([
                Circle::new((run.start.x, run.start.y), 5, colour.filled()),
                Circle::new((run.goal.x, run.goal.y), goal_r, colour.stroke_width(2)),
            ])
            .map_err(|e| err(&e))?;
        chart
            .draw_series([Cross::new(
                (run.goal.x, run.goal.y),
                6,
                colour.stroke_width(2),
            )])
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// What [`navigation_svg`] draws: a map's places and graph in a world, the
/// planned path and the driven trajectory.
#[derive(Debug, Clone)]
pub struct NavigationPlot<'a> {
    /// The caption.
    pub title: String,
    /// The room and its boxes, when the run was in a rendered world.
    pub world: Option<&'a World>,
    /// Name and position of each place, metres.
    pub places: &'a [(String, f64, f64)],
    /// Edges of the place graph, as indices into `places`.
    pub edges: Vec<(usize, usize)>,
    /// The planned path, indices into `places`.
    pub path: Vec<usize>,
    /// The goal, an index into `places`.
    pub goal: Option<usize>,
    /// The driven trajectory, metres.
    pub trajectory: Vec<(f64, f64)>,
}

/// Draws a navigation run to an SVG file: the room outline and its boxes
/// (grey), the place graph (light grey), the places (named), the planned path
/// (blue), the trajectory (red, from a circle at its start) and the goal (a
/// green ring).
pub fn navigation_svg(path: &Path, plot: &NavigationPlot<'_>) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let mut xs: Vec<f64> = plot.places.iter().map(|p| p.1).collect();
    let mut ys: Vec<f64> = plot.places.iter().map(|p| p.2).collect();
    xs.extend(plot.trajectory.iter().map(|p| p.0));
    ys.extend(plot.trajectory.iter().map(|p| p.1));
    if let Some(w) = plot.world {
        xs.extend([0.0, w.room.width]);
        ys.extend([0.0, w.room.length]);
    }
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi > lo {
            (lo - 0.3, hi + 0.3)
        } else {
            (-1.0, 1.0)
        }
    };
    let ((x0, x1), (y0, y1)) = (range(&xs), range(&ys));
    let px_per_m = 640.0 / (x1 - x0).max(y1 - y0);
    let size = (
        ((x1 - x0) * px_per_m) as u32 + 80,
        ((y1 - y0) * px_per_m) as u32 + 80,
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = floor_chart(&root, &plot.title, x0..x1, y0..y1).map_err(|e| err(&e))?;
    if let Some(w) = plot.world {
        draw_world(&mut chart, w).map_err(|e| err(&e))?;
    }
    let at = |i: usize| (plot.places[i].1, plot.places[i].2);
    let in_range = |i: &usize| *i < plot.places.len();
    for &(a, b) in plot
        .edges
        .iter()
        .filter(|(a, b)| in_range(a) && in_range(b))
    {
        chart
            .draw_series(LineSeries::new(
                [at(a), at(b)],
                RGBColor(190, 190, 190).stroke_width(1),
            ))
            .map_err(|e| err(&e))?;
    }
    let path_points: Vec<(f64, f64)> = plot
        .path
        .iter()
        .filter(|i| in_range(i))
        .map(|&i| at(i))
        .collect();
    chart
        .draw_series(LineSeries::new(path_points, BLUE.stroke_width(3)))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(plot.places.iter().map(|p| {
            EmptyElement::at((p.1, p.2))
                + Circle::new((0, 0), 3, BLACK.filled())
                + Text::new(p.0.clone(), (4, -12), ("sans-serif", 10))
        }))
        .map_err(|e| err(&e))?;
    if let Some(g) = plot.goal.filter(|g| in_range(g)) {
        chart
            .draw_series([Circle::new(at(g), 9, GREEN.stroke_width(3))])
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(LineSeries::new(
            plot.trajectory.iter().copied(),
            RED.stroke_width(2),
        ))
        .map_err(|e| err(&e))?;
    if let Some(&start) = plot.trajectory.first() {
        chart
            .draw_series([Circle::new(start, 6, RED.stroke_width(2))])
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Draws the room's outline (black) and its boxes (grey) on `chart`.
pub fn draw_world(
    chart: &mut FloorChart<'_, '_>,
    w: &World,
) -> Result<(), DrawingAreaErrorKind<std::io::Error>> {
    let (a, b) = (w.room.width, w.room.length);
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (a, 0.0), (a, b), (0.0, b), (0.0, 0.0)],
        BLACK.stroke_width(3),
    ))?;
    for block in &w.boxes {
        let (s, c) = block.yaw_deg.to_radians().sin_cos();
        let (hx, hy) = (block.size[0] / 2.0, block.size[1] / 2.0);
        let corner = |u: f64, v: f64| {
            (
                block.center[0] + c * u - s * v,
                block.center[1] + s * u + c * v,
            )
        };
        let outline = vec![
            corner(-hx, -hy),
            corner(hx, -hy),
            corner(hx, hy),
            corner(-hx, hy),
        ];
        chart.draw_series([Polygon::new(outline, RGBColor(200, 200, 200).filled())])?;
    }
    Ok(())
}
