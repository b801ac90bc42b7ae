//! The PTU-46 driver against the simulated unit, over a pseudo-terminal and TCP.
mod common;

use std::time::{Duration, Instant};

use cataglyph_robot::faults::FaultConfig;
use cataglyph_robot::sim_link::{spawn_pty, spawn_tcp, SimHandle};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::{PanTilt, Ptu46, PtuConfig, RobotError};
use common::limits_hold;

async fn unit(tcp: bool) -> SimHandle<PtuSim> {
    let sim = PtuSim::new(PtuSimConfig::default());
    if tcp {
        spawn_tcp(sim, "127.0.0.1:0", 11).await.unwrap()
    } else {
        spawn_pty(sim, 11).unwrap()
    }
}

async fn sweep_of_eight(tcp: bool) {
    let sim = unit(tcp).await;
    let mut ptu = Ptu46::connect(sim.address(), PtuConfig::default())
        .await
        .unwrap();
    let res = ptu.pan_axis().deg_per_position;
    assert!((res - 185.1428 / 3600.0).abs() < 1e-9);
    assert_eq!((ptu.tilt_axis().min, ptu.tilt_axis().max), (-907, 604));
    let lim = ptu.limits();
    assert!((lim.pan_max.to_degrees() - 158.9).abs() < 0.1);
    ptu.set_speed_deg(120.0, 60.0).await.unwrap();
    for k in 0..8 {
        let pan = -150.0 + 300.0 * k as f64 / 7.0;
        let tilt = if k % 2 == 0 { -20.0 } else { 15.0 };
        ptu.goto_deg(pan, tilt).await.unwrap();
        let (p, t) = sim.with(|d| d.position());
        assert!(!sim.with(|d| d.moving()), "answered before the move ended");
        assert!(
            (p * res - pan).abs() <= res && (t * res - tilt).abs() <= res,
            "{k}: {p} {t}"
        );
        let (rp, rt) = ptu.position_deg().await.unwrap();
        assert!((rp - pan).abs() <= res && (rt - tilt).abs() <= res);
    }
    // Through the trait, radians.
    ptu.move_to(0.5, 0.0).await.unwrap();
    let (p, _) = ptu.position().await.unwrap();
    assert!((p - 0.5).abs() < 1e-3);
}

#[tokio::test]
async fn a_sweep_of_eight_positions_over_pty() {
    sweep_of_eight(false).await;
}

#[tokio::test]
async fn a_sweep_of_eight_positions_over_tcp() {
    sweep_of_eight(true).await;
}

#[tokio::test]
async fn out_of_limit_requests_are_errors_not_hangs() {
    let sim = unit(false).await;
    let mut ptu = Ptu46::connect(sim.address(), PtuConfig::default())
        .await
        .unwrap();
    tokio::time::timeout(Duration::from_secs(20), limits_hold(&mut ptu))
        .await
        .expect("errors, not a hang");
}

#[tokio::test]
async fn a_limit_report_in_velocity_mode_is_an_error() {
    let sim = unit(true).await;
    let mut ptu = Ptu46::connect(sim.address(), PtuConfig::default())
        .await
        .unwrap();
    ptu.command("CV").await.unwrap();
    ptu.command("PS2500").await.unwrap();
    tokio::time::sleep(Duration::from_millis(1500)).await;
    assert!(matches!(
        ptu.command("PP").await,
        Err(RobotError::PtuLimit("pan"))
    ));
}

#[tokio::test]
async fn a_cut_line_times_out_with_an_error() {
    let sim = unit(false).await;
    let mut ptu = Ptu46::connect(sim.address(), PtuConfig::default())
        .await
        .unwrap();
    sim.set_faults(FaultConfig {
        cut: true,
        ..FaultConfig::default()
    });
    let t = Instant::now();
    assert!(matches!(
        ptu.goto_deg(20.0, 0.0).await,
        Err(RobotError::Timeout(_))
    ));
    assert!(t.elapsed() < Duration::from_secs(5));
}

#[tokio::test]
async fn a_split_and_junky_line_still_works() {
    let sim = unit(false).await;
    sim.set_faults(FaultConfig {
        split: true,
        ..FaultConfig::default()
    });
    let mut ptu = Ptu46::connect(sim.address(), PtuConfig::default())
        .await
        .unwrap();
    ptu.goto_deg(-30.0, 10.0).await.unwrap();
    assert!(sim.counters().faults.split_writes > 0);
}
