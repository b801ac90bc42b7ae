//! From an image and its geometry to features: detection around the 360 degree
//! seam, descriptors, and each region reduced to a bearing.

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Bearing, Feature, Strength};
use serde::{Deserialize, Serialize};

use cataglyph_core::Gray;

use crate::image::{gray_to_mat, padded_circularly};
use crate::{Detector, DetectorKind, FeatureError, Photometric, Region, Selection};

/// Finds the features of panoramas: a detector, how far to pad around the seam,
/// and whether to describe the regions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extractor {
    /// The detector and its parameters.
    pub detector: Detector,
    /// Columns of the other end added on each side of a full-turn panorama, so
    /// that a region cut by the seam is found whole; 0 turns the seam handling off.
    pub seam_padding: u32,
    /// Compute SIFT descriptors (localisation needs them; homing does not).
    pub descriptors: bool,
    /// How MSER regions, which have no orientation of their own, are turned
    /// for their descriptors. Missing in a stored extractor (a map built
    /// before there was a choice): upright, as those maps were built.
    #[serde(default = "RegionOrientation::upright")]
    pub orientation: RegionOrientation,
    /// The grey levels the detector and the descriptors see. Missing in a
    /// stored extractor (a map built before there was a choice, or with
    /// linear levels, which are not written): linear.
    #[serde(default, skip_serializing_if = "Photometric::is_linear")]
    pub photometric: Photometric,
    /// Which of the detected features to keep (by default all). Not part of
    /// a stored extractor: a map records its selection beside it (the
    /// duplicates rule and the feature limit of its provenance).
    #[serde(skip)]
    pub selection: Selection,
}

/// How a region without an orientation of its own (MSER) is turned before
/// its SIFT descriptor is computed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionOrientation {
    /// Upright in the image. A panorama turns with the robot by a shift, so an
    /// upright descriptor stays the same.
    Upright,
    /// In a mirror image, along the direction away from the image's centre;
    /// upright in any other geometry. A mirror image turns with the robot
    /// about its centre, and an upright descriptor would turn with it (a
    /// place seen at another heading would not be recognised); the radial
    /// direction turns along, so the descriptor stays the same.
    #[default]
    Radial,
}

impl RegionOrientation {
    fn upright() -> Self {
        Self::Upright
    }
}

impl std::str::FromStr for RegionOrientation {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "radial" => Ok(Self::Radial),
            "upright" => Ok(Self::Upright),
            other => Err(format!(
                "unknown orientation '{other}': expected radial or upright"
            )),
        }
    }
}

impl Extractor {
    /// The default padding: the half-width of OpenCV's largest MSER (14400
    /// pixels), with a margin.
    pub const DEFAULT_SEAM_PADDING: u32 = 64;

    /// An extractor with OpenCV's defaults, the seam handled, descriptors on.
    pub fn new(kind: DetectorKind) -> Self {
        Self {
            detector: Detector::new(kind),
            seam_padding: Self::DEFAULT_SEAM_PADDING,
            descriptors: true,
            orientation: RegionOrientation::default(),
            photometric: Photometric::Linear,
            selection: Selection::default(),
        }
    }

    /// The regions of `img` in its own pixel coordinates. For a full-turn
    /// panorama the image is padded circularly, and of the two copies of a region
    /// near the seam only the one whose centroid lies inside the image is kept.
    pub fn regions(
        &self,
        img: &Gray,
        geometry: &ImageGeometry,
    ) -> Result<Vec<Region>, FeatureError> {
        Ok(self
            .detect(
                &self.photometric.apply(img, wraps(geometry)),
                geometry,
                Output::Regions,
            )?
            .into_iter()
            .map(|(r, _)| r)
            .collect())
    }

    /// The features of `img`: bearing, angular size and (if asked) descriptor of
    /// every region inside the geometry's useful area that the selection keeps.
    pub fn features(
        &self,
        img: &Gray,
        geometry: &ImageGeometry,
    ) -> Result<Vec<Feature>, FeatureError> {
        Ok(self
            .located(img, geometry)?
            .into_iter()
            .map(|(_, f)| f)
            .collect())
    }

