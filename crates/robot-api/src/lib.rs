//! The robot as the navigation loop sees it, whatever the hardware: a mobile
//! base ([`MobileBase`]), a compass ([`Compass`]), a pan-tilt unit
//! ([`PanTilt`]) and a camera ([`Camera`]), the state a base reports
//! ([`BaseState`]), the one error every device call returns
//! ([`DeviceError`]), and the panorama sweep that pans, turns and captures
//! through them ([`acquisition`]), the seeded compass faults the
//! simulators put on a compass ([`compass`]), and the sonar ring whose
//! ranges the base reports ([`sonar`]).
//!
//! The P2OS and PTU-46 drivers of `cataglyph-robot` and the simulated robot of
//! `cataglyph-sim` implement the traits; the navigation loop depends on this
//! crate only, not on any protocol.
//!
//! Units: metres and radians, counter-clockwise angles.
#![deny(missing_docs)]

pub mod acquisition;
pub mod compass;
pub mod error;
pub mod sonar;
pub mod traits;

pub use compass::{CompassFault, CompassFaultState, CompassFaults};
pub use error::{DeviceError, DeviceResult};
pub use sonar::{SonarRanger, SonarRing, Transducer};
pub use traits::{
    BaseState, BoxFuture, Camera, Compass, Frame, LinkState, MobileBase, MotionLimits, PanTilt,
    PanTiltLimits,
};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
