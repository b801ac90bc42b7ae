use cataglyph_core::Pose2;
use cataglyph_homing::{
    home_vector, matched_home_vector, HomeVector, HomingController, HomingError, HomingFailure,
    Snapshot, StepKind,
};
use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{PointSignal, PointWorld, Projection, SimConfig};

/// The robot never comes closer to a wall than this (it would bump into it).
const WALL_CLEARANCE: f64 = 0.05;

/// Why a run failed: one of the paper's three limits, or no home snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunFailure {
    /// Limit 1: more steps than allowed.
    TooManySteps,
    /// Limit 2: the projection was empty too many times in a row.
    EmptyProjections,
    /// Limit 3: the path grew longer than allowed.
    PathTooLong,
    /// The goal's own snapshot held no feature: there was nothing to home to.
    EmptyHome,
}

/// What one homing run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// `None` when the robot arrived.
    pub failure: Option<RunFailure>,
    /// Steps taken.
    pub steps: u32,
    /// Length of the driven path, metres.
    pub path_length: f64,
    /// Straight distance from start to goal, metres.
    pub straight_distance: f64,
    /// Distance to the goal at the end, metres.
    pub final_distance: f64,
    /// Steps whose direction was random (zero vector, or empty without a previous one).
    pub random_steps: u32,
    /// Steps taken on an empty projection (with [`PointSignal::AlvMatched`],
    /// also on one that shares no feature with the goal's snapshot).
    pub empty_projections: u32,
    /// Start and goal positions.
    pub start: Vector2<f64>,
    /// Goal position.
    pub goal: Vector2<f64>,
    /// Positions visited, start first, when recorded.
    pub trajectory: Vec<Vector2<f64>>,
}

impl RunOutcome {
    /// Whether the robot reached the goal within the limits.
    pub fn success(&self) -> bool {
        self.failure.is_none()
    }

    /// Driven path over the straight distance.
    pub fn path_ratio(&self) -> f64 {
        self.path_length / self.straight_distance
    }
}

/// Homes from `start` to `goal` in `world` by `config.signal`: the goal's
/// snapshot is taken once, then each step projects the world afresh, computes
/// the home vector in the compass frame and moves one step along it (the robot
/// turns to face where it goes; its compass is exact). Stops on arrival or on
/// the first broken limit. With [`PointSignal::AlvMatched`] a step whose
/// projection shares no feature with the goal's snapshot follows the paper's
/// empty-projection rule.
pub fn run_homing<R: Rng + ?Sized>(
    world: &PointWorld,
    config: &SimConfig,
    start: Pose2,
    goal: Pose2,
    rng: &mut R,
    record: bool,
) -> RunOutcome {
    let home = Goal::new(
        config.signal,
        world.project_identified(&goal, config, rng),
        goal.heading,
        world.features.len(),
    );
    let mut controller = HomingController::new(config.max_empty_in_row);
    let mut pose = start;
    let straight = start.distance_to(&goal);
    let mut out = RunOutcome {
        failure: None,
        steps: 0,
        path_length: 0.0,
        straight_distance: straight,
        final_distance: straight,
        random_steps: 0,
        empty_projections: 0,
        start: start.position(),
        goal: goal.position(),
        trajectory: if record {
            vec![start.position()]
        } else {
            Vec::new()
        },
    };
    let (lo_x, hi_x) = (WALL_CLEARANCE, world.width - WALL_CLEARANCE);
    let (lo_y, hi_y) = (WALL_CLEARANCE, world.length - WALL_CLEARANCE);
    while out.final_distance > config.arrival_radius {
        if out.steps >= config.max_steps {
            out.failure = Some(RunFailure::TooManySteps);
            break;
        }
        let current = world.project_identified(&pose, config, rng);
        let step = match home.vector_from(current, pose.heading) {
            Ok(vector) => controller.step_from(Some(vector), rng),
            Err(HomingError::EmptyHome) => Err(HomingFailure::EmptyHome),
            // An empty projection, or (matched) no feature shared with the goal.
            Err(_) => controller.step_from(None, rng),
        };
        let step = match step {
            Ok(s) => s,
            Err(HomingFailure::EmptyHome) => {
                out.failure = Some(RunFailure::EmptyHome);
                break;
            }
            Err(HomingFailure::EmptyProjections(_)) => {
                out.failure = Some(RunFailure::EmptyProjections);
                break;
            }
        };
        match step.kind {
            StepKind::Home => {}
            StepKind::RandomOnZero => out.random_steps += 1,
            StepKind::PreviousOnEmpty => out.empty_projections += 1,
            StepKind::RandomOnEmpty => {
                out.random_steps += 1;
                out.empty_projections += 1;
            }
        }
        let len = config.step * step.length;
        let next = Vector2::new(
            (pose.x + len * step.direction.cos()).clamp(lo_x, hi_x),
            (pose.y + len * step.direction.sin()).clamp(lo_y, hi_y),
        );
        out.path_length += (next - pose.position()).norm();
        pose = Pose2::new(next.x, next.y, step.direction);
        out.steps += 1;
        out.final_distance = (goal.position() - next).norm();
        if record {
            out.trajectory.push(next);
        }
        if out.path_length > config.max_path_ratio * straight {
            out.failure = Some(RunFailure::PathTooLong);
            break;
        }
    }
    out
}

