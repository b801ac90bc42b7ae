//! What the navigation loop needs from a robot, independent of the hardware: a
//! mobile base, a compass, a pan-tilt unit and a camera.
//!
//! The methods that wait return boxed futures so that the traits stay object
//! safe: the loop holds a `Box<dyn MobileBase>` that is the P2OS driver on the
//! robot and a simulated robot elsewhere.

use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use cataglyph_core::Pose2;
use serde::Serialize;

use crate::error::DeviceResult as Result;
use crate::sonar::SonarRing;

/// A boxed, sendable future: what the traits' waiting methods return.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// Whether the link to the base is up.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum LinkState {
    /// Connected, state updates arriving.
    Up,
    /// No update in time, or the link failed: the reason.
    Lost(String),
    /// Closed on purpose: the reason (shutdown, Ctrl-C, drop).
    Closed(String),
}

/// The latest state of a mobile base.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaseState {
    /// Odometry pose: metres and radians, counter-clockwise, in the frame of the
    /// last odometry reset.
    pub pose: Pose2,
    /// Forward speed, m/s.
    pub velocity: f64,
    /// Turn rate, rad/s counter-clockwise.
    pub rot_velocity: f64,
    /// Left and right wheel speeds, m/s.
    pub wheels: (f64, f64),
    /// Battery, volts.
    pub battery_volts: f64,
    /// Left and right wheels stalled.
    pub stalled: (bool, bool),
    /// Front bumper bits.
    pub front_bumpers: u8,
    /// Rear bumper bits.
    pub rear_bumpers: u8,
    /// Motors enabled.
    pub motors_enabled: bool,
    /// Emergency stop engaged.
    pub estop: bool,
    /// The robot says it is moving.
    pub moving: bool,
    /// Compass heading in the project's convention (radians, counter-clockwise
    /// from magnetic north), when a compass answers.
    pub compass: Option<f64>,
    /// Latest sonar ranges, metres, by sonar number.
    pub sonar: Vec<(u8, f64)>,
    /// State updates taken in so far (on a Pioneer, one per SIP).
    pub updates: u64,
    /// Updates refused as physically impossible (on a serial link, a corrupted
    /// packet that passed the checksum).
    pub implausible: u64,
    /// Whether the link is up.
    pub link: LinkState,
}

impl BaseState {
    /// A state before any update.
    pub fn initial() -> Self {
        BaseState {
            pose: Pose2::new(0.0, 0.0, 0.0),
            velocity: 0.0,
            rot_velocity: 0.0,
            wheels: (0.0, 0.0),
            battery_volts: 0.0,
            stalled: (false, false),
            front_bumpers: 0,
            rear_bumpers: 0,
            motors_enabled: false,
            estop: false,
            moving: false,
            compass: None,
            sonar: Vec::new(),
            updates: 0,
            implausible: 0,
            link: LinkState::Up,
        }
    }
}

/// What a client needs to know of a base to stop it where it wants: how it
/// speeds up and brakes, and how often and how late it hears of a command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionLimits {
    /// Forward acceleration, m/s^2 (the base's own ramp towards a faster
    /// speed).
    pub accel: f64,
    /// Forward deceleration, m/s^2 (its ramp when told to slow down or stop).
    pub decel: f64,
    /// Time between two state updates.
    pub state_period: Duration,
    /// Time from the moment a state describes to the moment the base acts on
    /// a command sent in answer to it (the bytes on the link both ways).
    pub latency: Duration,
}

impl MotionLimits {
    /// The Pioneer 2AT's firmware defaults: TransAccel and TransDecel 300
    /// mm/s^2, a SIP every 100 ms, and no latency assumed.
    pub const P2AT: MotionLimits = MotionLimits {
        accel: 0.3,
        decel: 0.3,
        state_period: Duration::from_millis(100),
        latency: Duration::ZERO,
    };

