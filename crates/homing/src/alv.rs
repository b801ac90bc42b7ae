use cataglyph_core::Bearing;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Why no home vector could be computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HomingError {
    /// The current snapshot holds no feature: its ALV is undefined.
    #[error("the current projection holds no feature")]
    EmptyCurrent,
    /// The home snapshot holds no feature.
    #[error("the home snapshot holds no feature")]
    EmptyHome,
}

/// The features seen at one place, as bearings in the robot's frame, with the
/// compass heading the robot had when it took them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Snapshot {
    /// Feature bearings, azimuth relative to the robot's forward axis.
    pub bearings: Vec<Bearing>,
    /// Compass heading of the robot's forward axis at the time, radians.
    pub heading: f64,
}

impl Snapshot {
    /// A snapshot of `bearings` taken at compass `heading` (radians).
    pub fn new(bearings: Vec<Bearing>, heading: f64) -> Self {
        Self { bearings, heading }
    }

    /// Eq. 3 in the compass frame: the ALV of the bearings, turned by the heading
    /// so that snapshots taken facing different ways can be compared.
    pub fn compass_alv(&self) -> Option<AverageLandmarkVector> {
        AverageLandmarkVector::of(&self.bearings).map(|a| a.rotated(self.heading))
    }
}

/// Eq. 3: the average of the unit vectors towards the features, floor plane only
/// (the flat-world assumption of the paper: elevation is ignored).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AverageLandmarkVector(pub Vector2<f64>);

impl AverageLandmarkVector {
    /// The ALV of a set of bearings; `None` when the set is empty.
    pub fn of<'a>(bearings: impl IntoIterator<Item = &'a Bearing>) -> Option<Self> {
        let (sum, n) = bearings
            .into_iter()
            .fold((Vector2::zeros(), 0usize), |(s, n), b| {
                (s + b.floor_unit_vector(), n + 1)
            });
        (n > 0).then(|| Self(sum / n as f64))
    }

    /// Eq. 5 from this (current, compass-aligned) ALV to the `home` one.
    pub fn home_vector_to(&self, home: &AverageLandmarkVector) -> HomeVector {
        HomeVector(self.0 - home.0)
    }

    /// The same vector expressed in a frame turned `angle` radians clockwise,
    /// i.e. the vector rotated counter-clockwise by `angle`.
    pub fn rotated(&self, angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        let v = self.0;
        Self(Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y))
    }
}

/// Eq. 5: the vector from the current place towards home, in the compass frame.
///
/// Its length is not a distance (the ALV carries no depth); it shrinks towards
/// zero as the robot nears home.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HomeVector(pub Vector2<f64>);

impl HomeVector {
    /// Length of the vector (dimensionless).
    pub fn magnitude(&self) -> f64 {
        self.0.norm()
    }

    /// Direction in the compass frame, radians counter-clockwise; `None` for the
    /// zero vector, which gives no direction.
    pub fn direction(&self) -> Option<f64> {
        (self.0.norm_squared() > 0.0).then(|| self.0.y.atan2(self.0.x))
    }

    /// Direction relative to a robot whose compass heading is `heading`.
    pub fn direction_from_heading(&self, heading: f64) -> Option<f64> {
        self.direction()
            .map(|d| cataglyph_core::angle::wrap_pi(d - heading))
    }
}

/// Eq. 5: `ALV(current) - ALV(home)`, both aligned to the compass frame first.
pub fn home_vector(current: &Snapshot, home: &Snapshot) -> Result<HomeVector, HomingError> {
    let c = current.compass_alv().ok_or(HomingError::EmptyCurrent)?;
    let h = home.compass_alv().ok_or(HomingError::EmptyHome)?;
    Ok(c.home_vector_to(&h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};

    #[test]
    fn symmetric_constellation_has_zero_alv() {
        for n in [2usize, 3, 4, 7, 12] {
            let bearings: Vec<_> = (0..n)
                .map(|i| Bearing::new(0.3 + TAU * i as f64 / n as f64, 0.1 * i as f64))
                .collect();
            let alv = AverageLandmarkVector::of(&bearings).unwrap();
            assert!(alv.0.norm() < 1e-12, "n = {n}: {:?}", alv.0);
        }
        assert!(AverageLandmarkVector::of(&[]).is_none());
    }

    #[test]
    fn elevation_does_not_matter() {
        let a = AverageLandmarkVector::of(&[Bearing::new(0.5, 0.0)]).unwrap();
        let b = AverageLandmarkVector::of(&[Bearing::new(0.5, 1.2)]).unwrap();
        assert!((a.0 - b.0).norm() < 1e-12);
        assert!((a.0.norm() - 1.0).abs() < 1e-12);
    }

    /// Two landmarks at (0, 1) and (0, -1); home at the origin, robot at (-1, 0)
    /// facing +x: ALV(current) = (cos 45, 0), ALV(home) = 0; home vector +x.
    #[test]
    fn two_landmarks_by_hand() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let current = Snapshot::new(
            vec![
                Bearing::horizontal(PI / 4.0),
                Bearing::horizontal(-PI / 4.0),
            ],
            0.0,
        );
        let home = Snapshot::new(
            vec![
                Bearing::horizontal(FRAC_PI_2),
                Bearing::horizontal(-FRAC_PI_2),
            ],
            0.0,
        );
        let h = home_vector(&current, &home).unwrap();
        assert!((h.0 - Vector2::new(s, 0.0)).norm() < 1e-12);
        assert!(h.direction().unwrap().abs() < 1e-12);
    }

    #[test]
    fn compass_alignment_undoes_the_robot_turn() {
        // The same view taken facing +x and facing +y (heading 90 degrees): in the
        // robot's frame every bearing is 90 degrees smaller.
        let world = [0.2, 1.9, 3.1, 4.0];
        let facing_x = Snapshot::new(world.iter().map(|&a| Bearing::horizontal(a)).collect(), 0.0);
        let facing_y = Snapshot::new(
            world
                .iter()
                .map(|&a| Bearing::horizontal(a - FRAC_PI_2))
                .collect(),
            FRAC_PI_2,
        );
        let a = facing_x.compass_alv().unwrap();
        let b = facing_y.compass_alv().unwrap();
        assert!((a.0 - b.0).norm() < 1e-12);
        let h = home_vector(&facing_y, &facing_x).unwrap();
        assert!(h.magnitude() < 1e-12);
    }

    #[test]
    fn empty_snapshots_are_errors() {
        let full = Snapshot::new(vec![Bearing::horizontal(0.0)], 0.0);
        let empty = Snapshot::default();
        assert_eq!(home_vector(&empty, &full), Err(HomingError::EmptyCurrent));
        assert_eq!(home_vector(&full, &empty), Err(HomingError::EmptyHome));
    }

    #[test]
    fn direction_relative_to_heading() {
        let h = HomeVector(Vector2::new(0.0, 1.0));
        assert!((h.direction_from_heading(FRAC_PI_2).unwrap()).abs() < 1e-12);
        assert!(HomeVector(Vector2::zeros()).direction().is_none());
    }
}
