//! The essential matrix on unit bearing vectors (Section 2.3 of the paper).
//!
//! Two panoramas see the same scene point. With `X1` its coordinates in the first
//! panorama's frame and `X2` in the second's, the relative pose is
//!
//! ```text
//! X2 = R * X1 + t
//! ```
//!
//! and the unit bearings `f1 ~ X1`, `f2 ~ X2` satisfy the epipolar constraint
//! `f2^T E f1 = 0` with `E = [t]x R`. Everything here works on the bearings
//! themselves, never on pixels divided by z: a panorama sees points behind the
//! camera as often as in front of it, and `f` and `-f` are different rays.
//!
//! Frames follow the rest of the stack: x forward, y left, z up; on a flat floor
//! the motion is a rotation about z and a translation in the x-y plane.
//!
//! - [`eight_point`]: the (normalised) eight-point algorithm and the projection
//!   onto the essential matrices;
//! - [`planar`]: the flat-world model (Valgren and Lilienthal), a linear solver
//!   from three or more points and a minimal two-point solver;
//! - [`decompose`]: rotation and translation direction from `E`, with the
//!   cheirality check done on bearings;
//! - [`refine`]: Levenberg-Marquardt on the angular error of the inliers;
//! - [`rotation`]: the rotation alone, for two panoramas taken at one place.

pub mod decompose;
pub mod eight_point;
pub mod planar;
pub mod refine;
pub mod rotation;

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Bearing;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

pub use decompose::Cheirality;
pub use eight_point::EightPoint;
pub use planar::{PlanarLinear, PlanarTwoPoint};
pub use rotation::RotationOnly;

/// The smallest parallax (angle between the two rays of a correspondence, once
/// both are in one frame) at which the sign of a triangulated depth is trusted:
/// below it a point is as good as at infinity and may lie on either side.
pub const DEFAULT_MIN_PARALLAX: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Epipolar angle (radians, about 6 degrees) under which
/// [`RelativePose::angular_error`] also checks cheirality.
pub const CHEIRALITY_BELOW: f64 = 0.1;

/// One matched feature seen from both panoramas: two unit bearing vectors, each
/// in its own panorama's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correspondence {
    /// Unit bearing in the first panorama's frame.
    pub first: Vector3<f64>,
    /// Unit bearing in the second panorama's frame.
    pub second: Vector3<f64>,
}

impl Correspondence {
    /// The correspondence of two bearings.
    pub fn new(first: &Bearing, second: &Bearing) -> Self {
        Self {
            first: first.to_unit_vector(),
            second: second.to_unit_vector(),
        }
    }

    /// The correspondence of two direction vectors of any non-zero length;
    /// `None` for a zero or non-finite vector.
    pub fn from_vectors(first: &Vector3<f64>, second: &Vector3<f64>) -> Option<Self> {
        let unit = |v: &Vector3<f64>| {
            let n = v.norm();
            (n.is_finite() && n > 0.0).then(|| v / n)
        };
        Some(Self {
            first: unit(first)?,
            second: unit(second)?,
        })
    }
}

/// The angle of the rotation that takes `a` to `b`, radians in `[0, pi]`.
///
/// Computed as `atan2(|axis part|, cos part)` of `a^T b`, which stays accurate
/// for tiny angles where `acos((trace - 1) / 2)` loses half its digits (and can
/// leave [-1, 1] by rounding).
pub fn rotation_error(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let m = a.matrix().transpose() * b.matrix();
    let axis = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    );
    (0.5 * axis.norm()).atan2(0.5 * (m.trace() - 1.0))
}

/// The cross-product matrix `[v]x`, with `[v]x w = v x w`.
pub(crate) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The relative pose of two panoramas, up to the scale of the translation.
///
/// `X2 = rotation * X1 + translation` maps a point's coordinates in the first
/// panorama's frame to the second's. Equivalently the second panorama's axes,
/// written in the first frame, are the columns of `rotation^T`, and its centre is
/// `-rotation^T * translation` (see [`RelativePose::direction_to_second`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativePose {
    rotation: Rotation3<f64>,
    translation: Unit<Vector3<f64>>,
    /// `[t]x R`, kept because RANSAC reads it once per datum.
    essential: Matrix3<f64>,
}

