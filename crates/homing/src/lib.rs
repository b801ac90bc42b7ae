//! Average Landmark Vector homing (Lambrinos et al.), as the paper uses it.
//!
//! - [`AverageLandmarkVector`]: Eq. 3, the mean of the floor-plane unit vectors
//!   towards the features of a [`Snapshot`];
//! - [`home_vector`]: Eq. 5, `ALV(current) - ALV(home)`, after both snapshots are
//!   turned into the common compass frame (each comes with the heading it was
//!   taken at); [`matched_home_vector`], the same over corresponding landmarks
//!   only, which is the descent direction of a convex function whose minimum
//!   is home; [`scale_home_vector`], homing in scale space (Churchill and
//!   Vardy): matched landmarks that grew push away, those that shrank pull,
//!   in the current view's frame (no compass);
//! - [`compass`]: the image-difference compass over two panoramas' strips
//!   ([`strip_rotation`]), for a heading without a magnetic compass;
//! - [`HomingSignal`]: the names of the homing signals (the ALV, the matched
//!   ALV, scale space, the essential matrix's direction);
//! - [`HomingController`]: the paper's rules for when the home vector gives no
//!   direction (zero vector: a small random step; empty projection: the previous
//!   vector, a bounded number of times in a row);
//! - [`ElevationBand`]: which features take part (all, upper or lower half, or a
//!   band about the horizon);
//! - [`metrics`]: Eq. 6 per homing task, Eq. 7 over a set of places, and the other
//!   figures of the paper's tables.
#![deny(missing_docs)]

mod alv;
mod band;
pub mod compass;
mod controller;
pub mod metrics;
mod scale;
mod signal;

pub use alv::{
    home_vector, matched_home_vector, AverageLandmarkVector, HomeVector, HomingError, Snapshot,
};
pub use band::{ElevationBand, ParseBandError};
pub use compass::{strip_rotation, CompassError, StripRotation};
pub use controller::{HomingController, HomingFailure, Step, StepKind};
pub use scale::{scale_home_vector, ScaledPair};
pub use signal::HomingSignal;

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
