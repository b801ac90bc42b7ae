//! The P2OS driver: a task that owns the link, reads SIPs into a shared state,
//! writes commands, keeps the robot alive, notices a lost link and stops the
//! robot on the way out.

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use tokio::io::AsyncReadExt;
use tokio::sync::{broadcast, mpsc, oneshot};
use tokio::task::JoinHandle;
use tokio::time::{Instant, MissedTickBehavior};

use crate::aux_port::{seraux_bytes, AuxInbox, SERAUX_ID};
use crate::codec::{DecoderStats, Packet, StreamDecoder};
use crate::commands::Command;
use crate::error::{Result, RobotError};
use crate::handshake::{connect, write_command, Connected, P2osConfig};
use crate::identity::{RobotConfig, RobotIdentity, CONFIG_ID};
use crate::sip::{Odometry, RobotParams, Sip, FLAG_ESTOP, FLAG_MOTORS};
use crate::transport::{Endpoint, Link};
use cataglyph_robot_api::{
    BaseState, BoxFuture, Compass, DeviceError, DeviceResult, LinkState, MobileBase,
};
use cataglyph_robot_api::{MotionLimits, SonarRing};

/// Margins of the check that refuses SIPs a robot cannot have sent: speeds
/// beyond 1.5 times the top speeds, plus slack for bunched arrivals.
const PLAUSIBLE_SPEED_FACTOR: f64 = 1.5;
const PLAUSIBLE_SLACK_S: f64 = 0.2;
/// After this many SIPs refused in a row the odometry starts afresh from the
/// robot's counters (the robot really is where it says, e.g. after SETO).
const REANCHOR_AFTER: u32 = 3;
/// How long `connect` waits for the configuration packet, which tells the
/// robot's deceleration and SIP period.
const CONFIG_AT_CONNECT: Duration = Duration::from_secs(1);
/// Bytes on a serial line between a SIP leaving the robot and the commands
/// that answer it arriving there (a SIP with a few sonar readings, VEL and
/// RVEL): the latency a stop is planned with.
const LATENCY_BYTES: f64 = 64.0;
/// Bits a byte takes on the line (8N1).
const BITS_PER_BYTE: f64 = 10.0;
/// The SIP cycles, milliseconds, taken from a configuration packet; others
/// are left for the default.
const SIP_CYCLE_MS: std::ops::RangeInclusive<u8> = 20..=250;

enum Request {
    /// Sends one command; what the keep-alive re-sends stays as it is.
    Send(Command),
    /// Sends `send` in order and makes `keep` what the keep-alive re-sends
    /// (PULSE when empty), in one step of the link task: as two requests, a
    /// keep-alive tick between them would re-send the motion being replaced,
    /// and a STOP followed by that old velocity would leave the robot driving.
    Motion {
        send: Vec<Command>,
        keep: Vec<Command>,
    },
    Config(oneshot::Sender<RobotConfig>),
    Shutdown(String, oneshot::Sender<()>),
}

/// The state shared by the link task and the users of the driver.
struct Shared {
    params: RobotParams,
    inner: Mutex<Tracked>,
    updates: broadcast::Sender<BaseState>,
    /// How the robot brakes and reports, from its configuration packet and
    /// the SETA commands sent; the latency from the serial rate.
    limits: Mutex<MotionLimits>,
    /// Bytes from the auxiliary serial port (SERAUX packets).
    aux: AuxInbox,
}

struct Tracked {
    state: BaseState,
    odometry: Odometry,
    last_accepted: Option<Instant>,
    refused_in_a_row: u32,
    /// What the stream decoder kept and dropped, as of the last SIP.
    decoder: DecoderStats,
}

impl Shared {
    fn set_link(&self, link: LinkState) {
        let mut t = self.inner.lock().unwrap();
        t.state.link = link;
        let _ = self.updates.send(t.state.clone());
    }

    fn link(&self) -> LinkState {
        self.inner.lock().unwrap().state.link.clone()
    }

