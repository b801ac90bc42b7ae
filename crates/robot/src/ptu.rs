//! The PTU-46 driver: the ASCII protocol on a serial port (or a TCP
//! simulator), or through the robot's auxiliary serial port
//! ([`crate::aux_port`]), with the unit's resolution and limits queried at
//! start and a timeout on every reply.

use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::{timeout_at, Instant};

use crate::aux_port::AuxLine;
use crate::error::{Result, RobotError};
use crate::transport::{Endpoint, Link};
use crate::P2osRobot;
use cataglyph_robot_api::{BoxFuture, DeviceResult, PanTilt, PanTiltLimits};

/// The unit's serial rate.
pub const PTU_BAUD: u32 = 9600;
/// The longest reply line taken; more without an end of line is not a PTU.
const MAX_LINE: usize = 256;

/// How the driver talks to the unit.
#[derive(Debug, Clone)]
pub struct PtuConfig {
    /// How long any reply may take.
    pub reply_timeout: Duration,
    /// Extra time allowed on top of a move's expected duration.
    pub move_margin: Duration,
}

impl Default for PtuConfig {
    fn default() -> Self {
        PtuConfig {
            reply_timeout: Duration::from_secs(1),
            move_margin: Duration::from_secs(3),
        }
    }
}

/// One axis as the unit describes itself.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AxisInfo {
    /// Degrees per position.
    pub deg_per_position: f64,
    /// Smallest position.
    pub min: i32,
    /// Largest position.
    pub max: i32,
    /// Speed, positions per second.
    pub speed: i32,
}

impl AxisInfo {
    fn position_of(&self, deg: f64, axis: &str) -> Result<i32> {
        let lo = f64::from(self.min) * self.deg_per_position;
        let hi = f64::from(self.max) * self.deg_per_position;
        if !deg.is_finite() || deg < lo - 1e-9 || deg > hi + 1e-9 {
            return Err(RobotError::OutOfRange(format!(
                "{axis} {deg:.2} degrees is outside the unit's {lo:.2}..{hi:.2}"
            )));
        }
        Ok(((deg / self.deg_per_position).round() as i32).clamp(self.min, self.max))
    }

    fn degrees(&self, position: i32) -> f64 {
        f64::from(position) * self.deg_per_position
    }
}

/// The unit's byte line: a port of its own, or the robot's AUX port.
enum Line {
    Port(Link),
    Aux(AuxLine),
}

impl Line {
    async fn write(&mut self, bytes: &[u8]) -> Result<()> {
        match self {
            Line::Port(l) => {
                l.write_all(bytes).await?;
                l.flush().await?;
                Ok(())
            }
            Line::Aux(a) => a.write(bytes),
        }
    }

    /// Cancel-safe, as a reply's deadline needs.
    async fn read(&mut self, buf: &mut [u8]) -> Result<usize> {
        match self {
            Line::Port(l) => Ok(l.read(buf).await?),
            Line::Aux(a) => a.read(buf).await,
        }
    }

    /// Drops what the unit sent so far.
    async fn drain(&mut self) -> Result<()> {
        match self {
            Line::Port(l) => {
                let mut tmp = [0u8; 256];
                while let Ok(r) =
                    tokio::time::timeout(Duration::from_millis(50), l.read(&mut tmp)).await
                {
                    if r? == 0 {
                        break;
                    }
                }
                Ok(())
            }
            Line::Aux(a) => a.flush_input(),
        }
    }

    /// Where the unit is, and what to check when it does not answer.
    fn describe(&self) -> (String, &'static str) {
        match self {
            Line::Port(l) => (
                l.endpoint().to_string(),
                if l.is_serial() {
                    "is it powered and the cable in, at 9600 baud?"
                } else {
                    "is the unit's server running?"
                },
            ),
            Line::Aux(a) => (
                a.name(),
                "is it on the robot's AUX port, powered, and at the port's rate?",
            ),
        }
    }
}

/// A PTU-46 pan-tilt unit.
pub struct Ptu46 {
    line: Line,
    cfg: PtuConfig,
    buf: Vec<u8>,
    pan: AxisInfo,
    tilt: AxisInfo,
}

