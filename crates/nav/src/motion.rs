//! Moving the base by a distance or an angle with the commands every base
//! takes (velocity, turn, stop), watching its state as it goes.
//!
//! One primitive ends a drive where it was asked, on any base, from what the
//! base says of itself ([`MobileBase::motion_limits`]): at every state the
//! command is the fastest from which a stop at the next state would still
//! end before the target ([`MotionLimits::approach_speed`]: the command in
//! force for the link's latency, the new one for a state period, then the
//! base's braking), planned cautiously so that the base creeps the last
//! centimetres; commands only ever slow down; and STOP goes out at the
//! state from which braking ([`MotionLimits::stopping_distance`]) ends
//! nearest the target. A drive ends at rest, and a turn starts only from
//! rest.

use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot_api::MotionLimits;
use cataglyph_robot_api::{BaseState, DeviceError, LinkState, MobileBase};

use crate::avoid::Guard;
use crate::{ConfigProblem, LostReason, NavError};

/// How the base drives a homing step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// Cruising speed, m/s.
    pub speed: f64,
    /// Slowest speed commanded near the end of a drive, m/s.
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

/// A drive is over once braking from where the base is would end this close
/// to the target, metres.
const DONE_WITHIN: f64 = 0.002;
/// The approach is planned to reach creep speed this many state periods of
/// creeping before the target, so that the last stop goes out at creep
/// speed, where an error in the base's latency or deceleration costs least
/// (creep speed times the error in the latency).
const CREEP_PERIODS: f64 = 2.0;
/// The approach is planned as if the base heard this much later than it
/// says, seconds, and braked with [`PLAN_DECEL`] of its deceleration: a base
/// that is slower than its word still reaches creep speed before the target
/// instead of passing it at speed.
const PLAN_LATENCY_S: f64 = 0.05;
/// See [`PLAN_LATENCY_S`].
const PLAN_DECEL: f64 = 0.9;
/// Below this speed (m/s) and turn rate (rad/s) a base is at rest: a
/// Pioneer reports its wheels in whole millimetres per second.
const REST_SPEED: f64 = 0.002;
/// See [`REST_SPEED`].
const REST_TURN_RATE: f64 = 0.005;
/// Time allowed for coming to rest beyond braking from the speed of the
/// moment, seconds (a turn rate winding down, the link).
const REST_SLACK_S: f64 = 2.0;

/// How a drive ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DriveOutcome {
    /// The distance was covered (odometry, at rest), metres driven.
    Done(f64),
    /// A wheel stalled or a bumper touched after this many metres: the robot
    /// stopped against something.
    Blocked(f64),
    /// The sonar heard something ahead: the robot stopped short of it, at
    /// rest, after this many metres (a guarded drive only).
    Obstructed(f64),
}

