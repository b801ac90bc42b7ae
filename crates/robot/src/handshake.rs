//! Connecting to a P2OS robot: SYNC0/1/2 with baud scanning, the case of a
//! robot still open from an earlier client, OPEN, and the first SIP.

use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::time::{timeout_at, Instant};

use crate::codec::{Packet, StreamDecoder};
use crate::commands::{Command, SYNC0, SYNC1, SYNC2};
use crate::error::{Result, RobotError};
use crate::identity::RobotIdentity;
use crate::sip::{RobotParams, KNOWN_SUBCLASSES, SIP_MOVING, SIP_STOPPED};
use crate::transport::{Endpoint, Link};

/// How the driver connects and keeps the link.
#[derive(Debug, Clone)]
pub struct P2osConfig {
    /// Serial rates to try, in order (ignored over TCP).
    pub bauds: Vec<u32>,
    /// How long to wait for each SYNC answer.
    pub sync_timeout: Duration,
    /// SYNC0 tries per rate (twice as many over TCP, where there is one rate).
    pub sync_tries: u32,
    /// Turn the motors on after OPEN.
    pub enable_motors: bool,
    /// Turn the sonar on after OPEN.
    pub sonar: bool,
    /// Keep-alive period: the motion command (or PULSE) is re-sent this often.
    pub keep_alive: Duration,
    /// No SIP for this long and the link is reported lost.
    pub link_timeout: Duration,
    /// Send STOP and CLOSE when the process gets Ctrl-C.
    pub stop_on_ctrl_c: bool,
}

impl Default for P2osConfig {
    fn default() -> Self {
        P2osConfig {
            bauds: vec![9600, 38400, 19200, 115200, 57600],
            sync_timeout: Duration::from_millis(300),
            sync_tries: 3,
            enable_motors: true,
            sonar: false,
            keep_alive: Duration::from_millis(500),
            link_timeout: Duration::from_secs(1),
            stop_on_ctrl_c: false,
        }
    }
}

/// A link through the handshake, SIPs flowing.
pub(crate) struct Connected {
    pub link: Link,
    pub decoder: StreamDecoder,
    pub identity: RobotIdentity,
    pub params: RobotParams,
    pub baud: Option<u32>,
    /// Packets read after OPEN (the first SIP among them).
    pub backlog: Vec<Packet>,
}

/// How many times a robot still open may be closed and synced again.
const MAX_RESTARTS: u32 = 3;
/// Bytes on a link just opened are stale once none has come for this long
/// (a robot still open sends a SIP every 100 ms: one may be dropped, and the
/// handshake meets the next).
const STALE_QUIET: Duration = Duration::from_millis(20);
/// The longest the stale bytes are read for.
const STALE_AT_MOST: Duration = Duration::from_millis(500);

pub(crate) async fn write_command(link: &mut Link, c: &Command) -> Result<()> {
    let bytes = c.to_packet()?.encode()?;
    link.write_all(&bytes).await?;
    link.flush().await?;
    Ok(())
}

/// Reads until a packet arrives or the deadline passes.
async fn read_packet(
    link: &mut Link,
    dec: &mut StreamDecoder,
    deadline: Instant,
    seen: &mut u64,
) -> Result<Option<Packet>> {
    let mut buf = [0u8; 256];
    loop {
        if let Some(p) = dec.next_packet() {
            return Ok(Some(p));
        }
        match timeout_at(deadline, link.read(&mut buf)).await {
            Err(_) => return Ok(None),
            Ok(Ok(0)) => {
                return Err(RobotError::Handshake {
                    port: link.endpoint().to_string(),
                    reason: "the other end closed the connection".into(),
                })
            }
            Ok(Ok(n)) => {
                *seen += n as u64;
                dec.push(&buf[..n]);
            }
            Ok(Err(e)) => return Err(e.into()),
        }
    }
}

/// Waits for a packet of one ID; SIPs are reported as such, others skipped.
enum Wait {
    Got(Packet),
    Sip,
    Nothing,
}

async fn wait_for(
    link: &mut Link,
    dec: &mut StreamDecoder,
    id: u8,
    within: Duration,
    seen: &mut u64,
) -> Result<Wait> {
    let deadline = Instant::now() + within;
    while let Some(p) = read_packet(link, dec, deadline, seen).await? {
        if p.id == id {
            return Ok(Wait::Got(p));
        }
        if p.id == SIP_STOPPED || p.id == SIP_MOVING {
            return Ok(Wait::Sip);
        }
    }
    Ok(Wait::Nothing)
}

/// Reads and drops whatever the robot still sends, until it is quiet.
async fn drain(link: &mut Link, dec: &mut StreamDecoder) -> Result<()> {
    let end = Instant::now() + Duration::from_secs(1);
    let mut buf = [0u8; 256];
    loop {
        let quiet = (Instant::now() + Duration::from_millis(150)).min(end);
        match timeout_at(quiet, link.read(&mut buf)).await {
            Ok(Ok(n)) if n > 0 && Instant::now() < end => continue,
            Ok(Err(e)) => return Err(e.into()),
            _ => break,
        }
    }
    dec.clear();
    Ok(())
}

/// Drops the bytes already waiting on a link just opened: what a robot sent
/// to a client before (a pseudo-terminal or a serial port keeps it) would
/// read as answers to this handshake. They count as bytes seen.
async fn discard_stale(link: &mut Link, seen: &mut u64) -> Result<()> {
    let end = Instant::now() + STALE_AT_MOST;
    let mut buf = [0u8; 256];
    loop {
        let quiet = (Instant::now() + STALE_QUIET).min(end);
        match timeout_at(quiet, link.read(&mut buf)).await {
            Ok(Ok(n)) if n > 0 => *seen += n as u64,
            Ok(Err(e)) => return Err(e.into()),
            _ => return Ok(()),
        }
    }
}

