//! The textured-world renderer: rooms painted with real photographs, seen by the
//! cameras of the paper (a cylindrical panorama, the pinhole camera on the
//! pan-tilt unit, a camera under a mirror), by ray casting with supersampling
//! and mipmapped textures so that images are band-limited and features stable.
//!
//! Deterministic: the same world, pose and settings give the same bytes, whatever
//! the number of threads.
#![deny(missing_docs)]

pub mod bundled;
mod grid;
pub mod presets;
mod scene;
mod texture;
pub mod world;

pub use grid::{render_grid, GridSpec};
use scene::Fan;
pub use scene::{Scene, TextureSearch};
pub use texture::Texture;
pub use world::{World, WorldError};

use cataglyph_core::camera::CameraError;
use cataglyph_core::geometry::{Columns, GeometryError, ImageGeometry};
use cataglyph_core::{Bearing, Gray, Pinhole, Pose2};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Why an image could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The camera is not inside the room's free space.
    #[error("camera pose: {0}")]
    Pose(#[from] PoseError),
    /// The image geometry is not valid.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The pinhole camera is not one.
    #[error("invalid pinhole camera: {0}")]
    Camera(#[from] CameraError),
    /// Supersampling outside 1 to 8 rays per pixel along each axis.
    #[error("supersampling must be 1 to 8, got {0}")]
    Supersample(u32),
}

/// Where a camera cannot be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// A coordinate, the heading or the height is not a number.
    #[error("not a number")]
    NotANumber,
    /// Outside the room's box.
    #[error("({:.3}, {:.3}, {:.3}) is outside the {} x {} x {} m room of '{room}'", eye[0], eye[1], eye[2], size[0], size[1], size[2])]
    OutsideRoom {
        /// The camera's centre, metres.
        eye: [f64; 3],
        /// The room's name.
        room: String,
        /// The room's width, length and height, metres.
        size: [f64; 3],
    },
    /// Inside one of the room's boxes.
    #[error("({:.3}, {:.3}, {:.3}) is inside box '{name}'", eye[0], eye[1], eye[2])]
    InsideBox {
        /// The camera's centre, metres.
        eye: [f64; 3],
        /// The box's name.
        name: String,
    },
}

/// Writes a grey image as PNG with fast compression (rendered grids are large;
/// the default compression costs more time than the rendering).
pub fn save_png(img: &Gray, path: &std::path::Path) -> image::ImageResult<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    encode_png(img, file)
}

/// Encodes a grey image as PNG with fast compression into `out`.
pub fn encode_png(img: &Gray, out: impl std::io::Write) -> image::ImageResult<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let encoder = PngEncoder::new_with_quality(out, CompressionType::Fast, FilterType::Adaptive);
    encoder.write_image(
        img.pixels(),
        img.width(),
        img.height(),
        image::ExtendedColorType::L8,
    )
}

/// Rays per pixel along each axis (`n` gives n x n rays).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Supersample(u32);

impl Supersample {
    /// The default: 2 x 2 rays per pixel.
    pub const DEFAULT: Supersample = Supersample(2);

    /// `n` x `n` rays per pixel, 1 to 8.
    pub fn new(n: u32) -> Result<Self, RenderError> {
        if (1..=8).contains(&n) {
            Ok(Self(n))
        } else {
            Err(RenderError::Supersample(n))
        }
    }
}

impl Default for Supersample {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A ray's direction (any length), the angle one sample covers (radians), and
/// what it shares with the other rays of its panorama column, if any.
type Ray<'a> = Option<(Vector3<f64>, f64, Option<&'a Fan>)>;

impl Scene {
    /// A panorama or mirror image at `pose` (column 0 or azimuth 0 looks along
    /// the heading), the camera `camera_height` above the floor.
    pub fn render_panorama(
        &self,
        pose: &Pose2,
        camera_height: f64,
        geometry: &ImageGeometry,
        ss: Supersample,
    ) -> Result<Gray, RenderError> {
        geometry.validate()?;
        let eye = self.eye(pose, camera_height)?;
        let (w, h) = geometry.size();
        let n = ss.0 as usize;
        let sub = |i: usize| (i / n) as f64 + ((i % n) as f64 + 0.5) / n as f64 - 0.5;
        let dir = |az: f64, el: f64| {
            let (s, c) = (pose.heading + az).sin_cos();
            let (se, ce) = el.sin_cos();
            Vector3::new(ce * c, ce * s, se)
        };
        match *geometry {
            ImageGeometry::Cylindrical {
                width,
                focal,
                horizon_row,
                columns,
                ..
            } => {
                // Separable: one table of directions per column, one of heights per row.
                let sign = if columns == Columns::Clockwise {
                    -1.0
                } else {
                    1.0
                };
                let alpha_h = std::f64::consts::TAU / f64::from(width) / n as f64;
                // Per sample column: its direction and what its rays share.
                let cols: Vec<(f64, f64, Fan)> = (0..w as usize * n)
                    .map(|i| {
                        let az =
                            pose.heading + sign * std::f64::consts::TAU * sub(i) / f64::from(width);
                        let (s, c) = az.sin_cos();
                        (c, s, self.fan(&eye, c, s))
                    })
                    .collect();
                let rows: Vec<(f64, f64)> = (0..h as usize * n)
                    .map(|j| {
                        let z = (horizon_row - sub(j)) / focal;
                        // angle of one sample row at this height of the cylinder
                        (z, (1.0 / (1.0 + z * z) / focal / n as f64).max(alpha_h))
                    })
                    .collect();
                Ok(self.shade(eye, w, h, n, |i, j| {
                    let ((c, s, fan), (z, alpha)) = (&cols[i], rows[j]);
                    Some((Vector3::new(*c, *s, z), alpha, Some(fan)))
                }))
            }
            ImageGeometry::Equirectangular { .. } | ImageGeometry::Mirror { .. } => {
                let alpha = sample_angle(geometry) / n as f64;
                Ok(self.shade(eye, w, h, n, |i, j| {
                    geometry
                        .pixel_to_bearing(sub(i), sub(j))
                        .map(|b: Bearing| (dir(b.azimuth, b.elevation), alpha, None))
                }))
            }
        }
    }

