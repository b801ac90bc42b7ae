//! A simulated Pioneer 2AT that speaks P2OS: connection state, the handshake,
//! SIPs, unicycle motion with the firmware's acceleration limits (the P2AT's
//! defaults, set by SETA and SETRA, reported in the configuration packet), a
//! compass (with the seeded faults of [`CompassFaults`]), the watchdog,
//! ENABLE/STOP/ESTOP, the auxiliary serial port (TTY2, GETAUX, SERAUX) with
//! a PTU-46 on it if asked, and the simulator-only commands.
//!
//! Pure: time is a `Duration` since the simulation started, given by the caller,
//! so tests step it; [`crate::sim_link`] runs it on a pseudo-terminal or TCP.

use std::f64::consts::TAU;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cataglyph_core::angle::{wrap_pi, wrap_two_pi};
use cataglyph_core::Pose2;
use cataglyph_robot_api::compass::{CompassFaultState, CompassFaults};
use cataglyph_robot_api::SonarRanger;

use crate::codec::{Packet, StreamDecoder};
use crate::commands::{Command, SYNC0, SYNC1, SYNC2};
use crate::identity::{RobotConfig, RobotIdentity, WorkingConfig};
use crate::sim_aux::AuxPort;
use crate::sim_link::{Device, Outgoing};
use crate::sim_ptu::{PtuSim, PtuSimConfig};
use crate::sip::{
    baud_of_code, heading_units, position_units, RobotParams, Sip, FLAG_ESTOP, FLAG_MOTORS,
    FLAG_SONAR_MASK,
};

/// Deceleration of an emergency stop, the watchdog and motors off, m/s^2.
const EMERGENCY_DECEL: f64 = 4.0;
/// The same for turning, rad/s^2.
const EMERGENCY_ROT_DECEL: f64 = 8.0;
/// Longest integration step.
const STEP: Duration = Duration::from_millis(10);
/// Range every sonar reads: the simulated world is open floor.
const FREE_RANGE_MM: f64 = 5000.0;
/// Sonar readings per SIP, cycling through the 16 sonars.
const SONAR_PER_SIP: u8 = 4;
/// The SIP's compass byte when there is no reading: a compass gives 0 to 179
/// (units of 2 degrees), and [`Sip::compass_deg`] takes anything from 180 as
/// none; 255 is the byte of a robot without a compass.
pub const NO_COMPASS: u8 = 255;
/// The most a SETA may set, mm/s^2 (the P2AT's TransAccelTop).
pub const TRANS_ACCEL_TOP: u16 = 2000;
/// The most a SETRA may set, deg/s^2 (the P2AT's RotAccelTop).
pub const ROT_ACCEL_TOP: u16 = 300;

/// The robot's acceleration settings in the firmware's units: what SETA
/// (translation, mm/s^2; negative for the deceleration) and SETRA (rotation,
/// deg/s^2; negative for the deceleration) set and the configuration packet
/// reports (TransAccel, TransDecel, RotAccel, RotDecel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Accelerations {
    /// Translational acceleration, mm/s^2.
    pub trans_accel: u16,
    /// Translational deceleration, mm/s^2.
    pub trans_decel: u16,
    /// Rotational acceleration, deg/s^2.
    pub rot_accel: u16,
    /// Rotational deceleration, deg/s^2.
    pub rot_decel: u16,
}

impl Accelerations {
    /// The Pioneer 2AT's FLASH defaults: 300 mm/s^2 and 100 deg/s^2, both
    /// ways.
    pub const P2AT: Accelerations = Accelerations {
        trans_accel: 300,
        trans_decel: 300,
        rot_accel: 100,
        rot_decel: 100,
    };
}

impl Default for Accelerations {
    fn default() -> Self {
        Accelerations::P2AT
    }
}

/// How the simulated robot is set up.
#[derive(Debug, Clone)]
pub struct PioneerSimConfig {
    /// Name in the SYNC2 answer.
    pub name: String,
    /// Subclass in the SYNC2 answer (fixes the conversion factors).
    pub subclass: String,
    /// The serial rate the robot listens at.
    pub baud: u32,
    /// Stop after this long without a command.
    pub watchdog: Duration,
    /// SIP period.
    pub sip_period: Duration,
    /// Battery voltage reported.
    pub battery_volts: f64,
    /// Where the robot starts in the world.
    pub start: Pose2,
    /// The compass's faults (none: it reads the true heading, to its 2 degree
    /// steps); an absent or dropped reading sends [`NO_COMPASS`].
    pub compass: CompassFaults,
    /// The acceleration settings it starts with (each within its top, and
    /// not zero).
    pub accel: Accelerations,
    /// A PTU-46 on the auxiliary serial port, answering what TTY2 sends it
    /// through GETAUX; `None`: nothing is plugged in there.
    pub aux_ptu: Option<PtuSimConfig>,
}

