//! The simulated sonar: the Pioneer's ring hearing the world's walls and
//! boxes.
//!
//! The beam model: a transducer hears the nearest surface within its beam
//! ([`SonarRing::beam_half_width`] either side of its axis), found by casting
//! [`BEAM_RAYS`] rays across the beam through the floor plan, up to the
//! ring's maximum range. On top of that, each reading has a Gaussian error
//! (a fixed part and a part growing with the range) and, with a set
//! probability, misses its echo altogether and reads the maximum range, as a
//! Polaroid transducer does off a surface that reflects the pulse away.
//! Specular reflection is not traced otherwise.

use cataglyph_core::Pose2;
use cataglyph_robot_api::{SonarRanger, SonarRing};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::floorplan::Floorplan;
use super::SimRobotError;

/// Rays cast across one beam, edge to edge.
pub const BEAM_RAYS: usize = 9;

/// How the simulated sonar errs, and how fast it fires.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SonarNoise {
    /// Standard deviation of a reading, metres, at any range.
    pub sigma: f64,
    /// Standard deviation added per metre of range.
    pub sigma_per_metre: f64,
    /// Probability that a reading misses its echo (reads the maximum range).
    pub missed: f64,
    /// Transducers fired per tick of the simulated robot, in turn round the
    /// ring (the Pioneer: four per 100 ms SIP).
    pub per_tick: usize,
}

impl SonarNoise {
    /// Readings exactly as the beam model says, every transducer every
    /// tick: for tests that compare the sonar with the world.
    pub const NONE: SonarNoise = SonarNoise {
        sigma: 0.0,
        sigma_per_metre: 0.0,
        missed: 0.0,
        per_tick: usize::MAX,
    };

    /// Why the settings cannot work, if they cannot.
    pub fn validate(&self) -> Result<(), SimRobotError> {
        let bad = |what: &str, v: f64, max: f64| {
            (!(v.is_finite() && (0.0..=max).contains(&v)))
                .then(|| SimRobotError::Config(format!("sonar {what} {v} must be within 0..{max}")))
        };
        if let Some(e) = bad("sigma", self.sigma, 1.0)
            .or_else(|| bad("sigma per metre", self.sigma_per_metre, 1.0))
            .or_else(|| bad("missed-echo probability", self.missed, 1.0))
        {
            return Err(e);
        }
        if self.per_tick == 0 {
            return Err(SimRobotError::Config(
                "sonar readings per tick must be at least one".into(),
            ));
        }
        Ok(())
    }
}

impl Default for SonarNoise {
    /// A centimetre, one per cent of the range, one echo in fifty missed,
    /// four readings a tick.
    fn default() -> Self {
        SonarNoise {
            sigma: 0.01,
            sigma_per_metre: 0.01,
            missed: 0.02,
            per_tick: 4,
        }
    }
}

/// A sonar ring in a floor plan: implements [`SonarRanger`], for the
/// simulated robot and for the Pioneer simulator.
#[derive(Debug, Clone)]
pub struct SimSonar {
    ring: SonarRing,
    floor: Floorplan,
    noise: SonarNoise,
    rng: ChaCha8Rng,
}

impl SimSonar {
    /// The Pioneer 2AT's ring ([`SonarRing::p2at`]) in `floor`, its errors
    /// drawn from `seed`.
    pub fn new(floor: Floorplan, noise: SonarNoise, seed: u64) -> Result<Self, SimRobotError> {
        Self::with_ring(SonarRing::p2at(), floor, noise, seed)
    }

    /// Any ring in `floor`.
    pub fn with_ring(
        ring: SonarRing,
        floor: Floorplan,
        noise: SonarNoise,
        seed: u64,
    ) -> Result<Self, SimRobotError> {
        ring.check().map_err(SimRobotError::Config)?;
        noise.validate()?;
        Ok(Self {
            ring,
            floor,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The errors it reads with.
    pub fn noise(&self) -> SonarNoise {
        self.noise
    }

    /// What sonar `n` would hear at `truth` without errors: the nearest
    /// surface within the beam, `None` beyond the maximum range (or for a
    /// number the ring does not have).
    pub fn beam_range(&self, truth: Pose2, n: u8) -> Option<f64> {
        let t = self.ring.transducers.get(n as usize)?;
        let at = SonarRing::in_world(t, truth);
        let hw = self.ring.beam_half_width;
        let nearest = (0..BEAM_RAYS)
            .map(|k| {
                let f = k as f64 / (BEAM_RAYS - 1) as f64 * 2.0 - 1.0;
                self.floor.ray(at.x, at.y, at.heading + f * hw)
            })
            .fold(f64::INFINITY, f64::min);
        self.ring.is_echo(nearest).then_some(nearest)
    }
}

impl SonarRanger for SimSonar {
    fn ring(&self) -> &SonarRing {
        &self.ring
    }

    fn range(&mut self, truth: Pose2, n: u8) -> Option<f64> {
        // Both draws are made for every reading, so that the stream does not
        // depend on what the world looks like.
        let noise: f64 = self.rng.sample(StandardNormal);
        let miss = self.rng.gen_bool(self.noise.missed);
        let r = self.beam_range(truth, n)?;
        if miss {
            return None;
        }
        let sigma = self.noise.sigma + self.noise.sigma_per_metre * r;
        let read = (r + sigma * noise).max(0.0);
        self.ring.is_echo(read).then_some(read)
    }
}
