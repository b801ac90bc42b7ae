//! SVG plots of homing runs in the point world.

use std::path::Path;

use plotters::prelude::*;

use crate::point_world::{RunOutcome, SimConfig};

/// An error while drawing.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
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
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .caption(
            format!(
                "ALV homing runs: {} features on {} wall(s)",
                config.features, config.walls
            ),
            ("sans-serif", 16),
        )
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..config.width, 0.0..config.length)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .disable_mesh()
        .draw()
        .map_err(|e| err(&e))?;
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
