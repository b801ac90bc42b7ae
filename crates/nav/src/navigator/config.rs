//! The settings of the loop: which homing signal directs a leg, and the
//! budgets, steps and thresholds.

use std::time::Duration;

use cataglyph_homing::{ElevationBand, HomingSignal};
use cataglyph_localize::{Hypothesis, LandmarkSource};

use crate::avoid::AvoidConfig;
use crate::heading::{HeadingConfig, HeadingMode};
use crate::motion::DriveConfig;
use crate::{ConfigProblem, NavError};

/// When the verified geometry against a place says the robot stands there
/// (the arrival of the essential matrix, the matched ALV and scale space, and
/// localisation's "at the place").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ArrivalRule {
    /// The median parallax of the inliers is below the threshold and the
    /// inliers are at least half the matches.
    Median,
    /// [`Self::Median`], and the parallax looks like noise on every side: a
    /// fifth of the inliers (those nearest the robot) stay within twice the
    /// threshold, and at most one textured sector of the place's panorama
    /// is without an inlier ([`cataglyph_localize::Coverage`]). Repeating
    /// texture (a tiled floor, a facade) matches without parallax at a place
    /// a whole period away, but only on its own side of the panorama, while
    /// the landmarks that did not repeat keep their parallax.
    #[default]
    Spread,
}

impl ArrivalRule {
    /// Both, as named on the command line.
    pub const ALL: [ArrivalRule; 2] = [Self::Median, Self::Spread];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Median => "median",
            Self::Spread => "spread",
        }
    }

    /// Whether `h` puts the robot at its place, with `parallax` radians as
    /// the threshold.
    pub fn at_place(self, h: &Hypothesis, parallax: f64) -> bool {
        let median = h.parallax < parallax && 2 * h.inliers >= h.matches;
        match self {
            Self::Median => median,
            Self::Spread => {
                median && h.parallax_upper < 2.0 * parallax && h.coverage.unmatched() <= 1
            }
        }
    }
}

impl std::fmt::Display for ArrivalRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ArrivalRule {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| format!("arrival rule '{s}': expected median or spread"))
    }
}

/// How far odometry may put the robot from a place the images say it
/// stands at: `base + per_metre * d` metres, where `d` is what odometry
/// measured since the robot last stood at a place. The base covers where in
/// its arrival tolerance the robot stood then and the map's own error; the
/// part per metre, odometry's drift and the heading's error over the drive.
/// A claim beyond it is repeating texture matching a copy of itself (a
/// facade, a tiled floor, equal shelves): the images cannot tell copies
/// apart, odometry can.
///
/// The same disc bounds the way to a place: seen from farther than its
/// radius, the place lies within the angle the disc subtends round the way
/// to where odometry puts it, and a verified homing direction outside that
/// angle by more than `direction_margin` (the direction's own error) is
/// refused like a claim (the essential step then heads where dead
/// reckoning puts the place).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryGate {
    /// Metres allowed at the place itself.
    pub base: f64,
    /// Metres allowed per metre driven.
    pub per_metre: f64,
    /// Radians a verified direction may lie outside the disc's angle
    /// (`None`: directions are not gated).
    pub direction_margin: Option<f64>,
}

impl Default for OdometryGate {
    /// Half a metre at the place, a tenth of what was driven, directions
    /// within 30 degrees of the disc's angle.
    fn default() -> Self {
        Self {
            base: 0.5,
            per_metre: 0.1,
            direction_margin: Some(30f64.to_radians()),
        }
    }
}

impl OdometryGate {
    /// The distance allowed after `travelled` metres.
    pub fn allowed(&self, travelled: f64) -> f64 {
        self.base + self.per_metre * travelled
    }

    /// How far (radians) a verified direction to a place may turn off the
    /// way `to` (metres, map frame) to where odometry puts it, after
    /// `travelled` metres: the half-angle of the allowed disc round it and
    /// the margin; `None` (any direction) where the disc holds the robot or
    /// directions are not gated.
    pub fn direction_allowed(&self, to: [f64; 2], travelled: f64) -> Option<f64> {
        let margin = self.direction_margin?;
        let (distance, allowed) = (to[0].hypot(to[1]), self.allowed(travelled));
        (distance > allowed).then(|| (allowed / distance).asin() + margin)
    }
}

