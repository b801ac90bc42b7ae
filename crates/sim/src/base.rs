//! The simulated mobile base: unicycle kinematics on a simulated clock, the
//! true pose beside a seeded odometry, a noisy compass with its faults,
//! collisions with the world, and the faults the navigation must survive.

use std::f64::consts::PI;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use cataglyph_core::Pose2;
use cataglyph_robot_api::compass::CompassFaultState;
use cataglyph_robot_api::{
    BaseState, BoxFuture, Compass, DeviceError, LinkState, MobileBase, MotionLimits, SonarRanger,
    SonarRing,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::config::{SimFaults, SimRobotConfig};
use super::floorplan::Floorplan;
use super::sonar::SimSonar;
use super::{PoseSource, SimRobotError};
use cataglyph_render::World;

/// The longest integration step: acceleration and contact are resolved at
/// this resolution inside a tick, seconds.
const SUBSTEP: f64 = 0.01;
/// A turn has finished when the odometry is this close to its target, radians.
const TURN_DONE: f64 = 1e-9;
/// `turn_by` gives up, as the driver does, after the turn's angle at this rate
/// (rad/s) plus [`TURN_SLACK`] seconds of simulated time.
const TURN_TIMEOUT_RATE: f64 = 30.0 * PI / 180.0;
/// See [`TURN_TIMEOUT_RATE`], seconds.
const TURN_SLACK: f64 = 3.0;
/// A drawn relative odometry error is kept within this, so that the odometry
/// never runs backwards.
const MAX_RELATIVE_ERROR: f64 = 0.5;
/// Bisection steps that find the point of contact within a substep.
const CONTACT_ITERATIONS: usize = 40;
/// Mixed into the robot's seed for the sonar's errors.
const SONAR_STREAM: u64 = 0x0073_6f6e_6172;
/// Why the link is down, in states and errors.
const LINK_LOST: &str = "simulated link loss";

/// The errors of one motion from rest to rest.
#[derive(Debug, Clone, Copy)]
struct MotionError {
    distance: f64,
    turn: f64,
    drift: f64,
}

/// The simulation behind the handle.
struct Sim {
    cfg: SimRobotConfig,
    floor: Floorplan,
    rng: ChaCha8Rng,
    /// Where the compass faults' dropout streams stand.
    compass_faults: CompassFaultState,
    ticks: u64,
    truth: Pose2,
    odometry: Pose2,
    /// Speeds now, m/s and rad/s.
    v: f64,
    w: f64,
    /// The velocity command in force.
    command: (f64, f64),
    motion: Option<MotionError>,
    faults: SimFaults,
    stops: u64,
    trajectory: Vec<Pose2>,
    /// The sonar ring, when it is on, and the next transducer to fire.
    sonar: Option<(SimSonar, usize)>,
    state: BaseState,
}

/// Moves `x` towards `target` by at most `step`.
fn approach(x: f64, target: f64, step: f64) -> f64 {
    if (target - x).abs() <= step {
        target
    } else {
        x + step * (target - x).signum()
    }
}

/// `x` moved towards `target`, accelerating at `up` and decelerating at `down`, for `dt`.
fn ramp(x: f64, target: f64, up: f64, down: f64, dt: f64) -> f64 {
    let faster = target.abs() > x.abs() && target * x >= 0.0;
    approach(x, target, if faster { up } else { down } * dt)
}

impl Sim {
    fn new(world: &World, start: Pose2, cfg: SimRobotConfig) -> Result<Self, SimRobotError> {
        cfg.validate()?;
        let floor = Floorplan::from_world(world, cfg.height)?;
        if ![start.x, start.y, start.heading]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(SimRobotError::Start("is not a number".into()));
        }
        let room = &world.room;
        if !(0.0..=room.width).contains(&start.x) || !(0.0..=room.length).contains(&start.y) {
            return Err(SimRobotError::Start(format!(
                "({:.3}, {:.3}) is outside the room of '{}' (x from 0 to {} m, y from 0 to {} m)",
                start.x, start.y, world.name, room.width, room.length
            )));
        }
        let (gap, what) = floor.nearest(start.x, start.y);
        if gap <= 0.0 {
            return Err(SimRobotError::Start(format!(
                "({:.3}, {:.3}) is inside the {what} of '{}'",
                start.x, start.y, world.name
            )));
        }
        if gap < cfg.radius {
            return Err(SimRobotError::Start(format!(
                "({:.3}, {:.3}) is {gap:.3} m from the {what} of '{}', closer than the robot's radius {} m",
                start.x, start.y, world.name, cfg.radius
            )));
        }
        // The sonar draws its errors from a stream of its own, so that
        // turning it on changes nothing else.
        let sonar = match cfg.sonar {
            Some(noise) => Some((
                SimSonar::new(floor.clone(), noise, cfg.seed ^ SONAR_STREAM)?,
                0,
            )),
            None => None,
        };
        let mut state = BaseState::initial();
        state.battery_volts = cfg.battery_volts;
        state.motors_enabled = true;
        let mut sim = Sim {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            compass_faults: CompassFaultState::new(),
            cfg,
            floor,
            ticks: 0,
            truth: start,
            odometry: Pose2::new(0.0, 0.0, 0.0),
            v: 0.0,
            w: 0.0,
            command: (0.0, 0.0),
            motion: None,
            faults: SimFaults::default(),
            stops: 0,
            trajectory: vec![start],
            sonar,
            state,
        };
        // The whole ring is heard once at the start.
        sim.fire_sonar(usize::MAX);
        sim.refresh_state(false);
        Ok(sim)
    }

    fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    fn check_link(&self) -> Result<(), DeviceError> {
        if self.faults.link_lost {
            Err(DeviceError::LinkLost(LINK_LOST.into()))
        } else {
            Ok(())
        }
    }

    fn set_faults(&mut self, faults: SimFaults) {
        if faults.link_lost && !self.faults.link_lost {
            self.command = (0.0, 0.0);
        }
        self.faults = faults;
        self.state.link = if faults.link_lost {
            LinkState::Lost(LINK_LOST.into())
        } else {
            LinkState::Up
        };
    }

    fn set_velocity(&mut self, v: f64, w: f64) -> Result<(), DeviceError> {
        self.check_link()?;
        if !v.is_finite() {
            return Err(DeviceError::OutOfRange(format!("speed {v} m/s")));
        }
        if !w.is_finite() {
            return Err(DeviceError::OutOfRange(format!("turn rate {w} rad/s")));
        }
        let (vm, wm) = (self.cfg.max_speed, self.cfg.max_turn_rate);
        self.command = (v.clamp(-vm, vm), w.clamp(-wm, wm));
        Ok(())
    }

    fn stop(&mut self) -> Result<(), DeviceError> {
        self.check_link()?;
        self.command = (0.0, 0.0);
        self.stops += 1;
        // Decelerate to rest on the simulated clock; the bound only guards
        // against a speed that never reaches zero.
        let c = &self.cfg;
        let secs = c.max_speed / c.decel + c.max_turn_rate / c.rot_accel + 1.0;
        for _ in 0..(secs / c.tick).ceil() as u64 {
            if self.v == 0.0 && self.w == 0.0 {
                break;
            }
            self.tick(None);
        }
        Ok(())
    }

    fn turn_by(&mut self, delta: f64) -> Result<(), DeviceError> {
        self.check_link()?;
        if !delta.is_finite() {
            return Err(DeviceError::OutOfRange(format!("turn of {delta} rad")));
        }
        self.command = (0.0, 0.0);
        let mut left = delta;
        let limit = delta.abs() / TURN_TIMEOUT_RATE + TURN_SLACK;
        for _ in 0..(limit / self.cfg.tick).ceil() as u64 {
            if left.abs() <= TURN_DONE && self.v == 0.0 && self.w == 0.0 {
                return Ok(());
            }
            self.tick(Some(&mut left));
        }
        if left.abs() <= TURN_DONE && self.v == 0.0 && self.w == 0.0 {
            return Ok(());
        }
        Err(DeviceError::Timeout(format!(
            "the turn of {:.1} degrees was {:.1} degrees short after {limit:.1} s",
            delta.to_degrees(),
            left.to_degrees()
        )))
    }

    /// One tick of simulated time; `turn` is the odometric angle a turn still
    /// has to go, when turning.
    fn tick(&mut self, mut turn: Option<&mut f64>) {
        let n = (self.cfg.tick / SUBSTEP).ceil().max(1.0);
        let dt = self.cfg.tick / n;
        let mut blocked = false;
        for _ in 0..n as usize {
            blocked |= self.substep(dt, turn.as_deref_mut());
        }
        self.ticks += 1;
        self.trajectory.push(self.truth);
        self.refresh_state(blocked);
    }

    /// One integration step; whether an obstacle stopped the motion.
    fn substep(&mut self, dt: f64, turn: Option<&mut f64>) -> bool {
        if self.faults.stuck {
            self.v = 0.0;
            self.w = 0.0;
            return false;
        }
        let turning = turn.as_ref().is_some_and(|left| left.abs() > TURN_DONE);
        let (target_v, command_w) = match turn {
            Some(_) => (0.0, 0.0),
            None => self.command,
        };
        if self.motion.is_none() && (target_v != 0.0 || command_w != 0.0 || turning) {
            let o = self.cfg.odometry;
            let m = MAX_RELATIVE_ERROR;
            self.motion = Some(MotionError {
                distance: (o.distance_sigma * self.normal()).clamp(-m, m),
                turn: (o.turn_sigma * self.normal()).clamp(-m, m),
                drift: o.drift_sigma * self.normal(),
            });
        }
        let err = self.motion.unwrap_or(MotionError {
            distance: 0.0,
            turn: 0.0,
            drift: 0.0,
        });
        let c = &self.cfg;
        self.v = ramp(self.v, target_v, c.accel, c.decel, dt);
        let ds = self.v * dt;
        let mut finished_turn = false;
        self.w = match &turn {
            Some(left) if turning => {
                // What the true turn must be for the odometry to reach its target.
                let true_left = (**left - err.drift * ds.abs()) / (1.0 + err.turn);
                let want = true_left.signum()
                    * c.max_turn_rate
                        .min((2.0 * c.rot_accel * true_left.abs()).sqrt());
                if (want * dt).abs() >= true_left.abs() {
                    finished_turn = true;
                    true_left / dt
                } else {
                    ramp(self.w, want, c.rot_accel, c.rot_accel, dt)
                }
            }
            _ => ramp(self.w, command_w, c.rot_accel, c.rot_accel, dt),
        };
        let dth = self.w * dt;
        let (moved, blocked) = self.translate(ds, dth);
        if blocked {
            self.v = 0.0;
        }
        self.truth = Pose2::new(self.truth.x, self.truth.y, self.truth.heading + dth);
        // The odometry integrates what the wheels did, with this motion's errors.
        let ds_o = moved * (1.0 + err.distance);
        let dth_o = dth * (1.0 + err.turn) + err.drift * moved.abs();
        let mid = self.odometry.heading + dth_o / 2.0;
        self.odometry = Pose2::new(
            self.odometry.x + ds_o * mid.cos(),
            self.odometry.y + ds_o * mid.sin(),
            self.odometry.heading + dth_o,
        );
        if let Some(left) = turn {
            *left -= dth_o;
            if finished_turn {
                *left = 0.0;
                self.w = 0.0;
            }
        }
        let still = self.v == 0.0 && self.w == 0.0;
        if still && target_v == 0.0 && command_w == 0.0 && !turning {
            self.motion = None;
        }
        blocked
    }
}