/// The next reply line (`*` or `!`) in `buf`, taken out with what came
/// before it; lines that are no reply (echoes, noise) are dropped.
fn next_reply(buf: &mut Vec<u8>) -> Option<Result<String>> {
    while let Some(end) = buf.iter().position(|b| *b == b'\r' || *b == b'\n') {
        let line: Vec<u8> = buf.drain(..=end).collect();
        let text = String::from_utf8_lossy(&line);
        if let Some(r) = parse_reply(text.trim()) {
            return Some(r);
        }
    }
    None
}

/// A reply: `*` with what followed it.
fn parse_reply(line: &str) -> Option<Result<String>> {
    // Echoed command text may stand before the reply on the same line.
    let at = line.find(['*', '!'])?;
    let reply = &line[at..];
    if let Some(rest) = reply.strip_prefix('*') {
        return Some(Ok(rest.trim().to_string()));
    }
    let msg = reply[1..].trim();
    Some(Err(match msg {
        "P" => RobotError::PtuLimit("pan"),
        "T" => RobotError::PtuLimit("tilt"),
        "" => RobotError::Ptu("error (no message)".into()),
        m => RobotError::Ptu(m.to_string()),
    }))
}

/// The number at the end of a reply (terse `* -500` or verbose `* ... is -500`).
fn number_of(reply: &str, what: &str) -> Result<f64> {
    reply
        .split_whitespace()
        .last()
        .and_then(|w| w.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .ok_or_else(|| RobotError::Ptu(format!("{what}: expected a number, got {reply:?}")))
}

impl Ptu46 {
    /// Opens the unit and runs the start-up: terse feedback, echo off,
    /// independent position control, immediate execution; then reads the
    /// resolution, limits and speeds.
    pub async fn connect(address: &str, cfg: PtuConfig) -> Result<Ptu46> {
        let endpoint = Endpoint::parse(address)?;
        let link = Link::open(&endpoint, PTU_BAUD).await?;
        Ptu46::start(Line::Port(link), cfg).await
    }

    /// The unit on the auxiliary serial port of a connected robot, its bytes
    /// carried by P2OS (TTY2 out, GETAUX and SERAUX in), with the same
    /// start-up as [`Ptu46::connect`]. The port's rate is the robot's (its
    /// configuration's AuxBaud): the unit's 9600 baud is the P2OS default.
    pub async fn over_aux(robot: Arc<P2osRobot>, cfg: PtuConfig) -> Result<Ptu46> {
        Ptu46::start(Line::Aux(AuxLine::new(robot)), cfg).await
    }

    async fn start(line: Line, cfg: PtuConfig) -> Result<Ptu46> {
        let blank = AxisInfo {
            deg_per_position: 0.0,
            min: 0,
            max: 0,
            speed: 0,
        };
        let mut ptu = Ptu46 {
            line,
            cfg,
            buf: Vec::new(),
            pan: blank,
            tilt: blank,
        };
        // A space ends whatever half command the unit holds; its answer, if
        // any, is dropped.
        ptu.line.write(b" ").await?;
        tokio::time::sleep(Duration::from_millis(100)).await;
        ptu.line.drain().await?;
        ptu.buf.clear();
        for c in ["FT", "ED", "CI", "I"] {
            ptu.command(c).await.map_err(|e| match e {
                RobotError::Timeout(_) => {
                    let (port, hint) = ptu.line.describe();
                    RobotError::PtuSilent { port, hint }
                }
                e => e,
            })?;
        }
        ptu.pan = ptu.axis_info('P').await?;
        ptu.tilt = ptu.axis_info('T').await?;
        Ok(ptu)
    }

    async fn axis_info(&mut self, axis: char) -> Result<AxisInfo> {
        let arcsec = self.query(&format!("{axis}R")).await?;
        if !(arcsec > 0.0 && arcsec < 3600.0) {
            return Err(RobotError::Ptu(format!(
                "{axis} resolution {arcsec} arc-seconds"
            )));
        }
        let min = self.query(&format!("{axis}N")).await? as i32;
        let max = self.query(&format!("{axis}X")).await? as i32;
        if min >= max {
            return Err(RobotError::Ptu(format!("{axis} limits {min}..{max}")));
        }
        let speed = self.query(&format!("{axis}S")).await? as i32;
        Ok(AxisInfo {
            deg_per_position: arcsec / 3600.0,
            min,
            max,
            speed: speed.max(1),
        })
    }

    /// The pan axis as the unit described it.
    pub fn pan_axis(&self) -> AxisInfo {
        self.pan
    }
    /// The tilt axis as the unit described it.
    pub fn tilt_axis(&self) -> AxisInfo {
        self.tilt
    }

    /// The next reply line (`*` or `!`), waiting until `deadline`.
    async fn reply(&mut self, deadline: Instant, what: &str) -> Result<String> {
        let mut tmp = [0u8; 256];
        loop {
            if let Some(r) = next_reply(&mut self.buf) {
                return r;
            }
            if self.buf.len() > MAX_LINE {
                self.buf.clear();
                return Err(RobotError::Ptu(format!(
                    "{what}: garbage on the line, not a PTU answer"
                )));
            }
            let n = timeout_at(deadline, self.line.read(&mut tmp))
                .await
                .map_err(|_| {
                    RobotError::Timeout(format!("no answer from the pan-tilt unit to {what}"))
                })??;
            if n == 0 {
                return Err(RobotError::LinkLost(
                    "the pan-tilt unit closed the connection".into(),
                ));
            }
            self.buf.extend_from_slice(&tmp[..n]);
        }
    }

    /// Sends one command and returns what followed the `*`; an error reply,
    /// a limit report or no reply in time is an error.
    pub async fn command(&mut self, cmd: &str) -> Result<String> {
        let timeout = self.cfg.reply_timeout;
        self.command_within(cmd, timeout).await
    }

    async fn command_within(&mut self, cmd: &str, within: Duration) -> Result<String> {
        if cmd.is_empty()
            || !cmd
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'.')
        {
            return Err(RobotError::OutOfRange(format!(
                "not a PTU command: {cmd:?}"
            )));
        }
        self.line.write(format!("{cmd} ").as_bytes()).await?;
        self.reply(Instant::now() + within, cmd).await
    }

    async fn query(&mut self, cmd: &str) -> Result<f64> {
        let r = self.command(cmd).await?;
        number_of(&r, cmd)
    }

    /// Moves to pan and tilt, degrees, and waits until the move is done.
    pub async fn goto_deg(&mut self, pan: f64, tilt: f64) -> Result<()> {
        let p = self.pan.position_of(pan, "pan")?;
        let t = self.tilt.position_of(tilt, "tilt")?;
        let (now_p, now_t) = self.positions().await?;
        self.command(&format!("PP{p}")).await?;
        self.command(&format!("TP{t}")).await?;
        let secs = f64::from((p - now_p).abs()) / f64::from(self.pan.speed)
            + f64::from((t - now_t).abs()) / f64::from(self.tilt.speed);
        let within = Duration::from_secs_f64(secs) + self.cfg.move_margin;
        self.command_within("A", within).await?;
        Ok(())
    }

    async fn positions(&mut self) -> Result<(i32, i32)> {
        Ok((
            self.query("PP").await? as i32,
            self.query("TP").await? as i32,
        ))
    }

    /// Pan and tilt, degrees.
    pub async fn position_deg(&mut self) -> Result<(f64, f64)> {
        let (p, t) = self.positions().await?;
        Ok((self.pan.degrees(p), self.tilt.degrees(t)))
    }

    /// Speeds of both axes, degrees per second.
    pub async fn set_speed_deg(&mut self, pan: f64, tilt: f64) -> Result<()> {
        for (axis, deg, info) in [('P', pan, self.pan), ('T', tilt, self.tilt)] {
            let n = (deg / info.deg_per_position).round();
            if !(n >= 1.0 && n <= f64::from(i32::MAX)) {
                return Err(RobotError::OutOfRange(format!("{axis} speed {deg} deg/s")));
            }
            self.command(&format!("{axis}S{}", n as i32)).await?;
        }
        self.pan.speed = self.query("PS").await? as i32;
        self.tilt.speed = self.query("TS").await? as i32;
        Ok(())
    }

    /// Stops both axes.
    pub async fn halt(&mut self) -> Result<()> {
        self.command("H").await.map(|_| ())
    }
}

