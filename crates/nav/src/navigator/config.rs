//! The settings of the loop: which homing signal directs a leg, and the
//! budgets, steps and thresholds.

use std::time::Duration;

use cataglyph_homing::{ElevationBand, HomingSignal};
use cataglyph_localize::LandmarkSource;

use crate::avoid::AvoidConfig;
use crate::heading::{HeadingConfig, HeadingMode};
use crate::motion::DriveConfig;
use crate::{ConfigProblem, NavError};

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
    /// Seed of the random steps.
    pub seed: u64,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            signal: HomingSignal::default(),
            arrival_parallax: 1f64.to_radians(),
            via_arrival_parallax: 2.5f64.to_radians(),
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
        Ok(())
    }
}
