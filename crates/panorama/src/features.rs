//! Features from the original images, as the paper takes them (Section 2.1:
//! stitching leaves artefacts a detector would find): detect in each source
//! image, map each region's centre through Eq. 1 and the registration to its
//! bearing on the panorama, and keep a feature that two overlapping images both
//! saw only once.

use cataglyph_core::angle::angular_difference;
use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::{Bearing, Feature};
pub use cataglyph_features::{DetectorKind, Extractor};
use rayon::prelude::*;

use crate::stitch::Registration;
use crate::{Gray, Result};

/// A feature of one source image before the duplicates are removed.
struct Candidate {
    image: usize,
    feature: Feature,
}

/// The bearing on the panorama of pixel (x, y) of image `i` (Eq. 1, then the
/// image's pan and vertical offset): azimuth `pan - theta`, elevation from the
/// row the pixel lands on relative to the first image's horizon.
pub fn pixel_bearing(reg: &Registration, i: usize, x: f64, y: f64) -> Bearing {
    let cam = &reg.camera;
    let (theta, v) = cam.to_cylinder(x, y);
    let row = reg.rows[i] + cam.fx * v;
    Bearing::new(reg.pans[i] - theta, (-row / cam.fx).atan())
}

/// A geometry that carries a pixel of a pinhole image through the extractor's
/// bearing and back exactly: the extractor reduces regions to bearings through
/// a geometry of the image's size, and has none for a pinhole camera. Column x
/// goes to azimuth `2 pi x / width`, row y to elevation `atan(-y / height)`.
fn carrier(width: u32, height: u32) -> ImageGeometry {
    ImageGeometry::Cylindrical {
        width,
        rows: height,
        focal: f64::from(height),
        horizon_row: 0.0,
        columns: Columns::CounterClockwise,
    }
}

/// The pixel the carrier geometry of a `width` x `height` image put a bearing on.
fn carried_pixel(b: &Bearing, width: u32, height: u32) -> (f64, f64) {
    let w = f64::from(width);
    let x = b.azimuth / std::f64::consts::TAU * w;
    // Columns left of pixel 0's centre wrapped to just under one turn (the
    // outer edges, -0.5 and width - 0.5, meet; no region centre lies there).
    let x = if x > w - 0.5 { x - w } else { x };
    (x, -f64::from(height) * b.elevation.tan())
}

/// The diameter in pixels of a region whose carried feature spans `f.scale`
/// radians across its row (a chord of the carrier's circle at its elevation).
fn carried_size(f: &Feature, width: u32) -> f64 {
    let half = ((f.scale / 2.0).sin() / f.bearing.elevation.cos()).clamp(-1.0, 1.0);
    2.0 * half.asin() / std::f64::consts::TAU * f64::from(width)
}

/// Features of a stitched sequence: detected by `extractor` in each original
/// image, mapped to bearings on the panorama; a feature also found by the
/// image that sees its bearing closest to the centre is kept from that image
/// only, and regions cut by an image border are dropped.
pub fn sweep_features(
    images: &[Gray],
    reg: &Registration,
    extractor: &Extractor,
) -> Result<Vec<Feature>> {
    let cam = reg.camera;
    let mut ex = *extractor;
    ex.seam_padding = 0;
    let geo = carrier(cam.width, cam.height);
    let per_image: Vec<Vec<Candidate>> = images
        .par_iter()
        .enumerate()
        .map(|(i, img)| {
            let found = ex.features(img, &geo)?;
            Ok(found
                .into_iter()
                .filter_map(|f| {
                    let (x, y) = carried_pixel(&f.bearing, cam.width, cam.height);
                    // The extractor's scale is the angle across the region's
                    // diameter along its row of the carrier: back to pixels.
                    let size = carried_size(&f, cam.width);
                    let r = size / 2.0;
                    let inside = x - r >= -0.5
                        && y - r >= -0.5
                        && x + r <= f64::from(cam.width) - 0.5
                        && y + r <= f64::from(cam.height) - 0.5;
                    inside.then(|| Candidate {
                        image: i,
                        feature: Feature {
                            bearing: pixel_bearing(reg, i, x, y),
                            scale: size / cam.fx,
                            strength: f.strength,
                            descriptor: f.descriptor,
                        },
                    })
                })
                .collect())
        })
        .collect::<Result<_>>()?;
    Ok(deduplicate(per_image, reg))
}

/// Keeps each feature once: a feature outside the part of the turn its image
/// owns (the bearings nearest its centre) is dropped when the owning image has
/// one at the same place and size.
fn deduplicate(per_image: Vec<Vec<Candidate>>, reg: &Registration) -> Vec<Feature> {
    let owner = |az: f64| {
        (0..reg.pans.len())
            .min_by(|&a, &b| {
                angular_difference(az, reg.pans[a]).total_cmp(&angular_difference(az, reg.pans[b]))
            })
            .unwrap_or(0)
    };
    // Two detections are one feature within 2 pixels (or a quarter of its size).
    let pixel = 1.0 / reg.camera.fx;
    let same = |a: &Feature, b: &Feature| {
        let tol = (2.0 * pixel).max(0.25 * a.scale.max(b.scale));
        let d = angular_difference(a.bearing.azimuth, b.bearing.azimuth)
            .hypot(a.bearing.elevation - b.bearing.elevation);
        let ratio = a.scale.max(1e-9) / b.scale.max(1e-9);
        d <= tol && (0.67..=1.5).contains(&ratio)
    };
    let mut out = Vec::new();
    for cands in &per_image {
        for c in cands {
            let o = owner(c.feature.bearing.azimuth);
            let duplicate =
                o != c.image && per_image[o].iter().any(|d| same(&c.feature, &d.feature));
            if !duplicate {
                out.push(c.feature.clone());
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pinhole;

    #[test]
    fn carrier_round_trips_pixels() {
        let geo = carrier(640, 480);
        for (x, y) in [(0.0, 0.0), (639.4, 479.4), (-0.4, 200.25), (320.5, -0.5)] {
            let b = geo.pixel_to_bearing(x, y).unwrap();
            let (x2, y2) = carried_pixel(&b, 640, 480);
            assert!(
                (x - x2).abs() < 1e-9 && (y - y2).abs() < 1e-9,
                "{x} {y} -> {x2} {y2}"
            );
        }
    }

    #[test]
    fn bearings_follow_pan_and_eq1() {
        let cam = Pinhole::new(640, 480, 500.0).unwrap();
        let reg = Registration {
            camera: cam,
            width: 3142,
            pans: vec![0.0, 0.5],
            rows: vec![0.0, 0.0],
            links: vec![],
            closed: false,
            loop_error: None,
            gains: vec![1.0, 1.0],
        };
        // The principal point of image 1 looks along its pan.
        let b = pixel_bearing(&reg, 1, cam.cx, cam.cy);
        assert!((b.azimuth - 0.5).abs() < 1e-12 && b.elevation.abs() < 1e-12);
        // 500 px right of it is 45 degrees clockwise; 500 px up at the centre
        // column is 45 degrees up.
        let b = pixel_bearing(&reg, 1, cam.cx + 500.0, cam.cy);
        assert!(angular_difference(b.azimuth, 0.5 - std::f64::consts::FRAC_PI_4) < 1e-12);
        let b = pixel_bearing(&reg, 0, cam.cx, cam.cy - 500.0);
        assert!((b.elevation - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }
}
