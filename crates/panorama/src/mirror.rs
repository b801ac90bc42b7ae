//! Catadioptric images (a camera under a mirror, Section 2.1's fast
//! alternative): the ring between an inner and an outer radius around the
//! mirror's centre holds the panorama, the radius standing for the elevation.
//! Unwrapping resamples the ring into a strip; features found on the raw ring
//! image go to bearings directly through the same model, without unwrapping.

use std::f64::consts::TAU;

use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::{Bearing, Feature};
use cataglyph_features::Extractor;
use rayon::prelude::*;

use crate::{Gray, PanoramaError, Result};

/// The ring of a mirror geometry: inner and outer radius, elevations at them
/// (degrees) and the radius of zero elevation; an error for other geometries
/// and for an image of another size.
struct Ring {
    inner_radius: f64,
    outer_radius: f64,
    inner_elevation_deg: f64,
    outer_elevation_deg: f64,
    horizon_radius: f64,
}

fn ring_of(img: &Gray, geometry: &ImageGeometry) -> Result<Ring> {
    let ImageGeometry::Mirror {
        inner_radius,
        outer_radius,
        inner_elevation_deg,
        outer_elevation_deg,
        ..
    } = *geometry
    else {
        return Err(PanoramaError::NotMirror(match geometry {
            ImageGeometry::Cylindrical { .. } => "cylindrical",
            _ => "equirectangular",
        }));
    };
    geometry.validate()?;
    geometry.check_image_size(img.width(), img.height())?;
    Ok(Ring {
        inner_radius,
        outer_radius,
        inner_elevation_deg,
        outer_elevation_deg,
        horizon_radius: geometry.horizon_radius().unwrap_or(outer_radius),
    })
}

/// Unwraps the ring of a mirror image into a strip: columns clockwise from
/// azimuth 0 (as the stitched and rendered panoramas), one turn in
/// `2 pi r` columns at the horizon radius r (the outer radius if the horizon
/// is outside the ring), one row per radius pixel, rows uniform in elevation
/// from the highest (top) to the lowest.
pub fn unwrap(img: &Gray, raw: &ImageGeometry) -> Result<(Gray, ImageGeometry)> {
    let mirror = ring_of(img, raw)?;
    let r = mirror.horizon_radius;
    let r = if r > mirror.inner_radius && r < mirror.outer_radius {
        r
    } else {
        mirror.outer_radius
    };
    let width = (TAU * r).round().max(8.0) as u32;
    let rows = (mirror.outer_radius - mirror.inner_radius).round().max(2.0) as u32;
    let (hi, lo) = (
        mirror.inner_elevation_deg.max(mirror.outer_elevation_deg),
        mirror.inner_elevation_deg.min(mirror.outer_elevation_deg),
    );
    let strip = ImageGeometry::Equirectangular {
        width,
        rows,
        top_elevation_deg: hi,
        bottom_elevation_deg: lo,
        columns: Columns::Clockwise,
    };
    let mut pixels = vec![0u8; width as usize * rows as usize];
    pixels
        .par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(j, row)| {
            for (c, px) in row.iter_mut().enumerate() {
                let b = strip
                    .pixel_to_bearing(c as f64, j as f64)
                    .unwrap_or(Bearing::new(0.0, 0.0));
                if let Some((x, y)) = raw.bearing_to_pixel(&b) {
                    *px = img.sample(x, y).map_or(0, |g| g.round() as u8);
                }
            }
        });
    Ok((Gray::new(width, rows, pixels)?, strip))
}

/// The features of a raw mirror image, each reduced to its bearing through the
/// mirror model directly (no unwrapping, so no resampling artefacts).
pub fn mirror_features(
    img: &Gray,
    geometry: &ImageGeometry,
    extractor: &Extractor,
) -> Result<Vec<Feature>> {
    ring_of(img, geometry)?;
    Ok(extractor.features(img, geometry)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_mirror_geometry_of_the_image_unwraps() {
        let m = ImageGeometry::mirror_with_horizon((201, 201), (100.0, 100.0), (20.0, 90.0), 60.0)
            .unwrap();
        let img = Gray::filled(150, 150, 7).unwrap();
        assert!(
            matches!(unwrap(&img, &m), Err(PanoramaError::Geometry(_))),
            "the geometry is for a 201 px image"
        );
        let strip = ImageGeometry::cylindrical(150, 150, 1.0);
        assert!(matches!(
            unwrap(&img, &strip),
            Err(PanoramaError::NotMirror("cylindrical"))
        ));
    }

    #[test]
    fn unwrap_puts_a_marker_at_its_bearing() {
        // A bright dot at azimuth 90 degrees (up in the image), radius 60.
        let mut px = vec![0u8; 201 * 201];
        for dy in -2i32..=2 {
            for dx in -2i32..=2 {
                px[((100 - 60 + dy) * 201 + 100 + dx) as usize] = 255;
            }
        }
        let img = Gray::new(201, 201, px).unwrap();
        let m = ImageGeometry::mirror_with_horizon((201, 201), (100.0, 100.0), (20.0, 90.0), 60.0)
            .unwrap();
        let (strip, geo) = unwrap(&img, &m).unwrap();
        // The centroid of the bright pixels.
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for y in 0..strip.height() {
            for x in 0..strip.width() {
                let g = f64::from(strip.get(x, y).unwrap());
                if g > 128.0 {
                    sx += g * f64::from(x);
                    sy += g * f64::from(y);
                    n += g;
                }
            }
        }
        assert!(n > 0.0);
        let b = geo.pixel_to_bearing(sx / n, sy / n).unwrap();
        assert!(
            (b.signed_azimuth().to_degrees() - 90.0).abs() < 0.5,
            "{b:?}"
        );
        assert!(b.elevation.to_degrees().abs() < 0.5, "{b:?}");
    }
}
