//! 360 degree stitching: successive images registered on the cylinder (features
//! first, correlation where they fail), the loop closed when the last image
//! overlaps the first (the accumulated error spread over every link so that the
//! panorama is exactly one turn wide), then the strip composed ([`crate::blend`]).
//!
//! Conventions: pans are counter-clockwise (a camera panning left has a
//! positive pan), the first image at 0; the panorama's columns run clockwise
//! like a photograph, column 0 looking where the first image's principal point
//! looks, as the renderer makes them.

use std::f64::consts::TAU;

use cataglyph_core::angle::wrap_two_pi;
use cataglyph_core::dataset::{DatasetInfo, ImageSource};
use cataglyph_core::geometry::ImageGeometry;
use rayon::prelude::*;
use serde::Serialize;

use crate::blend::{compose, Blend};
use crate::correlate::{correlation_translation, CorrelationOptions};
use crate::cylinder::{check_size, warp, Pinhole, Warped};
use crate::register::{feature_translation, keypoints, FeatureOptions, Keypoints, Translation};
use crate::{Gray, PanoramaError, Result};

/// How to stitch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StitchOptions {
    /// Register by matched features (the paper's method).
    pub use_features: bool,
    /// Fall back to normalised correlation where features do not register.
    pub use_correlation: bool,
    /// Feature registration settings.
    pub features: FeatureOptions,
    /// Correlation settings.
    pub correlation: CorrelationOptions,
    /// Close the loop when the last image registers with the first and the
    /// sequence then makes one turn within this share of a turn.
    pub loop_tolerance: f64,
    /// How the seams are blended.
    pub blend: Blend,
}

impl Default for StitchOptions {
    fn default() -> Self {
        Self {
            use_features: true,
            use_correlation: true,
            features: FeatureOptions::default(),
            correlation: CorrelationOptions::default(),
            loop_tolerance: 0.05,
            blend: Blend::Feather,
        }
    }
}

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

/// Where every image sits on the cylinder.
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
}

impl Registration {
    /// Columns per radian on the cylinder.
    pub fn scale(&self) -> f64 {
        f64::from(self.width) / TAU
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
        Gray::new(len as u32, h as u32, px)
    }

