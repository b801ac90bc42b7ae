//! The paper's homing metrics: Eq. 6 for one task, Eq. 7 and the figures of its
//! tables over a set of tasks.
//!
//! Every ordered pair of places (i, j), i != j, is a homing task: from place i
//! towards home j. The error of a task is the angle between the computed home
//! direction and the true one (Eq. 6, degrees). A task whose home vector could not
//! be computed (empty projection, zero vector) counts as an error of 90 degrees,
//! the expected error of the random step the paper takes in that case, and is
//! counted in [`HomingMetrics::missing`].

use cataglyph_core::angle::angular_difference;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// The error given to a task without a computed direction, degrees.
pub const MISSING_ERROR_DEG: f64 = 90.0;

/// One homing task: from place `from` towards home `to`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HomingTask {
    /// Index of the start place.
    pub from: usize,
    /// Index of the home place.
    pub to: usize,
    /// Computed home direction (world/compass frame, radians), if any.
    pub computed: Option<f64>,
    /// True direction from `from` to `to` (radians).
    pub truth: f64,
}

impl HomingTask {
    /// Eq. 6 in degrees; [`MISSING_ERROR_DEG`] without a computed direction.
    pub fn error_deg(&self) -> f64 {
        self.computed.map_or(MISSING_ERROR_DEG, |c| {
            angular_difference(c, self.truth).to_degrees()
        })
    }
}

/// Every ordered pair (i, j), i != j, of `places` whose home j is in `homes`
/// (all places when `None`), with the direction `computed(i, j)` gives.
///
/// Pairs of places at the same position have no true direction and are left out.
pub fn all_pair_tasks(
    places: &[Vector2<f64>],
    homes: Option<&[usize]>,
    mut computed: impl FnMut(usize, usize) -> Option<f64>,
) -> Vec<HomingTask> {
    let all: Vec<usize> = (0..places.len()).collect();
    let homes = homes.unwrap_or(&all);
    let mut tasks = Vec::with_capacity(homes.len() * places.len());
    for &j in homes {
        for i in 0..places.len() {
            let d = places[j] - places[i];
            if i == j || d.norm_squared() == 0.0 {
                continue;
            }
            tasks.push(HomingTask {
                from: i,
                to: j,
                computed: computed(i, j),
                truth: d.y.atan2(d.x),
            });
        }
    }
    tasks
}

/// The figures of the paper's tables over a set of homing tasks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HomingMetrics {
    /// Number of tasks.
    pub n: usize,
    /// Tasks without a computed direction (counted as 90 degrees).
    pub missing: usize,
    /// Mean error, degrees.
    pub mean: f64,
    /// Median error, degrees.
    pub median: f64,
    /// Standard deviation of the error (sample, n - 1), degrees.
    pub std: f64,
    /// Eq. 7: `1 - sum(error) / (180 * tasks)`; over all ordered pairs of n places
    /// the number of tasks is n (n - 1), as in the paper. 1 best, 0 worst.
    pub score: f64,
    /// The home whose mean error over its start places is smallest.
    pub best_home: usize,
    /// Share of tasks with error <= 90 degrees, 0..1.
    pub le90: f64,
    /// Share of tasks with error <= 10 degrees, 0..1.
    pub le10: f64,
}

impl HomingMetrics {
    /// The metrics of a set of tasks; `None` when there is no task.
    pub fn of(tasks: &[HomingTask]) -> Option<Self> {
        if tasks.is_empty() {
            return None;
        }
        let errors: Vec<f64> = tasks.iter().map(HomingTask::error_deg).collect();
        let n = errors.len();
        let sum: f64 = errors.iter().sum();
        let mean = sum / n as f64;
        let std = if n > 1 {
            (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let mut sorted = errors.clone();
        sorted.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        let share = |limit: f64| errors.iter().filter(|&&e| e <= limit).count() as f64 / n as f64;
        Some(Self {
            n,
            missing: tasks.iter().filter(|t| t.computed.is_none()).count(),
            mean,
            median,
            std,
            score: 1.0 - sum / (180.0 * n as f64),
            best_home: best_home(tasks, &errors),
            le90: share(90.0),
            le10: share(10.0),
        })
    }
}

/// The home index with the smallest mean error; ties go to the lower index.
fn best_home(tasks: &[HomingTask], errors: &[f64]) -> usize {
    let mut per_home: std::collections::BTreeMap<usize, (f64, usize)> = Default::default();
    for (t, e) in tasks.iter().zip(errors) {
        let entry = per_home.entry(t.to).or_default();
        entry.0 += e;
        entry.1 += 1;
    }
    per_home
        .into_iter()
        .map(|(home, (sum, count))| (home, sum / count as f64))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(home, _)| home)
        .expect("at least one task")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn task(from: usize, to: usize, err_deg: Option<f64>) -> HomingTask {
        HomingTask {
            from,
            to,
            computed: err_deg.map(|e| e.to_radians()),
            truth: 0.0,
        }
    }

    /// Three places, six tasks, errors chosen by hand: Eq. 7 gives
    /// 1 - (10 + 20 + 30 + 40 + 170 + 90) / (180 * 3 * 2) = 1 - 360/1080 = 2/3.
    #[test]
    fn eq7_by_hand() {
        let tasks = [
            task(1, 0, Some(10.0)),
            task(2, 0, Some(-20.0)),
            task(0, 1, Some(30.0)),
            task(2, 1, Some(320.0)), // 40 degrees the other way round
            task(0, 2, Some(190.0)), // 170 degrees
            task(1, 2, None),        // missing: 90
        ];
        let m = HomingMetrics::of(&tasks).unwrap();
        assert_eq!(m.n, 6);
        assert_eq!(m.missing, 1);
        assert!((m.score - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.mean - 60.0).abs() < 1e-12);
        assert!((m.median - 35.0).abs() < 1e-12);
        // home 0: mean 15; home 1: 35; home 2: 130
        assert_eq!(m.best_home, 0);
        assert!((m.le90 - 5.0 / 6.0).abs() < 1e-12);
        assert!((m.le10 - 1.0 / 6.0).abs() < 1e-12);
        let var = [10.0f64, 20.0, 30.0, 40.0, 170.0, 90.0]
            .iter()
            .map(|e| (e - 60.0).powi(2))
            .sum::<f64>()
            / 5.0;
        assert!((m.std - var.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn perfect_homing_scores_one() {
        let places = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 2.0),
        ];
        let tasks = all_pair_tasks(&places, None, |i, j| {
            let d = places[j] - places[i];
            Some(d.y.atan2(d.x))
        });
        assert_eq!(tasks.len(), 6);
        let m = HomingMetrics::of(&tasks).unwrap();
        assert!((m.score - 1.0).abs() < 1e-12);
        assert!(m.mean < 1e-9 && m.le10 == 1.0);
    }

    #[test]
    fn opposite_homing_scores_zero_and_homes_filter() {
        let places = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, 2.0),
        ];
        let tasks = all_pair_tasks(&places, Some(&[2]), |i, j| {
            let d = places[i] - places[j];
            Some(d.y.atan2(d.x))
        });
        assert_eq!(tasks.len(), 2);
        assert!(tasks.iter().all(|t| t.to == 2));
        let m = HomingMetrics::of(&tasks).unwrap();
        assert!(m.score.abs() < 1e-12);
        assert_eq!(m.le90, 0.0);
        assert!(HomingMetrics::of(&[]).is_none());
    }
}
