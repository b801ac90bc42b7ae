//! Image geometries: how a pixel of a panorama or mirror image maps to a
//! [`Bearing`], and back.
//!
//! Pixel coordinates follow OpenCV: the centre of pixel (column i, row j) is at
//! (i, j); x to the right, y down.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::angle::wrap_two_pi;
use crate::{Bearing, Gray};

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

/// A geometry that cannot describe an image, or an image it does not describe.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// No pixels.
    #[error("invalid image geometry: size {width} x {height} is empty")]
    Empty {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// A cylinder's focal length that is not a positive number.
    #[error("invalid image geometry: focal length {0} is not positive")]
    Focal(f64),
    /// A cylinder's horizon row that is not a number.
    #[error("invalid image geometry: horizon row is not a number")]
    HorizonRow,
    /// An equirectangular band that is not a range of elevations.
    #[error("invalid image geometry: elevations {top} (top) and {bottom} (bottom) are not a range within +-90")]
    Elevations {
        /// Top elevation, degrees.
        top: f64,
        /// Bottom elevation, degrees.
        bottom: f64,
    },
    /// A mirror's centre, radius or elevation that is not a number.
    #[error("invalid image geometry: a mirror value is not a number")]
    MirrorNotANumber,
    /// Mirror radii that are not `0 <= inner < outer`.
    #[error("invalid image geometry: radii {inner}, {outer} are not 0 <= inner < outer")]
    Radii {
        /// Inner radius, pixels.
        inner: f64,
        /// Outer radius, pixels.
        outer: f64,
    },
    /// A horizon radius that is not a positive number.
    #[error("invalid image geometry: the horizon radius must be positive, got {0}")]
    Horizon(f64),
    /// Mirror elevations that are equal or beyond the poles.
    #[error("invalid image geometry: mirror elevations must differ and lie within +-90 degrees")]
    MirrorElevations,
    /// A ring that reaches outside the image.
    #[error("invalid image geometry: the ring of radius {radius} does not fit the {width} x {height} image")]
    RingOutside {
        /// Outer radius, pixels.
        radius: f64,
        /// Image width, pixels.
        width: u32,
        /// Image height, pixels.
        height: u32,
    },
    /// An image of another size than the geometry's.
    #[error("invalid image geometry: the geometry is for {expected_width} x {expected_height} pixels but the image is {width} x {height}")]
    SizeMismatch {
        /// The geometry's width.
        expected_width: u32,
        /// The geometry's height.
        expected_height: u32,
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
    },
}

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

    /// A mirror image of `width` x `height` pixels: the ring around `center`
    /// (column, row) between the radii `(inner, outer)`, with the elevations
    /// `(inner, outer)` in degrees at them (elevation linear in the radius).
    pub fn mirror(
        (width, height): (u32, u32),
        center: (f64, f64),
        radii: (f64, f64),
        elevations_deg: (f64, f64),
    ) -> Result<Self, GeometryError> {
        let g = Self::Mirror {
            width,
            height,
            center_x: center.0,
            center_y: center.1,
            inner_radius: radii.0,
            outer_radius: radii.1,
            inner_elevation_deg: elevations_deg.0,
            outer_elevation_deg: elevations_deg.1,
        };
        g.validate()?;
        Ok(g)
    }

    /// A mirror image whose elevation is zero at the radius `horizon` and
    /// grows outwards at one horizon pixel per radius pixel (square pixels at
    /// the horizon: one radian per `horizon` pixels), the usual shape of a
    /// mirror looking down on itself. Where the mirror's elevations are known,
    /// use [`ImageGeometry::mirror`].
    pub fn mirror_with_horizon(
        size: (u32, u32),
        center: (f64, f64),
        radii: (f64, f64),
        horizon: f64,
    ) -> Result<Self, GeometryError> {
        if !(horizon.is_finite() && horizon > 0.0) {
            return Err(GeometryError::Horizon(horizon));
        }
        let el = |r: f64| ((r - horizon) / horizon).to_degrees();
        Self::mirror(size, center, radii, (el(radii.0), el(radii.1)))
    }

    /// The mirror camera of Vardy's image database, roughly, on a square
    /// image of `size` pixels: the ring centred in the image from 8 % of the
    /// size (45 degrees below the horizon) to 48 % (30 degrees above). What
    /// the renderer's and the simulated robot's mirror cameras use by default.
    pub fn vardy_mirror(size: u32) -> Self {
        let c = (f64::from(size) - 1.0) / 2.0;
        Self::Mirror {
            width: size,
            height: size,
            center_x: c,
            center_y: c,
            inner_radius: f64::from(size) * 0.08,
            outer_radius: f64::from(size) * 0.48,
            inner_elevation_deg: -45.0,
            outer_elevation_deg: 30.0,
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
        let (w, h) = self.size();
        if w == 0 || h == 0 {
            return Err(GeometryError::Empty {
                width: w,
                height: h,
            });
        }
        match *self {
            Self::Cylindrical {
                focal, horizon_row, ..
            } => {
                if !(focal.is_finite() && focal > 0.0) {
                    return Err(GeometryError::Focal(focal));
                }
                if !horizon_row.is_finite() {
                    return Err(GeometryError::HorizonRow);
                }
            }
            Self::Equirectangular {
                top_elevation_deg: t,
                bottom_elevation_deg: b,
                ..
            } => {
                if !(t.is_finite() && b.is_finite() && t > b && t <= 90.0 && b >= -90.0) {
                    return Err(GeometryError::Elevations { top: t, bottom: b });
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
                    return Err(GeometryError::MirrorNotANumber);
                }
                if !(inner_radius >= 0.0 && outer_radius > inner_radius) {
                    return Err(GeometryError::Radii {
                        inner: inner_radius,
                        outer: outer_radius,
                    });
                }
                if inner_elevation_deg == outer_elevation_deg
                    || inner_elevation_deg.abs() > 90.0
                    || outer_elevation_deg.abs() > 90.0
                {
                    return Err(GeometryError::MirrorElevations);
                }
                let (wf, hf) = (f64::from(w), f64::from(h));
                if center_x - outer_radius < -0.5
                    || center_y - outer_radius < -0.5
                    || center_x + outer_radius > wf - 0.5
                    || center_y + outer_radius > hf - 0.5
                {
                    return Err(GeometryError::RingOutside {
                        radius: outer_radius,
                        width: w,
                        height: h,
                    });
                }
            }
        }
        Ok(())
    }

    /// `image`, seen through this geometry, resampled into `to`, its azimuth
    /// 0 at azimuth `turn` (radians) of `to`'s frame: a stitched panorama
    /// that starts at its first view, into the robot's frame and a data
    /// set's geometry. Pixels of `to` that this image does not see are 0.
    pub fn reproject(
        &self,
        image: &Gray,
        to: &ImageGeometry,
        turn: f64,
    ) -> Result<Gray, GeometryError> {
        self.check_image_size(image.width(), image.height())?;
        to.validate()?;
        let around = !matches!(self, Self::Mirror { .. });
        let (w, h) = to.size();
        let mut pixels = vec![0u8; w as usize * h as usize];
        for (i, p) in pixels.iter_mut().enumerate() {
            let (x, y) = ((i % w as usize) as f64, (i / w as usize) as f64);
            let Some(b) = to.pixel_to_bearing(x, y) else {
                continue;
            };
            let from = Bearing::new(b.azimuth - turn, b.elevation);
            let Some((sx, sy)) = self.bearing_to_pixel(&from) else {
                continue;
            };
            let v = if around {
                image.sample_around(sx, sy)
            } else {
                image.sample(sx, sy)
            };
            *p = v.map_or(0, |v| v.round().clamp(0.0, 255.0) as u8);
        }
        Ok(Gray::new(w, h, pixels).expect("the size of the geometry"))
    }

    /// Checks that an image of `width` x `height` pixels has this geometry.
    pub fn check_image_size(&self, width: u32, height: u32) -> Result<(), GeometryError> {
        let (w, h) = self.size();
        if (w, h) != (width, height) {
            return Err(GeometryError::SizeMismatch {
                expected_width: w,
                expected_height: h,
                width,
                height,
            });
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
    fn mirror_constructors() {
        let g = ImageGeometry::mirror_with_horizon((201, 201), (100.0, 100.0), (20.0, 90.0), 60.0)
            .unwrap();
        assert!((g.horizon_radius().unwrap() - 60.0).abs() < 1e-9);
        let ImageGeometry::Mirror {
            outer_elevation_deg,
            ..
        } = g
        else {
            panic!("{g:?}")
        };
        assert!((outer_elevation_deg - (30.0f64 / 60.0).to_degrees()).abs() < 1e-9);
        let ring = |size, radii, horizon| {
            ImageGeometry::mirror_with_horizon(size, (100.0, 100.0), radii, horizon)
        };
        assert!(matches!(
            ring((201, 201), (90.0, 20.0), 60.0),
            Err(GeometryError::Radii { .. })
        ));
        assert_eq!(
            ring((201, 201), (20.0, 90.0), -1.0),
            Err(GeometryError::Horizon(-1.0))
        );
        assert!(matches!(
            ring((150, 150), (20.0, 90.0), 60.0),
            Err(GeometryError::RingOutside { .. })
        ));
        let v = ImageGeometry::vardy_mirror(400);
        v.validate().unwrap();
        assert_eq!(
            ImageGeometry::mirror(
                (400, 400),
                (199.5, 199.5),
                (0.08 * 400.0, 0.48 * 400.0),
                (-45.0, 30.0)
            ),
            Ok(v)
        );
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
    #[test]
    fn a_reprojected_panorama_turns_and_resizes() {
        // A bright column at azimuth -90 degrees (a quarter turn right).
        let from = ImageGeometry::cylindrical(360, 60, 1.0);
        let mut pixels = vec![40u8; 360 * 60];
        for row in pixels.chunks_mut(360) {
            row[90] = 240;
        }
        let image = Gray::new(360, 60, pixels).unwrap();
        let same = from.reproject(&image, &from, 0.0).unwrap();
        assert_eq!(same, image);
        // Turned by +30 degrees into a coarser panorama: at -60 degrees.
        let to = ImageGeometry::cylindrical(180, 30, 1.0);
        let out = to.reproject(&image, &to, 0.0).unwrap_err();
        assert!(matches!(out, GeometryError::SizeMismatch { .. }));
        let out = from.reproject(&image, &to, 30f64.to_radians()).unwrap();
        let row: Vec<u8> = (0..180).map(|x| out.get(x, 15).unwrap()).collect();
        let brightest = (0..180).max_by_key(|&x| row[x]).unwrap();
        assert_eq!(brightest, 30, "{row:?}");
        // Across the seam (column 359 next to column 0) nothing is lost.
        assert!(row.iter().all(|&v| v >= 40));
    }
}