    /// The `dataset.json` form of `design.md` (geometry and source), with the
    /// coverage and each image's pan beside it.
    pub fn info(&self, files: &[String]) -> serde_json::Value {
        let info = DatasetInfo {
            geometry: self.geometry.clone(),
            source: Some(ImageSource::Other(format!(
                "stitched from {} images, focal {} px{}",
                self.registration.pans.len(),
                self.registration.camera.focal,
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
                    .map(|(p, f)| serde_json::json!({"file": f, "pan_deg": p.to_degrees()}))
                    .collect::<Vec<_>>()),
            );
        }
        v
    }
}

/// Checks a sequence: at least one image, all of the camera's size, pans (if
/// given) one per image and finite.
fn check_input(images: &[Gray], cam: &Pinhole, pans: Option<&[f64]>) -> Result<()> {
    if images.is_empty() {
        return Err(PanoramaError::BadInput("no images to stitch".into()));
    }
    for img in images {
        check_size(img, cam)?;
    }
    if let Some(p) = pans {
        if p.len() != images.len() {
            return Err(PanoramaError::BadInput(format!(
                "{} pan angles for {} images",
                p.len(),
                images.len()
            )));
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(PanoramaError::BadInput(
                "a pan angle is not a number".into(),
            ));
        }
    }
    Ok(())
}

/// Registers a sequence of images taken in order while the camera turned:
/// each image with the next, and the last with the first where they overlap.
/// `pans` (radians, counter-clockwise, from the pan-tilt unit) are only the
/// starting guess of each registration.
pub fn register_sequence(
    images: &[Gray],
    cam: &Pinhole,
    pans: Option<&[f64]>,
    opts: &StitchOptions,
) -> Result<Registration> {
    check_input(images, cam, pans)?;
    let width = (TAU * cam.focal).round().max(1.0) as u32;
    let scale = f64::from(width) / TAU;
    let warped: Vec<Warped> = images
        .par_iter()
        .map(|img| warp(img, cam, scale))
        .collect::<Result<_>>()?;
    let kps: Vec<Option<Keypoints>> = if opts.use_features {
        warped
            .par_iter()
            .map(|w| keypoints(w, &opts.features).map(Some))
            .collect::<Result<_>>()?
    } else {
        (0..images.len()).map(|_| None).collect()
    };
    let pair = |a: usize, b: usize, guess: Option<(f64, f64)>| -> Result<Option<Translation>> {
        if let (Some(ka), Some(kb)) = (&kps[a], &kps[b]) {
            if let Some(t) = feature_translation(ka, kb, guess, &opts.features)? {
                return Ok(Some(t));
            }
        }
        Ok(if opts.use_correlation {
            correlation_translation(&warped[a], &warped[b], guess, &opts.correlation)
        } else {
            None
        })
    };
    let n = images.len();
    // A pan to the left (positive) moves the next image left on the clockwise
    // cylinder: t_x = -scale * delta pan.
    let guess = |a: usize, b: usize| pans.map(|p| (-scale * (p[b] - p[a]), 0.0));
    let mut links: Vec<Link> = (0..n.saturating_sub(1))
        .into_par_iter()
        .map(|k| {
            let t = pair(k, k + 1, guess(k, k + 1))?.ok_or_else(|| PanoramaError::NoOverlap {
                from: k,
                to: k + 1,
                detail:
                    "too few features agree on a translation and the correlation finds no overlap"
                        .into(),
            })?;
            Ok(Link {
                from: k,
                to: k + 1,
                translation: t,
            })
        })
        .collect::<Result<_>>()?;
    let (sx, sy) = links.iter().fold((0.0, 0.0), |(x, y), l| {
        (x + l.translation.tx, y + l.translation.ty)
    });
    // Close the loop: the last image should overlap the first one turn on.
    let turn = f64::from(width);
    let mut closed = None;
    if n >= 3 && sx.abs() > 0.5 * turn {
        let sign = sx.signum();
        let expect = (sign * turn - sx, -sy);
        let mut o = *opts;
        o.features.guess_window = o.features.guess_window.max(0.03 * turn);
        o.correlation.guess_window = o.correlation.guess_window.max(0.03 * turn);
        let close = {
            let ka = &kps[n - 1];
            let kb = &kps[0];
            let mut t = None;
            if let (Some(ka), Some(kb)) = (ka, kb) {
                t = feature_translation(ka, kb, Some(expect), &o.features)?;
            }
            if t.is_none() && o.use_correlation {
                t = correlation_translation(
                    &warped[n - 1],
                    &warped[0],
                    Some(expect),
                    &o.correlation,
                );
            }
            t
        };
        if let Some(t) = close {
            let err = (sx + t.tx) / (sign * turn) - 1.0;
            if err.abs() <= opts.loop_tolerance {
                closed = Some((t, sign, err));
            }
        }
    }
    // Spread the accumulated error evenly over the n links of the loop, so
    // that their sum is exactly one turn (and no vertical drift).
    let (ex, ey) = match closed {
        Some((t, sign, _)) => ((sx + t.tx - sign * turn) / n as f64, (sy + t.ty) / n as f64),
        None => (0.0, 0.0),
    };
    let mut pans_out = vec![0.0];
    let mut rows = vec![0.0];
    let (mut x, mut y) = (0.0, 0.0);
    for l in &links {
        x += l.translation.tx - ex;
        y += l.translation.ty - ey;
        pans_out.push(-x / scale);
        rows.push(y);
    }
    if closed.is_some() {
        for p in &mut pans_out {
            *p = wrap_two_pi(*p);
        }
    }
    if let Some((t, _, _)) = closed {
        links.push(Link {
            from: n - 1,
            to: 0,
            translation: t,
        });
    }
    Ok(Registration {
        camera: *cam,
        width,
        pans: pans_out,
        rows,
        links,
        closed: closed.is_some(),
        loop_error: closed.map(|c| c.2),
    })
}

/// Stitches images taken in order by a camera turning about its centre with
/// focal length `cam.focal`: registration, loop closure, blending, crop.
pub fn stitch(
    images: &[Gray],
    cam: &Pinhole,
    pans: Option<&[f64]>,
    opts: &StitchOptions,
) -> Result<Panorama> {
    let registration = register_sequence(images, cam, pans, opts)?;
    compose(images, registration, opts.blend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_input_is_one_error() {
        let cam = Pinhole::new(40, 30, 30.0).unwrap();
        let a = Gray::filled(40, 30, 0).unwrap();
        let b = Gray::filled(41, 30, 0).unwrap();
        let o = StitchOptions::default();
        assert!(matches!(
            stitch(&[], &cam, None, &o),
            Err(PanoramaError::BadInput(_))
        ));
        let e = stitch(&[a.clone(), b], &cam, None, &o).unwrap_err();
        assert!(e.to_string().contains("differ in size"), "{e}");
        let e = stitch(&[a.clone(), a.clone()], &cam, Some(&[0.0]), &o).unwrap_err();
        assert!(e.to_string().contains("pan angles"), "{e}");
        // Two flat images: nothing to register on.
        let e = stitch(&[a.clone(), a], &cam, None, &o).unwrap_err();
        assert!(
            matches!(e, PanoramaError::NoOverlap { from: 0, to: 1, .. }),
            "{e}"
        );
    }
}
