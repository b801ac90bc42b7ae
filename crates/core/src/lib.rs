//! The shared vocabulary of Cataglyph.
//!
//! Every crate of the navigation stack speaks in these types: a [`Bearing`] is the
//! direction towards a feature seen from the robot, a [`Feature`] is a bearing with
//! the scale and descriptor that came with it, a [`Pose2`] is the robot on the
//! floor, and [`angle`] holds the few pieces of angle maths the paper relies on
//! (the angular difference of Eq. 6 among them).
//!
//! Conventions: angles are radians; azimuth is counter-clockwise from the robot's
//! forward axis; the world frame has x forward, y left, z up; lengths are metres.
#![deny(missing_docs)]

pub mod angle;
mod bearing;
pub mod camera;
pub mod data;
pub mod dataset;
mod duplicates;
mod feature;
pub mod geometry;
pub mod image;
pub mod lanes;
mod pose;
mod signature;
pub mod stability;
pub mod strip;

pub use bearing::Bearing;
pub use camera::Pinhole;
pub use duplicates::Duplicates;
pub use feature::{Descriptor, Feature, Strength};
pub use image::Gray;
pub use pose::Pose2;
pub use signature::{PlaceId, Signature};
pub use strip::{Strip, StripSampler, StripSpec};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
