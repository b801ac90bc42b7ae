//! What the navigation loop needs from a robot, independent of the hardware: a
//! mobile base, a compass, a pan-tilt unit and a camera.
//!
//! The methods that wait return boxed futures so that the traits stay object
//! safe: the loop holds a `Box<dyn MobileBase>` that is the P2OS driver on the
//! robot and a simulated robot elsewhere.

use std::future::Future;
use std::pin::Pin;

use cataglyph_core::Pose2;
use serde::Serialize;

use crate::error::DeviceResult as Result;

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
