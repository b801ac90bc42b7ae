//! Homing from the features of a data set, evaluated as the paper does:
//! features once per image, then every ordered pair (i, j) homed and scored
//! with Eq. 6 and 7. [`evaluate`] homes with the plain ALV (Eq. 5);
//! [`evaluate_directions`] scores any direction per pair (the other homing
//! signals, in `cataglyph_app::homing_eval`).

use cataglyph_core::dataset::Dataset;
use cataglyph_core::Feature;
use cataglyph_homing::metrics::{all_pair_tasks, HomingMetrics, HomingTask};
use cataglyph_homing::{AverageLandmarkVector, ElevationBand, Snapshot};
use rayon::prelude::*;

use crate::{load_gray, Extractor, FeatureError};

/// The features of every image of `dataset`, in entry order, each image read
/// and detected once (in parallel). `progress(done, total)` after each image.
pub fn dataset_features(
    dataset: &Dataset,
    extractor: &Extractor,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Vec<Vec<Feature>>, FeatureError> {
    if dataset.entries.is_empty() {
        return Err(FeatureError::Dataset(
            cataglyph_core::dataset::DatasetError::Empty(dataset.root.clone()),
        ));
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    (0..dataset.entries.len())
        .into_par_iter()
        .map(|i| {
            let img = load_gray(&dataset.image_path(i))?;
            let f = extractor.features(&img, &dataset.info.geometry)?;
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                dataset.entries.len(),
            );
            Ok(f)
        })
        .collect()
}

/// The outcome of homing over a data set.
#[derive(Debug, Clone)]
pub struct HomingEvaluation {
    /// The paper's figures.
    pub metrics: HomingMetrics,
    /// Every task with its computed direction.
    pub tasks: Vec<HomingTask>,
}

/// The compass-aligned ALV (Eq. 3) of every place of a data set over its
/// features in one band, so that the home vector of a pair (Eq. 5) is one
/// subtraction.
#[derive(Debug, Clone)]
pub struct BandAlvs(Vec<Option<AverageLandmarkVector>>);

impl BandAlvs {
    /// The ALV of each entry of `dataset` over its `features` in `band`,
    /// turned into the compass frame by the entry's heading.
    pub fn new(dataset: &Dataset, features: &[Vec<Feature>], band: ElevationBand) -> Self {
        Self(
            dataset
                .entries
                .iter()
                .zip(features)
                .map(|(e, f)| {
                    let bearings = band.select(f, |f| &f.bearing).map(|f| f.bearing).collect();
                    Snapshot::new(bearings, e.pose.heading).compass_alv()
                })
                .collect(),
        )
    }

    /// The direction (compass frame, radians) of the home vector from place
    /// `from` towards home `to`; `None` when either has no feature in the
    /// band or the vector is zero.
    pub fn direction(&self, from: usize, to: usize) -> Option<f64> {
        self.0[from]?.home_vector_to(&self.0[to]?).direction()
    }
}

/// Homes every ordered pair of places whose home is in `homes` (all when
/// `None`) with the features in `band`. Each place's compass-aligned ALV is
/// computed once, so a pair costs one subtraction; `None` when there is no task.
pub fn evaluate(
    dataset: &Dataset,
    features: &[Vec<Feature>],
    band: ElevationBand,
    homes: Option<&[usize]>,
) -> Option<HomingEvaluation> {
    let alvs = BandAlvs::new(dataset, features, band);
    let direction = |i, j| Ok::<_, std::convert::Infallible>(vec![alvs.direction(i, j)]);
    match evaluate_directions(dataset, homes, 1, direction, |_, _| {}) {
        Ok(evals) => evals?.pop(),
        Err(never) => match never {},
    }
}

/// Scores `rows` ways of homing at once over every ordered pair of places
/// whose home is in `homes` (all when `None`): `directions(i, j)` gives, for
/// the task from place `i` towards home `j`, one computed direction per row
/// (compass frame, radians; `None` where the row has none, which the metrics
/// count as 90 degrees). The pairs are computed in parallel, each once, so
/// work that the rows share (matching two views) is done once per pair;
/// `progress(done, total)` after each pair. One evaluation per row, in order;
/// `Ok(None)` when there is no task (every place at the same position), the
/// first error of `directions` otherwise.
///
/// # Panics
///
/// When `directions` returns other than `rows` directions.
pub fn evaluate_directions<E: Send>(
    dataset: &Dataset,
    homes: Option<&[usize]>,
    rows: usize,
    directions: impl Fn(usize, usize) -> Result<Vec<Option<f64>>, E> + Sync,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Option<Vec<HomingEvaluation>>, E> {
    let places: Vec<_> = dataset.entries.iter().map(|e| e.pose.position()).collect();
    let tasks = all_pair_tasks(&places, homes, |_, _| None);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let computed: Vec<Vec<Option<f64>>> = tasks
        .par_iter()
        .map(|t| {
            let d = directions(t.from, t.to)?;
            assert_eq!(d.len(), rows, "one direction per row");
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                tasks.len(),
            );
            Ok(d)
        })
        .collect::<Result<_, E>>()?;
    Ok((0..rows)
        .map(|r| {
            let tasks: Vec<HomingTask> = tasks
                .iter()
                .zip(&computed)
                .map(|(t, d)| HomingTask {
                    computed: d[r],
                    ..*t
                })
                .collect();
            HomingMetrics::of(&tasks).map(|metrics| HomingEvaluation { metrics, tasks })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_core::dataset::{DatasetEntry, DatasetInfo};
    use cataglyph_core::geometry::ImageGeometry;
    use cataglyph_core::Pose2;

    fn three_places() -> Dataset {
        Dataset {
            root: Default::default(),
            info: DatasetInfo {
                geometry: ImageGeometry::cylindrical(720, 180, 1.0),
                source: None,
            },
            entries: [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0)]
                .iter()
                .enumerate()
                .map(|(i, &(x, y))| DatasetEntry {
                    pose: Pose2::new(x, y, 0.0),
                    z: 1.0,
                    file: format!("{i}.png").into(),
                    truth: None,
                })
                .collect(),
        }
    }

    #[test]
    fn rows_are_scored_apart_from_one_pass_over_the_pairs() {
        let ds = three_places();
        let truth = |i: usize, j: usize| {
            let d = ds.entries[j].pose.position() - ds.entries[i].pose.position();
            d.y.atan2(d.x)
        };
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let evals = evaluate_directions(
            &ds,
            None,
            3,
            |i, j| {
                calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let t = truth(i, j);
                Ok::<_, String>(vec![Some(t), Some(t + std::f64::consts::PI), None])
            },
            |_, _| {},
        )
        .unwrap()
        .unwrap();
        assert_eq!(calls.into_inner(), 6);
        let scores: Vec<f64> = evals.iter().map(|e| e.metrics.score).collect();
        assert!((scores[0] - 1.0).abs() < 1e-12 && scores[1].abs() < 1e-12);
        assert!((scores[2] - 0.5).abs() < 1e-12 && evals[2].metrics.missing == 6);
        let one_home = evaluate_directions(
            &ds,
            Some(&[2]),
            1,
            |_, _| Ok::<_, String>(vec![None]),
            |_, _| {},
        );
        assert_eq!(one_home.unwrap().unwrap()[0].tasks.len(), 2);
        let failed =
            evaluate_directions(&ds, None, 1, |_, _| Err("no match".to_string()), |_, _| {});
        assert_eq!(failed.unwrap_err(), "no match");
    }
}
