//! The map as the loop uses it: each place's homing snapshot, the recogniser
//! over all signatures, and the planner over the place graph.

use std::collections::HashMap;

use cataglyph_core::{Bearing, Feature, PlaceId, Pose2, Strip};
use cataglyph_homing::{
    matched_home_vector, scale_home_vector, ElevationBand, HomeVector, ScaledPair, Snapshot,
};
use cataglyph_localize::vocabulary::{Vocabulary, FORMAT};
use cataglyph_localize::{LandmarkPair, LandmarkSource, PlaceRecognizer, RecognizerConfig};
use cataglyph_map::Map;
use cataglyph_planner::Planner;

use crate::{MapProblem, NavError};

/// A recogniser over every signature of `map`, shortlisting with the map's
/// vocabulary when it has one in the format this build reads (another format
/// is skipped with a warning: every place is then verified).
pub fn recognizer(map: &Map, config: RecognizerConfig) -> Result<PlaceRecognizer, NavError> {
    let recognizer = PlaceRecognizer::new(map.signatures(), config)?;
    match map.vocabulary() {
        Some(v) if v.format == FORMAT => {
            Ok(recognizer.with_vocabulary(Vocabulary::from_bytes(&v.data)?)?)
        }
        Some(v) => {
            tracing::warn!(
                map = %map.path().display(),
                format = %v.format,
                "vocabulary format unknown; verifying every place"
            );
            Ok(recognizer)
        }
        None => Ok(recognizer),
    }
}

/// One place of the map, as a homing target.
#[derive(Debug, Clone, PartialEq)]
pub struct NavPlace {
    /// Its id in the map.
    pub id: PlaceId,
    /// Its name.
    pub name: String,
    /// Where it is, when the map knows (for plots and the simulation's truth).
    pub pose: Option<Pose2>,
    /// The compass heading its panorama was taken at, radians.
    pub compass: f64,
    /// Its features' bearings (the ALV snapshot before band selection).
    pub bearings: Vec<Bearing>,
    /// Its panorama's strip, for the image-difference compass (maps made
    /// before strips were stored have none).
    pub strip: Option<Strip>,
}

/// A map ready to navigate: places, recogniser, planner.
pub struct NavMap {
    places: Vec<NavPlace>,
    index: HashMap<PlaceId, usize>,
    recognizer: PlaceRecognizer,
    planner: Planner,
}

impl NavMap {
    /// The navigable form of `map`, localising with `config` (and the map's
    /// vocabulary, when it has one). Every place needs a compass heading: ALV
    /// homing aligns the snapshots by it.
    pub fn new(map: &Map, config: RecognizerConfig) -> Result<Self, NavError> {
        let mut places = Vec::with_capacity(map.places().len());
        for p in map.places() {
            let compass = p.compass.ok_or_else(|| MapProblem::NoCompass {
                id: p.id,
                name: p.name.clone(),
            })?;
            places.push(NavPlace {
                id: p.id,
                name: p.name.clone(),
                pose: p.pose,
                compass,
                bearings: p.features.iter().map(|f| f.bearing).collect(),
                strip: p.strip.clone(),
            });
        }
        let recognizer = recognizer(map, config)?;
        let planner = map.place_graph()?;
        let index = places.iter().enumerate().map(|(i, p)| (p.id, i)).collect();
        Ok(Self {
            places,
            index,
            recognizer,
            planner,
        })
    }

    /// Every place, in the map's order.
    pub fn places(&self) -> &[NavPlace] {
        &self.places
    }

    /// The place with this id.
    pub fn place(&self, id: PlaceId) -> Option<&NavPlace> {
        self.index.get(&id).map(|&i| &self.places[i])
    }

    /// The place with this name.
    pub fn place_named(&self, name: &str) -> Option<&NavPlace> {
        self.places.iter().find(|p| p.name == name)
    }

    /// A place given as its name or as `#ID`; a clear error otherwise.
    pub fn resolve(&self, spec: &str) -> Result<&NavPlace, NavError> {
        let found = match spec.strip_prefix('#') {
            Some(id) => id.parse().ok().and_then(|id| self.place(id)),
            None => self.place_named(spec),
        };
        found.ok_or_else(|| MapProblem::UnknownPlace(spec.to_string()).into())
    }

    /// The recogniser over every signature.
    pub fn recognizer(&self) -> &PlaceRecognizer {
        &self.recognizer
    }

    /// The planner over the place graph.
    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// The places joined to `id` by an edge, ascending (the planner's graph).
    pub fn neighbours(&self, id: PlaceId) -> Vec<PlaceId> {
        self.planner.neighbours(id)
    }

    /// The landmarks that `features` (a live panorama, with descriptors)
    /// share with the place `to` by `source`, those in `band` on both sides;
    /// empty for an unknown place or a panorama without descriptors.
    pub fn shared_landmarks(
        &self,
        features: &[Feature],
        to: PlaceId,
        band: ElevationBand,
        source: LandmarkSource,
    ) -> Result<Vec<LandmarkPair>, NavError> {
        let mut pairs = self.recognizer.shared_landmarks(features, to, source)?;
        pairs.retain(|p| in_band(p, band));
        Ok(pairs)
    }
}

/// Whether both bearings of a shared landmark lie in `band`.
pub fn in_band(pair: &LandmarkPair, band: ElevationBand) -> bool {
    band.contains(&pair.query) && band.contains(&pair.place)
}

/// The ALV home vector over shared landmarks
/// ([`cataglyph_homing::matched_home_vector`]), in the compass frame, the
/// current view taken at compass heading `here` and the home view at
/// `home`; `None` without a landmark.
pub fn matched_vector(pairs: &[LandmarkPair], here: f64, home: f64) -> Option<HomeVector> {
    let (now, then): (Vec<Bearing>, Vec<Bearing>) =
        pairs.iter().map(|p| (p.query, p.place)).unzip();
    let index: Vec<(usize, usize)> = (0..now.len()).map(|i| (i, i)).collect();
    matched_home_vector(
        &Snapshot::new(now, here),
        &Snapshot::new(then, home),
        &index,
    )
    .ok()
}

/// The scale-space home vector over shared landmarks
/// ([`cataglyph_homing::scale_home_vector`]), turned into the compass frame
/// by the current view's heading `here` (the direction itself needs no
/// compass); `None` without a landmark that has a size.
pub fn scale_vector(pairs: &[LandmarkPair], here: f64) -> Option<HomeVector> {
    let scaled: Vec<ScaledPair> = pairs
        .iter()
        .map(|p| ScaledPair {
            bearing: p.query,
            current_scale: p.query_scale,
            home_scale: p.place_scale,
        })
        .collect();
    scale_home_vector(&scaled).ok().map(|v| v.rotated(here))
}
