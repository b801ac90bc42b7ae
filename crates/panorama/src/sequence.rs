//! What stitching makes: the registration of a sequence on the cylinder (its
//! links and pans) and the panorama composed from it, shared by
//! [`crate::stitch`](mod@crate::stitch) (which registers) and [`crate::blend`] (which composes).

use std::f64::consts::TAU;

use cataglyph_core::dataset::{DatasetInfo, ImageSource};
use cataglyph_core::geometry::ImageGeometry;
use serde::Serialize;

use crate::register::Translation;
use crate::{Gray, Result};
use cataglyph_core::Pinhole;

/// One registered pair of images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Link {
    /// Index of the first image.
    pub from: usize,
    /// Index of the second image.
    pub to: usize,
    /// b relative to a on the cylinder, as measured (before the loop closure).
    pub translation: Translation,
}

/// Where every image sits on the cylinder, and the gain that brings it to
/// the brightness of its neighbours.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    /// The camera of every image.
    pub camera: Pinhole,
    /// Columns of one turn: `2 pi f` rounded.
    pub width: u32,
    /// Pan of each image, radians counter-clockwise from the first; in
    /// `[0, 2 pi)` for a closed loop.
    pub pans: Vec<f64>,
    /// Vertical offset of each image on the cylinder, rows (the first at 0; a
    /// hand-held camera drifts).
    pub rows: Vec<f64>,
    /// The measured links, in order; the closing link last when closed.
    pub links: Vec<Link>,
    /// Whether the last image was registered with the first.
    pub closed: bool,
    /// For a closed loop, how far the measured turn missed one turn before the
    /// error was spread: `turn / 2 pi - 1`.
    pub loop_error: Option<f64>,
    /// Each image's gain, applied to its grey levels before blending
    /// ([`crate::gain`]); all 1 when compensation is off.
    pub gains: Vec<f64>,
}

impl Registration {
    /// Columns per radian on the cylinder.
    pub fn scale(&self) -> f64 {
        f64::from(self.width) / TAU
    }

    /// Image `i`'s gain: 1 where `gains` has none or one that is not a
    /// positive number.
    pub fn gain(&self, i: usize) -> f64 {
        self.gains
            .get(i)
            .copied()
            .filter(|g| g.is_finite() && *g > 0.0)
            .unwrap_or(1.0)
    }
}

/// A stitched panorama and how it was made.
#[derive(Debug, Clone)]
pub struct Panorama {
    /// The strip: one turn wide, cropped to the rows every covered column sees.
    pub image: Gray,
    /// Its geometry (cylindrical, columns clockwise).
    pub geometry: ImageGeometry,
    /// The registration behind it.
    pub registration: Registration,
    /// Which columns some image covers.
    pub covered: Vec<bool>,
}

/// The part of a turn a panorama covers, for `dataset.json` and the CLI.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Coverage {
    /// Degrees of azimuth seen.
    pub coverage_deg: f64,
    /// Sectors no image saw, each `[from, to]` in degrees of azimuth
    /// (counter-clockwise, from `from` up to `to`).
    pub missing_deg: Vec<[f64; 2]>,
}

impl Panorama {
    /// The covered share of the turn, and the missing sectors.
    pub fn coverage(&self) -> Coverage {
        let w = self.covered.len();
        let deg = |c: usize| 360.0 * c as f64 / w as f64;
        let mut missing = Vec::new();
        let mut c = 0;
        while c < w {
            if self.covered[c] {
                c += 1;
                continue;
            }
            let start = c;
            while c < w && !self.covered[c] {
                c += 1;
            }
            // Clockwise columns: column c is at azimuth -360 c / w.
            missing.push([(-deg(c)).rem_euclid(360.0), (-deg(start)).rem_euclid(360.0)]);
        }
        Coverage {
            coverage_deg: deg(self.covered.iter().filter(|&&c| c).count()),
            missing_deg: missing,
        }
    }

    /// The covered part of a partial panorama as one picture: from the column
    /// after the widest missing sector round to the column before it (the
    /// whole strip for a full turn). For looking at, not for bearings.
    pub fn covered_part(&self) -> Result<Gray> {
        let w = self.covered.len();
        // The longest run of missing columns, circularly.
        let (mut best, mut best_end, mut run) = (0usize, 0usize, 0usize);
        for k in 0..2 * w {
            if self.covered[k % w] {
                run = 0;
            } else {
                run += 1;
                if run > best && run <= w {
                    best = run;
                    best_end = k % w;
                }
            }
        }
        let (start, len) = if best == 0 {
            (0, w)
        } else {
            ((best_end + 1) % w, w - best)
        };
        let h = self.image.height() as usize;
        let src = self.image.pixels();
        let mut px = Vec::with_capacity(len * h);
        for y in 0..h {
            px.extend((0..len).map(|i| src[y * w + (start + i) % w]));
        }
        Ok(Gray::new(len as u32, h as u32, px)?)
    }

    /// The `dataset.json` form of `design.md` (geometry and source), with the
    /// coverage and each image's pan and gain beside it.
    pub fn info(&self, files: &[String]) -> serde_json::Value {
        let info = DatasetInfo {
            geometry: self.geometry.clone(),
            source: Some(ImageSource::Other(format!(
                "stitched from {} images, focal {} px{}",
                self.registration.pans.len(),
                self.registration.camera.fx,
                if self.registration.closed {
                    ", loop closed"
                } else {
                    ", partial sweep"
                }
            ))),
        };
        let mut v = serde_json::to_value(info).unwrap_or_default();
        let cov = self.coverage();
        if let Some(o) = v.as_object_mut() {
            o.insert("coverage_deg".into(), cov.coverage_deg.into());
            o.insert("missing_deg".into(), serde_json::json!(cov.missing_deg));
            o.insert(
                "images".into(),
                serde_json::json!(self
                    .registration
                    .pans
                    .iter()
                    .zip(files)
                    .enumerate()
                    .map(|(i, (p, f))| serde_json::json!({
                        "file": f,
                        "pan_deg": p.to_degrees(),
                        "gain": self.registration.gain(i),
                    }))
                    .collect::<Vec<_>>()),
            );
        }
        v
    }
}
