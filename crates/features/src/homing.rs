//! ALV homing from the features of a data set, evaluated as the paper does:
//! features once per image, then every ordered pair (i, j) homed with Eq. 5 and
//! scored with Eq. 6 and 7.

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

/// Homes every ordered pair of places whose home is in `homes` (all when
/// `None`) with the features in `band`. Each place's compass-aligned ALV is
/// computed once, so a pair costs one subtraction; `None` when there is no task.
pub fn evaluate(
    dataset: &Dataset,
    features: &[Vec<Feature>],
    band: ElevationBand,
    homes: Option<&[usize]>,
) -> Option<HomingEvaluation> {
    let alvs: Vec<Option<AverageLandmarkVector>> = dataset
        .entries
        .iter()
        .zip(features)
        .map(|(e, f)| {
            let bearings = band.select(f, |f| &f.bearing).map(|f| f.bearing).collect();
            Snapshot::new(bearings, e.pose.heading).compass_alv()
        })
        .collect();
    let places: Vec<_> = dataset.entries.iter().map(|e| e.pose.position()).collect();
    let tasks = all_pair_tasks(&places, homes, |i, j| {
        alvs[i]?.home_vector_to(&alvs[j]?).direction()
    });
    HomingMetrics::of(&tasks).map(|metrics| HomingEvaluation { metrics, tasks })
}
