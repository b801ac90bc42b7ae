//! The two detectors of the paper, on OpenCV, with OpenCV's defaults.

use std::cell::RefCell;
use std::fmt;
use std::str::FromStr;

use cataglyph_core::Descriptor;
use opencv::core::{KeyPoint, Mat, Point, Rect, Vector};
use opencv::features2d::{MSER, SIFT};
use opencv::prelude::*;
use serde::{Deserialize, Serialize};

use crate::FeatureError;

/// Which detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// Maximally Stable Extremal Regions (Matas et al. 2002).
    Mser,
    /// Extrema of differences of Gaussians: the SIFT detector (Lowe 2004).
    Dog,
}

impl DetectorKind {
    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Mser => "mser",
            Self::Dog => "dog",
        }
    }
}

impl fmt::Display for DetectorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DetectorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mser" => Ok(Self::Mser),
            "dog" => Ok(Self::Dog),
            other => Err(format!("unknown detector '{other}': expected mser or dog")),
        }
    }
}

/// MSER parameters; the defaults are OpenCV's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MserParams {
    /// Intensity step between the thresholds compared for stability.
    pub delta: i32,
    /// Smallest region, pixels.
    pub min_area: i32,
    /// Largest region, pixels.
    pub max_area: i32,
    /// Largest relative area change over `delta` for a region to be stable.
    pub max_variation: f64,
    /// Regions closer than this in relative area to a parent are dropped.
    pub min_diversity: f64,
    /// Colour images only (OpenCV's evolution steps).
    pub max_evolution: i32,
    /// Colour images only.
    pub area_threshold: f64,
    /// Colour images only.
    pub min_margin: f64,
    /// Colour images only.
    pub edge_blur_size: i32,
}

impl Default for MserParams {
    fn default() -> Self {
        Self {
            delta: 5,
            min_area: 60,
            max_area: 14400,
            max_variation: 0.25,
            min_diversity: 0.2,
            max_evolution: 200,
            area_threshold: 1.01,
            min_margin: 0.003,
            edge_blur_size: 5,
        }
    }
}

/// DoG (SIFT detector) parameters; the defaults are OpenCV's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DogParams {
    /// Keep the best this many (0: all).
    pub n_features: i32,
    /// Scales per octave.
    pub n_octave_layers: i32,
    /// Extrema weaker than this (scaled by the layers) are rejected.
    pub contrast_threshold: f64,
    /// Edge-like extrema with a larger curvature ratio are rejected.
    pub edge_threshold: f64,
    /// Blur of the first octave.
    pub sigma: f64,
}

impl Default for DogParams {
    fn default() -> Self {
        Self {
            n_features: 0,
            n_octave_layers: 3,
            contrast_threshold: 0.04,
            edge_threshold: 10.0,
            sigma: 1.6,
        }
    }
}

/// A detected region in pixel coordinates: its centroid, size and shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Centroid, x (column), pixels.
    pub x: f64,
    /// Centroid, y (row), pixels.
    pub y: f64,
    /// Area, pixels (for DoG, the disc of the keypoint's size).
    pub area: f64,
    /// Second moments of the region (xx, xy, yy): the ellipse
    /// `(p - c)^T M^-1 (p - c) = 4` has the region's area and shape.
    pub moments: [f64; 3],
    /// Diameter of the patch the descriptor describes, pixels.
    pub size: f64,
    /// Orientation in degrees, OpenCV's keypoint convention: the dominant
    /// gradient direction (DoG), or for MSER the direction away from the
    /// centre of a mirror image ([`crate::RegionOrientation::Radial`]); `None`:
    /// described upright.
    pub angle: Option<f64>,
    /// Detector response (DoG contrast; 0 for MSER).
    pub response: f64,
}

impl Region {
    /// Diameter of the disc of the same area, pixels.
    pub fn equivalent_diameter(&self) -> f64 {
        2.0 * (self.area / std::f64::consts::PI).sqrt()
    }

    /// The region moved by `dx` columns.
    pub(crate) fn shifted(mut self, dx: f64) -> Self {
        self.x += dx;
        self
    }

    fn from_points(points: &[Point]) -> Option<Self> {
        let n = points.len() as f64;
        if points.is_empty() {
            return None;
        }
        // One pass: sums of x, y and their products, in integers (exact).
        let (mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0i64, 0i64, 0i64, 0i64, 0i64);
        for p in points {
            let (x, y) = (i64::from(p.x), i64::from(p.y));
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
            syy += y * y;
        }
        let (cx, cy) = (sx as f64 / n, sy as f64 / n);
        let xx = sxx as f64 / n - cx * cx;
        let xy = sxy as f64 / n - cx * cy;
        let yy = syy as f64 / n - cy * cy;
        // A pixel is a unit square: add its own variance so one-pixel-wide regions
        // keep a non-degenerate ellipse.
        let m = [xx + 1.0 / 12.0, xy, yy + 1.0 / 12.0];
        let size = 2.0 * (n / std::f64::consts::PI).sqrt();
        Some(Self {
            x: cx,
            y: cy,
            area: n,
            moments: m,
            size,
            angle: None,
            response: 0.0,
        })
    }

