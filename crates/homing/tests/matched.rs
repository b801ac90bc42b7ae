//! The ALV over corresponding landmarks brings the robot home: in a point
//! world of landmarks on the walls of a 10 x 10 m room, with home and start
//! inside it, the matched home vector (one landmark set on both sides) is the
//! steepest descent direction of the convex function
//! `g(x) = mean |L_i - x| + ALV(home) . x`, whose minimum is home; it never
//! points away from home; and stepping along it (the step halved when the
//! vector turns back) ends at home.
//!
//! Seeded: proptest draws from a fixed seed.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Bearing;
use cataglyph_homing::{matched_home_vector, AverageLandmarkVector, Snapshot};
use nalgebra::Vector2;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

mod common;
use common::on_wall;

/// What a robot at `at`, its compass reading `heading`, sees of the landmarks.
fn view(landmarks: &[Vector2<f64>], at: Vector2<f64>, heading: f64) -> Snapshot {
    let bearings = landmarks
        .iter()
        .map(|l| {
            let d = l - at;
            Bearing::horizontal(wrap_pi(d.y.atan2(d.x) - heading))
        })
        .collect();
    Snapshot::new(bearings, heading)
}

/// The function the matched home vector descends.
fn g(landmarks: &[Vector2<f64>], home_alv: Vector2<f64>, x: Vector2<f64>) -> f64 {
    let mean = landmarks.iter().map(|l| (l - x).norm()).sum::<f64>() / landmarks.len() as f64;
    mean + home_alv.dot(&x)
}

fn identity(n: usize) -> Vec<(usize, usize)> {
    (0..n).map(|i| (i, i)).collect()
}

fn world() -> impl Strategy<Value = (Vec<Vector2<f64>>, Vector2<f64>, Vector2<f64>, f64, f64)> {
    (
        prop::collection::vec(0.0..4.0f64, 3..40),
        (2.0..8.0f64, 2.0..8.0f64),
        (2.0..8.0f64, 2.0..8.0f64),
        -3.1..3.1f64,
        -3.1..3.1f64,
    )
        .prop_map(|(ts, h, x, hh, xh)| {
            (
                ts.into_iter().map(on_wall).collect(),
                Vector2::new(h.0, h.1),
                Vector2::new(x.0, x.1),
                hh,
                xh,
            )
        })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: RngSeed::Fixed(20_261_217),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_matched_vector_descends_a_convex_function_whose_minimum_is_home(
        (landmarks, home, x, home_heading, heading) in world()
    ) {
        let at_home = view(&landmarks, home, home_heading);
        let here = view(&landmarks, x, heading);
        let pairs = identity(landmarks.len());
        let v = matched_home_vector(&here, &at_home, &pairs).unwrap().0;
        let home_alv = AverageLandmarkVector::of(&at_home.bearings).unwrap().rotated(home_heading).0;
        // Never away from home: v . (h - x) >= g(x) - g(h) >= 0.
        let gap = g(&landmarks, home_alv, x) - g(&landmarks, home_alv, home);
        prop_assert!(gap >= -1e-12, "g(x) - g(home) = {gap}");
        prop_assert!(v.dot(&(home - x)) >= gap - 1e-9, "{v:?} at {x:?}, home {home:?}");
        // At home the vector vanishes (the same view, whatever the heading).
        let there = view(&landmarks, home, heading);
        prop_assert!(matched_home_vector(&there, &at_home, &pairs).unwrap().magnitude() < 1e-12);
        // Steepest descent: a short step along it lowers g, as much as any
        // other direction's step of the same length does to first order.
        if v.norm() > 1e-6 {
            let eps = 1e-5;
            let along = g(&landmarks, home_alv, x + v.normalize() * eps);
            prop_assert!(along < g(&landmarks, home_alv, x), "no descent along {v:?}");
            for k in 0..8 {
                let a = k as f64 * std::f64::consts::TAU / 8.0;
                let other = g(&landmarks, home_alv, x + Vector2::new(a.cos(), a.sin()) * eps);
                // First order in eps; the second-order term is below eps^2
                // (g's curvature is at most 1 / 2 m here).
                prop_assert!(along <= other + eps * eps, "direction {a} descends faster");
            }
        }
    }

    #[test]
    fn stepping_along_the_matched_vector_ends_at_home(
        (landmarks, home, start, home_heading, heading) in world()
    ) {
        let at_home = view(&landmarks, home, home_heading);
        let pairs = identity(landmarks.len());
        let (mut x, mut step, mut last) = (start, 0.25, Vector2::zeros());
        for _ in 0..2000 {
            let v = matched_home_vector(&view(&landmarks, x, heading), &at_home, &pairs).unwrap().0;
            if v.norm() < 1e-12 || step < 1e-3 {
                break;
            }
            if v.dot(&last) < 0.0 {
                step /= 2.0;
            }
            x += v.normalize() * step;
            last = v;
        }
        prop_assert!((x - home).norm() < 0.01, "ended {:.3} m from home", (x - home).norm());
    }
}

/// The contrast that makes matching necessary: when the two views do not hold
/// the same landmarks (here the current view misses the landmarks of one
/// wall, as an occluder or a failed detection would make it), the plain ALV
/// home vector points away from home at some places of the room.
#[test]
fn without_correspondence_the_alv_can_point_away_from_home() {
    let landmarks: Vec<Vector2<f64>> = (0..40).map(|i| on_wall(f64::from(i) * 0.1)).collect();
    let home = Vector2::new(5.0, 5.0);
    let at_home = view(&landmarks, home, 0.0);
    // Landmarks 0..10 lie on the wall y = 0.
    let seen: Vec<Vector2<f64>> = landmarks[10..].to_vec();
    let mut away = 0;
    let mut matched_away = 0;
    let pairs: Vec<(usize, usize)> = (10..40).map(|i| (i - 10, i)).collect();
    for ix in 0..13 {
        for iy in 0..13 {
            let x = Vector2::new(2.0 + 0.5 * f64::from(ix), 2.0 + 0.5 * f64::from(iy));
            if (x - home).norm() < 0.5 {
                continue;
            }
            let here = view(&seen, x, 0.0);
            let plain = cataglyph_homing::home_vector(&here, &at_home).unwrap().0;
            away += usize::from(plain.dot(&(home - x)) < 0.0);
            let matched = matched_home_vector(&here, &at_home, &pairs).unwrap().0;
            matched_away += usize::from(matched.dot(&(home - x)) < 0.0);
        }
    }
    assert!(away > 0, "the plain ALV always pointed home");
    assert_eq!(matched_away, 0, "the matched ALV pointed away");
}
