//! One step of a leg, by a homing signal. Each signal is a type behind
//! [`StepSource`] ([`AlvStep`], [`SharedLandmarkStep`] for the matched ALV
//! and scale space, [`EssentialStep`]) and [`for_leg`] picks one for a leg,
//! so that a new signal is a new type here and a line in [`for_leg`]: the
//! loop around them (turning, driving, halving the
//! step, events) does not change.
//!
//! Arrival, per signal:
//! - the ALV (the paper's rule): the step, halved whenever the home vector
//!   turns back, falls below the arrival step;
//! - the essential matrix: the verified matches show no parallax (below the
//!   arrival parallax), or the ALV's rule;
//! - the matched ALV, the stable ALV and scale space: the verified matches
//!   show no parallax (the stable ALV also by its home vector's length);
//!   the halved step stops at half the arrival step instead of ending the
//!   leg, so that a reversal far from the place is not an arrival.

use cataglyph_core::angle::{angular_difference, wrap_pi};
use cataglyph_core::stability::StabilityModel;
use cataglyph_core::Feature;
use cataglyph_homing::{
    home_vector, ElevationBand, HomingController, HomingFailure, Snapshot, Step, StepKind,
};
use cataglyph_localize::{Hypothesis, LandmarkPair, LandmarkSource, PlaceEvidence};
use rand_chacha::ChaCha8Rng;

use super::{ArrivalRule, ArrivedBy, HomingSignal};
use crate::places::{in_band, matched_vector, scale_vector};
use crate::{MapProblem, NavError};

/// What a step sees: what the panorama shares with the target's signature,
/// the snapshot of its features in the homing band (aligned by the
/// heading), the heading, and the run's random numbers.
pub(super) struct StepInput<'a> {
    /// The panorama matched once against the target (when it has
    /// descriptors): shared landmarks and the verified geometry.
    pub evidence: Option<&'a PlaceEvidence>,
    /// The band's bearings with the heading.
    pub current: &'a Snapshot,
    /// The panorama's features (the stable ALV filters them).
    pub features: &'a [Feature],
    /// The heading, radians, in the map's frame (see [`crate::heading`]).
    pub heading: f64,
    /// Where dead reckoning puts the target from the robot, map frame,
    /// metres (east, north), when it runs and the target has a pose.
    pub reckoned: Option<[f64; 2]>,
    /// How far a verified direction may turn off the way to `reckoned`,
    /// radians, when odometry bounds it ([`super::OdometryGate::direction_allowed`]).
    pub direction_allowed: Option<f64>,
    /// The run's seeded random numbers (the paper's random steps).
    pub rng: &'a mut ChaCha8Rng,
}

/// Where to go next, in the map's frame.
pub(super) struct Move {
    /// Direction, radians counter-clockwise in the map's frame.
    pub direction: f64,
    /// A factor of the current step length.
    pub length: f64,
    /// Which of the paper's rules made an ALV step (`None`: another signal).
    pub kind: Option<StepKind>,
    /// The home vector's length, for an ALV step.
    pub home_magnitude: Option<f64>,
    /// The median parallax of the verified matches, radians, for an
    /// essential-matrix step.
    pub parallax: Option<f64>,
    /// The signal that made the step.
    pub signal: HomingSignal,
    /// Whether dead reckoning gave the direction.
    pub reckoned: bool,
    /// The verified direction that odometry refused, radians, map frame
    /// (the step is dead reckoning's, or the ALV's, instead).
    pub refused: Option<f64>,
}

impl Move {
    /// The move of an ALV step (`signal`: which ALV made it).
    fn of_alv(s: Step, signal: HomingSignal) -> Self {
        Move {
            direction: s.direction,
            length: s.length,
            kind: Some(s.kind),
            home_magnitude: s.home.map(|h| h.magnitude()),
            parallax: None,
            signal,
            reckoned: false,
            refused: None,
        }
    }

    /// A whole step (or what is left of it, of the nominal `step` metres)
    /// along `to`, the way to where dead reckoning puts the place.
    pub(super) fn reckoned(to: [f64; 2], step: f64, signal: HomingSignal) -> Self {
        let distance = to[0].hypot(to[1]);
        Move {
            direction: to[1].atan2(to[0]),
            length: (distance / step).min(1.0),
            kind: None,
            home_magnitude: None,
            parallax: None,
            signal,
            reckoned: true,
            refused: None,
        }
    }
}

