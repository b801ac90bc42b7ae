//! What a map says to people and other tools: the summary of `cataglyph map
//! info` and the JSON of `cataglyph map export`. Angles are degrees here (files
//! people read), radians inside the code.

use std::io::Write;

use cataglyph_core::{PlaceId, StripSpec};
use serde::Serialize;

use crate::schema::SCHEMA_VERSION;
use crate::{Edge, Map, MapError, Provenance};

/// Tag of the JSON export, with [`SCHEMA_VERSION`] beside it.
pub const EXPORT_FORMAT: &str = "cataglyph-map";

/// The facts of a map at a glance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapSummary {
    /// Schema version of the file.
    pub schema_version: u32,
    /// How it was made.
    pub provenance: Provenance,
    /// Number of places.
    pub places: usize,
    /// Places with a known pose.
    pub places_with_pose: usize,
    /// Places with a stored strip (for the image-difference compass).
    pub places_with_strip: usize,
    /// Number of features over all places.
    pub features: usize,
    /// Features with a descriptor.
    pub described_features: usize,
    /// Length of the descriptors, if any.
    pub descriptor_length: Option<usize>,
    /// Number of edges of the place graph.
    pub edges: usize,
    /// Words of the stored vocabulary, if any.
    pub vocabulary_words: Option<u64>,
    /// Features marked stable (seen again from a neighbour), `None` for a
    /// map without stability marks.
    pub stable_features: Option<usize>,
    /// Whether the map stores a stability model (`--homing alv-stable`
    /// needs it).
    pub stability_model: bool,
    /// Bounding box of the known poses: `[min x, min y, max x, max y]`, metres.
    pub extent: Option<[f64; 4]>,
}

impl MapSummary {
    /// The summary of a map.
    pub fn of(map: &Map) -> Self {
        let features = map.places().iter().flat_map(|p| &p.features);
        let poses: Vec<_> = map.places().iter().filter_map(|p| p.pose).collect();
        let extent = (!poses.is_empty()).then(|| {
            poses.iter().fold(
                [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ],
                |b, p| [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)],
            )
        });
        Self {
            schema_version: map.schema_version(),
            provenance: map.provenance().clone(),
            places: map.places().len(),
            places_with_pose: poses.len(),
            places_with_strip: map.places().iter().filter(|p| p.strip.is_some()).count(),
            features: features.clone().count(),
            described_features: features.clone().filter(|f| f.descriptor.is_some()).count(),
            descriptor_length: features
                .clone()
                .find_map(|f| f.descriptor.as_ref().map(|d| d.0.len())),
            edges: map.edges().len(),
            vocabulary_words: map.vocabulary().map(|v| v.words),
            stable_features: map.places().iter().any(|p| p.stable.is_some()).then(|| {
                map.places()
                    .iter()
                    .filter_map(|p| p.stable.as_ref())
                    .flatten()
                    .filter(|&&m| m)
                    .count()
            }),
            stability_model: map.stability_model().is_some(),
            extent,
        }
    }

    /// The summary as lines for people.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| s.push_str(&format!("{k:<20} {v}\n"));
        line("schema version", self.schema_version.to_string());
        line("detector", self.provenance.detector.clone());
        line("parameters", self.provenance.parameters.to_string());
        line(
            "places",
            format!(
                "{} ({} with a pose, {} with a strip)",
                self.places, self.places_with_pose, self.places_with_strip
            ),
        );
        line(
            "features",
            format!(
                "{} ({} with a descriptor)",
                self.features, self.described_features
            ),
        );
        line(
            "descriptor length",
            self.descriptor_length.map_or("-".into(), |d| d.to_string()),
        );
        line("edges", self.edges.to_string());
        line(
            "vocabulary",
            self.vocabulary_words
                .map_or("none".into(), |w| format!("{w} words")),
        );
        line(
            "stability",
            match (self.stable_features, self.stability_model) {
                (Some(n), true) => format!("{n} features marked stable, with a model"),
                (Some(n), false) => format!("{n} features marked stable, no model"),
                (None, _) => "none (built before stability marks; alv-stable needs them)".into(),
            },
        );
        line(
            "extent",
            self.extent.map_or("-".into(), |e| {
                format!(
                    "x {:.3} .. {:.3} m, y {:.3} .. {:.3} m",
                    e[0], e[2], e[1], e[3]
                )
            }),
        );
        s
    }
}

