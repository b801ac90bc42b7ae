use std::f64::consts::TAU;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::{home_vector, HomeVector, HomingError, Snapshot};

/// Where the direction of a homing step came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// The home vector of Eq. 5.
    Home,
    /// The home vector was zero (current and home ALV equal): a small step of
    /// random direction, as the paper prescribes.
    RandomOnZero,
    /// The projection was empty: the previous step's direction again.
    PreviousOnEmpty,
    /// The projection was empty and there was no previous direction: a random one.
    RandomOnEmpty,
}

/// One homing step: a direction in the compass frame and a length as a fraction
/// of the nominal step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Compass-frame direction to move in, radians counter-clockwise.
    pub direction: f64,
    /// Fraction of the nominal step length, in `(0, 1]` (1 for a home step).
    pub length: f64,
    /// Where the direction came from.
    pub kind: StepKind,
    /// The home vector, when one was computed.
    pub home: Option<HomeVector>,
}

/// Why homing cannot go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HomingFailure {
    /// The home snapshot holds no feature: there is nothing to home to.
    #[error("the home snapshot holds no feature")]
    EmptyHome,
    /// The projection was empty more times in a row than allowed.
    #[error("the projection was empty {0} times in a row")]
    EmptyProjections(u32),
}

/// The paper's homing rules around Eq. 5: compute the home vector; when it is
/// zero, take a small random step; when the projection is empty, repeat the
/// previous direction (or a random one) at most `max_empty_in_row` times.
#[derive(Debug, Clone)]
pub struct HomingController {
    /// Largest number of empty projections in a row that homing survives (the
    /// paper: five).
    pub max_empty_in_row: u32,
    /// Home vectors not longer than this count as zero.
    pub zero_threshold: f64,
    previous: Option<f64>,
    empty_in_row: u32,
}

impl Default for HomingController {
    fn default() -> Self {
        Self::new(5)
    }
}

impl HomingController {
    /// A controller that fails after more than `max_empty_in_row` empty
    /// projections in a row.
    pub fn new(max_empty_in_row: u32) -> Self {
        Self {
            max_empty_in_row,
            zero_threshold: 1e-12,
            previous: None,
            empty_in_row: 0,
        }
    }

    /// Empty projections seen in a row so far.
    pub fn empty_in_row(&self) -> u32 {
        self.empty_in_row
    }

    /// The next step from the current snapshot towards `home`.
    pub fn step<R: Rng + ?Sized>(
        &mut self,
        current: &Snapshot,
        home: &Snapshot,
        rng: &mut R,
    ) -> Result<Step, HomingFailure> {
        match home_vector(current, home) {
            Err(HomingError::EmptyHome) => Err(HomingFailure::EmptyHome),
            // The other error of `home_vector`: the current projection is empty.
            Err(_) => self.step_from(None, rng),
            Ok(h) => self.step_from(Some(h), rng),
        }
    }

    /// The next step from a home vector computed elsewhere (for instance
    /// [`matched_home_vector`](crate::matched_home_vector)); `None` where the
    /// current view gave none (an empty projection, no correspondence), which
    /// the paper's empty-projection rule handles.
    pub fn step_from<R: Rng + ?Sized>(
        &mut self,
        vector: Option<HomeVector>,
        rng: &mut R,
    ) -> Result<Step, HomingFailure> {
        let Some(h) = vector else {
            self.empty_in_row += 1;
            if self.empty_in_row > self.max_empty_in_row {
                return Err(HomingFailure::EmptyProjections(self.empty_in_row));
            }
            return Ok(match self.previous {
                Some(direction) => Step {
                    direction,
                    length: 1.0,
                    kind: StepKind::PreviousOnEmpty,
                    home: None,
                },
                None => self.random(StepKind::RandomOnEmpty, None, rng),
            });
        };
        self.empty_in_row = 0;
        match h
            .direction()
            .filter(|_| h.magnitude() > self.zero_threshold)
        {
            Some(direction) => {
                self.previous = Some(direction);
                Ok(Step {
                    direction,
                    length: 1.0,
                    kind: StepKind::Home,
                    home: Some(h),
                })
            }
            None => Ok(self.random(StepKind::RandomOnZero, Some(h), rng)),
        }
    }

    fn random<R: Rng + ?Sized>(
        &mut self,
        kind: StepKind,
        home: Option<HomeVector>,
        rng: &mut R,
    ) -> Step {
        let direction = rng.gen_range(0.0..TAU);
        // (0, 1]: never a step of length zero.
        let length = 1.0 - rng.gen_range(0.0..1.0);
        Step {
            direction,
            length,
            kind,
            home,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_core::Bearing;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn snap(az: &[f64]) -> Snapshot {
        Snapshot::new(az.iter().map(|&a| Bearing::horizontal(a)).collect(), 0.0)
    }

    #[test]
    fn zero_vector_gives_a_reported_random_step() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut c = HomingController::default();
        let s = snap(&[0.1, 2.0, 4.0]);
        let step = c.step(&s, &s, &mut rng).unwrap();
        assert_eq!(step.kind, StepKind::RandomOnZero);
        assert!(step.length > 0.0 && step.length <= 1.0);
        assert!(step.home.unwrap().magnitude() < 1e-12);
    }

    #[test]
    fn empty_projections_repeat_then_fail() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut c = HomingController::new(5);
        let home = snap(&[0.0, 1.0]);
        let empty = Snapshot::default();
        // No previous direction: the first empty projection moves randomly.
        assert_eq!(
            c.step(&empty, &home, &mut rng).unwrap().kind,
            StepKind::RandomOnEmpty
        );
        let good = c.step(&snap(&[0.5, 1.5, 3.0]), &home, &mut rng).unwrap();
        assert_eq!(good.kind, StepKind::Home);
        for _ in 0..5 {
            let s = c.step(&empty, &home, &mut rng).unwrap();
            assert_eq!(s.kind, StepKind::PreviousOnEmpty);
            assert_eq!(s.direction, good.direction);
        }
        assert_eq!(
            c.step(&empty, &home, &mut rng),
            Err(HomingFailure::EmptyProjections(6))
        );
    }

    #[test]
    fn empty_home_fails_at_once() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut c = HomingController::default();
        assert_eq!(
            c.step(&snap(&[1.0]), &Snapshot::default(), &mut rng),
            Err(HomingFailure::EmptyHome)
        );
    }
}