/// What one step decided.
pub(super) enum Decision {
    /// The robot stands at the place (by the rule it says): the leg has
    /// arrived, and the panorama just taken (with descriptors) serves the
    /// confirmation.
    Arrived(ArrivedBy),
    /// Move.
    Move(Move),
    /// The leg cannot go on: why.
    Fail(String),
}

/// A homing signal: it directs the steps of one leg.
pub(super) trait StepSource {
    /// Whether its panoramas need descriptors (by default they do: the
    /// verified geometry says "arrived").
    fn needs_descriptors(&self) -> bool {
        true
    }
    /// Whether the halved step falling below the arrival step is an arrival
    /// (the ALV's rule); otherwise (the default) the step stops halving at
    /// half the arrival step and only the signal says "arrived".
    fn arrives_by_step(&self) -> bool {
        false
    }
    /// The next step from what the robot sees now.
    fn step(&mut self, input: StepInput<'_>) -> Result<Decision, NavError>;
}

/// The paper's ALV: the home vector (Eq. 5) of the band's bearings against the
/// place's, compass-aligned, with its zero-vector and empty-projection rules.
pub(super) struct AlvStep {
    controller: HomingController,
    home: Snapshot,
    place: String,
}

impl AlvStep {
    /// Homing to `home`, the snapshot of the place named `place`; at most
    /// `max_empty_in_row` empty projections in a row.
    pub fn new(home: Snapshot, place: &str, max_empty_in_row: u32) -> Self {
        Self {
            controller: HomingController::new(max_empty_in_row),
            home,
            place: place.to_string(),
        }
    }
}

impl StepSource for AlvStep {
    fn needs_descriptors(&self) -> bool {
        false
    }

    fn arrives_by_step(&self) -> bool {
        true
    }

    fn step(&mut self, input: StepInput<'_>) -> Result<Decision, NavError> {
        match self.controller.step(input.current, &self.home, input.rng) {
            Ok(s) => Ok(Decision::Move(Move::of_alv(s, HomingSignal::Alv))),
            Err(HomingFailure::EmptyHome) => Err(MapProblem::NoFeatures(self.place.clone()).into()),
            Err(e @ HomingFailure::EmptyProjections(_)) => Ok(Decision::Fail(e.to_string())),
        }
    }
}

/// When the verified geometry says the leg has arrived: the loop's rule
/// with the leg's parallax.
#[derive(Debug, Clone, Copy)]
pub(super) struct AtPlace {
    /// The rule.
    pub rule: ArrivalRule,
    /// Its parallax threshold, radians.
    pub parallax: f64,
}

impl AtPlace {
    /// Whether `h` puts the robot at the place: nearly every match is
    /// explained without a baseline ([`ArrivalRule::at_place`]); a few far
    /// features seen without parallax are not an arrival.
    fn holds(&self, h: &Hypothesis) -> bool {
        self.rule.at_place(h, self.parallax)
    }

    /// The verified geometry of the step's matching (if any) when it does
    /// not put the robot at the place; `None` when it does.
    fn unless_arrived<'a>(&self, input: &StepInput<'a>) -> Option<Option<&'a Hypothesis>> {
        let verified = input.evidence.and_then(|e| e.verified.as_ref());
        (!verified.is_some_and(|h| self.holds(h))).then_some(verified)
    }
}

/// The direction to the place from the essential matrix of the panorama
/// against the place's signature; arrived when nearly every match is
/// explained without a baseline ([`AtPlace`]). A step without a verified
/// match, or whose verified direction odometry refuses (farther off the way
/// to where dead reckoning puts the place than
/// [`StepInput::direction_allowed`]), heads for where dead reckoning puts
/// the place, when it runs and the leg allows it ([`DeadReckoning`]), and
/// is the ALV's otherwise.
pub(super) struct EssentialStep {
    arrival: AtPlace,
    reckoning: Option<DeadReckoning>,
    fallback: AlvStep,
}

/// How a step that nothing verified follows dead reckoning.
#[derive(Debug, Clone, Copy)]
pub(super) struct DeadReckoning {
    /// The nominal step, metres.
    pub step: f64,
    /// Arrived when dead reckoning puts the place this near, metres.
    pub within: f64,
}

impl EssentialStep {
    /// Homing to the leg's place, arrived by `arrival`; by `reckoning` (when
    /// given and dead reckoning runs), else by `fallback`, when nothing
    /// verifies.
    pub fn new(arrival: AtPlace, reckoning: Option<DeadReckoning>, fallback: AlvStep) -> Self {
        Self {
            arrival,
            reckoning,
            fallback,
        }
    }
}

