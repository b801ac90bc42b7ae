//! Panorama acquisition (Section 2.1 of the paper): a camera turning on a
//! pan-tilt unit, its images projected onto a cylinder (Eq. 1), registered by a
//! translation on it, stitched into a 360 degree strip; or a camera under a
//! mirror, its ring image unwrapped.
//!
//! - [`cylinder`]: the pinhole camera and Eq. 1, forward and inverse; warping.
//! - [`register`]: translation from matched local features (robust fit).
//! - [`correlate`]: the fallback, coarse-to-fine maximisation of normalised
//!   correlation.
//! - [`stitch`]: the sequence registered, the loop closed, the strip composed.
//! - [`blend`]: feathered seams.
//! - [`features`]: features from the original images mapped to bearings.
//! - [`mirror`]: catadioptric images unwrapped, their features to bearings.

#![deny(missing_docs)]

pub mod blend;
pub mod correlate;
pub mod cylinder;
pub mod features;
mod image;
pub mod mirror;
pub mod register;
pub mod sequence;
pub mod stitch;

pub use crate::image::Gray;
pub use cylinder::Pinhole;
pub use stitch::{stitch, Panorama, Registration, StitchOptions};

/// What can go wrong acquiring a panorama.
#[derive(Debug, thiserror::Error)]
pub enum PanoramaError {
    /// Input that cannot make a panorama (sizes, focal length, pans, radii).
    #[error("{0}")]
    BadInput(String),
    /// Two successive images could not be registered.
    #[error("images {from} and {to} do not overlap enough to register: {detail}")]
    NoOverlap {
        /// Index of the first image.
        from: usize,
        /// Index of the second image.
        to: usize,
        /// What the features and the correlation found.
        detail: String,
    },
    /// A geometry that does not describe the image.
    #[error(transparent)]
    Geometry(#[from] cataglyph_core::geometry::GeometryError),
    /// Feature extraction failed.
    #[error(transparent)]
    Features(#[from] cataglyph_features::FeatureError),
    /// OpenCV failed.
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Results of this crate.
pub type Result<T, E = PanoramaError> = std::result::Result<T, E>;

/// Writes `bytes` to `path` through a temporary name beside it and a rename, so
/// that a reader never sees half a file.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let io = |source| PanoramaError::Io {
        path: path.display().to_string(),
        source,
    };
    let tmp = temp_name(path);
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io(e)
    })
}

/// A hidden temporary name beside `path` (same folder, so a rename is atomic).
pub fn temp_name(path: &std::path::Path) -> std::path::PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
