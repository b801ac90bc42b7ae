//! Random sample consensus (Fischler and Bolles), generic over the estimator.
//!
//! The paper keeps the matches that one essential matrix explains by running the
//! eight-point algorithm inside RANSAC (Section 2.3). Here the consensus loop
//! knows nothing of essential matrices: an [`Estimator`] turns a minimal sample
//! into candidate models (none for a degenerate sample) and measures the
//! residual of one datum; [`ransac`] draws samples, keeps the best-supported
//! model, stops when enough iterations make a better one unlikely (adaptive
//! iteration count), and refits the winner on all its inliers.

use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A model that can be estimated from data and judged on each datum.
pub trait Estimator {
    /// One observation (a correspondence of bearings, for the two-view solvers).
    type Datum: Clone;
    /// What the estimator finds (a relative pose, for the two-view solvers).
    type Model;
    /// The size of a minimal sample.
    const MIN_SAMPLES: usize;

    /// The candidate models of a minimal sample of exactly
    /// [`Estimator::MIN_SAMPLES`] data; empty for a degenerate sample.
    fn estimate(&self, sample: &[Self::Datum]) -> Vec<Self::Model>;

    /// Candidate models fitted to all of `inliers` (at least
    /// [`Estimator::MIN_SAMPLES`] of them); empty where no fit exists. By
    /// default the same as [`Estimator::estimate`], for solvers whose estimate
    /// is already a least-squares fit of any number of data.
    fn refit(&self, inliers: &[Self::Datum]) -> Vec<Self::Model> {
        self.estimate(inliers)
    }

    /// How far `datum` is from fitting `model` (for the two-view solvers: an
    /// angle in radians); compared with [`RansacConfig::threshold`].
    fn residual(&self, model: &Self::Model, datum: &Self::Datum) -> f64;
}

/// How a model's support is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scoring {
    /// The number of inliers: classic RANSAC, as in the paper.
    #[default]
    InlierCount,
    /// MSAC (Torr and Zisserman): the sum of squared residuals truncated at the
    /// threshold, which prefers the tighter of two models with equal support.
    Msac,
}

/// The settings of the consensus loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacConfig {
    /// A datum whose residual is at most this is an inlier.
    pub threshold: f64,
    /// The wanted probability of drawing at least one outlier-free sample; sets
    /// the adaptive iteration count.
    pub confidence: f64,
    /// Never more samples than this.
    pub max_iterations: usize,
    /// Never fewer samples than this (guards the adaptive count against an
    /// early lucky model).
    pub min_iterations: usize,
    /// How support is scored.
    pub scoring: Scoring,
    /// How many times the winner is refitted on its inliers and its inliers
    /// recomputed (the loop stops early when the inlier set no longer grows).
    pub refit_rounds: usize,
    /// Local optimisation (Chum, Matas and Kittler 2003): every new best model
    /// is refitted on its inliers at once (up to `refit_rounds` times), not
    /// only at the end. The
    /// refitted model has more inliers than a noisy minimal sample's, so the
    /// adaptive count stops sooner. `false` is the paper's plain loop.
    pub local_optimization: bool,
    /// The T(1,1) pre-test (Matas and Chum 2002): a candidate model is judged
    /// on all data only if one random datum fits it. Most models of a sample
    /// with an outlier are then dropped after one residual instead of
    /// hundreds; the adaptive count allows for the extra draw.
    pub pretest: bool,
    /// Seed of the sampler: the same data and seed give the same result.
    pub seed: u64,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self {
            // About 3 sigma for features located to 0.2 degree.
            threshold: 0.6_f64.to_radians(),
            confidence: 0.999,
            max_iterations: 5000,
            min_iterations: 20,
            scoring: Scoring::InlierCount,
            refit_rounds: 3,
            local_optimization: true,
            pretest: true,
            seed: 0x5eed,
        }
    }
}

impl RansacConfig {
    /// The paper's loop: plain RANSAC counting inliers, no pre-test, no local
    /// optimisation, the refit on all inliers at the end only.
    pub fn paper() -> Self {
        Self {
            scoring: Scoring::InlierCount,
            local_optimization: false,
            pretest: false,
            ..Self::default()
        }
    }
}

/// The model RANSAC settled on.
#[derive(Debug, Clone, PartialEq)]
pub struct Consensus<M> {
    /// The refitted model.
    pub model: M,
    /// Indices (into the data) of the model's inliers, ascending.
    pub inliers: Vec<usize>,
    /// How many samples were drawn.
    pub iterations: usize,
}

