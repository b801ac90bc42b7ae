//! The compact appearance of a panorama: a low-resolution strip of grey levels
//! about the horizon, one column per step of azimuth. The image-difference
//! compass (Zeil et al. 2003; Labrosse 2006) rotates one strip against another
//! and takes the rotation of least difference; a map keeps one strip per place.
//!
//! Column `c` looks at azimuth `c * 2 pi / columns` (counter-clockwise from the
//! robot's forward axis, as every bearing); row 0 is the strip's top elevation.
//! A cell the image does not cover (outside a mirror's ring, above a short
//! panorama) holds no value.

use thiserror::Error;

use crate::geometry::ImageGeometry;
use crate::image::Gray;
use crate::Bearing;

/// The shape of a strip: how many columns and rows, over which elevations.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StripSpec {
    /// Columns over the full turn (360: one degree each).
    pub columns: u32,
    /// Rows between the top and bottom elevations (12).
    pub rows: u32,
    /// Elevation of the top edge, degrees (15).
    pub top_deg: f64,
    /// Elevation of the bottom edge, degrees (-15).
    pub bottom_deg: f64,
}

impl Default for StripSpec {
    fn default() -> Self {
        Self {
            columns: 360,
            rows: 12,
            top_deg: 15.0,
            bottom_deg: -15.0,
        }
    }
}

/// Why a strip cannot be made or read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StripError {
    /// A spec that describes no strip.
    #[error("a strip needs 8 to 4096 columns, 1 to 256 rows and a top elevation above the bottom one within +-90 degrees; got {columns} x {rows} from {top_deg} to {bottom_deg} degrees")]
    Spec {
        /// Columns asked for.
        columns: u32,
        /// Rows asked for.
        rows: u32,
        /// Top elevation asked for.
        top_deg: f64,
        /// Bottom elevation asked for.
        bottom_deg: f64,
    },
    /// Stored bytes of the wrong length.
    #[error("a {columns} x {rows} strip has {expected} bytes, not {found}")]
    Length {
        /// Columns.
        columns: u32,
        /// Rows.
        rows: u32,
        /// Bytes it should have.
        expected: usize,
        /// Bytes there are.
        found: usize,
    },
    /// The image is not the size its geometry says.
    #[error("the image is {width} x {height} but its geometry is for {expected_width} x {expected_height}")]
    ImageSize {
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
        /// The geometry's width.
        expected_width: u32,
        /// The geometry's height.
        expected_height: u32,
    },
}

/// Sub-samples per cell along each axis: a cell is the mean of this many
/// squared bilinear samples, so that the strip is a low-pass copy of the
/// panorama, not an aliased one.
const SUBSAMPLES: u32 = 4;

/// Where in a panorama each cell of a strip takes its samples: worked out
/// once for a geometry and a spec, so that a strip per panorama is only the
/// bilinear samples (a camera that takes many panoramas keeps one).
#[derive(Debug, Clone, PartialEq)]
pub struct StripSampler {
    spec: StripSpec,
    size: (u32, u32),
    /// Per cell, row by row: the pixel positions of its sub-samples that the
    /// image covers.
    cells: Vec<Vec<(f32, f32)>>,
}

impl StripSampler {
    /// The sampler of strips of shape `spec` from panoramas seen through
    /// `geometry`, whose azimuth 0 lies at `turn` (radians) of the strip's
    /// frame.
    pub fn new(geometry: &ImageGeometry, spec: StripSpec, turn: f64) -> Result<Self, StripError> {
        spec.validate()?;
        let az_step = spec.column_step();
        let el_step = (spec.top_deg - spec.bottom_deg).to_radians() / f64::from(spec.rows);
        let top = spec.top_deg.to_radians();
        let n = f64::from(SUBSAMPLES);
        let mut cells = Vec::with_capacity((spec.columns * spec.rows) as usize);
        for r in 0..spec.rows {
            for c in 0..spec.columns {
                let mut at = Vec::with_capacity((SUBSAMPLES * SUBSAMPLES) as usize);
                for j in 0..SUBSAMPLES {
                    let el = top - el_step * (f64::from(r) + (f64::from(j) + 0.5) / n);
                    for i in 0..SUBSAMPLES {
                        // Cell c is centred on azimuth c * step.
                        let az = az_step * (f64::from(c) - 0.5 + (f64::from(i) + 0.5) / n) - turn;
                        if let Some((x, y)) = geometry.bearing_to_pixel(&Bearing::new(az, el)) {
                            at.push((x as f32, y as f32));
                        }
                    }
                }
                // A cell needs most of its area in the image.
                if at.len() * 2 < (SUBSAMPLES * SUBSAMPLES) as usize {
                    at.clear();
                }
                cells.push(at);
            }
        }
        Ok(Self {
            spec,
            size: geometry.size(),
            cells,
        })
    }

