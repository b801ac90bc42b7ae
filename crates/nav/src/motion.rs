//! Moving the base by a distance or an angle with the commands every base
//! takes (velocity, turn, stop), watching its state as it goes.

use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot_api::{BaseState, LinkState, MobileBase};

use crate::{ConfigProblem, LostReason, NavError};

/// How the base drives a homing step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// Cruising speed, m/s.
    pub speed: f64,
    /// Slowest speed near the end of a step, m/s.
    pub creep: f64,
    /// Longest wait for a state update before the link counts as lost.
    pub state_timeout: Duration,
    /// Turns smaller than this are not made, radians.
    pub min_turn: f64,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            speed: 0.3,
            creep: 0.05,
            state_timeout: Duration::from_secs(2),
            min_turn: 2f64.to_radians(),
        }
    }
}

/// State updates in a row without motion after which a commanded base counts
/// as stuck (two seconds of the Pioneer's SIPs; the acceleration to creep
/// speed takes a fraction of that).
pub const STILL_STATES: u32 = 20;

/// How a drive ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveOutcome {
    /// The distance was covered (odometry), metres driven.
    Done(f64),
    /// A wheel stalled or a bumper touched after this many metres: the robot
    /// stopped against something.
    Blocked(f64),
}

/// The link state as an error, when it is not up.
fn link_error(s: &BaseState) -> Option<NavError> {
    match &s.link {
        LinkState::Up => None,
        LinkState::Lost(why) | LinkState::Closed(why) => {
            Some(LostReason::LinkDown(why.clone()).into())
        }
    }
}

fn blocked(s: &BaseState) -> bool {
    s.stalled.0 || s.stalled.1 || s.front_bumpers != 0 || s.rear_bumpers != 0
}

async fn next_state(base: &dyn MobileBase, cfg: &DriveConfig) -> Result<BaseState, NavError> {
    let s = tokio::time::timeout(cfg.state_timeout, base.next_state())
        .await
        .map_err(|_| LostReason::NoState(cfg.state_timeout))??;
    match link_error(&s) {
        Some(e) => Err(e),
        None => Ok(s),
    }
}

/// Turns the base in place by `delta` radians (counter-clockwise positive),
/// skipping turns below [`DriveConfig::min_turn`].
pub async fn turn(base: &dyn MobileBase, delta: f64, cfg: &DriveConfig) -> Result<(), NavError> {
    let delta = wrap_pi(delta);
    if delta.abs() < cfg.min_turn {
        return Ok(());
    }
    base.turn_by(delta).await?;
    Ok(())
}

/// Drives straight ahead by `distance` metres (odometry), slowing down over the
/// last part, and stops. Stops early, reporting [`DriveOutcome::Blocked`], when
/// a wheel stalls or a bumper touches.
pub async fn drive(
    base: &dyn MobileBase,
    distance: f64,
    cfg: &DriveConfig,
) -> Result<DriveOutcome, NavError> {
    if !(distance.is_finite() && distance >= 0.0) {
        return Err(ConfigProblem::Distance(distance).into());
    }
    let start = base.state();
    if let Some(e) = link_error(&start) {
        return Err(e);
    }
    let from = start.pose;
    let mut covered = 0.0;
    let mut still = 0u32;
    let outcome = loop {
        let remaining = distance - covered;
        if remaining <= 0.005 {
            break DriveOutcome::Done(covered);
        }
        // Slow down over the last part: the base covers about one state
        // period at the commanded speed after the command.
        let v = cfg.speed.min((2.0 * remaining).max(cfg.creep));
        base.set_velocity(v, 0.0).await?;
        let s = match next_state(base, cfg).await {
            Ok(s) => s,
            Err(e) => {
                let _ = base.stop().await;
                return Err(e);
            }
        };
        let now = (s.pose.x - from.x).hypot(s.pose.y - from.y);
        still = if now - covered < 1e-3 { still + 1 } else { 0 };
        covered = now;
        // Stalled, touching, or commanded and not moving for a while: a base
        // that does not report its stall is still stuck.
        if blocked(&s) || still > STILL_STATES {
            break DriveOutcome::Blocked(covered);
        }
    };
    base.stop().await?;
    Ok(outcome)
}
