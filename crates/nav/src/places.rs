//! The map as the loop uses it: each place's homing snapshot, the recogniser
//! over all signatures, and the planner over the place graph.

use std::collections::HashMap;

use cataglyph_core::stability::StabilityModel;
use cataglyph_core::{Bearing, Feature, PlaceId, Pose2, Strip};
use cataglyph_homing::{
    home_vector, matched_home_vector, scale_home_vector, ElevationBand, HomeVector, ScaledPair,
    Snapshot,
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
    /// The bearings of its features that the map's stability model calls
    /// stable (the stable ALV's snapshot before band selection: the rule
    /// that chooses the live panorama's); `None` in a map without a model.
    pub stable: Option<Vec<Bearing>>,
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
    /// The map's stability model, or why the stable ALV cannot use the map.
    stability: Result<StabilityModel, String>,
}

impl NavMap {
    /// The navigable form of `map`, localising with `config` (and the map's
    /// vocabulary, when it has one). Every place needs a compass heading: ALV
    /// homing aligns the snapshots by it.
    pub fn new(map: &Map, config: RecognizerConfig) -> Result<Self, NavError> {
        let rebuild = "rebuild it with `cataglyph map build` (maps built before stability marks, or without edges, have none)";
        let mut stability = match map.stability_model() {
            None => Err(format!("the map has no stability model; {rebuild}")),
            Some(m) => m.validate().map(|()| m.clone()).map_err(|e| e.to_string()),
        };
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
                stable: match &stability {
                    Ok(model) => match model.stable(&p.features) {
                        Ok(kept) => Some(kept.iter().map(|f| f.bearing).collect()),
                        Err(e) => {
                            stability = Err(format!("place {}: {e}", p.name));
                            None
                        }
                    },
                    Err(_) => None,
                },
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
            stability,
        })
    }

    /// How fast the stable ALV's home vector to the place `id` grows near
    /// it, per metre: the median, over its graph neighbours with a pose, of
    /// the length of the home vector from the neighbour's stable snapshot
    /// to the place's (both in `band`, compass-aligned) over their
    /// distance. The stable ALV's own arrival is a home vector shorter than
    /// this times the arrival radius. `None` without a model, a pose or a
    /// neighbour to measure it by.
    pub fn stable_gradient(&self, id: PlaceId, band: ElevationBand) -> Option<f64> {
        let snapshot = |p: &NavPlace| {
            let bearings = p.stable.as_deref()?;
            Some(Snapshot::new(
                band.select(bearings, |b| b).copied().collect(),
                p.compass,
            ))
        };
        let place = self.place(id)?;
        let (home, at) = (snapshot(place)?, place.pose?);
        let mut rates: Vec<f64> = self
            .neighbours(id)
            .into_iter()
            .filter_map(|n| {
                let n = self.place(n)?;
                let pose = n.pose?;
                let distance = (pose.x - at.x).hypot(pose.y - at.y);
                let v = home_vector(&snapshot(n)?, &home).ok()?;
                (distance > 0.0).then(|| v.magnitude() / distance)
            })
            .collect();
        rates.sort_by(f64::total_cmp);
        rates.get(rates.len() / 2).copied()
    }

    /// The map's stability model (the stable ALV's filter of a live
    /// panorama), or why the map has none that this build can use.
    pub fn stability(&self) -> Result<&StabilityModel, MapProblem> {
        self.stability
            .as_ref()
            .map_err(|why| MapProblem::NoStability(why.clone()))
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