    /// Takes the acceleration, deceleration and SIP period the robot
    /// reports, where they are values a robot can have: a ramp within its
    /// TransAccelTop, a SIP cycle of [`SIP_CYCLE_MS`].
    fn take_config(&self, c: &RobotConfig) {
        let mut l = self.limits.lock().unwrap();
        if let Some(w) = c.working {
            let top = c.trans_accel_top;
            let si = |mm: u16, was: f64| {
                if mm > 0 && mm <= top {
                    f64::from(mm) / 1000.0
                } else {
                    was
                }
            };
            l.accel = si(w.trans_accel, l.accel);
            l.decel = si(w.trans_decel, l.decel);
        }
        if SIP_CYCLE_MS.contains(&c.sip_cycle_ms) {
            l.state_period = Duration::from_millis(u64::from(c.sip_cycle_ms));
        }
    }

    /// Takes a SIP into the state unless it is physically impossible.
    fn take_sip(&self, sip: &Sip, now: Instant, dec: &StreamDecoder) {
        let p = &self.params;
        let mut t = self.inner.lock().unwrap();
        let candidate = t.odometry.peek(sip);
        if let Some(at) = t.last_accepted {
            let dt = (now - at).as_secs_f64() + PLAUSIBLE_SLACK_S;
            let moved = t.state.pose.distance_to(&candidate);
            let turned = wrap_pi(candidate.heading - t.state.pose.heading).abs();
            let max_move = p.top_vel_mm_s / 1000.0 * PLAUSIBLE_SPEED_FACTOR * dt;
            let max_turn = p.top_rot_vel_deg_s.to_radians() * PLAUSIBLE_SPEED_FACTOR * dt;
            if (moved > max_move || turned > max_turn) && t.refused_in_a_row < REANCHOR_AFTER {
                t.refused_in_a_row += 1;
                t.state.implausible += 1;
                t.decoder = dec.stats();
                return;
            }
            if t.refused_in_a_row >= REANCHOR_AFTER {
                tracing::warn!(
                    "odometry jumped and stayed: starting afresh from the robot's counters"
                );
                t.odometry.reset();
            }
        }
        t.refused_in_a_row = 0;
        t.last_accepted = Some(now);
        let pose = t.odometry.accept(sip);
        let s = &mut t.state;
        s.pose = pose;
        let k = 1.0 / 1000.0;
        let (l, r) = (
            f64::from(sip.left_vel) * p.vel_conv,
            f64::from(sip.right_vel) * p.vel_conv,
        );
        let (v, w) = p.body_of(l, r);
        s.velocity = v * k;
        s.rot_velocity = w;
        s.wheels = (l * k, r * k);
        s.battery_volts = f64::from(sip.battery) / 10.0;
        s.stalled = (sip.left_stalled(), sip.right_stalled());
        s.front_bumpers = sip.front_bumpers();
        s.rear_bumpers = sip.rear_bumpers();
        s.motors_enabled = sip.flags & FLAG_MOTORS != 0;
        s.estop = sip.flags & FLAG_ESTOP != 0;
        s.moving = sip.moving;
        // The compass turns clockwise; the project's angles turn
        // counter-clockwise. (Adding zero turns the -0 of north into 0.)
        s.compass = sip.compass_deg().map(|d| wrap_pi(-d.to_radians()) + 0.0);
        for (n, range) in &sip.sonar {
            let m = f64::from(*range) * p.range_conv_mm / 1000.0;
            match s.sonar.iter_mut().find(|(k, _)| k == n) {
                Some(slot) => slot.1 = m,
                None => s.sonar.push((*n, m)),
            }
        }
        s.updates += 1;
        t.decoder = dec.stats();
        let _ = self.updates.send(t.state.clone());
    }
}

struct Session {
    tx: mpsc::UnboundedSender<Request>,
    task: JoinHandle<()>,
    ctrl_c: Option<JoinHandle<()>>,
    /// A duplicate of the link's descriptor, for STOP and CLOSE on drop.
    emergency: Option<std::fs::File>,
}

/// A Pioneer robot over P2OS, on a serial port or a TCP simulator.
pub struct P2osRobot {
    endpoint: Endpoint,
    config: P2osConfig,
    identity: RobotIdentity,
    baud: Option<u32>,
    shared: Arc<Shared>,
    session: Mutex<Option<Session>>,
}

