//! The loop: localise, plan, and home from node to node by a homing signal
//! ([`HomingSignal`]: the essential-matrix direction by default, the paper's
//! ALV, the ALV over the landmarks shared with the target's signature, or
//! scale space over them; each with its own arrival rule, see `step.rs`).
//!
//! States (see `docs/architecture.md`):
//! - **Localise**: a panorama with descriptors against every signature. No
//!   hypothesis: the robot moves and localises again (a few times; see
//!   **Recover**), then it is lost and stops. Otherwise, unless the robot
//!   clearly stands at the best place, it homes there first and checks the
//!   match there (the paper's strategy for ambiguous results). A place that
//!   a leg failed to reach is not chosen again until the robot has arrived
//!   somewhere (the next most likely place is).
//! - **Plan**: the shortest path of places to the goal, avoiding the edges
//!   that failed during this run.
//! - **Leg**: home to the next place in steps: panorama, direction, turn,
//!   drive. The step halves whenever the direction turns back (the robot
//!   passed the place). The direction is the signal's: the essential
//!   matrix's towards the place (by default; arrival when the verified
//!   matches show no parallax), the ALV home vector (Eq. 3, 5),
//!   compass-aligned, which says "arrived" when the step falls below the
//!   arrival step, or the matched ALV's or scale space's, which arrive by
//!   the parallax and whose step stops halving at half the arrival step.
//! - **Confirm**: the panorama at arrival matched against the place and its
//!   neighbours: the place itself must win. Another place winning, no match,
//!   a blocked drive or an exhausted step budget: the edge is blocked, the
//!   robot localises again and replans.
//! - **Recover** ([`Recoveries`], each a [`NavEvent::Recovery`]): a blocked
//!   drive steps aside and the leg goes on; the sonar backs off; no match
//!   moves the robot and localises again; no path left retries the edges
//!   blocked once; after a failed leg a goal in view is homed to directly;
//!   the goal's leg takes the signal's arrival in its last metre when no
//!   signature matches there.
//!
//! Every way out of [`Navigator::navigate`] stops the robot first.

use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

use cataglyph_core::angle::{angular_difference, wrap_pi};
use cataglyph_core::{Bearing, PlaceId, Pose2};
use cataglyph_homing::{ElevationBand, Snapshot, StepKind};
use cataglyph_localize::{Hypothesis, LandmarkPair};
use cataglyph_planner::{PlanError, Planner};
use cataglyph_robot_api::{Compass, MobileBase};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tokio::time::Instant;

mod config;
mod report;
mod step;

pub use cataglyph_homing::HomingSignal;
pub use config::{ArrivalRule, NavConfig, OdometryGate, Recoveries};
pub use report::{
    ArrivedBy, Claim, HeadingChange, LegReport, NavEvent, NavFailure, NavReport, Recovery,
    SonarStep,
};

use step::{for_leg, AtPlace, DeadReckoning, Decision, Leg, Move, StableLeg, StepInput};

use crate::avoid::{Guard, Way};
use crate::heading::{
    map_fix, visual_fix, Heading, HeadingMode, HeadingNote, HeadingTracker, VisualFix,
};
use crate::motion::{drive, drive_guarded, turn, DriveOutcome};
use crate::{LostReason, MapProblem, NavError, NavMap, Observation, PanoramaSource};

/// The robot as the loop sees it.
pub struct Robot<'a> {
    /// The base.
    pub base: &'a dyn MobileBase,
    /// The compass (read only when the heading mode uses it; one that never
    /// reads is a robot without a compass).
    pub compass: &'a dyn Compass,
    /// Where panoramas come from.
    pub panorama: &'a mut dyn PanoramaSource,
}

/// State updates the loop waits for a first compass reading (2 s of a
/// Pioneer's SIPs) before it has no heading.
const FIRST_READING_UPDATES: u32 = 20;

/// Whoever watches a run (progress lines, traces, logs, a live viewer): told
/// every event as it happens, and shown every panorama the loop takes. A
/// closure over events is one.
pub trait Watch: Send {
    /// An event, as it happens.
    fn event(&mut self, event: &NavEvent);

    /// A panorama the loop took, and what it matched in it; nothing by
    /// default.
    fn view(&mut self, view: &View<'_>) {
        let _ = view;
    }
}

impl<F: FnMut(&NavEvent) + Send> Watch for F {
    fn event(&mut self, event: &NavEvent) {
        self(event);
    }
}

/// Who watches a run.
pub type Observer<'a> = Box<dyn Watch + 'a>;

/// Two watchers of one run, `first` told first.
pub fn both<'a>(first: Observer<'a>, second: Observer<'a>) -> Observer<'a> {
    struct Both<'a>(Observer<'a>, Observer<'a>);
    impl Watch for Both<'_> {
        fn event(&mut self, event: &NavEvent) {
            self.0.event(event);
            self.1.event(event);
        }

        fn view(&mut self, view: &View<'_>) {
            self.0.view(view);
            self.1.view(view);
        }
    }
    Box::new(Both(first, second))
}

/// An observer of the events only: `f` with each.
pub fn on_events<'a>(f: impl FnMut(&NavEvent) + Send + 'a) -> Observer<'a> {
    Box::new(f)
}

/// Why the loop took a panorama.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewPurpose<'a> {
    /// To localise globally.
    Localise,
    /// For a homing step of leg `leg` (from 0) to the place `to`.
    Step {
        /// The leg's number.
        leg: usize,
        /// The target place.
        to: &'a str,
    },
    /// To confirm the arrival at `to`.
    Confirm {
        /// The place.
        to: &'a str,
    },
}

/// A panorama the loop took ([`Watch::view`]).
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// Why.
    pub purpose: ViewPurpose<'a>,
    /// Its features (and image, when the source keeps it).
    pub observation: &'a Observation,
    /// The place its features were matched against (the best one when
    /// localising), if any.
    pub place: Option<&'a str>,
    /// The live bearings (robot's frame) of the landmarks matched with that
    /// place: the verified ones when the geometry verified, else every
    /// descriptor match.
    pub matched: &'a [LandmarkPair],
    /// Whether the two-view geometry verified `matched`.
    pub verified: bool,
}

/// When a leg has arrived.
#[derive(Debug, Clone, Copy)]
struct Arrival {
    /// The halved step below which the robot has arrived, metres.
    step: f64,
    /// The parallax below which it has arrived, radians.
    parallax: f64,
    /// Whether the place is the goal.
    goal: bool,
}

