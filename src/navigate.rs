//! `cataglyph navigate`: localise in a map, plan a path of places, and home
//! from node to node, on the simulated robot, the real driver against the
//! protocol simulators, or the robot. The run itself is
//! [`cataglyph_app::navigate`]; this is its arguments and its printing.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use cataglyph_app::navigate::{progress_line, Hardware, Job, RobotSpec, Session, SimNoise};
use cataglyph_app::runlog::{LogSpec, DEFAULT_LIVE};
use cataglyph_core::Pose2;
use cataglyph_homing::ElevationBand;
use cataglyph_localize::{GeometryModel, LandmarkSource, RecognizerConfig};
use cataglyph_nav::navigator::Observer;
use cataglyph_nav::{ArrivalRule, HeadingMode, HomingSignal, NavConfig, OdometryGate, Recoveries};
use cataglyph_robot_api::CompassFaults;
use clap::Args;

/// `cataglyph navigate`.
#[derive(Args)]
pub struct NavigateArgs {
    /// The place-signature map (`cataglyph map build`).
    #[arg(long)]
    map: PathBuf,
    /// The goal: a place name, or #ID.
    #[arg(long)]
    goal: String,
    /// The robot: `sim[:WORLD]` (the simulated robot in a rendered world;
    /// WORLD defaults to the map's), `sim-p2os[:WORLD]` (the P2OS driver
    /// talking to the Pioneer simulator over a pseudo-terminal), or the
    /// robot: `p2os:DEVICE` or `tcp://HOST:PORT` (with --camera, and --ptu
    /// with --focal for a camera on a pan-tilt unit).
    #[arg(long, default_value = "sim")]
    robot: String,
    #[command(flatten)]
    hardware: HardwareArgs,
    /// Where the simulated robot starts: X,Y,HEADING (metres, degrees);
    /// default: at the map's first place, heading 0.
    #[arg(long, value_parser = parse_start)]
    start: Option<Pose2>,
    /// What directs each leg and says "arrived": `essential` (the direction
    /// to the next place from the essential matrix against its signature),
    /// `alv` (the paper's Average Landmark Vector alone), `alv-stable` (the
    /// ALV of the features the map's stability model calls stable; the map
    /// needs stability marks), `alv-matched` (the ALV over the landmarks the
    /// panorama shares with the place's signature) or `scale` (homing in
    /// scale space over the same landmarks).
    #[arg(long, default_value = "essential")]
    homing: HomingSignal,
    /// The landmarks alv-matched and scale home on: `matches` (every
    /// descriptor match) or `inliers` (those the verified geometry explains).
    #[arg(long, default_value = "matches")]
    landmarks: LandmarkSource,
    #[command(flatten)]
    recognition: RecognitionArgs,
    #[command(flatten)]
    rules: LoopArgs,
    /// Which features home with the ALV: all, upper, lower, deg:N.
    #[arg(long, default_value = "deg:10")]
    band: ElevationBand,
    /// Where the heading comes from: `robot` (the magnetic compass),
    /// `visual` (fixes from the images against the map: the verified
    /// geometry, else the image-difference compass; odometry between),
    /// `fused` (the compass corrected by the visual fixes) or `none` (no
    /// compass: visual). Default: fused when the robot's compass reads,
    /// visual when it does not.
    #[arg(long)]
    compass: Option<HeadingMode>,
    /// Standard deviation of the simulated compass, degrees.
    #[arg(long, default_value_t = 3.0)]
    compass_noise: f64,
    /// What is wrong with the simulated compass (both simulators): `none`,
    /// or a comma-separated list of `absent` (no compass), `bias:DEG`,
    /// `field:DEG[:SEED[:SCALE_M]]` (an indoor disturbance: a bias up to DEG
    /// that varies over metres) and `dropout:P[:SEED]` (readings missing
    /// with probability P).
    #[arg(long, default_value = "none")]
    compass_fault: CompassFaults,
    /// Perfect simulated odometry.
    #[arg(long)]
    no_odometry_noise: bool,
    /// Seed of the simulation's noise and the loop's random steps.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Give up after this many seconds.
    #[arg(long, default_value_t = 1800.0)]
    max_seconds: f64,
    /// Write every event, the driven trajectory and the summary as JSON.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Draw the map's places, the graph, the path and the trajectory (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Log the run to an MCAP file: each panorama with its features (the
    /// matched ones marked), the poses, the driven and planned paths, the
    /// place graph, the home vectors and the events, in Foxglove's schemas
    /// (open it in Foxglove; `cataglyph log info|plot`).
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,
    /// Serve the same channels live over the Foxglove WebSocket protocol
    /// while the robot runs (default address 127.0.0.1:8765): connect the
    /// Foxglove app to ws://ADDR. A slow viewer loses messages, never the
    /// robot's time.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_LIVE)]
    live: Option<String>,
    /// Drive blind: do not fire the robot's sonar ring. By default it
    /// fires (the simulated robot's and the Pioneer simulator's hear the
    /// world's walls and boxes) and each homing step is steered round what
    /// it hears: slow down, stop short of an echo, take the free direction
    /// nearest the homing one. Without it only a contact stops a drive.
    #[arg(long)]
    no_sonar: bool,
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// How a navigation recognises places (`navigate`, `eval navigate`, `eval
/// catchment`, `eval compass`).
#[derive(Args)]
pub struct RecognitionArgs {
    /// The two-view model that verifies a panorama against a place:
    /// `planar` (the default: the flat-world motion of a robot on a floor,
    /// two-point samples; its rotation cannot tilt to take up parallax),
    /// `eight-point` (the paper's general essential matrix) or
    /// `planar-linear` (flat-world, three-point linear samples).
    #[arg(long, default_value_t = Session::recognition().model)]
    model: GeometryModel,
}

impl RecognitionArgs {
    /// Opens `map` for a navigation with these settings.
    pub fn open(&self, map: &std::path::Path) -> anyhow::Result<Session> {
        Session::open_with(
            map,
            RecognizerConfig {
                model: self.model,
                ..Session::recognition()
            },
        )
    }
}

/// The loop's rules that a navigation and the navigation benchmark share.
#[derive(Args)]
pub struct LoopArgs {
    /// When the verified geometry says the robot stands at a place:
    /// `spread` (the median parallax below the threshold, a fifth of the
    /// landmarks within twice it, and inliers on every textured side of the
    /// place) or `median` (the median parallax alone, the rule before it).
    #[arg(long, default_value = "spread")]
    arrival: ArrivalRule,
    /// Take the images' word for where the robot is: no bound from
    /// odometry on the places that arrival, confirmation and localisation
    /// may put it at.
    #[arg(long)]
    no_odometry_gate: bool,
    /// With `--homing essential`: steer by a verified direction even where
    /// it points away from where odometry puts the place (by default such
    /// a step follows dead reckoning instead).
    #[arg(long)]
    no_direction_gate: bool,
    /// With `--homing alv-stable`: arrive by the verified geometry alone, not
    /// also when the home vector is shorter than it is at the arrival step
    /// from the place.
    #[arg(long)]
    no_home_vector_arrival: bool,
    /// With `--homing essential`: a step whose geometry does not verify
    /// takes the paper's ALV step, not a step towards where dead reckoning
    /// (odometry since the last place stood at) puts the place.
    #[arg(long)]
    no_dead_reckoning: bool,
    /// Try nothing before giving up: lost at the first panorama that
    /// matches no place, a leg given up at its first blocked drive, a stop
    /// when every path crosses a blocked edge (by default the loop moves
    /// and localises again, steps aside, retries edges blocked once, homes
    /// to a goal in view, and takes the homing signal's arrival in the last
    /// metre of the goal when no signature matches there).
    #[arg(long)]
    no_recovery: bool,
}

impl LoopArgs {
    /// The loop's settings with `signal` and these rules.
    pub fn config(&self, signal: HomingSignal) -> NavConfig {
        NavConfig {
            signal,
            arrival_rule: self.arrival,
            odometry_gate: (!self.no_odometry_gate).then(|| OdometryGate {
                direction_margin: OdometryGate::default()
                    .direction_margin
                    .filter(|_| !self.no_direction_gate),
                ..OdometryGate::default()
            }),
            home_vector_arrival: !self.no_home_vector_arrival,
            dead_reckoning: !self.no_dead_reckoning,
            recovery: if self.no_recovery {
                Recoveries::none()
            } else {
                Recoveries::default()
            },
            ..NavConfig::default()
        }
    }
}

/// The robot's camera (the robot only), for `navigate` and `map record`.
#[derive(Args)]
pub struct HardwareArgs {
    /// The pan-tilt unit's serial device, tcp://HOST:PORT, or `aux` when it
    /// is wired to the robot's auxiliary serial port (the robot): its camera
    /// sweeps round and the views are stitched. Without it the camera
    /// takes whole panoramas itself (a camera under a mirror): in the map's
    /// image geometry for `navigate`, in --geometry for `map record`.
    #[arg(long)]
    ptu: Option<String>,
    /// The robot's camera: a device number, a video file or a GStreamer
    /// pipeline (the robot).
    #[arg(long)]
    camera: Option<String>,
    /// The focal length in pixels of the camera on the pan-tilt unit (the
    /// robot, with --ptu).
    #[arg(long)]
    focal: Option<f64>,
}

impl HardwareArgs {
    /// What the flags say.
    pub fn hardware(&self) -> Hardware {
        Hardware {
            ptu: self.ptu.clone(),
            camera: self.camera.clone(),
            focal: self.focal,
        }
    }
}

pub fn parse_start(s: &str) -> Result<Pose2, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}': expected X,Y,HEADING (metres, degrees)"))?;
    match v.as_slice() {
        [x, y, h] if v.iter().all(|n| n.is_finite()) => Ok(Pose2::new(*x, *y, h.to_radians())),
        _ => Err(format!("'{s}': expected X,Y,HEADING (metres, degrees)")),
    }
}

