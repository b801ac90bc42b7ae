//! The simulated robot: a Pioneer-like base and the cameras of the paper in a
//! textured world, behind the same traits as the hardware
//! ([`cataglyph_robot_api::MobileBase`], [`cataglyph_robot_api::Compass`],
//! [`cataglyph_robot_api::PanTilt`], [`cataglyph_robot_api::Camera`]), so that the
//! navigation loop drives it exactly as it drives the real robot.
//!
//! - [`SimRobot`]: unicycle kinematics with acceleration limits on a simulated
//!   clock (every [`next_state`](cataglyph_robot_api::MobileBase::next_state) is one
//!   tick, nothing sleeps), odometry with seeded errors beside the true pose,
//!   a noisy compass with seeded faults ([`CompassFaults`]: a disturbance
//!   field, dropouts, no compass at all), collisions with the world's walls
//!   and boxes, the Pioneer 2AT's sonar ring hearing them ([`SimSonar`],
//!   when [`SimRobotConfig::sonar`] turns it on), and faults (a stuck base,
//!   a lost link).
//! - [`SimPanoramaCamera`]: the cylindrical panorama at the robot's true pose,
//!   as `cataglyph render grid` makes them.
//! - [`SimPanTilt`] and [`SimPinholeCamera`]: a PTU-46 carrying a pinhole
//!   camera, for [`cataglyph_robot_api::acquisition::sweep`].
//!
//! Frames and headings: the world frame of [`cataglyph_render::World`] (x along
//! the room's width, y along its length, z up). Headings are radians counter-
//! clockwise; the simulated compass's north is the world's +x axis, so a
//! compass without bias or noise reads the true heading.
//!
//! The cameras take the true pose from a [`PoseSource`]: [`SimRobot::truth_source`]
//! here, or the protocol simulator's truth when the real driver talks to a
//! simulated Pioneer on a pseudo-terminal:
//!
//! ```no_run
//! # use std::sync::Arc;
//! # use cataglyph_robot::sim_link::SimHandle;
//! # use cataglyph_robot::sim_pioneer::PioneerSim;
//! # use cataglyph_sim::PoseSource;
//! # fn f(handle: Arc<SimHandle<PioneerSim>>) {
//! let truth: PoseSource = Arc::new(move || handle.with(|sim| sim.truth()));
//! # }
//! ```
#![deny(missing_docs)]

mod base;
mod camera;
mod config;
mod floorplan;
mod sonar;

use std::sync::Arc;

use cataglyph_core::Pose2;

pub use base::SimRobot;
pub use camera::{
    BlackFrames, HeadSource, PanTiltCameraConfig, PanoramaCameraConfig, SimPanTilt,
    SimPanoramaCamera, SimPinholeCamera, PTU46_LIMITS,
};
/// The compass faults of [`CompassNoise::faults`], from `cataglyph-robot-api`.
pub use cataglyph_robot_api::compass::{CompassFault, CompassFaults};
pub use config::{
    CompassNoise, OdometryNoise, SimFaults, SimRobotConfig, PIONEER_MAX_SPEED,
    PIONEER_MAX_TURN_RATE,
};
pub use floorplan::{Floorplan, FreeSpace};
pub use sonar::{SimSonar, SonarNoise, BEAM_RAYS};

use cataglyph_render::WorldError;

/// Where a simulated camera learns the robot's true pose.
pub type PoseSource = Arc<dyn Fn() -> Pose2 + Send + Sync>;

/// Why a simulated robot or camera could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SimRobotError {
    /// A setting is out of range.
    #[error("simulated robot: {0}")]
    Config(String),
    /// The start pose is not free floor.
    #[error("simulated robot: start pose {0}")]
    Start(String),
    /// The world description is not valid.
    #[error(transparent)]
    World(#[from] WorldError),
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