impl PanTilt for Ptu46 {
    fn limits(&self) -> PanTiltLimits {
        PanTiltLimits {
            pan_min: self.pan.degrees(self.pan.min).to_radians(),
            pan_max: self.pan.degrees(self.pan.max).to_radians(),
            tilt_min: self.tilt.degrees(self.tilt.min).to_radians(),
            tilt_max: self.tilt.degrees(self.tilt.max).to_radians(),
        }
    }

    fn move_to(&mut self, pan: f64, tilt: f64) -> BoxFuture<'_, DeviceResult<()>> {
        Box::pin(async move { Ok(self.goto_deg(pan.to_degrees(), tilt.to_degrees()).await?) })
    }

    fn position(&mut self) -> BoxFuture<'_, DeviceResult<(f64, f64)>> {
        Box::pin(async move {
            let (p, t) = self.position_deg().await?;
            Ok((p.to_radians(), t.to_radians()))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_parse() {
        assert_eq!(parse_reply("*").unwrap().unwrap(), "");
        assert_eq!(parse_reply("* -500").unwrap().unwrap(), "-500");
        assert_eq!(parse_reply("PP * 12").unwrap().unwrap(), "12");
        assert!(matches!(
            parse_reply("!P"),
            Some(Err(RobotError::PtuLimit("pan")))
        ));
        assert!(matches!(
            parse_reply("! Maximum"),
            Some(Err(RobotError::Ptu(_)))
        ));
        assert!(parse_reply("hello").is_none());
        assert_eq!(
            number_of("* Current Pan position is -500", "PP").unwrap(),
            -500.0
        );
        assert!(number_of("* lots", "PP").is_err());
        assert!(number_of("* NaN", "PP").is_err());
    }

    #[test]
    fn reply_lines_are_found_among_echoes_and_noise() {
        let mut buf = b"FT *\r\n\r\nhello\r* 12\r\n!P".to_vec();
        assert_eq!(next_reply(&mut buf).unwrap().unwrap(), "");
        assert_eq!(next_reply(&mut buf).unwrap().unwrap(), "12");
        assert!(next_reply(&mut buf).is_none(), "no end of line yet");
        buf.extend_from_slice(b"\r\n");
        assert!(matches!(
            next_reply(&mut buf),
            Some(Err(RobotError::PtuLimit("pan")))
        ));
    }

    proptest::proptest! {
        /// Whatever bytes arrive (from a serial port or in SERAUX packets),
        /// reading replies out of them never panics and never keeps a line
        /// that has ended.
        #[test]
        fn any_bytes_read_as_replies_or_nothing(chunks in proptest::collection::vec(
            proptest::collection::vec(proptest::prelude::any::<u8>(), 0..64), 0..8)) {
            let mut buf = Vec::new();
            for c in chunks {
                buf.extend_from_slice(&c);
                while let Some(r) = next_reply(&mut buf) {
                    if let Ok(text) = r {
                        let _ = number_of(&text, "PP");
                    }
                }
                proptest::prop_assert!(!buf.iter().any(|b| *b == b'\r' || *b == b'\n'));
            }
        }
    }

    #[test]
    fn degrees_map_to_positions_within_limits() {
        let a = AxisInfo {
            deg_per_position: 185.1428 / 3600.0,
            min: -3090,
            max: 3090,
            speed: 1000,
        };
        assert_eq!(a.position_of(0.0, "pan").unwrap(), 0);
        assert_eq!(a.position_of(90.0, "pan").unwrap(), 1750);
        assert!(a.position_of(170.0, "pan").is_err());
        assert!(a.position_of(f64::NAN, "pan").is_err());
        assert!((a.degrees(3090) - 158.9).abs() < 0.1);
    }
}
