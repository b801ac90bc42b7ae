//! Connecting to the wrong thing: a missing device, a busy port, a silent
//! device, garbage, nothing listening; and baud scanning. Each is a clear error
//! within a few seconds, never a hang or a panic.
mod common;

use std::time::{Duration, Instant};

use cataglyph_robot::commands::Command;
use cataglyph_robot::pty::PtyMaster;
use cataglyph_robot::sim_pioneer::Connection;
use cataglyph_robot::sim_pioneer::PioneerSimConfig;
use cataglyph_robot::transport::{Endpoint, Link};
use cataglyph_robot::MobileBase;
use cataglyph_robot::{P2osConfig, P2osRobot, RobotError};
use common::{connect, pioneer_on, Wire};
use tokio::io::AsyncWriteExt;

const FEW_SECONDS: Duration = Duration::from_secs(8);

async fn fails(address: &str) -> RobotError {
    let t = Instant::now();
    let e = P2osRobot::connect(address, P2osConfig::default())
        .await
        .err()
        .expect("must not connect");
    assert!(
        t.elapsed() < FEW_SECONDS,
        "{address}: took {:?}",
        t.elapsed()
    );
    e
}

#[tokio::test]
async fn a_missing_device() {
    let e = fails("/dev/cataglyph-missing").await;
    assert!(matches!(e, RobotError::NoDevice { .. }), "{e}");
    assert!(e.to_string().contains("no such device"));
}

#[tokio::test]
async fn a_bad_address() {
    assert!(matches!(
        fails("udp://x:1").await,
        RobotError::BadAddress(_)
    ));
}

#[tokio::test]
async fn a_busy_port() {
    let sim = pioneer_on(Wire::Pty, PioneerSimConfig::default(), 21).await;
    let robot = connect(&sim).await;
    let e = fails(sim.address()).await;
    assert!(matches!(e, RobotError::Busy { .. }), "{e}");
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn a_device_that_never_answers() {
    let pty = PtyMaster::open().unwrap();
    let e = fails(&pty.path().display().to_string()).await;
    assert!(matches!(e, RobotError::NoAnswer { .. }), "{e}");
    assert!(e.to_string().contains("9600"), "{e}");
}

#[tokio::test]
async fn a_device_that_sends_garbage() {
    let mut pty = PtyMaster::open().unwrap();
    let path = pty.path().display().to_string();
    let noise = tokio::spawn(async move {
        let mut x: u32 = 12345;
        loop {
            let chunk: Vec<u8> = (0..32)
                .map(|_| {
                    x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    (x >> 16) as u8
                })
                .collect();
            let _ = pty.write_all(&chunk).await;
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    });
    let e = fails(&path).await;
    noise.abort();
    assert!(matches!(e, RobotError::NotPioneer { .. }), "{e}");
}

#[tokio::test]
async fn nothing_listening_on_tcp() {
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let e = fails(&format!("tcp://127.0.0.1:{port}")).await;
    assert!(matches!(e, RobotError::Open { .. }), "{e}");
}

#[tokio::test]
async fn a_tcp_server_that_says_nothing() {
    let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = l.local_addr().unwrap();
    let hold = tokio::spawn(async move {
        let (_s, _) = l.accept().await.unwrap();
        tokio::time::sleep(Duration::from_secs(30)).await;
    });
    let e = fails(&format!("tcp://{addr}")).await;
    hold.abort();
    assert!(matches!(e, RobotError::NoAnswer { .. }), "{e}");
}

async fn found_at(baud: u32) {
    let cfg = PioneerSimConfig {
        baud,
        ..PioneerSimConfig::default()
    };
    let sim = pioneer_on(Wire::Pty, cfg, 22).await;
    let robot = connect(&sim).await;
    assert_eq!(robot.baud(), Some(baud));
    assert!(sim.counters().garbled_in > 0 || baud == 9600);
    robot.shutdown().await.unwrap();
}

#[tokio::test]
async fn baud_scanning_finds_38400() {
    found_at(38400).await;
}

#[tokio::test]
async fn baud_scanning_finds_57600_last() {
    found_at(57600).await;
}

#[tokio::test]
async fn a_robot_left_open_by_a_dead_client_is_closed_and_reopened() {
    let sim = pioneer_on(Wire::Pty, PioneerSimConfig::default(), 23).await;
    {
        // A client that opens the robot and goes away without CLOSE.
        let ep = Endpoint::parse(sim.address()).unwrap();
        let mut link = Link::open(&ep, 9600).await.unwrap();
        for c in [Command::Pulse, Command::Open, Command::Close, Command::Open] {
            link.write_all(&c.to_packet().unwrap().encode().unwrap())
                .await
                .unwrap();
            tokio::time::sleep(Duration::from_millis(150)).await;
        }
    }
    assert_eq!(sim.with(|d| d.connection()), Connection::Open);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let robot = connect(&sim).await;
    assert_eq!(sim.with(|d| d.connection()), Connection::Open);
    assert!(robot.next_state().await.unwrap().updates > 0);
    robot.shutdown().await.unwrap();
}