    /// The strip of `image`, which must be the geometry's size.
    pub fn strip(&self, image: &Gray) -> Result<Strip, StripError> {
        let (w, h) = self.size;
        if (image.width(), image.height()) != (w, h) {
            return Err(StripError::ImageSize {
                width: image.width(),
                height: image.height(),
                expected_width: w,
                expected_height: h,
            });
        }
        let cells = self
            .cells
            .iter()
            .map(|at| {
                let (sum, count) = at
                    .iter()
                    .filter_map(|&(x, y)| image.sample(f64::from(x), f64::from(y)))
                    .fold((0.0f32, 0u32), |(s, n), v| (s + v, n + 1));
                if count == 0 {
                    f32::NAN
                } else {
                    sum / count as f32
                }
            })
            .collect();
        Ok(Strip {
            spec: self.spec,
            cells,
        })
    }
}

/// A panorama's compact appearance (see the module's documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Strip {
    spec: StripSpec,
    /// Row by row; NaN where the image has no value.
    cells: Vec<f32>,
}

impl StripSpec {
    /// Checks that the spec describes a strip.
    pub fn validate(&self) -> Result<(), StripError> {
        let ok = (8..=4096).contains(&self.columns)
            && (1..=256).contains(&self.rows)
            && self.top_deg.is_finite()
            && self.bottom_deg.is_finite()
            && self.top_deg <= 90.0
            && self.bottom_deg >= -90.0
            && self.top_deg > self.bottom_deg;
        if ok {
            Ok(())
        } else {
            Err(StripError::Spec {
                columns: self.columns,
                rows: self.rows,
                top_deg: self.top_deg,
                bottom_deg: self.bottom_deg,
            })
        }
    }

    /// The azimuth step of one column, radians.
    pub fn column_step(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.columns)
    }
}

impl Strip {
    /// The strip of `image`, a panorama seen through `geometry`.
    pub fn of_image(
        image: &Gray,
        geometry: &ImageGeometry,
        spec: StripSpec,
    ) -> Result<Self, StripError> {
        StripSampler::new(geometry, spec, 0.0)?.strip(image)
    }

    /// The strip of `image` whose azimuth 0 lies at azimuth `turn` (radians)
    /// of the strip's frame: a stitched panorama that starts at its first
    /// view, into the robot's frame.
    pub fn of_turned_image(
        image: &Gray,
        geometry: &ImageGeometry,
        spec: StripSpec,
        turn: f64,
    ) -> Result<Self, StripError> {
        StripSampler::new(geometry, spec, turn)?.strip(image)
    }

    /// A strip from its cells, row by row (NaN for no value), for tests and
    /// synthetic views.
    pub fn from_cells(spec: StripSpec, cells: Vec<f32>) -> Result<Self, StripError> {
        spec.validate()?;
        let expected = (spec.columns * spec.rows) as usize;
        if cells.len() != expected {
            return Err(StripError::Length {
                columns: spec.columns,
                rows: spec.rows,
                expected,
                found: cells.len(),
            });
        }
        Ok(Self { spec, cells })
    }

    /// Its shape.
    pub fn spec(&self) -> StripSpec {
        self.spec
    }

    /// The cells row by row, NaN where the image has no value.
    pub fn cells(&self) -> &[f32] {
        &self.cells
    }

    /// The cells as one byte each, row by row, for storage: 0 for no value,
    /// grey levels 0 to 255 as 1 to 255 (level 0 reads back as 1).
    pub fn to_bytes(&self) -> Vec<u8> {
        self.cells
            .iter()
            .map(|&v| {
                if v.is_nan() {
                    0
                } else {
                    v.round().clamp(1.0, 255.0) as u8
                }
            })
            .collect()
    }

