//! The robot of Cataglyph: a Pioneer 2AT base spoken to over P2OS, a PTU-46
//! pan-tilt unit carrying the camera, camera capture, and (feature
//! `simulators`) simulators of the base and the unit that speak the same bytes.
//!
//! The drivers implement the traits of `cataglyph-robot-api`
//! ([`MobileBase`], [`Compass`], [`PanTilt`], [`Camera`]), through which the
//! navigation loop sees the hardware; their own errors ([`RobotError`]) map
//! onto its [`DeviceError`]. The protocol code ([`codec`], [`sip`],
//! [`commands`]) is pure and builds without OpenCV; the camera module needs
//! the `camera` feature. A PTU-46 on the robot's auxiliary serial port speaks
//! through the P2OS link ([`aux_port`], [`Ptu46::over_aux`]).
//!
//! Units: metres and radians inside, counter-clockwise angles; millimetres,
//! degrees and the robot's own units only on the wire.
#![deny(missing_docs)]

pub mod aux_port;
#[cfg(feature = "camera")]
pub mod camera;
pub mod codec;
pub mod commands;
pub mod driver;
pub mod error;
#[cfg(feature = "simulators")]
pub mod faults;
pub mod handshake;
pub mod identity;
pub mod ptu;
// The pseudo-terminal and the serial transport hand file descriptors to
// the OS and to tokio: the only unsafe code of the workspace, each block with
// its SAFETY comment.
#[cfg(feature = "simulators")]
#[allow(unsafe_code)]
pub mod pty;
#[cfg(feature = "simulators")]
mod sim_aux;
#[cfg(feature = "simulators")]
pub mod sim_link;
#[cfg(feature = "simulators")]
pub mod sim_pioneer;
#[cfg(feature = "simulators")]
pub mod sim_ptu;
pub mod sip;
#[allow(unsafe_code)]
pub mod transport;
mod turn;

pub use aux_port::AuxLine;
pub use cataglyph_robot_api::{
    BaseState, BoxFuture, Camera, Compass, DeviceError, Frame, LinkState, MobileBase, PanTilt,
    PanTiltLimits,
};
pub use driver::P2osRobot;
pub use error::{Result, RobotError};
pub use handshake::P2osConfig;
pub use ptu::{Ptu46, PtuConfig};
/// The async runtime the drivers run on, for binaries that have none of their own.
pub use tokio;

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
