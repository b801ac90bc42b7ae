//! Place recognition (Section 2.3): match the query panorama's features against
//! every stored signature, keep the matches one essential matrix explains, and
//! rank the places by those verified inliers.
//!
//! Conventions of a [`Hypothesis`]: the first panorama is the query (where the
//! robot is), the second is the map place. `heading` is the place panorama's
//! heading relative to the query's (counter-clockwise; the visual compass: add
//! it to the robot's heading to get the heading the place was recorded with),
//! and `direction` is the azimuth, in the query panorama's frame, of the
//! direction from the robot towards the place.

use std::borrow::Borrow;

use cataglyph_core::{Bearing, Duplicates, Feature, PlaceId, Signature};
use nalgebra::Vector3;

use crate::essential::refine::{refine, Motion};
use crate::essential::{
    Correspondence, EightPoint, PlanarLinear, PlanarTwoPoint, RelativePose, RotationOnly,
};
use crate::matching::{match_descriptors, DescriptorSet, Match, MatchConfig};
use crate::ransac::{ransac, Consensus, Estimator, RansacConfig};
use crate::vocabulary::{InvertedIndex, Vocabulary, VocabularyConfig};
use crate::LocalizeError;

/// Levenberg-Marquardt steps when [`RecognizerConfig::refine`] is on.
const REFINE_ITERATIONS: usize = 10;

/// Which two-view model verifies the matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GeometryModel {
    /// The general essential matrix by the eight-point algorithm: the paper's.
    #[default]
    EightPoint,
    /// Flat-world motion, minimal two-point samples, linear refit.
    PlanarTwoPoint,
    /// Flat-world motion, three-point linear samples.
    PlanarLinear,
}

impl GeometryModel {
    /// Every model, as named on the command line.
    pub const ALL: [GeometryModel; 3] =
        [Self::EightPoint, Self::PlanarTwoPoint, Self::PlanarLinear];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::EightPoint => "eight-point",
            Self::PlanarTwoPoint => "planar",
            Self::PlanarLinear => "planar-linear",
        }
    }
}

impl std::fmt::Display for GeometryModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for GeometryModel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("geometry model '{s}': expected eight-point, planar or planar-linear")
            })
    }
}

/// Settings of the [`PlaceRecognizer`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecognizerConfig {
    /// Descriptor matching.
    pub matching: MatchConfig,
    /// The geometric model of the verification.
    pub model: GeometryModel,
    /// The consensus loop (its seed is mixed with each place's id).
    pub ransac: RansacConfig,
    /// A place needs at least this many verified inliers to be a hypothesis.
    pub min_inliers: usize,
    /// With a vocabulary: verify only the `k` places it scores best. `None`
    /// verifies every place.
    pub shortlist: Option<usize>,
    /// The result is ambiguous when the second hypothesis has at least this
    /// fraction of the first one's inliers.
    pub ambiguity_ratio: f64,
    /// Refine each hypothesis's pose on its inliers by Levenberg-Marquardt on
    /// the angular error ([`crate::essential::refine`]); `false` keeps the
    /// paper's linear refit.
    pub refine: bool,
    /// Also fit a rotation alone ([`crate::essential::rotation`]) and take it
    /// when it explains at least as many matches as the two-view model: a
    /// query taken at the place itself, where the essential matrix is
    /// undefined and the solvers refuse every sample. `false` is the paper's
    /// method, which then finds no model for such a place.
    pub rotation_check: bool,
    /// Keep one feature of each group of duplicates, in the map and in the
    /// query ([`Duplicates`]); `None` (the paper) keeps them all.
    pub duplicates: Option<Duplicates>,
}

impl RecognizerConfig {
    /// The paper's method as it stands: every place matched, the eight-point
    /// algorithm in plain RANSAC, no refinement.
    pub fn paper() -> Self {
        Self {
            model: GeometryModel::EightPoint,
            ransac: RansacConfig::paper(),
            shortlist: None,
            refine: false,
            rotation_check: false,
            duplicates: None,
            ..Self::default()
        }
    }
}

impl Default for RecognizerConfig {
    fn default() -> Self {
        Self {
            matching: MatchConfig::default(),
            model: GeometryModel::default(),
            ransac: RansacConfig::default(),
            min_inliers: 12,
            shortlist: Some(20),
            ambiguity_ratio: 0.8,
            refine: true,
            rotation_check: true,
            duplicates: Some(Duplicates::default()),
        }
    }
}

