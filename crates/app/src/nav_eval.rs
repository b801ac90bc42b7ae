//! The navigation benchmark (`cataglyph eval navigate`): seeded start/goal
//! pairs drawn over a map's places, each navigated by the simulated robot in
//! the rendered world, and what they come to: how many reached the goal
//! (the true position within 0.3 m), the final distances, the path ratios,
//! and the cause of every failure.
//!
//! The pairs: a start place and a goal place drawn at random, the goal at
//! least four edges away; the start within 0.15 m of the start place at a
//! random heading; a start where the robot cannot stand (in a box, against a
//! wall) is drawn again. Run `i`'s simulated noise is seeded with `i`.

use std::collections::BTreeMap;
use std::sync::Arc;

use anyhow::{bail, Result};
use cataglyph_core::{PlaceId, Pose2};
use cataglyph_nav::{LostReason, NavConfig, NavError, NavEvent, Recovery};
use cataglyph_render::{Scene, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::navigate::{Job, Session, SimNoise};
use crate::world::scene_of;

/// A run has reached its goal when it ends this close to it, metres.
pub const REACHED_WITHIN: f64 = 0.3;

/// The fewest edges between a pair's start place and its goal.
pub const MIN_EDGES: usize = 4;

/// Why a run missed its goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Cause {
    /// Lost: no signature matched, no heading, the link to the base down.
    Lost,
    /// A camera frame without an image.
    Blind,
    /// Legs failed until no path or no localisation was left, most of them
    /// blocked (a drive stopped by an obstacle); or the goal blocked at every
    /// approach.
    Blocked,
    /// Out of time.
    Budget,
    /// Legs failed until no path or no localisation was left, most of them
    /// arrivals that the signatures did not confirm (another place matched
    /// better, or none); or an arrival confirmed more than
    /// [`REACHED_WITHIN`] from the goal.
    Confirmation,
    /// Anything else (a map or configuration problem).
    Other,
}

impl Cause {
    /// The cause of a run that ended with `error` after legs that failed
    /// with `leg_failures`.
    fn of(error: &NavError, leg_failures: &[String]) -> Self {
        let blocked_legs = leg_failures
            .iter()
            .filter(|f| f.contains("blocked"))
            .count();
        let blocked = blocked_legs > 0 && 2 * blocked_legs >= leg_failures.len();
        match error {
            NavError::Budget(_) => Cause::Budget,
            NavError::Lost(LostReason::Unreachable { .. }) => Cause::Blocked,
            NavError::Blind(_) => Cause::Blind,
            NavError::Lost(LostReason::Unconfirmed(_) | LostReason::NotHome { .. })
            | NavError::Plan(_) => {
                if blocked {
                    Cause::Blocked
                } else {
                    Cause::Confirmation
                }
            }
            NavError::Lost(_) | NavError::Robot(_) => Cause::Lost,
            _ => Cause::Other,
        }
    }
}

/// One run of the benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct NavRun {
    /// Its number, from 0 (its noise's seed).
    pub index: usize,
    /// The place it started near.
    pub from: String,
    /// The goal.
    pub goal: String,
    /// Edges of the shortest path between them.
    pub edges: usize,
    /// Where the robot started.
    pub start: Pose2,
    /// Whether it ended within [`REACHED_WITHIN`] of the goal.
    pub reached: bool,
    /// Its true distance to the goal at the end, metres.
    pub final_m: f64,
    /// The length it drove (the truth), metres.
    pub driven_m: f64,
    /// The shortest path of the graph from the start place, metres.
    pub shortest_m: f64,
    /// `driven_m / shortest_m`.
    pub path_ratio: f64,
    /// Legs driven.
    pub legs: usize,
    /// Homing steps driven.
    pub steps: u32,
    /// Why it missed the goal.
    pub cause: Option<Cause>,
    /// What stopped the loop, if it stopped short.
    pub failure: Option<String>,
    /// Why legs failed, in order.
    pub leg_failures: Vec<String>,
    /// Drives that ended against an obstacle (a stalled wheel, a bumper).
    pub contacts: usize,
    /// Steps the sonar turned off the homing direction, round an echo.
    pub detours: usize,
    /// Recoveries the loop tried instead of giving a leg (or the run) up,
    /// by strategy.
    pub recoveries: BTreeMap<Recovery, usize>,
}

