//! Catadioptric images (a camera under a mirror, Section 2.1's fast
//! alternative): the ring between an inner and an outer radius around the
//! mirror's centre holds the panorama, the radius standing for the elevation.
//! Unwrapping resamples the ring into a strip; features found on the raw ring
//! image go to bearings directly through the same model, without unwrapping.

use std::f64::consts::TAU;

use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::{Bearing, Feature};
use cataglyph_features::{Extractor, GrayImage};
use rayon::prelude::*;

use crate::{Gray, PanoramaError, Result};

/// Where the panorama lies on a mirror image: the ring's centre and radii, and
/// the elevations at its two radii (elevation linear in the radius, as in the
/// core's mirror geometry).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mirror {
    /// Centre, column.
    pub center_x: f64,
    /// Centre, row.
    pub center_y: f64,
    /// Inner radius of the useful ring, pixels.
    pub inner_radius: f64,
    /// Outer radius, pixels.
    pub outer_radius: f64,
    /// Elevation at the inner radius, degrees.
    pub inner_elevation_deg: f64,
    /// Elevation at the outer radius, degrees.
    pub outer_elevation_deg: f64,
}

impl Mirror {
    /// A ring whose elevation is zero at `horizon` and grows outwards at one
    /// horizon pixel per radius pixel (square pixels at the horizon: one radian
    /// per `horizon` pixels), the usual shape of a mirror looking down on
    /// itself. Where the mirror's elevations are known, use
    /// [`Mirror::with_elevations`].
    pub fn with_horizon(center: (f64, f64), radii: (f64, f64), horizon: f64) -> Result<Self> {
        if !(horizon.is_finite() && horizon > 0.0) {
            return Err(PanoramaError::BadInput(format!(
                "the horizon radius must be positive, got {horizon}"
            )));
        }
        let el = |r: f64| ((r - horizon) / horizon).to_degrees();
        Self::with_elevations(center, radii, el(radii.0), el(radii.1))
    }

    /// A ring with the given elevations (degrees) at its inner and outer radii.
    pub fn with_elevations(
        center: (f64, f64),
        radii: (f64, f64),
        inner_elevation_deg: f64,
        outer_elevation_deg: f64,
    ) -> Result<Self> {
        let m = Self {
            center_x: center.0,
            center_y: center.1,
            inner_radius: radii.0,
            outer_radius: radii.1,
            inner_elevation_deg,
            outer_elevation_deg,
        };
        // Checked against an image the ring fits; the image size is checked
        // again when there is one.
        m.geometry(
            (2.0 * (m.center_x.abs() + m.outer_radius.abs()) + 2.0).min(1e9) as u32,
            (2.0 * (m.center_y.abs() + m.outer_radius.abs()) + 2.0).min(1e9) as u32,
        )?;
        Ok(m)
    }

    /// The core's geometry of a `width` x `height` mirror image.
    pub fn geometry(&self, width: u32, height: u32) -> Result<ImageGeometry> {
        let g = ImageGeometry::Mirror {
            width,
            height,
            center_x: self.center_x,
            center_y: self.center_y,
            inner_radius: self.inner_radius,
            outer_radius: self.outer_radius,
            inner_elevation_deg: self.inner_elevation_deg,
            outer_elevation_deg: self.outer_elevation_deg,
        };
        g.validate()?;
        Ok(g)
    }

    /// The radius of zero elevation (may lie outside the ring).
    pub fn horizon_radius(&self) -> f64 {
        let f = -self.inner_elevation_deg / (self.outer_elevation_deg - self.inner_elevation_deg);
        self.inner_radius + f * (self.outer_radius - self.inner_radius)
    }
}

/// Unwraps the ring of a mirror image into a strip: columns clockwise from
/// azimuth 0 (as the stitched and rendered panoramas), one turn in
/// `2 pi r` columns at the horizon radius r (the outer radius if the horizon
/// is outside the ring), one row per radius pixel, rows uniform in elevation
/// from the highest (top) to the lowest.
pub fn unwrap(img: &Gray, mirror: &Mirror) -> Result<(Gray, ImageGeometry)> {
    let raw = mirror.geometry(img.width(), img.height())?;
    let r = mirror.horizon_radius();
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
pub fn mirror_features(img: &Gray, mirror: &Mirror, extractor: &Extractor) -> Result<Vec<Feature>> {
    let geometry = mirror.geometry(img.width(), img.height())?;
    let g = GrayImage::from_raw(img.width(), img.height(), img.pixels())?;
    Ok(extractor.features(&g, &geometry)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_model_and_bad_rings() {
        let m = Mirror::with_horizon((100.0, 100.0), (20.0, 90.0), 60.0).unwrap();
        assert!((m.horizon_radius() - 60.0).abs() < 1e-9);
        assert!((m.outer_elevation_deg - (30.0f64 / 60.0).to_degrees()).abs() < 1e-9);
        assert!(Mirror::with_horizon((100.0, 100.0), (90.0, 20.0), 60.0).is_err());
        assert!(Mirror::with_horizon((100.0, 100.0), (20.0, 90.0), -1.0).is_err());
        let img = Gray::filled(150, 150, 7).unwrap();
        assert!(
            unwrap(&img, &m).is_err(),
            "the ring does not fit a 150 px image"
        );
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
        let m = Mirror::with_horizon((100.0, 100.0), (20.0, 90.0), 60.0).unwrap();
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