/// One candidate place for the query panorama.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// The place's id in the map.
    pub place: PlaceId,
    /// The place's name.
    pub name: String,
    /// Descriptor matches before verification.
    pub matches: usize,
    /// Matches that the verified two-view geometry explains.
    pub inliers: usize,
    /// `inliers` over the sum of all hypotheses' inliers.
    pub probability: f64,
    /// Heading of the place's panorama relative to the query's, radians,
    /// counter-clockwise, in `(-pi, pi]`.
    pub heading: f64,
    /// Azimuth of the direction towards the place in the query's frame,
    /// radians, in `(-pi, pi]`.
    pub direction: f64,
    /// Median parallax of the inliers, radians: the angle between a feature's
    /// bearing from the place and its bearing from the query turned into the
    /// place's frame. Near zero (below about a degree) the robot stands at the
    /// place: `heading` holds but `direction` is undefined.
    pub parallax: f64,
    /// The parallax that a fifth of the inliers exceed, radians: that of the
    /// landmarks nearest the robot, which show the most. At the place it is
    /// noise like the median; a far place whose repeating texture matches
    /// without parallax keeps the true landmarks' parallax here.
    pub parallax_upper: f64,
    /// Which sides of the place the inliers come from ([`Coverage`]).
    pub coverage: Coverage,
    /// The full relative pose (query = first panorama, place = second).
    pub pose: RelativePose,
    /// The matches the verified geometry explains (its inliers), as the
    /// landmarks the two views share.
    pub landmarks: Vec<LandmarkPair>,
}

/// Azimuth sectors of a place's panorama that [`Coverage`] counts.
pub const SECTORS: usize = 8;

/// Which sides of a place a hypothesis's inliers come from: of the
/// [`SECTORS`] equal azimuth sectors of the place's panorama, those that hold
/// a share of its features (at least half an even share, and three), and of
/// those the ones with at least one inlier. At the place every textured side
/// is matched; a match of repeating texture (a floor's tiles, a facade) fills
/// only the sides where that texture is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Coverage {
    /// Sectors that hold a share of the place's features.
    pub textured: u8,
    /// Textured sectors with at least one inlier.
    pub matched: u8,
}

impl Coverage {
    /// Textured sectors without an inlier.
    pub fn unmatched(&self) -> u8 {
        self.textured - self.matched
    }
}

/// The sector of a unit bearing (azimuth counter-clockwise from x).
fn sector(v: &Vector3<f64>) -> usize {
    let azimuth = v.y.atan2(v.x).rem_euclid(std::f64::consts::TAU);
    ((azimuth / std::f64::consts::TAU * SECTORS as f64) as usize).min(SECTORS - 1)
}

/// The sectors of `bearings` that hold a share of them (see [`Coverage`]).
fn textured_sectors(bearings: &[Vector3<f64>]) -> [bool; SECTORS] {
    let mut counts = [0usize; SECTORS];
    for v in bearings {
        counts[sector(v)] += 1;
    }
    let share = (bearings.len() / (2 * SECTORS)).max(3);
    counts.map(|c| c >= share)
}

/// The ranked hypotheses for one query.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Localization {
    /// Places with enough verified inliers, most inliers first (ties by id).
    pub hypotheses: Vec<Hypothesis>,
    /// Whether the best two are too close to tell apart.
    pub ambiguous: bool,
}

impl Localization {
    /// The best hypothesis, if any place was verified.
    pub fn best(&self) -> Option<&Hypothesis> {
        self.hypotheses.first()
    }
}

struct Place {
    id: PlaceId,
    name: String,
    descriptors: DescriptorSet,
    /// Unit bearing of each descriptor's feature.
    bearings: Vec<Vector3<f64>>,
    /// Angular size of each descriptor's feature, radians.
    scales: Vec<f64>,
    /// The sectors that hold a share of its features ([`Coverage`]).
    textured: [bool; SECTORS],
}

/// A landmark that two views share: a feature of the query and the place's
/// feature whose descriptor it matches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkPair {
    /// Its bearing in the query's frame.
    pub query: Bearing,
    /// Its bearing in the place's frame.
    pub place: Bearing,
    /// Its angular size in the query, radians (0 where unknown).
    pub query_scale: f64,
    /// Its angular size at the place, radians (0 where unknown).
    pub place_scale: f64,
}