impl Default for PioneerSimConfig {
    fn default() -> Self {
        PioneerSimConfig {
            name: "Sim".into(),
            subclass: "p2at".into(),
            baud: 9600,
            watchdog: Duration::from_secs(2),
            sip_period: Duration::from_millis(100),
            battery_volts: 13.0,
            start: Pose2::new(0.0, 0.0, 0.0),
            compass: CompassFaults::none(),
            accel: Accelerations::P2AT,
            aux_ptu: None,
        }
    }
}

/// Where the robot's side of the connection stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connection {
    /// Waiting for SYNC0.
    Idle,
    /// SYNC0 answered.
    Synced0,
    /// SYNC1 answered.
    Synced1,
    /// SYNC2 answered, waiting for OPEN.
    Ready,
    /// Open: streaming SIPs, taking commands.
    Open,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Rotation {
    Velocity(f64),
    /// Turn to this odometry heading.
    Heading(f64),
}

/// What the simulator's sonar hears ([`PioneerSim::with_sonar`]), shared
/// by its clones.
#[derive(Clone)]
struct Ranger(Arc<Mutex<Box<dyn SonarRanger>>>);

impl std::fmt::Debug for Ranger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Ranger")
    }
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct PioneerSim {
    cfg: PioneerSimConfig,
    params: RobotParams,
    conn: Connection,
    baud: u32,
    now: Duration,
    next_sip: Duration,
    truth: Pose2,
    odo_origin: Pose2,
    v: f64,
    w: f64,
    target_v: f64,
    rotation: Rotation,
    max_v: f64,
    max_w: f64,
    accel: Accelerations,
    motors: bool,
    estop: bool,
    sonar: bool,
    sonar_cursor: u8,
    ranger: Option<Ranger>,
    last_command: Duration,
    watchdog_tripped: bool,
    watchdog_trips: u64,
    rest_since: Option<Duration>,
    commands: u64,
    refused: u64,
    decoder: StreamDecoder,
    exit: bool,
    /// Where the compass faults' dropout streams stand.
    compass_faults: CompassFaultState,
    aux: AuxPort,
}

/// The SIP's compass byte of a heading (radians counter-clockwise from the
/// world's x axis): clockwise, in units of 2 degrees, 0 to 179.
fn compass_units(heading: f64) -> u8 {
    ((wrap_two_pi(-heading) / TAU * 180.0).round() as u16 % 180) as u8
}

/// Moves `x` towards `target` by at most `step`.
fn approach(x: f64, target: f64, step: f64) -> f64 {
    if (target - x).abs() <= step {
        target
    } else {
        x + step * (target - x).signum()
    }
}

/// The rate at which a speed `x` goes to `target`: `up` when it speeds up in
/// the same direction, `down` when it slows down or reverses.
fn ramp_rate(x: f64, target: f64, up: f64, down: f64) -> f64 {
    if target.abs() > x.abs() && target * x >= 0.0 {
        up
    } else {
        down
    }
}

/// SETA or SETRA: a positive value sets the acceleration, a negative one
/// the deceleration, each within `top`.
fn set_ramp(accel: &mut u16, decel: &mut u16, value: i32, top: u16) {
    let v = u16::try_from(value.unsigned_abs())
        .unwrap_or(u16::MAX)
        .min(top);
    if value > 0 {
        *accel = v;
    } else {
        *decel = v;
    }
}

impl PioneerSim {
    /// A robot at its start pose, idle; `None` for a subclass without known
    /// factors, compass faults that do not validate
    /// ([`CompassFaults::validate`]) or an acceleration of zero or above its
    /// top.
    pub fn new(cfg: PioneerSimConfig) -> Option<PioneerSim> {
        let params = RobotParams::for_subclass(&cfg.subclass)?;
        cfg.compass.validate().ok()?;
        let a = cfg.accel;
        let fits = |v: u16, top: u16| (1..=top).contains(&v);
        if !(fits(a.trans_accel, TRANS_ACCEL_TOP)
            && fits(a.trans_decel, TRANS_ACCEL_TOP)
            && fits(a.rot_accel, ROT_ACCEL_TOP)
            && fits(a.rot_decel, ROT_ACCEL_TOP))
        {
            return None;
        }
        Some(PioneerSim {
            params,
            conn: Connection::Idle,
            baud: cfg.baud,
            now: Duration::ZERO,
            next_sip: Duration::ZERO,
            truth: cfg.start,
            odo_origin: cfg.start,
            v: 0.0,
            w: 0.0,
            target_v: 0.0,
            rotation: Rotation::Velocity(0.0),
            max_v: params.top_vel_mm_s / 1000.0,
            max_w: 100f64.to_radians(),
            accel: a,
            motors: false,
            estop: false,
            sonar: false,
            sonar_cursor: 0,
            ranger: None,
            last_command: Duration::ZERO,
            watchdog_tripped: false,
            watchdog_trips: 0,
            rest_since: Some(Duration::ZERO),
            commands: 0,
            refused: 0,
            decoder: StreamDecoder::new(),
            exit: false,
            compass_faults: CompassFaultState::new(),
            aux: AuxPort::new(cfg.aux_ptu.clone().map(PtuSim::new)),
            cfg,
        })
    }

