//! Helpers shared by the integration tests: simulators on a pseudo-terminal
//! or on an ephemeral TCP port of 127.0.0.1.
#![allow(dead_code)]

use std::time::Duration;

use cataglyph_robot::sim_link::{spawn_pty, spawn_tcp, SimHandle};
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::{BaseState, MobileBase, P2osConfig, P2osRobot, Ptu46, RobotError};

/// Which cable the test uses.
#[derive(Debug, Clone, Copy)]
pub enum Wire {
    Pty,
    Tcp,
}

pub async fn pioneer_on(wire: Wire, cfg: PioneerSimConfig, seed: u64) -> SimHandle<PioneerSim> {
    let sim = PioneerSim::new(cfg).expect("known subclass");
    match wire {
        Wire::Pty => spawn_pty(sim, seed).expect("pty"),
        Wire::Tcp => spawn_tcp(sim, "127.0.0.1:0", seed).await.expect("tcp"),
    }
}

pub async fn connect(sim: &SimHandle<PioneerSim>) -> P2osRobot {
    connect_with(sim, P2osConfig::default()).await
}

pub async fn connect_with(sim: &SimHandle<PioneerSim>, cfg: P2osConfig) -> P2osRobot {
    P2osRobot::connect(sim.address(), cfg)
        .await
        .unwrap_or_else(|e| panic!("connect to {}: {e}", sim.address()))
}

/// Waits for states until `done` says so, or panics after `within`.
pub async fn until(
    robot: &P2osRobot,
    within: Duration,
    mut done: impl FnMut(&BaseState) -> bool,
) -> BaseState {
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let s = tokio::time::timeout_at(deadline, robot.next_state())
            .await
            .expect("condition not reached in time")
            .expect("state");
        if done(&s) {
            return s;
        }
    }
}

/// Waits (real time, polling) until the simulator says so, or panics.
pub async fn until_sim(
    sim: &SimHandle<PioneerSim>,
    within: Duration,
    mut done: impl FnMut(&mut PioneerSim) -> bool,
) {
    let deadline = tokio::time::Instant::now() + within;
    while !sim.with(&mut done) {
        assert!(
            tokio::time::Instant::now() < deadline,
            "simulator condition not reached in time"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// A unit's limits hold, however its bytes travel: moves outside them are
/// refused by the driver, the unit's own refusal (past the driver's check)
/// comes back as an error, and the unit moves afterwards.
pub async fn limits_hold(ptu: &mut Ptu46) {
    assert!(matches!(
        ptu.goto_deg(170.0, 0.0).await,
        Err(RobotError::OutOfRange(_))
    ));
    assert!(matches!(
        ptu.goto_deg(0.0, -80.0).await,
        Err(RobotError::OutOfRange(_))
    ));
    match ptu.command("PP99999").await {
        Err(RobotError::Ptu(m)) => assert!(m.contains("Maximum"), "{m}"),
        other => panic!("{other:?}"),
    }
    assert!(
        ptu.command("PP 1").await.is_err(),
        "no spaces inside a command"
    );
    ptu.goto_deg(10.0, 5.0).await.unwrap();
}