/// Localises a panorama against the signatures of a map.
pub struct PlaceRecognizer {
    places: Vec<Place>,
    index: Option<InvertedIndex>,
    config: RecognizerConfig,
}

/// Which of the descriptor matches between two views count as the landmarks
/// they share.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LandmarkSource {
    /// Every match that passes the ratio test and the mutual check.
    #[default]
    Matches,
    /// The matches that the verified two-view geometry explains (the best
    /// hypothesis's inliers): repeated structure that matches the wrong
    /// copy is left out; nothing when nothing verifies.
    Inliers,
}

impl LandmarkSource {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Matches => "matches",
            Self::Inliers => "inliers",
        }
    }
}

impl std::str::FromStr for LandmarkSource {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "matches" => Ok(Self::Matches),
            "inliers" => Ok(Self::Inliers),
            _ => Err(format!(
                "shared landmarks '{s}': expected matches or inliers"
            )),
        }
    }
}

/// A signature's descriptors with the unit bearing and the angular size of
/// each one's feature, and that feature's index in the features given.
type Described = (DescriptorSet, Vec<Vector3<f64>>, Vec<f64>, Vec<usize>);

/// The matches of a query with `place` as landmark pairs.
fn landmark_pairs(query: &Described, place: &Place, matches: &[Match]) -> Vec<LandmarkPair> {
    let (_, bearings, scales, _) = query;
    matches
        .iter()
        .filter_map(|m| {
            Some(LandmarkPair {
                query: Bearing::from_vector(&bearings[m.query])?,
                place: Bearing::from_vector(&place.bearings[m.train])?,
                query_scale: scales[m.query],
                place_scale: place.scales[m.train],
            })
        })
        .collect()
}

/// What one place shares with a query ([`PlaceRecognizer::against`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlaceEvidence {
    /// Every descriptor match (ratio test, mutual check) as a landmark pair.
    pub landmarks: Vec<LandmarkPair>,
    /// The verified hypothesis, when the geometry explains enough matches.
    pub verified: Option<Hypothesis>,
}

/// The descriptors of `features` and the unit bearings of the same features,
/// one feature of each group of duplicates (see [`Duplicates`]).
fn described(
    features: &[Feature],
    duplicates: Option<Duplicates>,
) -> Result<Option<Described>, LocalizeError> {
    let kept = match duplicates {
        Some(d) => d.kept(features, |f| f),
        None => (0..features.len()).collect(),
    };
    Ok(
        DescriptorSet::from_features_at(features, kept)?.map(|(set, idx)| {
            let bearings = idx
                .iter()
                .map(|&i| features[i].bearing.to_unit_vector())
                .collect();
            let scales = idx.iter().map(|&i| features[i].scale).collect();
            (set, bearings, scales, idx)
        }),
    )
}

impl PlaceRecognizer {
    /// A recognizer over `signatures` (features without a descriptor are
    /// ignored). An error for no place, a repeated id, or descriptors of
    /// different lengths.
    ///
    /// The signatures may come one by one (an iterator that loads or makes
    /// each): only the matching layout of each is kept, so a large map need
    /// not be in memory twice.
    pub fn new<S: Borrow<Signature>>(
        signatures: impl IntoIterator<Item = S>,
        config: RecognizerConfig,
    ) -> Result<Self, LocalizeError> {
        if !(0.0..=1.0).contains(&config.ambiguity_ratio) || config.ransac.threshold.is_nan() {
            return Err(LocalizeError::InvalidConfig(
                "ambiguity ratio in [0, 1] and a threshold".into(),
            ));
        }
        let mut ids = std::collections::HashSet::new();
        let mut dim = None;
        let mut places = Vec::new();
        for s in signatures {
            let s = s.borrow();
            if !ids.insert(s.id) {
                return Err(LocalizeError::DuplicatePlace(s.id));
            }
            let (descriptors, bearings, scales) = match described(&s.features, config.duplicates)? {
                Some((d, b, s, _)) => (d, b, s),
                None => (
                    DescriptorSet::new(dim.unwrap_or(1), [])?,
                    Vec::new(),
                    Vec::new(),
                ),
            };
            if !descriptors.is_empty() {
                let d = *dim.get_or_insert(descriptors.dim());
                if d != descriptors.dim() {
                    return Err(LocalizeError::DescriptorLength {
                        index: 0,
                        found: descriptors.dim(),
                        expected: d,
                    });
                }
            }
            places.push(Place {
                id: s.id,
                name: s.name.clone(),
                descriptors,
                textured: textured_sectors(&bearings),
                bearings,
                scales,
            });
        }
        if places.is_empty() {
            return Err(LocalizeError::NoPlaces);
        }
        Ok(Self {
            places,
            index: None,
            config,
        })
    }