/// The goal's snapshot, and what a signal needs of it.
struct Goal {
    signal: PointSignal,
    snapshot: Snapshot,
    /// Indexed by world feature: its index in `snapshot`, where the goal saw it.
    index_of_feature: Vec<Option<usize>>,
}

impl Goal {
    fn new(signal: PointSignal, seen: Projection, heading: f64, world_features: usize) -> Self {
        let mut index_of_feature = Vec::new();
        if signal == PointSignal::AlvMatched {
            index_of_feature.resize(world_features, None);
            for (i, f) in seen.features.iter().enumerate() {
                if let Some(slot) = f.and_then(|f| index_of_feature.get_mut(f)) {
                    *slot = Some(i);
                }
            }
        }
        Self {
            signal,
            snapshot: Snapshot::new(seen.bearings, heading),
            index_of_feature,
        }
    }

    /// The home vector of the projection `seen` taken at compass `heading`.
    fn vector_from(&self, seen: Projection, heading: f64) -> Result<HomeVector, HomingError> {
        let current = Snapshot::new(seen.bearings, heading);
        match self.signal {
            PointSignal::Alv => home_vector(&current, &self.snapshot),
            PointSignal::AlvMatched => {
                let pairs = correspondences(&seen.features, &self.index_of_feature);
                matched_home_vector(&current, &self.snapshot, &pairs)
            }
        }
    }
}

/// `(index in the current projection, index in the goal's snapshot)` of every
/// world feature both saw; `index_of_feature` maps a world feature to its index
/// in the goal's snapshot.
fn correspondences(
    current: &[Option<usize>],
    index_of_feature: &[Option<usize>],
) -> Vec<(usize, usize)> {
    current
        .iter()
        .enumerate()
        .filter_map(|(c, f)| {
            let h = index_of_feature.get((*f)?).copied().flatten()?;
            Some((c, h))
        })
        .collect()
}

/// Run number `index` of the batch seeded `seed`: a fresh world, a random start
/// and goal (at least `min_distance` apart, `margin` from the walls) and random
/// headings, all from the run's own random stream, so that a run gives the same
/// result whichever thread runs it and however many runs there are.
pub fn run_random(config: &SimConfig, seed: u64, index: u64, record: bool) -> RunOutcome {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let world = PointWorld::generate(config, &mut rng);
    let place = |rng: &mut ChaCha8Rng| {
        Pose2::new(
            rng.gen_range(config.margin..=config.width - config.margin),
            rng.gen_range(config.margin..=config.length - config.margin),
            rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        )
    };
    let goal = place(&mut rng);
    let start = loop {
        let s = place(&mut rng);
        if s.distance_to(&goal) >= config.min_distance.max(config.arrival_radius * 1.0001) {
            break s;
        }
    };
    run_homing(&world, config, start, goal, &mut rng, record)
}

