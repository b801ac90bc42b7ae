//! 360 degree stitching: successive images registered on the cylinder (features
//! first, correlation where they fail), the loop closed when the last image
//! overlaps the first (the accumulated error spread over every link so that the
//! panorama is exactly one turn wide), each image's gain estimated from the
//! overlaps ([`crate::gain`]), then the strip composed ([`crate::blend`]).
//!
//! Conventions: pans are counter-clockwise (a camera panning left has a
//! positive pan), the first image at 0; the panorama's columns run clockwise
//! like a photograph, column 0 looking where the first image's principal point
//! looks, as the renderer makes them.

use std::f64::consts::TAU;

use cataglyph_core::angle::wrap_two_pi;
use rayon::prelude::*;

use crate::blend::{compose, Blend};
use crate::correlate::{correlation_translation, CorrelationOptions};
use cataglyph_core::Pinhole;

use crate::cylinder::{check_size, warp, Warped};
use crate::gain::{estimate_gains, GainOptions};
use crate::register::{feature_translation, keypoints, FeatureOptions, Keypoints, Translation};
use crate::{Gray, PanoramaError, Result};

pub use crate::sequence::{Coverage, Link, Panorama, Registration};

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
    /// Gain compensation before blending (on by default; off, the views are
    /// blended as they came).
    pub gain: GainOptions,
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
            gain: GainOptions::default(),
        }
    }
}

/// Checks a sequence: at least one image, all of the camera's size, pans (if
/// given) one per image and finite.
fn check_input(images: &[Gray], cam: &Pinhole, pans: Option<&[f64]>) -> Result<()> {
    if images.is_empty() {
        return Err(PanoramaError::NoImages);
    }
    for img in images {
        check_size(img, cam)?;
    }
    if let Some(p) = pans {
        if p.len() != images.len() {
            return Err(PanoramaError::PanCount {
                pans: p.len(),
                images: images.len(),
            });
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(PanoramaError::PanNotANumber);
        }
    }
    Ok(())
}

/// Registers a sequence of images taken in order while the camera turned:
/// each image with the next, and the last with the first where they overlap.
/// `pans` (radians, counter-clockwise, from the pan-tilt unit) are only the
/// starting guess of each registration. The images' gains are estimated from
/// their overlaps as placed (`opts.gain`).
pub fn register_sequence(
    images: &[Gray],
    cam: &Pinhole,
    pans: Option<&[f64]>,
    opts: &StitchOptions,
) -> Result<Registration> {
    check_input(images, cam, pans)?;
    let width = (TAU * cam.fx).round().max(1.0) as u32;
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
    let mut registration = Registration {
        camera: *cam,
        width,
        pans: pans_out,
        rows,
        links,
        closed: closed.is_some(),
        loop_error: closed.map(|c| c.2),
        gains: vec![],
    };
    registration.gains = estimate_gains(&warped, &registration, &opts.gain);
    Ok(registration)
}

/// Stitches images taken in order by a camera turning about its centre with
/// square pixels of focal length `cam.fx`: registration, loop closure, gain
/// compensation, blending, crop.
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
            Err(PanoramaError::NoImages)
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