    /// The features with the regions they come from (pixel coordinates and
    /// shape), those the selection keeps.
    pub fn located(
        &self,
        img: &Gray,
        geometry: &ImageGeometry,
    ) -> Result<Vec<(Region, Feature)>, FeatureError> {
        let img = &*self.photometric.apply(img, wraps(geometry));
        let located = self
            .detect(
                img,
                geometry,
                if self.descriptors {
                    Output::Described
                } else {
                    Output::Regions
                },
            )?
            .into_iter()
            .filter_map(|(r, descriptor)| {
                let bearing = geometry.pixel_to_bearing(r.x, r.y)?;
                let feature = Feature {
                    bearing,
                    scale: angular_size(geometry, &r),
                    descriptor,
                    strength: Some(Strength {
                        contrast: contrast(img, &r, wraps(geometry)),
                        response: r.response,
                    }),
                };
                Some((r, feature))
            })
            .collect();
        Ok(self.selection.apply(located, self.detector.kind()))
    }

    fn detect(
        &self,
        img: &Gray,
        geometry: &ImageGeometry,
        output: Output,
    ) -> Result<Vec<(Region, Option<cataglyph_core::Descriptor>)>, FeatureError> {
        geometry.validate()?;
        geometry.check_image_size(img.width(), img.height())?;
        let pad = if wraps(geometry) {
            self.seam_padding.min(img.width())
        } else {
            0
        };
        let run = |mat: &opencv::core::Mat| -> Result<Vec<(Region, Option<cataglyph_core::Descriptor>)>, FeatureError> {
            let plain = |r: Vec<Region>| r.into_iter().map(|r| (r, None)).collect();
            Ok(match output {
                Output::Described => self.detector.described(mat, |r| self.orient(geometry, r))?,
                Output::Regions => plain(self.detector.regions(mat)?),
            })
        };
        if pad == 0 {
            return run(&gray_to_mat(img)?);
        }
        let padded = padded_circularly(img, pad as i32)?;
        let (pad, width) = (f64::from(pad), f64::from(img.width()));
        // Pixel centres are at integers: column c of the image covers [c - 0.5, c + 0.5).
        Ok(run(&padded)?
            .into_iter()
            .map(|(r, d)| (r.shifted(-pad), d))
            .filter(|(r, _)| r.x >= -0.5 && r.x < width - 0.5)
            .collect())
    }
}

/// Whether an image of `geometry` is a full turn whose columns wrap round.
fn wraps(geometry: &ImageGeometry) -> bool {
    matches!(
        geometry,
        ImageGeometry::Cylindrical { .. } | ImageGeometry::Equirectangular { .. }
    )
}

/// Most samples along each axis of a region's ellipse for its contrast.
const CONTRAST_SAMPLES: f64 = 24.0;

/// The standard deviation of `img`'s grey values over the ellipse of `r`
/// (`(p - c)^T M^-1 (p - c) <= 4`, the region's own area and shape), in
/// units of the grey range; columns wrap round when `wrap` (a full turn).
/// At most [`CONTRAST_SAMPLES`] rows and columns of the ellipse's bounding
/// box are read, evenly spaced; 0 for a region with no pixel in the image.
fn contrast(img: &Gray, r: &Region, wrap: bool) -> f64 {
    let [xx, xy, yy] = r.moments;
    let det = xx * yy - xy * xy;
    if det.is_nan() || det <= 0.0 {
        return 0.0;
    }
    // M^-1 = [yy, -xy; -xy, xx] / det.
    let (ia, ib, ic) = (yy / det, -xy / det, xx / det);
    let (hx, hy) = (2.0 * xx.sqrt(), 2.0 * yy.sqrt());
    let (sx, sy) = (
        (2.0 * hx / CONTRAST_SAMPLES).max(1.0),
        (2.0 * hy / CONTRAST_SAMPLES).max(1.0),
    );
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    let (mut n, mut sum, mut sum2) = (0.0f64, 0.0f64, 0.0f64);
    let mut dy = -hy;
    while dy <= hy {
        let mut dx = -hx;
        while dx <= hx {
            if ia * dx * dx + 2.0 * ib * dx * dy + ic * dy * dy <= 4.0 {
                let (mut x, y) = ((r.x + dx).round() as i64, (r.y + dy).round() as i64);
                if wrap {
                    x = x.rem_euclid(w);
                }
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    if let Some(v) = img.get(x as u32, y as u32) {
                        let v = f64::from(v) / 255.0;
                        n += 1.0;
                        sum += v;
                        sum2 += v * v;
                    }
                }
            }
            dx += sx;
        }
        dy += sy;
    }
    if n < 1.0 {
        return 0.0;
    }
    let mean = sum / n;
    (sum2 / n - mean * mean).max(0.0).sqrt()
}

