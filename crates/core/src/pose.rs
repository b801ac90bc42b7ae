use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::angle::wrap_pi;

/// A pose on the floor: position in metres and heading in radians
/// (counter-clockwise from the world x axis, wrapped into `(-pi, pi]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    /// World x, metres.
    pub x: f64,
    /// World y, metres.
    pub y: f64,
    /// Heading, radians.
    pub heading: f64,
}

impl Pose2 {
    /// A pose; the heading is wrapped.
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self {
            x,
            y,
            heading: wrap_pi(heading),
        }
    }

    /// The length of the path through `poses` in order, metres (a driven
    /// trajectory's).
    pub fn path_length(poses: &[Pose2]) -> f64 {
        poses.windows(2).map(|w| w[0].distance_to(&w[1])).sum()
    }

    /// The position as a vector.
    pub fn position(&self) -> Vector2<f64> {
        Vector2::new(self.x, self.y)
    }

    /// This pose followed by `delta`, expressed in this pose's frame.
    pub fn compose(&self, delta: &Pose2) -> Pose2 {
        let p = self.to_world(&delta.position());
        Pose2::new(p.x, p.y, self.heading + delta.heading)
    }

    /// The pose that undoes this one: `p.compose(&p.inverse())` is the identity.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.heading.sin_cos();
        Pose2::new(
            -(c * self.x + s * self.y),
            s * self.x - c * self.y,
            -self.heading,
        )
    }

    /// A point given in this pose's frame, in world coordinates.
    pub fn to_world(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading.sin_cos();
        Vector2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// A world point in this pose's frame.
    pub fn to_local(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (s, c) = self.heading.sin_cos();
        let d = p - self.position();
        Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// The world direction (radians, counter-clockwise from x) from this pose's
    /// position towards `p`; `None` when `p` is this position.
    pub fn direction_to(&self, p: &Vector2<f64>) -> Option<f64> {
        let d = p - self.position();
        (d.norm_squared() > 0.0).then(|| d.y.atan2(d.x))
    }

    /// The distance between the two positions, metres.
    pub fn distance_to(&self, other: &Pose2) -> f64 {
        (other.position() - self.position()).norm()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn compose_with_inverse_is_identity(x in -50.0f64..50.0, y in -50.0f64..50.0, h in -7.0f64..7.0) {
            let p = Pose2::new(x, y, h);
            let id = p.compose(&p.inverse());
            prop_assert!(id.x.abs() < 1e-9 && id.y.abs() < 1e-9 && id.heading.abs() < 1e-9);
        }

        #[test]
        fn local_world_round_trip(x in -50.0f64..50.0, y in -50.0f64..50.0, h in -7.0f64..7.0,
                                  px in -50.0f64..50.0, py in -50.0f64..50.0) {
            let pose = Pose2::new(x, y, h);
            let p = Vector2::new(px, py);
            let back = pose.to_world(&pose.to_local(&p));
            prop_assert!((back - p).norm() < 1e-9);
        }
    }

    #[test]
    fn direction_and_distance() {
        let a = Pose2::new(1.0, 1.0, 0.3);
        let b = Pose2::new(1.0, 3.0, 0.0);
        assert!(
            (a.direction_to(&b.position()).unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
        assert!((a.distance_to(&b) - 2.0).abs() < 1e-12);
        assert!(a.direction_to(&a.position()).is_none());
        let local = a.to_local(&b.position());
        assert!((local.y.atan2(local.x) - (std::f64::consts::FRAC_PI_2 - 0.3)).abs() < 1e-12);
    }
}
