//! Image geometries: how a pixel of a panorama or mirror image maps to a
//! [`Bearing`], and back.
//!
//! Pixel coordinates follow OpenCV: the centre of pixel (column i, row j) is at
//! (i, j); x to the right, y down.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::angle::wrap_two_pi;
use crate::Bearing;

/// Which way the azimuth runs as the column grows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Columns {
    /// Like a photograph taken turning right: the azimuth (counter-clockwise)
    /// decreases as the column grows. What the renderer and the stitcher make.
    #[default]
    Clockwise,
    /// The azimuth grows with the column (for instance a mirror image unwrapped
    /// without flipping).
    CounterClockwise,
}

/// The geometry of an image, as stored in a data set's `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ImageGeometry {
    /// A cylindrical panorama: `width` columns span 360 degrees, column 0 looks
    /// along the robot's forward axis; rows are uniform in `tan(elevation)`
    /// (a cylinder of radius `focal` pixels), the horizon at `horizon_row`.
    Cylindrical {
        /// Columns, one full turn.
        width: u32,
        /// Rows.
        rows: u32,
        /// Vertical focal length (cylinder radius) in pixels.
        focal: f64,
        /// Row of the horizon (may be fractional).
        horizon_row: f64,
        /// Which way the azimuth runs.
        #[serde(default)]
        columns: Columns,
    },
    /// An equirectangular panorama: columns span 360 degrees, rows are uniform in
    /// elevation from `top_elevation_deg` (centre of row 0) down to
    /// `bottom_elevation_deg` (centre of the last row).
    Equirectangular {
        /// Columns, one full turn.
        width: u32,
        /// Rows.
        rows: u32,
        /// Elevation of row 0, degrees.
        top_elevation_deg: f64,
        /// Elevation of the last row, degrees.
        bottom_elevation_deg: f64,
        /// Which way the azimuth runs.
        #[serde(default)]
        columns: Columns,
    },
    /// A catadioptric (camera under a mirror) ring image: the radius from the
    /// centre maps linearly to elevation, `inner_elevation_deg` at `inner_radius`
    /// and `outer_elevation_deg` at `outer_radius`; azimuth 0 points to the
    /// image's right and grows counter-clockwise as the image is displayed.
    Mirror {
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
        /// Centre column.
        center_x: f64,
        /// Centre row.
        center_y: f64,
        /// Inner radius of the useful ring, pixels.
        inner_radius: f64,
        /// Outer radius of the useful ring, pixels.
        outer_radius: f64,
        /// Elevation at the inner radius, degrees.
        inner_elevation_deg: f64,
        /// Elevation at the outer radius, degrees.
        outer_elevation_deg: f64,
    },
}

/// A geometry that cannot describe an image.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid image geometry: {0}")]
pub struct GeometryError(pub String);

impl ImageGeometry {
    /// A cylindrical panorama of `width` x `rows` pixels covering `vfov` radians
    /// of elevation, symmetric about the horizon.
    pub fn cylindrical(width: u32, rows: u32, vfov: f64) -> Self {
        let horizon_row = (f64::from(rows) - 1.0) / 2.0;
        Self::Cylindrical {
            width,
            rows,
            focal: f64::from(rows) / 2.0 / (vfov / 2.0).tan(),
            horizon_row,
            columns: Columns::Clockwise,
        }
    }

    /// Image size in pixels (width, height).
    pub fn size(&self) -> (u32, u32) {
        match *self {
            Self::Cylindrical { width, rows, .. } | Self::Equirectangular { width, rows, .. } => {
                (width, rows)
            }
            Self::Mirror { width, height, .. } => (width, height),
        }
    }

    /// The radius (mirror) at which the elevation is zero; `None` for panoramas.
    pub fn horizon_radius(&self) -> Option<f64> {
        match *self {
            Self::Mirror {
                inner_radius,
                outer_radius,
                inner_elevation_deg,
                outer_elevation_deg,
                ..
            } => {
                let f = -inner_elevation_deg / (outer_elevation_deg - inner_elevation_deg);
                Some(inner_radius + f * (outer_radius - inner_radius))
            }
            _ => None,
        }
    }