    /// The simulator with its sonar hearing what `ranger` says at the true
    /// pose (the world's walls and boxes, from `cataglyph-sim`'s
    /// `SimSonar`), instead of open floor; a reading without an echo is the
    /// ranger's maximum range. The sonar still answers only once the SONAR
    /// command turned it on.
    pub fn with_sonar(mut self, ranger: Box<dyn SonarRanger>) -> PioneerSim {
        self.ranger = Some(Ranger(Arc::new(Mutex::new(ranger))));
        self
    }

    /// The PTU-46 on the auxiliary port, if one is plugged in, as of the last
    /// time the simulation ran (at every packet and every SIP period; call
    /// [`PioneerSim::advance`] with the present time first for the state of
    /// this moment).
    pub fn aux_ptu(&self) -> Option<&PtuSim> {
        self.aux.device()
    }

    /// The acceleration settings in force.
    pub fn accelerations(&self) -> Accelerations {
        self.accel
    }

    /// Where the robot really is in the world.
    pub fn truth(&self) -> Pose2 {
        self.truth
    }
    /// What its odometry says (the frame of the last SETO).
    pub fn odometry(&self) -> Pose2 {
        self.odo_origin.inverse().compose(&self.truth)
    }
    /// Forward speed m/s and turn rate rad/s.
    pub fn velocity(&self) -> (f64, f64) {
        (self.v, self.w)
    }
    /// The connection state.
    pub fn connection(&self) -> Connection {
        self.conn
    }
    /// The rate the robot listens at (HOSTBAUD changes it).
    pub fn listening_baud(&self) -> u32 {
        self.baud
    }
    /// Motors enabled.
    pub fn motors(&self) -> bool {
        self.motors
    }
    /// When the last packet from the client arrived.
    pub fn last_command_at(&self) -> Duration {
        self.last_command
    }
    /// Since when the robot has been at rest, if it is.
    pub fn rest_since(&self) -> Option<Duration> {
        self.rest_since
    }
    /// How often the watchdog stopped the robot.
    pub fn watchdog_trips(&self) -> u64 {
        self.watchdog_trips
    }
    /// Valid packets taken, and packets refused (bad argument, unknown command).
    pub fn commands(&self) -> (u64, u64) {
        (self.commands, self.refused)
    }
    /// What the robot's own stream decoder dropped.
    pub fn decoder_stats(&self) -> crate::codec::DecoderStats {
        self.decoder.stats()
    }

    /// Runs the physics, and the device on the auxiliary port, up to `now`.
    pub fn advance(&mut self, now: Duration) {
        self.run_to(now);
    }

    /// [`PioneerSim::advance`]; when the device on the auxiliary port wants
    /// to run next.
    fn run_to(&mut self, now: Duration) -> Option<Duration> {
        let aux_wake = self.aux.advance(now);
        while self.now < now {
            let mut dt = (now - self.now).min(STEP);
            let deadline = self.last_command + self.cfg.watchdog;
            let moving_or_told = self.v != 0.0
                || self.w != 0.0
                || self.target_v != 0.0
                || self.rotation != Rotation::Velocity(0.0);
            if !self.watchdog_tripped && moving_or_told {
                if self.now >= deadline {
                    self.watchdog_tripped = true;
                    self.watchdog_trips += 1;
                    self.target_v = 0.0;
                    self.rotation = Rotation::Velocity(0.0);
                } else {
                    // End the step on the deadline, so the watchdog acts on time.
                    dt = dt.min(deadline - self.now);
                }
            }
            self.step(dt.as_secs_f64());
            self.now += dt;
            if self.v == 0.0 && self.w == 0.0 {
                self.rest_since.get_or_insert(self.now);
            } else {
                self.rest_since = None;
            }
        }
        aux_wake
    }