/// The score of `model` on `data` (lower is better) and its inlier indices;
/// `None` as soon as the model can no longer score `beat` or better (a model
/// that cannot win is not worth judging to the end; the winner is unchanged).
fn evaluate<E: Estimator>(
    estimator: &E,
    model: &E::Model,
    data: &[E::Datum],
    config: &RansacConfig,
    beat: f64,
) -> Option<(f64, Vec<usize>)> {
    let t2 = config.threshold * config.threshold;
    let n = data.len();
    let mut inliers = Vec::new();
    let mut cost = 0.0;
    for (i, d) in data.iter().enumerate() {
        let r = estimator.residual(model, d);
        let r2 = r * r;
        // A NaN residual counts as an outlier: `r2 <= t2` is false for it.
        if r2 <= t2 {
            inliers.push(i);
            cost += r2;
        } else {
            cost += t2;
        }
        let hopeless = match config.scoring {
            // Even if every datum left were an inlier.
            Scoring::InlierCount => -((inliers.len() + n - i - 1) as f64) > beat,
            // The truncated cost only grows.
            Scoring::Msac => cost > beat,
        };
        if hopeless {
            return None;
        }
    }
    let score = match config.scoring {
        Scoring::InlierCount => -(inliers.len() as f64),
        Scoring::Msac => cost,
    };
    Some((score, inliers))
}

/// Samples needed so that one is outlier-free with probability `confidence`
/// when a fraction `inlier_ratio` of the data are inliers:
/// `log(1 - p) / log(1 - w^m)`.
pub fn iterations_needed(inlier_ratio: f64, min_samples: usize, confidence: f64) -> usize {
    let all_good = inlier_ratio.clamp(0.0, 1.0).powi(min_samples as i32);
    if all_good >= 1.0 {
        return 1;
    }
    if all_good <= 0.0 {
        return usize::MAX;
    }
    let n = (1.0 - confidence).ln() / (1.0 - all_good).ln();
    if n.is_finite() {
        n.ceil().max(1.0) as usize
    } else {
        usize::MAX
    }
}

/// A model with its score and inliers, as the loop keeps it.
type Scored<M> = (f64, M, Vec<usize>);

/// Refits `current` on its inliers up to `rounds` times, keeping a refit only
/// when it scores no worse (so a refit never loses the consensus found), and
/// stopping early once the inlier set no longer changes.
fn refine<E: Estimator>(
    estimator: &E,
    data: &[E::Datum],
    config: &RansacConfig,
    current: Scored<E::Model>,
    rounds: usize,
) -> Scored<E::Model> {
    let (mut score, mut model, mut inliers) = current;
    for _ in 0..rounds {
        let subset: Vec<E::Datum> = inliers.iter().map(|&i| data[i].clone()).collect();
        let mut changed = false;
        for candidate in estimator.refit(&subset) {
            // A refit may tie the current score (the same inliers, a better fit).
            let Some((s, inl)) = evaluate(estimator, &candidate, data, config, score) else {
                continue;
            };
            if s <= score {
                changed = inl != inliers;
                (score, model, inliers) = (s, candidate, inl);
            }
        }
        if !changed {
            break;
        }
    }
    (score, model, inliers)
}

