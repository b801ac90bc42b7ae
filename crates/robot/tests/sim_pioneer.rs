//! The simulated Pioneer on its own, stepped in simulated time: the handshake's
//! states, the watchdog to the millisecond, ESTOP, ENABLE, HEAD, VEL2, SETO,
//! SIM_SET_POSE, the compass and the sonar.
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::Pose2;
use cataglyph_robot::codec::Packet;
use cataglyph_robot::commands::Command;
use cataglyph_robot::identity::RobotIdentity;
use cataglyph_robot::sim_pioneer::{Connection, PioneerSim, PioneerSimConfig};
use cataglyph_robot::sip::{FLAG_ESTOP, FLAG_MOTORS};
use cataglyph_robot_api::{SonarRanger, SonarRing};

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

fn say(sim: &mut PioneerSim, c: Command, at: Duration) -> Vec<Packet> {
    sim.take_packet(&c.to_packet().unwrap(), at)
}

fn open(sim: &mut PioneerSim) {
    assert_eq!(say(sim, Command::Pulse, ms(0))[0].id, 0);
    assert_eq!(say(sim, Command::Open, ms(1))[0].id, 1);
    let id = RobotIdentity::parse(&say(sim, Command::Close, ms(2))[0]).unwrap();
    assert_eq!(id.subclass, "p2at");
    assert!(say(sim, Command::Open, ms(3)).is_empty());
    assert_eq!(sim.connection(), Connection::Open);
    say(sim, Command::Enable(true), ms(4));
}

fn robot() -> PioneerSim {
    PioneerSim::new(PioneerSimConfig::default()).unwrap()
}

#[test]
fn the_handshake_goes_through_its_states_and_out_of_order_resets() {
    let mut sim = robot();
    assert!(
        say(&mut sim, Command::Open, ms(0)).is_empty(),
        "SYNC1 before SYNC0"
    );
    assert_eq!(sim.connection(), Connection::Idle);
    say(&mut sim, Command::Pulse, ms(1));
    assert_eq!(sim.connection(), Connection::Synced0);
    say(&mut sim, Command::Stop, ms(2));
    assert_eq!(sim.connection(), Connection::Idle, "junk in the handshake");
    open(&mut sim);
    // Open: SYNC0 is PULSE now, answered by nothing.
    assert!(say(&mut sim, Command::Pulse, ms(10)).is_empty());
    say(&mut sim, Command::Close, ms(11));
    assert_eq!(sim.connection(), Connection::Idle);
    assert!(!sim.motors());
    assert!(PioneerSim::new(PioneerSimConfig {
        subclass: "p3dx".into(),
        ..PioneerSimConfig::default()
    })
    .is_none());
}

#[test]
fn the_watchdog_stops_two_seconds_after_the_last_packet() {
    let mut sim = robot();
    open(&mut sim);
    say(&mut sim, Command::Vel(400), ms(100));
    say(&mut sim, Command::Pulse, ms(1500));
    sim.advance(ms(3499));
    assert!(sim.velocity().0 > 0.39, "still driving before the deadline");
    assert_eq!(sim.watchdog_trips(), 0);
    sim.advance(ms(4000));
    assert_eq!(sim.watchdog_trips(), 1);
    // 0.4 m/s at the emergency 4 m/s^2: 0.1 s.
    let rest = sim.rest_since().unwrap();
    assert!(rest >= ms(3590) && rest <= ms(3610), "{rest:?}");
}

#[test]
fn estop_is_quick_stop_is_gentle_and_motors_off_ignore_motion() {
    let mut sim = robot();
    open(&mut sim);
    say(&mut sim, Command::Vel(600), ms(10));
    sim.advance(ms(2010));
    say(&mut sim, Command::Stop, ms(2010));
    sim.advance(ms(2510));
    assert!(sim.velocity().0 > 0.3, "STOP decelerates at 0.3 m/s^2");
    say(&mut sim, Command::Vel(600), ms(2510));
    say(&mut sim, Command::EStop, ms(2520));
    sim.advance(ms(2700));
    assert_eq!(sim.velocity().0, 0.0);
    assert!(sim.sip().flags & FLAG_ESTOP != 0);
    say(&mut sim, Command::Enable(false), ms(2800));
    say(&mut sim, Command::Vel(300), ms(2810));
    sim.advance(ms(3500));
    assert_eq!(sim.velocity().0, 0.0);
    assert_eq!(sim.sip().flags & FLAG_MOTORS, 0);
}

