//! The P2OS driver against the simulated Pioneer, over a pseudo-terminal and
//! over TCP: handshake, driving by commands, keep-alive, a dead client, a
//! corrupted line, a cut cable.
mod common;

use std::f64::consts::FRAC_PI_2;
use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot::codec::{Packet, StreamDecoder};
use cataglyph_robot::commands::Command;
use cataglyph_robot::faults::FaultConfig;
use cataglyph_robot::sim_pioneer::{Accelerations, Connection, PioneerSimConfig};
use cataglyph_robot::transport::{Endpoint, Link};
use cataglyph_robot::DeviceError;
use cataglyph_robot::{LinkState, MobileBase, P2osConfig};
use common::{connect, connect_with, pioneer_on, until, until_sim, Wire};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

async fn handshake_and_identity(wire: Wire) {
    let sim = pioneer_on(wire, PioneerSimConfig::default(), 1).await;
    let robot = connect(&sim).await;
    assert_eq!(robot.identity().name, "Sim");
    assert_eq!(robot.identity().class, "Pioneer");
    assert_eq!(robot.identity().subclass, "p2at");
    let s = until(&robot, Duration::from_secs(3), |s| s.motors_enabled).await;
    assert!((s.battery_volts - 13.0).abs() < 0.05);
    assert_eq!(sim.with(|d| d.connection()), Connection::Open);
    let cfg = robot.config().await.unwrap();
    assert_eq!(cfg.watchdog_ms, 2000);
    assert_eq!(cfg.subtype, "p2at");
    robot.shutdown().await.unwrap();
    until_sim(&sim, Duration::from_secs(2), |d| {
        d.connection() == Connection::Idle
    })
    .await;
    assert!(matches!(robot.state().link, LinkState::Closed(_)));
    assert!(
        robot.stop().await.is_err(),
        "commands after shutdown are errors"
    );
}

#[tokio::test]
async fn handshake_over_pty() {
    handshake_and_identity(Wire::Pty).await;
}

#[tokio::test]
async fn handshake_over_tcp() {
    handshake_and_identity(Wire::Tcp).await;
}

/// Drives 1 m by velocity commands, turns 90 degrees, and compares the driver's
/// odometry with the simulator's truth.
async fn drive_and_turn(wire: Wire) -> (f64, f64) {
    let sim = pioneer_on(wire, PioneerSimConfig::default(), 2).await;
    let robot = connect(&sim).await;
    robot.set_velocity(0.4, 0.0).await.unwrap();
    until(&robot, Duration::from_secs(10), |s| s.pose.x >= 1.0).await;
    robot.stop().await.unwrap();
    until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
    let odo = until(&robot, Duration::from_secs(2), |s| !s.moving)
        .await
        .pose;
    let truth = sim.with(|d| d.truth());
    let dist_err = (odo.x - truth.x).hypot(odo.y - truth.y) / truth.x.hypot(truth.y);
    assert!(truth.x > 1.0 && truth.x < 1.5, "drove {truth:?}");
    // Turn 90 degrees by commands.
    robot.set_velocity(0.0, 30f64.to_radians()).await.unwrap();
    until(&robot, Duration::from_secs(10), |s| {
        wrap_pi(s.pose.heading - odo.heading) >= FRAC_PI_2 - 0.05
    })
    .await;
    robot.stop().await.unwrap();
    until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
    let after = until(&robot, Duration::from_secs(2), |s| !s.moving)
        .await
        .pose;
    let truth_after = sim.with(|d| d.truth());
    let turned = wrap_pi(truth_after.heading - truth.heading);
    let turn_err = (wrap_pi(after.heading - odo.heading) - turned).abs() / turned.abs();
    assert!(turned > 1.4 && turned < 2.0, "turned {turned}");
    robot.shutdown().await.unwrap();
    (dist_err, turn_err)
}

#[tokio::test]
async fn drive_one_metre_and_turn_over_pty() {
    let (d, t) = drive_and_turn(Wire::Pty).await;
    eprintln!(
        "pty: distance error {:.3} %, turn error {:.3} %",
        d * 100.0,
        t * 100.0
    );
    assert!(d < 0.02 && t < 0.02, "odometry off: {d} {t}");
}