/// One SYNC step: send `id`, wait for its answer, `tries` times.
async fn sync_step(
    link: &mut Link,
    dec: &mut StreamDecoder,
    id: u8,
    cfg: &P2osConfig,
    tries: u32,
    seen: &mut u64,
) -> Result<Wait> {
    let cmd = match id {
        SYNC0 => Command::Pulse,
        SYNC1 => Command::Open,
        _ => Command::Close,
    };
    for _ in 0..tries {
        write_command(link, &cmd).await?;
        match wait_for(link, dec, id, cfg.sync_timeout, seen).await? {
            Wait::Nothing => continue,
            other => return Ok(other),
        }
    }
    Ok(Wait::Nothing)
}

/// The handshake at the link's current rate: the identity, or `None` when
/// nothing sensible came back.
async fn sync_here(
    link: &mut Link,
    dec: &mut StreamDecoder,
    cfg: &P2osConfig,
    tries: u32,
    seen: &mut u64,
) -> Result<Option<RobotIdentity>> {
    let port = link.endpoint().to_string();
    let mut restarts = 0;
    'again: loop {
        for id in [SYNC0, SYNC1, SYNC2] {
            // After SYNC0 has been answered the robot is there: fewer tries.
            let n = if id == SYNC0 { tries } else { cfg.sync_tries };
            match sync_step(link, dec, id, cfg, n, seen).await? {
                Wait::Got(p) if id == SYNC2 => {
                    return RobotIdentity::parse(&p)
                        .map(Some)
                        .map_err(|e| RobotError::Handshake {
                            port,
                            reason: format!("bad SYNC2 answer: {e}"),
                        });
                }
                Wait::Got(_) => {}
                Wait::Sip => {
                    // Still open from an earlier client: close it and start again.
                    restarts += 1;
                    if restarts > MAX_RESTARTS {
                        return Err(RobotError::Handshake {
                            port,
                            reason: "the robot keeps streaming SIPs after CLOSE".into(),
                        });
                    }
                    tracing::info!("{port}: robot still open from an earlier client, closing it");
                    write_command(link, &Command::Close).await?;
                    drain(link, dec).await?;
                    continue 'again;
                }
                Wait::Nothing if id == SYNC0 => return Ok(None),
                Wait::Nothing => {
                    return Err(RobotError::Handshake {
                        port,
                        reason: format!("no answer to SYNC{id} after SYNC0 was answered"),
                    })
                }
            }
        }
        unreachable!("the SYNC2 step returns");
    }
}

/// Opens the endpoint and runs the handshake through the first SIP.
pub(crate) async fn connect(endpoint: &Endpoint, cfg: &P2osConfig) -> Result<Connected> {
    let port = endpoint.to_string();
    let first_baud = *cfg.bauds.first().ok_or_else(|| RobotError::Handshake {
        port: port.clone(),
        reason: "no baud rate to try".into(),
    })?;
    let mut link = Link::open(endpoint, first_baud).await?;
    let rates: Vec<Option<u32>> = if link.is_serial() {
        cfg.bauds.iter().copied().map(Some).collect()
    } else {
        vec![None]
    };
    let tries = if link.is_serial() {
        cfg.sync_tries
    } else {
        cfg.sync_tries * 2
    };
    let mut seen = 0u64;
    discard_stale(&mut link, &mut seen).await?;
    let mut dec = StreamDecoder::new();
    for baud in &rates {
        if let Some(b) = baud {
            link.set_baud(*b)?;
            dec.clear();
        }
        let Some(identity) = sync_here(&mut link, &mut dec, cfg, tries, &mut seen).await? else {
            continue;
        };
        let Some(params) = RobotParams::for_subclass(&identity.subclass) else {
            // Leave the robot as we found it, closed.
            let _ = write_command(&mut link, &Command::Close).await;
            return Err(RobotError::UnknownRobot {
                class: identity.class,
                subclass: identity.subclass,
                known: KNOWN_SUBCLASSES.join(", "),
            });
        };
        write_command(&mut link, &Command::Open).await?;
        write_command(&mut link, &Command::Pulse).await?;
        if cfg.enable_motors {
            write_command(&mut link, &Command::Enable(true)).await?;
        }
        write_command(&mut link, &Command::Sonar(cfg.sonar)).await?;
        let deadline = Instant::now() + cfg.link_timeout * 2;
        let mut backlog = Vec::new();
        while let Some(p) = read_packet(&mut link, &mut dec, deadline, &mut seen).await? {
            let is_sip = p.id == SIP_STOPPED || p.id == SIP_MOVING;
            backlog.push(p);
            if is_sip {
                return Ok(Connected {
                    link,
                    decoder: dec,
                    identity,
                    params,
                    baud: *baud,
                    backlog,
                });
            }
        }
        return Err(RobotError::Handshake {
            port,
            reason: "no SIP after OPEN".into(),
        });
    }
    let tried = match rates.as_slice() {
        [None] => "its only rate".to_string(),
        _ => {
            cfg.bauds
                .iter()
                .map(|b| b.to_string())
                .collect::<Vec<_>>()
                .join(", ")
                + " baud"
        }
    };
    if seen == 0 {
        Err(RobotError::NoAnswer { port, tried })
    } else {
        Err(RobotError::NotPioneer { port, bytes: seen })
    }
}
