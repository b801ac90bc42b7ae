//! Navigate the real robot: a Pioneer 2AT over P2OS, a PTU-46 pan-tilt unit
//! and a camera on it. This is the wiring `cataglyph navigate --robot
//! p2os:DEV --ptu DEV --camera SRC --focal F` does inside
//! (`cataglyph_app::navigate::Session::run` with `RobotSpec::P2os` and
//! `Hardware`), spelled out so that you can change it for your hardware: the
//! base, the unit and the camera are connected one by one, the camera's views
//! are swept round by the unit (the robot turning for the views behind it)
//! and stitched into the panoramas the loop localises and homes with.
//!
//! ```sh
//! cargo run --release --example navigate_robot -- \
//!     --robot /dev/ttyS0 --ptu /dev/ttyUSB0 --camera 0 --focal 520 \
//!     --map building.sqlite --goal p012
//! ```
//!
//! The map is one you recorded on the robot (`examples/record_map.rs`,
//! `cataglyph map record` then `cataglyph map build --edges route`). The
//! robot is stopped on every way out: the goal reached, a failure, an error
//! of a device, Ctrl-C, a panic (the driver sends STOP when it is dropped).
//! `tests/examples.rs` runs this program against the protocol simulators of
//! the Pioneer and the PTU-46 on pseudo-terminals.
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};
use cataglyph_app::navigate::{progress_line, sweep_plan, Job, Session};
use cataglyph_core::Pinhole;
use cataglyph_nav::motion::DriveConfig;
use cataglyph_nav::{NavConfig, NavEvent, SweepSource};
use cataglyph_robot::camera::{CameraConfig, CameraSource, OpenCvCamera};
use cataglyph_robot::{Camera, MobileBase, P2osConfig, P2osRobot, PanTilt, Ptu46, PtuConfig};
use cataglyph_robot_api::acquisition::{plan_views, SweepPlan};
use clap::Parser;

// ---------------------------------------------------------------------------
// What you edit for your robot. The command line overrides the first five.
// ---------------------------------------------------------------------------

/// The Pioneer's serial port, or `tcp://HOST:PORT` (a serial-to-network
/// bridge, or `cataglyph robot sim --tcp PORT`).
const ROBOT: &str = "/dev/ttyS0";
/// The PTU-46's serial port, `tcp://HOST:PORT`, or `aux`: the unit plugged
/// into the Pioneer's AUX port, commanded through P2OS.
const PTU: &str = "/dev/ttyUSB0";
/// The camera: a V4L2 device number, a video file, an image sequence
/// (`frames/%03d.png`) or a GStreamer pipeline (anything with a `!`).
const CAMERA: &str = "0";
/// The camera's focal length, pixels, at the resolution it delivers (the
/// `fx` of a calibration, e.g. OpenCV's `calibrateCamera`).
const FOCAL_PX: f64 = 520.0;
/// The map of your building.
const MAP: &str = "maps/robot-lab.sqlite";
/// Fixed exposure and gain (device units), so that views of one sweep match;
/// `None` leaves the camera's own.
const EXPOSURE: Option<f64> = None;
const GAIN: Option<f64> = None;
/// The sweep: views around the circle (`None`: as many as overlap by a third
/// at the focal length), the tilt of every view, the wait after each move
/// before the frame is taken (vibration, exposure).
const VIEWS: Option<usize> = None;
const TILT_DEG: f64 = 0.0;
const SETTLE: Duration = Duration::from_millis(300);
/// Cruising speed and the slowest speed near the end of a drive, m/s.
const SPEED: f64 = 0.3;
const CREEP: f64 = 0.05;

// ---------------------------------------------------------------------------

