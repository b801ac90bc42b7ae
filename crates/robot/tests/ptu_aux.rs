//! The PTU-46 driver through the robot's auxiliary serial port (TTY2 out,
//! GETAUX and SERAUX in), against the Pioneer simulator with a simulated unit
//! on its AUX port, over a pseudo-terminal.
mod common;

use std::sync::Arc;
use std::time::Duration;

use cataglyph_robot::sim_link::SimHandle;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::{AuxLine, MobileBase, P2osRobot, PanTilt, Ptu46, PtuConfig, RobotError};
use common::{connect, limits_hold, pioneer_on, Wire};

/// One position of the simulated unit, degrees.
const RES_DEG: f64 = 185.1428 / 3600.0;

async fn robot_with_ptu(
    ptu: Option<PtuSimConfig>,
    seed: u64,
) -> (SimHandle<PioneerSim>, Arc<P2osRobot>) {
    let cfg = PioneerSimConfig {
        aux_ptu: ptu,
        ..PioneerSimConfig::default()
    };
    let sim = pioneer_on(Wire::Pty, cfg, seed).await;
    let robot = Arc::new(connect(&sim).await);
    (sim, robot)
}

/// Where the unit on the simulator's AUX port points, degrees, now.
fn aux_pan_tilt(sim: &SimHandle<PioneerSim>) -> (f64, f64) {
    let now = sim.now();
    sim.with(|s| {
        s.advance(now);
        let (p, t) = s.aux_ptu().map(PtuSim::pan_tilt).expect("a unit on AUX");
        (p.to_degrees(), t.to_degrees())
    })
}

#[tokio::test]
async fn moves_and_positions_round_trip_through_the_aux_port() {
    let (sim, robot) = robot_with_ptu(Some(PtuSimConfig::default()), 31).await;
    let mut ptu = Ptu46::over_aux(robot.clone(), PtuConfig::default())
        .await
        .unwrap();
    // The unit's own description, read through P2OS.
    assert!((ptu.pan_axis().deg_per_position - RES_DEG).abs() < 1e-9);
    assert_eq!((ptu.tilt_axis().min, ptu.tilt_axis().max), (-907, 604));
    assert!((ptu.limits().pan_max.to_degrees() - 158.9).abs() < 0.1);
    for (pan, tilt) in [(30.0, -10.0), (-120.0, 20.0), (150.0, -40.0), (0.0, 0.0)] {
        ptu.goto_deg(pan, tilt).await.unwrap();
        assert!(
            !sim.with(|s| s.aux_ptu().unwrap().moving()),
            "answered before the move ended"
        );
        let (p, t) = aux_pan_tilt(&sim);
        assert!(
            (p - pan).abs() <= RES_DEG && (t - tilt).abs() <= RES_DEG,
            "{p} {t}"
        );
        let (rp, rt) = ptu.position_deg().await.unwrap();
        assert!((rp - pan).abs() <= RES_DEG && (rt - tilt).abs() <= RES_DEG);
    }
    // Through the trait, radians.
    ptu.move_to(0.5, -0.2).await.unwrap();
    let (p, t) = ptu.position().await.unwrap();
    assert!((p - 0.5).abs() < 1e-3 && (t + 0.2).abs() < 1e-3);
    // The base still drives while its AUX port carries the unit's bytes.
    assert!(robot.state().motors_enabled);
    assert_eq!(AuxLine::new(robot.clone()).dropped(), 0);
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn limits_hold_through_the_aux_port() {
    let (_sim, robot) = robot_with_ptu(Some(PtuSimConfig::default()), 32).await;
    let mut ptu = Ptu46::over_aux(robot.clone(), PtuConfig::default())
        .await
        .unwrap();
    tokio::time::timeout(Duration::from_secs(20), limits_hold(&mut ptu))
        .await
        .expect("errors, not a hang");
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn nothing_on_the_aux_port_is_one_clear_error() {
    let (_sim, robot) = robot_with_ptu(None, 33).await;
    let cfg = PtuConfig {
        reply_timeout: Duration::from_millis(500),
        ..PtuConfig::default()
    };
    let e = tokio::time::timeout(Duration::from_secs(10), Ptu46::over_aux(robot.clone(), cfg))
        .await
        .expect("an error, not a hang")
        .err()
        .expect("no unit answers");
    assert!(matches!(e, RobotError::PtuSilent { .. }), "{e}");
    let line = e.to_string();
    assert!(line.contains("AUX port") && !line.contains('\n'), "{line}");
    // The robot is as it was.
    assert!(robot.next_state().await.is_ok());
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_lost_link_ends_an_aux_read_with_an_error() {
    let (sim, robot) = robot_with_ptu(Some(PtuSimConfig::default()), 34).await;
    let mut ptu = Ptu46::over_aux(robot.clone(), PtuConfig::default())
        .await
        .unwrap();
    sim.stop();
    let e = tokio::time::timeout(Duration::from_secs(10), ptu.goto_deg(40.0, 0.0))
        .await
        .expect("an error, not a hang")
        .unwrap_err();
    assert!(
        matches!(e, RobotError::LinkLost(_) | RobotError::Timeout(_)),
        "{e}"
    );
}