impl Sim {
    /// Drives the true position `ds` metres along the heading at the middle
    /// of a turn by `dth`, as far as the floor is free: the distance moved and
    /// whether something was in the way. Turning is always free (the robot is
    /// a disc).
    fn translate(&mut self, ds: f64, dth: f64) -> (f64, bool) {
        if ds == 0.0 {
            return (0.0, false);
        }
        let (s, c) = (self.truth.heading + dth / 2.0).sin_cos();
        let r = self.cfg.radius;
        let free = |f: f64| {
            self.floor
                .clearance(self.truth.x + f * ds * c, self.truth.y + f * ds * s)
                >= r
        };
        let f = if free(1.0) {
            1.0
        } else {
            // The point of contact: the farthest free fraction of the step.
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..CONTACT_ITERATIONS {
                let mid = (lo + hi) / 2.0;
                if free(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        self.truth.x += f * ds * c;
        self.truth.y += f * ds * s;
        (f * ds, f < 1.0)
    }

    /// The state after a tick: odometry, speeds, stall, a fresh compass reading.
    fn refresh_state(&mut self, blocked: bool) {
        // The noise comes from the odometry's stream, drawn whether or not
        // the faults drop the reading, so that faults never change the
        // odometry; the dropouts have their own seeded streams.
        let compass = match &self.cfg.compass {
            None => None,
            Some(c) => {
                let noise = c.sigma * self.rng.sample::<f64, _>(StandardNormal);
                c.faults.read(
                    self.truth.heading + c.bias,
                    self.truth.x,
                    self.truth.y,
                    noise,
                    &mut self.compass_faults,
                )
            }
        };
        let half = self.cfg.track_width / 2.0;
        let s = &mut self.state;
        s.pose = self.odometry;
        s.velocity = self.v;
        s.rot_velocity = self.w;
        s.wheels = (self.v - self.w * half, self.v + self.w * half);
        s.stalled = (blocked, blocked);
        s.moving = self.v != 0.0 || self.w != 0.0;
        s.compass = compass;
        s.updates = self.ticks;
        let per_tick = self.sonar.as_ref().map_or(0, |(s, _)| s.noise().per_tick);
        self.fire_sonar(per_tick);
    }

    /// Fires the next `count` transducers of the ring (at most once each) at
    /// the true pose, keeping each one's latest reading in the state; a
    /// missed echo reads the maximum range.
    fn fire_sonar(&mut self, count: usize) {
        let Some((sonar, next)) = self.sonar.as_mut() else {
            return;
        };
        let len = sonar.ring().transducers.len();
        let max = sonar.ring().max_range;
        for _ in 0..count.min(len) {
            let n = *next as u8;
            let range = sonar.range(self.truth, n).unwrap_or(max);
            match self.state.sonar.iter_mut().find(|(k, _)| *k == n) {
                Some(r) => r.1 = range,
                None => self.state.sonar.push((n, range)),
            }
            *next = (*next + 1) % len;
        }
    }
}

/// A simulated Pioneer 2AT in a world: a cheap handle (clones share the
/// robot) that implements [`MobileBase`] and [`Compass`].
///
/// Time is simulated: each [`MobileBase::next_state`] advances the robot by
/// one tick with the velocity command in force (after the acceleration
/// limits) and returns at once; [`MobileBase::turn_by`] and
/// [`MobileBase::stop`] run the clock until the turn is done or the robot is
/// at rest. [`MobileBase::set_velocity`] clamps to the top speeds and takes
/// effect from the next tick.
///
/// [`BaseState::pose`] is the odometry, which starts at (0, 0, 0) like the
/// Pioneer's after connecting; [`SimRobot::truth`] is where the robot really
/// is in the world. The robot is a disc of [`SimRobotConfig::radius`]: it
/// stops at the point of contact with a wall or a box and reports both wheels
/// stalled while the command pushes it on.
#[derive(Clone)]
pub struct SimRobot {
    inner: Arc<Mutex<Sim>>,
}

impl std::fmt::Debug for SimRobot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self.lock();
        f.debug_struct("SimRobot")
            .field("truth", &s.truth)
            .field("odometry", &s.odometry)
            .field("ticks", &s.ticks)
            .field("faults", &s.faults)
            .finish()
    }
}

impl SimRobot {
    /// A robot at rest at `start` in `world`; an error for a bad setting or a
    /// start closer to a wall or box than the robot's radius.
    pub fn new(world: &World, start: Pose2, config: SimRobotConfig) -> Result<Self, SimRobotError> {
        Ok(Self {
            inner: Arc::new(Mutex::new(Sim::new(world, start, config)?)),
        })
    }