/// The figures of a batch of runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BatchSummary {
    /// Number of runs.
    pub runs: usize,
    /// Runs that arrived.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// Mean steps of the successful runs (`None` when none succeeded).
    pub mean_steps: Option<f64>,
    /// Mean path ratio (driven / straight) of the successful runs.
    pub mean_path_ratio: Option<f64>,
    /// Failures by kind: too many steps, empty projections, path too long, empty home.
    pub failures: [usize; 4],
}

/// `runs` runs of `config` (in parallel; the result does not depend on the
/// number of threads).
pub fn run_batch(config: &SimConfig, runs: usize, seed: u64) -> BatchSummary {
    let outcomes: Vec<RunOutcome> = (0..runs as u64)
        .into_par_iter()
        .map(|i| run_random(config, seed, i, false))
        .collect();
    summarise(&outcomes)
}

fn summarise(outcomes: &[RunOutcome]) -> BatchSummary {
    let ok: Vec<&RunOutcome> = outcomes.iter().filter(|o| o.success()).collect();
    let mean = |f: &dyn Fn(&RunOutcome) -> f64| {
        (!ok.is_empty()).then(|| ok.iter().map(|o| f(o)).sum::<f64>() / ok.len() as f64)
    };
    let mut failures = [0; 4];
    for f in outcomes.iter().filter_map(|o| o.failure) {
        failures[f as usize] += 1;
    }
    BatchSummary {
        runs: outcomes.len(),
        successes: ok.len(),
        success_rate: if outcomes.is_empty() {
            0.0
        } else {
            ok.len() as f64 / outcomes.len() as f64
        },
        mean_steps: mean(&|o| f64::from(o.steps)),
        mean_path_ratio: mean(&|o| o.path_ratio()),
        failures,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_reproducible() {
        for signal in PointSignal::ALL {
            let cfg = SimConfig {
                noise: 0.01,
                occlusion: 0.2,
                extra: 10,
                signal,
                ..SimConfig::paper()
            };
            let a = run_random(&cfg, 42, 3, true);
            let b = run_random(&cfg, 42, 3, true);
            assert_eq!(a, b);
            assert_ne!(a, run_random(&cfg, 42, 4, true));
            assert_eq!(run_batch(&cfg, 16, 9), run_batch(&cfg, 16, 9));
        }
    }

    #[test]
    fn correspondences_join_the_features_both_saw() {
        // The goal saw world features 4, 1 and 7 (in that order of its snapshot).
        let mut index_of_feature = vec![None; 9];
        index_of_feature[4] = Some(0);
        index_of_feature[1] = Some(1);
        index_of_feature[7] = Some(2);
        // Now: feature 1, an extra, feature 3 (the goal missed it), feature 7.
        let current = [Some(1), None, Some(3), Some(7)];
        assert_eq!(
            correspondences(&current, &index_of_feature),
            vec![(0, 1), (3, 2)]
        );
        assert!(correspondences(&[None, Some(3)], &index_of_feature).is_empty());
    }

    #[test]
    fn no_shared_feature_is_an_empty_projection() {
        // Every feature hidden but the extras: the plain ALV homes on the
        // extras, the matched one has no pair and fails on limit 2.
        let cfg = SimConfig {
            occlusion: 1.0,
            extra: 50,
            ..SimConfig::paper()
        };
        let matched = SimConfig {
            signal: PointSignal::AlvMatched,
            ..cfg.clone()
        };
        let o = run_random(&matched, 5, 0, false);
        assert_eq!(o.failure, Some(RunFailure::EmptyProjections));
        assert_eq!(o.empty_projections, cfg.max_empty_in_row);
        assert_eq!(o.steps, cfg.max_empty_in_row);
        let o = run_random(&cfg, 5, 0, false);
        assert_ne!(o.failure, Some(RunFailure::EmptyProjections));
        assert_eq!(o.empty_projections, 0);
    }

    #[test]
    fn trajectory_is_recorded_and_consistent() {
        let o = run_random(&SimConfig::paper(), 1, 0, true);
        assert_eq!(o.trajectory.len(), o.steps as usize + 1);
        let driven: f64 = o.trajectory.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!((driven - o.path_length).abs() < 1e-9);
        assert_eq!(o.trajectory[0], o.start);
    }
}