/// What a run does.
#[derive(Debug, Clone, Copy)]
enum Task {
    /// Localise, plan, home node to node to the goal.
    Navigate,
    /// One homing leg to the place, from where the robot stands.
    Home,
}

/// How a leg ended, when it did not end in an error.
enum LegEnd {
    /// Arrived and confirmed (or confirmation off).
    Arrived,
    /// Arrived where another place matched better.
    Elsewhere(PlaceId),
    /// No arrival, or no match at arrival: localise again.
    Failed,
    /// A drive of the leg was blocked (or would have been: the same way from
    /// the same spot): localise again, and count the place's blocked legs.
    Blocked,
}

/// A guarded drive that the sonar stopped within this (metres) went
/// nowhere: the way counts as blocked.
const OBSTRUCTED_IN_PLACE: f64 = 0.01;
/// How far the robot backs off when the sonar hears no way on, metres ...
const BACK_OFF: f64 = 0.25;
/// ... and how often in one leg.
const MAX_BACK_OFFS: u32 = 2;
/// Arrivals that odometry did not allow before a leg fails.
const MAX_GATED_ARRIVALS: u32 = 4;
/// Within this distance of where a drive was blocked, metres ...
const SAME_SPOT: f64 = 0.2;
/// ... and this close to its heading, radians, a drive is not tried again.
const SAME_WAY: f64 = std::f64::consts::FRAC_PI_6;
/// A side step: back off this far (metres, at most what the blocked drive
/// covered, and at least [`SIDE_STEP_BACK_MIN`]) ...
const SIDE_STEP_BACK: f64 = 0.15;
/// ... (the robot came from there) ...
const SIDE_STEP_BACK_MIN: f64 = 0.05;
/// ... then this far square to the blocked way, metres.
const SIDE_STEP: f64 = 0.33;
/// The farthest a move to localise again drives, metres ...
const RELOCALISE_MOVE: f64 = 0.5;
/// ... back towards the place the robot last stood at, unless odometry puts
/// it within this of it, metres.
const AT_LAST_PLACE: f64 = 0.15;

/// The edges a run blocked, and how often.
#[derive(Default)]
struct EdgeBlocks(std::collections::HashMap<(PlaceId, PlaceId), u32>);

impl EdgeBlocks {
    /// Blocks the edge `a`-`b` in `planner`, and counts it.
    fn block(&mut self, planner: &mut Planner, a: PlaceId, b: PlaceId) -> Result<(), PlanError> {
        *self.0.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        planner.block(a, b)
    }

    /// Unblocks the edges of `planner` blocked once; those blocked more
    /// often stay blocked.
    fn retry(&self, planner: &mut Planner) -> Result<(), PlanError> {
        planner.unblock_all();
        for &(a, b) in self.0.iter().filter(|(_, &n)| n > 1).map(|(e, _)| e) {
            planner.block(a, b)?;
        }
        Ok(())
    }
}

/// The navigation loop over one map.
pub struct Navigator<'m> {
    map: &'m NavMap,
    config: NavConfig,
}

/// The state of one run.
struct Run<'r, 'a> {
    robot: Robot<'a>,
    observer: Option<Observer<'r>>,
    report: NavReport,
    rng: ChaCha8Rng,
    started: Instant,
    heading: HeadingTracker,
    /// Odometry poses (heading: the drive's) where a drive was blocked.
    blocked_spots: Vec<cataglyph_core::Pose2>,
    /// Legs to each place that ended blocked.
    blocked_legs: std::collections::HashMap<PlaceId, u32>,
    /// Places blocked at every approach (every edge to them blocked, one leg
    /// to them at least blocked by an obstacle): not localised at again.
    unreachable: Vec<PlaceId>,
    /// The sonar's guard, when the base fires a ring and avoidance is on
    /// (shared: a step holds it while the loop's state changes).
    guard: Option<Arc<Guard>>,
    /// Where odometry puts the robot since it last stood at a place with a
    /// pose; `None` before that, and after the heading was lost or reset.
    reckoning: Option<Reckoning>,
    /// The pose of the place the robot last stood at, when it has one.
    last_place: Option<Pose2>,
    /// Legs that failed or were blocked.
    failed_legs: u32,
    /// Moves to localise again made ([`Recoveries::relocalise_moves`]).
    relocalise_moves: u32,
    /// What the run may try before it gives up.
    recovery: Recoveries,
}

/// Dead reckoning in the map's frame from the last place the robot stood at.
#[derive(Debug, Clone, Copy)]
struct Reckoning {
    /// Where the robot is, map frame, metres.
    at: [f64; 2],
    /// The odometry pose when `at` was last brought up to date.
    odometry: Pose2,
    /// Metres odometry measured since the place.
    travelled: f64,
}

impl Run<'_, '_> {
    /// The heading now, from the compass (when the mode reads it), the
    /// odometry and `fix`; what the tracker noticed becomes an event.
    async fn heading(&mut self, fix: Option<VisualFix>) -> Result<Heading, NavError> {
        let mut compass = if self.heading.mode().uses_compass() {
            self.robot.compass.compass_heading()
        } else {
            None
        };
        // Before the first heading there is nothing for odometry to carry:
        // a compass that missed a reading gets a few more state updates.
        let mode = self.heading.mode();
        let fixed = fix.is_some() && mode.uses_images();
        if compass.is_none() && !fixed && mode.uses_compass() && !self.heading.has_heading() {
            for _ in 0..FIRST_READING_UPDATES {
                self.robot.base.next_state().await?;
                compass = self.robot.compass.compass_heading();
                if compass.is_some() {
                    break;
                }
            }
        }
        let odometry = self.robot.base.state().pose;
        let (heading, note) = self.heading.update(odometry, compass, fix)?;
        let change = match note {
            HeadingNote::None => None,
            HeadingNote::Lost => Some(HeadingChange::Lost),
            HeadingNote::Regained => Some(HeadingChange::Regained),
            HeadingNote::Outlier(off) => Some(HeadingChange::Outlier {
                off_deg: off.to_degrees(),
            }),
            HeadingNote::BiasReset(b) => Some(HeadingChange::BiasReset {
                bias_deg: b.to_degrees(),
            }),
        };
        if matches!(
            change,
            Some(HeadingChange::Lost | HeadingChange::BiasReset { .. })
        ) {
            // The frame dead reckoning turned odometry by is in doubt.
            self.reckoning = None;
        }
        if let Some(change) = change {
            self.emit(NavEvent::Heading {
                change,
                heading_deg: heading.value.to_degrees(),
                odometry_m: heading.odometry_m,
            });
        }
        Ok(heading)
    }