fn farewell() -> Vec<u8> {
    let mut out = Vec::new();
    for c in [Command::Stop, Command::Close] {
        out.extend(c.to_packet().and_then(|p| p.encode()).unwrap_or_default());
    }
    out
}

impl P2osRobot {
    /// Connects: `/dev/ttyUSB0`, `/dev/pts/N` or `tcp://host:port`.
    pub async fn connect(address: &str, config: P2osConfig) -> Result<P2osRobot> {
        let endpoint = Endpoint::parse(address)?;
        let c = connect(&endpoint, &config).await?;
        let (updates, _) = broadcast::channel(64);
        let latency = c.baud.map_or(Duration::ZERO, |b| {
            Duration::from_secs_f64(LATENCY_BYTES * BITS_PER_BYTE / f64::from(b))
        });
        let shared = Arc::new(Shared {
            limits: Mutex::new(MotionLimits {
                latency,
                ..MotionLimits::P2AT
            }),
            aux: AuxInbox::new(),
            params: c.params,
            inner: Mutex::new(Tracked {
                state: BaseState::initial(),
                odometry: Odometry::new(c.params),
                last_accepted: None,
                refused_in_a_row: 0,
                decoder: DecoderStats::default(),
            }),
            updates,
        });
        let robot = P2osRobot {
            endpoint,
            identity: c.identity.clone(),
            baud: c.baud,
            shared,
            session: Mutex::new(None),
            config,
        };
        robot.start(c);
        if let Err(e) = robot.config_within(CONFIG_AT_CONNECT).await {
            tracing::warn!(
                "{}: {e}; stops are planned with the P2AT's default deceleration",
                robot.endpoint
            );
        }
        Ok(robot)
    }

    fn start(&self, c: Connected) {
        let (tx, rx) = mpsc::unbounded_channel();
        let emergency = c.link.duplicate().ok();
        let ctrl_c = self.config.stop_on_ctrl_c.then(|| {
            let tx = tx.clone();
            tokio::spawn(async move {
                if tokio::signal::ctrl_c().await.is_ok() {
                    let (ack, done) = oneshot::channel();
                    let _ = tx.send(Request::Shutdown("interrupted (Ctrl-C)".into(), ack));
                    let _ = done.await;
                }
            })
        });
        let task = tokio::spawn(run_link(
            c.link,
            c.decoder,
            c.backlog,
            rx,
            self.shared.clone(),
            self.config.clone(),
        ));
        self.shared.set_link(LinkState::Up);
        *self.session.lock().unwrap() = Some(Session {
            tx,
            task,
            ctrl_c,
            emergency,
        });
    }

    /// The robot's name, class and subclass.
    pub fn identity(&self) -> &RobotIdentity {
        &self.identity
    }

    /// The conversion factors in use.
    pub fn params(&self) -> RobotParams {
        self.shared.params
    }

    /// Where the robot is connected.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// The bytes from the auxiliary serial port not read yet.
    pub(crate) fn aux_inbox(&self) -> &AuxInbox {
        &self.shared.aux
    }

    /// The serial rate found by the handshake (`None` over TCP).
    pub fn baud(&self) -> Option<u32> {
        self.baud
    }

    /// What the stream decoder has kept and dropped on this link so far.
    pub fn decoder_stats(&self) -> DecoderStats {
        self.shared.inner.lock().unwrap().decoder
    }

    fn request(&self, r: Request) -> Result<()> {
        match self.shared.link() {
            LinkState::Up => {}
            LinkState::Lost(why) => return Err(RobotError::LinkLost(why)),
            LinkState::Closed(why) => return Err(RobotError::Closed(why)),
        }
        let guard = self.session.lock().unwrap();
        let s = guard
            .as_ref()
            .ok_or_else(|| RobotError::Closed("not connected".into()))?;
        s.tx.send(r)
            .map_err(|_| RobotError::LinkLost("the link task has ended".into()))
    }