impl StepSource for EssentialStep {
    fn arrives_by_step(&self) -> bool {
        true
    }

    fn step(&mut self, input: StepInput<'_>) -> Result<Decision, NavError> {
        let verified = input.evidence.and_then(|e| e.verified.as_ref());
        let mut refused = None;
        if let Some(h) = verified {
            if self.arrival.holds(h) {
                return Ok(Decision::Arrived(ArrivedBy::Geometry));
            }
            let direction = wrap_pi(h.direction + input.heading);
            let off = input
                .reckoned
                .zip(input.direction_allowed)
                .is_some_and(|(to, allowed)| {
                    angular_difference(direction, to[1].atan2(to[0])) > allowed
                });
            if !off {
                return Ok(Decision::Move(Move {
                    direction,
                    length: 1.0,
                    kind: None,
                    home_magnitude: None,
                    parallax: Some(h.parallax),
                    signal: HomingSignal::Essential,
                    reckoned: false,
                    refused: None,
                }));
            }
            refused = Some(direction);
        }
        let decision = match (self.reckoning, input.reckoned) {
            (Some(r), Some(to)) if to[0].hypot(to[1]) < r.within => {
                Decision::Arrived(ArrivedBy::Odometry)
            }
            (Some(r), Some(to)) => {
                Decision::Move(Move::reckoned(to, r.step, HomingSignal::Essential))
            }
            _ => self.fallback.step(input)?,
        };
        Ok(match decision {
            Decision::Move(m) => Decision::Move(Move { refused, ..m }),
            other => other,
        })
    }
}

/// A signal over the landmarks the panorama shares with the target's
/// signature: the matched ALV ([`matched_vector`]: the same landmarks on
/// both sides, so that the home vector descends a convex function whose
/// minimum is the place) or scale space ([`scale_vector`]). Arrival when the verified matches show
/// no parallax; a view without a shared landmark follows the paper's
/// empty-projection rule.
pub(super) struct SharedLandmarkStep {
    band: ElevationBand,
    landmarks: LandmarkSource,
    /// The compass heading the target's panorama was taken at.
    home_heading: f64,
    arrival: AtPlace,
    signal: HomingSignal,
    controller: HomingController,
}

impl StepSource for SharedLandmarkStep {
    fn step(&mut self, input: StepInput<'_>) -> Result<Decision, NavError> {
        // One matching (the loop's) serves the arrival check and the
        // landmarks.
        let Some(verified) = self.arrival.unless_arrived(&input) else {
            return Ok(Decision::Arrived(ArrivedBy::Geometry));
        };
        let shared: &[LandmarkPair] = match (self.landmarks, input.evidence, verified) {
            (LandmarkSource::Matches, Some(e), _) => &e.landmarks,
            (LandmarkSource::Inliers, _, Some(h)) => &h.landmarks,
            _ => &[],
        };
        let pairs: Vec<LandmarkPair> = shared
            .iter()
            .filter(|p| in_band(p, self.band))
            .cloned()
            .collect();
        let vector = match self.signal {
            HomingSignal::Scale => scale_vector(&pairs, input.heading),
            _ => matched_vector(&pairs, input.heading, self.home_heading),
        };
        Ok(controlled(
            self.controller.step_from(vector, input.rng),
            verified,
            self.signal,
        ))
    }
}

/// The decision of a step that the ALV's controller made on a signal's
/// home vector: the move, with the verified geometry's parallax, or why the
/// leg cannot go on.
fn controlled<E: std::fmt::Display>(
    step: Result<Step, E>,
    verified: Option<&Hypothesis>,
    signal: HomingSignal,
) -> Decision {
    match step {
        Ok(s) => Decision::Move(Move {
            parallax: verified.map(|h| h.parallax),
            ..Move::of_alv(s, signal)
        }),
        Err(e) => Decision::Fail(e.to_string()),
    }
}

/// The paper's future work: the ALV (Eq. 5) of the stable features only.
/// Both snapshots hold the features that the map's stability model calls
/// stable (the place's, chosen when the map was loaded, and the live
/// panorama's), in the band, compass-aligned: one rule on both sides.
/// Arrival when the verified matches show no parallax, as for the matched
/// ALV (the ALV's own reversal rule fires on the first reversal of a via
/// leg), or by its own rule: the home vector is shorter than it is at the
/// arrival radius from the place.
pub(super) struct StableAlvStep {
    model: StabilityModel,
    band: ElevationBand,
    home: Snapshot,
    /// Arrived when the home vector is shorter than this (its own rule).
    arrive_below: Option<f64>,
    place: String,
    arrival: AtPlace,
    controller: HomingController,
}