    fn from_keypoint(k: &KeyPoint) -> Self {
        let size = f64::from(k.size());
        let r = size / 2.0;
        let pt = k.pt();
        Self {
            x: f64::from(pt.x),
            y: f64::from(pt.y),
            area: std::f64::consts::PI * r * r,
            // a disc of radius r: second moment r^2 / 4 on each axis
            moments: [r * r / 4.0, 0.0, r * r / 4.0],
            size,
            angle: (k.angle() >= 0.0).then(|| f64::from(k.angle())),
            response: f64::from(k.response()),
        }
    }

    /// The region as a keypoint for OpenCV's SIFT descriptor, tagged with the
    /// octave and layer of the scale pyramid that matches its size
    /// ([`pyramid_level`]), as the DoG detector tags its own.
    fn keypoint(&self, index: usize, dog: &DogParams) -> Result<KeyPoint, FeatureError> {
        let (octave, layer) = pyramid_level(self.size, dog);
        Ok(KeyPoint::new_coords(
            self.x as f32,
            self.y as f32,
            self.size as f32,
            self.angle.map_or(0.0, |a| a as f32),
            self.response as f32,
            (octave & 0xff) | (layer << 8),
            index as i32,
        )?)
    }
}

/// The octave and layer of SIFT's scale pyramid whose blur matches a region
/// of diameter `size` pixels: the level at which the DoG detector would have
/// found a keypoint of that size (`size = 2 sigma 2^(octave + layer /
/// layers)`). OpenCV computes a provided keypoint's descriptor on the image of
/// the level packed into its `octave` field; left at 0, every region would be
/// described on the full-resolution image with a window as large as the
/// region (slow, and aliased for large regions). Octaves start at -1 (the
/// doubled image) like OpenCV's.
pub fn pyramid_level(size: f64, dog: &DogParams) -> (i32, i32) {
    let layers = dog.n_octave_layers.max(1);
    let q = (size / (2.0 * dog.sigma)).max(f64::MIN_POSITIVE).log2();
    if !q.is_finite() || q < 0.0 {
        return (-1, layers);
    }
    let octave = q.floor();
    let layer = ((q - octave) * f64::from(layers)).round() as i32;
    (octave.min(30.0) as i32, layer.clamp(0, layers))
}

/// A detector and its parameters: MSER regions (described by OpenCV's SIFT
/// with its default parameters) or DoG keypoints (detected and described by
/// SIFT with these parameters).
///
/// In files it is the record `{"kind": "mser" | "dog", "mser": {..}, "dog":
/// {..}}` that maps have always carried: both parameter sets, the unused one
/// at its defaults. A record whose unused set is not the default is refused
/// (those parameters would silently do nothing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(into = "DetectorRecord", try_from = "DetectorRecord")]
pub enum Detector {
    /// Maximally Stable Extremal Regions.
    Mser(MserParams),
    /// Extrema of differences of Gaussians.
    Dog(DogParams),
}

/// The file form of a [`Detector`].
#[derive(Serialize, Deserialize)]
struct DetectorRecord {
    kind: DetectorKind,
    #[serde(default)]
    mser: MserParams,
    #[serde(default)]
    dog: DogParams,
}

impl From<Detector> for DetectorRecord {
    fn from(d: Detector) -> Self {
        let (mser, dog) = match d {
            Detector::Mser(p) => (p, DogParams::default()),
            Detector::Dog(p) => (MserParams::default(), p),
        };
        DetectorRecord {
            kind: d.kind(),
            mser,
            dog,
        }
    }
}

impl TryFrom<DetectorRecord> for Detector {
    type Error = String;
    fn try_from(r: DetectorRecord) -> Result<Self, Self::Error> {
        match r.kind {
            DetectorKind::Mser if r.dog != DogParams::default() => Err(
                "an MSER detector with DoG parameters: they apply to the dog detector only".into(),
            ),
            DetectorKind::Dog if r.mser != MserParams::default() => Err(
                "a DoG detector with MSER parameters: they apply to the mser detector only".into(),
            ),
            DetectorKind::Mser => Ok(Detector::Mser(r.mser)),
            DetectorKind::Dog => Ok(Detector::Dog(r.dog)),
        }
    }
}