#[derive(Serialize)]
struct ExportPose {
    x: f64,
    y: f64,
    heading_deg: f64,
}

impl From<cataglyph_core::Pose2> for ExportPose {
    fn from(q: cataglyph_core::Pose2) -> Self {
        Self {
            x: q.x,
            y: q.y,
            heading_deg: q.heading.to_degrees(),
        }
    }
}

#[derive(Serialize)]
struct ExportFeature<'a> {
    azimuth_deg: f64,
    elevation_deg: f64,
    scale_deg: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    descriptor: Option<&'a [f32]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    contrast: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    response: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stable: Option<bool>,
}

#[derive(Serialize)]
struct ExportPlace<'a> {
    id: PlaceId,
    name: &'a str,
    pose: Option<ExportPose>,
    compass_deg: Option<f64>,
    image: Option<&'a str>,
    features: Vec<ExportFeature<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    strip: Option<ExportStrip>,
    #[serde(skip_serializing_if = "Option::is_none")]
    truth: Option<ExportPose>,
}

#[derive(Serialize)]
struct ExportStrip {
    #[serde(flatten)]
    spec: StripSpec,
    /// Row by row, grey levels, `null` where the panorama has no value.
    cells: Vec<Option<f32>>,
}

#[derive(Serialize)]
struct ExportVocabulary<'a> {
    format: &'a str,
    words: u64,
    bytes: usize,
}

#[derive(Serialize)]
struct Export<'a> {
    format: &'static str,
    schema_version: u32,
    provenance: &'a Provenance,
    places: Vec<ExportPlace<'a>>,
    edges: &'a [Edge],
    vocabulary: Option<ExportVocabulary<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    stability_model: Option<&'a cataglyph_core::stability::StabilityModel>,
}

/// Writes the map as JSON: `format`, `schema_version`, `provenance`, `places`
/// (id, name, pose with `heading_deg`, `compass_deg`, image, features with
/// `azimuth_deg`, `elevation_deg`, `scale_deg` and the descriptor values,
/// the feature's `contrast`, `response` and `stable` mark where the map has
/// them, the strip when there is one: its shape and cells, `null` for no
/// value), `edges`, the vocabulary's format, word count and size in bytes
/// (its binary content stays in the map) and the `stability_model`, if any.
pub fn write_json(map: &Map, out: impl Write) -> Result<(), MapError> {
    let places = map
        .places()
        .iter()
        .map(|p| ExportPlace {
            id: p.id,
            name: &p.name,
            pose: p.pose.map(ExportPose::from),
            compass_deg: p.compass.map(f64::to_degrees),
            truth: p.truth.map(ExportPose::from),
            image: p.image.as_deref(),
            features: p
                .features
                .iter()
                .enumerate()
                .map(|(i, f)| ExportFeature {
                    azimuth_deg: f.bearing.azimuth.to_degrees(),
                    elevation_deg: f.bearing.elevation.to_degrees(),
                    scale_deg: f.scale.to_degrees(),
                    descriptor: f.descriptor.as_ref().map(|d| d.0.as_slice()),
                    contrast: f.strength.map(|s| s.contrast),
                    response: f.strength.map(|s| s.response),
                    stable: p.stable.as_ref().and_then(|m| m.get(i).copied()),
                })
                .collect(),
            strip: p.strip.as_ref().map(|s| ExportStrip {
                spec: s.spec(),
                cells: s
                    .cells()
                    .iter()
                    .map(|&v| (!v.is_nan()).then_some(v))
                    .collect(),
            }),
        })
        .collect();
    let export = Export {
        format: EXPORT_FORMAT,
        schema_version: SCHEMA_VERSION,
        provenance: map.provenance(),
        places,
        edges: map.edges(),
        vocabulary: map.vocabulary().map(|v| ExportVocabulary {
            format: &v.format,
            words: v.words,
            bytes: v.data.len(),
        }),
        stability_model: map.stability_model(),
    };
    serde_json::to_writer_pretty(out, &export)?;
    Ok(())
}
