//! The navigation loop of Cataglyph: the whole system of the paper.
//!
//! The robot localises in its place-signature map (Section 2.3), plans a path
//! of places through the map's graph, and homes from node to node, each
//! arrival checked by matching the place's signature. A leg is directed by a
//! homing signal ([`HomingSignal`]): the essential-matrix direction to the
//! next place by default, the paper's Average Landmark Vector (Section 2.4),
//! the ALV over the landmarks shared with the next place's signature, or
//! homing in scale space over them. It runs on the traits of `cataglyph-robot`, so the same loop drives
//! the Pioneer over P2OS, the protocol simulators over a pseudo-terminal, and
//! the simulated robot of `cataglyph-sim`.
//!
//! - [`source`]: where panoramas come from ([`PanoramaSource`]): a panoramic
//!   camera, or a pan-tilt sweep ([`sweep`]);
//! - [`motion`]: turning and driving a distance with velocity commands;
//! - [`avoid`]: the sonar's reactive layer under the homing step: the way
//!   round what the ring hears, and drives that stop short of it;
//! - [`camera`]: how the map's panoramas were taken ([`MapCamera`]);
//! - [`heading`]: the heading the loop steers by: the magnetic compass,
//!   fixes from the images (the verified geometry, the image-difference
//!   compass), both fused, odometry between fixes;
//! - [`places`]: the map as the loop uses it ([`NavMap`]), and the home
//!   vectors over shared landmarks;
//! - [`navigator`]: the loop ([`Navigator`]), its events and report.
#![deny(missing_docs)]

pub mod avoid;
pub mod camera;
mod error;
pub mod heading;
pub mod motion;
pub mod navigator;
pub mod places;
pub mod source;
pub mod sweep;

pub use camera::MapCamera;
pub use error::{BlindFrame, ConfigProblem, LostReason, MapProblem, NavError};
pub use heading::{HeadingMode, HeadingSource, HeadingTracker};
pub use navigator::{
    both, on_events, ArrivalRule, HomingSignal, LegReport, NavConfig, NavEvent, NavFailure,
    NavReport, Navigator, OdometryGate, Recoveries, Recovery, Robot, SonarStep, View, ViewPurpose,
    Watch,
};
pub use places::{NavMap, NavPlace};
pub use source::{Observation, Panorama, PanoramaSource, PanoramicCamera};
pub use sweep::{sweep_geometry, SweepSource, SWEEP_PANORAMA_WIDTH};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