impl StepSource for StableAlvStep {
    fn step(&mut self, input: StepInput<'_>) -> Result<Decision, NavError> {
        let Some(verified) = self.arrival.unless_arrived(&input) else {
            return Ok(Decision::Arrived(ArrivedBy::Geometry));
        };
        if self.home.bearings.is_empty() {
            return Ok(Decision::Fail(format!(
                "place {} has no stable feature in the homing band",
                self.place
            )));
        }
        let stable = self
            .model
            .stable(input.features)
            .map_err(|e| MapProblem::NoStability(e.to_string()))?;
        let bearings: Vec<_> = stable.iter().map(|f| f.bearing).collect();
        let current = Snapshot::new(
            self.band.select(&bearings, |b| b).copied().collect(),
            input.heading,
        );
        // The home is not empty: no vector means an empty projection.
        let vector = home_vector(&current, &self.home).ok();
        if let (Some(limit), Some(v)) = (self.arrive_below, &vector) {
            if v.magnitude() < limit {
                return Ok(Decision::Arrived(ArrivedBy::HomeVector));
            }
        }
        Ok(controlled(
            self.controller.step_from(vector, input.rng),
            verified,
            HomingSignal::AlvStable,
        ))
    }
}

/// What a leg's step source is made from.
pub(super) struct Leg<'a> {
    /// The target's name.
    pub place: &'a str,
    /// Its snapshot in the homing band, with its compass heading.
    pub home: Snapshot,
    /// The homing band.
    pub band: ElevationBand,
    /// Which matches are the shared landmarks.
    pub landmarks: LandmarkSource,
    /// When the verified geometry says "arrived".
    pub arrival: AtPlace,
    /// Empty projections allowed in a row.
    pub max_empty_in_row: u32,
    /// For the stable ALV: the map's model and the place's snapshot.
    pub stable: Option<StableLeg>,
    /// For the essential signal: how a step that nothing verified follows
    /// dead reckoning (`None`: by the ALV).
    pub dead_reckoning: Option<DeadReckoning>,
}

/// What the stable ALV homes with on one leg.
pub(super) struct StableLeg {
    /// The map's stability model.
    pub model: StabilityModel,
    /// The place's stable features in the band, with its compass heading.
    pub home: Snapshot,
    /// Arrived when the home vector is shorter than this: its length per
    /// metre near the place times the arrival radius (`None`: the place has
    /// no neighbour to measure it by; the parallax rule alone).
    pub arrive_below: Option<f64>,
}