    /// Sends one command as it is. HOSTBAUD is refused: the driver would lose
    /// the robot; the handshake finds the robot's rate instead.
    pub fn send(&self, c: Command) -> Result<()> {
        if matches!(c, Command::HostBaud(_)) {
            return Err(RobotError::OutOfRange(
                "HOSTBAUD would cut the link; connect at the robot's rate instead".into(),
            ));
        }
        // Check the argument here, where the caller can see the error.
        c.to_packet()?.encode()?;
        if matches!(c, Command::SetO) {
            self.shared.inner.lock().unwrap().odometry.reset();
        }
        if let Command::SetA(a) = c {
            if a != 0 {
                // What was asked, until the configuration packet says what
                // the robot made of it (it keeps within its TransAccelTop).
                let mut l = self.shared.limits.lock().unwrap();
                let slot = if a > 0 { &mut l.accel } else { &mut l.decel };
                *slot = f64::from(a.unsigned_abs()) / 1000.0;
                drop(l);
                self.request(Request::Send(c))?;
                return self.request(Request::Send(Command::Config));
            }
        }
        let stops = matches!(
            c,
            Command::Stop
                | Command::EStop
                | Command::Head(_)
                | Command::DHead(_)
                | Command::Move(_)
        );
        if stops {
            // A new motion mode: the keep-alive must not bring the old velocity back.
            self.request(Request::Motion {
                send: vec![c],
                keep: Vec::new(),
            })
        } else {
            self.request(Request::Send(c))
        }
    }

    /// Drives the wheels independently, m/s (VEL2, in steps of the VEL2 divisor).
    pub fn set_wheels(&self, left: f64, right: f64) -> Result<()> {
        let div = self.shared.params.vel2_divisor;
        let unit = |v: f64| -> Result<i8> {
            let u = (v * 1000.0 / div).round();
            if u.abs() <= 127.0 {
                Ok(u as i8)
            } else {
                Err(RobotError::OutOfRange(format!("wheel speed {v} m/s")))
            }
        };
        let c = Command::Vel2 {
            left: unit(left)?,
            right: unit(right)?,
        };
        self.request(Request::Motion {
            send: vec![c.clone()],
            keep: vec![c],
        })
    }

    /// Asks for the configuration packet.
    pub async fn config(&self) -> Result<RobotConfig> {
        self.config_within(Duration::from_secs(2)).await
    }

    async fn config_within(&self, within: Duration) -> Result<RobotConfig> {
        let (tx, rx) = oneshot::channel();
        self.request(Request::Config(tx))?;
        tokio::time::timeout(within, rx)
            .await
            .map_err(|_| {
                RobotError::Timeout(format!(
                    "no configuration packet in {:.1} s",
                    within.as_secs_f64()
                ))
            })?
            .map_err(|_| RobotError::LinkLost("the link task has ended".into()))
    }

    /// Stops the robot, closes the session and ends the link task.
    pub async fn shutdown(&self) -> Result<()> {
        let (ack, done) = oneshot::channel();
        if self
            .request(Request::Shutdown("shut down".into(), ack))
            .is_ok()
        {
            let _ = tokio::time::timeout(Duration::from_secs(2), done).await;
        }
        let session = self.session.lock().unwrap().take();
        if let Some(s) = session {
            if let Some(c) = s.ctrl_c {
                c.abort();
            }
            let _ = tokio::time::timeout(Duration::from_secs(2), s.task).await;
        }
        Ok(())
    }

    /// Connects again after a lost link, with a fresh handshake; the odometry
    /// goes on from where it was.
    pub async fn reconnect(&self) -> Result<()> {
        let old = self.session.lock().unwrap().take();
        if let Some(s) = old {
            s.task.abort();
            if let Some(c) = s.ctrl_c {
                c.abort();
            }
        }
        let c = connect(&self.endpoint, &self.config).await?;
        if c.identity != self.identity {
            return Err(RobotError::Handshake {
                port: self.endpoint.to_string(),
                reason: format!(
                    "a different robot answered ({}/{}/{})",
                    c.identity.name, c.identity.class, c.identity.subclass
                ),
            });
        }
        self.start(c);
        Ok(())
    }

    /// Every state the driver takes in, from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<BaseState> {
        self.shared.updates.subscribe()
    }
}

