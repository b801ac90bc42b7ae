//! Rendering a grid of panoramas into a data set (`database_entries.csv`,
//! `dataset.json`, one PNG per place named `<ix>_<iy>.png`).

use std::path::{Path, PathBuf};

use cataglyph_core::dataset::{Dataset, DatasetEntry, DatasetInfo};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Pose2;

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use super::{save_png, RenderError, Scene, Supersample};

/// Where the places of a grid are and how each is seen.
#[derive(Debug, Clone)]
pub struct GridSpec {
    /// Places along x.
    pub nx: u32,
    /// Places along y.
    pub ny: u32,
    /// Distance between neighbours, metres.
    pub spacing: f64,
    /// Position of place (0, 0), metres.
    pub origin: [f64; 2],
    /// Compass heading of every panorama (the robot faces one way, as in the paper).
    pub heading: f64,
    /// Camera height, metres.
    pub camera_height: f64,
    /// The image geometry.
    pub geometry: ImageGeometry,
    /// Rays per pixel.
    pub supersample: Supersample,
}

/// A grid that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GridError {
    /// A place cannot be rendered (outside the room, inside a box) or a setting is wrong.
    #[error("place {ix}_{iy}: {source}")]
    Render {
        /// Grid column.
        ix: u32,
        /// Grid row.
        iy: u32,
        /// The cause.
        source: RenderError,
    },
    /// The spec is empty or not finite.
    #[error("{0}")]
    Spec(String),
    /// Writing failed.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl GridSpec {
    /// The places, row by row (y outer, x inner).
    pub fn places(&self) -> Vec<(u32, u32, Pose2)> {
        (0..self.ny)
            .flat_map(|iy| {
                (0..self.nx).map(move |ix| {
                    let x = self.origin[0] + f64::from(ix) * self.spacing;
                    let y = self.origin[1] + f64::from(iy) * self.spacing;
                    (ix, iy, Pose2::new(x, y, self.heading))
                })
            })
            .collect()
    }
}

/// Renders every place of `spec` into `out` (created if missing) and writes the
/// data set's index last, so that a folder without `dataset.json` is never taken
/// for a whole data set. Every place is checked before the first image is
/// rendered. Places render in parallel (each image is written by the thread that
/// rendered it); `progress(done, total)` after each image.
pub fn render_grid(
    scene: &Scene,
    spec: &GridSpec,
    out: &Path,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Dataset, GridError> {
    if spec.nx == 0 || spec.ny == 0 {
        return Err(GridError::Spec(format!(
            "grid {} x {} has no place",
            spec.nx, spec.ny
        )));
    }
    if !(spec.spacing.is_finite()
        && spec.spacing > 0.0
        && spec.origin.iter().all(|v| v.is_finite()))
    {
        return Err(GridError::Spec(format!(
            "spacing {} must be positive and the origin finite",
            spec.spacing
        )));
    }
    spec.geometry
        .validate()
        .map_err(|e| GridError::Spec(e.to_string()))?;
    let places = spec.places();
    for &(ix, iy, pose) in &places {
        let eye = nalgebra::Vector3::new(pose.x, pose.y, spec.camera_height);
        scene.check_eye(&eye).map_err(|e| GridError::Render {
            ix,
            iy,
            source: RenderError::Pose(e),
        })?;
    }
    let write_err = |path: &Path, e: &dyn std::fmt::Display| GridError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| write_err(out, &e))?;
    let done = AtomicUsize::new(0);
    let entries = places
        .par_iter()
        .map(|&(ix, iy, pose)| {
            let img = scene
                .render_panorama(&pose, spec.camera_height, &spec.geometry, spec.supersample)
                .map_err(|source| GridError::Render { ix, iy, source })?;
            let file = PathBuf::from(format!("{ix}_{iy}.png"));
            let path = out.join(&file);
            save_png(&img, &path).map_err(|e| write_err(&path, &e))?;
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, places.len());
            Ok(DatasetEntry {
                pose,
                z: spec.camera_height,
                file,
                truth: None,
            })
        })
        .collect::<Result<Vec<_>, GridError>>()?;
    let dataset = Dataset {
        root: out.to_path_buf(),
        info: DatasetInfo {
            geometry: spec.geometry.clone(),
            source: Some(cataglyph_core::dataset::ImageSource::rendered(&scene.name)),
        },
        entries,
    };
    dataset.write_index().map_err(|e| write_err(out, &e))?;
    Ok(dataset)
}