    /// The robot stands at `place` (a pose in the map, when it has one):
    /// dead reckoning starts again there.
    fn stands_at(&mut self, place: Option<Pose2>) {
        let odometry = self.robot.base.state().pose;
        self.last_place = place;
        self.reckoning = place.map(|p| Reckoning {
            at: [p.x, p.y],
            odometry,
            travelled: 0.0,
        });
    }

    /// Brings dead reckoning up to the odometry now, turned into the map's
    /// frame by the heading now.
    fn reckon(&mut self) {
        let now = self.robot.base.state().pose;
        let Some(heading) = self.heading.carried(now) else {
            return;
        };
        if let Some(r) = self.reckoning.as_mut() {
            let (dx, dy) = (now.x - r.odometry.x, now.y - r.odometry.y);
            let (sin, cos) = (heading - now.heading).sin_cos();
            r.at[0] += cos * dx - sin * dy;
            r.at[1] += sin * dx + cos * dy;
            r.travelled += dx.hypot(dy);
            r.odometry = now;
        }
    }

    fn show(&mut self, view: View<'_>) {
        if let Some(o) = self.observer.as_mut() {
            o.view(&view);
        }
    }

    /// Says that the loop tried `strategy` on the leg `leg` (to `to`, the
    /// leg's target or the goal), driving `driven_m` metres for it.
    fn recovered(&mut self, leg: usize, to: String, strategy: Recovery, driven_m: f64) {
        self.emit(NavEvent::Recovery {
            leg,
            to,
            strategy,
            driven_m,
        });
    }

    fn emit(&mut self, event: NavEvent) {
        tracing::info!(event = ?event, "navigation");
        if let Some(o) = self.observer.as_mut() {
            o.event(&event);
        }
        self.report.events.push(event);
    }
}

impl<'m> Navigator<'m> {
    /// A navigator over `map`.
    pub fn new(map: &'m NavMap, config: NavConfig) -> Result<Self, NavError> {
        config.check()?;
        if config.signal == HomingSignal::AlvStable {
            map.stability()?;
        }
        Ok(Self { map, config })
    }

