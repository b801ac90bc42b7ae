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
    /// No landmark of the current view corresponds to one of the home view.
    #[error("no feature of the current view corresponds to one of the home snapshot")]
    NoCorrespondence,
    /// A correspondence names a bearing that its snapshot does not have.
    #[error("correspondence ({current}, {home}) names a bearing past the end of a snapshot")]
    BadCorrespondence {
        /// The index into the current snapshot.
        current: usize,
        /// The index into the home snapshot.
        home: usize,
    },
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
        Self(rotate(self.0, angle))
    }
}

/// `v` turned counter-clockwise by `angle` radians.
fn rotate(v: Vector2<f64>, angle: f64) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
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

    /// The vector turned counter-clockwise by `angle` radians: from a view's
    /// own frame into the compass frame by the view's heading.
    pub fn rotated(&self, angle: f64) -> Self {
        Self(rotate(self.0, angle))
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

/// Eq. 5 over corresponding landmarks only: `pairs` joins the index of a
/// bearing of `current` to the index of the same landmark's bearing in
/// `home` (by descriptor matching on a robot, by identity in a simulation),
/// and both ALVs are taken over the joined landmarks alone, so that the two
/// sides average the same landmarks. A landmark joined twice counts twice.
///
/// Why this brings the robot home, where the plain ALV of two different
/// feature sets need not: for one set of landmarks `L_i` seen from `x`,
/// `ALV(x) = -grad f(x)` with `f(x) = mean |L_i - x|`, so the home vector
/// `ALV(x) - ALV(h) = -grad g(x)` with `g(x) = f(x) + ALV(h) . x`. `g` is
/// convex (a sum of distances plus a linear term) and `grad g(h) = 0`: the
/// home vector is the steepest descent direction of a convex function whose
/// minimum is home, and it never points away from home
/// (`v . (h - x) >= g(x) - g(h) >= 0`). `crates/homing/tests/matched.rs`
/// checks both on random constellations and homes along it.
pub fn matched_home_vector(
    current: &Snapshot,
    home: &Snapshot,
    pairs: &[(usize, usize)],
) -> Result<HomeVector, HomingError> {
    if home.bearings.is_empty() {
        return Err(HomingError::EmptyHome);
    }
    if pairs.is_empty() {
        return Err(HomingError::NoCorrespondence);
    }
    let mut cur = Vec::with_capacity(pairs.len());
    let mut hom = Vec::with_capacity(pairs.len());
    for &(c, h) in pairs {
        match (current.bearings.get(c), home.bearings.get(h)) {
            (Some(&bc), Some(&bh)) => {
                cur.push(bc);
                hom.push(bh);
            }
            _ => {
                return Err(HomingError::BadCorrespondence {
                    current: c,
                    home: h,
                })
            }
        }
    }
    home_vector(
        &Snapshot::new(cur, current.heading),
        &Snapshot::new(hom, home.heading),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI, TAU};

    /// A snapshot of features on the horizon at these azimuths, facing north.
    fn level(azimuths: &[f64]) -> Snapshot {
        Snapshot::new(
            azimuths.iter().map(|&a| Bearing::horizontal(a)).collect(),
            0.0,
        )
    }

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
        let current = level(&[PI / 4.0, -PI / 4.0]);
        let home = level(&[FRAC_PI_2, -FRAC_PI_2]);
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
    fn matched_vectors_use_the_joined_landmarks_only() {
        // The two landmarks of `two_landmarks_by_hand`, plus a spurious
        // feature on each side that the other does not see.
        let current = level(&[2.0, PI / 4.0, -PI / 4.0]);
        let home = level(&[FRAC_PI_2, -FRAC_PI_2, -2.5]);
        let h = matched_home_vector(&current, &home, &[(1, 0), (2, 1)]).unwrap();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((h.0 - Vector2::new(s, 0.0)).norm() < 1e-12);
        assert_eq!(
            matched_home_vector(&current, &home, &[]),
            Err(HomingError::NoCorrespondence)
        );
        assert_eq!(
            matched_home_vector(&current, &home, &[(1, 0), (3, 1)]),
            Err(HomingError::BadCorrespondence {
                current: 3,
                home: 1
            })
        );
        assert_eq!(
            matched_home_vector(&current, &Snapshot::default(), &[(0, 0)]),
            Err(HomingError::EmptyHome)
        );
    }

    #[test]
    fn direction_relative_to_heading() {
        let h = HomeVector(Vector2::new(0.0, 1.0));
        assert!((h.direction_from_heading(FRAC_PI_2).unwrap()).abs() < 1e-12);
        assert!(HomeVector(Vector2::zeros()).direction().is_none());
    }
}