    fn step(&mut self, dt: f64) {
        let emergency = self.estop || self.watchdog_tripped || !self.motors;
        let mm = |v: u16| f64::from(v) / 1000.0;
        let deg = |v: u16| f64::from(v).to_radians();
        let a = self.accel;
        let target_v = if emergency { 0.0 } else { self.target_v };
        let rate = if emergency {
            EMERGENCY_DECEL
        } else {
            ramp_rate(self.v, target_v, mm(a.trans_accel), mm(a.trans_decel))
        };
        self.v = approach(self.v, target_v, rate * dt);
        let target_w = if emergency {
            0.0
        } else {
            match self.rotation {
                Rotation::Velocity(w) => w,
                Rotation::Heading(h) => {
                    let err = wrap_pi(h - self.odometry().heading);
                    // The fastest turn that can still stop on the target.
                    let w = (2.0 * deg(a.rot_decel) * err.abs()).sqrt().min(self.max_w);
                    if err.abs() < 0.002 {
                        0.0
                    } else {
                        w.copysign(err)
                    }
                }
            }
        };
        let rot_rate = if emergency {
            EMERGENCY_ROT_DECEL
        } else {
            ramp_rate(self.w, target_w, deg(a.rot_accel), deg(a.rot_decel))
        };
        self.w = approach(self.w, target_w, rot_rate * dt);
        let mid = self.truth.heading + self.w * dt / 2.0;
        self.truth = Pose2::new(
            self.truth.x + self.v * mid.cos() * dt,
            self.truth.y + self.v * mid.sin() * dt,
            self.truth.heading + self.w * dt,
        );
    }

    fn identity(&self) -> RobotIdentity {
        RobotIdentity {
            name: self.cfg.name.clone(),
            class: "Pioneer".into(),
            subclass: self.cfg.subclass.clone(),
        }
    }

    fn config_packet(&self) -> RobotConfig {
        let baud_code = crate::sip::BAUD_CODES
            .iter()
            .find(|(_, b)| *b == self.baud)
            .map_or(0, |(c, _)| *c);
        RobotConfig {
            robot_type: "Pioneer".into(),
            subtype: self.cfg.subclass.clone(),
            serial: "SIM0001".into(),
            four_motors: true,
            rot_vel_top: self.params.top_rot_vel_deg_s as u16,
            trans_vel_top: self.params.top_vel_mm_s as u16,
            rot_accel_top: ROT_ACCEL_TOP,
            trans_accel_top: TRANS_ACCEL_TOP,
            pwm_max: 1000,
            name: self.cfg.name.clone(),
            sip_cycle_ms: self.cfg.sip_period.as_millis().min(255) as u8,
            host_baud: baud_code,
            aux_baud: 0,
            gripper: 0,
            front_sonar: 1,
            rear_sonar: 1,
            low_battery: 110,
            rev_count: 16570,
            watchdog_ms: self.cfg.watchdog.as_millis().min(65535) as u16,
            working: Some(WorkingConfig {
                normal_mpacs: 0,
                stall_val: 200,
                stall_count: 100,
                joy_vel: 300,
                joy_rot_vel: 50,
                rot_vel_max: self.max_w.to_degrees().round() as u16,
                trans_vel_max: (self.max_v * 1000.0).round() as u16,
                rot_accel: self.accel.rot_accel,
                rot_decel: self.accel.rot_decel,
                rot_kp: 40,
                rot_kv: 20,
                rot_ki: 0,
                trans_accel: self.accel.trans_accel,
                trans_decel: self.accel.trans_decel,
                trans_kp: 40,
                trans_kv: 30,
                trans_ki: 0,
            }),
        }
    }

    fn start_motion(&mut self) {
        self.estop = false;
        self.watchdog_tripped = false;
    }

    /// Takes one packet from the client at `now`; returns the answers.
    pub fn take_packet(&mut self, p: &Packet, now: Duration) -> Vec<Packet> {
        self.advance(now);
        self.last_command = now;
        use Connection::*;
        let echo = |id| vec![Packet::new(id, Vec::new())];
        match (self.conn, p.id) {
            (Open, _) => self.command(p, now),
            (_, SYNC0) => {
                self.conn = Synced0;
                echo(SYNC0)
            }
            (Synced0 | Synced1, SYNC1) => {
                self.conn = Synced1;
                echo(SYNC1)
            }
            (Synced1 | Ready, SYNC2) => {
                self.conn = Ready;
                vec![self.identity().to_packet()]
            }
            (Ready, SYNC1) => {
                self.conn = Open;
                self.next_sip = now;
                Vec::new()
            }
            (Ready, _) => Vec::new(),
            _ => {
                self.conn = Idle;
                Vec::new()
            }
        }
    }