    /// Drives `robot` to the place `goal` (an id of the map). Returns the
    /// report, or the failure with the report up to it; either way the robot
    /// has been sent STOP.
    pub async fn navigate<'r>(
        &self,
        robot: Robot<'_>,
        goal: PlaceId,
        observer: Option<Observer<'r>>,
    ) -> Result<NavReport, NavFailure> {
        self.execute(robot, goal, observer, Task::Navigate).await
    }

    /// Homes `robot` to the place `to` from where it stands: one leg by the
    /// homing signal alone, without localising first (and confirmed only
    /// when [`NavConfig::confirm`] is on). The catchment of a place is
    /// measured with it. A leg that does not arrive is
    /// [`LostReason::NotHome`]; either way the robot has been sent STOP.
    pub async fn home<'r>(
        &self,
        robot: Robot<'_>,
        to: PlaceId,
        observer: Option<Observer<'r>>,
    ) -> Result<NavReport, NavFailure> {
        self.execute(robot, to, observer, Task::Home).await
    }

    async fn execute<'r>(
        &self,
        robot: Robot<'_>,
        goal: PlaceId,
        observer: Option<Observer<'r>>,
        task: Task,
    ) -> Result<NavReport, NavFailure> {
        let compass_reads = robot.compass.compass_heading().is_some();
        let mode = self
            .config
            .heading
            .unwrap_or_else(|| HeadingMode::default_for(compass_reads));
        let guard = match self.config.avoid {
            Some(cfg) => Guard::of_base(robot.base, cfg),
            None => Ok(None),
        };
        let (guard, broken_ring) = match guard {
            Ok(g) => (g.map(Arc::new), None),
            Err(e) => (None, Some(e)),
        };
        let mut run = Run {
            guard,
            heading: HeadingTracker::new(mode, self.config.heading_config),
            robot,
            observer,
            report: NavReport {
                goal: self.name(goal),
                ..NavReport::default()
            },
            rng: ChaCha8Rng::seed_from_u64(self.config.seed),
            started: Instant::now(),
            blocked_spots: Vec::new(),
            blocked_legs: std::collections::HashMap::new(),
            unreachable: Vec::new(),
            reckoning: None,
            last_place: None,
            failed_legs: 0,
            relocalise_moves: 0,
            // A homing leg alone measures the signal: nothing else is tried.
            recovery: match task {
                Task::Navigate => self.config.recovery,
                Task::Home => Recoveries::none(),
            },
        };
        run.emit(NavEvent::HeadingMode {
            mode,
            by_default: self.config.heading.is_none(),
            compass_reads,
        });
        let result = match (broken_ring, task) {
            (Some(e), _) => Err(e),
            (None, Task::Navigate) => self.run(&mut run, goal).await,
            (None, Task::Home) => self.home_leg(&mut run, goal).await,
        };
        // Whatever happened, the robot stands still afterwards.
        let stopped = run.robot.base.stop().await;
        run.report.seconds = run.started.elapsed().as_secs_f64();
        let result = result.and_then(|()| stopped.map_err(NavError::from));
        match result {
            Ok(()) => {
                run.report.reached = true;
                Ok(run.report)
            }
            Err(error) => {
                run.report.failure = Some(error.to_string());
                run.emit(NavEvent::Stopped {
                    reason: error.to_string(),
                });
                Err(NavFailure {
                    error,
                    report: Box::new(run.report),
                })
            }
        }
    }

    async fn home_leg(&self, run: &mut Run<'_, '_>, to: PlaceId) -> Result<(), NavError> {
        if self.map.place(to).is_none() {
            return Err(MapProblem::NoPlaceId(to).into());
        }
        match self.leg(run, None, to, self.arrival(to, to)).await? {
            LegEnd::Arrived => Ok(()),
            _ => Err(LostReason::NotHome {
                place: self.name(to),
                why: run
                    .report
                    .legs
                    .last()
                    .and_then(|l| l.failure.clone())
                    .unwrap_or_else(|| "no arrival".into()),
            }
            .into()),
        }
    }

    fn name(&self, id: PlaceId) -> String {
        self.map
            .place(id)
            .map_or_else(|| format!("#{id}"), |p| p.name.clone())
    }

    /// When odometry bounds where the robot is and `place` has a pose: how
    /// far odometry puts the robot from it and how far it may be off, when
    /// that is farther ([`OdometryGate`]).
    fn implausible(&self, run: &Run<'_, '_>, place: PlaceId) -> Option<(f64, f64)> {
        let gate = self.config.odometry_gate?;
        let [dx, dy] = self.reckoned_to(run, place)?;
        let off = dx.hypot(dy);
        let allowed = gate.allowed(run.reckoning?.travelled);
        (off > allowed).then_some((off, allowed))
    }

    /// Whether the images may put the robot at `place` (said by an event
    /// when not).
    fn plausible(&self, run: &mut Run<'_, '_>, place: PlaceId, claim: Claim) -> bool {
        let Some((off_m, allowed_m)) = self.implausible(run, place) else {
            return true;
        };
        run.emit(NavEvent::Implausible {
            claim,
            place: self.name(place),
            off_m,
            allowed_m,
        });
        false
    }

    /// The map's pose of `place`.
    fn pose(&self, place: PlaceId) -> Option<Pose2> {
        self.map.place(place).and_then(|p| p.pose)
    }

    /// Where dead reckoning puts `place` from the robot, map frame, metres,
    /// when it runs and the place has a pose.
    fn reckoned_to(&self, run: &Run<'_, '_>, place: PlaceId) -> Option<[f64; 2]> {
        let (r, pose) = run.reckoning.zip(self.pose(place))?;
        Some([pose.x - r.at[0], pose.y - r.at[1]])
    }

    fn check_time(&self, run: &Run<'_, '_>) -> Result<(), NavError> {
        if run.started.elapsed() > self.config.max_duration {
            return Err(NavError::Budget(self.config.max_duration));
        }
        Ok(())
    }

    async fn run(&self, run: &mut Run<'_, '_>, goal: PlaceId) -> Result<(), NavError> {
        if self.map.place(goal).is_none() {
            return Err(MapProblem::NoPlaceId(goal).into());
        }
        let mut planner = self.map.planner().clone();
        let mut at: Option<PlaceId> = None;
        let mut localisations = 0u32;
        // Places a leg failed to reach since the robot last arrived at one
        // (a box in the way, a place too close to a wall for the robot's
        // body): localisation does not send the robot there again.
        let mut unreached: Vec<PlaceId> = Vec::new();
        // How often each edge was blocked on this run (lower id first).
        let mut edge_blocks = EdgeBlocks::default();
        let mut retries = 0u32;
        // The last leg that failed: (from, to).
        let mut failed: Option<(PlaceId, PlaceId)> = None;
        loop {
            self.check_time(run)?;
            let current = match at {
                Some(p) => p,
                None => {
                    if localisations > self.config.max_relocalisations {
                        return Err(LostReason::Unconfirmed(localisations).into());
                    }
                    localisations += 1;
                    at = self.localise(run, goal, &mut unreached).await?;
                    continue;
                }
            };
            if current == goal {
                run.emit(NavEvent::Reached {
                    goal: self.name(goal),
                });
                return Ok(());
            }
            let route = match planner.plan(current, goal) {
                Ok(r) => r,
                Err(PlanError::Blocked { .. }) if retries < run.recovery.retry_edges => {
                    retries += 1;
                    edge_blocks.retry(&mut planner)?;
                    run.recovered(
                        run.report.legs.len(),
                        self.name(goal),
                        Recovery::RetryEdges,
                        0.0,
                    );
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            run.emit(NavEvent::Planned {
                path: route.places.iter().map(|&p| self.name(p)).collect(),
                length: route.length,
            });
            if let Some((before, place)) = failed.take() {
                let k = route.places.iter().position(|&p| p == place);
                if let Some(via) = k.filter(|&k| k > 0).map(|k| route.places[k - 1]) {
                    if via != before {
                        run.recovered(
                            run.report.legs.len(),
                            self.name(place),
                            Recovery::OtherNeighbour,
                            0.0,
                        );
                    }
                }
            }
            let mut from = current;
            for &next in &route.places[1..] {
                self.check_time(run)?;
                let arrival = self.arrival(next, goal);
                match self.leg(run, Some(from), next, arrival).await? {
                    LegEnd::Arrived => {
                        from = next;
                        at = Some(next);
                        unreached.clear();
                    }
                    LegEnd::Elsewhere(p) => {
                        edge_blocks.block(&mut planner, from, next)?;
                        at = Some(p);
                        unreached.clear();
                        break;
                    }
                    LegEnd::Failed => {
                        edge_blocks.block(&mut planner, from, next)?;
                        failed = Some((from, next));
                        unreached.push(next);
                        at = None;
                        break;
                    }
                    LegEnd::Blocked => {
                        edge_blocks.block(&mut planner, from, next)?;
                        failed = Some((from, next));
                        let every = self
                            .map
                            .neighbours(next)
                            .iter()
                            .all(|&n| planner.is_blocked(next, n));
                        self.blocked_leg(run, next, goal, every)?;
                        unreached.push(next);
                        at = None;
                        break;
                    }
                }
            }
        }
    }

    fn arrival(&self, place: PlaceId, goal: PlaceId) -> Arrival {
        if place == goal {
            Arrival {
                step: self.config.arrival_step,
                parallax: self.config.arrival_parallax,
                goal: true,
            }
        } else {
            Arrival {
                step: self.config.via_arrival_step,
                parallax: self.config.via_arrival_parallax,
                goal: false,
            }
        }
    }

    /// Global localisation; then, unless the robot clearly stands at the best
    /// place, a homing leg there with its check. The best place is the most
    /// likely one not in `unreached` (the most likely of all when every
    /// verified place is); a place the leg fails to reach joins `unreached`.
    /// The place the robot is at, or `None` when the check failed (localise
    /// again).
    async fn localise(
        &self,
        run: &mut Run<'_, '_>,
        goal: PlaceId,
        unreached: &mut Vec<PlaceId>,
    ) -> Result<Option<PlaceId>, NavError> {
        let obs = run.robot.panorama.acquire(true).await?;
        let loc = self.map.recognizer().localize(&obs.features)?;
        let Some(first) = loc.best() else {
            if run.relocalise_moves < run.recovery.relocalise_moves {
                run.relocalise_moves += 1;
                let driven_m = self.move_to_localise(run).await?;
                run.recovered(
                    run.report.legs.len(),
                    self.name(goal),
                    Recovery::Relocalise,
                    driven_m,
                );
                return Ok(None);
            }
            return Err(LostReason::NoMatch {
                features: obs.features.len(),
            }
            .into());
        };
        run.reckon();
        let reachable: Vec<&Hypothesis> = loc
            .hypotheses
            .iter()
            .filter(|h| !unreached.contains(&h.place) && !run.unreachable.contains(&h.place))
            .collect();
        // Where odometry can be, the best such place; the images' best when
        // odometry allows none (it is lost, then, not the images).
        let plausible = reachable
            .iter()
            .position(|h| self.implausible(run, h.place).is_none());
        if let Some(k) = plausible {
            for h in &reachable[..k] {
                self.plausible(run, h.place, Claim::Localisation);
            }
        }
        let mut best = plausible
            .map(|k| reachable[k])
            .or(reachable.first().copied())
            .unwrap_or(first);
        // After a failed leg, a goal in view is homed to directly.
        if run.recovery.goal_in_view && run.failed_legs > 0 && best.place != goal {
            let in_view = reachable
                .iter()
                .copied()
                .find(|h| h.place == goal && self.implausible(run, goal).is_none());
            if let Some(h) = in_view {
                run.recovered(
                    run.report.legs.len(),
                    self.name(goal),
                    Recovery::GoalInView,
                    0.0,
                );
                best = h;
            }
        }
        // Second choice is a guess among the ambiguous: the robot goes there
        // and checks.
        let ambiguous = loc.ambiguous || best.place != first.place;
        run.show(View {
            purpose: ViewPurpose::Localise,
            observation: &obs,
            place: Some(&best.name),
            matched: &best.landmarks,
            verified: true,
        });
        let (place, parallax) = (best.place, best.parallax);
        // The best place's geometry gives the heading (a visual fix).
        let fix = self
            .map
            .place(place)
            .map(|p| VisualFix::Map(map_fix(p, best)));
        run.heading(fix).await?;
        let homing_there = ambiguous
            || !self
                .config
                .arrival_rule
                .at_place(best, self.config.at_place_parallax);
        run.emit(NavEvent::Localised {
            place: best.name.clone(),
            inliers: best.inliers,
            probability: best.probability,
            ambiguous,
            parallax_deg: parallax.to_degrees(),
            homing_there,
        });
        if !homing_there {
            run.report.path.push(self.name(place));
            run.stands_at(self.pose(place));
            return Ok(Some(place));
        }
        let arrival = self.arrival(place, goal);
        Ok(match self.leg(run, None, place, arrival).await? {
            LegEnd::Arrived => {
                unreached.clear();
                Some(place)
            }
            LegEnd::Elsewhere(p) => {
                unreached.clear();
                Some(p)
            }
            LegEnd::Failed => {
                unreached.push(place);
                None
            }
            LegEnd::Blocked => {
                self.blocked_leg(run, place, goal, false)?;
                unreached.push(place);
                None
            }
        })
    }

    /// A leg to `place` ended blocked; `every`: every edge to it is blocked
    /// now. Then the place is unreachable (said by an event; the goal's is
    /// the end).
    fn blocked_leg(
        &self,
        run: &mut Run<'_, '_>,
        place: PlaceId,
        goal: PlaceId,
        every: bool,
    ) -> Result<(), NavError> {
        let legs = run.blocked_legs.entry(place).or_insert(0);
        *legs += 1;
        let legs = *legs;
        if !every {
            return Ok(());
        }
        if !run.unreachable.contains(&place) {
            run.unreachable.push(place);
            run.emit(NavEvent::Unreachable {
                place: self.name(place),
                blocked_legs: legs,
            });
        }
        // Also when the edges to it were tried again.
        if place == goal {
            return Err(LostReason::Unreachable {
                place: self.name(place),
                blocked_legs: legs,
            }
            .into());
        }
        Ok(())
    }

    /// Homes to `to` and confirms the arrival.
    async fn leg(
        &self,
        run: &mut Run<'_, '_>,
        from: Option<PlaceId>,
        to: PlaceId,
        arrival: Arrival,
    ) -> Result<LegEnd, NavError> {
        let leg = run.report.legs.len();
        let began = Instant::now();
        let target = self.map.place(to).ok_or(MapProblem::NoPlaceId(to))?;
        let band = self.config.band;
        let home = Snapshot::new(in_band(&target.bearings, band), target.compass);
        if home.bearings.is_empty() {
            return Err(MapProblem::NoFeatureInBand(target.name.clone()).into());
        }
        run.report.path.push(target.name.clone());
        let mut source = for_leg(
            self.config.signal,
            Leg {
                place: &target.name,
                home,
                band,
                landmarks: self.config.landmarks,
                arrival: AtPlace {
                    rule: self.config.arrival_rule,
                    parallax: arrival.parallax,
                },
                max_empty_in_row: self.config.max_empty_in_row,
                stable: match self.config.signal {
                    HomingSignal::AlvStable => Some(StableLeg {
                        model: self.map.stability()?.clone(),
                        home: Snapshot::new(
                            in_band(target.stable.as_deref().unwrap_or_default(), band),
                            target.compass,
                        ),
                        arrive_below: self
                            .map
                            .stable_gradient(to, band)
                            .filter(|_| self.config.home_vector_arrival)
                            .map(|g| g * arrival.step),
                    }),
                    _ => None,
                },
                dead_reckoning: self.config.dead_reckoning.then_some(DeadReckoning {
                    step: self.config.step,
                    within: arrival.step,
                }),
            },
        )?;
        let visual = run.heading.mode().uses_images();
        // Fixes from the verified geometry need descriptors; with a strip at
        // the place and a signal that needs none, the image-difference
        // compass does without.
        let describe = source.needs_descriptors() || (visual && target.strip.is_none());
        let mut step_length = self.config.step;
        let mut previous: Option<f64> = None;
        let mut steps = 0u32;
        // The panorama at arrival, when it was taken with descriptors: the
        // confirmation needs no other.
        let mut at_arrival = None;
        let mut blocked = false;
        let mut backed_off = 0u32;
        let mut side_steps = 0u32;
        // Arrivals that odometry did not allow.
        let mut gated = 0u32;
        let mut arrived_by = None;
        let failure = loop {
            self.check_time(run)?;
            if steps >= self.config.max_steps_per_leg {
                break Some(format!("no arrival in {steps} steps"));
            }
            let obs = run.robot.panorama.acquire(describe).await?;
            // One matching against the target serves the signal and the
            // heading.
            let evidence = if describe {
                Some(self.map.recognizer().against(&obs.features, to)?)
            } else {
                None
            };
            let verified = evidence.as_ref().and_then(|e| e.verified.as_ref());
            run.show(View {
                purpose: ViewPurpose::Step {
                    leg,
                    to: &target.name,
                },
                observation: &obs,
                place: evidence.as_ref().map(|_| target.name.as_str()),
                matched: match (verified, &evidence) {
                    (Some(h), _) => &h.landmarks,
                    (None, Some(e)) => &e.landmarks,
                    (None, None) => &[],
                },
                verified: verified.is_some(),
            });
            let fix = if visual {
                visual_fix(
                    target,
                    verified,
                    obs.strip.as_ref(),
                    self.config.heading_config.min_distinctness,
                )
            } else {
                None
            };
            let heading = run.heading(fix).await?;
            run.reckon();
            let bearings: Vec<Bearing> = obs.features.iter().map(|f| f.bearing).collect();
            let current = Snapshot::new(in_band(&bearings, band), heading.value);
            let to_place = self.reckoned_to(run, to);
            let direction_allowed = self
                .config
                .odometry_gate
                .zip(to_place)
                .zip(run.reckoning)
                .and_then(|((g, r), at)| g.direction_allowed(r, at.travelled));
            let decided = source.step(StepInput {
                evidence: evidence.as_ref(),
                current: &current,
                features: &obs.features,
                heading: heading.value,
                reckoned: to_place,
                direction_allowed,
                rng: &mut run.rng,
            })?;
            let Move {
                direction,
                length,
                kind,
                home_magnitude,
                parallax,
                signal,
                reckoned,
                refused,
            } = match decided {
                Decision::Arrived(by) if self.plausible(run, to, Claim::Arrival) => {
                    at_arrival = Some(obs);
                    arrived_by = Some(by);
                    break None;
                }
                Decision::Arrived(_) => {
                    match self.reckoned_step(to_place, &mut gated, &mut step_length) {
                        Ok(m) => m,
                        Err(why) => break Some(why),
                    }
                }
                Decision::Fail(why) => break Some(why),
                Decision::Move(m) => m,
            };
            let directed = matches!(kind, None | Some(StepKind::Home));
            let (mut direction, mut length, mut reckoned) = (direction, length, reckoned);
            if directed {
                // The signal turned back: the robot passed the place.
                if previous.is_some_and(|p| angular_difference(direction, p) > FRAC_PI_2) {
                    step_length /= 2.0;
                }
                if step_length < arrival.step {
                    if source.arrives_by_step() {
                        if self.plausible(run, to, Claim::Arrival) {
                            arrived_by = Some(ArrivedBy::Step);
                            break None;
                        }
                        match self.reckoned_step(to_place, &mut gated, &mut step_length) {
                            Ok(m) => {
                                (direction, length, reckoned) = (m.direction, m.length, true);
                            }
                            Err(why) => break Some(why),
                        }
                    } else {
                        step_length = step_length.max(arrival.step / 2.0);
                    }
                }
            }
            let mut distance = step_length * length;
            // The homing direction in the robot's frame, and the way the
            // sonar leaves (the same without a guard).
            let wanted = wrap_pi(direction - heading.value);
            let (way, sonar) = match run.guard.clone() {
                None => (wanted, None),
                Some(g) => {
                    let rest = g.settle(run.robot.base, &self.config.drive).await?;
                    match g.way(&rest, wanted, distance) {
                        Way::Clear { free } => (wanted, Some(SonarStep::new(direction, free))),
                        Way::Detour { direction: d, free } => {
                            let mut s = SonarStep::new(direction, free);
                            s.detour = true;
                            (d, Some(s))
                        }
                        Way::Short { direction: d, free } => {
                            // As far as the way is free, short of the echo.
                            distance = distance.min(free - g.config().stop_gap);
                            let mut s = SonarStep::new(direction, free);
                            s.detour = d != wanted;
                            s.short = true;
                            (d, Some(s))
                        }
                        Way::Blocked { best } => {
                            let here = rest.pose;
                            run.blocked_spots.push(cataglyph_core::Pose2::new(
                                here.x,
                                here.y,
                                here.heading + wanted,
                            ));
                            if self
                                .back_off(run, &g, leg, &target.name, &mut backed_off)
                                .await?
                                || self
                                    .side_step(run, leg, &target.name, 0.0, &mut side_steps)
                                    .await?
                            {
                                continue;
                            }
                            blocked = true;
                            break Some(format!(
                                "blocked: the sonar hears no way within {:.0} degrees of the homing direction ({best:.2} m free at most)",
                                g.config().max_detour.to_degrees()
                            ));
                        }
                    }
                }
            };
            turn(run.robot.base, way, &self.config.drive).await?;
            // Never the same way into the same obstacle from the same spot.
            let here = run.robot.base.state().pose;
            if run.blocked_spots.iter().any(|s| {
                (s.x - here.x).hypot(s.y - here.y) < SAME_SPOT
                    && angular_difference(s.heading, here.heading) < SAME_WAY
            }) {
                if self
                    .side_step(run, leg, &target.name, 0.0, &mut side_steps)
                    .await?
                {
                    continue;
                }
                blocked = true;
                break Some("blocked: a drive this way from here was blocked before".into());
            }
            let outcome = self.drive_watched(run, distance).await?;
            steps += 1;
            let driven = outcome.driven();
            let sonar = sonar.map(|mut s| {
                s.obstructed = matches!(outcome, DriveOutcome::Obstructed(_));
                s
            });
            run.emit(NavEvent::Step {
                leg,
                to: target.name.clone(),
                step: steps,
                signal,
                kind,
                reckoned,
                refused_deg: refused.map(f64::to_degrees),
                parallax_deg: parallax.map(f64::to_degrees),
                direction_deg: wrap_pi(heading.value + way).to_degrees(),
                heading_deg: heading.value.to_degrees(),
                heading_source: heading.source,
                driven_m: driven,
                contact: matches!(outcome, DriveOutcome::Blocked(_)),
                features: current.bearings.len(),
                home_magnitude,
                sonar,
            });
            match outcome {
                DriveOutcome::Blocked(d) => {
                    run.blocked_spots.push(here);
                    if self
                        .side_step(run, leg, &target.name, d, &mut side_steps)
                        .await?
                    {
                        continue;
                    }
                    blocked = true;
                    break Some(format!("blocked after {d:.2} m of a step"));
                }
                // Stopped by the sonar before it went anywhere: as blocked,
                // without the contact.
                DriveOutcome::Obstructed(d) if d < OBSTRUCTED_IN_PLACE => {
                    run.blocked_spots.push(here);
                    if let Some(g) = run.guard.clone() {
                        if self
                            .back_off(run, &g, leg, &target.name, &mut backed_off)
                            .await?
                        {
                            continue;
                        }
                    }
                    if self
                        .side_step(run, leg, &target.name, d, &mut side_steps)
                        .await?
                    {
                        continue;
                    }
                    blocked = true;
                    break Some(format!(
                        "blocked: the sonar stopped the drive after {d:.2} m"
                    ));
                }
                _ => {}
            }
            previous = directed.then_some(direction);
        };
        let (end, confirmed, failure) = match failure {
            Some(f) if blocked => (LegEnd::Blocked, false, Some(f)),
            Some(f) => (LegEnd::Failed, false, Some(f)),
            None if !self.config.confirm => (LegEnd::Arrived, false, None),
            None => self.confirm(run, to, at_arrival).await?,
        };
        let (end, failure) = match end {
            LegEnd::Failed if arrival.goal && arrived_by.is_some() && self.last_metre(run, to) => {
                run.recovered(leg, target.name.clone(), Recovery::LastMetre, 0.0);
                (LegEnd::Arrived, None)
            }
            end => (end, failure),
        };
        if matches!(end, LegEnd::Failed | LegEnd::Blocked) {
            run.failed_legs += 1;
        }
        match end {
            LegEnd::Arrived => run.stands_at(self.pose(to)),
            LegEnd::Elsewhere(p) => run.stands_at(self.pose(p)),
            LegEnd::Failed | LegEnd::Blocked => {}
        }
        let report = LegReport {
            from: from.map(|f| self.name(f)),
            to: target.name.clone(),
            steps,
            seconds: began.elapsed().as_secs_f64(),
            confirmed,
            failure,
            arrived_by,
        };
        run.report.legs.push(report.clone());
        run.emit(NavEvent::Leg(report));
        Ok(end)
    }

    /// The step after an arrival that odometry did not allow: a whole step
    /// (or what is left) towards where odometry puts the place, the halving
    /// begun again. A leg fails after [`MAX_GATED_ARRIVALS`] of them: the
    /// images keep saying "arrived" where odometry says the robot is not.
    /// `to_place`: where dead reckoning puts the place
    /// ([`Self::reckoned_to`]).
    fn reckoned_step(
        &self,
        to_place: Option<[f64; 2]>,
        gated: &mut u32,
        step_length: &mut f64,
    ) -> Result<Move, String> {
        *gated += 1;
        let Some([dx, dy]) = to_place else {
            return Err("odometry did not allow the arrival".into());
        };
        if *gated > MAX_GATED_ARRIVALS {
            return Err(format!(
                "the images said \"arrived\" {} times where odometry puts the robot {:.2} m from the place",
                *gated,
                dx.hypot(dy)
            ));
        }
        *step_length = self.config.step;
        Ok(Move::reckoned(
            [dx, dy],
            self.config.step,
            self.config.signal,
        ))
    }

    /// The sonar's recovery: backs the robot straight off by [`BACK_OFF`]
    /// when the ring hears the way back free for it and the leg has backed
    /// off fewer than [`MAX_BACK_OFFS`] times (`tries`, counted here), and
    /// says so; whether it did.
    async fn back_off(
        &self,
        run: &mut Run<'_, '_>,
        guard: &Guard,
        leg: usize,
        to: &str,
        tries: &mut u32,
    ) -> Result<bool, NavError> {
        if *tries >= MAX_BACK_OFFS {
            return Ok(false);
        }
        let rest = guard.settle(run.robot.base, &self.config.drive).await?;
        if guard.ahead(&rest, true) < BACK_OFF {
            return Ok(false);
        }
        let outcome =
            drive_guarded(run.robot.base, -BACK_OFF, &self.config.drive, Some(guard)).await?;
        let driven_m = outcome.driven();
        run.recovered(leg, to.to_string(), Recovery::BackOff, driven_m);
        let backed =
            !matches!(outcome, DriveOutcome::Blocked(_)) && driven_m >= OBSTRUCTED_IN_PLACE;
        *tries += u32::from(backed);
        Ok(backed)
    }

    /// Whether odometry puts the robot within the last metre of recovery
    /// ([`Recoveries::last_metre`]) of `to`.
    fn last_metre(&self, run: &mut Run<'_, '_>, to: PlaceId) -> bool {
        run.reckon();
        match (run.recovery.last_metre, run.reckoning, self.pose(to)) {
            (Some(m), Some(r), Some(p)) => (p.x - r.at[0]).hypot(p.y - r.at[1]) <= m,
            _ => false,
        }
    }

    /// Turns by `way` (robot frame) and drives `distance` metres (negative:
    /// backwards), watched by the sonar when there is one.
    async fn drive_way(
        &self,
        run: &Run<'_, '_>,
        way: f64,
        distance: f64,
    ) -> Result<DriveOutcome, NavError> {
        turn(run.robot.base, way, &self.config.drive).await?;
        self.drive_watched(run, distance).await
    }

    /// Drives `distance` metres the way the robot faces (negative:
    /// backwards): with the sonar, after the ring was heard again facing
    /// that way, guarded by it; without, blind.
    async fn drive_watched(
        &self,
        run: &Run<'_, '_>,
        distance: f64,
    ) -> Result<DriveOutcome, NavError> {
        let drive_cfg = &self.config.drive;
        match &run.guard {
            Some(g) => {
                g.settle(run.robot.base, drive_cfg).await?;
                drive_guarded(run.robot.base, distance, drive_cfg, Some(g.as_ref())).await
            }
            None => drive(run.robot.base, distance, drive_cfg).await,
        }
    }

    /// The side step of a blocked drive that covered `covered` metres:
    /// backs off a little (the way it came), then steps [`SIDE_STEP`]
    /// square to the way it faced: the side the sonar hears freer, or a
    /// seeded coin's without one; says so. Whether it did (at most
    /// [`Recoveries::side_steps`] in a leg, `tries` counted here).
    async fn side_step(
        &self,
        run: &mut Run<'_, '_>,
        leg: usize,
        to: &str,
        covered: f64,
        tries: &mut u32,
    ) -> Result<bool, NavError> {
        if *tries >= run.recovery.side_steps {
            return Ok(false);
        }
        *tries += 1;
        let back = covered.clamp(SIDE_STEP_BACK_MIN, SIDE_STEP_BACK);
        let backed = self.drive_way(run, 0.0, -back).await?.driven();
        let side = match run.guard.clone() {
            Some(g) => {
                let rest = g.settle(run.robot.base, &self.config.drive).await?;
                g.freest(&rest, [-FRAC_PI_2, FRAC_PI_2])
                    .unwrap_or(FRAC_PI_2)
            }
            None if run.rng.gen_bool(0.5) => FRAC_PI_2,
            None => -FRAC_PI_2,
        };
        let stepped = self.drive_way(run, side, SIDE_STEP).await?.driven();
        run.recovered(
            leg,
            to.to_string(),
            Recovery::SideStep,
            backed.abs() + stepped.abs(),
        );
        Ok(true)
    }

    /// The move before localising again where no place matched: back towards
    /// the place the robot last stood at, as far as odometry puts it (at
    /// most [`RELOCALISE_MOVE`]); without one (or standing on it), that far
    /// the way the sonar hears freest, or a seeded random way without a
    /// sonar. The metres driven.
    async fn move_to_localise(&self, run: &mut Run<'_, '_>) -> Result<f64, NavError> {
        run.reckon();
        let heading = run.heading(None).await?.value;
        let back = match (run.reckoning, run.last_place) {
            (Some(r), Some(p)) => {
                let (dx, dy) = (p.x - r.at[0], p.y - r.at[1]);
                let d = dx.hypot(dy);
                (d > AT_LAST_PLACE).then(|| (wrap_pi(dy.atan2(dx) - heading), d))
            }
            _ => None,
        };
        let (way, distance) = match (back, run.guard.clone()) {
            (Some((way, d)), _) => (way, d.min(RELOCALISE_MOVE)),
            (None, Some(g)) => {
                let rest = g.settle(run.robot.base, &self.config.drive).await?;
                let way = g
                    .freest(
                        &rest,
                        (0..12).map(|k| wrap_pi(f64::from(k) * std::f64::consts::PI / 6.0)),
                    )
                    .unwrap_or(0.0);
                (way, RELOCALISE_MOVE)
            }
            (None, None) => (
                run.rng
                    .gen_range(-std::f64::consts::PI..std::f64::consts::PI),
                RELOCALISE_MOVE,
            ),
        };
        Ok(self.drive_way(run, way, distance).await?.driven().abs())
    }

    /// Matches the panorama where the robot stopped against `to` and its
    /// neighbours.
    async fn confirm(
        &self,
        run: &mut Run<'_, '_>,
        to: PlaceId,
        taken: Option<Observation>,
    ) -> Result<(LegEnd, bool, Option<String>), NavError> {
        let obs = match taken {
            Some(o) => o,
            None => run.robot.panorama.acquire(true).await?,
        };
        let mut candidates = vec![to];
        candidates.extend(self.map.neighbours(to));
        let loc = self
            .map
            .recognizer()
            .localize_among(&obs.features, &candidates)?;
        let name = self.name(to);
        run.reckon();
        // The best match where odometry allows the robot to be.
        let best = loc
            .hypotheses
            .iter()
            .find(|h| self.plausible(run, h.place, Claim::Confirmation));
        run.show(View {
            purpose: ViewPurpose::Confirm { to: &name },
            observation: &obs,
            place: best.map(|h| h.name.as_str()),
            matched: best.map_or(&[], |h| &h.landmarks),
            verified: best.is_some(),
        });
        Ok(match best {
            Some(h) if h.place == to => (LegEnd::Arrived, true, None),
            Some(h) => (
                LegEnd::Elsewhere(h.place),
                false,
                Some(format!("arrived where {} matches better", h.name)),
            ),
            None if loc.best().is_some() => (
                LegEnd::Failed,
                false,
                Some("no signature matches where odometry puts the robot".into()),
            ),
            None => (
                LegEnd::Failed,
                false,
                Some("no signature matches where the robot stopped".into()),
            ),
        })
    }
}

fn in_band(bearings: &[Bearing], band: ElevationBand) -> Vec<Bearing> {
    band.select(bearings, |b| b).copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::DriveConfig;

    #[test]
    fn settings_that_cannot_work_are_refused() {
        assert!(NavConfig::default().check().is_ok());
        let bad = [
            NavConfig {
                step: 0.0,
                ..NavConfig::default()
            },
            NavConfig {
                arrival_step: 0.3,
                ..NavConfig::default()
            },
            NavConfig {
                arrival_parallax: f64::NAN,
                ..NavConfig::default()
            },
            NavConfig {
                drive: DriveConfig {
                    speed: -0.1,
                    ..DriveConfig::default()
                },
                ..NavConfig::default()
            },
            NavConfig {
                recovery: Recoveries {
                    last_metre: Some(-1.0),
                    ..Recoveries::default()
                },
                ..NavConfig::default()
            },
        ];
        for c in bad {
            let e = c.check().unwrap_err();
            assert!(matches!(e, NavError::Config(_)), "{e}");
        }
        let plain = NavConfig {
            recovery: Recoveries::none(),
            ..NavConfig::default()
        };
        assert!(plain.check().is_ok());
    }

    /// A line of four places, 0-1-2-3.
    fn line() -> Planner {
        Planner::new(
            (0..4).map(|i| (PlaceId(i), format!("{i}"), None)),
            (0..3).map(|i| (PlaceId(i), PlaceId(i + 1), Some(1.0))),
        )
        .unwrap()
    }

    #[test]
    fn edges_blocked_once_are_tried_again_and_those_blocked_twice_are_not() {
        let mut planner = line();
        let mut blocks = EdgeBlocks::default();
        blocks.block(&mut planner, PlaceId(1), PlaceId(2)).unwrap();
        blocks.block(&mut planner, PlaceId(3), PlaceId(2)).unwrap();
        assert!(matches!(
            planner.plan(PlaceId(0), PlaceId(3)),
            Err(PlanError::Blocked { blocked: 2, .. })
        ));
        blocks.retry(&mut planner).unwrap();
        assert_eq!(
            planner.plan(PlaceId(0), PlaceId(3)).unwrap().places.len(),
            4
        );
        // Blocked again (either way round): the edge 2-3 has failed twice.
        blocks.block(&mut planner, PlaceId(2), PlaceId(3)).unwrap();
        blocks.retry(&mut planner).unwrap();
        assert!(planner.is_blocked(PlaceId(3), PlaceId(2)));
        assert!(!planner.is_blocked(PlaceId(1), PlaceId(2)));
        assert!(planner.plan(PlaceId(0), PlaceId(3)).is_err());
    }
}
