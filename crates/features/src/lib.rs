//! Invariant features on panoramas: the MSER and DoG detectors of the paper (on
//! OpenCV), SIFT descriptors for the regions of either, and the reduction of each
//! region to a [`Bearing`](cataglyph_core::Bearing) through the image geometry.
//!
//! - [`load_gray`]: an image file read by OpenCV as the core's grey image
//!   ([`Gray`]), which every function of the crate takes;
//! - [`Detector`]: MSER or DoG with OpenCV's default parameters, returning
//!   [`Region`]s (centroid, area, ellipse);
//! - [`Extractor`]: regions -> [`Feature`](cataglyph_core::Feature)s on a panorama,
//!   the 360 degree seam handled (the image is padded circularly and duplicates
//!   dropped), SIFT descriptors attached;
//! - [`homing`]: ALV homing from the features of a data set, evaluated with the
//!   paper's metrics;
//! - [`repeatability`]: the region overlap protocol of Mikolajczyk et al. (2005).
#![deny(missing_docs)]

mod detect;
mod draw;
mod extract;
pub mod homing;
mod image;
mod photometric;
pub mod repeatability;
mod select;

pub use cataglyph_core::Gray;
pub use detect::{Detector, DetectorKind, DogParams, MserParams, Region};
pub use draw::draw_regions;
pub use extract::{Extractor, RegionOrientation};
pub use image::{gray_to_mat, load_gray};
pub use photometric::Photometric;
pub use select::Selection;

/// What can go wrong finding features.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    /// The image file could not be read or decoded.
    #[error("{path}: cannot read the image{detail}")]
    Unreadable {
        /// The file.
        path: String,
        /// More about the cause, if OpenCV said.
        detail: String,
    },
    /// An image file could not be written.
    #[error("{path}: {detail}")]
    Unwritable {
        /// The file.
        path: String,
        /// Why, as OpenCV said.
        detail: String,
    },
    /// The pixels do not make an image of the given size.
    #[error(transparent)]
    Image(#[from] cataglyph_core::image::ImageError),
    /// The geometry does not fit the image.
    #[error(transparent)]
    Geometry(#[from] cataglyph_core::geometry::GeometryError),
    /// OpenCV failed.
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    /// A data set could not be read.
    #[error(transparent)]
    Dataset(#[from] cataglyph_core::dataset::DatasetError),
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