impl Detector {
    /// A detector with OpenCV's default parameters.
    pub fn new(kind: DetectorKind) -> Self {
        match kind {
            DetectorKind::Mser => Detector::Mser(MserParams::default()),
            DetectorKind::Dog => Detector::Dog(DogParams::default()),
        }
    }

    /// Which detector.
    pub fn kind(&self) -> DetectorKind {
        match self {
            Detector::Mser(_) => DetectorKind::Mser,
            Detector::Dog(_) => DetectorKind::Dog,
        }
    }

    /// The SIFT parameters that describe the regions: the DoG detector's own,
    /// OpenCV's defaults for MSER regions.
    fn sift_params(&self) -> DogParams {
        match self {
            Detector::Mser(_) => DogParams::default(),
            Detector::Dog(p) => *p,
        }
    }

    /// Runs `f` with this thread's MSER for these parameters, built on first
    /// use and kept: OpenCV's MSER keeps its working buffers (several times the
    /// image) from one call to the next, and a new one for every image would
    /// allocate them again and fault in their pages, which cost half as much
    /// as the detection itself.
    fn with_mser<R>(
        params: MserParams,
        f: impl FnOnce(&mut opencv::core::Ptr<MSER>) -> Result<R, FeatureError>,
    ) -> Result<R, FeatureError> {
        thread_local! {
            static KEPT: RefCell<Option<(MserParams, opencv::core::Ptr<MSER>)>> =
                const { RefCell::new(None) };
        }
        KEPT.with(|kept| {
            let mut kept = kept.borrow_mut();
            let mser = match &mut *kept {
                Some((kept, mser)) if *kept == params => mser,
                slot => &mut slot.insert((params, Self::new_mser(params)?)).1,
            };
            f(mser)
        })
    }

    fn new_mser(p: MserParams) -> Result<opencv::core::Ptr<MSER>, FeatureError> {
        Ok(MSER::create(
            p.delta,
            p.min_area,
            p.max_area,
            p.max_variation,
            p.min_diversity,
            p.max_evolution,
            p.area_threshold,
            p.min_margin,
            p.edge_blur_size,
        )?)
    }

    fn sift(&self) -> Result<opencv::core::Ptr<SIFT>, FeatureError> {
        let p = self.sift_params();
        Ok(SIFT::create(
            p.n_features,
            p.n_octave_layers,
            p.contrast_threshold,
            p.edge_threshold,
            p.sigma,
        )?)
    }

    /// The regions of an 8-bit grey matrix, without descriptors.
    pub(crate) fn regions(&self, mat: &Mat) -> Result<Vec<Region>, FeatureError> {
        match *self {
            Detector::Mser(params) => {
                let (mut points, mut boxes) =
                    (Vector::<Vector<Point>>::new(), Vector::<Rect>::new());
                Self::with_mser(params, |mser| {
                    Ok(mser.detect_regions(mat, &mut points, &mut boxes)?)
                })?;
                Ok(points
                    .iter()
                    .filter_map(|p| Region::from_points(p.as_slice()))
                    .collect())
            }
            Detector::Dog(_) => {
                let mut kps = Vector::<KeyPoint>::new();
                self.sift()?
                    .detect(mat, &mut kps, &opencv::core::no_array())?;
                Ok(kps.iter().map(|k| Region::from_keypoint(&k)).collect())
            }
        }
    }

