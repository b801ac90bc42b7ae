use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::angle::{wrap_pi, wrap_two_pi};

/// The direction from the robot's camera towards a feature.
///
/// Azimuth is counter-clockwise from the robot's forward axis (x), in `[0, 2 pi)`;
/// elevation is positive above the horizon, in `[-pi/2, pi/2]`. No distance: the
/// paper's homing uses directions only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bearing {
    /// Counter-clockwise angle from the forward axis, radians.
    pub azimuth: f64,
    /// Angle above the horizon, radians.
    pub elevation: f64,
}

impl Bearing {
    /// A bearing from azimuth and elevation in radians (azimuth is wrapped into
    /// `[0, 2 pi)`, elevation clamped to `[-pi/2, pi/2]`).
    pub fn new(azimuth: f64, elevation: f64) -> Self {
        Self {
            azimuth: wrap_two_pi(azimuth),
            elevation: elevation.clamp(-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2),
        }
    }

    /// A bearing on the horizon.
    pub fn horizontal(azimuth: f64) -> Self {
        Self::new(azimuth, 0.0)
    }

    /// The bearing of a direction vector (any non-zero length, x forward, y left,
    /// z up); `None` for the zero vector or a vector with a non-finite component.
    pub fn from_vector(v: &Vector3<f64>) -> Option<Self> {
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            return None;
        }
        let horizontal = v.x.hypot(v.y);
        // atan2(0, 0) is 0: a feature straight up or down gets azimuth 0.
        Some(Self::new(v.y.atan2(v.x), v.z.atan2(horizontal)))
    }

    /// The unit vector of this bearing (x forward, y left, z up).
    pub fn to_unit_vector(&self) -> Vector3<f64> {
        let (se, ce) = self.elevation.sin_cos();
        let (sa, ca) = self.azimuth.sin_cos();
        Vector3::new(ce * ca, ce * sa, se)
    }

    /// The unit vector of the azimuth alone, in the floor plane.
    ///
    /// This is the vector the ALV averages (Eq. 3): the paper keeps only the
    /// floor-plane coordinates of each feature direction (flat-world assumption).
    pub fn floor_unit_vector(&self) -> Vector2<f64> {
        let (sa, ca) = self.azimuth.sin_cos();
        Vector2::new(ca, sa)
    }

    /// The same direction seen from a frame turned by `angle` counter-clockwise
    /// less: adds `angle` to the azimuth. Rotating robot-frame bearings by the
    /// robot's compass heading gives compass-frame bearings.
    pub fn rotated(&self, angle: f64) -> Self {
        Self::new(self.azimuth + angle, self.elevation)
    }

    /// The azimuth in `(-pi, pi]` (left of forward is positive).
    pub fn signed_azimuth(&self) -> f64 {
        wrap_pi(self.azimuth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn axes() {
        let left = Bearing::from_vector(&Vector3::new(0.0, 2.0, 0.0)).unwrap();
        assert!((left.azimuth - FRAC_PI_2).abs() < 1e-12);
        let back = Bearing::from_vector(&Vector3::new(-1.0, 0.0, 0.0)).unwrap();
        assert!((back.azimuth - PI).abs() < 1e-12);
        let up = Bearing::from_vector(&Vector3::new(0.0, 0.0, 3.0)).unwrap();
        assert!((up.elevation - FRAC_PI_2).abs() < 1e-12);
        assert!(Bearing::from_vector(&Vector3::zeros()).is_none());
        assert!(Bearing::from_vector(&Vector3::new(f64::NAN, 0.0, 0.0)).is_none());
    }

    #[test]
    fn serde_round_trip() {
        let b = Bearing::new(1.25, -0.5);
        let s = serde_json::to_string(&b).unwrap();
        assert_eq!(serde_json::from_str::<Bearing>(&s).unwrap(), b);
    }

    proptest! {
        #[test]
        fn vector_round_trip(az in -10.0f64..10.0, el in -1.5f64..1.5) {
            let b = Bearing::new(az, el);
            let v = b.to_unit_vector();
            prop_assert!((v.norm() - 1.0).abs() < 1e-12);
            let back = Bearing::from_vector(&(v * 3.7)).unwrap();
            prop_assert!(crate::angle::angular_difference(back.azimuth, b.azimuth) < 1e-9);
            prop_assert!((back.elevation - b.elevation).abs() < 1e-9);
        }

        #[test]
        fn rotation_adds_to_azimuth(az in 0.0f64..std::f64::consts::TAU, r in -10.0f64..10.0) {
            let b = Bearing::horizontal(az).rotated(r);
            prop_assert!(crate::angle::angular_difference(b.azimuth, az + r) < 1e-9);
            prop_assert!((0.0..std::f64::consts::TAU).contains(&b.azimuth));
        }
    }
}
