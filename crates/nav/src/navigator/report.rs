//! What the loop tells: an event as each thing happens, the report of a run,
//! and the failure that carries the report so far.

use cataglyph_homing::StepKind;
use serde::Serialize;

use super::HomingSignal;
use crate::heading::{HeadingMode, HeadingSource};
use crate::NavError;

/// What the loop did, event by event (also emitted through `tracing`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum NavEvent {
    /// Where the run's heading comes from, said once at the start.
    HeadingMode {
        /// The mode.
        mode: HeadingMode,
        /// Whether it is the default (not asked for).
        by_default: bool,
        /// Whether the robot's compass gave a reading at the start.
        compass_reads: bool,
    },
    /// A global localisation.
    Localised {
        /// The best place.
        place: String,
        /// Its verified inliers.
        inliers: usize,
        /// Its share of all hypotheses' inliers.
        probability: f64,
        /// Whether the second best was close.
        ambiguous: bool,
        /// Median parallax, degrees (near 0: the robot stands at the place).
        parallax_deg: f64,
        /// Whether a homing leg to the place follows.
        homing_there: bool,
    },
    /// A path to the goal.
    Planned {
        /// The places, from where the robot is to the goal.
        path: Vec<String>,
        /// Its length (the graph's weights), metres where poses are known.
        length: f64,
    },
    /// A homing step.
    Step {
        /// The leg's number, from 0.
        leg: usize,
        /// The target place.
        to: String,
        /// The step's number in the leg, from 1.
        step: u32,
        /// What gave its direction.
        signal: HomingSignal,
        /// With the ALV: which of the paper's rules made the step.
        kind: Option<StepKind>,
        /// Whether dead reckoning gave its direction (nothing verified, the
        /// verified direction pointed where odometry cannot put the target,
        /// or the images said "arrived" where odometry did not allow it).
        reckoned: bool,
        /// The verified geometry's direction that odometry refused, degrees,
        /// map frame (`direction_deg` is the one the step took instead).
        refused_deg: Option<f64>,
        /// With the essential matrix: the median parallax to the target, degrees.
        parallax_deg: Option<f64>,
        /// Its direction in the map's frame, degrees.
        direction_deg: f64,
        /// The heading the robot steered by, degrees, map frame.
        heading_deg: f64,
        /// Where that heading came from.
        heading_source: HeadingSource,
        /// The length driven, metres (odometry).
        driven_m: f64,
        /// Whether the drive ended against an obstacle (a stalled wheel, a
        /// bumper).
        contact: bool,
        /// Features in the band.
        features: usize,
        /// Length of the home vector, when one was computed.
        home_magnitude: Option<f64>,
        /// What the sonar made of the step, when the base fires a ring and
        /// avoidance is on.
        sonar: Option<SonarStep>,
    },
    /// The heading source changed its state (see [`HeadingChange`]).
    Heading {
        /// What happened.
        change: HeadingChange,
        /// The heading now, degrees, map frame.
        heading_deg: f64,
        /// Metres driven on odometry alone so far.
        odometry_m: f64,
    },
    /// A leg ended.
    Leg(LegReport),
    /// A place is blocked at every approach: every edge to it is blocked,
    /// the last by an obstacle; localisation no longer sends the robot there.
    Unreachable {
        /// The place.
        place: String,
        /// Its legs that ended blocked.
        blocked_legs: u32,
    },
    /// Instead of giving a leg (or the run) up, the loop tried another way
    /// on.
    Recovery {
        /// The leg's number, from 0 (for a recovery between legs: the number
        /// the next leg will have).
        leg: usize,
        /// The place it concerns: the leg's target, or the goal.
        to: String,
        /// What it tried.
        strategy: Recovery,
        /// Metres it drove for it (odometry).
        driven_m: f64,
    },
    /// What the images said puts the robot at a place farther from where
    /// odometry puts it (since the last place it stood at) than odometry can
    /// be wrong ([`crate::navigator::OdometryGate`]): repeating texture
    /// matched a copy. The loop does not take it.
    Implausible {
        /// What the images said.
        claim: Claim,
        /// The place they put the robot at.
        place: String,
        /// How far odometry puts the robot from that place, metres.
        off_m: f64,
        /// How far odometry may be off by now, metres.
        allowed_m: f64,
    },
    /// The goal's signature confirmed where the robot stands.
    Reached {
        /// The goal.
        goal: String,
    },
    /// The loop stopped the robot short of the goal.
    Stopped {
        /// Why.
        reason: String,
    },
}

/// What the images claimed in a [`NavEvent::Implausible`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Claim {
    /// The homing signal said the leg had arrived: the leg homes on, a step
    /// towards where odometry puts the place.
    Arrival,
    /// The confirmation's best place: the next plausible one is taken.
    Confirmation,
    /// Global localisation's best place: the next plausible one is taken.
    Localisation,
}