/// The best-supported model of `data`, refitted on its inliers; `None` when
/// there are fewer data than a minimal sample or no sample gave a model with at
/// least one minimal sample's worth of inliers.
pub fn ransac<E: Estimator>(
    estimator: &E,
    data: &[E::Datum],
    config: &RansacConfig,
) -> Option<Consensus<E::Model>> {
    let m = E::MIN_SAMPLES;
    let n = data.len();
    if n < m || m == 0 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best: Option<(f64, E::Model, Vec<usize>)> = None;
    let mut needed = config.max_iterations;
    let mut iterations = 0;
    let mut minimal = Vec::with_capacity(m);
    while iterations < needed.max(config.min_iterations).min(config.max_iterations) {
        iterations += 1;
        minimal.clear();
        minimal.extend(sample(&mut rng, n, m).into_iter().map(|i| data[i].clone()));
        for model in estimator.estimate(&minimal) {
            // T(1,1): one random datum must fit before all of them are judged.
            if config.pretest
                && estimator.residual(&model, &data[rng.gen_range(0..n)]) > config.threshold
            {
                continue;
            }
            let beat = best.as_ref().map_or(f64::INFINITY, |b| b.0);
            let Some((score, inliers)) = evaluate(estimator, &model, data, config, beat) else {
                continue;
            };
            if score < beat {
                let mut found = (score, model, inliers);
                if config.local_optimization && found.2.len() > m {
                    found = refine(estimator, data, config, found, config.refit_rounds);
                }
                // With the pre-test a good sample also needs its test datum
                // to be an inlier: one more draw in the success probability.
                let draws = m + usize::from(config.pretest);
                needed =
                    iterations_needed(found.2.len() as f64 / n as f64, draws, config.confidence);
                best = Some(found);
            }
        }
    }
    let (score, model, inliers) = best?;
    if inliers.len() < m {
        return None;
    }
    let (_, model, inliers) = refine(
        estimator,
        data,
        config,
        (score, model, inliers),
        config.refit_rounds,
    );
    Some(Consensus {
        model,
        inliers,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{prop_assert_eq, proptest};

    /// A line through the origin, `y = k x`, from one point: the smallest
    /// estimator that exercises the loop.
    struct Slope;

    impl Estimator for Slope {
        type Datum = (f64, f64);
        type Model = f64;
        const MIN_SAMPLES: usize = 1;

        fn estimate(&self, s: &[(f64, f64)]) -> Vec<f64> {
            let (x, y) = s[0];
            if x.abs() < 1e-9 {
                Vec::new()
            } else {
                vec![y / x]
            }
        }

        fn refit(&self, d: &[(f64, f64)]) -> Vec<f64> {
            let sxy: f64 = d.iter().map(|(x, y)| x * y).sum();
            let sxx: f64 = d.iter().map(|(x, _)| x * x).sum();
            if sxx > 0.0 {
                vec![sxy / sxx]
            } else {
                Vec::new()
            }
        }

        fn residual(&self, k: &f64, (x, y): &(f64, f64)) -> f64 {
            (y - k * x).abs()
        }
    }

    fn line_data(seed: u64, n: usize, outliers: usize) -> Vec<(f64, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|i| {
                let x: f64 = rng.gen_range(-10.0..10.0);
                if i < outliers {
                    (x, rng.gen_range(-30.0..30.0))
                } else {
                    (x, 2.5 * x + rng.gen_range(-0.01..0.01))
                }
            })
            .collect()
    }

    #[test]
    fn finds_the_line_among_outliers_with_either_scoring() {
        let data = line_data(1, 200, 120);
        let paper = RansacConfig::paper();
        for base in [
            paper,
            RansacConfig {
                pretest: true,
                ..paper
            },
            RansacConfig::default(),
            RansacConfig {
                scoring: Scoring::Msac,
                ..RansacConfig::default()
            },
        ] {
            let config = RansacConfig {
                threshold: 0.05,
                ..base
            };
            let scoring = config.scoring;
            let c = ransac(&Slope, &data, &config).unwrap();
            assert!((c.model - 2.5).abs() < 1e-3, "{scoring:?}: {}", c.model);
            assert!(c.inliers.len() >= 80);
            assert!(c.inliers.windows(2).all(|w| w[0] < w[1]));
            assert!(c.iterations < config.max_iterations);
        }
    }

    #[test]
    fn degenerate_or_too_little_data_gives_none() {
        assert!(ransac(&Slope, &[], &RansacConfig::default()).is_none());
        assert!(ransac(&Slope, &[(0.0, 1.0); 10], &RansacConfig::default()).is_none());
    }

    #[test]
    fn iteration_count_formula() {
        assert_eq!(iterations_needed(1.0, 8, 0.99), 1);
        assert_eq!(iterations_needed(0.0, 8, 0.99), usize::MAX);
        // 0.5^8 = 1/256: log(0.01) / log(1 - 1/256) = 1177.
        assert_eq!(iterations_needed(0.5, 8, 0.99), 1177);
    }

    proptest! {
        #[test]
        fn same_seed_same_result(seed in 0u64..1000) {
            let data = line_data(seed, 60, 30);
            let config = RansacConfig { threshold: 0.05, seed, ..RansacConfig::default() };
            prop_assert_eq!(ransac(&Slope, &data, &config), ransac(&Slope, &data, &config));
        }
    }
}
