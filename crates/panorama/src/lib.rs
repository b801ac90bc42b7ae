//! Panorama acquisition (Section 2.1 of the paper): a camera turning on a
//! pan-tilt unit, its images projected onto a cylinder (Eq. 1), registered by a
//! translation on it, stitched into a 360 degree strip; or a camera under a
//! mirror, its ring image unwrapped.
//!
//! - [`cylinder`]: warping onto the cylinder by the pinhole camera's Eq. 1
//!   (the camera, [`Pinhole`], and the grey image, [`Gray`], are the core's).
//! - [`register`]: translation from matched local features (robust fit).
//! - [`correlate`]: the fallback, coarse-to-fine maximisation of normalised
//!   correlation.
//! - [`stitch`](mod@stitch): the sequence registered, the loop closed, the strip composed.
//! - [`gain`]: one gain per view from the overlaps, so that views taken at
//!   different gains or exposures blend without bands.
//! - [`blend`]: feathered seams.
//! - [`features`]: features from the original images mapped to bearings.
//! - [`mirror`]: catadioptric images unwrapped, their features to bearings.

#![deny(missing_docs)]

pub mod blend;
pub mod correlate;
pub mod cylinder;
pub mod features;
pub mod gain;
mod image;
pub mod mirror;
pub mod register;
pub mod sequence;
pub mod stitch;

pub use crate::image::GrayFiles;
pub use cataglyph_core::{Gray, Pinhole};
pub use gain::GainOptions;
pub use stitch::{stitch, Panorama, Registration, StitchOptions};

/// What can go wrong acquiring a panorama.
#[derive(Debug, thiserror::Error)]
pub enum PanoramaError {
    /// A sequence without images.
    #[error("no images to stitch")]
    NoImages,
    /// Pans given, but not one per image.
    #[error("{pans} pan angles for {images} images")]
    PanCount {
        /// Pans given.
        pans: usize,
        /// Images given.
        images: usize,
    },
    /// A pan that is not a number.
    #[error("a pan angle is not a number")]
    PanNotANumber,
    /// An image of another size than the camera's.
    #[error("the images differ in size: {width} x {height} where the camera is {camera_width} x {camera_height}")]
    ImageSize {
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
        /// The camera's width.
        camera_width: u32,
        /// The camera's height.
        camera_height: u32,
    },
    /// A cylinder scale (columns per radian) that is not positive.
    #[error("the cylinder's scale must be positive, got {0}")]
    Scale(f64),
    /// Registered images without a row in common.
    #[error("the images share no rows: the registration drifted too far vertically")]
    NoCommonRows,
    /// A mirror operation given the geometry of another kind of image.
    #[error("not a mirror image: the geometry is {0}")]
    NotMirror(&'static str),
    /// The camera is not a pinhole with square pixels.
    #[error(transparent)]
    Camera(#[from] cataglyph_core::camera::CameraError),
    /// Pixels that do not make an image.
    #[error(transparent)]
    Image(#[from] cataglyph_core::image::ImageError),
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
