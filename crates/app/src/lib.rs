//! The Cataglyph application as a library: what the command line, the examples
//! and the end-to-end tests share, so that each is argument parsing and printing
//! around the same calls.
//!
//! - [`navigate`]: a navigation run on the simulated robot, the P2OS driver
//!   against the protocol simulator, or the robot; its summary, trace and plot.
//! - [`nav_eval`]: the navigation benchmark, seeded pairs over a map's
//!   places and the misses by cause.
//! - [`catchment`]: the return ratio of a map's places under a homing signal.
//! - [`compass_eval`]: each heading source (magnetic compass, visual fixes,
//!   fused) against the truth on rendered queries.
//! - [`mapbuild`]: a place-signature map from a data set of panoramas.
//! - [`world`]: worlds by name or file, their scenes, work on N threads.
//! - [`runlog`]: a run as an MCAP log and a live Foxglove stream, and read
//!   back.
//! - [`plot`]: SVG plots of homing runs, navigation runs and home-vector fields.
#![deny(missing_docs)]

pub mod catchment;
pub mod compass_eval;
pub mod homing_eval;
pub mod mapbuild;
pub mod nav_eval;
pub mod navigate;
pub mod plot;
pub mod record;
pub mod runlog;
pub mod world;

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
