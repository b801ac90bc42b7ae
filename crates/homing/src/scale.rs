//! Homing in scale space (Churchill and Vardy, 2008): a landmark that looks
//! larger now than it did from home is nearer now, so the robot moves away
//! from it; one that looks smaller pulls the robot towards it. The landmarks
//! are those the two views share (descriptor matches on a robot), and the
//! direction is taken in the current view's own frame: it needs no compass.

use cataglyph_core::Bearing;
use nalgebra::Vector2;

use crate::{HomeVector, HomingError};

/// One landmark seen from here and from home: its bearing now (in the
/// current view's frame) and its angular size in both views.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledPair {
    /// Bearing of the landmark in the current view.
    pub bearing: Bearing,
    /// Its angular size in the current view, radians.
    pub current_scale: f64,
    /// Its angular size in the home view, radians.
    pub home_scale: f64,
}

/// The scale-space home vector, in the current view's frame: the mean over
/// `pairs` of `sign(home_scale - current_scale) * u`, `u` the floor-plane unit
/// vector towards the landmark. A landmark of the same size in both views
/// adds nothing; pairs whose sizes are not positive and finite (a feature
/// without a size) are left out.
///
/// Its length, in `[0, 1]`, is the fraction of landmarks that agree on the
/// direction; it is not a distance.
pub fn scale_home_vector(pairs: &[ScaledPair]) -> Result<HomeVector, HomingError> {
    let usable = |s: f64| s.is_finite() && s > 0.0;
    let (sum, n) = pairs
        .iter()
        .filter(|p| usable(p.current_scale) && usable(p.home_scale))
        .fold((Vector2::zeros(), 0usize), |(sum, n), p| {
            let sign = match p.home_scale.partial_cmp(&p.current_scale) {
                Some(std::cmp::Ordering::Greater) => 1.0,
                Some(std::cmp::Ordering::Less) => -1.0,
                _ => 0.0,
            };
            (sum + sign * p.bearing.floor_unit_vector(), n + 1)
        });
    if n == 0 {
        return Err(HomingError::NoCorrespondence);
    }
    Ok(HomeVector(sum / n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pair(azimuth: f64, current_scale: f64, home_scale: f64) -> ScaledPair {
        ScaledPair {
            bearing: Bearing::horizontal(azimuth),
            current_scale,
            home_scale,
        }
    }

    #[test]
    fn nearer_pushes_and_farther_pulls() {
        // Ahead (azimuth 0) larger than at home: away, towards -x. Behind
        // (azimuth pi) smaller than at home: towards it, -x again.
        let v = scale_home_vector(&[pair(0.0, 0.2, 0.1), pair(PI, 0.05, 0.1)]).unwrap();
        assert!((v.0 - Vector2::new(-1.0, 0.0)).norm() < 1e-12, "{:?}", v.0);
        // Equal sizes add nothing but count.
        let v = scale_home_vector(&[pair(0.0, 0.1, 0.2), pair(1.0, 0.1, 0.1)]).unwrap();
        assert!((v.0 - Vector2::new(0.5, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn pairs_without_a_size_are_left_out() {
        assert_eq!(scale_home_vector(&[]), Err(HomingError::NoCorrespondence));
        assert_eq!(
            scale_home_vector(&[pair(0.0, 0.0, 0.1), pair(1.0, f64::NAN, 0.1)]),
            Err(HomingError::NoCorrespondence)
        );
        let v = scale_home_vector(&[pair(0.0, 0.0, 0.1), pair(0.0, 0.1, 0.2)]).unwrap();
        assert!((v.0 - Vector2::new(1.0, 0.0)).norm() < 1e-12);
    }
}