    /// Trains a vocabulary on the map's own descriptors.
    pub fn train_vocabulary(&self, config: &VocabularyConfig) -> Result<Vocabulary, LocalizeError> {
        let described: Vec<&Place> = self
            .places
            .iter()
            .filter(|p| !p.descriptors.is_empty())
            .collect();
        let dim = described.first().map_or(1, |p| p.descriptors.dim());
        let all = DescriptorSet::new(
            dim,
            described
                .iter()
                .flat_map(|p| (0..p.descriptors.len()).map(|i| p.descriptors.get(i))),
        )?;
        if all.is_empty() {
            return Err(LocalizeError::InvalidConfig(
                "the map has no descriptors to train a vocabulary on".into(),
            ));
        }
        Vocabulary::train(&all, config)
    }

    /// Uses `vocabulary` to shortlist places ([`RecognizerConfig::shortlist`]).
    pub fn with_vocabulary(mut self, vocabulary: Vocabulary) -> Result<Self, LocalizeError> {
        let sets: Vec<&DescriptorSet> = self.places.iter().map(|p| &p.descriptors).collect();
        self.index = Some(InvertedIndex::new(vocabulary, &sets)?);
        Ok(self)
    }

    /// The vocabulary in use, if any.
    pub fn vocabulary(&self) -> Option<&Vocabulary> {
        self.index.as_ref().map(InvertedIndex::vocabulary)
    }

    /// Number of places.
    pub fn len(&self) -> usize {
        self.places.len()
    }

    /// Whether there is no place (never true for a constructed recognizer).
    pub fn is_empty(&self) -> bool {
        self.places.is_empty()
    }

    /// The ranked places for a query panorama's features (bearings in the
    /// query's frame). No descriptor in the query gives no hypothesis; a
    /// descriptor length that differs from the map's is an error.
    pub fn localize(&self, query: &[Feature]) -> Result<Localization, LocalizeError> {
        let Some(described) = self.query(query)? else {
            return Ok(Localization::default());
        };
        let candidates: Vec<usize> = match (&self.index, self.config.shortlist) {
            (Some(index), Some(k)) => index.shortlist(&described.0, k),
            _ => (0..self.places.len()).collect(),
        };
        Ok(self.rank(&described, candidates))
    }

    /// The ranking of [`Self::localize`] among the given places only (ids;
    /// unknown ids are ignored), without the vocabulary's shortlist: the check
    /// of a navigating robot that believes it is at one of a few places.
    pub fn localize_among(
        &self,
        query: &[Feature],
        places: &[PlaceId],
    ) -> Result<Localization, LocalizeError> {
        let Some(described) = self.query(query)? else {
            return Ok(Localization::default());
        };
        let candidates: Vec<usize> = self
            .places
            .iter()
            .enumerate()
            .filter(|(_, p)| places.contains(&p.id))
            .map(|(i, _)| i)
            .collect();
        Ok(self.rank(&described, candidates))
    }

    /// The landmarks a query shares with one place: each feature of `query`
    /// whose descriptor matches one of the place's (the recogniser's ratio
    /// test and mutual check, after its duplicates rule, as localisation
    /// matches them). Empty for a query without descriptors or an unknown
    /// place.
    pub fn correspondences(
        &self,
        query: &[Feature],
        place: PlaceId,
    ) -> Result<Vec<LandmarkPair>, LocalizeError> {
        let Some(p) = self.places.iter().find(|p| p.id == place) else {
            return Ok(Vec::new());
        };
        let Some(described) = self.query(query)? else {
            return Ok(Vec::new());
        };
        let matches = self.matches(&described, p);
        Ok(landmark_pairs(&described, p, &matches))
    }