/// What the runs in one world come to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NavEvalRow {
    /// The world.
    pub world: String,
    /// Runs.
    pub runs: usize,
    /// Runs that ended within [`REACHED_WITHIN`] of the goal.
    pub reached: usize,
    /// The median final distance, metres.
    pub median_final_m: f64,
    /// The 90th percentile of the final distances, metres.
    pub p90_final_m: f64,
    /// The median path ratio (driven over the graph's shortest path).
    pub median_path_ratio: f64,
    /// The misses by cause.
    pub failures_by_cause: BTreeMap<Cause, usize>,
    /// Drives of all the runs that ended against an obstacle.
    pub contacts: usize,
    /// Steps of all the runs that the sonar turned round an echo.
    pub detours: usize,
    /// Recoveries of all the runs, by strategy.
    pub recoveries: BTreeMap<Recovery, usize>,
}

/// What to run.
#[derive(Debug, Clone)]
pub struct NavEvalOptions {
    /// Pairs to navigate.
    pub runs: usize,
    /// The seed of the pairs.
    pub seed: u64,
    /// The world (default: the map's).
    pub world: Option<String>,
    /// The loop's settings.
    pub config: NavConfig,
    /// The simulated robot's noise.
    pub noise: SimNoise,
    /// Fire the simulated robot's sonar and avoid by it ([`Job::sonar`];
    /// on by default).
    pub sonar: bool,
}

impl Default for NavEvalOptions {
    /// Twenty pairs of seed 1 in the map's world, the loop's and the
    /// robot's defaults.
    fn default() -> Self {
        Self {
            runs: 20,
            seed: 1,
            world: None,
            config: NavConfig::default(),
            noise: SimNoise::default(),
            sonar: true,
        }
    }
}

/// A map's world, ready for runs.
pub struct Site<'s> {
    /// The map.
    pub session: &'s Session,
    /// The world.
    pub world: World,
    /// Its scene.
    pub scene: Arc<Scene>,
}

impl<'s> Site<'s> {
    /// `session`'s map in `world` (default: the map's).
    pub fn open(session: &'s Session, world: Option<&str>) -> Result<Self> {
        let (world, dir) = session.sim_world(world)?;
        let scene = Arc::new(scene_of(&world, dir.as_deref())?);
        Ok(Self {
            session,
            world,
            scene,
        })
    }

    /// Edges on the shortest path between two places, if there is one.
    fn edges(&self, a: PlaceId, b: PlaceId) -> Option<usize> {
        let route = self.session.places.planner().plan(a, b).ok()?;
        Some(route.places.len() - 1)
    }

