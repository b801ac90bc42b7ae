//! Homing in scale space brings the robot home in a point world of sized
//! landmarks (discs on the walls of a 10 x 10 m room, each seen with the
//! angular size `2 atan(r / d)`): the scale vector is the steepest descent
//! direction of `f(x) = mean |d_i(x) - d_i(home)|` (the mean error of the
//! distances to the landmarks), which is zero at home and only there; and
//! stepping along it (the step halved when it turns back) ends at home. The
//! direction is taken in the current view's frame: no compass.
//!
//! Seeded: proptest draws from a fixed seed.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Bearing;
use cataglyph_homing::{scale_home_vector, ScaledPair};
use nalgebra::Vector2;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

mod common;
use common::on_wall;

/// A landmark: where it is and its radius, metres.
type Landmark = (Vector2<f64>, f64);

/// The pairs a robot at `x` facing `heading` sees against the view from `home`.
fn pairs(
    landmarks: &[Landmark],
    x: Vector2<f64>,
    heading: f64,
    home: Vector2<f64>,
) -> Vec<ScaledPair> {
    let size = |l: &Landmark, at: Vector2<f64>| 2.0 * (l.1 / (l.0 - at).norm()).atan();
    landmarks
        .iter()
        .map(|l| {
            let d = l.0 - x;
            ScaledPair {
                bearing: Bearing::horizontal(wrap_pi(d.y.atan2(d.x) - heading)),
                current_scale: size(l, x),
                home_scale: size(l, home),
            }
        })
        .collect()
}

/// The function the scale vector descends.
fn f(landmarks: &[Landmark], home: Vector2<f64>, x: Vector2<f64>) -> f64 {
    landmarks
        .iter()
        .map(|l| ((l.0 - x).norm() - (l.0 - home).norm()).abs())
        .sum::<f64>()
        / landmarks.len() as f64
}

/// The scale vector at `x`, turned from the robot's frame into the world's.
fn world_vector(
    landmarks: &[Landmark],
    x: Vector2<f64>,
    heading: f64,
    home: Vector2<f64>,
) -> Vector2<f64> {
    scale_home_vector(&pairs(landmarks, x, heading, home))
        .unwrap()
        .rotated(heading)
        .0
}

fn world() -> impl Strategy<Value = (Vec<Landmark>, Vector2<f64>, Vector2<f64>, f64)> {
    (
        prop::collection::vec((0.0..4.0f64, 0.02..0.3f64), 3..40),
        (2.0..8.0f64, 2.0..8.0f64),
        (2.0..8.0f64, 2.0..8.0f64),
        -3.1..3.1f64,
    )
        .prop_map(|(ls, h, x, heading)| {
            (
                ls.into_iter().map(|(t, r)| (on_wall(t), r)).collect(),
                Vector2::new(h.0, h.1),
                Vector2::new(x.0, x.1),
                heading,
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
    fn the_scale_vector_descends_the_distance_error((landmarks, home, x, heading) in world()) {
        let v = world_vector(&landmarks, x, heading, home);
        // Whatever the heading: the same world direction.
        let turned = world_vector(&landmarks, x, heading + 1.0, home);
        prop_assert!((v - turned).norm() < 1e-9, "{v:?} against {turned:?}");
        if v.norm() > 1e-6 {
            // -grad f: the first-order decrease along it is |v|^2, and no other
            // direction decreases f faster.
            let eps = 1e-6;
            let here = f(&landmarks, home, x);
            let along = f(&landmarks, home, x + v.normalize() * eps);
            prop_assert!(along < here, "no descent along {v:?} at {x:?}");
            for k in 0..8 {
                let a = k as f64 * std::f64::consts::TAU / 8.0;
                let other = f(&landmarks, home, x + Vector2::new(a.cos(), a.sin()) * eps);
                prop_assert!(along <= other + 1e-10, "direction {a} descends faster");
            }
        }
    }
}

/// Stepping along the scale vector from random starts: the share that ends
/// within 0.05 m of home. `f` has its only zero at home, but it is not convex:
/// with few landmarks on few walls a descent can stall where the pushes and
/// pulls cancel; the share is measured and bounded, not assumed to be one.
#[test]
fn stepping_along_the_scale_vector_mostly_ends_at_home() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        proptest::test_runner::TestRng::from_seed(
            proptest::test_runner::RngAlgorithm::ChaCha,
            &[7; 32],
        ),
    );
    let (mut home_count, n) = (0, 400);
    for _ in 0..n {
        let (landmarks, home, start, heading) = world().new_tree(&mut runner).unwrap().current();
        let (mut x, mut step, mut last) = (start, 0.25, Vector2::zeros());
        for _ in 0..2000 {
            let v = world_vector(&landmarks, x, heading, home);
            if v.norm() < 1e-12 || step < 1e-3 {
                break;
            }
            if v.dot(&last) < 0.0 {
                step /= 2.0;
            }
            x += v.normalize() * step;
            last = v;
        }
        home_count += usize::from((x - home).norm() < 0.05);
    }
    let share = home_count as f64 / n as f64;
    eprintln!("scale-space homing: {home_count} of {n} random worlds end within 0.05 m of home");
    assert!(share >= 0.95, "only {home_count} of {n} ended at home");
}