    /// What the pinhole camera on the pan-tilt unit sees: the robot at `pose`,
    /// the camera `camera_height` above the floor turned by `pan` (counter-
    /// clockwise from the robot's heading) and `tilt` (up), radians. Image x to
    /// the right, y down, as a photograph.
    pub fn render_pinhole(
        &self,
        pose: &Pose2,
        camera_height: f64,
        pan: f64,
        tilt: f64,
        k: &Pinhole,
        ss: Supersample,
    ) -> Result<Gray, RenderError> {
        k.validate()?;
        let eye = self.eye(pose, camera_height)?;
        let (sp, cp) = (pose.heading + pan).sin_cos();
        let (st, ct) = tilt.sin_cos();
        let forward = Vector3::new(ct * cp, ct * sp, st);
        let right = Vector3::new(sp, -cp, 0.0);
        let down = forward.cross(&right);
        let n = ss.0 as usize;
        let sub = |i: usize| (i / n) as f64 + ((i % n) as f64 + 0.5) / n as f64 - 0.5;
        let alpha = 1.0 / k.fx.min(k.fy) / n as f64;
        Ok(self.shade(eye, k.width, k.height, n, |i, j| {
            let (x, y) = ((sub(i) - k.cx) / k.fx, (sub(j) - k.cy) / k.fy);
            Some((forward + right * x + down * y, alpha, None))
        }))
    }

    fn eye(&self, pose: &Pose2, camera_height: f64) -> Result<Vector3<f64>, RenderError> {
        let eye = Vector3::new(pose.x, pose.y, camera_height);
        if ![pose.x, pose.y, pose.heading, camera_height]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(PoseError::NotANumber.into());
        }
        self.check_eye(&eye)?;
        Ok(eye)
    }

    /// Casts n x n rays per pixel (`ray(i, j)` for sample column i, sample row j)
    /// and averages what they see; rows in parallel.
    fn shade<'a>(
        &self,
        eye: Vector3<f64>,
        w: u32,
        h: u32,
        n: usize,
        ray: impl Fn(usize, usize) -> Ray<'a> + Sync,
    ) -> Gray {
        let (w, h) = (w as usize, h as usize);
        let mut buf = vec![0u8; w * h];
        buf.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let mut sum = 0.0f32;
                for j in y * n..(y + 1) * n {
                    for i in x * n..(x + 1) * n {
                        if let Some((d, alpha, fan)) = ray(i, j) {
                            sum += self.sample(&eye, &d, alpha, fan);
                        }
                    }
                }
                *px = (sum / (n * n) as f32 * 255.0).round().clamp(0.0, 255.0) as u8;
            }
        });
        Gray::new(w as u32, h as u32, buf).expect("buffer of the image's size")
    }

    /// The grey seen along one ray; `alpha` is the angle the ray stands for.
    #[inline]
    fn sample(&self, eye: &Vector3<f64>, d: &Vector3<f64>, alpha: f64, fan: Option<&Fan>) -> f32 {
        match self.trace(eye, d, fan) {
            Some(hit) => {
                let len = d.norm();
                let cos = (hit.normal.dot(d) / len).abs().max(0.1);
                let footprint = hit.t * len * alpha / cos;
                hit.material.grey(hit.u, hit.v, footprint)
            }
            None => 0.0,
        }
    }
}

/// The angle one pixel covers (the coarser of its two directions, at the horizon).
fn sample_angle(g: &ImageGeometry) -> f64 {
    match *g {
        ImageGeometry::Mirror {
            inner_radius,
            outer_radius,
            inner_elevation_deg,
            outer_elevation_deg,
            ..
        } => {
            let radial = (outer_elevation_deg - inner_elevation_deg)
                .abs()
                .to_radians()
                / (outer_radius - inner_radius);
            let r = g.horizon_radius().unwrap_or(outer_radius).max(1.0);
            radial.max(1.0 / r)
        }
        ImageGeometry::Equirectangular {
            width,
            rows,
            top_elevation_deg,
            bottom_elevation_deg,
            ..
        } => {
            let vertical = (top_elevation_deg - bottom_elevation_deg).to_radians()
                / f64::from(rows.max(2) - 1);
            vertical.max(std::f64::consts::TAU / f64::from(width))
        }
        ImageGeometry::Cylindrical { width, focal, .. } => {
            (1.0 / focal).max(std::f64::consts::TAU / f64::from(width))
        }
    }
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
