//! Every homing signal measured the same way, as the paper's Table 4: every
//! ordered pair of a data set's places homed (from place i towards home j),
//! Eq. 6 per pair, Eq. 7 over the pairs, all directions in the compass frame
//! (each entry's `pose.heading` is the compass heading of its panorama).
//!
//! - [`HomingSignal::Alv`]: the paper's ALV home vector (Eq. 5) of the band's
//!   features ([`BandAlvs`]).
//! - [`HomingSignal::AlvStable`]: the ALV of the stable features only. Each
//!   place's features are marked stable when the verified geometry against
//!   a neighbour (a place within 1.5 times the data set's median spacing)
//!   explains them; a model fitted to the marks
//!   ([`StabilityModel::fit`]) picks both views' features ([`stable_sets`]).
//! - [`HomingSignal::AlvMatched`]: the ALV over the landmarks the two views
//!   share (by [`LandmarkSource`]: the descriptor matches,
//!   [`PlaceRecognizer::correspondences`], or the verified geometry's
//!   inliers; both bearings in the band), [`matched_vector`].
//! - [`HomingSignal::Scale`]: the same landmarks in scale space,
//!   [`scale_vector`], turned into the compass frame by i's heading.
//! - [`HomingSignal::Essential`]: the direction of the best verified
//!   hypothesis of i's features against j's signature
//!   ([`PlaceRecognizer::localize_among`]), turned by i's heading. It uses
//!   every feature: its figures are the same in every band.
//!
//! A pair without a direction (no feature in the band, no shared landmark,
//! nothing verified) counts as the metrics count it, 90 degrees. One
//! recogniser is built over the data set's features as signatures
//! (`PlaceId(index)`, [`RecognizerConfig::default`]); each pair is matched
//! once for every signal and band.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::dataset::Dataset;
use cataglyph_core::stability::{StabilityError, StabilityModel};
use cataglyph_core::{Feature, PlaceId, Pose2, Signature};
use cataglyph_features::homing::{evaluate_directions, BandAlvs, HomingEvaluation};
use cataglyph_homing::{ElevationBand, HomingSignal};
use cataglyph_localize::{
    stability_marks, LandmarkPair, LandmarkSource, LocalizeError, PlaceEvidence, PlaceRecognizer,
    RecognizerConfig,
};
use cataglyph_map::EdgeRule;
use cataglyph_nav::places::{in_band, matched_vector, scale_vector};

/// One row of the table: a signal's figures in one band.
#[derive(Debug, Clone)]
pub struct SignalEvaluation {
    /// The homing signal.
    pub signal: HomingSignal,
    /// The elevation band of the features (the essential signal uses all).
    pub band: ElevationBand,
    /// The figures and every task.
    pub eval: HomingEvaluation,
}

