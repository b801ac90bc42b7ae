//! Paths of place signatures over Cataglyph's place graph.
//!
//! The robot's map is a graph of places (the panoramas it learnt) joined by
//! edges it can home along. The [`Planner`] holds that graph, built from plain
//! lists of places and edges so that it does not depend on the map crate, and
//! answers with the shortest [`Route`] between two places: Dijkstra always,
//! A* with the straight-line heuristic where that is admissible ([`Algorithm`]).
//! When a leg fails, the navigation loop blocks its edge and plans again
//! ([`Planner::replan`]).
//!
//! ```
//! use cataglyph_core::{PlaceId, Pose2};
//! use cataglyph_planner::Planner;
//!
//! // A 3 x 2 grid of places 0.5 m apart, named by column and row.
//! let places = (0..6u32).map(|i| {
//!     let (x, y) = (i % 3, i / 3);
//!     (PlaceId(i), format!("{x}_{y}"), Some(Pose2::new(f64::from(x) * 0.5, f64::from(y) * 0.5, 0.0)))
//! });
//! let edges = [(0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)].map(|(a, b)| (PlaceId(a), PlaceId(b), None));
//! let mut planner = Planner::new(places, edges).unwrap();
//!
//! let from = planner.place_by_name("0_0").unwrap();
//! let to = planner.find("2_1").unwrap();
//! let route = planner.plan(from, to).unwrap();
//! assert_eq!(planner.names(&route.places).unwrap(), ["0_0", "1_0", "2_0", "2_1"]);
//! assert!((route.length - 1.5).abs() < 1e-12);
//!
//! // The leg 1_0 -> 2_0 failed: go round.
//! let route = planner.replan(PlaceId(1), PlaceId(2), to).unwrap();
//! assert_eq!(planner.names(&route.places).unwrap(), ["1_0", "1_1", "2_1"]);
//! ```
#![deny(missing_docs)]

mod error;
mod graph;
mod search;

pub use error::PlanError;
pub use graph::Planner;
pub use search::{Algorithm, Route};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
