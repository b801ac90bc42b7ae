//! The simulated sonar against the world: ranges that agree with ray casts
//! within the beam model, the errors it is set to make, and the ring
//! firing in turn.
use std::f64::consts::PI;

use cataglyph_core::Pose2;
use cataglyph_render::{presets, World};
use cataglyph_robot_api::{MobileBase, SonarRanger, SonarRing};
use cataglyph_sim::{Floorplan, SimRobot, SimRobotConfig, SimSonar, SonarNoise};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;
use common::block_on;

fn lab() -> World {
    presets::load("robot-lab").unwrap()
}

/// Seeded poses on the lab's free floor, at least the robot's radius from
/// everything.
fn free_poses(floor: &Floorplan, world: &World, n: usize, seed: u64) -> Vec<Pose2> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut poses = Vec::new();
    while poses.len() < n {
        let x = rng.gen_range(0.0..world.room.width);
        let y = rng.gen_range(0.0..world.room.length);
        if floor.clearance(x, y) >= 0.25 {
            poses.push(Pose2::new(x, y, rng.gen_range(-PI..PI)));
        }
    }
    poses
}

/// The shortest and the axis ray of a beam, cast independently of the
/// simulator's own rays: a dense fan across the beam.
fn cast(floor: &Floorplan, ring: &SonarRing, pose: Pose2, n: usize) -> (f64, f64) {
    let at = SonarRing::in_world(&ring.transducers[n], pose);
    let hw = ring.beam_half_width;
    let fan = 241;
    let shortest = (0..fan)
        .map(|k| {
            let a = at.heading - hw + 2.0 * hw * k as f64 / (fan - 1) as f64;
            floor.ray(at.x, at.y, a)
        })
        .fold(f64::INFINITY, f64::min);
    (shortest, floor.ray(at.x, at.y, at.heading))
}

#[test]
fn sonar_ranges_agree_with_ray_casts_within_the_beam() {
    let world = lab();
    let floor = Floorplan::from_world(&world, 1.2).unwrap();
    let ring = SonarRing::p2at();
    let (mut checked, mut resolved) = (0, 0);
    for pose in free_poses(&floor, &world, 60, 7) {
        // A robot standing there with an exact sonar: its state's readings.
        let cfg = SimRobotConfig {
            sonar: Some(SonarNoise::NONE),
            ..SimRobotConfig::default()
        };
        let robot = SimRobot::new(&world, pose, cfg).unwrap();
        let state = robot.state();
        assert_eq!(state.sonar.len(), 16, "the whole ring heard at the start");
        for &(n, r) in &state.sonar {
            let (shortest, axis) = cast(&floor, &ring, pose, n as usize);
            if shortest >= ring.max_range {
                assert_eq!(r, ring.max_range, "no echo within range reads the maximum");
                continue;
            }
            // The nearest surface in the beam, as far as the beam's rays
            // resolve it: never nearer than the nearest in the dense fan,
            // never farther than the axis.
            assert!(
                r >= shortest - 1e-9,
                "sonar {n} at {pose:?}: {r} < {shortest}"
            );
            assert!(
                r <= axis.min(ring.max_range) + 1e-9,
                "sonar {n}: {r} > {axis}"
            );
            // Nearly always within a few per cent of the nearest (a box's
            // corner poking into the beam between two of its rays is
            // seen a little farther, or not at all).
            resolved += usize::from(r <= 1.05 * shortest + 0.005);
            checked += 1;
        }
    }
    assert!(checked > 500, "{checked} echoes checked");
    assert!(
        resolved * 100 >= checked * 98,
        "{resolved} of {checked} resolved"
    );
}

