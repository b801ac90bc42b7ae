//! The panorama sweep: pan the unit through its range, capture at each view,
//! and where the unit cannot turn far enough, turn the robot for the rest.
//!
//! The result, a [`Sweep`], is a plain value for the stitcher: every frame with
//! the direction it looked in.

use std::f64::consts::TAU;
use std::time::Duration;

use cataglyph_core::angle::wrap_pi;

use crate::error::{DeviceError, DeviceResult as Result};
use crate::traits::{Camera, Frame, MobileBase, PanTilt, PanTiltLimits};

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// Views around the full circle, evenly spaced.
    pub views: usize,
    /// Tilt of every view, radians.
    pub tilt: f64,
    /// Wait after each move before capturing (vibration, exposure).
    pub settle: Duration,
    /// Turn the robot back to where it started when done.
    pub return_heading: bool,
}

impl Default for SweepPlan {
    fn default() -> Self {
        SweepPlan {
            views: 12,
            tilt: 0.0,
            settle: Duration::from_millis(200),
            return_heading: true,
        }
    }
}

/// One captured view.
#[derive(Debug, Clone)]
pub struct SweepFrame {
    /// Direction the camera looked, radians counter-clockwise from the robot's
    /// heading at the start of the sweep: the robot's measured turn plus the pan.
    pub azimuth: f64,
    /// Pan of the unit, radians.
    pub pan: f64,
    /// Tilt of the unit, radians.
    pub tilt: f64,
    /// How far the robot had turned from its start heading (odometry), radians.
    pub robot_turn: f64,
    /// The image.
    pub frame: Frame,
}

/// A panorama sweep: the images and their directions.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The views, in the order taken.
    pub frames: Vec<SweepFrame>,
    /// The robot turns made (measured), radians; empty when the unit covered all.
    pub robot_turns: Vec<f64>,
    /// The compass at the start, radians, when there is one.
    pub start_compass: Option<f64>,
}

/// Views that share one robot heading.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewGroup {
    /// Robot turn from the start heading, radians.
    pub robot_turn: f64,
    /// (azimuth, pan) of each view, radians.
    pub views: Vec<(f64, f64)>,
}

/// Plans the views: every azimuth the unit reaches from the start heading, then
/// as few robot turns as cover the rest.
pub fn plan_views(views: usize, limits: &PanTiltLimits) -> Result<Vec<ViewGroup>> {
    if views == 0 {
        return Err(DeviceError::OutOfRange(
            "a sweep needs at least one view".into(),
        ));
    }
    let span = limits.pan_max - limits.pan_min;
    if !(span.is_finite() && span >= 0.0) {
        return Err(DeviceError::OutOfRange(format!("pan limits {limits:?}")));
    }
    let reach = |a: f64, turn: f64| {
        let pan = wrap_pi(a - turn);
        (limits.pan_min - 1e-9..=limits.pan_max + 1e-9)
            .contains(&pan)
            .then_some(pan)
    };
    let azimuths: Vec<f64> = (0..views)
        .map(|k| wrap_pi(k as f64 * TAU / views as f64))
        .collect();
    let mut left: Vec<f64> = azimuths.clone();
    let mut groups = Vec::new();
    let mut turn = 0.0;
    while !left.is_empty() {
        let (taken, rest): (Vec<f64>, Vec<f64>) =
            left.iter().partition(|a| reach(**a, turn).is_some());
        if taken.is_empty() {
            // Put the first view left (counter-clockwise from the last group)
            // at the unit's lowest pan, so the new group reaches as far as it can.
            let next = rest
                .iter()
                .copied()
                .min_by(|a, b| {
                    let da = (a - turn - limits.pan_max).rem_euclid(TAU);
                    let db = (b - turn - limits.pan_max).rem_euclid(TAU);
                    da.total_cmp(&db)
                })
                .expect("views left");
            turn = wrap_pi(next - limits.pan_min);
            continue;
        }
        groups.push(ViewGroup {
            robot_turn: turn,
            views: taken
                .iter()
                .map(|a| (*a, reach(*a, turn).expect("reachable")))
                .collect(),
        });
        left = rest;
    }
    Ok(groups)
}

/// Runs a sweep. Without a base, the unit must reach every view.
pub async fn sweep(
    ptu: &mut dyn PanTilt,
    camera: &mut dyn Camera,
    base: Option<&dyn MobileBase>,
    plan: &SweepPlan,
) -> Result<Sweep> {
    let limits = ptu.limits();
    let groups = plan_views(plan.views, &limits)?;
    if groups.len() > 1 && base.is_none() {
        return Err(DeviceError::OutOfRange(format!(
            "the unit pans {:.0} degrees; the other views need the robot to turn, and no base was given",
            (limits.pan_max - limits.pan_min).to_degrees()
        )));
    }
    let start = base.map(|b| b.state());
    let start_heading = start.as_ref().map_or(0.0, |s| s.pose.heading);
    let mut out = Sweep {
        frames: Vec::new(),
        robot_turns: Vec::new(),
        start_compass: start.and_then(|s| s.compass),
    };
    let mut turned = 0.0;
    for g in &groups {
        if let Some(b) = base {
            let delta = wrap_pi(g.robot_turn - turned);
            if delta.abs() > 1e-6 {
                b.turn_by(delta).await?;
                turned = wrap_pi(b.state().pose.heading - start_heading);
                out.robot_turns.push(turned);
            }
        }
        for (_, pan) in &g.views {
            ptu.move_to(*pan, plan.tilt).await?;
            tokio::time::sleep(plan.settle).await;
            let frame = camera.capture().await?;
            out.frames.push(SweepFrame {
                azimuth: wrap_pi(turned + pan),
                pan: *pan,
                tilt: plan.tilt,
                robot_turn: turned,
                frame,
            });
        }
    }
    if let (Some(b), true) = (base, plan.return_heading) {
        if turned.abs() > 1e-6 {
            b.turn_by(-turned).await?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(deg: f64) -> PanTiltLimits {
        PanTiltLimits {
            pan_min: -deg.to_radians(),
            pan_max: deg.to_radians(),
            tilt_min: -0.8,
            tilt_max: 0.5,
        }
    }

    fn covers(groups: &[ViewGroup], views: usize) {
        let mut az: Vec<f64> = groups
            .iter()
            .flat_map(|g| g.views.iter().map(|v| v.0))
            .collect();
        assert_eq!(az.len(), views);
        az.sort_by(f64::total_cmp);
        az.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        assert_eq!(az.len(), views, "a view twice");
        for g in groups {
            for (a, p) in &g.views {
                assert!(wrap_pi(g.robot_turn + p - a).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_full_circle_unit_needs_no_turn() {
        let g = plan_views(8, &limits(180.0)).unwrap();
        assert_eq!(g.len(), 1);
        covers(&g, 8);
    }

    #[test]
    fn the_ptu46_range_needs_one_turn() {
        // +-158.9 degrees: the view straight behind needs the robot.
        let g = plan_views(12, &limits(158.9)).unwrap();
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].robot_turn, 0.0);
        assert_eq!(g[0].views.len(), 11);
        covers(&g, 12);
    }

    #[test]
    fn a_narrow_unit_needs_several_turns() {
        let g = plan_views(12, &limits(40.0)).unwrap();
        assert!(g.len() >= 4, "{}", g.len());
        covers(&g, 12);
        assert!(plan_views(0, &limits(40.0)).is_err());
    }
}