    /// `n` seeded pairs: (start, start place, goal).
    pub fn pairs(&self, n: usize, seed: u64) -> Result<Vec<(Pose2, PlaceId, PlaceId)>> {
        let places: Vec<(PlaceId, Pose2)> = self
            .session
            .places
            .places()
            .iter()
            .filter_map(|p| Some((p.id, self.session.world_pose(p.id)?)))
            .collect();
        let far = places.iter().any(|a| {
            places
                .iter()
                .any(|b| self.edges(a.0, b.0).is_some_and(|e| e >= MIN_EDGES))
        });
        if !far {
            bail!("no two places of the map with a pose are {MIN_EDGES} edges apart: no pair to navigate");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::with_capacity(n);
        let mut tries = 0u64;
        while out.len() < n {
            tries += 1;
            if tries > 1000 * (n as u64 + 1) {
                bail!("no start the robot can stand on near the map's places");
            }
            let (a, pa) = places[rng.gen_range(0..places.len())];
            let (b, _) = places[rng.gen_range(0..places.len())];
            if self.edges(a, b).is_none_or(|e| e < MIN_EDGES) {
                continue;
            }
            let start = start_near(&mut rng, pa);
            if !self.session.can_stand(&self.world, &self.scene, start) {
                continue;
            }
            out.push((start, a, b));
        }
        Ok(out)
    }

    /// Navigates from `start` to `goal` (run `index`, from near `from`).
    pub fn run(
        &self,
        runtime: &tokio::runtime::Runtime,
        options: &NavEvalOptions,
        index: usize,
        (start, from, goal): (Pose2, PlaceId, PlaceId),
    ) -> Result<NavRun> {
        let session = self.session;
        let job = Job {
            config: options.config,
            start: Some(start),
            noise: options.noise.clone(),
            seed: index as u64,
            sonar: options.sonar,
            ..Job::new(goal)
        };
        let robot = session.sim_robot(&self.world, &job)?;
        let mut camera = session.sim_camera_in(self.scene.clone(), robot.truth_source())?;
        let result = runtime.block_on(session.drive(&job, &robot, &mut camera, None));
        let (error, report) = match result {
            Ok(r) => (None, r),
            Err(f) => (Some(f.error), *f.report),
        };
        let end = robot.truth();
        let g = session.world_pose(goal).expect("pairs have poses");
        let final_m = (end.x - g.x).hypot(end.y - g.y);
        let driven_m = Pose2::path_length(&robot.trajectory());
        let shortest_m = session.places.planner().plan(from, goal)?.length;
        let reached = final_m <= REACHED_WITHIN;
        let leg_failures: Vec<String> = report
            .legs
            .iter()
            .filter_map(|l| l.failure.clone())
            .collect();
        let contacts = report
            .events
            .iter()
            .filter(|e| matches!(e, NavEvent::Step { contact: true, .. }))
            .count();
        let detours = report
            .events
            .iter()
            .filter(|e| matches!(e, NavEvent::Step { sonar: Some(s), .. } if s.detour))
            .count();
        let mut recoveries = BTreeMap::new();
        for e in &report.events {
            if let NavEvent::Recovery { strategy, .. } = e {
                *recoveries.entry(*strategy).or_insert(0) += 1;
            }
        }
        let cause = match (&error, reached) {
            (_, true) => None,
            (Some(e), false) => Some(Cause::of(e, &leg_failures)),
            (None, false) => Some(Cause::Confirmation),
        };
        Ok(NavRun {
            index,
            from: session.name(from).to_string(),
            goal: session.name(goal).to_string(),
            edges: self.edges(from, goal).unwrap_or(0),
            start,
            reached,
            final_m,
            driven_m,
            shortest_m,
            path_ratio: driven_m / shortest_m.max(1e-9),
            legs: report.legs.len(),
            steps: report.legs.iter().map(|l| l.steps).sum(),
            cause,
            failure: error.map(|e| e.to_string()),
            leg_failures,
            contacts,
            detours,
            recoveries,
        })
    }

    /// Every run of `options`, `each` told of each as it ends; and their row.
    pub fn evaluate(
        &self,
        options: &NavEvalOptions,
        mut each: impl FnMut(&NavRun),
    ) -> Result<(Vec<NavRun>, NavEvalRow)> {
        if options.runs == 0 {
            bail!("--runs must be at least 1");
        }
        let Some(first) = self.session.places.places().first() else {
            bail!("the map has no place");
        };
        self.session.check(&Job {
            config: options.config,
            ..Job::new(first.id)
        })?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let mut runs = Vec::with_capacity(options.runs);
        for (i, pair) in self
            .pairs(options.runs, options.seed)?
            .into_iter()
            .enumerate()
        {
            let run = self.run(&runtime, options, i, pair)?;
            each(&run);
            runs.push(run);
        }
        let row = row(&self.world.name, &runs);
        Ok((runs, row))
    }
}

/// A start near `p`: within 0.15 m of it, at any heading.
pub fn start_near(rng: &mut impl Rng, p: Pose2) -> Pose2 {
    let (r, t) = (
        rng.gen_range(0.0..0.15),
        rng.gen_range(0.0..std::f64::consts::TAU),
    );
    Pose2::new(
        p.x + r * t.cos(),
        p.y + r * t.sin(),
        rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
    )
}

/// The value at quantile `q` of `sorted` (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// The row of `runs` in `world`.
pub fn row(world: &str, runs: &[NavRun]) -> NavEvalRow {
    let mut finals: Vec<f64> = runs.iter().map(|r| r.final_m).collect();
    finals.sort_by(f64::total_cmp);
    let mut ratios: Vec<f64> = runs.iter().map(|r| r.path_ratio).collect();
    ratios.sort_by(f64::total_cmp);
    let mut failures_by_cause = BTreeMap::new();
    for c in runs.iter().filter_map(|r| r.cause) {
        *failures_by_cause.entry(c).or_insert(0) += 1;
    }
    NavEvalRow {
        world: world.to_string(),
        runs: runs.len(),
        reached: runs.iter().filter(|r| r.reached).count(),
        median_final_m: quantile(&finals, 0.5),
        p90_final_m: quantile(&finals, 0.9),
        median_path_ratio: quantile(&ratios, 0.5),
        failures_by_cause,
        contacts: runs.iter().map(|r| r.contacts).sum(),
        detours: runs.iter().map(|r| r.detours).sum(),
        recoveries: runs.iter().fold(BTreeMap::new(), |mut all, r| {
            for (&k, &n) in &r.recoveries {
                *all.entry(k).or_insert(0) += n;
            }
            all
        }),
    }
}

impl std::fmt::Display for NavRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "run {}: {} -> {} ({} edges): {} at {:.3} m from the goal, driven {:.2} m / shortest {:.2} m, {} legs, {} steps",
            self.index,
            self.from,
            self.goal,
            self.edges,
            if self.reached { "reached" } else { "MISSED" },
            self.final_m,
            self.driven_m,
            self.shortest_m,
            self.legs,
            self.steps
        )?;
        if let Some(c) = self.cause {
            write!(
                f,
                " [{}]",
                serde_json::to_value(c)
                    .map_err(|_| std::fmt::Error)?
                    .as_str()
                    .unwrap_or("")
            )?;
        }
        if let Some(e) = &self.failure {
            write!(f, " ({e})")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(final_m: f64, ratio: f64, cause: Option<Cause>) -> NavRun {
        NavRun {
            index: 0,
            from: "a".into(),
            goal: "b".into(),
            edges: 4,
            start: Pose2::new(0.0, 0.0, 0.0),
            reached: final_m <= REACHED_WITHIN,
            final_m,
            driven_m: ratio,
            shortest_m: 1.0,
            path_ratio: ratio,
            legs: 4,
            steps: 10,
            cause,
            failure: None,
            leg_failures: Vec::new(),
            contacts: 0,
            detours: 0,
            recoveries: BTreeMap::new(),
        }
    }

    #[test]
    fn a_row_counts_the_misses_by_cause() {
        let runs: Vec<NavRun> = (0..10)
            .map(|i| match i {
                8 => run(1.2, 3.0, Some(Cause::Blocked)),
                9 => run(2.0, 1.5, Some(Cause::Lost)),
                _ => run(0.01 * f64::from(i), 1.0 + 0.01 * f64::from(i), None),
            })
            .collect();
        let r = row("w", &runs);
        assert_eq!((r.runs, r.reached), (10, 8));
        assert!(
            (r.median_final_m - 0.04).abs() < 1e-12,
            "{}",
            r.median_final_m
        );
        assert!((r.p90_final_m - 1.2).abs() < 1e-12);
        assert!((r.median_path_ratio - 1.04).abs() < 1e-12);
        assert_eq!(r.failures_by_cause.get(&Cause::Blocked), Some(&1));
        assert_eq!(r.failures_by_cause.get(&Cause::Lost), Some(&1));
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["failures_by_cause"]["blocked"], 1);
    }

    #[test]
    fn causes_follow_the_error_and_the_legs() {
        let blocked = vec!["blocked after 0.00 m of a step".to_string()];
        let unconfirmed = NavError::Lost(LostReason::Unconfirmed(7));
        assert_eq!(Cause::of(&unconfirmed, &blocked), Cause::Blocked);
        assert_eq!(Cause::of(&unconfirmed, &[]), Cause::Confirmation);
        // The legs' failures decide: mostly unconfirmed arrivals is
        // confirmation, whatever one blocked drive.
        let mixed: Vec<String> = [
            "arrived where 3_1 matches better",
            "no signature matches where the robot stopped",
            "blocked after 0.08 m of a step",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(Cause::of(&unconfirmed, &mixed), Cause::Confirmation);
        assert_eq!(Cause::of(&unconfirmed, &mixed[1..]), Cause::Blocked);
        assert_eq!(
            Cause::of(
                &NavError::Budget(std::time::Duration::from_secs(1)),
                &blocked
            ),
            Cause::Budget
        );
        assert_eq!(
            Cause::of(&NavError::Lost(LostReason::NoMatch { features: 0 }), &[]),
            Cause::Lost
        );
    }
}