/// Navigate the robot to a place of its map.
#[derive(Parser)]
struct Args {
    /// The Pioneer: a serial device or tcp://HOST:PORT.
    #[arg(long, default_value = ROBOT)]
    robot: String,
    /// The PTU-46: a serial device, tcp://HOST:PORT, or `aux`.
    #[arg(long, default_value = PTU)]
    ptu: String,
    /// The camera: a device number, a video file, an image sequence or a
    /// GStreamer pipeline.
    #[arg(long, default_value = CAMERA)]
    camera: String,
    /// The camera's focal length, pixels.
    #[arg(long, default_value_t = FOCAL_PX)]
    focal: f64,
    /// The place-signature map.
    #[arg(long, default_value = MAP)]
    map: std::path::PathBuf,
    /// The goal: a place name or #ID.
    #[arg(long)]
    goal: String,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let outcome = tokio::runtime::Runtime::new()
        .context("starting the runtime")
        .and_then(|rt| rt.block_on(navigate(&args)));
    match outcome {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("navigate_robot: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The run: the map and the goal first (nothing moves on a bad one), then the
/// base; whatever happens after, the base is stopped and its session closed.
/// Whether the goal was reached.
async fn navigate(args: &Args) -> Result<bool> {
    let session = Session::open(&args.map)?;
    let job = Job {
        config: NavConfig {
            drive: DriveConfig {
                speed: SPEED,
                creep: CREEP,
                ..DriveConfig::default()
            },
            ..NavConfig::default()
        },
        ..Job::new(session.resolve(&args.goal)?)
    };
    session.check(&job)?;
    println!(
        "map {}: {} places; goal {}",
        args.map.display(),
        session.places.places().len(),
        session.name(job.goal)
    );

    // The base. The driver sends STOP and CLOSE by itself on Ctrl-C, and STOP
    // when it is dropped.
    // The sonar ring fires (the loop steers round what it hears), as
    // `cataglyph navigate` fires it unless told `--no-sonar`.
    let config = P2osConfig {
        stop_on_ctrl_c: true,
        sonar: job.sonar,
        ..P2osConfig::default()
    };
    let robot = P2osRobot::connect(&args.robot, config)
        .await
        .with_context(|| format!("the Pioneer on {}", args.robot))?;
    let robot = Arc::new(robot);
    let id = robot.identity();
    println!(
        "robot: {} ({} {}) on {}",
        id.name, id.class, id.subclass, args.robot
    );

    let reached = tokio::select! {
        r = drive(&session, &job, args, robot.clone()) => r,
        _ = tokio::signal::ctrl_c() => {
            Err(anyhow::anyhow!("interrupted: the robot was sent STOP"))
        }
    };
    // Every way out: stop, then close the session.
    let _ = robot.stop().await;
    let pose = robot.state().pose;
    let _ = robot.shutdown().await;
    println!(
        "robot: stopped at ({:.2}, {:.2}) m, {:.1} deg by odometry",
        pose.x,
        pose.y,
        pose.heading.to_degrees()
    );
    reached
}

/// The camera, the pan-tilt unit, the sweep, and the loop to the goal.
async fn drive(session: &Session, job: &Job, args: &Args, robot: Arc<P2osRobot>) -> Result<bool> {
    // The camera; its first frame gives the image size.
    let config = CameraConfig {
        exposure: EXPOSURE,
        gain: GAIN,
        ..CameraConfig::default()
    };
    let mut camera = OpenCvCamera::open(CameraSource::parse(&args.camera), config)
        .await
        .with_context(|| format!("the camera {}", args.camera))?;
    for s in camera.settings().iter().filter(|s| !s.accepted) {
        println!("camera: {} {} not taken by the device", s.name, s.value);
    }
    let first = camera.capture().await.context("the camera's first frame")?;
    let pinhole = Pinhole::new(first.width, first.height, args.focal)
        .with_context(|| format!("--focal {}", args.focal))?;
    println!(
        "camera: {} x {} frames, focal {} px: {:.0} deg across",
        first.width,
        first.height,
        args.focal,
        2.0 * (f64::from(first.width) / 2.0 / args.focal)
            .atan()
            .to_degrees()
    );

    // The pan-tilt unit, on its own line or behind the robot's AUX port.
    let ptu = if args.ptu == "aux" {
        Ptu46::over_aux(robot.clone(), PtuConfig::default()).await
    } else {
        Ptu46::connect(&args.ptu, PtuConfig::default()).await
    }
    .with_context(|| format!("the PTU-46 on {}", args.ptu))?;
    let limits = ptu.limits();

    // The sweep: the views the unit reaches, then the robot turns for the rest.
    let plan = SweepPlan {
        views: VIEWS.unwrap_or(sweep_plan(first.width, args.focal).views),
        tilt: TILT_DEG.to_radians(),
        settle: SETTLE,
        return_heading: true,
    };
    let groups = plan_views(plan.views, &limits)?;
    println!(
        "ptu: pans {:.1} to {:.1} deg on {}; a sweep takes {} views, {} of them after turning the robot",
        limits.pan_min.to_degrees(),
        limits.pan_max.to_degrees(),
        args.ptu,
        plan.views,
        plan.views - groups[0].views.len()
    );
    let base: Arc<dyn MobileBase> = robot.clone();
    let mut source = SweepSource::new(
        Box::new(ptu),
        Box::new(camera),
        Some(base),
        plan,
        pinhole,
        session.camera.extractor,
    )
    .with_strip(session.camera.strip);

    // The loop: localise, plan, home from place to place; one line an event.
    let observer = Box::new(|e: &NavEvent| {
        if let Some(line) = progress_line(e) {
            println!("{line}");
        }
    });
    match session
        .drive(job, robot.as_ref(), &mut source, Some(observer))
        .await
    {
        Ok(report) => {
            println!(
                "reached {} in {:.1} s along {}",
                report.goal,
                report.seconds,
                report.path.join(" -> ")
            );
            Ok(true)
        }
        Err(failure) => {
            eprintln!("navigate_robot: not reached: {}", failure.error);
            Ok(false)
        }
    }
}