    /// The distance and the speed after `secs` of the base's ramp from
    /// `speed` towards `target` (m/s, along one line): the acceleration
    /// where it speeds up in the same direction, the deceleration otherwise.
    pub fn ramp(&self, speed: f64, target: f64, secs: f64) -> (f64, f64) {
        let faster = target.abs() > speed.abs() && target * speed >= 0.0;
        let rate = if faster { self.accel } else { self.decel };
        let t = ((target - speed).abs() / rate).min(secs);
        let v = if t < secs {
            target
        } else {
            speed + (target - speed).signum() * rate * t
        };
        ((speed + v) / 2.0 * t + v * (secs - t), v)
    }

    /// How far a base at `speed` brakes to rest, signed as the speed.
    pub fn braking(&self, speed: f64) -> f64 {
        speed * speed.abs() / (2.0 * self.decel)
    }

    /// How far a base at `speed` m/s (towards a target; negative is away)
    /// goes before it rests if told to stop now, while `commanded` is the
    /// command in force: for the latency it keeps ramping towards the
    /// command, then it brakes.
    pub fn stopping_distance(&self, speed: f64, commanded: f64) -> f64 {
        let (during, v) = self.ramp(speed, commanded, self.latency.as_secs_f64());
        during + self.braking(v)
    }

    /// How far the base goes before it rests if told `next` now and to
    /// stop at the next state: the command in force for the latency, `next`
    /// for a state period, then braking.
    pub fn stop_after_next(&self, speed: f64, commanded: f64, next: f64) -> f64 {
        let (d1, v1) = self.ramp(speed, commanded, self.latency.as_secs_f64());
        let (d2, v2) = self.ramp(v1, next, self.state_period.as_secs_f64());
        d1 + d2 + self.braking(v2)
    }