impl Extractor {
    /// The angle (OpenCV's keypoint convention, degrees) that an MSER region
    /// at its place in an image of `geometry` is described at.
    fn orient(&self, geometry: &ImageGeometry, r: &Region) -> Option<f64> {
        match (self.orientation, geometry) {
            (
                RegionOrientation::Radial,
                ImageGeometry::Mirror {
                    center_x, center_y, ..
                },
            ) => {
                // OpenCV measures a keypoint's angle from the x axis towards
                // increasing rows (clockwise as the image is shown).
                Some(
                    (r.y - center_y)
                        .atan2(r.x - center_x)
                        .to_degrees()
                        .rem_euclid(360.0),
                )
            }
            _ => None,
        }
    }
}

/// What detection returns.
#[derive(Clone, Copy)]
enum Output {
    /// Regions, no descriptors.
    Regions,
    /// Regions with SIFT descriptors.
    Described,
}

/// The angle a region's equivalent diameter spans at its place in the image.
fn angular_size(g: &ImageGeometry, r: &Region) -> f64 {
    let h = r.equivalent_diameter() / 2.0;
    let angle = |a: Option<Bearing>, b: Option<Bearing>| {
        Some(
            a?.to_unit_vector()
                .dot(&b?.to_unit_vector())
                .clamp(-1.0, 1.0)
                .acos(),
        )
    };
    angle(
        g.pixel_to_bearing(r.x - h, r.y),
        g.pixel_to_bearing(r.x + h, r.y),
    )
    .or_else(|| {
        angle(
            g.pixel_to_bearing(r.x, r.y - h),
            g.pixel_to_bearing(r.x, r.y + h),
        )
    })
    .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stored_extractor_without_an_orientation_was_upright() {
        let new = Extractor::new(DetectorKind::Mser);
        assert_eq!(new.orientation, RegionOrientation::Radial);
        let mut json = serde_json::to_value(new).unwrap();
        assert_eq!(json["orientation"], "radial");
        let back: Extractor = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, new);
        json.as_object_mut().unwrap().remove("orientation");
        let old: Extractor = serde_json::from_value(json).unwrap();
        assert_eq!(old.orientation, RegionOrientation::Upright);
    }

    /// A disc of radius `r` pixels at (x, y).
    fn disc(x: f64, y: f64, r: f64) -> Region {
        Region {
            x,
            y,
            area: std::f64::consts::PI * r * r,
            moments: [r * r / 4.0, 0.0, r * r / 4.0],
            size: 2.0 * r,
            angle: None,
            response: 0.0,
        }
    }

    #[test]
    fn contrast_is_the_spread_of_the_grey_levels_over_the_region() {
        // Columns 0..50 black, 50..100 white.
        let pixels = (0..100 * 60)
            .map(|i| if i % 100 < 50 { 0 } else { 255 })
            .collect();
        let img = Gray::new(100, 60, pixels).unwrap();
        // Inside one half: no contrast.
        assert_eq!(contrast(&img, &disc(20.0, 30.0, 8.0), false), 0.0);
        // Across the edge, half and half: the spread of 0 and 1, one half.
        let across = contrast(&img, &disc(49.5, 30.0, 20.0), false);
        assert!((across - 0.5).abs() < 0.03, "{across}");
        // Across the seam of a full turn (white at the end, black at the
        // start) only when the columns wrap.
        let seam = disc(99.0, 30.0, 10.0);
        assert!(contrast(&img, &seam, true) > 0.4);
        assert_eq!(contrast(&img, &seam, false), 0.0);
        // No pixel in the image, or a degenerate ellipse: 0, never NaN.
        assert_eq!(contrast(&img, &disc(500.0, 500.0, 3.0), false), 0.0);
        let flat = Region {
            moments: [0.0, 0.0, 0.0],
            ..disc(50.0, 30.0, 5.0)
        };
        assert_eq!(contrast(&img, &flat, false), 0.0);
    }
}