impl RelativePose {
    /// The pose of rotation `R` (first-frame coordinates to second-frame
    /// coordinates) and unit translation `t` (the first frame's origin in the
    /// second frame's coordinates).
    pub fn new(rotation: Rotation3<f64>, translation: Unit<Vector3<f64>>) -> Self {
        Self {
            rotation,
            translation,
            essential: skew(&translation) * rotation.matrix(),
        }
    }

    /// `R`: first-frame coordinates to second-frame coordinates.
    pub fn rotation(&self) -> &Rotation3<f64> {
        &self.rotation
    }

    /// `t`, unit length: the first frame's origin in the second frame's
    /// coordinates, scaled to length one.
    pub fn translation(&self) -> &Unit<Vector3<f64>> {
        &self.translation
    }

    /// The pose of a second panorama whose centre lies at `direction` (any
    /// non-zero length) in the first frame and whose forward axis is turned by
    /// `heading` radians counter-clockwise about z from the first's; `None` for a
    /// zero direction.
    pub fn planar(heading: f64, direction: &Vector3<f64>) -> Option<Self> {
        let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), -heading);
        let centre = Unit::try_new(*direction, 1e-12)?;
        Some(Self::new(
            rotation,
            Unit::new_unchecked(-(rotation * centre.into_inner())),
        ))
    }

    /// The essential matrix `E = [t]x R`.
    pub fn essential(&self) -> &Matrix3<f64> {
        &self.essential
    }

    /// The unit direction from the first panorama's centre towards the second's,
    /// in the first panorama's frame: `-R^T t`.
    pub fn direction_to_second(&self) -> Vector3<f64> {
        -(self.rotation.inverse() * self.translation.into_inner())
    }

    /// The azimuth (counter-clockwise from the first panorama's forward axis,
    /// in `(-pi, pi]`) of the direction towards the second panorama; the
    /// elevation of that direction is ignored (the floor plane).
    pub fn direction_azimuth(&self) -> f64 {
        let d = self.direction_to_second();
        d.y.atan2(d.x)
    }

    /// The heading of the second panorama relative to the first: the angle,
    /// counter-clockwise about z in `(-pi, pi]`, from the first panorama's forward
    /// axis to the second's forward axis projected on the floor. A robot that
    /// took the first panorama and then turned left by `a` took the second with
    /// heading `a`. This is the visual compass.
    pub fn heading(&self) -> f64 {
        let forward = self.rotation.inverse() * Vector3::x();
        wrap_pi(forward.y.atan2(forward.x))
    }

    /// The angular error of a correspondence under this pose, radians: the larger
    /// of the two angles between a bearing and the epipolar plane the other
    /// bearing defines, or `pi` where the two rays clearly meet behind one of the
    /// panoramas (parallax above `min_parallax` and a negative depth).
    ///
    /// The cheirality test runs only for an epipolar angle below
    /// [`CHEIRALITY_BELOW`]: above it the correspondence is an outlier for any
    /// sensible threshold whichever side its rays meet on, and skipping the
    /// test saves most of the cost of judging a bad model.
    pub fn angular_error(&self, c: &Correspondence, min_parallax: f64) -> f64 {
        let angle = epipolar_angle(&self.essential, c);
        if angle < CHEIRALITY_BELOW
            && decompose::cheirality(self, c, min_parallax) == Cheirality::Behind
        {
            return std::f64::consts::PI;
        }
        angle
    }
}

/// The larger of the two angles between a bearing and the epipolar plane of the
/// other (the plane through both centres and the other bearing), radians.
pub fn epipolar_angle(e: &Matrix3<f64>, c: &Correspondence) -> f64 {
    // E f1 is the normal of the epipolar plane in the second frame; E^T f2 in
    // the first. Both are zero only when a bearing is an epipole.
    let n2 = e * c.first;
    let n1 = e.tr_mul(&c.second);
    let algebraic = c.second.dot(&n2).abs();
    let sine = algebraic / n1.norm().min(n2.norm()).max(f64::MIN_POSITIVE);
    sine.min(1.0).asin()
}