    /// The fastest command from 0 to `most` m/s after which the base, told
    /// to stop at the next state, still rests within `remaining` metres
    /// ([`MotionLimits::stop_after_next`]); 0 where none does.
    pub fn approach_speed(&self, remaining: f64, speed: f64, commanded: f64, most: f64) -> f64 {
        let fits = |c: f64| self.stop_after_next(speed, commanded, c) <= remaining;
        if !(most > 0.0 && fits(0.0)) {
            return 0.0;
        }
        if fits(most) {
            return most;
        }
        // The distance grows with the command: bisect, to well below 1 mm/s.
        let (mut lo, mut hi) = (0.0, most);
        for _ in 0..40 {
            let mid = (lo + hi) / 2.0;
            if fits(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// A base that takes velocity commands and reports odometry, stall and battery.
pub trait MobileBase: Send + Sync {
    /// Drive at `v` m/s forward and `w` rad/s counter-clockwise until told
    /// otherwise (the driver keeps the command alive).
    fn set_velocity(&self, v: f64, w: f64) -> BoxFuture<'_, Result<()>>;
    /// Turn in place by `delta` radians (counter-clockwise positive) and wait
    /// until the turn is done.
    fn turn_by(&self, delta: f64) -> BoxFuture<'_, Result<()>>;
    /// Stop, decelerating.
    fn stop(&self) -> BoxFuture<'_, Result<()>>;
    /// The latest state (no waiting).
    fn state(&self) -> BaseState;
    /// Waits for the next state update from the robot.
    fn next_state(&self) -> BoxFuture<'_, Result<BaseState>>;
    /// How the base brakes and how often and how late it reports, for
    /// planning where it stops; a base that knows no better is a Pioneer
    /// 2AT with its firmware's defaults ([`MotionLimits::P2AT`]).
    fn motion_limits(&self) -> MotionLimits {
        MotionLimits::P2AT
    }
    /// The sonar ring whose ranges [`BaseState::sonar`] carries, when the
    /// base has one and fires it; `None` (the default) for a base without
    /// sonar, or with its sonar off.
    fn sonar_ring(&self) -> Option<SonarRing> {
        None
    }
}

/// A compass: the robot's heading against magnetic north.
pub trait Compass: Send + Sync {
    /// Radians counter-clockwise from magnetic north, or `None` without a reading.
    fn compass_heading(&self) -> Option<f64>;
}

/// Pan and tilt limits, radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PanTiltLimits {
    /// Smallest pan.
    pub pan_min: f64,
    /// Largest pan.
    pub pan_max: f64,
    /// Smallest tilt.
    pub tilt_min: f64,
    /// Largest tilt.
    pub tilt_max: f64,
}

impl PanTiltLimits {
    /// Whether a pan-tilt pair is inside the limits.
    pub fn contains(&self, pan: f64, tilt: f64) -> bool {
        (self.pan_min..=self.pan_max).contains(&pan)
            && (self.tilt_min..=self.tilt_max).contains(&tilt)
    }
}

/// A pan-tilt unit. Pan is counter-clockwise from the robot's forward axis,
/// tilt positive upwards, both radians.
pub trait PanTilt: Send {
    /// The unit's limits.
    fn limits(&self) -> PanTiltLimits;
    /// Moves to a pan and tilt and waits until the move has finished.
    fn move_to(&mut self, pan: f64, tilt: f64) -> BoxFuture<'_, Result<()>>;
    /// Where the unit is.
    fn position(&mut self) -> BoxFuture<'_, Result<(f64, f64)>>;
}

/// An image: rows of pixels, 8 bits per channel, BGR order for three channels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// 1 (grey) or 3 (BGR).
    pub channels: u8,
    /// `width * height * channels` bytes, row by row.
    pub data: Vec<u8>,
    /// Frames captured before this one by the same camera.
    pub sequence: u64,
}

impl Frame {
    /// The pixel value of channel `c` at column `x`, row `y`.
    pub fn at(&self, x: u32, y: u32, c: u8) -> Option<u8> {
        if x >= self.width || y >= self.height || c >= self.channels {
            return None;
        }
        let i =
            ((y as usize * self.width as usize + x as usize) * self.channels as usize) + c as usize;
        self.data.get(i).copied()
    }
}

/// A camera that returns frames.
pub trait Camera: Send {
    /// The next frame.
    fn capture(&mut self) -> BoxFuture<'_, Result<Frame>>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stops_and_approaches_follow_the_ramp() {
        let l = MotionLimits {
            latency: Duration::from_millis(50),
            ..MotionLimits::P2AT
        };
        // Cruising: 50 ms at 0.3 m/s, then 0.3^2 / (2 * 0.3).
        assert!((l.stopping_distance(0.3, 0.3) - (0.015 + 0.15)).abs() < 1e-12);
        // Still speeding up towards 0.5 m/s: 0.3 -> 0.315 m/s in the 50 ms.
        let (d, v) = l.ramp(0.3, 0.5, 0.05);
        assert!((v - 0.315).abs() < 1e-12 && (d - 0.015375).abs() < 1e-12);
        assert!(l.stopping_distance(0.3, 0.5) > l.stopping_distance(0.3, 0.3));
        // Slowing down to a command reached within the time: held after.
        let (d, v) = l.ramp(0.3, 0.27, 0.2);
        assert_eq!(v, 0.27);
        assert!((d - (0.285 * 0.1 + 0.27 * 0.1)).abs() < 1e-12);
        // Backwards braking is signed.
        assert!((l.braking(-0.3) + 0.15).abs() < 1e-12);
        // The approach: a stop at the next state after it ends at the target.
        // (A state period of speeding up reaches 0.33 m/s at the most.)
        let c = l.approach_speed(0.2, 0.3, 0.3, 1.0);
        assert!(c > 0.3 && c < 0.33, "{c}");
        assert!((l.stop_after_next(0.3, 0.3, c) - 0.2).abs() < 1e-9);
        // Room to spare gives the most; too late gives none.
        assert_eq!(l.approach_speed(10.0, 0.3, 0.3, 0.5), 0.5);
        assert_eq!(l.approach_speed(0.05, 0.3, 0.3, 1.0), 0.0);
        assert_eq!(l.approach_speed(f64::NAN, 0.3, 0.3, 1.0), 0.0);
    }
}