#[test]
fn head_turns_to_the_heading_and_vel2_drives_the_wheels() {
    let mut sim = robot();
    open(&mut sim);
    say(&mut sim, Command::Head(90), ms(10));
    for t in (100..6000).step_by(100) {
        say(&mut sim, Command::Pulse, ms(t));
    }
    assert!(
        (sim.odometry().heading - 90f64.to_radians()).abs() < 0.01,
        "{:?}",
        sim.odometry()
    );
    assert_eq!(sim.velocity().1, 0.0);
    say(
        &mut sim,
        Command::Vel2 {
            left: 10,
            right: 10,
        },
        ms(6000),
    );
    sim.advance(ms(8000));
    let (v, w) = sim.velocity();
    assert!((v - 0.2).abs() < 1e-9 && w.abs() < 1e-9, "{v} {w}");
    let sip = sim.sip();
    assert_eq!((sip.left_vel, sip.right_vel), (200, 200));
}

#[test]
fn seto_and_sim_set_pose_move_the_frames_apart() {
    let mut sim = robot();
    open(&mut sim);
    say(
        &mut sim,
        Command::SimSetPose {
            x: 2000,
            y: -1000,
            th: 180,
        },
        ms(10),
    );
    assert!((sim.truth().x - 2.0).abs() < 1e-9 && (sim.truth().y + 1.0).abs() < 1e-9);
    assert!(sim.odometry().x.abs() < 1e-9, "odometry does not jump");
    say(&mut sim, Command::Vel(500), ms(20));
    for t in (100..2000).step_by(100) {
        say(&mut sim, Command::Pulse, ms(t));
    }
    let (odo, truth) = (sim.odometry(), sim.truth());
    assert!(
        odo.x > 0.3 && truth.x < 2.0 - 0.3,
        "odometry forward, world backwards: {odo:?} {truth:?}"
    );
    say(&mut sim, Command::SetO, ms(2000));
    assert!(sim.odometry().x.abs() < 1e-9);
    // Compass: heading 180 degrees reads 180 (clockwise from the x axis), in 2 degree units.
    assert_eq!(sim.sip().compass, 90);
    assert!(wrap_pi(sim.truth().heading - std::f64::consts::PI).abs() < 1e-9);
}

#[test]
fn sonar_reports_free_space_when_on() {
    let mut sim = robot();
    open(&mut sim);
    assert!(sim.sip().sonar.is_empty());
    say(&mut sim, Command::Sonar(true), ms(10));
    let a = sim.sip();
    let b = sim.sip();
    assert_eq!(a.sonar.len(), 4);
    assert_ne!(a.sonar[0].0, b.sonar[0].0, "cycles through the sonars");
    // 5 m at 0.268 mm per unit.
    assert_eq!(a.sonar[0].1, (5000.0f64 / 0.268).round() as u16);
    let (_, refused) = sim.commands();
    say(&mut sim, Command::Move(100), ms(20));
    assert_eq!(
        sim.commands().1,
        refused + 1,
        "MOVE is not simulated, and says so"
    );
}

/// A ranger that hears a wall 1.5 m away with sonar 3 and nothing else.
struct OneEcho {
    ring: SonarRing,
    asked: Arc<Mutex<Vec<(Pose2, u8)>>>,
}

impl SonarRanger for OneEcho {
    fn ring(&self) -> &SonarRing {
        &self.ring
    }

    fn range(&mut self, truth: Pose2, n: u8) -> Option<f64> {
        self.asked.lock().unwrap().push((truth, n));
        (n == 3).then_some(1.5)
    }
}

#[test]
fn sonar_reports_what_its_ranger_hears_at_the_true_pose() {
    let asked = Arc::new(Mutex::new(Vec::new()));
    let mut sim = robot().with_sonar(Box::new(OneEcho {
        ring: SonarRing::p2at(),
        asked: asked.clone(),
    }));
    open(&mut sim);
    say(&mut sim, Command::Sonar(true), ms(10));
    // A whole cycle of the ring: four SIPs of four readings.
    let readings: Vec<(u8, u16)> = (0..4).flat_map(|_| sim.sip().sonar).collect();
    assert_eq!(readings.len(), 16);
    for (n, units) in readings {
        let mm = f64::from(units) * 0.268;
        let want = if n == 3 { 1500.0 } else { 5000.0 };
        assert!((mm - want).abs() <= 0.134 + 1e-9, "sonar {n}: {mm} mm");
    }
    // Asked at the true pose, for each sonar in turn.
    let asked = asked.lock().unwrap();
    assert_eq!(asked.len(), 16);
    assert!(asked
        .iter()
        .all(|(p, _)| p.distance_to(&sim.truth()) < 1e-9));
    let numbers: Vec<u8> = asked.iter().map(|a| a.1).collect();
    assert!(
        numbers.windows(2).all(|w| w[1] == (w[0] + 1) % 16),
        "{numbers:?}"
    );
}