    /// The regions of an 8-bit grey matrix with their SIFT descriptors: DoG
    /// detects and describes in one pass (OpenCV's own), MSER regions are
    /// described at their equivalent diameter, turned by the angle `orient`
    /// gives them (upright for `None`). Regions whose descriptor OpenCV cannot
    /// compute come back with `None`.
    pub(crate) fn described(
        &self,
        mat: &Mat,
        orient: impl Fn(&Region) -> Option<f64>,
    ) -> Result<Vec<(Region, Option<Descriptor>)>, FeatureError> {
        let mut sift = self.sift()?;
        let mut kps = Vector::<KeyPoint>::new();
        let mut desc = Mat::default();
        let regions = match self {
            Detector::Dog(_) => {
                sift.detect_and_compute(
                    mat,
                    &opencv::core::no_array(),
                    &mut kps,
                    &mut desc,
                    false,
                )?;
                // Detected and described together: row i of the descriptors is keypoint i.
                let regions: Vec<Region> = kps.iter().map(|k| Region::from_keypoint(&k)).collect();
                let mut out = Vec::with_capacity(regions.len());
                for (row, r) in regions.into_iter().enumerate() {
                    out.push((
                        r,
                        Some(Descriptor(desc.at_row::<f32>(row as i32)?.to_vec())),
                    ));
                }
                return Ok(out);
            }
            Detector::Mser(_) => {
                let mut regions = self.regions(mat)?;
                for r in &mut regions {
                    r.angle = orient(r);
                }
                let sift_params = self.sift_params();
                for (i, r) in regions.iter().enumerate() {
                    kps.push(r.keypoint(i, &sift_params)?);
                }
                sift.compute(mat, &mut kps, &mut desc)?;
                regions
            }
        };
        // OpenCV may drop keypoints it cannot describe; class ids say which remain.
        let mut out: Vec<(Region, Option<Descriptor>)> =
            regions.into_iter().map(|r| (r, None)).collect();
        for (row, k) in kps.iter().enumerate() {
            let Some(slot) = usize::try_from(k.class_id())
                .ok()
                .and_then(|i| out.get_mut(i))
            else {
                continue;
            };
            let values = desc.at_row::<f32>(row as i32)?;
            slot.1 = Some(Descriptor(values.to_vec()));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dark discs of the given radii on a light background.
    fn discs(radii: &[i32]) -> Mat {
        let (w, h) = (64 * radii.len() as i32, 64);
        let mut px = vec![220u8; (w * h) as usize];
        for (k, &r) in radii.iter().enumerate() {
            let cx = 64 * k as i32 + 32;
            for y in 0..h {
                for x in 0..w {
                    if (x - cx).pow(2) + (y - 32).pow(2) <= r * r {
                        px[(y * w + x) as usize] = 30;
                    }
                }
            }
        }
        crate::image::gray_to_mat(
            &cataglyph_core::Gray::new(w as u32, h as u32, px).expect("image"),
        )
        .expect("matrix")
    }

    #[test]
    fn the_kept_mser_finds_what_a_new_one_finds() {
        let (a, b) = (discs(&[6, 9, 14]), discs(&[20, 5]));
        let mser = Detector::new(DetectorKind::Mser);
        let first = mser.regions(&a).unwrap();
        assert!(first.len() >= 3, "{} regions", first.len());
        // Another image in between, and other parameters (a new MSER), change nothing.
        assert!(!mser.regions(&b).unwrap().is_empty());
        let picky = Detector::Mser(MserParams {
            min_area: 500,
            ..MserParams::default()
        });
        let big = picky.regions(&a).unwrap();
        assert!(big.len() < first.len() && big.iter().all(|r| r.area >= 500.0));
        assert_eq!(mser.regions(&a).unwrap(), first);
        // Each thread keeps its own.
        let elsewhere = std::thread::scope(|s| s.spawn(|| mser.regions(&a).unwrap()).join());
        assert_eq!(elsewhere.unwrap(), first);
    }

    #[test]
    fn detectors_keep_the_record_maps_have_always_carried() {
        let mser = serde_json::to_value(Detector::new(DetectorKind::Mser)).unwrap();
        assert_eq!(
            mser,
            serde_json::json!({
                "kind": "mser",
                "mser": serde_json::to_value(MserParams::default()).unwrap(),
                "dog": serde_json::to_value(DogParams::default()).unwrap(),
            })
        );
        let picky = Detector::Dog(DogParams {
            contrast_threshold: 0.08,
            ..DogParams::default()
        });
        let back: Detector = serde_json::from_str(&serde_json::to_string(&picky).unwrap()).unwrap();
        assert_eq!(back, picky);
        // Missing sets are the defaults; a set the detector does not use must be.
        let dog: Detector = serde_json::from_str(r#"{"kind": "dog"}"#).unwrap();
        assert_eq!(dog, Detector::new(DetectorKind::Dog));
        let e = serde_json::from_str::<Detector>(r#"{"kind": "mser", "dog": {"sigma": 2.0}}"#)
            .unwrap_err();
        assert!(
            e.to_string().contains("apply to the dog detector only"),
            "{e}"
        );
        assert!(serde_json::from_str::<Detector>(r#"{"kind": "harris"}"#).is_err());
    }

    #[test]
    fn a_size_maps_to_the_level_that_would_have_found_it() {
        let dog = DogParams::default();
        let size = |o: i32, l: i32| 2.0 * 1.6 * 2f64.powf(f64::from(o) + f64::from(l) / 3.0);
        for o in 0..6 {
            for l in 0..3 {
                assert_eq!(
                    pyramid_level(size(o, l), &dog),
                    (o, l),
                    "octave {o} layer {l}"
                );
            }
        }
        // Between levels: the nearer layer; the top layer of an octave is the
        // bottom of the next one.
        assert_eq!(pyramid_level(size(2, 0) * 1.05, &dog), (2, 0));
        assert_eq!(pyramid_level(size(2, 3) * 0.98, &dog), (2, 3));
        // Below the first octave: the doubled image; nonsense sizes too.
        for s in [1.0, 0.0, -3.0, f64::NAN] {
            assert_eq!(pyramid_level(s, &dog).0, -1);
        }
    }
}
