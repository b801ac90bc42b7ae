//! How a map's panoramas were taken, as `cataglyph map build` records it in
//! the map's provenance: the feature extractor, the data set's image geometry
//! and the camera's height. A robot navigating the map takes its panoramas
//! the same way, or its features will not match the signatures.

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_map::Provenance;

use crate::NavError;

/// Keys of the provenance parameters.
pub mod keys {
    /// The [`cataglyph_features::Extractor`] (detector, its parameters, seam
    /// padding, descriptors) as JSON.
    pub const EXTRACTOR: &str = "extractor";
    /// The data set's `dataset.json`, whole: `geometry` is the camera's,
    /// `source` says where the images came from.
    pub const DATASET: &str = "dataset";
    /// The camera's height above the floor, metres, when every image of the
    /// data set shares one.
    pub const CAMERA_HEIGHT: &str = "camera_height";
}

/// The camera and features of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapCamera {
    /// The extractor the signatures came from (descriptors on).
    pub extractor: Extractor,
    /// The image geometry of the map's panoramas, when recorded.
    pub geometry: Option<ImageGeometry>,
    /// The camera's height, metres, when recorded.
    pub camera_height: Option<f64>,
    /// Where the map's images came from (the data set's `source`), when recorded.
    pub source: Option<String>,
}

impl MapCamera {
    /// Reads the provenance. A map without a recorded extractor gets the
    /// recorded detector with its default parameters; an unknown detector
    /// or a recorded value that does not parse is an error.
    pub fn of(p: &Provenance) -> Result<Self, NavError> {
        let bad = |what: &str, e: &dyn std::fmt::Display| {
            NavError::Map(format!("the map's recorded {what} is not valid: {e}"))
        };
        let extractor = match p.parameters.get(keys::EXTRACTOR) {
            Some(v) => serde_json::from_value::<Extractor>(v.clone())
                .map_err(|e| bad("feature extractor", &e))?,
            None => {
                let kind: DetectorKind = p.detector.parse().map_err(|_| {
                    NavError::Map(format!(
                        "the map was built with the detector '{}', which this program does not have",
                        p.detector
                    ))
                })?;
                Extractor::new(kind)
            }
        };
        let dataset = p.parameters.get(keys::DATASET);
        let geometry = match dataset.and_then(|d| d.get("geometry")) {
            None => None,
            Some(g) => {
                let g: ImageGeometry =
                    serde_json::from_value(g.clone()).map_err(|e| bad("image geometry", &e))?;
                g.validate().map_err(|e| bad("image geometry", &e))?;
                Some(g)
            }
        };
        let camera_height = match p.parameters.get(keys::CAMERA_HEIGHT) {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => match v.as_f64() {
                Some(h) if h.is_finite() && h > 0.0 => Some(h),
                _ => return Err(bad("camera height", &v)),
            },
        };
        let source = dataset
            .and_then(|d| d.get("source"))
            .and_then(|s| s.as_str())
            .map(str::to_string);
        Ok(Self {
            extractor: Extractor {
                descriptors: true,
                ..extractor
            },
            geometry,
            camera_height,
            source,
        })
    }

    /// The name of the rendered world the map's images came from, when the
    /// data set says so (`cataglyph render grid` writes "rendered world
    /// 'NAME' ...").
    pub fn rendered_world(&self) -> Option<&str> {
        let rest = self.source.as_deref()?.strip_prefix("rendered world '")?;
        rest.split('\'').next().filter(|n| !n.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_recorded_camera_reads_back() {
        let ex = Extractor::new(DetectorKind::Mser);
        let geometry = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
        let p = Provenance::new(
            "mser",
            json!({
                keys::EXTRACTOR: ex,
                keys::DATASET: {"geometry": geometry, "source": "rendered world 'robot-lab' at 4 x 9"},
                keys::CAMERA_HEIGHT: 1.0,
            }),
        );
        let c = MapCamera::of(&p).unwrap();
        assert_eq!(c.extractor, ex);
        assert_eq!(c.geometry, Some(geometry));
        assert_eq!(c.camera_height, Some(1.0));
        assert_eq!(c.rendered_world(), Some("robot-lab"));
    }

    #[test]
    fn bare_and_bad_provenance() {
        let c = MapCamera::of(&Provenance::new("dog", serde_json::Value::Null)).unwrap();
        assert_eq!(c.extractor.detector.kind, DetectorKind::Dog);
        assert!(c.geometry.is_none() && c.rendered_world().is_none());
        for p in [
            Provenance::new("sift-9000", json!({})),
            Provenance::new("mser", json!({keys::EXTRACTOR: 3})),
            Provenance::new("mser", json!({keys::DATASET: {"geometry": {"kind": "?"}}})),
            Provenance::new("mser", json!({keys::CAMERA_HEIGHT: -1.0})),
        ] {
            let e = MapCamera::of(&p).unwrap_err().to_string();
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