/// The next state from `rx`, by `deadline`; a link that is down is an error.
pub(crate) async fn recv_state(
    rx: &mut broadcast::Receiver<BaseState>,
    deadline: Instant,
) -> Result<BaseState> {
    loop {
        match tokio::time::timeout_at(deadline, rx.recv()).await {
            Err(_) => return Err(RobotError::Timeout("no state update in time".into())),
            Ok(Ok(s)) => {
                return match &s.link {
                    LinkState::Up => Ok(s),
                    LinkState::Lost(why) => Err(RobotError::LinkLost(why.clone())),
                    LinkState::Closed(why) => Err(RobotError::Closed(why.clone())),
                }
            }
            Ok(Err(broadcast::error::RecvError::Lagged(_))) => continue,
            Ok(Err(broadcast::error::RecvError::Closed)) => {
                return Err(RobotError::Closed("driver gone".into()))
            }
        }
    }
}

impl Drop for P2osRobot {
    fn drop(&mut self) {
        let Some(s) = self.session.get_mut().ok().and_then(|s| s.take()) else {
            return;
        };
        s.task.abort();
        if let Some(c) = s.ctrl_c {
            c.abort();
        }
        // Written synchronously: the runtime may be gone already.
        if matches!(self.shared.link(), LinkState::Up) {
            if let Some(mut f) = s.emergency {
                let _ = f.write_all(&farewell());
            }
        }
    }
}

impl MobileBase for P2osRobot {
    fn set_velocity(&self, v: f64, w: f64) -> BoxFuture<'_, DeviceResult<()>> {
        Box::pin(async move {
            let p = self.shared.params;
            let mm = (v * 1000.0).round();
            let deg = w.to_degrees().round();
            if !mm.is_finite() || mm.abs() > p.top_vel_mm_s {
                return Err(DeviceError::OutOfRange(format!("speed {v} m/s")));
            }
            if !deg.is_finite() || deg.abs() > p.top_rot_vel_deg_s {
                return Err(DeviceError::OutOfRange(format!("turn rate {w} rad/s")));
            }
            let cmds = vec![Command::Vel(mm as i32), Command::RVel(deg as i32)];
            Ok(self.request(Request::Motion {
                send: cmds.clone(),
                keep: cmds,
            })?)
        })
    }

    fn turn_by(&self, delta: f64) -> BoxFuture<'_, DeviceResult<()>> {
        Box::pin(async move {
            if !delta.is_finite() {
                return Err(DeviceError::OutOfRange(format!("turn of {delta} rad")));
            }
            Ok(crate::turn::turn_by(self, delta).await?)
        })
    }

    fn stop(&self) -> BoxFuture<'_, DeviceResult<()>> {
        Box::pin(async move { Ok(self.send(Command::Stop)?) })
    }

    fn state(&self) -> BaseState {
        self.shared.inner.lock().unwrap().state.clone()
    }

    fn next_state(&self) -> BoxFuture<'_, DeviceResult<BaseState>> {
        Box::pin(async move {
            let mut rx = self.subscribe();
            Ok(recv_state(&mut rx, Instant::now() + self.config.link_timeout * 2).await?)
        })
    }

    /// The acceleration, deceleration and SIP period of the robot's
    /// configuration packet (TransAccel, TransDecel, SipCycle; the P2AT's
    /// defaults until it has answered, and what a SETA asked until it
    /// answers again), and the time the bytes of a SIP and its answer take
    /// at the serial rate (none over TCP).
    fn motion_limits(&self) -> MotionLimits {
        *self.shared.limits.lock().unwrap()
    }

    /// The P2AT's ring ([`SonarRing::p2at`]) when the sonar was turned on
    /// at the handshake ([`P2osConfig::sonar`]): every subclass the driver
    /// knows is a P2AT.
    fn sonar_ring(&self) -> Option<SonarRing> {
        self.config.sonar.then(SonarRing::p2at)
    }
}

impl Compass for P2osRobot {
    fn compass_heading(&self) -> Option<f64> {
        self.state().compass
    }
}