    fn command(&mut self, p: &Packet, now: Duration) -> Vec<Packet> {
        let c = match Command::from_packet(p) {
            Ok(c) => c,
            Err(e) => {
                tracing::debug!("simulated robot refuses packet {:#04X}: {e}", p.id);
                self.refused += 1;
                return Vec::new();
            }
        };
        self.commands += 1;
        let mm = |v: i32| f64::from(v) / 1000.0;
        let odo_heading = self.odometry().heading;
        match c {
            Command::Pulse | Command::Open => {}
            Command::Close => {
                self.conn = Connection::Idle;
                self.motors = false;
                self.target_v = 0.0;
                self.rotation = Rotation::Velocity(0.0);
            }
            Command::Enable(on) => {
                self.motors = on;
                if !on {
                    self.target_v = 0.0;
                    self.rotation = Rotation::Velocity(0.0);
                }
            }
            Command::SetA(a) if a != 0 => {
                let r = &mut self.accel;
                set_ramp(&mut r.trans_accel, &mut r.trans_decel, a, TRANS_ACCEL_TOP);
            }
            Command::SetV(v) => self.max_v = mm(v).clamp(0.0, self.params.top_vel_mm_s / 1000.0),
            Command::SetO => self.odo_origin = self.truth,
            Command::SetRv(v) => {
                self.max_w = f64::from(v)
                    .to_radians()
                    .clamp(0.0, self.params.top_rot_vel_deg_s.to_radians())
            }
            Command::SetRa(a) if a != 0 => {
                let r = &mut self.accel;
                set_ramp(&mut r.rot_accel, &mut r.rot_decel, a, ROT_ACCEL_TOP);
            }
            Command::Tty2(bytes) => {
                self.aux.send(&bytes, now);
                return self.aux.answer().into_iter().collect();
            }
            Command::GetAux(n) => {
                self.aux.ask(n);
                return self.aux.answer().into_iter().collect();
            }
            Command::Sonar(on) => self.sonar = on,
            Command::Config => return vec![self.config_packet().to_packet()],
            Command::HostBaud(code) => {
                if let Some(b) = baud_of_code(code) {
                    self.baud = b;
                }
            }
            Command::Stop => {
                self.target_v = 0.0;
                self.rotation = Rotation::Velocity(0.0);
            }
            Command::EStop => {
                self.estop = true;
                self.target_v = 0.0;
                self.rotation = Rotation::Velocity(0.0);
            }
            Command::SimSetPose { x, y, th } => {
                // Moving the robot does not move its odometry.
                let odo = self.odometry();
                self.truth = Pose2::new(mm(x), mm(y), f64::from(th).to_radians());
                self.odo_origin = self.truth.compose(&odo.inverse());
            }
            Command::SimReset => {
                self.truth = self.cfg.start;
                self.odo_origin = self.truth;
                self.v = 0.0;
                self.w = 0.0;
                self.target_v = 0.0;
                self.rotation = Rotation::Velocity(0.0);
            }
            Command::SimExit => self.exit = true,
            motion if self.motors => {
                self.start_motion();
                match motion {
                    Command::Vel(v) => self.target_v = mm(v).clamp(-self.max_v, self.max_v),
                    Command::RVel(d) | Command::Rotate(d) => {
                        let w = f64::from(d).to_radians();
                        self.rotation = Rotation::Velocity(w.clamp(-self.max_w, self.max_w));
                    }
                    Command::Head(d) => {
                        self.rotation = Rotation::Heading(wrap_pi(f64::from(d).to_radians()))
                    }
                    Command::DHead(d) => {
                        self.rotation =
                            Rotation::Heading(wrap_pi(odo_heading + f64::from(d).to_radians()))
                    }
                    Command::Vel2 { left, right } => {
                        let div = self.params.vel2_divisor;
                        let (v, w) = self
                            .params
                            .body_of(f64::from(left) * div, f64::from(right) * div);
                        self.target_v = (v / 1000.0).clamp(-self.max_v, self.max_v);
                        self.rotation = Rotation::Velocity(w.clamp(-self.max_w, self.max_w));
                    }
                    _ => self.refused += 1,
                }
            }
            // Motion with the motors off, MOVE: not simulated.
            _ => self.refused += 1,
        }
        Vec::new()
    }

