//! What a map holds, record by record: how it was made, its places (to add,
//! and as loaded), the edges of the place graph and the stored vocabulary.

use cataglyph_core::{Feature, PlaceId, Pose2, Signature, Strip};
use serde::{Deserialize, Serialize};

/// How a map was made: the feature detector and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The detector's name (`mser`, `dog`, ...).
    pub detector: String,
    /// Its parameters and anything else worth keeping, as JSON.
    pub parameters: serde_json::Value,
}

impl Provenance {
    /// A provenance record.
    pub fn new(detector: impl Into<String>, parameters: serde_json::Value) -> Self {
        Self {
            detector: detector.into(),
            parameters,
        }
    }
}

/// A place to add to a map.
#[derive(Debug, Clone, PartialEq)]
pub struct NewPlace {
    /// Unique, non-empty name (for a data set: the image file without extension).
    pub name: String,
    /// Where the place is, if known (from the data set).
    pub pose: Option<Pose2>,
    /// Compass heading of the panorama, radians, if known.
    pub compass: Option<f64>,
    /// The image the signature came from, if any.
    pub image: Option<String>,
    /// The signature: the panorama's features.
    pub features: Vec<Feature>,
    /// The panorama's compact appearance, for the image-difference compass.
    pub strip: Option<Strip>,
    /// Where the place truly is, when it was recorded in a simulation whose
    /// `pose` is odometry's (for evaluation and plots; the loop never
    /// reads it).
    pub truth: Option<Pose2>,
}

impl NewPlace {
    /// A place with a name and features only.
    pub fn new(name: impl Into<String>, features: Vec<Feature>) -> Self {
        Self {
            name: name.into(),
            pose: None,
            compass: None,
            image: None,
            features,
            strip: None,
            truth: None,
        }
    }

    /// The same place with a pose.
    pub fn with_pose(mut self, pose: Pose2) -> Self {
        self.pose = Some(pose);
        self
    }

    /// The same place with a compass heading (radians).
    pub fn with_compass(mut self, compass: f64) -> Self {
        self.compass = Some(compass);
        self
    }

    /// The same place with its panorama's strip.
    pub fn with_strip(mut self, strip: Strip) -> Self {
        self.strip = Some(strip);
        self
    }

    /// The same place with its true pose (a simulated recording).
    pub fn with_truth(mut self, truth: Pose2) -> Self {
        self.truth = Some(truth);
        self
    }

    /// The same place with an image reference.
    pub fn with_image(mut self, image: impl Into<String>) -> Self {
        self.image = Some(image.into());
        self
    }
}

/// A place of a loaded map.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    /// Its id in the map.
    pub id: PlaceId,
    /// Its name.
    pub name: String,
    /// Its pose, if known.
    pub pose: Option<Pose2>,
    /// Compass heading of its panorama, radians, if known.
    pub compass: Option<f64>,
    /// The image its signature came from, if any.
    pub image: Option<String>,
    /// Its signature's features.
    pub features: Vec<Feature>,
    /// Its panorama's compact appearance; `None` in maps made before strips
    /// were stored (schema version 1) and for places built without one.
    pub strip: Option<Strip>,
    /// Its true pose, for a place recorded in a simulation (see
    /// [`NewPlace::truth`]).
    pub truth: Option<Pose2>,
    /// For each feature, whether it is stable (seen again from a neighbour
    /// when the map was built); `None` for a map built before features were
    /// marked.
    pub stable: Option<Vec<bool>>,
}

impl Place {
    /// The place's signature, for localisation.
    pub fn signature(&self) -> Signature {
        Signature::new(self.id, self.name.clone(), self.features.clone())
    }
}

/// An edge of the place graph (undirected; `a < b`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// One place.
    pub a: PlaceId,
    /// The other place.
    pub b: PlaceId,
    /// Length or cost of the edge (metres where poses are known), if any.
    pub weight: Option<f64>,
}

/// A visual vocabulary as the map stores it: its format tag, word count, and
/// the bytes of that format (the localiser defines and decodes them).
#[derive(Debug, Clone, PartialEq)]
pub struct StoredVocabulary {
    /// Which byte format `data` is in.
    pub format: String,
    /// Number of words.
    pub words: u64,
    /// The encoded vocabulary.
    pub data: Vec<u8>,
}
