//! Global localisation of Cataglyph (Section 2.3 of the paper).
//!
//! The robot knows which place of its map it is at by matching its panorama's
//! features against every stored signature and keeping the matches that one
//! essential matrix explains:
//!
//! - [`matching`]: nearest-neighbour descriptor matching with Lowe's ratio test
//!   and a mutual check;
//! - [`essential`]: the essential matrix on unit bearings, by the eight-point
//!   algorithm (the paper's) or the flat-world model, and its decomposition with
//!   the cheirality check on bearings;
//! - [`ransac`]: the consensus loop over any [`ransac::Estimator`];
//! - [`vocabulary`]: a vocabulary tree and inverted index that shortlist places
//!   in a large map;
//! - [`recognition`]: the [`PlaceRecognizer`] that puts them together.
//!
//! ```
//! use cataglyph_localize::essential::{Correspondence, EightPoint, RelativePose};
//! use cataglyph_localize::ransac::{ransac, RansacConfig};
//! use nalgebra::Vector3;
//!
//! // A second panorama 1 m to the left, turned by 30 degrees.
//! let truth = RelativePose::planar(30f64.to_radians(), &Vector3::y()).unwrap();
//! let data: Vec<Correspondence> = (0..40)
//!     .map(|i| {
//!         let a = i as f64 * 2.4;
//!         let x1 = Vector3::new(4.0 * a.cos(), 4.0 * a.sin(), (i % 7) as f64 - 3.0);
//!         let x2 = truth.rotation() * (x1 - Vector3::y());
//!         Correspondence::from_vectors(&x1, &x2).unwrap()
//!     })
//!     .collect();
//! let found = ransac(&EightPoint::default(), &data, &RansacConfig::default()).unwrap();
//! assert_eq!(found.inliers.len(), 40);
//! assert!((found.model.heading().to_degrees() - 30.0).abs() < 1e-6);
//! assert!((found.model.direction_azimuth().to_degrees() - 90.0).abs() < 1e-6);
//! ```
#![deny(missing_docs)]

mod error;
pub mod essential;
pub mod matching;
pub mod ransac;
pub mod recognition;
mod stability;
pub mod vocabulary;

pub use error::LocalizeError;
pub use stability::stability_marks;

pub use cataglyph_core::Duplicates;
pub use recognition::{
    Coverage, GeometryModel, Hypothesis, LandmarkPair, LandmarkSource, Localization, PlaceEvidence,
    PlaceRecognizer, RecognizerConfig, SECTORS,
};

/// Descriptor sets for the unit tests.
#[cfg(test)]
pub(crate) mod test_support {
    use crate::matching::DescriptorSet;
    use rand::Rng;
    use rand_chacha::ChaCha8Rng;

    /// `n` SIFT-like descriptors: whole numbers 0 to 255.
    pub fn random_set(rng: &mut ChaCha8Rng, n: usize, dim: usize) -> Vec<Vec<f32>> {
        (0..n)
            .map(|_| {
                (0..dim)
                    .map(|_| rng.gen_range(0.0..255.0f32).round())
                    .collect()
            })
            .collect()
    }

    /// The descriptors as a set.
    pub fn set(v: &[Vec<f32>]) -> DescriptorSet {
        DescriptorSet::new(v[0].len(), v.iter().map(|d| d.as_slice())).unwrap()
    }
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
