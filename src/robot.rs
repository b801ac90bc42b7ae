//! `cataglyph robot`: the Pioneer over P2OS, and the simulators of the robot
//! and its pan-tilt unit.

use std::io::Write;

use anyhow::{bail, Context, Result};
use cataglyph_nav::motion::{drive as drive_by, turn_in_place, DriveConfig, DriveOutcome};
use cataglyph_robot::faults::FaultConfig;
use cataglyph_robot::sim_link::{spawn_pty, spawn_tcp};
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::tokio;
use cataglyph_robot::{BaseState, MobileBase, P2osConfig, P2osRobot};
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum RobotCommand {
    /// Connects and prints the robot's name, class, subclass, pose and battery.
    ///
    /// Example: cataglyph robot status --port /dev/ttyUSB0
    Status {
        #[command(flatten)]
        port: PortArgs,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// A short scripted motion: forward a distance, then turn in place once at
    /// rest. The stop is planned from the robot's deceleration (its
    /// configuration packet), so the robot comes to rest where it was asked,
    /// not past it; the turn is HEAD in steps, checked to end within a degree.
    ///
    /// Example: cataglyph robot drive --port tcp://127.0.0.1:8101 --forward 1 --turn 90
    #[command(allow_negative_numbers = true)]
    Drive {
        #[command(flatten)]
        port: PortArgs,
        /// Distance to drive, metres (negative: backwards).
        #[arg(long, default_value_t = 0.5)]
        forward: f64,
        /// Then turn in place, degrees counter-clockwise.
        #[arg(long, default_value_t = 0.0)]
        turn: f64,
        /// Speed, m/s.
        #[arg(long, default_value_t = 0.3)]
        speed: f64,
        /// Print the final state as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Runs the simulated Pioneer and PTU-46 for any client; prints their device paths.
    ///
    /// Example: cataglyph robot sim --pty --tcp 8101 --ptu-pty
    Sim(SimArgs),
}

#[derive(Args)]
pub struct PortArgs {
    /// Serial device (/dev/ttyUSB0) or a simulator, tcp://HOST:PORT.
    #[arg(long)]
    port: String,
}

#[derive(Args)]
pub struct SimArgs {
    /// The robot on a pseudo-terminal (the default when nothing else is asked).
    #[arg(long)]
    pty: bool,
    /// The robot on this TCP port (robot simulators of this family use 8101).
    #[arg(long)]
    tcp: Option<u16>,
    /// Address to listen on with --tcp.
    #[arg(long, default_value = "127.0.0.1")]
    bind: String,
    /// The pan-tilt unit on a pseudo-terminal.
    #[arg(long)]
    ptu_pty: bool,
    /// The pan-tilt unit on this TCP port.
    #[arg(long)]
    ptu_tcp: Option<u16>,
    /// A pan-tilt unit on the robot's auxiliary serial port, answering
    /// through P2OS (TTY2, GETAUX), as a PTU-46 cabled to the robot does.
    #[arg(long)]
    ptu_aux: bool,
    /// The robot's subclass (p2at, p2at8, p2at8+).
    #[arg(long, default_value = "p2at")]
    subclass: String,
    /// The robot's serial rate.
    #[arg(long, default_value_t = 9600)]
    baud: u32,
    /// Fraction of bytes corrupted each way, 0 to 1.
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Seed of the fault injection.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// A runtime for the drivers, which are async.
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")
}

pub fn run(cmd: RobotCommand) -> Result<()> {
    let rt = runtime()?;
    match cmd {
        RobotCommand::Status { port, json } => rt.block_on(status(&port.port, json)),
        RobotCommand::Drive {
            port,
            forward,
            turn,
            speed,
            json,
        } => rt.block_on(drive(&port.port, forward, turn, speed, json)),
        RobotCommand::Sim(args) => rt.block_on(sim(args)),
    }
}

fn print_state(robot: &P2osRobot, s: &BaseState, json: bool) -> Result<()> {
    let id = robot.identity();
    if json {
        let v = serde_json::json!({
            "name": id.name, "class": id.class, "subclass": id.subclass,
            "baud": robot.baud(),
            "x_m": s.pose.x, "y_m": s.pose.y, "heading_deg": s.pose.heading.to_degrees(),
            "battery_v": s.battery_volts,
            "compass_deg": s.compass.map(f64::to_degrees),
            "motors": s.motors_enabled, "stalled": [s.stalled.0, s.stalled.1],
            "link": robot.decoder_stats(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("robot     {} ({} {})", id.name, id.class, id.subclass);
        if let Some(b) = robot.baud() {
            println!("baud      {b}");
        }
        println!(
            "pose      x {:.3} m, y {:.3} m, heading {:.1} deg",
            s.pose.x,
            s.pose.y,
            s.pose.heading.to_degrees()
        );
        println!("battery   {:.1} V", s.battery_volts);
        if let Some(c) = s.compass {
            println!("compass   {:.0} deg", c.to_degrees());
        }
        println!(
            "motors    {}{}",
            if s.motors_enabled { "on" } else { "off" },
            if s.stalled.0 || s.stalled.1 {
                ", stalled"
            } else {
                ""
            }
        );
    }
    Ok(())
}

async fn status(port: &str, json: bool) -> Result<()> {
    let cfg = P2osConfig {
        enable_motors: false,
        stop_on_ctrl_c: true,
        ..P2osConfig::default()
    };
    let robot = P2osRobot::connect(port, cfg).await?;
    let s = robot.next_state().await?;
    print_state(&robot, &s, json)?;
    robot.shutdown().await?;
    Ok(())
}

async fn drive(port: &str, forward: f64, turn: f64, speed: f64, json: bool) -> Result<()> {
    if !(speed.is_finite() && speed > 0.0 && speed <= 1.2) {
        bail!("--speed must be in (0, 1.2] m/s, got {speed}");
    }
    if !(forward.is_finite() && forward.abs() <= 20.0) {
        bail!("--forward must be within +-20 m, got {forward}");
    }
    if !(turn.is_finite() && turn.abs() <= 720.0) {
        bail!("--turn must be within +-720 degrees, got {turn}");
    }
    let cfg = P2osConfig {
        stop_on_ctrl_c: true,
        ..P2osConfig::default()
    };
    let robot = P2osRobot::connect(port, cfg).await?;
    let result = script(&robot, forward, turn, speed).await;
    if result.is_err() {
        // A robot with a problem stops.
        let _ = robot.stop().await;
    }
    let last = robot.state();
    robot.shutdown().await?;
    result?;
    print_state(&robot, &last, json)
}

/// The motion of `robot drive`: the navigation loop's own drive and turn.
async fn script(robot: &P2osRobot, forward: f64, turn: f64, speed: f64) -> Result<()> {
    let cfg = DriveConfig {
        speed,
        ..DriveConfig::default()
    };
    // A state of this moment to start from.
    robot.next_state().await?;
    if forward != 0.0 {
        if let DriveOutcome::Blocked(d) = drive_by(robot, forward, &cfg).await? {
            bail!("blocked after {d:.3} m: a wheel stalled or a bumper touched");
        }
    }
    if turn != 0.0 {
        turn_in_place(robot, turn.to_radians(), &cfg).await?;
    }
    Ok(())
}

async fn sim(args: SimArgs) -> Result<()> {
    if !(0.0..=1.0).contains(&args.corrupt) {
        bail!("--corrupt must be in 0..1, got {}", args.corrupt);
    }
    let cfg = PioneerSimConfig {
        subclass: args.subclass.clone(),
        baud: args.baud,
        aux_ptu: args.ptu_aux.then(PtuSimConfig::default),
        ..PioneerSimConfig::default()
    };
    let robot = || {
        PioneerSim::new(cfg.clone()).with_context(|| {
            format!(
                "unknown subclass {:?} (known: p2at, p2at8, p2at8+)",
                args.subclass
            )
        })
    };
    let faults = FaultConfig {
        corrupt_tx: args.corrupt,
        corrupt_rx: args.corrupt,
        ..FaultConfig::default()
    };
    let nothing_asked = !args.pty && args.tcp.is_none() && !args.ptu_pty && args.ptu_tcp.is_none();
    let mut out = std::io::stdout().lock();
    let mut robots = Vec::new();
    let mut ptus = Vec::new();
    if args.pty || nothing_asked {
        let h = spawn_pty(robot()?, args.seed).context("opening a pseudo-terminal")?;
        h.set_faults(faults.clone());
        writeln!(out, "pioneer {}", h.address())?;
        robots.push(h);
    }
    if let Some(port) = args.tcp {
        let bind = format!("{}:{port}", args.bind);
        let h = spawn_tcp(robot()?, &bind, args.seed)
            .await
            .with_context(|| format!("listening on {bind}"))?;
        h.set_faults(faults.clone());
        writeln!(out, "pioneer {}", h.address())?;
        robots.push(h);
    }
    if args.ptu_pty {
        let h = spawn_pty(PtuSim::new(PtuSimConfig::default()), args.seed)
            .context("opening a pseudo-terminal")?;
        writeln!(out, "ptu {}", h.address())?;
        ptus.push(h);
    }
    if let Some(port) = args.ptu_tcp {
        let bind = format!("{}:{port}", args.bind);
        let h = spawn_tcp(PtuSim::new(PtuSimConfig::default()), &bind, args.seed)
            .await
            .with_context(|| format!("listening on {bind}"))?;
        writeln!(out, "ptu {}", h.address())?;
        ptus.push(h);
    }
    out.flush()?;
    drop(out);
    if args.ptu_aux {
        eprintln!("a PTU-46 answers on each robot's AUX port");
    }
    eprintln!("simulators running; Ctrl-C ends them");
    tokio::signal::ctrl_c().await?;
    Ok(())
}