    /// Checks that the numbers describe an image: positive sizes, finite values,
    /// a ring inside the image.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let err = |m: String| Err(GeometryError(m));
        let (w, h) = self.size();
        if w == 0 || h == 0 {
            return err(format!("size {w} x {h} is empty"));
        }
        match *self {
            Self::Cylindrical {
                focal, horizon_row, ..
            } => {
                if !(focal.is_finite() && focal > 0.0) {
                    return err(format!("focal length {focal} is not positive"));
                }
                if !horizon_row.is_finite() {
                    return err("horizon row is not a number".into());
                }
            }
            Self::Equirectangular {
                top_elevation_deg: t,
                bottom_elevation_deg: b,
                ..
            } => {
                if !(t.is_finite() && b.is_finite() && t > b && t <= 90.0 && b >= -90.0) {
                    return err(format!(
                        "elevations {t} (top) and {b} (bottom) are not a range within +-90"
                    ));
                }
            }
            Self::Mirror {
                center_x,
                center_y,
                inner_radius,
                outer_radius,
                inner_elevation_deg,
                outer_elevation_deg,
                ..
            } => {
                let vals = [
                    center_x,
                    center_y,
                    inner_radius,
                    outer_radius,
                    inner_elevation_deg,
                    outer_elevation_deg,
                ];
                if vals.iter().any(|v| !v.is_finite()) {
                    return err("a mirror value is not a number".into());
                }
                if !(inner_radius >= 0.0 && outer_radius > inner_radius) {
                    return err(format!(
                        "radii {inner_radius}, {outer_radius} are not 0 <= inner < outer"
                    ));
                }
                if inner_elevation_deg == outer_elevation_deg
                    || inner_elevation_deg.abs() > 90.0
                    || outer_elevation_deg.abs() > 90.0
                {
                    return err("mirror elevations must differ and lie within +-90 degrees".into());
                }
                let (w, h) = (f64::from(w), f64::from(h));
                if center_x - outer_radius < -0.5
                    || center_y - outer_radius < -0.5
                    || center_x + outer_radius > w - 0.5
                    || center_y + outer_radius > h - 0.5
                {
                    return err(format!(
                        "the ring of radius {outer_radius} does not fit the {w} x {h} image"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks that an image of `width` x `height` pixels has this geometry.
    pub fn check_image_size(&self, width: u32, height: u32) -> Result<(), GeometryError> {
        let (w, h) = self.size();
        if (w, h) != (width, height) {
            return Err(GeometryError(format!(
                "the geometry is for {w} x {h} pixels but the image is {width} x {height}"
            )));
        }
        Ok(())
    }

    /// The bearing seen at pixel coordinates (x, y); `None` outside the image's
    /// useful area (outside the ring of a mirror image, or above or below the
    /// rows of a panorama).
    pub fn pixel_to_bearing(&self, x: f64, y: f64) -> Option<Bearing> {
        match *self {
            Self::Cylindrical {
                width,
                rows,
                focal,
                horizon_row,
                columns,
            } => {
                if !(-0.5..=f64::from(rows) - 0.5).contains(&y) {
                    return None;
                }
                Some(Bearing::new(
                    column_azimuth(x, width, columns),
                    ((horizon_row - y) / focal).atan(),
                ))
            }
            Self::Equirectangular {
                width,
                rows,
                top_elevation_deg,
                bottom_elevation_deg,
                columns,
            } => {
                if !(-0.5..=f64::from(rows) - 0.5).contains(&y) {
                    return None;
                }
                let per_row = if rows > 1 {
                    (top_elevation_deg - bottom_elevation_deg) / (f64::from(rows) - 1.0)
                } else {
                    0.0
                };
                let el = (top_elevation_deg - y * per_row).to_radians();
                Some(Bearing::new(column_azimuth(x, width, columns), el))
            }
            Self::Mirror {
                center_x,
                center_y,
                inner_radius,
                outer_radius,
                inner_elevation_deg,
                outer_elevation_deg,
                ..
            } => {
                let (dx, dy) = (x - center_x, center_y - y);
                let r = dx.hypot(dy);
                if r < inner_radius || r > outer_radius {
                    return None;
                }
                let f = (r - inner_radius) / (outer_radius - inner_radius);
                let el = inner_elevation_deg + f * (outer_elevation_deg - inner_elevation_deg);
                Some(Bearing::new(dy.atan2(dx), el.to_radians()))
            }
        }
    }

    /// The pixel coordinates where a bearing is seen; `None` when the image does
    /// not cover it. Columns come back in `[0, width)`.
    pub fn bearing_to_pixel(&self, b: &Bearing) -> Option<(f64, f64)> {
        match *self {
            Self::Cylindrical {
                width,
                rows,
                focal,
                horizon_row,
                columns,
            } => {
                let y = horizon_row - focal * b.elevation.tan();
                (b.elevation.abs() < std::f64::consts::FRAC_PI_2
                    && (-0.5..=f64::from(rows) - 0.5).contains(&y))
                .then(|| (azimuth_column(b.azimuth, width, columns), y))
            }
            Self::Equirectangular {
                width,
                rows,
                top_elevation_deg,
                bottom_elevation_deg,
                columns,
            } => {
                let per_row =
                    (top_elevation_deg - bottom_elevation_deg) / (f64::from(rows.max(2)) - 1.0);
                let y = (top_elevation_deg - b.elevation.to_degrees()) / per_row;
                (-0.5..=f64::from(rows) - 0.5)
                    .contains(&y)
                    .then(|| (azimuth_column(b.azimuth, width, columns), y))
            }
            Self::Mirror {
                center_x,
                center_y,
                inner_radius,
                outer_radius,
                inner_elevation_deg,
                outer_elevation_deg,
                ..
            } => {
                let f = (b.elevation.to_degrees() - inner_elevation_deg)
                    / (outer_elevation_deg - inner_elevation_deg);
                if !(0.0..=1.0).contains(&f) {
                    return None;
                }
                let r = inner_radius + f * (outer_radius - inner_radius);
                let (s, c) = b.azimuth.sin_cos();
                Some((center_x + r * c, center_y - r * s))
            }
        }
    }
}

fn column_azimuth(x: f64, width: u32, columns: Columns) -> f64 {
    let a = TAU * x / f64::from(width);
    match columns {
        Columns::Clockwise => -a,
        Columns::CounterClockwise => a,
    }
}

fn azimuth_column(azimuth: f64, width: u32, columns: Columns) -> f64 {
    let a = match columns {
        Columns::Clockwise => wrap_two_pi(-azimuth),
        Columns::CounterClockwise => wrap_two_pi(azimuth),
    };
    let x = a / TAU * f64::from(width);
    // wrap_two_pi < TAU, but the product can still round up to `width`.
    if x >= f64::from(width) {
        0.0
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::angular_difference;
    use proptest::prelude::*;

    fn geometries() -> Vec<ImageGeometry> {
        vec![
            ImageGeometry::cylindrical(1440, 360, 90f64.to_radians()),
            ImageGeometry::Cylindrical {
                width: 800,
                rows: 200,
                focal: 150.0,
                horizon_row: 120.0,
                columns: Columns::CounterClockwise,
            },
            ImageGeometry::Equirectangular {
                width: 2048,
                rows: 512,
                top_elevation_deg: 11.25,
                bottom_elevation_deg: -90.0,
                columns: Columns::Clockwise,
            },
            ImageGeometry::Mirror {
                width: 640,
                height: 480,
                center_x: 320.0,
                center_y: 240.0,
                inner_radius: 40.0,
                outer_radius: 230.0,
                inner_elevation_deg: -50.0,
                outer_elevation_deg: 30.0,
            },
        ]
    }

    #[test]
    fn cylindrical_conventions() {
        let g = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
        let fwd = g.pixel_to_bearing(0.0, 179.5).unwrap();
        assert!(fwd.azimuth.abs() < 1e-12 && fwd.elevation.abs() < 1e-12);
        // a quarter turn to the right of forward is azimuth -90 degrees
        let right = g.pixel_to_bearing(360.0, 179.5).unwrap();
        assert!(angular_difference(right.azimuth, -std::f64::consts::FRAC_PI_2) < 1e-12);
        // the top edge of the image is at +45 degrees
        let top = g.pixel_to_bearing(0.0, -0.5).unwrap();
        assert!((top.elevation - 45f64.to_radians()).abs() < 1e-12);
        assert!(g.pixel_to_bearing(0.0, -1.0).is_none());
        g.validate().unwrap();
    }

    #[test]
    fn mirror_horizon_radius() {
        let g = &geometries()[3];
        let r = g.horizon_radius().unwrap();
        assert!((r - (40.0 + 50.0 / 80.0 * 190.0)).abs() < 1e-12);
        let b = g.pixel_to_bearing(320.0 + r, 240.0).unwrap();
        assert!(b.elevation.abs() < 1e-12 && b.azimuth.abs() < 1e-12);
        // up in the displayed image is azimuth +90 degrees
        let up = g.pixel_to_bearing(320.0, 240.0 - r).unwrap();
        assert!(angular_difference(up.azimuth, std::f64::consts::FRAC_PI_2) < 1e-12);
        assert!(g.pixel_to_bearing(320.0, 240.0).is_none());
    }

    #[test]
    fn invalid_geometries_are_named() {
        let bad = [
            ImageGeometry::Cylindrical {
                width: 0,
                rows: 10,
                focal: 1.0,
                horizon_row: 5.0,
                columns: Columns::Clockwise,
            },
            ImageGeometry::Cylindrical {
                width: 10,
                rows: 10,
                focal: -1.0,
                horizon_row: 5.0,
                columns: Columns::Clockwise,
            },
            ImageGeometry::Equirectangular {
                width: 10,
                rows: 10,
                top_elevation_deg: -10.0,
                bottom_elevation_deg: 10.0,
                columns: Columns::Clockwise,
            },
            ImageGeometry::Mirror {
                width: 100,
                height: 100,
                center_x: 50.0,
                center_y: 50.0,
                inner_radius: 10.0,
                outer_radius: 80.0,
                inner_elevation_deg: -40.0,
                outer_elevation_deg: 20.0,
            },
        ];
        for g in bad {
            assert!(g.validate().is_err(), "{g:?}");
        }
        for g in geometries() {
            g.validate().unwrap();
            let (w, h) = g.size();
            assert!(g.check_image_size(w, h).is_ok());
            assert!(g.check_image_size(w + 1, h).is_err());
        }
    }

    #[test]
    fn json_round_trip() {
        for g in geometries() {
            let s = serde_json::to_string(&g).unwrap();
            assert_eq!(serde_json::from_str::<ImageGeometry>(&s).unwrap(), g);
        }
    }

    proptest! {
        #[test]
        fn pixel_bearing_round_trip(which in 0usize..4, fx in 0.0f64..1.0, fy in 0.0f64..1.0) {
            let g = &geometries()[which];
            let (w, h) = g.size();
            let (x, y) = (fx * (f64::from(w) - 1.0), fy * (f64::from(h) - 1.0));
            if let Some(b) = g.pixel_to_bearing(x, y) {
                let (bx, by) = g.bearing_to_pixel(&b).unwrap();
                let dx = (bx - x).abs();
                let dx = dx.min(f64::from(w) - dx); // columns wrap on panoramas
                prop_assert!(dx < 1e-6 && (by - y).abs() < 1e-6, "{x},{y} -> {bx},{by}");
            }
        }
    }
}
