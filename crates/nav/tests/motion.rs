//! Driving and turning the simulated Pioneer through the navigation loop's
//! motion commands: distances by odometry, obstacles, a stuck base, a lost
//! link; and the stop planned from the deceleration, on bases of any
//! acceleration, state period and latency.

use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::Duration;

use cataglyph_core::Pose2;
use cataglyph_nav::avoid::{AvoidConfig, Guard};
use cataglyph_nav::motion::{drive, drive_guarded, turn, turn_in_place, DriveConfig, DriveOutcome};
use cataglyph_nav::NavError;
use cataglyph_render::presets;
use cataglyph_robot_api::MotionLimits;
use cataglyph_robot_api::{BaseState, BoxFuture, DeviceResult, MobileBase};
use cataglyph_sim::{OdometryNoise, SimFaults, SimRobot, SimRobotConfig, SonarNoise};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
    // Commanded to 0.6 m; the stop is planned from the deceleration, so the
    // robot comes to rest within a few millimetres of it.
    assert!((d - 0.6).abs() < 0.005, "odometry {d}");
    assert!(
        (t.x - 7.6).abs() < 0.005 && (t.y - 3.0).abs() < 1e-6,
        "{t:?}"
    );
    assert!(r.is_stopped());
    // Backwards, the same.
    let out = run(drive(&r, -0.4, &cfg)).unwrap();
    assert!(
        matches!(out, DriveOutcome::Done(d) if (d - 0.4).abs() < 0.005),
        "{out:?}"
    );
    assert!((r.truth().x - 7.2).abs() < 0.005, "{:?}", r.truth());
    // Zero is no motion; a distance that is no number is refused.
    assert_eq!(run(drive(&r, 0.0, &cfg)).unwrap(), DriveOutcome::Done(0.0));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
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
    // In place, a turn is what was asked, a full circle included.
    run(turn_in_place(&r, std::f64::consts::TAU, &cfg)).unwrap();
    let h = cataglyph_core::angle::wrap_pi(r.truth().heading - std::f64::consts::FRAC_PI_2);
    assert!(h.abs() < 0.02, "{:?}", r.truth());
    assert!(
        r.trajectory().iter().any(|p| p.heading.cos() < -0.99),
        "went round"
    );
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
fn the_sonar_stops_the_drive_short_of_the_wall() {
    // Facing the south wall from 1.5 m, told to drive 2 m, with the sonar
    // (the default errors, missed echoes too) guarding the drive.
    let world = presets::load("robot-lab").unwrap();
    for seed in 0..5 {
        let r = SimRobot::new(
            &world,
            Pose2::new(7.0, 1.5, -std::f64::consts::FRAC_PI_2),
            SimRobotConfig {
                sonar: Some(SonarNoise::default()),
                seed,
                ..SimRobotConfig::default()
            },
        )
        .unwrap();
        let guard = Guard::of_base(&r, AvoidConfig::default())
            .unwrap()
            .expect("the sonar is on");
        let cfg = DriveConfig::default();
        run(guard.settle(&r, &cfg)).unwrap();
        let out = run(drive_guarded(&r, 2.0, &cfg, Some(&guard))).unwrap();
        // It stood short, at rest, never touching: the disc's edge about
        // the stop gap from the wall.
        let DriveOutcome::Obstructed(d) = out else {
            panic!("seed {seed}: {out:?}");
        };
        let gap = r.truth().y - 0.25;
        assert!(
            d > 1.0 && gap > 0.05 && gap < 0.2,
            "seed {seed}: {d} m, gap {gap}"
        );
        assert!(r.is_stopped());
        assert!(r.trajectory().len() > 10);
    }
    // Without a guard the same drive runs into the wall.
    let r = robot(Pose2::new(7.0, 1.5, -std::f64::consts::FRAC_PI_2));
    let out = run(drive(&r, 2.0, &DriveConfig::default())).unwrap();
    assert!(matches!(out, DriveOutcome::Blocked(_)), "{out:?}");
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

/// A base in simulated time that brakes and reports as told: a state every
/// `period`, a command acting `latency` after the state it answers, the speed
/// ramping at `accel` up and `decel` down.
struct RampBase {
    ramp: Mutex<Ramp>,
    /// What the base says of itself (the planner's model).
    says: MotionLimits,
}

struct Ramp {
    t: f64,
    x: f64,
    v: f64,
    command: f64,
    /// Commands on their way: when they act, and the speed.
    pending: VecDeque<(f64, f64)>,
    period: f64,
    latency: f64,
    accel: f64,
    decel: f64,
    updates: u64,
}

impl Ramp {
    fn state(&self) -> BaseState {
        let mut s = BaseState::initial();
        s.pose = Pose2::new(self.x, 0.0, 0.0);
        // Whole millimetres per second, as a Pioneer reports its wheels.
        s.velocity = (self.v * 1000.0).round() / 1000.0;
        s.moving = self.v != 0.0;
        s.motors_enabled = true;
        s.updates = self.updates;
        s
    }

    fn tell(&mut self, v: f64) {
        let at = self.t + self.latency;
        self.pending.push_back((at, v));
    }

    fn run(&mut self, secs: f64) {
        const DT: f64 = 1e-4;
        let end = self.t + secs;
        while self.t < end - 1e-12 {
            while self.pending.front().is_some_and(|(at, _)| *at <= self.t) {
                self.command = self.pending.pop_front().map(|(_, v)| v).unwrap_or(0.0);
            }
            let faster = self.command.abs() > self.v.abs() && self.command * self.v >= 0.0;
            let step = if faster { self.accel } else { self.decel } * DT;
            let dv = (self.command - self.v).clamp(-step, step);
            let v0 = self.v;
            self.v += dv;
            self.x += (v0 + self.v) / 2.0 * DT;
            self.t += DT;
        }
        self.updates += 1;
    }
}

impl MobileBase for RampBase {
    fn set_velocity(&self, v: f64, _w: f64) -> BoxFuture<'_, DeviceResult<()>> {
        self.ramp.lock().unwrap().tell(v);
        Box::pin(async { Ok(()) })
    }
    fn turn_by(&self, _delta: f64) -> BoxFuture<'_, DeviceResult<()>> {
        Box::pin(async { Ok(()) })
    }
    fn stop(&self) -> BoxFuture<'_, DeviceResult<()>> {
        self.set_velocity(0.0, 0.0)
    }
    fn state(&self) -> BaseState {
        self.ramp.lock().unwrap().state()
    }
    fn next_state(&self) -> BoxFuture<'_, DeviceResult<BaseState>> {
        let mut r = self.ramp.lock().unwrap();
        let period = r.period;
        r.run(period);
        let s = r.state();
        Box::pin(async move { Ok(s) })
    }
    fn motion_limits(&self) -> MotionLimits {
        self.says
    }
}