    /// One place against a query, matched once: the landmarks they share
    /// ([`Self::correspondences`]) and the verified hypothesis, if any
    /// ([`Self::localize_among`] of that place alone: its inliers are
    /// among the landmarks). Nothing for a query without descriptors or an
    /// unknown place.
    pub fn against(
        &self,
        query: &[Feature],
        place: PlaceId,
    ) -> Result<PlaceEvidence, LocalizeError> {
        let Some(p) = self.places.iter().find(|p| p.id == place) else {
            return Ok(PlaceEvidence::default());
        };
        let Some(described) = self.query(query)? else {
            return Ok(PlaceEvidence::default());
        };
        let matches = self.matches(&described, p);
        let verified = self.verify(&described, p, &matches).map(|h| Hypothesis {
            probability: 1.0,
            ..h
        });
        Ok(PlaceEvidence {
            landmarks: landmark_pairs(&described, p, &matches),
            verified,
        })
    }

    /// The landmarks a query shares with one place, by `source`: the
    /// descriptor matches ([`Self::correspondences`]) or the inliers of the
    /// verified geometry (empty when nothing verifies).
    pub fn shared_landmarks(
        &self,
        query: &[Feature],
        place: PlaceId,
        source: LandmarkSource,
    ) -> Result<Vec<LandmarkPair>, LocalizeError> {
        match source {
            LandmarkSource::Matches => self.correspondences(query, place),
            LandmarkSource::Inliers => Ok(self
                .against(query, place)?
                .verified
                .map(|h| h.landmarks)
                .unwrap_or_default()),
        }
    }

    /// The query's descriptors and bearings, checked against the map's
    /// descriptor length; `None` without a descriptor.
    fn query(&self, query: &[Feature]) -> Result<Option<Described>, LocalizeError> {
        let Some((descriptors, bearings, scales, origin)) =
            described(query, self.config.duplicates)?
        else {
            return Ok(None);
        };
        if let Some(p) = self.places.iter().find(|p| !p.descriptors.is_empty()) {
            if p.descriptors.dim() != descriptors.dim() {
                return Err(LocalizeError::DescriptorLength {
                    index: 0,
                    found: descriptors.dim(),
                    expected: p.descriptors.dim(),
                });
            }
        }
        Ok(Some((descriptors, bearings, scales, origin)))
    }

    /// Verifies the candidate places (indices) and ranks them.
    fn rank(&self, query: &Described, candidates: Vec<usize>) -> Localization {
        let mut hypotheses: Vec<Hypothesis> = candidates
            .into_iter()
            .filter_map(|i| {
                let place = &self.places[i];
                self.verify(query, place, &self.matches(query, place))
            })
            .collect();
        hypotheses.sort_by(|a, b| b.inliers.cmp(&a.inliers).then(a.place.cmp(&b.place)));
        let total: usize = hypotheses.iter().map(|h| h.inliers).sum();
        for h in &mut hypotheses {
            h.probability = h.inliers as f64 / total as f64;
        }
        let ambiguous = match hypotheses.as_slice() {
            [first, second, ..] => {
                second.inliers as f64 >= self.config.ambiguity_ratio * first.inliers as f64
            }
            _ => false,
        };
        Localization {
            hypotheses,
            ambiguous,
        }
    }

    /// Matches the query against one place and verifies the matches.
    /// The query's descriptor matches with `place`.
    fn matches(&self, query: &Described, place: &Place) -> Vec<Match> {
        match_descriptors(&query.0, &place.descriptors, &self.config.matching)
    }

    /// Verifies `matches` of the query with `place`: the hypothesis when the
    /// geometry explains at least the minimum of inliers.
    fn verify(&self, query: &Described, place: &Place, matches: &[Match]) -> Option<Hypothesis> {
        self.verified(query, place, matches).map(|(h, _)| h)
    }

    /// The features of `query` (indices into it) that the verified geometry
    /// against `place` explains: those seen again from the place, by
    /// descriptor and at a bearing the two views' geometry agrees with.
    /// Empty when nothing verifies, for a query without descriptors or an
    /// unknown place.
    pub fn reseen(&self, query: &[Feature], place: PlaceId) -> Result<Vec<usize>, LocalizeError> {
        let Some(p) = self.places.iter().find(|p| p.id == place) else {
            return Ok(Vec::new());
        };
        let Some(described) = self.query(query)? else {
            return Ok(Vec::new());
        };
        let matches = self.matches(&described, p);
        let mut seen: Vec<usize> = self
            .verified(&described, p, &matches)
            .map(|(_, inliers)| inliers.iter().map(|m| described.3[m.query]).collect())
            .unwrap_or_default();
        seen.sort_unstable();
        Ok(seen)
    }

