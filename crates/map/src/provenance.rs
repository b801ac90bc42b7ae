//! How a place-signature map was made, typed: what `cataglyph map build`
//! records in a map's provenance parameters, written and read as one type.

use cataglyph_core::dataset::DatasetInfo;
use cataglyph_core::{Duplicates, StripSpec};
use serde::{Deserialize, Serialize};

use crate::Provenance;

/// The rule that dropped features reported twice (nearly the same bearing and
/// size: MSER's nested families).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DuplicatesRecord {
    /// Two features closer than this in bearing, degrees, may be one.
    pub angle_deg: f64,
    /// ... when their sizes differ by less than this ratio.
    pub scale_ratio: f64,
}

impl From<Duplicates> for DuplicatesRecord {
    fn from(d: Duplicates) -> Self {
        Self {
            angle_deg: d.angle.to_degrees(),
            scale_ratio: d.scale_ratio,
        }
    }
}

impl DuplicatesRecord {
    /// The rule the record describes; `None` for a record that cannot be one
    /// (an angle or a ratio that is not finite, a negative angle, a ratio
    /// below one).
    pub fn rule(&self) -> Option<Duplicates> {
        let ok = self.angle_deg.is_finite()
            && self.angle_deg >= 0.0
            && self.scale_ratio.is_finite()
            && self.scale_ratio >= 1.0;
        ok.then(|| Duplicates {
            angle: self.angle_deg.to_radians(),
            scale_ratio: self.scale_ratio,
        })
    }
}

/// How the visual vocabulary was trained.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct VocabularyRecord {
    /// Children per node.
    pub branching: usize,
    /// Levels below the root.
    pub depth: usize,
    /// The serialised vocabulary's format.
    pub format: String,
    /// k-means iterations per node.
    pub iterations: usize,
    /// Descriptors trained on at most.
    pub max_training: usize,
    /// The k-means seed.
    pub seed: u64,
}

/// How a map was made: the typed content of its provenance parameters.
///
/// Every field may be absent: a map made before a field existed reads with it
/// `None` (a map built by `map build` records them all, `null` where there is
/// nothing to say). Fields stored that this type does not know are ignored.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MapProvenance {
    /// The camera's height above the floor, metres, when every image of the
    /// data set shares one.
    pub camera_height: Option<f64>,
    /// The data set's `dataset.json`: the image geometry of the panoramas and
    /// where they came from (for a rendered data set, its world).
    pub dataset: Option<DatasetInfo>,
    /// The duplicate rule applied (`None`: every feature was kept).
    pub duplicates: Option<DuplicatesRecord>,
    /// How places were joined: `grid`, `knn:K`, `radius:M` or `none`.
    pub edges: Option<String>,
    /// The feature extractor (detector, parameters, seam, descriptors) as the
    /// features crate writes it.
    pub extractor: Option<serde_json::Value>,
    /// At most this many features were kept per place.
    pub max_features: Option<u32>,
    /// The shape of the places' strips (the image-difference compass); `None`
    /// in maps made before strips were stored.
    pub strip: Option<StripSpec>,
    /// How the vocabulary was trained.
    pub vocabulary: Option<VocabularyRecord>,
}

impl MapProvenance {
    /// The record to store for a map whose features came from `detector`.
    /// The parameters are written with their keys in order, so the same
    /// provenance always gives the same bytes.
    pub fn to_record(&self, detector: &str) -> Provenance {
        // A struct of plain fields always converts.
        let parameters = serde_json::to_value(self).unwrap_or(serde_json::Value::Null);
        Provenance::new(detector, parameters)
    }

    /// The typed provenance of a stored record; an error that says what is
    /// wrong when a recorded field does not parse.
    pub fn of(record: &Provenance) -> Result<Self, String> {
        if record.parameters.is_null() {
            return Ok(Self::default());
        }
        serde_json::from_value(record.parameters.clone()).map_err(|e| e.to_string())
    }

    /// The name of the rendered world the map's images came from, if they were
    /// rendered.
    pub fn rendered_world(&self) -> Option<&str> {
        self.dataset.as_ref()?.source.as_ref()?.world()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_core::dataset::ImageSource;
    use cataglyph_core::geometry::{Columns, ImageGeometry};

    fn geometry() -> ImageGeometry {
        ImageGeometry::Cylindrical {
            width: 360,
            rows: 90,
            focal: 45.0,
            horizon_row: 44.5,
            columns: Columns::Clockwise,
        }
    }

    #[test]
    fn it_round_trips_and_reads_the_world() {
        let p = MapProvenance {
            camera_height: Some(1.0),
            dataset: Some(DatasetInfo {
                geometry: geometry(),
                source: Some(ImageSource::rendered("robot-lab")),
            }),
            duplicates: Some(DuplicatesRecord {
                angle_deg: 0.5,
                scale_ratio: 1.2,
            }),
            edges: Some("grid".into()),
            extractor: Some(serde_json::json!({"detector": "mser"})),
            max_features: None,
            strip: Some(cataglyph_core::StripSpec::default()),
            vocabulary: None,
        };
        let record = p.to_record("mser");
        assert_eq!(record.detector, "mser");
        assert_eq!(MapProvenance::of(&record).unwrap(), p);
        assert_eq!(p.rendered_world(), Some("robot-lab"));
        // Absent values are written as null, in key order.
        let text = record.parameters.to_string();
        assert!(
            text.starts_with(r#"{"camera_height":1.0,"dataset":"#),
            "{text}"
        );
        assert!(text.contains(r#""max_features":null"#), "{text}");
    }

    #[test]
    fn old_and_foreign_parameters_still_read() {
        // A map from before the typed provenance: the world only in the
        // source's words, other keys unknown here.
        let record = Provenance::new(
            "mser",
            serde_json::json!({
                "dataset": {"geometry": geometry(), "source": "rendered world 'square-room' at 5 x 4"},
                "min_area": 60,
            }),
        );
        let p = MapProvenance::of(&record).unwrap();
        assert_eq!(p.rendered_world(), Some("square-room"));
        assert!(p.extractor.is_none() && p.camera_height.is_none());
        // Parameters of another tool entirely.
        let p =
            MapProvenance::of(&Provenance::new("dog", serde_json::json!({"delta": 5}))).unwrap();
        assert_eq!(p, MapProvenance::default());
        // A recorded field of the wrong type says so.
        let bad = Provenance::new("mser", serde_json::json!({"camera_height": "tall"}));
        assert!(MapProvenance::of(&bad).unwrap_err().contains("tall"));
    }
}