    fn lock(&self) -> MutexGuard<'_, Sim> {
        // A panic elsewhere cannot leave the simulation half-updated in a way
        // that matters to a test reading it afterwards.
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The settings it was built with.
    pub fn config(&self) -> SimRobotConfig {
        self.lock().cfg.clone()
    }

    /// Where the robot really is in the world.
    pub fn truth(&self) -> Pose2 {
        self.lock().truth
    }

    /// What its odometry says (the same as `state().pose`).
    pub fn odometry(&self) -> Pose2 {
        self.lock().odometry
    }

    /// The true poses: the start, then one per tick.
    pub fn trajectory(&self) -> Vec<Pose2> {
        self.lock().trajectory.clone()
    }

    /// The true pose as a [`PoseSource`] for the simulated cameras.
    pub fn truth_source(&self) -> PoseSource {
        let robot = self.clone();
        Arc::new(move || robot.truth())
    }

    /// Simulated time since the start.
    pub fn now(&self) -> Duration {
        let s = self.lock();
        Duration::from_secs_f64(s.ticks as f64 * s.cfg.tick)
    }

    /// The stop commands taken so far.
    pub fn stops(&self) -> u64 {
        self.lock().stops
    }

    /// Whether the robot is at rest with no motion commanded.
    pub fn is_stopped(&self) -> bool {
        let s = self.lock();
        s.command == (0.0, 0.0) && s.v == 0.0 && s.w == 0.0
    }

