//! The reactive layer under the homing step: what the sonar hears keeps
//! the robot off obstacles while the homing signal keeps the goal.
//!
//! Each sonar reading is an arc of points where the echo may lie
//! ([`SonarRing::echo_points`]). The robot is a disc of
//! [`AvoidConfig::radius`] plus [`AvoidConfig::clearance`]: the way along a
//! direction is free for as far as that disc can slide before it touches a
//! point ([`free_run`]). Before a step the loop asks [`choose`] for the
//! way: the homing direction itself when it is free for the step, else the
//! free direction nearest to it (in [`AvoidConfig::resolution`] steps, up to
//! [`AvoidConfig::max_detour`] either side), else none: the robot does not
//! drive into what it hears. While it drives, [`Guard::ahead`] shortens the
//! drive to stop [`AvoidConfig::stop_gap`] before the nearest echo ahead,
//! so that the drive's own braking plan slows it down and stops it before
//! contact ([`crate::motion::drive_guarded`]).
//!
//! Readings are taken in turn round the ring: one may be a
//! [`SonarRing::cycle`] old. The guard counts the distance driven in that
//! time as already gone, and the loop lets a whole cycle pass at rest after
//! a turn before it trusts the ring again ([`Guard::settle`]).
//!
//! Frames: the robot's (x forward, y left), radians counter-clockwise.

use std::f64::consts::PI;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot_api::{BaseState, MobileBase, SonarRing};
use serde::Serialize;

use crate::motion::DriveConfig;
use crate::{ConfigProblem, NavError};

/// How the robot keeps clear of what its sonar hears.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AvoidConfig {
    /// The robot's radius, metres: the disc that must pass (the simulated
    /// Pioneer's 0.25 m; set the real robot's).
    pub radius: f64,
    /// Room kept beyond the radius beside the way, metres.
    pub clearance: f64,
    /// A drive stops this far short of an echo ahead, metres.
    pub stop_gap: f64,
    /// The farthest a step turns away from the homing direction, radians.
    pub max_detour: f64,
    /// The directions tried, this far apart, radians.
    pub resolution: f64,
    /// Where no direction is free for the whole step, the shortest step
    /// still worth driving, metres: the nearest direction free for it (and
    /// the stop gap) is driven as far as it is free.
    pub min_step: f64,
}

impl Default for AvoidConfig {
    /// A 0.25 m disc with 3 cm to spare beside the way, stopping 10 cm
    /// short of an echo, detours of up to 100 degrees in 5 degree steps,
    /// steps cut down to 8 cm at the shortest.
    fn default() -> Self {
        AvoidConfig {
            radius: 0.25,
            clearance: 0.03,
            stop_gap: 0.10,
            max_detour: 100f64.to_radians(),
            resolution: 5f64.to_radians(),
            min_step: 0.08,
        }
    }
}

impl AvoidConfig {
    /// A setting that cannot work, as a [`ConfigProblem::Avoidance`].
    pub fn check(&self) -> Result<(), ConfigProblem> {
        let fine = self.radius.is_finite()
            && self.radius > 0.0
            && self.clearance.is_finite()
            && self.clearance >= 0.0
            && self.stop_gap.is_finite()
            && self.stop_gap >= 0.0
            && self.max_detour.is_finite()
            && (0.0..=PI).contains(&self.max_detour)
            && self.resolution.is_finite()
            && self.resolution > 0.0
            && self.min_step.is_finite()
            && self.min_step > 0.0;
        if fine {
            Ok(())
        } else {
            Err(ConfigProblem::Avoidance)
        }
    }

    /// Half the width of the way the robot needs: its radius and the
    /// clearance.
    pub fn half_width(&self) -> f64 {
        self.radius + self.clearance
    }
}

/// How far a disc of `half_width` at the robot's centre can slide along
/// `direction` (robot frame) before it touches one of `points`, metres
/// (infinite when nothing is in the way). A point already inside the disc
/// blocks the directions that go nearer to it and leaves the others free,
/// so that a robot that came too close can still back away.
pub fn free_run(points: &[[f64; 2]], direction: f64, half_width: f64) -> f64 {
    let (dy, dx) = direction.sin_cos();
    let mut free = f64::INFINITY;
    for p in points {
        let along = p[0] * dx + p[1] * dy;
        let across = (p[0] * dy - p[1] * dx).abs();
        if across >= half_width {
            continue;
        }
        let reach = along - (half_width * half_width - across * across).sqrt();
        if reach >= 0.0 {
            free = free.min(reach);
        } else if along > 0.0 {
            // Inside the disc, and this way goes nearer.
            return 0.0;
        }
    }
    free
}