/// The step source of `signal` for `leg`; an error for the stable ALV on
/// a leg without the map's stability model.
pub(super) fn for_leg(signal: HomingSignal, leg: Leg<'_>) -> Result<Box<dyn StepSource>, NavError> {
    let home_heading = leg.home.heading;
    let alv = AlvStep::new(leg.home, leg.place, leg.max_empty_in_row);
    Ok(match signal {
        HomingSignal::Alv => Box::new(alv),
        HomingSignal::AlvStable => {
            let stable = leg.stable.ok_or_else(|| {
                MapProblem::NoStability("the leg was given no stability model".into())
            })?;
            Box::new(StableAlvStep {
                model: stable.model,
                band: leg.band,
                home: stable.home,
                arrive_below: stable.arrive_below,
                place: leg.place.to_string(),
                arrival: leg.arrival,
                controller: HomingController::new(leg.max_empty_in_row),
            })
        }
        HomingSignal::AlvMatched | HomingSignal::Scale => Box::new(SharedLandmarkStep {
            band: leg.band,
            landmarks: leg.landmarks,
            home_heading,
            arrival: leg.arrival,
            signal,
            controller: HomingController::new(leg.max_empty_in_row),
        }),
        HomingSignal::Essential => {
            Box::new(EssentialStep::new(leg.arrival, leg.dead_reckoning, alv))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_core::Bearing;
    use rand::SeedableRng;

    /// Three landmarks round the robot, turned by `turn` radians.
    fn ring(turn: f64) -> Snapshot {
        let bearings = [0.0, 1.0, 2.5]
            .iter()
            .map(|a| Bearing::new(turn + a, 0.0))
            .collect();
        Snapshot::new(bearings, 0.0)
    }

    fn essential(reckoning: Option<DeadReckoning>) -> EssentialStep {
        let arrival = AtPlace {
            rule: ArrivalRule::default(),
            parallax: 1f64.to_radians(),
        };
        EssentialStep::new(arrival, reckoning, AlvStep::new(ring(0.0), "p", 5))
    }

    /// The step of `source` with nothing verified (no evidence), the
    /// current view `ring(0.3)` and dead reckoning's `reckoned`.
    fn unverified(source: &mut EssentialStep, reckoned: Option<[f64; 2]>) -> Decision {
        let current = ring(0.3);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        source
            .step(StepInput {
                evidence: None,
                current: &current,
                features: &[],
                heading: 0.0,
                reckoned,
                direction_allowed: None,
                rng: &mut rng,
            })
            .unwrap()
    }

    const RECKONING: DeadReckoning = DeadReckoning {
        step: 0.25,
        within: 0.07,
    };

    #[test]
    fn nothing_verified_heads_for_where_dead_reckoning_puts_the_place() {
        let mut source = essential(Some(RECKONING));
        let Decision::Move(m) = unverified(&mut source, Some([0.6, 0.8])) else {
            panic!("a move");
        };
        assert!(m.reckoned && m.kind.is_none());
        assert!((m.direction - 0.8f64.atan2(0.6)).abs() < 1e-12);
        assert_eq!(m.length, 1.0, "a whole step: the place is a metre off");
        assert_eq!(m.signal, HomingSignal::Essential);
        // What is left of a step, when the place is nearer than one.
        let Decision::Move(m) = unverified(&mut source, Some([0.0, -0.1])) else {
            panic!("a move");
        };
        assert!((m.length - 0.4).abs() < 1e-12 && m.direction < 0.0);
        // Within the arrival step: arrived, for the confirmation to judge.
        assert!(matches!(
            unverified(&mut source, Some([0.05, 0.02])),
            Decision::Arrived(ArrivedBy::Odometry)
        ));
    }

    #[test]
    fn without_dead_reckoning_the_step_is_the_alvs() {
        for (reckoning, reckoned) in [(None, Some([0.6, 0.8])), (Some(RECKONING), None)] {
            let mut source = essential(reckoning);
            let Decision::Move(m) = unverified(&mut source, reckoned) else {
                panic!("a move");
            };
            assert!(
                !m.reckoned && m.kind.is_some(),
                "{reckoning:?} {reckoned:?}"
            );
            assert_eq!(m.signal, HomingSignal::Alv);
        }
    }

    /// A verified direction that points where odometry cannot put the
    /// place (a wrong copy matched, or the geometry's sign) is refused:
    /// the step heads where dead reckoning puts the place, and says what it
    /// refused; within the allowed angle the geometry steers.
    #[test]
    fn odometry_refuses_a_verified_direction_away_from_the_place() {
        let h = crate::navigator::config::tests::hypothesis(5.0, 8.0, 8, 8);
        let evidence = PlaceEvidence {
            landmarks: Vec::new(),
            verified: Some(h),
        };
        let current = ring(0.3);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut source = essential(Some(RECKONING));
        let mut step = |reckoned: [f64; 2], allowed: Option<f64>| {
            let Ok(Decision::Move(m)) = source.step(StepInput {
                evidence: Some(&evidence),
                current: &current,
                features: &[],
                heading: 0.0,
                reckoned: Some(reckoned),
                direction_allowed: allowed,
                rng: &mut rng,
            }) else {
                panic!("a move");
            };
            m
        };
        // The geometry says east (0), odometry puts the place a metre west.
        let allowed = Some(60f64.to_radians());
        let m = step([-1.0, 0.0], allowed);
        assert!(m.reckoned && m.refused == Some(0.0), "{:?}", m.refused);
        assert!((m.direction.abs() - std::f64::consts::PI).abs() < 1e-12);
        assert!(m.parallax.is_none());
        // North-east is within the angle: the geometry's east stands.
        let m = step([0.6, 0.6], allowed);
        assert!(!m.reckoned && m.refused.is_none() && m.direction == 0.0);
        // Without a bound on the way (the disc holds the robot): the same.
        let m = step([-1.0, 0.0], None);
        assert!(!m.reckoned && m.refused.is_none());
    }
}