    /// A strip read back from [`Strip::to_bytes`].
    pub fn from_bytes(spec: StripSpec, bytes: &[u8]) -> Result<Self, StripError> {
        let cells = bytes
            .iter()
            .map(|&b| if b == 0 { f32::NAN } else { f32::from(b) })
            .collect();
        Self::from_cells(spec, cells)
    }

    /// The share of cells with a value.
    pub fn coverage(&self) -> f64 {
        if self.cells.is_empty() {
            return 0.0;
        }
        self.cells.iter().filter(|v| !v.is_nan()).count() as f64 / self.cells.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp_panorama(width: u32, rows: u32) -> Gray {
        let data = (0..rows)
            .flat_map(|_| (0..width).map(move |x| (x * 255 / width) as u8))
            .collect();
        Gray::new(width, rows, data).unwrap()
    }

    #[test]
    fn a_cylinder_fills_the_strip_and_bytes_round_trip() {
        let g = ImageGeometry::cylindrical(720, 180, 90f64.to_radians());
        let s = Strip::of_image(&ramp_panorama(720, 180), &g, StripSpec::default()).unwrap();
        assert_eq!(s.cells().len(), 360 * 12);
        assert_eq!(s.coverage(), 1.0);
        let back = Strip::from_bytes(s.spec(), &s.to_bytes()).unwrap();
        for (a, b) in s.cells().iter().zip(back.cells()) {
            assert!((a - b).abs() <= 1.0, "{a} {b}");
        }
    }

    #[test]
    fn columns_run_counter_clockwise_from_forward() {
        // Clockwise columns: column x looks at azimuth -x * step. A bright
        // column at image x = 180 of 720 is azimuth -90 degrees, strip
        // column 270.
        let (w, rows) = (720u32, 90u32);
        let mut data = vec![20u8; (w * rows) as usize];
        for y in 0..rows {
            for x in 178..=182 {
                data[(y * w + x) as usize] = 250;
            }
        }
        let g = ImageGeometry::cylindrical(w, rows, 90f64.to_radians());
        let s =
            Strip::of_image(&Gray::new(w, rows, data).unwrap(), &g, StripSpec::default()).unwrap();
        let row: &[f32] = &s.cells()[..360];
        let brightest = (0..360).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
        assert_eq!(brightest, 270);
    }

    #[test]
    fn a_mirror_leaves_no_value_where_it_does_not_see() {
        let g = ImageGeometry::vardy_mirror(200);
        let spec = StripSpec {
            top_deg: 60.0,
            bottom_deg: -15.0,
            ..StripSpec::default()
        };
        let s = Strip::of_image(&Gray::filled(200, 200, 100).unwrap(), &g, spec).unwrap();
        // The mirror sees up to 30 degrees: the top rows are empty.
        assert!(s.cells()[..360].iter().all(|v| v.is_nan()));
        assert!(s.coverage() > 0.4 && s.coverage() < 0.7, "{}", s.coverage());
    }

    #[test]
    fn bad_specs_and_lengths_are_refused() {
        let g = ImageGeometry::cylindrical(64, 32, 1.0);
        let image = Gray::filled(64, 32, 9).unwrap();
        for spec in [
            StripSpec {
                columns: 2,
                ..StripSpec::default()
            },
            StripSpec {
                rows: 0,
                ..StripSpec::default()
            },
            StripSpec {
                top_deg: -20.0,
                ..StripSpec::default()
            },
            StripSpec {
                bottom_deg: f64::NAN,
                ..StripSpec::default()
            },
        ] {
            assert!(Strip::of_image(&image, &g, spec).is_err());
        }
        assert!(matches!(
            Strip::from_bytes(StripSpec::default(), &[1, 2, 3]),
            Err(StripError::Length { found: 3, .. })
        ));
        let small = Gray::filled(32, 32, 9).unwrap();
        assert!(matches!(
            Strip::of_image(&small, &g, StripSpec::default()),
            Err(StripError::ImageSize { .. })
        ));
    }
}
