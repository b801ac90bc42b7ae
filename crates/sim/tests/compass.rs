//! The simulated robot's compass faults: a disturbance field read at the true
//! position, a robot without a compass, dropped readings, and an odometry that
//! the faults leave alone.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Pose2;
use cataglyph_render::presets;
use cataglyph_robot_api::{BaseState, Compass, MobileBase};
use cataglyph_sim::{CompassFault, CompassFaults, CompassNoise, SimRobot, SimRobotConfig};

mod common;
use common::block_on;

fn with_compass(faults: CompassFaults, sigma_deg: f64) -> SimRobotConfig {
    SimRobotConfig {
        compass: Some(CompassNoise {
            sigma: sigma_deg.to_radians(),
            faults,
            ..CompassNoise::default()
        }),
        seed: 3,
        ..SimRobotConfig::default()
    }
}

/// Drives a circle of about 1 m radius on free floor of the lab for `ticks`
/// ticks: each state with the true pose it was taken at.
fn circle(cfg: SimRobotConfig, ticks: usize) -> (SimRobot, Vec<(BaseState, Pose2)>) {
    let world = presets::load("robot-lab").unwrap();
    let r = SimRobot::new(&world, Pose2::new(6.0, 3.0, 0.0), cfg).unwrap();
    let states = block_on(async {
        r.set_velocity(0.3, 0.3).await.unwrap();
        let mut states = Vec::with_capacity(ticks);
        for _ in 0..ticks {
            let s = r.next_state().await.unwrap();
            assert_eq!(r.compass_heading(), s.compass);
            states.push((s, r.truth()));
        }
        r.stop().await.unwrap();
        states
    });
    (r, states)
}

#[test]
fn a_disturbance_field_is_read_at_the_true_position() {
    let faults: CompassFaults = "field:40:5".parse().unwrap();
    let sigma = 1.0;
    let (_, states) = circle(with_compass(faults.clone(), sigma), 400);
    let mut largest_field = 0.0f64;
    let mut residuals = Vec::new();
    for (s, truth) in &states {
        let reading = s.compass.expect("a compass with a field reads");
        let field = faults.bias_at(truth.x, truth.y);
        assert!(field.abs() <= 40f64.to_radians() + 1e-12);
        largest_field = largest_field.max(field.abs());
        let residual = wrap_pi(reading - truth.heading - field);
        assert!(
            residual.abs() < (5.0 * sigma).to_radians(),
            "at {truth:?}: read {reading}, field {field}, off by {residual}"
        );
        residuals.push(residual);
    }
    // the noise is the configured noise, the rest is the field
    let n = residuals.len() as f64;
    let mean = residuals.iter().sum::<f64>() / n;
    let std = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(mean.abs().to_degrees() < 0.3, "mean {}", mean.to_degrees());
    assert!(
        (std.to_degrees() - sigma).abs() < 0.2,
        "std {}",
        std.to_degrees()
    );
    // the robot went round and the field changed along the way
    let first = states[0].1;
    let farthest = states
        .iter()
        .map(|(_, t)| t.distance_to(&first))
        .fold(0.0, f64::max);
    assert!(farthest > 1.5, "the robot moved {farthest} m");
    assert!(
        largest_field.to_degrees() > 5.0,
        "the field reached {} degrees only",
        largest_field.to_degrees()
    );
}

#[test]
fn an_absent_compass_gives_no_reading() {
    let (r, states) = circle(with_compass(CompassFault::Absent.into(), 3.0), 50);
    assert!(states.iter().all(|(s, _)| s.compass.is_none()));
    assert_eq!(r.compass_heading(), None);
    assert_eq!(r.state().compass, None);
}

#[test]
fn dropouts_lose_some_readings_and_leave_the_rest_alone() {
    let dropouts = CompassFaults::from(CompassFault::Dropout {
        probability: 0.3,
        seed: 9,
    });
    let (_, dropped) = circle(with_compass(dropouts, 3.0), 2000);
    let (_, clean) = circle(with_compass(CompassFaults::none(), 3.0), 2000);
    let missing = dropped.iter().filter(|(s, _)| s.compass.is_none()).count();
    let rate = missing as f64 / dropped.len() as f64;
    assert!((rate - 0.3).abs() < 0.04, "{missing} of 2000 dropped");
    for ((d, dt), (c, ct)) in dropped.iter().zip(&clean) {
        // the faults never touch the odometry's stream
        assert_eq!(d.pose, c.pose);
        assert_eq!(dt, ct);
        if let Some(h) = d.compass {
            assert_eq!(Some(h), c.compass, "a reading that is given is the same");
        }
    }
    assert!(clean.iter().all(|(s, _)| s.compass.is_some()));
}

#[test]
fn faults_leave_the_odometry_as_it_was() {
    let faulty: CompassFaults = "bias:10,field:30:2,dropout:0.5:4".parse().unwrap();
    let (a, with) = circle(with_compass(faulty, 3.0), 300);
    let (b, without) = circle(with_compass(CompassFaults::none(), 3.0), 300);
    assert_eq!(a.odometry(), b.odometry());
    assert_eq!(a.truth(), b.truth());
    for ((s, _), (t, _)) in with.iter().zip(&without) {
        assert_eq!(s.pose, t.pose);
    }
    assert!(CompassNoise::default().faults.is_empty());
}

#[test]
fn bad_faults_are_refused() {
    let world = presets::load("robot-lab").unwrap();
    let cfg = with_compass(
        CompassFault::Field {
            amplitude: f64::NAN,
            scale: 3.0,
            seed: 1,
        }
        .into(),
        3.0,
    );
    let e = SimRobot::new(&world, Pose2::new(6.0, 3.0, 0.0), cfg).unwrap_err();
    assert!(e.to_string().contains("amplitude"), "{e}");
}