/// Best effort, with a bound: the link may be the thing that failed.
async fn say_goodbye(link: &mut Link) {
    let _ = tokio::time::timeout(Duration::from_millis(300), async {
        for c in [Command::Stop, Command::Close] {
            write_command(link, &c).await?;
        }
        Ok::<(), RobotError>(())
    })
    .await;
}

/// The link task: everything that touches the link after the handshake.
async fn run_link(
    mut link: Link,
    mut dec: StreamDecoder,
    backlog: Vec<Packet>,
    mut rx: mpsc::UnboundedReceiver<Request>,
    shared: Arc<Shared>,
    cfg: P2osConfig,
) {
    let mut keep: Vec<Command> = Vec::new();
    let mut keep_alive = tokio::time::interval(cfg.keep_alive);
    keep_alive.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut inc = Incoming {
        shared,
        config_waiters: Vec::new(),
        last_sip: Instant::now(),
    };
    let mut buf = [0u8; 512];
    for p in backlog {
        inc.handle(p, &dec);
    }
    let outcome: LinkState = 'link: loop {
        let lost_at = inc.last_sip + cfg.link_timeout;
        tokio::select! {
            r = link.read(&mut buf) => match r {
                Ok(0) => break LinkState::Lost("the robot closed the connection".into()),
                Ok(n) => {
                    dec.push(&buf[..n]);
                    while let Some(p) = dec.next_packet() {
                        inc.handle(p, &dec);
                    }
                }
                Err(e) => break LinkState::Lost(format!("read failed: {e}")),
            },
            req = rx.recv() => match req {
                Some(Request::Send(c)) => {
                    if let Err(e) = write_command(&mut link, &c).await {
                        break LinkState::Lost(format!("write failed: {e}"));
                    }
                }
                Some(Request::Motion { send, keep: next }) => {
                    keep = next;
                    for c in &send {
                        if let Err(e) = write_command(&mut link, c).await {
                            break 'link LinkState::Lost(format!("write failed: {e}"));
                        }
                    }
                }
                Some(Request::Config(w)) => {
                    inc.config_waiters.push(w);
                    if let Err(e) = write_command(&mut link, &Command::Config).await {
                        break LinkState::Lost(format!("write failed: {e}"));
                    }
                }
                Some(Request::Shutdown(why, ack)) => {
                    say_goodbye(&mut link).await;
                    let _ = ack.send(());
                    break LinkState::Closed(why);
                }
                None => {
                    say_goodbye(&mut link).await;
                    break LinkState::Closed("driver dropped".into());
                }
            },
            _ = keep_alive.tick() => {
                let cmds = if keep.is_empty() { vec![Command::Pulse] } else { keep.clone() };
                for c in &cmds {
                    if let Err(e) = write_command(&mut link, c).await {
                        tracing::warn!("keep-alive write failed: {e}");
                    }
                }
            }
            _ = tokio::time::sleep_until(lost_at) => {
                let why = format!("no SIP for {:.1} s", cfg.link_timeout.as_secs_f64());
                say_goodbye(&mut link).await;
                break LinkState::Lost(why);
            }
        }
    };
    if let LinkState::Lost(why) = &outcome {
        tracing::warn!("{}: {why}", link.endpoint());
    }
    inc.shared.set_link(outcome);
}

/// What the link task does with packets from the robot.
struct Incoming {
    shared: Arc<Shared>,
    config_waiters: Vec<oneshot::Sender<RobotConfig>>,
    last_sip: Instant,
}

impl Incoming {
    fn handle(&mut self, p: Packet, dec: &StreamDecoder) {
        if p.id == CONFIG_ID {
            match RobotConfig::parse(&p) {
                Ok(c) => {
                    self.shared.take_config(&c);
                    for w in self.config_waiters.drain(..) {
                        let _ = w.send(c.clone());
                    }
                }
                Err(e) => tracing::warn!("bad configuration packet: {e}"),
            }
        } else if p.id == SERAUX_ID {
            if let Ok(bytes) = seraux_bytes(&p) {
                self.shared.aux.push(bytes);
            }
        } else if let Ok(sip) = Sip::parse(&p) {
            self.last_sip = Instant::now();
            self.shared.take_sip(&sip, self.last_sip, dec);
        }
    }
}
