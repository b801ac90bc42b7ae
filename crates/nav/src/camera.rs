//! How a map's panoramas were taken, as `cataglyph map build` records it in
//! the map's provenance: the feature extractor, the data set's image geometry
//! and the camera's height. A robot navigating the map takes its panoramas
//! the same way, or its features will not match the signatures, and keeps
//! the features that the signatures kept (the map's duplicates rule and
//! feature limit: [`Selection`]), so that a live snapshot and a place's are
//! the same kind of feature set.

use cataglyph_core::dataset::ImageSource;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::StripSpec;
use cataglyph_features::{DetectorKind, Extractor, Selection};
use cataglyph_map::{MapProvenance, Provenance};

use crate::{MapProblem, NavError};

/// The camera and features of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapCamera {
    /// The extractor the signatures came from (descriptors on), with the
    /// map's selection.
    pub extractor: Extractor,
    /// The image geometry of the map's panoramas, when recorded.
    pub geometry: Option<ImageGeometry>,
    /// The camera's height, metres, when recorded.
    pub camera_height: Option<f64>,
    /// Where the map's images came from (the data set's `source`), when recorded.
    pub source: Option<ImageSource>,
    /// The shape of the places' strips, when the map stores strips: live
    /// panoramas make theirs the same way for the image-difference compass.
    pub strip: Option<StripSpec>,
}

impl MapCamera {
    /// Reads the provenance ([`MapProvenance`]). A map without a recorded
    /// extractor gets the recorded detector with its default parameters; an
    /// unknown detector or a recorded value that does not parse is an error.
    pub fn of(p: &Provenance) -> Result<Self, NavError> {
        let bad = |what: &'static str, e: &dyn std::fmt::Display| MapProblem::BadRecord {
            what,
            message: e.to_string(),
        };
        let made = MapProvenance::of(p).map_err(|e| bad("provenance", &e))?;
        let extractor = match made.extractor {
            Some(v) => {
                serde_json::from_value::<Extractor>(v).map_err(|e| bad("feature extractor", &e))?
            }
            None => {
                let kind: DetectorKind = p
                    .detector
                    .parse()
                    .map_err(|_| MapProblem::UnknownDetector(p.detector.clone()))?;
                Extractor::new(kind)
            }
        };
        let (geometry, source) = match made.dataset {
            None => (None, None),
            Some(d) => {
                d.geometry
                    .validate()
                    .map_err(|e| bad("image geometry", &e))?;
                (Some(d.geometry), d.source)
            }
        };
        // The live panoramas keep the features that the signatures kept.
        let duplicates = match made.duplicates {
            None => None,
            Some(r) => Some(
                r.rule()
                    .ok_or_else(|| bad("duplicates rule", &format!("{r:?}")))?,
            ),
        };
        let selection = Selection {
            duplicates,
            max_features: made.max_features,
        };
        if let Some(spec) = &made.strip {
            spec.validate().map_err(|e| bad("strip", &e))?;
        }
        let camera_height = match made.camera_height {
            None => None,
            Some(h) if h.is_finite() && h > 0.0 => Some(h),
            Some(h) => return Err(bad("camera height", &h).into()),
        };
        Ok(Self {
            extractor: Extractor {
                descriptors: true,
                selection,
                ..extractor
            },
            geometry,
            camera_height,
            source,
            strip: made.strip,
        })
    }

    /// The name of the rendered world the map's images came from, when they
    /// were rendered.
    pub fn rendered_world(&self) -> Option<&str> {
        self.source.as_ref()?.world()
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
                "extractor": ex,
                "dataset": {"geometry": geometry, "source": "rendered world 'robot-lab' at 4 x 9"},
                "camera_height": 1.0,
            }),
        );
        let c = MapCamera::of(&p).unwrap();
        assert_eq!(c.extractor, ex);
        assert_eq!(c.extractor.selection, Selection::default());
        assert_eq!(c.geometry, Some(geometry));
        assert_eq!(c.camera_height, Some(1.0));
        assert_eq!(c.rendered_world(), Some("robot-lab"));
    }

    #[test]
    fn the_recorded_selection_shapes_the_live_features() {
        let p = Provenance::new(
            "mser",
            json!({"duplicates": {"angle_deg": 0.2, "scale_ratio": 1.5}, "max_features": 300}),
        );
        let s = MapCamera::of(&p).unwrap().extractor.selection;
        let d = s.duplicates.unwrap();
        assert!((d.angle - 0.2f64.to_radians()).abs() < 1e-15 && d.scale_ratio == 1.5);
        assert_eq!(s.max_features, Some(300));
    }

    #[test]
    fn bare_and_bad_provenance() {
        let c = MapCamera::of(&Provenance::new("dog", serde_json::Value::Null)).unwrap();
        assert_eq!(c.extractor.detector.kind(), DetectorKind::Dog);
        assert!(c.geometry.is_none() && c.rendered_world().is_none());
        for p in [
            Provenance::new("sift-9000", json!({})),
            Provenance::new("mser", json!({"extractor": 3})),
            Provenance::new("mser", json!({"dataset": {"geometry": {"kind": "?"}}})),
            Provenance::new("mser", json!({"camera_height": -1.0})),
            Provenance::new(
                "mser",
                json!({"duplicates": {"angle_deg": -1.0, "scale_ratio": 1.5}}),
            ),
        ] {
            let e = MapCamera::of(&p).unwrap_err().to_string();
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
