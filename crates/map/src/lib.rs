//! The place-signature map of Cataglyph: one SQLite file.
//!
//! A map holds the places the robot learnt (name, optional pose, compass
//! heading, image reference), each place's signature (the features of its
//! panorama: bearing, scale, descriptor), the edges of the place graph the
//! planner walks, the visual vocabulary used to shortlist places, and how the
//! map was made (detector and parameters).
//!
//! - [`schema`]: the tables, the schema version and the checks on open;
//! - [`blob`]: the byte format of a descriptor;
//! - records: [`Provenance`], [`NewPlace`], [`Place`], [`Edge`], [`StoredVocabulary`];
//! - [`store`]: [`MapWriter`] (every write in a transaction; a build that
//!   does not reach [`MapWriter::finish`] never loads) and [`Map`];
//! - [`edge_rule`]: the rules that make the edges of the place graph (the
//!   graph itself is the planner's);
//! - [`export`]: the summary of `cataglyph map info` and the JSON export.
//!
//! ```
//! use cataglyph_core::{Bearing, Descriptor, Feature, Pose2};
//! use cataglyph_map::{Map, MapWriter, NewPlace, Provenance};
//!
//! let dir = std::env::temp_dir().join(format!("cataglyph-map-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("lab.sqlite");
//! # let _ = std::fs::remove_file(&path);
//! let mut writer = MapWriter::create(&path, &Provenance::new("mser", serde_json::json!({"delta": 5}))).unwrap();
//! let feature = Feature { bearing: Bearing::new(0.5, 0.1), scale: 0.02, descriptor: Some(Descriptor(vec![3.0; 128])), strength: None };
//! let a = writer.add_place(&NewPlace::new("0_0", vec![feature.clone()]).with_pose(Pose2::new(0.0, 0.0, 0.0))).unwrap();
//! let b = writer.add_place(&NewPlace::new("0_1", vec![feature])).unwrap();
//! writer.add_edge(a, b, Some(0.5)).unwrap();
//! writer.finish().unwrap();
//!
//! let map = Map::open(&path).unwrap();
//! assert_eq!(map.places().len(), 2);
//! assert_eq!(map.edges().len(), 1);
//! assert_eq!(map.provenance().detector, "mser");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
#![deny(missing_docs)]

pub mod blob;
pub mod edge_rule;
mod error;
pub mod export;
mod provenance;
mod records;
pub mod schema;
pub mod store;

pub use edge_rule::EdgeRule;
pub use error::MapError;
pub use provenance::{DuplicatesRecord, MapProvenance, VocabularyRecord};
pub use records::{Edge, NewPlace, Place, Provenance, StoredVocabulary};
pub use store::{Map, MapWriter};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