/// What stops an evaluation.
#[derive(Debug, thiserror::Error)]
pub enum HomingEvalError {
    /// Every place is at the same position.
    #[error("no homing task: every place is at the same position")]
    NoTask,
    /// The features are not one set per place.
    #[error("{features} feature sets for {places} places")]
    FeatureCount {
        /// Feature sets given.
        features: usize,
        /// Places of the data set.
        places: usize,
    },
    /// A signal that matches descriptors, and features without any.
    #[error("homing signal {0} matches descriptors, and no feature has one")]
    NoDescriptors(HomingSignal),
    /// The stable ALV's model cannot be fitted.
    #[error("the stability model: {0}")]
    Stability(#[from] StabilityError),
    /// Building the recogniser or matching failed.
    #[error("matching the places: {0}")]
    Localize(#[from] LocalizeError),
}

/// Homes every ordered pair of places of `dataset` whose home is in `homes`
/// (all when `None`) with each of `signals` in each of `bands`, from
/// `features` (one set per entry, with descriptors when a signal needs
/// them). One row per (signal, band), signals outer, in the given orders.
/// `progress(done, total)` after each pair.
pub fn evaluate_signals(
    dataset: &Dataset,
    features: &[Vec<Feature>],
    signals: &[HomingSignal],
    bands: &[ElevationBand],
    landmarks: LandmarkSource,
    homes: Option<&[usize]>,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Vec<SignalEvaluation>, HomingEvalError> {
    if features.len() != dataset.entries.len() {
        return Err(HomingEvalError::FeatureCount {
            features: features.len(),
            places: dataset.entries.len(),
        });
    }
    let recognizer = match signals.iter().find(|s| s.needs_descriptors()) {
        None => None,
        Some(&s) if !features.iter().flatten().any(|f| f.descriptor.is_some()) => {
            return Err(HomingEvalError::NoDescriptors(s))
        }
        Some(_) => Some(PlaceRecognizer::new(
            features
                .iter()
                .zip(&dataset.entries)
                .enumerate()
                .map(|(i, (f, e))| Signature::new(PlaceId(i as u32), e.name(), f.clone())),
            RecognizerConfig::default(),
        )?),
    };
    let alvs: Vec<BandAlvs> = if signals.contains(&HomingSignal::Alv) {
        bands
            .iter()
            .map(|&b| BandAlvs::new(dataset, features, b))
            .collect()
    } else {
        Vec::new()
    };
    // The stable ALV: both views' ALVs over the features the model calls
    // stable.
    let stable_alvs: Vec<BandAlvs> = match (&recognizer, signals.contains(&HomingSignal::AlvStable))
    {
        (Some(r), true) => {
            let stable = stable_sets(dataset, features, r)?;
            bands
                .iter()
                .map(|&b| BandAlvs::new(dataset, &stable, b))
                .collect()
        }
        _ => Vec::new(),
    };
    let shares = signals
        .iter()
        .any(|s| matches!(s, HomingSignal::AlvMatched | HomingSignal::Scale));
    let verifies = signals.contains(&HomingSignal::Essential);
    let heading = |i: usize| dataset.entries[i].pose.heading;
    let directions = |i: usize, j: usize| -> Result<Vec<Option<f64>>, LocalizeError> {
        let (query, place) = (&features[i], PlaceId(j as u32));
        // One matching per pair serves every signal.
        let evidence = match &recognizer {
            Some(r) if verifies || (shares && landmarks == LandmarkSource::Inliers) => {
                r.against(query, place)?
            }
            Some(r) if shares => PlaceEvidence {
                landmarks: r.correspondences(query, place)?,
                verified: None,
            },
            _ => PlaceEvidence::default(),
        };
        let verified = evidence.verified;
        let shared = match landmarks {
            LandmarkSource::Matches => evidence.landmarks,
            LandmarkSource::Inliers => verified
                .as_ref()
                .map(|h| h.landmarks.clone())
                .unwrap_or_default(),
        };
        let essential = verified
            .as_ref()
            .filter(|_| verifies)
            .map(|h| wrap_pi(h.direction + heading(i)));
        let mut out = Vec::with_capacity(signals.len() * bands.len());
        for &signal in signals {
            for (b, &band) in bands.iter().enumerate() {
                out.push(match signal {
                    HomingSignal::Alv => alvs[b].direction(i, j),
                    HomingSignal::AlvStable => stable_alvs[b].direction(i, j),
                    HomingSignal::AlvMatched => {
                        matched_direction(&shared, band, heading(i), heading(j))
                    }
                    HomingSignal::Scale => scale_direction(&shared, band, heading(i)),
                    HomingSignal::Essential => essential,
                });
            }
        }
        Ok(out)
    };
    let evals = evaluate_directions(
        dataset,
        homes,
        signals.len() * bands.len(),
        directions,
        progress,
    )?
    .ok_or(HomingEvalError::NoTask)?;
    let keys = signals
        .iter()
        .flat_map(|&signal| bands.iter().map(move |&band| (signal, band)));
    Ok(keys
        .zip(evals)
        .map(|((signal, band), eval)| SignalEvaluation { signal, band, eval })
        .collect())
}

/// Neighbours are the places within this many times the data set's median
/// spacing (the distance from a place to its nearest other place).
const NEIGHBOUR_SPACINGS: f64 = 1.5;

/// The stable ALV's feature set of every place: one feature of each group
/// of duplicates (the map's rule, [`RecognizerConfig::duplicates`]), those
/// that the stability model calls stable. The features are marked stable
/// when the verified geometry against one of the place's neighbours explains
/// them ([`stability_marks`]; neighbours: the places within
/// [`NEIGHBOUR_SPACINGS`] median spacings), and the model is fitted to every
/// place's marks. The model, not the marks, chooses the home's features as
/// it chooses the current view's: the same rule on both sides (a place's
/// marks depend on where its neighbours are).
pub fn stable_sets(
    dataset: &Dataset,
    features: &[Vec<Feature>],
    recognizer: &PlaceRecognizer,
) -> Result<Vec<Vec<Feature>>, HomingEvalError> {
    let features: Vec<Vec<Feature>> = match RecognizerConfig::default().duplicates {
        Some(d) => features.iter().map(|f| d.distinct(f)).collect(),
        None => features.to_vec(),
    };
    let posed: Vec<(PlaceId, Pose2)> = dataset
        .entries
        .iter()
        .enumerate()
        .map(|(i, e)| (PlaceId(i as u32), e.pose))
        .collect();
    let mut nearest: Vec<f64> = posed
        .iter()
        .filter_map(|(i, a)| {
            posed
                .iter()
                .filter(|(j, _)| j != i)
                .map(|(_, b)| a.distance_to(b))
                .filter(|d| *d > 0.0)
                .min_by(f64::total_cmp)
        })
        .collect();
    nearest.sort_by(f64::total_cmp);
    let within = nearest.get(nearest.len() / 2).copied().unwrap_or(0.0) * NEIGHBOUR_SPACINGS;
    let edges: Vec<(PlaceId, PlaceId)> = EdgeRule::Radius(within)
        .edges(&posed)
        .iter()
        .map(|e| (e.a, e.b))
        .collect();
    let places: Vec<(PlaceId, &[Feature])> = features
        .iter()
        .enumerate()
        .map(|(i, f)| (PlaceId(i as u32), f.as_slice()))
        .collect();
    let marks = stability_marks(recognizer, &places, &edges, 1)?;
    let model = StabilityModel::fit(
        features
            .iter()
            .zip(&marks)
            .flat_map(|(f, m)| f.iter().zip(m.iter().copied())),
    )?;
    features
        .iter()
        .map(|f| Ok(model.stable(f)?.into_iter().cloned().collect()))
        .collect()
}

/// The matched ALV's direction (compass frame) over the shared landmarks in
/// `band`, the views taken at compass headings `here` and `home`.
fn matched_direction(
    shared: &[LandmarkPair],
    band: ElevationBand,
    here: f64,
    home: f64,
) -> Option<f64> {
    matched_vector(&banded(shared, band), here, home)?.direction()
}

/// The scale-space direction (compass frame) over the shared landmarks in
/// `band`, the current view taken at compass heading `here`.
fn scale_direction(shared: &[LandmarkPair], band: ElevationBand, here: f64) -> Option<f64> {
    scale_vector(&banded(shared, band), here)?.direction()
}

/// The shared landmarks with both bearings in `band`.
fn banded(shared: &[LandmarkPair], band: ElevationBand) -> Vec<LandmarkPair> {
    shared
        .iter()
        .filter(|p| in_band(p, band))
        .copied()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_core::dataset::{DatasetEntry, DatasetInfo};
    use cataglyph_core::geometry::ImageGeometry;
    use cataglyph_core::Bearing;
    use cataglyph_core::{Descriptor, Pose2, Strength};
    use std::f64::consts::PI;

    /// Sixteen landmarks (x, y, z from the camera's height), mirror-symmetric
    /// about the line y = 0 through both places, so that every signal's
    /// direction from one place to the other lies along that line.
    fn landmarks() -> Vec<[f64; 3]> {
        let half = [
            [0.5, 2.0, 0.3],
            [3.0, 1.0, -0.2],
            [-2.0, 1.5, 0.5],
            [1.5, 2.5, -0.4],
            [-1.0, 3.0, 0.1],
            [4.0, 2.0, 0.6],
            [2.0, 0.7, 0.25],
            [-3.0, 0.8, -0.3],
        ];
        half.iter()
            .flat_map(|&[x, y, z]| [[x, y, z], [x, -y, z]])
            .collect()
    }

    /// The features of the landmarks seen from `pose` (the panorama facing
    /// its heading): bearings, angular sizes of a 0.1 m landmark and a
    /// one-hot descriptor per landmark when `described`.
    fn view(pose: Pose2, described: bool) -> Vec<Feature> {
        let all = landmarks();
        all.iter()
            .enumerate()
            .map(|(k, &[x, y, z])| {
                let (dx, dy) = (x - pose.x, y - pose.y);
                let flat = dx.hypot(dy);
                let mut one_hot = vec![0.0f32; all.len()];
                one_hot[k] = 1.0;
                Feature {
                    bearing: Bearing::new(dy.atan2(dx) - pose.heading, z.atan2(flat)),
                    scale: 2.0 * (0.1 / flat.hypot(z)).atan(),
                    strength: Some(Strength {
                        contrast: 0.1 + 0.01 * k as f64,
                        response: 0.0,
                    }),
                    descriptor: described.then_some(Descriptor(one_hot)),
                }
            })
            .collect()
    }

    /// Place 0 at the origin facing 0.4 rad, place 1 a metre along x facing
    /// -0.9 rad: home from 0 to 1 is along +x, from 1 to 0 along -x.
    fn two_places(described: bool) -> (Dataset, Vec<Vec<Feature>>) {
        let poses = [Pose2::new(0.0, 0.0, 0.4), Pose2::new(1.0, 0.0, -0.9)];
        let ds = Dataset {
            root: Default::default(),
            info: DatasetInfo {
                geometry: ImageGeometry::cylindrical(720, 180, 90f64.to_radians()),
                source: None,
            },
            entries: poses
                .iter()
                .enumerate()
                .map(|(i, &pose)| DatasetEntry {
                    pose,
                    z: 1.0,
                    file: format!("{i}.png").into(),
                    truth: None,
                })
                .collect(),
        };
        let features = poses.iter().map(|&p| view(p, described)).collect();
        (ds, features)
    }

    #[test]
    fn every_signal_homes_along_the_line_of_symmetry() {
        let (ds, features) = two_places(true);
        let rows = evaluate_signals(
            &ds,
            &features,
            &HomingSignal::ALL,
            &[ElevationBand::All],
            LandmarkSource::Matches,
            None,
            |_, _| {},
        )
        .unwrap();
        assert_eq!(rows.len(), 5);
        for (row, signal) in rows.iter().zip(HomingSignal::ALL) {
            assert_eq!(row.signal, signal);
            assert_eq!(row.eval.tasks.len(), 2);
            for t in &row.eval.tasks {
                let want = if t.to == 1 { 0.0 } else { PI };
                let got = t
                    .computed
                    .unwrap_or_else(|| panic!("{signal}: no direction"));
                assert!(
                    wrap_pi(got - want).abs() < 1e-6,
                    "{signal} from {} home {}: {got}",
                    t.from,
                    t.to
                );
            }
            assert!((row.eval.metrics.score - 1.0).abs() < 1e-6, "{signal}");
        }
    }

    #[test]
    fn bands_select_the_shared_landmarks_but_not_the_essential_matches() {
        let (ds, features) = two_places(true);
        // Every landmark is more than 1 degree above or below the horizon.
        let narrow: ElevationBand = "deg:1".parse().unwrap();
        let rows = evaluate_signals(
            &ds,
            &features,
            &[
                HomingSignal::AlvMatched,
                HomingSignal::Scale,
                HomingSignal::Essential,
            ],
            &[ElevationBand::All, narrow],
            LandmarkSource::Matches,
            Some(&[1]),
            |_, _| {},
        )
        .unwrap();
        let keys: Vec<(HomingSignal, String, usize)> = rows
            .iter()
            .map(|r| (r.signal, r.band.to_string(), r.eval.metrics.missing))
            .collect();
        assert_eq!(
            keys,
            [
                (HomingSignal::AlvMatched, "all".into(), 0),
                (HomingSignal::AlvMatched, narrow.to_string(), 1),
                (HomingSignal::Scale, "all".into(), 0),
                (HomingSignal::Scale, narrow.to_string(), 1),
                (HomingSignal::Essential, "all".into(), 0),
                (HomingSignal::Essential, narrow.to_string(), 0),
            ]
        );
        assert!(rows.iter().all(|r| r.eval.tasks.len() == 1));
    }

    #[test]
    fn matching_without_descriptors_is_an_error_and_the_alv_needs_none() {
        let (ds, features) = two_places(false);
        let e = evaluate_signals(
            &ds,
            &features,
            &[HomingSignal::Alv, HomingSignal::Scale],
            &[ElevationBand::All],
            LandmarkSource::Matches,
            None,
            |_, _| {},
        )
        .unwrap_err();
        assert!(e.to_string().contains("scale"), "{e}");
        let rows = evaluate_signals(
            &ds,
            &features,
            &[HomingSignal::Alv],
            &[ElevationBand::All],
            LandmarkSource::Matches,
            None,
            |_, _| {},
        )
        .unwrap();
        assert!((rows[0].eval.metrics.score - 1.0).abs() < 1e-6);
        let e = evaluate_signals(
            &ds,
            &features[..1],
            &[HomingSignal::Alv],
            &[ElevationBand::All],
            LandmarkSource::Matches,
            None,
            |_, _| {},
        )
        .unwrap_err();
        assert!(matches!(e, HomingEvalError::FeatureCount { .. }), "{e}");
    }
}