    /// The SIP of the robot's present state.
    pub fn sip(&mut self) -> Sip {
        let p = &self.params;
        let odo = self.odometry();
        let (l, r) = p.wheels_of(self.v * 1000.0, self.w);
        let th = heading_units(odo.heading, p);
        let control = match self.rotation {
            Rotation::Heading(h) => heading_units(h, p),
            Rotation::Velocity(_) => th,
        };
        let mut flags = 0;
        if self.motors {
            flags |= FLAG_MOTORS;
        }
        if self.sonar {
            flags |= FLAG_SONAR_MASK;
        }
        if self.estop {
            flags |= FLAG_ESTOP;
        }
        // A compass reads clockwise from north (the world's x axis here), at
        // the true pose, through its faults.
        let t = self.truth;
        let compass = self
            .cfg
            .compass
            .read(t.heading, t.x, t.y, 0.0, &mut self.compass_faults)
            .map_or(NO_COMPASS, compass_units);
        let sonar = if self.sonar {
            (0..SONAR_PER_SIP)
                .map(|k| {
                    let n = (self.sonar_cursor + k) % 16;
                    // The world's range where a ranger hears it; open
                    // floor (no echo) otherwise.
                    let mm = match &self.ranger {
                        Some(Ranger(r)) => {
                            let mut r = r.lock().unwrap_or_else(|e| e.into_inner());
                            let max = r.ring().max_range * 1000.0;
                            r.range(t, n).map_or(max, |m| m * 1000.0)
                        }
                        None => FREE_RANGE_MM,
                    };
                    (n, (mm / p.range_conv_mm).round().clamp(0.0, 65535.0) as u16)
                })
                .collect()
        } else {
            Vec::new()
        };
        self.sonar_cursor = (self.sonar_cursor + SONAR_PER_SIP) % 16;
        Sip {
            moving: self.v != 0.0 || self.w != 0.0,
            x: position_units(odo.x * 1000.0, p),
            y: position_units(odo.y * 1000.0, p),
            th,
            left_vel: l.round().clamp(-32768.0, 32767.0) as i16,
            right_vel: r.round().clamp(-32768.0, 32767.0) as i16,
            battery: (self.cfg.battery_volts * 10.0).round().clamp(0.0, 255.0) as u8,
            stall_bumpers: [0, 0],
            control,
            flags,
            compass,
            sonar,
            tail: Vec::new(),
        }
    }
}

impl Device for PioneerSim {
    fn receive(&mut self, bytes: &[u8], now: Duration) -> Vec<Outgoing> {
        self.decoder.push(bytes);
        let mut out = Vec::new();
        while let Some(p) = self.decoder.next_packet() {
            for r in self.take_packet(&p, now) {
                out.extend(r.encode().ok().map(Outgoing::reply));
            }
        }
        out
    }

    fn poll(&mut self, now: Duration) -> (Vec<Outgoing>, Option<Duration>) {
        let aux_wake = self.run_to(now);
        let mut out = Vec::new();
        if self.conn != Connection::Open {
            return (out, Some(now + self.cfg.sip_period));
        }
        if let Some(p) = self.aux.answer() {
            out.extend(p.encode().ok().map(Outgoing::reply));
        }
        if now >= self.next_sip {
            out.extend(self.sip().to_packet().encode().ok().map(Outgoing::sip));
            // Keep the 100 ms rhythm even when a tick comes late.
            while self.next_sip <= now {
                self.next_sip += self.cfg.sip_period;
            }
        }
        (
            out,
            Some(aux_wake.map_or(self.next_sip, |w| w.min(self.next_sip))),
        )
    }

    fn baud(&self) -> Option<u32> {
        Some(self.baud)
    }