/// The way a step takes ([`choose`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "way", rename_all = "snake_case")]
pub enum Way {
    /// The homing direction is free for the step.
    Clear {
        /// How far it is free, metres (infinite: no echo in the way).
        free: f64,
    },
    /// Something is in the homing direction: the nearest free direction.
    Detour {
        /// The direction, robot frame, radians.
        direction: f64,
        /// How far it is free, metres.
        free: f64,
    },
    /// No direction within the detour is free for the whole step: the
    /// nearest one free for [`AvoidConfig::min_step`] and the stop gap, to
    /// be driven as far as it is free, less the stop gap.
    Short {
        /// The direction, robot frame, radians.
        direction: f64,
        /// How far it is free, metres.
        free: f64,
    },
    /// No direction within the detour is free even for the shortest step.
    Blocked {
        /// The farthest any of them is free, metres.
        best: f64,
    },
}

/// The way for a step of `length` metres wanted along `wanted` (robot
/// frame), given the echoes at `points`: free for the step and the stop gap;
/// failing that, free for the shortest step and the stop gap. Directions
/// are tried outwards from the wanted one, left before right at the same
/// angle.
pub fn choose(points: &[[f64; 2]], wanted: f64, length: f64, cfg: &AvoidConfig) -> Way {
    let need = length + cfg.stop_gap;
    let least = cfg.min_step.min(length) + cfg.stop_gap;
    let hw = cfg.half_width();
    let straight = free_run(points, wanted, hw);
    if straight >= need {
        return Way::Clear { free: straight };
    }
    let mut best = straight;
    let mut short = (straight >= least).then_some((wanted, straight));
    let steps = (cfg.max_detour / cfg.resolution).floor() as i64;
    for k in 1..=steps {
        for side in [1.0, -1.0] {
            let direction = wrap_pi(wanted + side * k as f64 * cfg.resolution);
            let free = free_run(points, direction, hw);
            if free >= need {
                return Way::Detour { direction, free };
            }
            if short.is_none() && free >= least {
                short = Some((direction, free));
            }
            best = best.max(free);
        }
    }
    match short {
        Some((direction, free)) => Way::Short { direction, free },
        None => Way::Blocked { best },
    }
}

/// The sonar ring of a base and the settings to avoid by: what the loop
/// and the drive consult.
#[derive(Debug, Clone, PartialEq)]
pub struct Guard {
    ring: SonarRing,
    cfg: AvoidConfig,
}

impl Guard {
    /// The guard of `base` when it fires a sonar ring (`None` otherwise);
    /// an error for settings or a ring that cannot work.
    pub fn of_base(base: &dyn MobileBase, cfg: AvoidConfig) -> Result<Option<Guard>, NavError> {
        cfg.check()?;
        let Some(ring) = base.sonar_ring() else {
            return Ok(None);
        };
        ring.check()
            .map_err(|why| ConfigProblem::SonarRing(why.to_string()))?;
        Ok(Some(Guard { ring, cfg }))
    }

    /// The settings.
    pub fn config(&self) -> &AvoidConfig {
        &self.cfg
    }

    /// The ring.
    pub fn ring(&self) -> &SonarRing {
        &self.ring
    }

    /// Where the echoes of a state may lie, robot frame.
    pub fn points(&self, s: &BaseState) -> Vec<[f64; 2]> {
        self.ring.echo_points(&s.sonar)
    }

    /// The way for a step from a state at rest ([`choose`]).
    pub fn way(&self, s: &BaseState, wanted: f64, length: f64) -> Way {
        choose(&self.points(s), wanted, length, &self.cfg)
    }

