//! Turning a Pioneer in place with the firmware's own heading control
//! (HEAD): in steps of at most 120 degrees, each aimed at a heading counted
//! from where the turn began, and each waited for until the heading has
//! settled within a degree of it.

use std::f64::consts::PI;
use std::time::Duration;

use cataglyph_core::angle::{wrap_pi, wrap_two_pi};
use cataglyph_robot_api::MobileBase;
use tokio::time::Instant;

use crate::commands::Command;
use crate::driver::recv_state;
use crate::error::{Result, RobotError};
use crate::P2osRobot;

/// A turn ends within this of the heading asked for, radians.
const TURN_TOLERANCE: f64 = PI / 180.0;
/// A turn has settled when the turn rate stays below this (rad/s) for
/// [`TURN_SETTLED_STATES`] SIPs.
const TURN_SETTLED_RATE: f64 = 0.02;
/// See [`TURN_SETTLED_RATE`].
const TURN_SETTLED_STATES: u32 = 2;
/// The largest step: HEAD turns the short way, and a step below half a turn
/// keeps the direction.
const STEP: f64 = 2.0 * PI / 3.0;
/// The slowest turn allowed for, rad/s, on top of [`TURN_SLACK`].
const SLOWEST_TURN: f64 = 30.0 * PI / 180.0;
/// Time allowed for a step beyond the slowest turn (its acceleration, the
/// settling).
const TURN_SLACK: Duration = Duration::from_secs(3);

/// Turns `robot` by `delta` radians (finite), counter-clockwise positive.
/// HEAD takes whole degrees: the turn ends within half a degree of what was
/// asked plus what the robot's own heading control leaves, and a step that
/// does not settle within [`TURN_TOLERANCE`] of its aim in time is an error.
pub(crate) async fn turn_by(robot: &P2osRobot, delta: f64) -> Result<()> {
    let from = robot.state().pose.heading;
    let steps = (delta.abs() / STEP).ceil().max(1.0) as u32;
    let step = delta / f64::from(steps);
    for k in 1..=steps {
        let aim = from + step * f64::from(k);
        let deg = wrap_two_pi(aim).to_degrees().round() as i32 % 360;
        robot.send(Command::Head(deg))?;
        let within = Duration::from_secs_f64(step.abs() / SLOWEST_TURN) + TURN_SLACK;
        settle(robot, aim, within).await?;
    }
    Ok(())
}

/// Waits until the heading has settled within [`TURN_TOLERANCE`] of `aim`;
/// a turn that has not in `within` is an error that says where it stands.
async fn settle(robot: &P2osRobot, aim: f64, within: Duration) -> Result<()> {
    let mut rx = robot.subscribe();
    let deadline = Instant::now() + within;
    let mut settled = 0;
    let mut off = wrap_pi(robot.state().pose.heading - aim);
    loop {
        let s = match recv_state(&mut rx, deadline).await {
            Err(RobotError::Timeout(_)) => {
                return Err(RobotError::Timeout(format!(
                    "the turn to {:.1} degrees did not settle within {:.0} degree of it in {:.1} s ({:.1} degrees off)",
                    wrap_two_pi(aim).to_degrees(),
                    TURN_TOLERANCE.to_degrees(),
                    within.as_secs_f64(),
                    off.to_degrees()
                )))
            }
            other => other?,
        };
        off = wrap_pi(s.pose.heading - aim);
        let still = s.rot_velocity.abs() < TURN_SETTLED_RATE;
        settled = if off.abs() <= TURN_TOLERANCE && still {
            settled + 1
        } else {
            0
        };
        if settled >= TURN_SETTLED_STATES {
            return Ok(());
        }
    }
}
