//! Angle wrapping and the angular difference of the paper (Eq. 6).

use std::f64::consts::{PI, TAU};

/// Wraps an angle into `(-pi, pi]`.
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// Wraps an angle into `[0, 2 pi)`.
pub fn wrap_two_pi(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    // `rem_euclid` can round up to exactly TAU for tiny negative inputs.
    if w >= TAU {
        0.0
    } else {
        w
    }
}

/// The unsigned angular difference between two directions, in `[0, pi]`.
///
/// Eq. 6 of the paper, `min(|h_c - h_h|, 360 - |h_c - h_h|)`, in radians; the
/// inputs may be any real angles, they are wrapped first.
pub fn angular_difference(a: f64, b: f64) -> f64 {
    let d = (wrap_two_pi(a) - wrap_two_pi(b)).abs();
    d.min(TAU - d)
}

/// Eq. 6 in degrees, as the paper reports it: inputs and output in degrees.
pub fn angular_difference_deg(a_deg: f64, b_deg: f64) -> f64 {
    angular_difference(a_deg.to_radians(), b_deg.to_radians()).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn eq6_hand_computed() {
        assert!((angular_difference_deg(10.0, 350.0) - 20.0).abs() < 1e-9);
        assert!((angular_difference_deg(350.0, 10.0) - 20.0).abs() < 1e-9);
        assert!((angular_difference_deg(0.0, 180.0) - 180.0).abs() < 1e-9);
        assert!((angular_difference_deg(90.0, 45.0) - 45.0).abs() < 1e-9);
        assert!((angular_difference_deg(-90.0, 270.0)).abs() < 1e-9);
        assert!((angular_difference_deg(720.0 + 5.0, -5.0) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn wrap_boundaries() {
        assert_eq!(wrap_pi(PI), PI);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert_eq!(wrap_two_pi(0.0), 0.0);
        assert_eq!(wrap_two_pi(-1e-300), 0.0);
        assert!((wrap_two_pi(-PI / 2.0) - 1.5 * PI).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn wrap_pi_in_range_and_equivalent(a in -1e4f64..1e4) {
            let w = wrap_pi(a);
            prop_assert!(w > -PI - 1e-12 && w <= PI + 1e-12);
            prop_assert!(angular_difference(w, a) < 1e-9);
        }

        #[test]
        fn wrap_two_pi_in_range(a in -1e4f64..1e4) {
            let w = wrap_two_pi(a);
            prop_assert!((0.0..TAU).contains(&w));
        }

        #[test]
        fn difference_is_a_symmetric_metric(a in -20.0f64..20.0, b in -20.0f64..20.0, c in -20.0f64..20.0) {
            let ab = angular_difference(a, b);
            prop_assert!((0.0..=PI + 1e-12).contains(&ab));
            prop_assert!((ab - angular_difference(b, a)).abs() < 1e-12);
            prop_assert!(ab <= angular_difference(a, c) + angular_difference(c, b) + 1e-9);
        }
    }
}