/// What the loop tries before it gives up (each a [`crate::navigator::Recovery`]
/// event when it is tried). [`Recoveries::none`] is the loop without them:
/// lost at the first panorama that matches no place, a leg given up at the
/// first blocked drive, a stop when every path is blocked. Replanning round
/// a failed leg is the loop's own: its `other-neighbour` event is said with
/// or without them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recoveries {
    /// A panorama that matches no place: the robot drives back towards the
    /// place it last stood at (by odometry), or half a metre the freest way
    /// when it knows none, and localises again; this many times in a run.
    pub relocalise_moves: u32,
    /// A drive blocked by contact, or refused because it was blocked from
    /// this spot before: the robot backs off a little, steps a third of a
    /// metre to the side and homes on; this many times in a leg.
    pub side_steps: u32,
    /// Every path to the goal crosses an edge blocked on this run: the
    /// edges blocked once are tried again (an edge blocked twice stays
    /// blocked), this many times in a run.
    pub retry_edges: u32,
    /// Localising again after a leg failed, with the goal among the verified
    /// places (where odometry allows): the robot homes to the goal directly.
    pub goal_in_view: bool,
    /// On the leg to the goal: when no signature matches where the homing
    /// signal arrived and odometry puts the robot within this many metres of
    /// the goal, the signal's arrival is taken (not confirmed); `None`:
    /// never.
    pub last_metre: Option<f64>,
}

impl Default for Recoveries {
    fn default() -> Self {
        Self {
            relocalise_moves: 3,
            side_steps: 2,
            retry_edges: 2,
            goal_in_view: true,
            last_metre: Some(1.0),
        }
    }
}

impl Recoveries {
    /// None of them.
    pub fn none() -> Self {
        Self {
            relocalise_moves: 0,
            side_steps: 0,
            retry_edges: 0,
            goal_in_view: false,
            last_metre: None,
        }
    }
}