#[test]
fn facing_a_wall_the_front_sonars_read_its_distance() {
    // An empty room: 1 m from its west wall, facing it.
    let mut world = presets::load("square-room").unwrap();
    world.boxes.clear();
    let robot = SimRobot::new(
        &world,
        Pose2::new(1.0, world.room.length / 2.0, PI),
        SimRobotConfig {
            sonar: Some(SonarNoise::NONE),
            ..SimRobotConfig::default()
        },
    )
    .unwrap();
    let ring = robot.sonar_ring().expect("the sonar is on");
    let read = |n: u8| robot.state().sonar.iter().find(|s| s.0 == n).unwrap().1;
    for n in [3u8, 4] {
        let t = ring.transducers[n as usize];
        // The wall is perpendicular within the beam: the transducer's
        // distance to it, to the beam's ray resolution.
        let want = 1.0 - t.x;
        assert!((read(n) - want).abs() < 2e-3, "sonar {n}: {}", read(n));
    }
    // The back sonars look across the room to the east wall.
    let east = world.room.width - 1.0 - 0.241;
    assert!((read(11) - east).abs() < 0.01 && (read(12) - east).abs() < 0.01);
}

#[test]
fn the_noise_is_what_it_is_set_to() {
    let world = lab();
    let floor = Floorplan::from_world(&world, 1.2).unwrap();
    let noise = SonarNoise::default();
    let mut sonar = SimSonar::new(floor.clone(), noise, 3).unwrap();
    let (mut errs, mut misses, mut echoes) = (Vec::new(), 0, 0);
    for pose in free_poses(&floor, &world, 200, 11) {
        for n in 0..16u8 {
            let Some(exact) = sonar.beam_range(pose, n) else {
                continue;
            };
            echoes += 1;
            match sonar.range(pose, n) {
                Some(r) => errs.push((r - exact) / (noise.sigma + noise.sigma_per_metre * exact)),
                None => misses += 1,
            }
        }
    }
    let m = errs.iter().sum::<f64>() / errs.len() as f64;
    let sd = (errs.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(m.abs() < 0.1 && (sd - 1.0).abs() < 0.1, "mean {m}, sd {sd}");
    let rate = misses as f64 / echoes as f64;
    assert!(
        (rate - noise.missed).abs() < 0.01,
        "{misses} of {echoes} missed"
    );
}

#[test]
fn the_ring_fires_in_turn_and_its_cycle_is_said() {
    let world = lab();
    let robot = SimRobot::new(
        &world,
        Pose2::new(5.0, 3.0, 0.0),
        SimRobotConfig {
            sonar: Some(SonarNoise {
                missed: 0.0,
                ..SonarNoise::default()
            }),
            ..SimRobotConfig::default()
        },
    )
    .unwrap();
    // Four readings a tick of 0.1 s: each sonar every 0.4 s.
    let ring = robot.sonar_ring().unwrap();
    assert_eq!(ring.cycle.as_millis(), 400);
    let before = robot.state().sonar;
    let after = block_on(robot.next_state()).unwrap().sonar;
    let changed: Vec<u8> = before
        .iter()
        .zip(&after)
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a.0)
        .collect();
    assert!(changed.len() <= 4, "{changed:?}");
    // Without sonar: no ring and no readings.
    let quiet =
        SimRobot::new(&world, Pose2::new(5.0, 3.0, 0.0), SimRobotConfig::default()).unwrap();
    assert!(quiet.sonar_ring().is_none() && quiet.state().sonar.is_empty());
    // Bad settings are refused.
    let bad = SimRobotConfig {
        sonar: Some(SonarNoise {
            missed: 1.5,
            ..SonarNoise::default()
        }),
        ..SimRobotConfig::default()
    };
    assert!(SimRobot::new(&world, Pose2::new(5.0, 3.0, 0.0), bad).is_err());
}

#[test]
fn turning_the_sonar_on_changes_nothing_else() {
    let world = lab();
    let make = |sonar| {
        SimRobot::new(
            &world,
            Pose2::new(5.0, 3.0, 0.0),
            SimRobotConfig {
                sonar,
                seed: 5,
                ..SimRobotConfig::default()
            },
        )
        .unwrap()
    };
    let (quiet, hearing) = (make(None), make(Some(SonarNoise::default())));
    for r in [&quiet, &hearing] {
        block_on(r.set_velocity(0.3, 0.2)).unwrap();
        for _ in 0..30 {
            block_on(r.next_state()).unwrap();
        }
        block_on(r.stop()).unwrap();
    }
    assert_eq!(quiet.truth(), hearing.truth());
    assert_eq!(quiet.odometry(), hearing.odometry());
    assert_eq!(quiet.state().compass, hearing.state().compass);
    assert!(!hearing.state().sonar.is_empty());
}