    /// [`Self::verify`], with the matches the hypothesis explains.
    fn verified(
        &self,
        query: &Described,
        place: &Place,
        matches: &[Match],
    ) -> Option<(Hypothesis, Vec<Match>)> {
        let bearings = &query.1;
        // Fewer matches than the inliers a hypothesis needs: no RANSAC can
        // help, and on a handful of chance matches it would run to its limit.
        if matches.len() < self.config.min_inliers {
            return None;
        }
        let data: Vec<Correspondence> = matches
            .iter()
            .map(|m| Correspondence {
                first: bearings[m.query],
                second: place.bearings[m.train],
            })
            .collect();
        let ransac_config = RansacConfig {
            seed: self.config.ransac.seed
                ^ u64::from(place.id.0).wrapping_mul(0x9e37_79b9_7f4a_7c15),
            ..self.config.ransac
        };
        let consensus = match self.config.model {
            GeometryModel::EightPoint => run(&EightPoint::default(), &data, &ransac_config),
            GeometryModel::PlanarTwoPoint => run(&PlanarTwoPoint::default(), &data, &ransac_config),
            GeometryModel::PlanarLinear => run(&PlanarLinear::default(), &data, &ransac_config),
        };
        let turned = if self.config.rotation_check {
            ransac(&RotationOnly, &data, &ransac_config).filter(|r| {
                consensus
                    .as_ref()
                    .is_none_or(|c| r.inliers.len() >= c.inliers.len())
            })
        } else {
            None
        };
        let (pose, inliers) = match (turned, consensus) {
            (Some(r), _) => {
                // No baseline: the translation is undefined, and the parallax
                // (near zero) says so.
                (RelativePose::new(r.model, Vector3::x_axis()), r.inliers)
            }
            (None, Some(c)) => {
                let inliers: Vec<Correspondence> = c.inliers.iter().map(|&i| data[i]).collect();
                let pose = if self.config.refine {
                    let motion = match self.config.model {
                        GeometryModel::EightPoint => Motion::General,
                        GeometryModel::PlanarTwoPoint | GeometryModel::PlanarLinear => {
                            Motion::Planar
                        }
                    };
                    refine(&c.model, &inliers, motion, REFINE_ITERATIONS)
                } else {
                    c.model
                };
                (pose, c.inliers)
            }
            (None, None) => return None,
        };
        if inliers.len() < self.config.min_inliers {
            return None;
        }
        let explained: Vec<Match> = inliers.iter().map(|&i| matches[i]).collect();
        let landmarks = landmark_pairs(query, place, &explained);
        let mut parallax: Vec<f64> = inliers
            .iter()
            .map(|&i| (pose.rotation() * data[i].first).angle(&data[i].second))
            .collect();
        parallax.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            let i = ((parallax.len() as f64 * q) as usize).min(parallax.len().saturating_sub(1));
            parallax.get(i).copied().unwrap_or(0.0)
        };
        let mut matched = [false; SECTORS];
        for &i in &inliers {
            matched[sector(&data[i].second)] = true;
        }
        let coverage = Coverage {
            textured: place.textured.iter().filter(|&&t| t).count() as u8,
            matched: (0..SECTORS)
                .filter(|&k| place.textured[k] && matched[k])
                .count() as u8,
        };
        let hypothesis = Hypothesis {
            parallax: quantile(0.5),
            parallax_upper: quantile(0.8),
            coverage,
            place: place.id,
            name: place.name.clone(),
            matches: matches.len(),
            inliers: inliers.len(),
            probability: 0.0,
            heading: pose.heading(),
            direction: pose.direction_azimuth(),
            pose,
            landmarks,
        };
        Some((hypothesis, explained))
    }
}

fn run<E>(
    estimator: &E,
    data: &[Correspondence],
    config: &RansacConfig,
) -> Option<Consensus<RelativePose>>
where
    E: Estimator<Datum = Correspondence, Model = RelativePose>,
{
    ransac(estimator, data, config)
}