    /// The faults in force.
    pub fn faults(&self) -> SimFaults {
        self.lock().faults
    }

    /// Puts faults on the robot (or takes them off) from now on.
    pub fn set_faults(&self, faults: SimFaults) {
        self.lock().set_faults(faults);
    }

    /// The floor plan the robot collides with.
    pub fn floorplan(&self) -> Floorplan {
        self.lock().floor.clone()
    }
}

impl MobileBase for SimRobot {
    fn set_velocity(&self, v: f64, w: f64) -> BoxFuture<'_, Result<(), DeviceError>> {
        Box::pin(async move { self.lock().set_velocity(v, w) })
    }

    fn turn_by(&self, delta: f64) -> BoxFuture<'_, Result<(), DeviceError>> {
        Box::pin(async move { self.lock().turn_by(delta) })
    }

    fn stop(&self) -> BoxFuture<'_, Result<(), DeviceError>> {
        Box::pin(async move { self.lock().stop() })
    }

    fn state(&self) -> BaseState {
        self.lock().state.clone()
    }

    fn next_state(&self) -> BoxFuture<'_, Result<BaseState, DeviceError>> {
        Box::pin(async move {
            let mut s = self.lock();
            s.check_link()?;
            s.tick(None);
            Ok(s.state.clone())
        })
    }

    fn motion_limits(&self) -> MotionLimits {
        let c = self.config();
        MotionLimits {
            accel: c.accel,
            decel: c.decel,
            state_period: Duration::from_secs_f64(c.tick),
            latency: Duration::ZERO,
        }
    }

    fn sonar_ring(&self) -> Option<SonarRing> {
        let s = self.lock();
        let (sonar, _) = s.sonar.as_ref()?;
        let mut ring = sonar.ring().clone();
        // Each transducer fires once in this many ticks.
        let ticks = ring
            .transducers
            .len()
            .div_ceil(sonar.noise().per_tick.max(1));
        ring.cycle = Duration::from_secs_f64(ticks as f64 * s.cfg.tick);
        Some(ring)
    }
}