impl DriveOutcome {
    /// The metres driven, however it ended.
    pub fn driven(&self) -> f64 {
        match *self {
            DriveOutcome::Done(d) | DriveOutcome::Blocked(d) | DriveOutcome::Obstructed(d) => d,
        }
    }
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

fn resting(s: &BaseState) -> bool {
    s.velocity.abs() < REST_SPEED && s.rot_velocity.abs() < REST_TURN_RATE
}

/// The next state of the base within the drive's state timeout, an error
/// when the link is down.
pub(crate) async fn next_state(
    base: &dyn MobileBase,
    cfg: &DriveConfig,
) -> Result<BaseState, NavError> {
    let s = tokio::time::timeout(cfg.state_timeout, base.next_state())
        .await
        .map_err(|_| LostReason::NoState(cfg.state_timeout))??;
    match link_error(&s) {
        Some(e) => Err(e),
        None => Ok(s),
    }
}

/// Waits until the base is at rest and returns that state; a base still
/// moving after it could have braked from its speed is an error.
async fn at_rest(
    base: &dyn MobileBase,
    limits: &MotionLimits,
    cfg: &DriveConfig,
) -> Result<BaseState, NavError> {
    let mut s = base.state();
    if let Some(e) = link_error(&s) {
        return Err(e);
    }
    let within = s.velocity.abs() / limits.decel + REST_SLACK_S;
    let states = (within / limits.state_period.as_secs_f64().max(1e-3)).ceil() as u32;
    for _ in 0..states {
        if resting(&s) {
            return Ok(s);
        }
        s = next_state(base, cfg).await?;
    }
    if resting(&s) {
        return Ok(s);
    }
    Err(DeviceError::Timeout(format!(
        "the base did not come to rest within {within:.1} s (still {:.3} m/s, {:.1} deg/s)",
        s.velocity,
        s.rot_velocity.to_degrees()
    ))
    .into())
}

/// Turns the base in place by `delta` radians (counter-clockwise positive),
/// the short way, skipping turns below [`DriveConfig::min_turn`].
pub async fn turn(base: &dyn MobileBase, delta: f64, cfg: &DriveConfig) -> Result<(), NavError> {
    let delta = wrap_pi(delta);
    if delta.abs() < cfg.min_turn {
        return Ok(());
    }
    turn_in_place(base, delta, cfg).await
}

/// Turns the base in place by exactly `delta` radians (counter-clockwise
/// positive; a full circle is 2 pi): waits until the base is at rest, turns,
/// and waits for rest again, so that a turn never starts or ends rolling.
pub async fn turn_in_place(
    base: &dyn MobileBase,
    delta: f64,
    cfg: &DriveConfig,
) -> Result<(), NavError> {
    let limits = base.motion_limits();
    at_rest(base, &limits, cfg).await?;
    base.turn_by(delta).await?;
    at_rest(base, &limits, cfg).await?;
    Ok(())
}

/// Drives straight by `distance` metres of odometry (negative: backwards) and
/// stops there: the speed follows what the base can brake from
/// ([`MotionLimits`]), and the drive ends at rest, within a few millimetres of
/// the target on a base whose limits are right. Stops early, reporting
/// [`DriveOutcome::Blocked`], when a wheel stalls or a bumper touches.
pub async fn drive(
    base: &dyn MobileBase,
    distance: f64,
    cfg: &DriveConfig,
) -> Result<DriveOutcome, NavError> {
    drive_guarded(base, distance, cfg, None).await
}

/// [`drive`], watched by the sonar when `guard` is given: at every state
/// the drive's end is brought in to where it must stand short of the echoes
/// ahead ([`Guard::ahead`]), so that the braking plan slows the base down
/// and stops it before contact; a drive that had to stand short of its
/// distance reports [`DriveOutcome::Obstructed`].
pub async fn drive_guarded(
    base: &dyn MobileBase,
    distance: f64,
    cfg: &DriveConfig,
    guard: Option<&Guard>,
) -> Result<DriveOutcome, NavError> {
    if !distance.is_finite() {
        return Err(ConfigProblem::Distance(distance).into());
    }
    let start = base.state();
    if let Some(e) = link_error(&start) {
        return Err(e);
    }
    let limits = base.motion_limits();
    let plan = MotionLimits {
        decel: limits.decel * PLAN_DECEL,
        latency: limits.latency + Duration::from_secs_f64(PLAN_LATENCY_S),
        ..limits
    };
    let (direction, target) = (distance.signum(), distance.abs());
    let from = start.pose;
    let covered_at = |s: &BaseState| (s.pose.x - from.x).hypot(s.pose.y - from.y);
    let creep = cfg.creep.min(cfg.speed);
    // The last stretch, crept: a few periods, and the stop from creep.
    let creep_zone = CREEP_PERIODS * creep * limits.state_period.as_secs_f64()
        + limits.stopping_distance(creep, creep);
    let mut s = start;
    let mut covered = 0.0;
    let mut still = 0u32;
    // The command in force, towards the target (the base's speed at the
    // start, as far as this drive knows).
    let mut commanded = direction * s.velocity;
    // Commands only ever slow down: a base that braked harder than the plan
    // thought creeps the rest, rather than speeding up again.
    let mut ceiling = cfg.speed;
    let outcome = loop {
        // What the sonar leaves of the way (never more than the distance).
        let heard = guard.map(|g| g.ahead(&s, direction < 0.0));
        let remaining = match heard {
            Some(free) => (target - covered).min(free),
            None => target - covered,
        };
        let speed = direction * s.velocity;
        // The fastest command from which a stop at the next state still
        // ends before the crept stretch, on the cautious plan; no slower
        // than creep.
        let fastest = plan.approach_speed(remaining - creep_zone, speed, commanded, ceiling);
        let v = fastest.max(creep).min(ceiling);
        // Where a stop now ends, short of the target (past it when
        // negative), and where one at the next state ends after `v`: the
        // drive ends now when that is nearer. (Braking hard towards creep
        // ends where a stop does: the choice waits for a slower speed.)
        let now = remaining - limits.stopping_distance(speed, commanded);
        let next = remaining - limits.stop_after_next(speed, commanded, v);
        if now <= DONE_WITHIN || now.abs() + DONE_WITHIN < next.abs() {
            let short = heard.is_some_and(|free| free < target - covered);
            break if short {
                DriveOutcome::Obstructed(covered)
            } else {
                DriveOutcome::Done(covered)
            };
        }
        base.set_velocity(direction * v, 0.0).await?;
        commanded = v;
        ceiling = v;
        s = match next_state(base, cfg).await {
            Ok(s) => s,
            Err(e) => {
                let _ = base.stop().await;
                return Err(e);
            }
        };
        let now = covered_at(&s);
        still = if now - covered < 1e-3 { still + 1 } else { 0 };
        covered = now;
        // Stalled, touching, or commanded and not moving for a while: a base
        // that does not report its stall is still stuck.
        if blocked(&s) || still > STILL_STATES {
            break DriveOutcome::Blocked(covered);
        }
    };
    base.stop().await?;
    let covered = covered_at(&at_rest(base, &limits, cfg).await?);
    Ok(match outcome {
        DriveOutcome::Done(_) => DriveOutcome::Done(covered),
        DriveOutcome::Blocked(_) => DriveOutcome::Blocked(covered),
        DriveOutcome::Obstructed(_) => DriveOutcome::Obstructed(covered),
    })
}

/// Stops the base and waits until it is at rest: before a panorama is taken
/// from where it stands.
pub async fn halt(base: &dyn MobileBase, cfg: &DriveConfig) -> Result<BaseState, NavError> {
    base.stop().await?;
    at_rest(base, &base.motion_limits(), cfg).await
}