/// Settings of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavConfig {
    /// What directs the legs and decides arrival.
    pub signal: HomingSignal,
    /// With [`HomingSignal::Essential`]: arrived at the goal when the median
    /// parallax to its signature is below this, radians.
    pub arrival_parallax: f64,
    /// The same at a place on the way.
    pub via_arrival_parallax: f64,
    /// How the verified geometry decides that the robot stands at a place.
    pub arrival_rule: ArrivalRule,
    /// Whether, and how far, odometry bounds where the images may put the
    /// robot (on maps whose places have poses); `None` takes the images'
    /// word.
    pub odometry_gate: Option<OdometryGate>,
    /// With [`HomingSignal::Essential`]: a step whose geometry does not
    /// verify heads for where dead reckoning puts the place (odometry since
    /// the last place the robot stood at, against the map's pose of the
    /// target) and arrives there by odometry, for the confirmation to
    /// judge; `false` takes the paper's ALV step instead. Without dead
    /// reckoning (a map without poses, no place stood at since the heading
    /// was lost or reset) the step is the ALV's either way.
    pub dead_reckoning: bool,
    /// With [`HomingSignal::AlvStable`]: arrived also when the home vector
    /// is shorter than it is at the arrival step from the place
    /// ([`crate::NavMap::stable_gradient`]); `false`: the verified geometry
    /// alone says "arrived".
    pub home_vector_arrival: bool,
    /// The nominal homing step, metres.
    pub step: f64,
    /// At the goal, the homing signal says "arrived" once the halved step is
    /// below this, metres.
    pub arrival_step: f64,
    /// The same at a place on the way (coarser: the next leg starts there).
    pub via_arrival_step: f64,
    /// Which features home (Section 4.2: a band about the horizon homes best).
    pub band: ElevationBand,
    /// Which matches count as the landmarks the matched ALV and scale space
    /// home on: every descriptor match (the default) or the verified
    /// geometry's inliers.
    pub landmarks: LandmarkSource,
    /// Where the heading comes from; `None`: fused when the robot's compass
    /// reads at the start, visual when it does not.
    pub heading: Option<HeadingMode>,
    /// The heading tracker's settings.
    pub heading_config: HeadingConfig,
    /// Empty projections in a row that a leg survives (the paper: five).
    pub max_empty_in_row: u32,
    /// Steps after which a leg has failed.
    pub max_steps_per_leg: u32,
    /// Global localisations after the first before the robot gives up.
    pub max_relocalisations: u32,
    /// The whole navigation's time budget.
    pub max_duration: Duration,
    /// Confirm each arrival by matching the place's signature.
    pub confirm: bool,
    /// A localisation whose best place is unambiguous and whose median
    /// parallax is below this (radians) puts the robot at that place without a
    /// homing leg.
    pub at_place_parallax: f64,
    /// How the base drives.
    pub drive: DriveConfig,
    /// How the robot keeps clear of what its sonar hears, when the base
    /// fires a sonar ring ([`crate::avoid`]); `None` drives blind even
    /// then.
    pub avoid: Option<AvoidConfig>,
    /// What the loop tries before it gives up.
    pub recovery: Recoveries,
    /// Seed of the random steps.
    pub seed: u64,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            signal: HomingSignal::default(),
            arrival_parallax: 1f64.to_radians(),
            via_arrival_parallax: 2.5f64.to_radians(),
            arrival_rule: ArrivalRule::default(),
            odometry_gate: Some(OdometryGate::default()),
            dead_reckoning: true,
            home_vector_arrival: true,
            step: 0.25,
            arrival_step: 0.07,
            via_arrival_step: 0.13,
            band: ElevationBand::AboutHorizon(10f64.to_radians()),
            landmarks: LandmarkSource::default(),
            heading: None,
            heading_config: HeadingConfig::default(),
            max_empty_in_row: 5,
            max_steps_per_leg: 40,
            max_relocalisations: 6,
            max_duration: Duration::from_secs(30 * 60),
            confirm: true,
            at_place_parallax: 1.5f64.to_radians(),
            drive: DriveConfig::default(),
            avoid: Some(AvoidConfig::default()),
            recovery: Recoveries::default(),
            seed: 1,
        }
    }
}