    fn take_exit(&mut self) -> bool {
        std::mem::take(&mut self.exit)
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use cataglyph_robot_api::compass::CompassFault;
    use cataglyph_robot_api::MobileBase;

    use super::*;
    use crate::sim_link::spawn_pty;
    use crate::{P2osConfig, P2osRobot};

    fn robot(compass: CompassFaults, heading: f64) -> PioneerSim {
        PioneerSim::new(PioneerSimConfig {
            start: Pose2::new(1.0, 2.0, heading),
            compass,
            ..PioneerSimConfig::default()
        })
        .unwrap()
    }

    /// The compass as the driver decodes it from the SIP's bytes: radians
    /// counter-clockwise, or `None`.
    fn decoded(sim: &mut PioneerSim) -> Option<f64> {
        let sip = Sip::parse(&sim.sip().to_packet()).unwrap();
        sip.compass_deg().map(|d| wrap_pi(-d.to_radians()))
    }

    #[test]
    fn a_bias_moves_the_sip_compass() {
        let bias = CompassFaults::from(CompassFault::Bias(20f64.to_radians()));
        for deg in [0.0f64, 37.0, 90.0, 179.0, -45.0, -170.0] {
            let heading = deg.to_radians();
            let clean = decoded(&mut robot(CompassFaults::none(), heading)).unwrap();
            assert!(wrap_pi(clean - heading).abs() <= 1.01f64.to_radians());
            let biased = decoded(&mut robot(bias.clone(), heading)).unwrap();
            let off = wrap_pi(biased - heading).to_degrees();
            assert!((off - 20.0).abs() <= 1.01, "heading {deg}: {off} off");
        }
        // heading 0 plus 20 degrees counter-clockwise is 340 clockwise: 170 units
        assert_eq!(robot(bias, 0.0).sip().compass, 170);
    }

    #[test]
    fn an_absent_or_dropped_compass_sends_no_reading() {
        let mut sim = robot(CompassFault::Absent.into(), 0.3);
        for _ in 0..20 {
            assert_eq!(sim.sip().compass, NO_COMPASS);
            assert_eq!(decoded(&mut sim), None);
        }
        let mut sim = robot(
            CompassFault::Dropout {
                probability: 0.5,
                seed: 3,
            }
            .into(),
            0.3,
        );
        let readings: Vec<Option<f64>> = (0..400).map(|_| decoded(&mut sim)).collect();
        let missing = readings.iter().filter(|r| r.is_none()).count();
        assert!((150..250).contains(&missing), "{missing} of 400 missing");
        for r in readings.into_iter().flatten() {
            assert!(wrap_pi(r - 0.3).abs() <= 1.01f64.to_radians());
        }
    }

    #[test]
    fn a_field_is_read_at_the_true_pose() {
        let field: CompassFaults = "field:40:2".parse().unwrap();
        for (x, y) in [(0.0, 0.0), (1.5, -2.0), (4.0, 3.0)] {
            let mut sim = PioneerSim::new(PioneerSimConfig {
                start: Pose2::new(x, y, 1.0),
                compass: field.clone(),
                ..PioneerSimConfig::default()
            })
            .unwrap();
            let expected = wrap_pi(1.0 + field.bias_at(x, y));
            let got = decoded(&mut sim).unwrap();
            assert!(wrap_pi(got - expected).abs() <= 1.01f64.to_radians());
        }
    }

    #[test]
    fn bad_compass_faults_are_refused() {
        assert!(PioneerSim::new(PioneerSimConfig {
            compass: CompassFault::Dropout {
                probability: 2.0,
                seed: 1
            }
            .into(),
            ..PioneerSimConfig::default()
        })
        .is_none());
    }

    /// An open robot with its motors on, at time zero.
    fn open_robot(cfg: PioneerSimConfig) -> PioneerSim {
        let mut sim = PioneerSim::new(cfg).unwrap();
        let t = Duration::ZERO;
        for id in [SYNC0, SYNC1, SYNC2, SYNC1] {
            sim.take_packet(&Packet::new(id, Vec::new()), t);
        }
        assert_eq!(sim.connection(), Connection::Open);
        tell(&mut sim, Command::Enable(true), t);
        sim
    }

    fn tell(sim: &mut PioneerSim, c: Command, at: Duration) -> Vec<Packet> {
        sim.take_packet(&c.to_packet().unwrap(), at)
    }

    fn working(sim: &mut PioneerSim, at: Duration) -> WorkingConfig {
        let answer = tell(sim, Command::Config, at);
        RobotConfig::parse(&answer[0]).unwrap().working.unwrap()
    }

    #[test]
    fn accelerations_are_the_p2at_defaults_set_by_seta_and_setra() {
        let mut sim = open_robot(PioneerSimConfig::default());
        let t = Duration::ZERO;
        let w = working(&mut sim, t);
        assert_eq!(
            (w.trans_accel, w.trans_decel, w.rot_accel, w.rot_decel),
            (300, 300, 100, 100)
        );
        assert_eq!((w.trans_vel_max, w.rot_vel_max), (1200, 100));
        tell(&mut sim, Command::SetA(-600), t);
        tell(&mut sim, Command::SetA(5000), t);
        tell(&mut sim, Command::SetRa(-50), t);
        tell(&mut sim, Command::SetRa(80), t);
        let w = working(&mut sim, t);
        assert_eq!(
            (w.trans_accel, w.trans_decel, w.rot_accel, w.rot_decel),
            (TRANS_ACCEL_TOP, 600, 80, 50),
            "a setting above its top is the top"
        );
        assert_eq!(
            sim.accelerations(),
            Accelerations {
                trans_accel: TRANS_ACCEL_TOP,
                trans_decel: 600,
                rot_accel: 80,
                rot_decel: 50
            }
        );
        // Settings of zero, or above the tops, do not make a robot.
        for bad in [
            Accelerations {
                trans_decel: 0,
                ..Accelerations::P2AT
            },
            Accelerations {
                rot_accel: ROT_ACCEL_TOP + 1,
                ..Accelerations::P2AT
            },
        ] {
            assert!(PioneerSim::new(PioneerSimConfig {
                accel: bad,
                ..PioneerSimConfig::default()
            })
            .is_none());
        }
    }

    /// Speeds up at TransAccel, brakes at TransDecel: from 0.3 m/s a STOP
    /// takes v^2 / 2a more metres.
    #[test]
    fn a_stop_brakes_at_the_deceleration() {
        for decel in [300u16, 600] {
            let mut sim = open_robot(PioneerSimConfig {
                accel: Accelerations {
                    trans_decel: decel,
                    ..Accelerations::P2AT
                },
                ..PioneerSimConfig::default()
            });
            tell(&mut sim, Command::Vel(300), Duration::ZERO);
            // 1 s to reach 0.3 m/s at 0.3 m/s^2, then cruise.
            let at = Duration::from_millis(1500);
            tell(&mut sim, Command::Pulse, at);
            assert!((sim.velocity().0 - 0.3).abs() < 1e-9);
            let from = sim.truth().x;
            tell(&mut sim, Command::Stop, at);
            sim.advance(Duration::from_secs(4));
            let braked = sim.truth().x - from;
            let want = 0.09 / (2.0 * f64::from(decel) / 1000.0);
            assert!(
                (braked - want).abs() < 0.002,
                "{decel}: {braked} for {want}"
            );
        }
    }

    #[test]
    fn the_aux_port_carries_bytes_to_and_from_the_unit() {
        let mut sim = open_robot(PioneerSimConfig {
            aux_ptu: Some(PtuSimConfig::default()),
            ..PioneerSimConfig::default()
        });
        let t = Duration::ZERO;
        // Echo is on at power-up; GETAUX 0 forgets it.
        assert!(tell(&mut sim, Command::Tty2(b" ".to_vec()), t).is_empty());
        tell(&mut sim, Command::GetAux(0), t);
        assert!(tell(&mut sim, Command::Tty2(b"ED FT PX ".to_vec()), t).is_empty());
        // The words echoed (before echo goes off), then "*", "*" and "* 3090".
        let want = b"ED FT PX *\r\n*\r\n* 3090\r\n";
        let mut got = Vec::new();
        let answer = tell(&mut sim, Command::GetAux(6), t);
        got.extend_from_slice(seraux_bytes_of(&answer));
        while got.len() < want.len() {
            got.extend_from_slice(seraux_bytes_of(&tell(&mut sim, Command::GetAux(1), t)));
        }
        assert_eq!(got, want);
        // Nothing more: a GETAUX waits for its bytes, and gets them when the
        // unit answers later (the end of a move, for A).
        assert!(tell(&mut sim, Command::GetAux(3), t).is_empty());
        let first = tell(&mut sim, Command::Tty2(b"PP1000 A ".to_vec()), t);
        assert_eq!(seraux_bytes_of(&first), b"*\r\n", "PP1000 answers at once");
        tell(&mut sim, Command::GetAux(3), t);
        let answers = |out: Vec<Outgoing>| -> Vec<Packet> {
            out.into_iter()
                .filter(|o| !o.is_sip)
                .map(|o| Packet::decode(&o.bytes).unwrap())
                .collect()
        };
        let (during, wake) = sim.poll(Duration::from_millis(500));
        assert!(answers(during).is_empty(), "A waits for the move");
        assert!(wake.unwrap() <= Duration::from_millis(600));
        let pan = sim.aux_ptu().unwrap().pan_tilt().0.to_degrees();
        assert!((pan - 500.0 * 185.1428 / 3600.0).abs() < 0.1, "{pan}");
        let (done, _) = sim.poll(Duration::from_millis(1100));
        assert_eq!(seraux_bytes_of(&answers(done)), b"*\r\n");
        // No unit on the port: the bytes go nowhere and nothing comes back.
        let mut bare = open_robot(PioneerSimConfig::default());
        assert!(tell(&mut bare, Command::Tty2(b"PP ".to_vec()), t).is_empty());
        assert!(tell(&mut bare, Command::GetAux(1), t).is_empty());
        assert!(bare.poll(Duration::from_secs(1)).0.iter().all(|o| o.is_sip));
        assert_eq!(
            bare.commands().1,
            0,
            "TTY2 and GETAUX are commands it takes"
        );
    }

    fn seraux_bytes_of(answer: &[Packet]) -> &[u8] {
        crate::aux_port::seraux_bytes(&answer[0]).unwrap()
    }

    /// The driver over a pseudo-terminal: the state's compass once the SIPs
    /// come in.
    fn driver_compass(compass: CompassFaults, heading: f64) -> Option<f64> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            let sim = spawn_pty(robot(compass, heading), 4).unwrap();
            let driver = P2osRobot::connect(sim.address(), P2osConfig::default())
                .await
                .unwrap();
            // a few SIPs, so that the state is the simulator's
            let mut state = driver.next_state().await.unwrap();
            for _ in 0..3 {
                state = tokio::time::timeout(Duration::from_secs(3), driver.next_state())
                    .await
                    .expect("a SIP")
                    .unwrap();
            }
            driver.shutdown().await.unwrap();
            state.compass
        })
    }

    #[test]
    fn the_driver_reads_the_faults() {
        let biased = driver_compass(CompassFault::Bias(20f64.to_radians()).into(), 0.5)
            .expect("a biased compass reads");
        let off = wrap_pi(biased - 0.5).to_degrees();
        assert!((off - 20.0).abs() <= 1.01, "{off} off");
        assert_eq!(driver_compass(CompassFault::Absent.into(), 0.5), None);
        // North reads 0, not -0 (which prints as "-0").
        let north = driver_compass(CompassFaults::none(), 0.0).expect("a compass reads");
        assert!(north == 0.0 && north.is_sign_positive(), "{north}");
    }
}
