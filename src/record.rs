//! `cataglyph map record`: the robot records a data set of panoramas while
//! it drives a route by itself or is driven from the keyboard. The recording
//! itself is [`cataglyph_app::record`]; this is its arguments, the keyboard
//! and the printing.

use std::io::IsTerminal;
use std::os::fd::AsFd;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cataglyph_app::navigate::{RobotSpec, SimNoise};
use cataglyph_app::record::{record, Key, RecordEvent, RecordJob, Route};
use cataglyph_app::runlog::{LogSpec, DEFAULT_LIVE};
use cataglyph_core::dataset::DatasetInfo;
use cataglyph_core::Pose2;
use cataglyph_nav::motion::DriveConfig;
use cataglyph_robot_api::CompassFaults;
use clap::Args;
use tokio::sync::mpsc;

use crate::navigate::{parse_start, HardwareArgs};

/// `cataglyph map record`.
#[derive(Args)]
pub struct RecordArgs {
    /// The robot: `sim[:WORLD]` (the simulated robot in a rendered world,
    /// default robot-lab), `sim-p2os[:WORLD]` (the P2OS driver talking to the
    /// Pioneer simulator over a pseudo-terminal, the PTU-46 simulator
    /// sweeping a rendered pinhole camera), or the robot: `p2os:DEVICE` or
    /// `tcp://HOST:PORT` (with --camera, and --ptu with --focal for a camera
    /// on a pan-tilt unit, or --geometry for a camera under a mirror).
    #[arg(long, default_value = "sim")]
    robot: String,
    /// The data set's folder: a new or empty one, or a recording to continue
    /// (the robot put back where its last place was taken).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    hardware: HardwareArgs,
    /// The geometry of a camera that takes whole panoramas (a camera under a
    /// mirror): a JSON file with a "geometry" as in a data set's
    /// dataset.json. In simulation: the rendered camera's (default: a
    /// cylinder of 1440 x 360 pixels, 90 degrees high).
    #[arg(long)]
    geometry: Option<PathBuf>,
    /// Height of the camera above the floor, metres.
    #[arg(long, default_value_t = 1.0)]
    camera_height: f64,
    /// A place every this many metres along the route (and at each waypoint).
    #[arg(long, default_value_t = 1.0)]
    every: f64,
    /// Waypoints that the robot drives to by itself: one `X,Y` a line, metres
    /// in the frame of the start pose (x forward, y left); blank lines and
    /// `#` comments allowed.
    #[arg(long)]
    route: Option<PathBuf>,
    /// Drive the robot from the keyboard: arrow keys drive and turn, space
    /// stops, `r` records a place here, `q` finishes.
    #[arg(long, conflicts_with = "route")]
    teleop: bool,
    /// Where a simulated robot starts a new recording: X,Y,HEADING (metres,
    /// degrees); a continued recording starts where its last place was.
    #[arg(long, value_parser = parse_start)]
    start: Option<Pose2>,
    /// Cruising speed, m/s.
    #[arg(long, default_value_t = 0.3)]
    speed: f64,
    /// What is wrong with the simulated compass (see `navigate --help`).
    #[arg(long, default_value = "none")]
    compass_fault: CompassFaults,
    /// Seed of the simulation's noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Log the recording to an MCAP file: each place's panorama, the poses,
    /// the driven path and the events (open it in Foxglove; `cataglyph log
    /// info`).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Serve the same channels live over the Foxglove WebSocket protocol
    /// (default address 127.0.0.1:8765).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_LIVE)]
    live: Option<String>,
}

pub fn run(args: RecordArgs) -> Result<()> {
    if !(args.speed.is_finite() && args.speed > 0.0 && args.speed <= 1.0) {
        bail!("--speed must be in (0, 1] m/s, got {}", args.speed);
    }
    let robot: RobotSpec = args.robot.parse().map_err(anyhow::Error::msg)?;
    let route = args.route.as_deref().map(Route::load).transpose()?;
    let geometry = match &args.geometry {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            let info: DatasetInfo = serde_json::from_str(&text).with_context(|| {
                format!("{}: not a geometry (as in dataset.json)", path.display())
            })?;
            info.geometry
                .validate()
                .with_context(|| path.display().to_string())?;
            Some(info.geometry)
        }
        None => None,
    };
    let job = RecordJob {
        robot,
        hardware: args.hardware.hardware(),
        geometry,
        camera_height: args.camera_height,
        every: args.every,
        route,
        start: args.start,
        noise: SimNoise {
            compass_faults: args.compass_fault.clone(),
            ..SimNoise::default()
        },
        seed: args.seed,
        drive: DriveConfig {
            speed: args.speed,
            ..DriveConfig::default()
        },
        log: LogSpec {
            record: args.record.clone(),
            live: args.live.clone(),
        },
        ..RecordJob::new(args.out.clone())
    };
    let runtime = crate::robot::runtime()?;
    let (keys, terminal) = if args.teleop {
        let (keys, terminal) = keyboard()?;
        (Some(keys), Some(terminal))
    } else {
        (None, None)
    };
    let teleop = terminal.is_some();
    let mut printer = |e: &RecordEvent| {
        // In raw mode a line needs its carriage return.
        if teleop {
            eprint!("{e}\r\n");
        } else {
            eprintln!("{e}");
        }
    };
    let result = runtime.block_on(record(&job, keys, &mut printer));
    drop(terminal);
    let recorded = result?;
    if let Some(log) = &recorded.log {
        eprintln!("{log}");
    }
    println!(
        "{}: {} places ({} recorded now); build the map with: cataglyph map build --dataset {} --out MAP.sqlite --edges route",
        recorded.dir.display(),
        recorded.places,
        recorded.added,
        recorded.dir.display()
    );
    Ok(())
}