/// Scenes with known geometry for the unit tests of this module's solvers.
#[cfg(test)]
pub(crate) mod test_scene {
    use super::{Correspondence, RelativePose};
    use nalgebra::{Rotation3, Unit, Vector3};

    /// `n` points spread over the sphere (a golden-angle spiral) at distances
    /// 3 to 7 m from the first panorama: above, below, ahead and behind it.
    pub fn sphere_points(n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|i| {
                let a = i as f64 * 2.399963;
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                Vector3::new(r * a.cos(), r * a.sin(), z) * (3.0 + (i % 5) as f64)
            })
            .collect()
    }

    /// The pose of a second panorama at `centre` (first frame) turned by
    /// `rotation` (its axes are the columns of `rotation` in the first frame).
    pub fn pose(rotation: Rotation3<f64>, centre: &Vector3<f64>) -> RelativePose {
        let r = rotation.inverse();
        RelativePose::new(r, Unit::new_normalize(-(r * centre)))
    }

    /// The exact correspondences of `points` seen from both panoramas.
    pub fn observe(
        pose: &RelativePose,
        centre: &Vector3<f64>,
        points: &[Vector3<f64>],
    ) -> Vec<Correspondence> {
        points
            .iter()
            .map(|x1| Correspondence::from_vectors(x1, &(pose.rotation() * (x1 - centre))).unwrap())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn planar_pose_conventions(heading in -3.1f64..3.1, az in -3.1f64..3.1) {
            let dir = Vector3::new(az.cos(), az.sin(), 0.0);
            let pose = RelativePose::planar(heading, &(dir * 2.5)).unwrap();
            prop_assert!(cataglyph_core::angle::angular_difference(pose.heading(), heading) < 1e-9);
            prop_assert!(cataglyph_core::angle::angular_difference(pose.direction_azimuth(), az) < 1e-9);
            prop_assert!((pose.direction_to_second() - dir).norm() < 1e-9);
        }

        #[test]
        fn rotation_error_is_the_angle_between(ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -1.0f64..1.0,
                                               angle in 0.0f64..3.1, yaw in -3.0f64..3.0) {
            let axis = Vector3::new(ax, ay, az);
            prop_assume!(axis.norm() > 0.1);
            let a = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
            let b = a * Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle);
            prop_assert!((rotation_error(&a, &b) - angle).abs() < 1e-9);
            prop_assert!((rotation_error(&b, &a) - angle).abs() < 1e-9);
        }

        #[test]
        fn true_correspondences_have_zero_error(heading in -3.1f64..3.1, az in -3.1f64..3.1,
                                                px in -5.0f64..5.0, py in -5.0f64..5.0, pz in -2.0f64..2.0) {
            let centre = Vector3::new(az.cos(), az.sin(), 0.3);
            let pose = RelativePose::planar(heading, &centre).unwrap();
            let x1 = Vector3::new(px, py, pz);
            prop_assume!(x1.norm() > 0.5 && (x1 - centre).norm() > 0.5);
            let x2 = pose.rotation() * x1 - pose.rotation() * centre;
            let c = Correspondence::from_vectors(&x1, &x2).unwrap();
            prop_assert!(pose.angular_error(&c, DEFAULT_MIN_PARALLAX) < 1e-9);
            // The same rays reversed meet behind both panoramas.
            let flipped = Correspondence { first: -c.first, second: -c.second };
            prop_assert!(epipolar_angle(pose.essential(), &flipped) < 1e-9);
        }
    }

    #[test]
    fn a_robot_that_turned_left_and_moved_forward() {
        // The second panorama is 1 m ahead of the first, taken after turning
        // left by 90 degrees, so it faces the first frame's +y.
        let pose = RelativePose::planar(std::f64::consts::FRAC_PI_2, &Vector3::x()).unwrap();
        // A point at (1, 1, 0) in the first frame is 1 m to the left of the
        // second place, which faces +y of the first frame: straight ahead.
        let x2 = pose.rotation() * Vector3::new(1.0, 1.0, 0.0) + pose.translation().into_inner();
        assert!((x2 - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