#[tokio::test]
async fn drive_one_metre_and_turn_over_tcp() {
    let (d, t) = drive_and_turn(Wire::Tcp).await;
    eprintln!(
        "tcp: distance error {:.3} %, turn error {:.3} %",
        d * 100.0,
        t * 100.0
    );
    assert!(d < 0.02 && t < 0.02, "odometry off: {d} {t}");
}

/// Keep-alive: one velocity command, then 10 s of nothing but the driver's own
/// keep-alive; the simulator's 2 s watchdog must never stop the robot.
async fn keep_alive_holds(wire: Wire) {
    let sim = pioneer_on(wire, PioneerSimConfig::default(), 3).await;
    let robot = connect(&sim).await;
    robot.set_velocity(0.1, 0.0).await.unwrap();
    until_sim(&sim, Duration::from_secs(5), |d| d.velocity().0 > 0.09).await;
    let from = sim.now();
    while sim.now() - from < Duration::from_secs(10) {
        tokio::time::sleep(Duration::from_millis(100)).await;
        let (v, trips) = sim.with(|d| (d.velocity().0, d.watchdog_trips()));
        assert_eq!(trips, 0, "the watchdog stopped the robot");
        assert!(v > 0.09, "robot slowed to {v}");
    }
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn keep_alive_holds_the_robot_moving_over_pty() {
    keep_alive_holds(Wire::Pty).await;
}

#[tokio::test]
async fn keep_alive_holds_the_robot_moving_over_tcp() {
    keep_alive_holds(Wire::Tcp).await;
}

async fn send(link: &mut Link, c: Command) {
    link.write_all(&c.to_packet().unwrap().encode().unwrap())
        .await
        .unwrap();
}

async fn expect_id(link: &mut Link, dec: &mut StreamDecoder, id: u8) -> Packet {
    let mut buf = [0u8; 256];
    let deadline = tokio::time::Instant::now() + Duration::from_secs(2);
    loop {
        while let Some(p) = dec.next_packet() {
            if p.id == id {
                return p;
            }
        }
        let n = tokio::time::timeout_at(deadline, link.read(&mut buf))
            .await
            .expect("answer in time")
            .unwrap();
        dec.push(&buf[..n]);
    }
}

/// A bare client by hand: handshake, motors, a velocity, and then it dies
/// without STOP or CLOSE. The robot must stop by itself within 2.5 s.
async fn dead_client(wire: Wire) -> Duration {
    let sim = pioneer_on(wire, PioneerSimConfig::default(), 4).await;
    let mut link = Link::open(&Endpoint::parse(sim.address()).unwrap(), 9600)
        .await
        .unwrap();
    let mut dec = StreamDecoder::new();
    for (c, id) in [(Command::Pulse, 0), (Command::Open, 1), (Command::Close, 2)] {
        send(&mut link, c).await;
        expect_id(&mut link, &mut dec, id).await;
    }
    for c in [Command::Open, Command::Enable(true), Command::Vel(500)] {
        send(&mut link, c).await;
    }
    // Alive for a while, with a keep-alive every 400 ms, then dead right after one.
    for _ in 0..5 {
        tokio::time::sleep(Duration::from_millis(400)).await;
        send(&mut link, Command::Pulse).await;
    }
    assert!(sim.with(|d| d.velocity().0) > 0.45);
    drop(link);
    let died = sim.now();
    until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
    let stopped = sim.with(|d| d.rest_since()).unwrap();
    assert_eq!(sim.with(|d| d.watchdog_trips()), 1);
    stopped.saturating_sub(died)
}

#[tokio::test]
async fn a_dead_client_stops_the_robot_over_pty() {
    let latency = dead_client(Wire::Pty).await;
    eprintln!(
        "pty: robot at rest {:.2} s after its client died",
        latency.as_secs_f64()
    );
    assert!(latency <= Duration::from_millis(2500), "{latency:?}");
}

#[tokio::test]
async fn a_dead_client_stops_the_robot_over_tcp() {
    let latency = dead_client(Wire::Tcp).await;
    eprintln!(
        "tcp: robot at rest {:.2} s after its client died",
        latency.as_secs_f64()
    );
    assert!(latency <= Duration::from_millis(2500), "{latency:?}");
}

/// 5 % of the bytes corrupted both ways: the driver's pose never jumps off the
/// straight line, it ends where the simulator's odometry is, and it counts
/// what it dropped.
async fn corrupted_line(wire: Wire) {
    let sim = pioneer_on(wire, PioneerSimConfig::default(), 5).await;
    // The link timeout is the driver's alarm for a dead line; with a quarter of
    // the SIPs getting through, ten bad ones in a row (1 s) are not rare, and
    // this test is about the state, not that alarm.
    let cfg = P2osConfig {
        link_timeout: Duration::from_secs(3),
        ..P2osConfig::default()
    };
    let robot = connect_with(&sim, cfg).await;
    let mut rx = robot.subscribe();
    sim.set_faults(FaultConfig {
        corrupt_tx: 0.05,
        corrupt_rx: 0.05,
        ..FaultConfig::default()
    });
    robot.set_velocity(0.3, 0.0).await.unwrap();
    let start = tokio::time::Instant::now();
    let mut last_x = f64::NEG_INFINITY;
    let mut seen = 0;
    while start.elapsed() < Duration::from_secs(5) {
        let s = match tokio::time::timeout(Duration::from_secs(4), rx.recv()).await {
            Ok(Ok(s)) => s,
            Ok(Err(tokio::sync::broadcast::error::RecvError::Lagged(_))) => continue,
            other => panic!("no state: {other:?}"),
        };
        assert_eq!(s.link, LinkState::Up);
        assert!(
            s.pose.x >= last_x - 0.002,
            "x went back: {} -> {}",
            last_x,
            s.pose.x
        );
        assert!(
            s.pose.y.abs() < 0.01 && s.pose.heading.abs() < 0.01,
            "off the line: {:?}",
            s.pose
        );
        last_x = s.pose.x;
        seen += 1;
    }
    sim.set_faults(FaultConfig::default());
    robot.stop().await.unwrap();
    until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
    let s = until(&robot, Duration::from_secs(3), |s| !s.moving).await;
    let odo = sim.with(|d| d.odometry());
    assert!(
        (s.pose.x - odo.x).abs() < 0.005,
        "driver {:?} robot {odo:?}",
        s.pose
    );
    let f = sim.counters().faults;
    let st = robot.decoder_stats();
    eprintln!(
        "{wire:?}: {} bytes corrupted out, {} in; driver: {} SIPs, {} bad checksums, {} bad lengths, {} overruns, {} bytes dropped, {} implausible",
        f.corrupted_tx, f.corrupted_rx, s.updates, st.bad_checksum, st.bad_length, st.overrun, st.dropped_bytes, s.implausible
    );
    assert!(seen > 5 && f.corrupted_tx > 20 && f.corrupted_rx > 2);
    assert!(st.errors() > 0 && st.dropped_bytes > 0, "{st:?}");
    // Every corrupted write costs the driver a packet: none is taken for good.
    assert!(
        st.errors() + st.dropped_bytes / 30 >= f.corrupted_writes / 2,
        "{st:?} {f:?}"
    );
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_corrupted_line_keeps_the_state_consistent_over_pty() {
    corrupted_line(Wire::Pty).await;
}

#[tokio::test]
async fn a_corrupted_line_keeps_the_state_consistent_over_tcp() {
    corrupted_line(Wire::Tcp).await;
}

/// Split and merged writes, junk and dropped SIPs: the driver carries on.
#[tokio::test]
async fn split_merged_junk_and_dropped_sips_are_survived() {
    let sim = pioneer_on(Wire::Pty, PioneerSimConfig::default(), 6).await;
    sim.set_faults(FaultConfig {
        split: true,
        merge: 2,
        junk: 0.3,
        drop_sip: 0.2,
        ..FaultConfig::default()
    });
    let robot = connect(&sim).await;
    robot.send(Command::SetO).unwrap();
    robot.set_velocity(0.2, 0.0).await.unwrap();
    until(&robot, Duration::from_secs(10), |s| s.pose.x > 0.3).await;
    robot.stop().await.unwrap();
    let f = sim.counters().faults;
    assert!(f.split_writes > 0 && f.merged_writes > 0 && f.junk_bytes > 0 && f.dropped_sips > 0);
    assert!(robot.decoder_stats().dropped_bytes >= f.junk_bytes / 2);
    robot.shutdown().await.unwrap();
}

/// A cut cable: the driver reports the loss within 1 s (plus a SIP period),
/// the robot stops by its watchdog, and after the cable is back the driver
/// reconnects to a robot that is still open.
#[tokio::test]
async fn a_cut_link_is_reported_and_reconnection_finds_the_still_open_robot() {
    let sim = pioneer_on(Wire::Tcp, PioneerSimConfig::default(), 7).await;
    let robot = connect(&sim).await;
    robot.set_velocity(0.2, 0.0).await.unwrap();
    until(&robot, Duration::from_secs(5), |s| s.velocity > 0.15).await;
    let mut rx = robot.subscribe();
    sim.set_faults(FaultConfig {
        cut: true,
        ..FaultConfig::default()
    });
    let cut = tokio::time::Instant::now();
    let lost = loop {
        let s = tokio::time::timeout(Duration::from_secs(5), rx.recv())
            .await
            .unwrap()
            .unwrap();
        if let LinkState::Lost(why) = s.link {
            break why;
        }
    };
    let after = cut.elapsed();
    eprintln!(
        "link loss reported after {:.2} s: {lost}",
        after.as_secs_f64()
    );
    assert!(after < Duration::from_millis(1600), "{after:?}");
    assert!(matches!(
        robot.set_velocity(0.1, 0.0).await,
        Err(DeviceError::LinkLost(_))
    ));
    until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
    assert_eq!(sim.with(|d| d.connection()), Connection::Open, "still open");
    sim.set_faults(FaultConfig::default());
    robot.reconnect().await.unwrap();
    let before = robot.state().pose;
    robot.set_velocity(0.2, 0.0).await.unwrap();
    let s = until(&robot, Duration::from_secs(5), |s| {
        s.pose.x > before.x + 0.05
    })
    .await;
    assert_eq!(s.link, LinkState::Up);
    robot.shutdown().await.unwrap();
}

/// A STOP is never undone by the keep-alive: with a keep-alive tick due at
/// almost every turn of the link task, each stop after a velocity command must
/// bring the robot to rest and leave it there, never re-send the old velocity.
#[tokio::test]
async fn a_stop_stays_a_stop_whatever_the_keep_alive() {
    let sim = pioneer_on(Wire::Tcp, PioneerSimConfig::default(), 7).await;
    let cfg = P2osConfig {
        keep_alive: Duration::from_millis(1),
        ..P2osConfig::default()
    };
    let robot = connect_with(&sim, cfg).await;
    for round in 0..10 {
        robot.set_velocity(0.3, 0.0).await.unwrap();
        until_sim(&sim, Duration::from_secs(5), |d| d.velocity().0 > 0.05).await;
        robot.stop().await.unwrap();
        until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
        let rested = sim.now();
        while sim.now() - rested < Duration::from_millis(300) {
            tokio::time::sleep(Duration::from_millis(20)).await;
            let v = sim.with(|d| d.velocity().0);
            assert_eq!(v, 0.0, "round {round}: moving again at {v} m/s after STOP");
        }
    }
    robot.shutdown().await.unwrap();
}

/// Every turn ends within a degree of what was asked (the simulator's truth),
/// from a heading that is no whole degree (HEAD takes whole degrees),
/// whatever the number of HEAD steps.
#[tokio::test]
async fn turns_end_within_a_degree_of_what_was_asked() {
    let sim = pioneer_on(Wire::Pty, PioneerSimConfig::default(), 8).await;
    let robot = connect(&sim).await;
    // Off the whole degrees of the odometry: turn by rate for a while.
    robot.set_velocity(0.0, 0.2).await.unwrap();
    until(&robot, Duration::from_secs(5), |s| s.pose.heading > 0.2).await;
    robot.stop().await.unwrap();
    let s = until(&robot, Duration::from_secs(5), |s| s.rot_velocity == 0.0).await;
    let frac = s.pose.heading.to_degrees().fract();
    assert!(
        frac > 0.05 && frac < 0.95,
        "{} degrees",
        s.pose.heading.to_degrees()
    );
    for deg in [90.0f64, -45.0, 180.0, -200.0, 3.0] {
        let before = sim.with(|d| d.truth().heading);
        robot.turn_by(deg.to_radians()).await.unwrap();
        until_sim(&sim, Duration::from_secs(5), |d| d.rest_since().is_some()).await;
        let turned = wrap_pi(sim.with(|d| d.truth().heading) - before);
        let off = wrap_pi(turned - deg.to_radians()).to_degrees();
        eprintln!("turn {deg}: {off:+.2} degrees off");
        assert!(off.abs() <= 1.0, "turn {deg}: {off} degrees off");
    }
    robot.shutdown().await.unwrap();
}

/// The deceleration a stop is planned with is the one the robot's
/// configuration packet reports, and what a SETA makes it (within the
/// robot's top, as the next configuration packet says); the latency is the
/// serial line's.
#[tokio::test]
async fn motion_limits_come_from_the_configuration_packet() {
    let cfg = PioneerSimConfig {
        accel: Accelerations {
            trans_decel: 600,
            ..Accelerations::P2AT
        },
        ..PioneerSimConfig::default()
    };
    let sim = pioneer_on(Wire::Pty, cfg, 9).await;
    let robot = connect(&sim).await;
    let l = robot.motion_limits();
    assert_eq!((l.accel, l.decel), (0.3, 0.6));
    assert_eq!(l.state_period, Duration::from_millis(100));
    // 64 bytes at 9600 baud, 10 bits each.
    assert!((l.latency.as_secs_f64() - 64.0 * 10.0 / 9600.0).abs() < 1e-9);
    robot.send(Command::SetA(-450)).unwrap();
    assert_eq!(robot.motion_limits().decel, 0.45);
    robot.send(Command::SetA(-5000)).unwrap();
    until(&robot, Duration::from_secs(3), |_| {
        robot.motion_limits().decel == 2.0
    })
    .await;
    assert_eq!(sim.with(|d| d.accelerations().trans_decel), 2000);
    robot.shutdown().await.unwrap();
}

/// Hears a wall 1.5 m away with sonar 3, nothing with the others.
struct WallAtSonar3(cataglyph_robot_api::SonarRing);

impl cataglyph_robot_api::SonarRanger for WallAtSonar3 {
    fn ring(&self) -> &cataglyph_robot_api::SonarRing {
        &self.0
    }

    fn range(&mut self, _truth: cataglyph_core::Pose2, n: u8) -> Option<f64> {
        (n == 3).then_some(1.5)
    }
}

#[tokio::test]
async fn the_sonar_ranges_arrive_in_metres_with_the_ring() {
    let sim = cataglyph_robot::sim_pioneer::PioneerSim::new(PioneerSimConfig::default())
        .unwrap()
        .with_sonar(Box::new(WallAtSonar3(
            cataglyph_robot_api::SonarRing::p2at(),
        )));
    let sim = cataglyph_robot::sim_link::spawn_pty(sim, 7).unwrap();
    let robot = connect_with(
        &sim,
        P2osConfig {
            sonar: true,
            ..P2osConfig::default()
        },
    )
    .await;
    let ring = robot.sonar_ring().expect("the sonar was turned on");
    assert_eq!(ring.transducers.len(), 16);
    let s = until(&robot, Duration::from_secs(5), |s| s.sonar.len() == 16).await;
    for (n, m) in s.sonar {
        let want = if n == 3 { 1.5 } else { 5.0 };
        assert!((m - want).abs() < 0.001, "sonar {n}: {m} m");
    }
    robot.shutdown().await.unwrap();
    // Without SONAR at the handshake: no ring, no readings.
    let quiet = pioneer_on(Wire::Pty, PioneerSimConfig::default(), 8).await;
    let robot = connect(&quiet).await;
    assert!(robot.sonar_ring().is_none());
    let s = until(&robot, Duration::from_secs(3), |s| s.motors_enabled).await;
    assert!(s.sonar.is_empty());
    robot.shutdown().await.unwrap();
}