/// The terminal in raw mode while it lives; restored when dropped.
struct RawTerminal {
    saved: nix::sys::termios::Termios,
}

impl Drop for RawTerminal {
    fn drop(&mut self) {
        let _ = nix::sys::termios::tcsetattr(
            std::io::stdin().as_fd(),
            nix::sys::termios::SetArg::TCSANOW,
            &self.saved,
        );
    }
}

/// The keys of the keyboard drive, read from standard input in raw mode by a
/// thread of their own.
fn keyboard() -> Result<(mpsc::Receiver<Key>, RawTerminal)> {
    use nix::sys::termios::{self, SetArg};
    let stdin = std::io::stdin();
    if !stdin.is_terminal() {
        bail!("--teleop reads the keyboard: run it in a terminal");
    }
    let saved = termios::tcgetattr(stdin.as_fd()).context("reading the terminal's settings")?;
    let mut raw = saved.clone();
    termios::cfmakeraw(&mut raw);
    termios::tcsetattr(stdin.as_fd(), SetArg::TCSANOW, &raw)
        .context("setting the terminal to raw mode")?;
    let guard = RawTerminal { saved };
    eprint!("keys: arrows drive and turn, space stops, r records a place, q finishes\r\n");
    let (tx, rx) = mpsc::channel(16);
    std::thread::spawn(move || {
        use std::io::Read;
        let mut parser = KeyParser::default();
        let mut byte = [0u8; 1];
        let mut input = std::io::stdin().lock();
        while let Ok(1) = input.read(&mut byte) {
            if let Some(key) = parser.push(byte[0]) {
                if tx.blocking_send(key).is_err() || key == Key::Quit {
                    break;
                }
            }
        }
        // The end of the input finishes the drive.
        let _ = tx.blocking_send(Key::Quit);
    });
    Ok((rx, guard))
}

/// Bytes of a terminal to keys: the arrows' escape sequences (`ESC [ A` to
/// `D`, or `ESC O A` to `D`), space, `r`, `q`, and Ctrl-C or Ctrl-D as `q`.
#[derive(Debug, Default)]
struct KeyParser {
    escape: Vec<u8>,
}

impl KeyParser {
    fn push(&mut self, b: u8) -> Option<Key> {
        if !self.escape.is_empty() {
            self.escape.push(b);
            return match self.escape.as_slice() {
                [0x1b, b'[' | b'O'] => None,
                [0x1b, b'[' | b'O', last] => {
                    let key = match last {
                        b'A' => Some(Key::Forward),
                        b'B' => Some(Key::Back),
                        b'C' => Some(Key::Right),
                        b'D' => Some(Key::Left),
                        _ => None,
                    };
                    self.escape.clear();
                    key
                }
                _ => {
                    self.escape.clear();
                    None
                }
            };
        }
        match b {
            0x1b => {
                self.escape.push(b);
                None
            }
            b' ' => Some(Key::Stop),
            b'r' | b'R' => Some(Key::Record),
            b'q' | b'Q' | 0x03 | 0x04 => Some(Key::Quit),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_parse_from_the_terminal_bytes() {
        let mut p = KeyParser::default();
        let keys: Vec<Key> = b"\x1b[A\x1b[Dx \x1bOBr\x1b[Z\x1b[Cq"
            .iter()
            .filter_map(|&b| p.push(b))
            .collect();
        assert_eq!(
            keys,
            vec![
                Key::Forward,
                Key::Left,
                Key::Stop,
                Key::Back,
                Key::Record,
                Key::Right,
                Key::Quit
            ]
        );
    }
}