impl Compass for SimRobot {
    fn compass_heading(&self) -> Option<f64> {
        self.lock().state.compass
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::OdometryNoise;
    use cataglyph_render::presets;

    fn sim(cfg: SimRobotConfig) -> Sim {
        let world = presets::load("robot-lab").unwrap();
        Sim::new(&world, Pose2::new(5.0, 3.0, 0.0), cfg).unwrap()
    }

    #[test]
    fn ramps_accelerate_and_decelerate_at_their_own_rates() {
        assert_eq!(approach(0.0, 1.0, 0.25), 0.25);
        assert_eq!(approach(0.9, 1.0, 0.25), 1.0);
        // speeding up at 1, slowing down (or reversing) at 2
        assert_eq!(ramp(0.5, 1.0, 1.0, 2.0, 0.1), 0.6);
        assert_eq!(ramp(0.5, 0.0, 1.0, 2.0, 0.1), 0.3);
        assert_eq!(ramp(0.1, -1.0, 1.0, 2.0, 0.1), -0.1);
        assert_eq!(ramp(-0.5, -1.0, 1.0, 2.0, 0.1), -0.6);
    }

    #[test]
    fn each_motion_from_rest_draws_its_own_errors() {
        let mut s = sim(SimRobotConfig::default());
        assert!(s.motion.is_none());
        s.set_velocity(0.3, 0.0).unwrap();
        s.tick(None);
        let first = s.motion.expect("moving");
        // steering on the move keeps the motion's errors
        s.set_velocity(0.3, 0.1).unwrap();
        s.tick(None);
        assert_eq!(s.motion.map(|m| m.distance), Some(first.distance));
        s.stop().unwrap();
        assert!(s.motion.is_none() && s.v == 0.0 && s.w == 0.0);
        s.set_velocity(0.3, 0.0).unwrap();
        s.tick(None);
        assert_ne!(s.motion.map(|m| m.distance), Some(first.distance));
    }

    #[test]
    fn a_long_tick_is_integrated_in_small_steps() {
        // One tick of a second: the same motion as ten ticks of 0.1 s.
        let mut long = sim(SimRobotConfig {
            tick: 1.0,
            odometry: OdometryNoise::NONE,
            ..SimRobotConfig::default()
        });
        let mut short = sim(SimRobotConfig {
            odometry: OdometryNoise::NONE,
            ..SimRobotConfig::default()
        });
        long.set_velocity(0.4, 0.5).unwrap();
        short.set_velocity(0.4, 0.5).unwrap();
        long.tick(None);
        (0..10).for_each(|_| short.tick(None));
        assert!(long.truth.distance_to(&short.truth) < 1e-9);
        assert!((long.truth.heading - short.truth.heading).abs() < 1e-9);
    }
}