/// Seeded random bases and drives: from 0.1 to 2 m either way, 0.1 to
/// 0.8 m/s, accelerations and decelerations from 0.2 to 1.2 m/s^2, a state
/// every 50 to 200 ms, 0 to 80 ms of latency, and in half the cases a
/// latency the base misjudges by up to 50 ms either way. Every drive ends at
/// rest within 1 cm of the target, and within 6 mm where the base knows its
/// latency (3000 cases gave 5.8 and 7.5 mm at worst).
#[test]
fn any_base_stops_where_it_was_asked() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut worst = (0.0f64, 0.0f64);
    for case in 0..1000 {
        let target = rng.gen_range(0.1..2.0) * if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        let speed = rng.gen_range(0.1..0.8);
        let period = rng.gen_range(0.05..0.2);
        let latency: f64 = rng.gen_range(0.0..0.08);
        let misjudged = rng.gen_bool(0.5);
        let said = if misjudged {
            (latency + rng.gen_range(-0.05..0.05)).max(0.0)
        } else {
            latency
        };
        let ramp = Ramp {
            t: 0.0,
            x: 0.0,
            v: 0.0,
            command: 0.0,
            pending: VecDeque::new(),
            period,
            latency,
            accel: rng.gen_range(0.2..1.2),
            decel: rng.gen_range(0.2..1.2),
            updates: 0,
        };
        let base = RampBase {
            says: MotionLimits {
                accel: ramp.accel,
                decel: ramp.decel,
                state_period: Duration::from_secs_f64(period),
                latency: Duration::from_secs_f64(said),
            },
            ramp: Mutex::new(ramp),
        };
        let cfg = DriveConfig {
            speed,
            ..DriveConfig::default()
        };
        let out = run(drive(&base, target, &cfg)).unwrap();
        let at_end = base.ramp.lock().unwrap().x;
        // Where it really comes to rest: the last millimetre per second too.
        base.ramp.lock().unwrap().run(1.0);
        let end = base.ramp.lock().unwrap().x;
        let off = end - target;
        let slot = if misjudged {
            &mut worst.1
        } else {
            &mut worst.0
        };
        *slot = slot.max(off.abs());
        let bound = if misjudged { 0.01 } else { 0.006 };
        assert!(
            matches!(out, DriveOutcome::Done(d) if (d - at_end.abs()).abs() < 1e-9),
            "case {case}: {out:?} at {end}"
        );
        assert!(
            off.abs() <= bound,
            "case {case}: {target:.3} m at {speed:.2} m/s, decel {:.2}, period {period:.3} s, latency {latency:.3} s (said {said:.3}): ended {off:+.4} m off",
            base.says.decel
        );
        assert_eq!(base.ramp.lock().unwrap().v, 0.0, "case {case}: not at rest");
    }
    eprintln!(
        "worst: {:.1} mm with the latency known, {:.1} mm misjudged",
        worst.0 * 1000.0,
        worst.1 * 1000.0
    );
}
