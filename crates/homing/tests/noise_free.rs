//! In a noise-free world the ALV home vector is a descent direction of a convex
//! function whose minimum is home (the sum of the floor distances to the
//! landmarks), so it is never more than 90 degrees off the true home direction,
//! whatever the landmarks, the places and the headings.
use cataglyph_core::{angle::angular_difference, Bearing};
use cataglyph_homing::{home_vector, Snapshot};
use nalgebra::{Vector2, Vector3};
use proptest::prelude::*;

fn snapshot(landmarks: &[Vector3<f64>], at: Vector2<f64>, heading: f64) -> Snapshot {
    let bearings = landmarks
        .iter()
        .filter_map(|p| Bearing::from_vector(&(p - Vector3::new(at.x, at.y, 0.5))))
        .map(|b| b.rotated(-heading))
        .collect();
    Snapshot::new(bearings, heading)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    #[test]
    fn home_vector_within_90_degrees(
        landmarks in prop::collection::vec((-10.0f64..10.0, -10.0f64..10.0, 0.0f64..3.0), 1..60),
        cur in (-8.0f64..8.0, -8.0f64..8.0, -4.0f64..4.0),
        home in (-8.0f64..8.0, -8.0f64..8.0, -4.0f64..4.0),
    ) {
        let lm: Vec<Vector3<f64>> = landmarks.iter().map(|&(x, y, z)| Vector3::new(x, y, z)).collect();
        let c = Vector2::new(cur.0, cur.1);
        let h = Vector2::new(home.0, home.1);
        // Places on top of a landmark or of each other have no defined direction.
        prop_assume!((h - c).norm() > 1e-3);
        prop_assume!(lm.iter().all(|p| (p.xy() - c).norm() > 1e-3 && (p.xy() - h).norm() > 1e-3));
        let v = home_vector(&snapshot(&lm, c, cur.2), &snapshot(&lm, h, home.2)).unwrap();
        let truth = (h - c).y.atan2((h - c).x);
        if let Some(dir) = v.direction() {
            prop_assert!(angular_difference(dir, truth) <= std::f64::consts::FRAC_PI_2 + 1e-9);
        }
    }
}