    /// Of `directions` (robot frame), the one along which a drive from a
    /// state at rest runs free the farthest (the later of equals); `None`
    /// when none is given.
    pub fn freest(&self, s: &BaseState, directions: impl IntoIterator<Item = f64>) -> Option<f64> {
        let points = self.points(s);
        let hw = self.cfg.half_width();
        directions
            .into_iter()
            .map(|d| (d, free_run(&points, d, hw)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(d, _)| d)
    }

    /// How much farther a drive straight ahead (`backwards`: straight
    /// back) may go from this state before it must stand: the free run,
    /// less the stop gap and less what the speed covered since the oldest
    /// reading was taken.
    pub fn ahead(&self, s: &BaseState, backwards: bool) -> f64 {
        let direction = if backwards { PI } else { 0.0 };
        let free = free_run(&self.points(s), direction, self.cfg.half_width());
        free - self.cfg.stop_gap - s.velocity.abs() * self.ring.cycle.as_secs_f64()
    }

    /// Lets a whole cycle of the ring pass (state updates, at rest after a
    /// turn), so that every reading was taken where the robot now stands and
    /// facing where it now faces; the last state.
    pub async fn settle(
        &self,
        base: &dyn MobileBase,
        drive: &DriveConfig,
    ) -> Result<BaseState, NavError> {
        let period = base.motion_limits().state_period.as_secs_f64().max(1e-3);
        let states = (self.ring.cycle.as_secs_f64() / period).ceil() as u32;
        let mut s = base.state();
        for _ in 0..states.max(1) {
            s = crate::motion::next_state(base, drive).await?;
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn a_point_ahead_limits_the_run_to_where_the_disc_touches_it() {
        // A point 1 m ahead on the axis: the disc's front reaches it after
        // 1 - 0.25 m.
        assert!((free_run(&[[1.0, 0.0]], 0.0, 0.25) - 0.75).abs() < 1e-12);
        // Off the axis by 0.2: touched after 1 - sqrt(0.25^2 - 0.2^2).
        let want = 1.0 - (0.25f64.powi(2) - 0.04).sqrt();
        assert!((free_run(&[[1.0, 0.2]], 0.0, 0.25) - want).abs() < 1e-12);
        // Beside the way, or behind: free.
        assert_eq!(free_run(&[[1.0, 0.3]], 0.0, 0.25), f64::INFINITY);
        assert_eq!(free_run(&[[-1.0, 0.0]], 0.0, 0.25), f64::INFINITY);
        // Inside the disc: blocks the way towards it, not away from it.
        assert_eq!(free_run(&[[0.1, 0.1]], 0.0, 0.25), 0.0);
        assert_eq!(free_run(&[[0.1, 0.1]], PI, 0.25), f64::INFINITY);
        // Directions rotate the way.
        assert!((free_run(&[[0.0, 1.0]], FRAC_PI_2, 0.25) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn a_wall_ahead_is_gone_round_and_a_pocket_is_blocked() {
        let cfg = AvoidConfig::default();
        // A short wall across the way, 0.5 m ahead, from y = -0.3 to 0.3.
        let wall: Vec<[f64; 2]> = (0..=12).map(|k| [0.5, -0.3 + 0.05 * k as f64]).collect();
        match choose(&wall, 0.0, 0.25, &cfg) {
            Way::Detour { direction, free } => {
                assert!(direction.abs() > 10f64.to_radians(), "{direction}");
                assert!(free >= 0.25 + cfg.stop_gap);
                // the nearest free one: a step less is not free
                let less = direction - direction.signum() * cfg.resolution;
                assert!(free_run(&wall, less, cfg.half_width()) < 0.25 + cfg.stop_gap);
            }
            w => panic!("{w:?}"),
        }
        // Far enough ahead, the way is clear.
        let far: Vec<[f64; 2]> = wall.iter().map(|p| [p[0] + 1.0, p[1]]).collect();
        assert!(matches!(choose(&far, 0.0, 0.25, &cfg), Way::Clear { .. }));
        // Walls on three sides, the one ahead 0.5 m away: no way is free
        // for the step, and the step is cut to what is free straight ahead.
        let mut pocket = wall.clone();
        pocket.extend((0..=10).map(|k| [0.5 - 0.1 * k as f64, 0.32]));
        pocket.extend((0..=10).map(|k| [0.5 - 0.1 * k as f64, -0.32]));
        match choose(&pocket, 0.0, 0.25, &cfg) {
            Way::Short { direction, free } => {
                assert_eq!(direction, 0.0);
                assert!((free - (0.5 - cfg.half_width())).abs() < 1e-9, "{free}");
            }
            w => panic!("{w:?}"),
        }
        // Closer: not even the shortest step.
        let tight: Vec<[f64; 2]> = pocket.iter().map(|p| [p[0] - 0.1, p[1]]).collect();
        assert!(matches!(
            choose(&tight, 0.0, 0.25, &cfg),
            Way::Blocked { .. }
        ));
        // ... but straight back is free when the detour may reach it.
        let all_round = AvoidConfig {
            max_detour: PI,
            ..cfg
        };
        match choose(&tight, 0.0, 0.25, &all_round) {
            Way::Detour { direction, .. } => assert!(direction.abs() > FRAC_PI_2),
            w => panic!("{w:?}"),
        }
    }

    #[test]
    fn settings_that_cannot_work_are_refused() {
        assert!(AvoidConfig::default().check().is_ok());
        for bad in [
            AvoidConfig {
                radius: 0.0,
                ..AvoidConfig::default()
            },
            AvoidConfig {
                resolution: 0.0,
                ..AvoidConfig::default()
            },
            AvoidConfig {
                max_detour: 4.0,
                ..AvoidConfig::default()
            },
            AvoidConfig {
                stop_gap: f64::NAN,
                ..AvoidConfig::default()
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }
}
