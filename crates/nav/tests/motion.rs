//! Driving and turning the simulated Pioneer through the navigation loop's
//! motion commands: distances by odometry, obstacles, a stuck base, a lost link.

use cataglyph_core::Pose2;
use cataglyph_nav::motion::{drive, turn, DriveConfig, DriveOutcome};
use cataglyph_nav::NavError;
use cataglyph_render::presets;
use cataglyph_sim::{OdometryNoise, SimFaults, SimRobot, SimRobotConfig};

fn robot(start: Pose2) -> SimRobot {
    let world = presets::load("robot-lab").unwrap();
    SimRobot::new(
        &world,
        start,
        SimRobotConfig {
            odometry: OdometryNoise::NONE,
            compass: None,
            ..SimRobotConfig::default()
        },
    )
    .unwrap()
}

fn run<T>(f: impl std::future::Future<Output = T>) -> T {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
        .block_on(f)
}

#[test]
fn a_drive_covers_its_distance_and_stops() {
    let r = robot(Pose2::new(7.0, 3.0, 0.0));
    let cfg = DriveConfig::default();
    let out = run(drive(&r, 0.6, &cfg)).unwrap();
    let DriveOutcome::Done(d) = out else {
        panic!("{out:?}")
    };
    let t = r.truth();
    // Commanded to 0.6 m; the creep speed and the stop's deceleration add at
    // most a few centimetres.
    assert!((d - 0.6).abs() < 0.02, "odometry {d}");
    assert!(
        (t.x - 7.6).abs() < 0.04 && (t.y - 3.0).abs() < 1e-6,
        "{t:?}"
    );
    assert!(r.is_stopped());
    // Zero is no motion; a negative or non-finite distance is refused.
    assert_eq!(run(drive(&r, 0.0, &cfg)).unwrap(), DriveOutcome::Done(0.0));
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            run(drive(&r, bad, &cfg)),
            Err(NavError::Config(_))
        ));
    }
}

#[test]
fn turns_below_the_smallest_are_skipped() {
    let r = robot(Pose2::new(7.0, 3.0, 0.0));
    let cfg = DriveConfig::default();
    run(turn(&r, 1f64.to_radians(), &cfg)).unwrap();
    assert_eq!(r.truth().heading, 0.0);
    run(turn(&r, std::f64::consts::FRAC_PI_2, &cfg)).unwrap();
    assert!((r.truth().heading - std::f64::consts::FRAC_PI_2).abs() < 0.02);
}

#[test]
fn a_wall_blocks_the_drive() {
    // Facing the south wall from 0.6 m: the disc of 0.25 m touches it after 0.35 m.
    let r = robot(Pose2::new(7.0, 0.6, -std::f64::consts::FRAC_PI_2));
    let out = run(drive(&r, 1.0, &DriveConfig::default())).unwrap();
    assert!(
        matches!(out, DriveOutcome::Blocked(d) if (d - 0.35).abs() < 0.02),
        "{out:?}"
    );
    assert!(r.is_stopped());
}

#[test]
fn a_stuck_base_is_blocked_and_a_lost_link_is_an_error() {
    let r = robot(Pose2::new(7.0, 3.0, 0.0));
    r.set_faults(SimFaults {
        stuck: true,
        link_lost: false,
    });
    let out = run(drive(&r, 0.5, &DriveConfig::default())).unwrap();
    assert_eq!(out, DriveOutcome::Blocked(0.0));
    r.set_faults(SimFaults {
        stuck: false,
        link_lost: true,
    });
    let e = run(drive(&r, 0.5, &DriveConfig::default())).unwrap_err();
    assert!(matches!(e, NavError::Lost(_) | NavError::Robot(_)), "{e}");
}