pub fn run(args: NavigateArgs) -> Result<()> {
    if !(args.compass_noise.is_finite() && (0.0..=90.0).contains(&args.compass_noise)) {
        bail!("--compass-noise must be 0 to 90 degrees");
    }
    if !(args.max_seconds.is_finite() && args.max_seconds > 0.0) {
        bail!("--max-seconds must be positive");
    }
    let robot: RobotSpec = args.robot.parse().map_err(anyhow::Error::msg)?;
    let config = NavConfig {
        band: args.band,
        landmarks: args.landmarks,
        heading: args.compass,
        seed: args.seed,
        max_duration: Duration::from_secs_f64(args.max_seconds),
        ..args.rules.config(args.homing)
    };
    let session = args.recognition.open(&args.map)?;
    let job = Job {
        goal: session.resolve(&args.goal)?,
        config,
        robot,
        hardware: args.hardware.hardware(),
        start: args.start,
        noise: SimNoise {
            compass_sigma: args.compass_noise.to_radians(),
            compass_faults: args.compass_fault.clone(),
            odometry: !args.no_odometry_noise,
        },
        seed: args.seed,
        log: LogSpec {
            record: args.record.clone(),
            live: args.live.clone(),
        },
        sonar: !args.no_sonar,
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the runtime")?;
    let json = args.json;
    let printer: Observer<'static> = cataglyph_nav::on_events(move |e| {
        if let Some(line) = progress_line(e) {
            // With --json, stdout is the summary's alone.
            if json {
                eprintln!("{line}");
            } else {
                println!("{line}");
            }
        }
    });
    let outcome = runtime.block_on(session.run(&job, printer))?;
    if let Some(path) = &args.trace {
        session.write_trace(path, &outcome)?;
    }
    if let Some(path) = &args.plot {
        session.plot(path, &outcome)?;
    }
    if let Some(log) = &outcome.log {
        eprintln!("{log}");
    }
    let summary = session.summary(&outcome);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("path: {}", summary.path.join(" -> "));
        if let Some(d) = summary.final_distance_m {
            println!("final distance to {}: {d:.3} m", session.name(job.goal));
        }
        if let Some(p) = &args.plot {
            println!("plot: {}", p.display());
        }
    }
    match outcome.failure() {
        Some(f) => bail!("{f}"),
        None => Ok(()),
    }
}