impl NavConfig {
    pub(super) fn check(&self) -> Result<(), NavError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.step) && positive(self.arrival_step) && positive(self.via_arrival_step))
        {
            return Err(ConfigProblem::Steps.into());
        }
        if self.arrival_step >= self.step || self.via_arrival_step >= self.step {
            return Err(ConfigProblem::ArrivalSteps {
                arrival: self.arrival_step,
                via: self.via_arrival_step,
                step: self.step,
            }
            .into());
        }
        if !(positive(self.arrival_parallax)
            && positive(self.via_arrival_parallax)
            && positive(self.at_place_parallax))
        {
            return Err(ConfigProblem::Parallaxes.into());
        }
        if let Some(g) = self.odometry_gate {
            let margin = g
                .direction_margin
                .is_none_or(|m| (0.0..=std::f64::consts::PI).contains(&m));
            if !(positive(g.base) && g.per_metre.is_finite() && g.per_metre >= 0.0 && margin) {
                return Err(ConfigProblem::OdometryGate.into());
            }
        }
        let h = &self.heading_config;
        if !(positive(h.max_odometry)
            && positive(h.gate)
            && h.gate_per_metre.is_finite()
            && h.gate_per_metre >= 0.0
            && h.bias_gain > 0.0
            && h.bias_gain <= 1.0
            && h.min_distinctness.is_finite())
        {
            return Err(ConfigProblem::Heading.into());
        }
        if !(positive(self.drive.speed) && positive(self.drive.creep)) {
            return Err(ConfigProblem::Speeds.into());
        }
        if let Some(a) = &self.avoid {
            a.check()?;
        }
        if self.recovery.last_metre.is_some_and(|m| !positive(m)) {
            return Err(ConfigProblem::LastMetre.into());
        }
        Ok(())
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use cataglyph_core::PlaceId;
    use cataglyph_localize::essential::RelativePose;
    use cataglyph_localize::Coverage;
    use nalgebra::{Rotation3, Vector3};

    /// A hypothesis of 80 inliers of 100 matches with these parallaxes
    /// (degrees) and coverage, the place straight ahead (direction 0).
    pub(in crate::navigator) fn hypothesis(
        median: f64,
        upper: f64,
        textured: u8,
        matched: u8,
    ) -> Hypothesis {
        Hypothesis {
            place: PlaceId(1),
            name: "p".into(),
            matches: 100,
            inliers: 80,
            probability: 1.0,
            heading: 0.0,
            direction: 0.0,
            parallax: median.to_radians(),
            parallax_upper: upper.to_radians(),
            coverage: Coverage { textured, matched },
            pose: RelativePose::new(Rotation3::identity(), Vector3::x_axis()),
            landmarks: Vec::new(),
        }
    }

    #[test]
    fn the_spread_rule_wants_no_parallax_on_every_side() {
        let threshold = 2.5f64.to_radians();
        let at_place = hypothesis(1.0, 2.0, 8, 8);
        // Repeating texture without parallax beside landmarks with it.
        let mixture = hypothesis(0.2, 8.5, 8, 8);
        // Without parallax, but from one side of the place only.
        let one_side = hypothesis(0.2, 0.4, 8, 5);
        for (h, median, spread) in [
            (&at_place, true, true),
            (&mixture, true, false),
            (&one_side, true, false),
        ] {
            assert_eq!(ArrivalRule::Median.at_place(h, threshold), median);
            assert_eq!(ArrivalRule::Spread.at_place(h, threshold), spread);
        }
        // One side lost (a box moved in front of it) is still an arrival.
        assert!(ArrivalRule::Spread.at_place(&hypothesis(1.0, 2.0, 8, 7), threshold));
        // Half the matches unexplained is no arrival by either rule.
        let mut few = hypothesis(1.0, 2.0, 8, 8);
        few.inliers = 40;
        few.matches = 100;
        assert!(!ArrivalRule::Median.at_place(&few, threshold));
        assert!(!ArrivalRule::Spread.at_place(&few, threshold));
        for r in ArrivalRule::ALL {
            assert_eq!(r.name().parse(), Ok(r));
        }
        assert!("mean".parse::<ArrivalRule>().is_err());
    }

    #[test]
    fn the_odometry_gate_widens_with_the_drive_and_refuses_nonsense() {
        let g = OdometryGate::default();
        assert_eq!(g.allowed(0.0), g.base);
        assert!((g.allowed(2.0) - (g.base + 2.0 * g.per_metre)).abs() < 1e-12);
        // Directions: from 1 m with half a metre allowed, 30 degrees of the
        // disc and the margin; none where the disc holds the robot.
        let m = g.direction_margin.unwrap();
        let a = g.direction_allowed([0.0, -1.0], 0.0).unwrap();
        assert!((a - (30f64.to_radians() + m)).abs() < 1e-12, "{a}");
        assert!(g.direction_allowed([0.3, 0.3], 0.0).is_none());
        assert!(g.direction_allowed([0.0, 3.0], 0.0).unwrap() < a);
        let ungated = OdometryGate {
            direction_margin: None,
            ..g
        };
        assert!(ungated.direction_allowed([0.0, -1.0], 0.0).is_none());
        for bad in [
            OdometryGate { base: 0.0, ..g },
            OdometryGate {
                per_metre: -0.1,
                ..g
            },
            OdometryGate {
                base: f64::NAN,
                ..g
            },
            OdometryGate {
                direction_margin: Some(-0.1),
                ..g
            },
            OdometryGate {
                direction_margin: Some(f64::NAN),
                ..g
            },
        ] {
            let config = NavConfig {
                odometry_gate: Some(bad),
                ..NavConfig::default()
            };
            assert!(config.check().is_err(), "{bad:?}");
        }
        let off = NavConfig {
            odometry_gate: None,
            ..NavConfig::default()
        };
        assert!(off.check().is_ok());
    }
}
