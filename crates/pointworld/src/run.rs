use cataglyph_core::Pose2;
use cataglyph_homing::{HomingController, HomingFailure, Snapshot, StepKind};
use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{PointWorld, SimConfig};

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
    /// Steps taken on an empty projection.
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

/// Homes from `start` to `goal` in `world` by ALV: the goal's snapshot is taken
/// once, then each step projects the world afresh, computes the home vector in
/// the compass frame and moves one step along it (the robot turns to face where it
/// goes; its compass is exact). Stops on arrival or on the first broken limit.
pub fn run_homing<R: Rng + ?Sized>(
    world: &PointWorld,
    config: &SimConfig,
    start: Pose2,
    goal: Pose2,
    rng: &mut R,
    record: bool,
) -> RunOutcome {
    let home = Snapshot::new(world.project(&goal, config, rng), goal.heading);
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
        let current = Snapshot::new(world.project(&pose, config, rng), pose.heading);
        let step = match controller.step(&current, &home, rng) {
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
        let cfg = SimConfig {
            noise: 0.01,
            occlusion: 0.2,
            ..SimConfig::paper()
        };
        let a = run_random(&cfg, 42, 3, true);
        let b = run_random(&cfg, 42, 3, true);
        assert_eq!(a, b);
        assert_ne!(a, run_random(&cfg, 42, 4, true));
        assert_eq!(run_batch(&cfg, 16, 9), run_batch(&cfg, 16, 9));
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