/// What the loop tries before it gives a leg up ([`NavEvent::Recovery`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recovery {
    /// The sonar heard no way on: the robot backed straight off, where the
    /// ring heard the way back free, and homes on from there.
    BackOff,
    /// A drive was blocked (or refused: blocked from this spot before): the
    /// robot backed off a little and stepped aside, and homes on from there.
    SideStep,
    /// No place matched the panorama: the robot drove back towards the
    /// place it last stood at (or the freest way) to localise again there.
    Relocalise,
    /// A leg to the place failed: the new path approaches it from another
    /// neighbour.
    OtherNeighbour,
    /// Every path to the goal crossed a blocked edge: the edges blocked once
    /// are tried again.
    RetryEdges,
    /// Localising after a failed leg, the goal verified among the places:
    /// the robot homes to the goal directly.
    GoalInView,
    /// No signature matched where the homing signal arrived at the goal,
    /// and odometry puts the robot within the last metre of it: the
    /// signal's arrival is taken.
    LastMetre,
}

/// What the sonar made of a homing step ([`NavEvent::Step`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SonarStep {
    /// The direction the homing signal wanted, degrees, map frame (the
    /// step's `direction_deg` is the one driven).
    pub wanted_deg: f64,
    /// Whether the way driven turned off the wanted one, round an echo.
    pub detour: bool,
    /// Whether the step was cut short to the way's free length (no
    /// direction was free for the whole step).
    pub short: bool,
    /// How far the way driven was free when the step began, metres; `None`
    /// when no echo was in it.
    pub free_m: Option<f64>,
    /// Whether the sonar stopped the drive short of the step.
    pub obstructed: bool,
}

impl SonarStep {
    /// A step the homing signal wanted along `wanted` (radians, map frame),
    /// its way free for `free` metres (infinite: no echo in it).
    pub(super) fn new(wanted: f64, free: f64) -> Self {
        SonarStep {
            wanted_deg: wanted.to_degrees(),
            detour: false,
            short: false,
            free_m: free.is_finite().then_some(free),
            obstructed: false,
        }
    }
}

/// What the heading source did ([`NavEvent::Heading`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "change", rename_all = "kebab-case")]
pub enum HeadingChange {
    /// No compass reading and no visual fix: the heading is odometry's until
    /// one comes back (for a set distance at most).
    Lost,
    /// A reading or a fix again.
    Regained,
    /// Fused: a visual fix disagreed with the corrected compass and was set
    /// aside.
    Outlier {
        /// Fix minus corrected compass, degrees.
        off_deg: f64,
    },
    /// Fused: fixes agreed on a new compass bias.
    BiasReset {
        /// The new bias, degrees.
        bias_deg: f64,
    },
}

/// One leg: homing from one place (or from where the robot was localised) to
/// the next.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LegReport {
    /// The place the leg began at; `None` for the leg after a localisation.
    pub from: Option<String>,
    /// The target.
    pub to: String,
    /// Homing steps driven.
    pub steps: u32,
    /// Seconds it took.
    pub seconds: f64,
    /// Whether the target's signature confirmed the arrival.
    pub confirmed: bool,
    /// Why the leg failed, if it did.
    pub failure: Option<String>,
    /// What said "arrived", when something did (before the confirmation).
    pub arrived_by: Option<ArrivedBy>,
}

/// What ended a leg's homing as an arrival ([`LegReport::arrived_by`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArrivedBy {
    /// The verified geometry against the place
    /// ([`crate::navigator::ArrivalRule`]).
    Geometry,
    /// The halved step fell below the arrival step (the ALV's rule).
    Step,
    /// The homing signal's own rule: the stable ALV's home vector became
    /// shorter than it is at the arrival radius from the place
    /// ([`crate::NavMap::stable_gradient`]).
    HomeVector,
    /// Nothing verified, and dead reckoning put the robot at the place
    /// ([`crate::NavConfig::dead_reckoning`]).
    Odometry,
}

/// The account of one navigation.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct NavReport {
    /// Whether the robot reached the goal (arrival confirmed, or homed to
    /// without confirmation when confirmation is off).
    pub reached: bool,
    /// The goal place.
    pub goal: String,
    /// The places the robot homed to, in order (the first: where it was
    /// localised).
    pub path: Vec<String>,
    /// The legs.
    pub legs: Vec<LegReport>,
    /// Everything that happened.
    pub events: Vec<NavEvent>,
    /// Why the navigation stopped short, if it did.
    pub failure: Option<String>,
    /// Seconds the navigation took.
    pub seconds: f64,
}

/// A navigation that stopped short: the error, and the report up to there.
#[derive(Debug)]
pub struct NavFailure {
    /// What stopped it.
    pub error: NavError,
    /// What happened until then.
    pub report: Box<NavReport>,
}

impl std::fmt::Display for NavFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error.fmt(f)
    }
}

impl std::error::Error for NavFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}
