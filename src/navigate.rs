//! `cataglyph navigate`: localise in a map, plan a path of places, and home
//! from node to node, on the simulated robot, the real driver against the
//! protocol simulators, or the robot.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Pose2;
use cataglyph_homing::ElevationBand;
use cataglyph_localize::RecognizerConfig;
use cataglyph_map::Map;
use cataglyph_nav::navigator::Observer;
use cataglyph_nav::{
    HomingSignal, MapCamera, NavConfig, NavEvent, NavFailure, NavMap, NavReport, Navigator,
    PanoramaSource, PanoramicCamera, Robot, SweepSource,
};
use cataglyph_panorama::Pinhole;
use cataglyph_robot::acquisition::SweepPlan;
use cataglyph_robot::camera::{CameraConfig, CameraSource, OpenCvCamera};
use cataglyph_robot::sim_link::spawn_pty;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::traits::{Camera, Compass, MobileBase};
use cataglyph_robot::{P2osConfig, P2osRobot, Ptu46, PtuConfig};
use cataglyph_sim::plot::{navigation_svg, NavigationPlot};
use cataglyph_sim::render::World;
use cataglyph_sim::robot::{
    CompassNoise, PanoramaCameraConfig, PoseSource, SimPanoramaCamera, SimRobot, SimRobotConfig,
};
use clap::Args;
use serde::Serialize;

use crate::render::{load_world, scene_of};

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
    /// The pan-tilt unit's serial device or tcp://HOST:PORT (the robot): its
    /// camera sweeps round and the views are stitched. Without it the camera
    /// takes whole panoramas itself, in the map's image geometry (a camera
    /// under a mirror).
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
    /// Where the simulated robot starts: X,Y,HEADING (metres, degrees);
    /// default: at the map's first place, heading 0.
    #[arg(long, value_parser = parse_start)]
    start: Option<Pose2>,
    /// What directs each leg and says "arrived": `essential` (the direction
    /// to the next place from the essential matrix against its signature) or
    /// `alv` (the paper's Average Landmark Vector alone).
    #[arg(long, default_value = "essential")]
    homing: HomingSignal,
    /// Which features home with the ALV: all, upper, lower, deg:N.
    #[arg(long, default_value = "deg:10")]
    band: ElevationBand,
    /// Standard deviation of the simulated compass, degrees.
    #[arg(long, default_value_t = 3.0)]
    compass_noise: f64,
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
    /// Print the summary as JSON instead of text.
    #[arg(long)]
    json: bool,
}

fn parse_start(s: &str) -> Result<Pose2, String> {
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

/// Which robot runs the loop.
enum RobotSpec {
    Sim(Option<String>),
    SimP2os(Option<String>),
    P2os(String),
}

fn parse_robot(s: &str) -> Result<RobotSpec> {
    let world = |rest: Option<&str>| rest.map(str::to_string).filter(|w| !w.is_empty());
    Ok(match s.split_once(':') {
        _ if s == "sim" => RobotSpec::Sim(None),
        _ if s == "sim-p2os" => RobotSpec::SimP2os(None),
        _ if s.starts_with("tcp://") => RobotSpec::P2os(s.to_string()),
        Some(("sim", w)) => RobotSpec::Sim(world(Some(w))),
        Some(("sim-p2os", w)) => RobotSpec::SimP2os(world(Some(w))),
        Some(("p2os", dev)) if !dev.is_empty() => RobotSpec::P2os(dev.to_string()),
        _ => bail!(
            "--robot '{s}': expected sim[:WORLD], sim-p2os[:WORLD], p2os:DEVICE or tcp://HOST:PORT"
        ),
    })
}

/// One leg as `--json` prints it.
#[derive(Serialize)]
struct LegSummary {
    from: Option<String>,
    to: String,
    steps: u32,
    seconds: f64,
    confirmed: bool,
}

/// What `--json` prints.
#[derive(Serialize)]
struct Summary {
    reached: bool,
    final_distance_m: Option<f64>,
    path: Vec<String>,
    legs: Vec<LegSummary>,
}

/// What `--trace` writes.
#[derive(Serialize)]
struct Trace<'a> {
    summary: &'a Summary,
    failure: Option<&'a str>,
    seconds: f64,
    /// The driven trajectory: x, y (metres), heading (degrees); the true pose
    /// in simulation, odometry on the robot.
    trajectory: Vec<[f64; 3]>,
    events: &'a [NavEvent],
}

/// What every kind of robot's run needs.
struct Job<'a> {
    args: &'a NavigateArgs,
    map: &'a Map,
    camera: &'a MapCamera,
    navigator: &'a Navigator<'a>,
    goal: u32,
}

/// An observer that records `pose()` after every step, then prints as `printer`.
fn recording(
    mut printer: Observer<'static>,
    pose: impl Fn() -> Pose2 + Send + 'static,
) -> (Arc<Mutex<Vec<Pose2>>>, Observer<'static>) {
    let trajectory = Arc::new(Mutex::new(vec![pose()]));
    let t = trajectory.clone();
    let observer: Observer<'static> = Box::new(move |e| {
        if matches!(e, NavEvent::Step { .. }) {
            t.lock().expect("trajectory").push(pose());
        }
        printer(e);
    });
    (trajectory, observer)
}

/// The result of a run with what the plot and the summary need.
struct Outcome {
    result: Result<NavReport, NavFailure>,
    trajectory: Vec<Pose2>,
    /// The true final pose (simulation only).
    truth: Option<Pose2>,
    world: Option<World>,
}

pub fn run(args: NavigateArgs) -> Result<()> {
    if !(args.compass_noise.is_finite() && (0.0..=90.0).contains(&args.compass_noise)) {
        bail!("--compass-noise must be 0 to 90 degrees");
    }
    if !(args.max_seconds.is_finite() && args.max_seconds > 0.0) {
        bail!("--max-seconds must be positive");
    }
    let spec = parse_robot(&args.robot)?;
    let map = Map::open(&args.map)?;
    let camera = MapCamera::of(map.provenance())?;
    let nav_map = NavMap::new(&map, RecognizerConfig::default())?;
    let goal = nav_map.resolve(&args.goal)?.id;
    let config = NavConfig {
        signal: args.homing,
        band: args.band,
        seed: args.seed,
        max_duration: Duration::from_secs_f64(args.max_seconds),
        ..NavConfig::default()
    };
    let navigator = Navigator::new(&nav_map, config)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the runtime")?;
    let json = args.json;
    let printer: Observer<'static> = Box::new(move |e| progress(e, json));
    let job = Job {
        args: &args,
        map: &map,
        camera: &camera,
        navigator: &navigator,
        goal,
    };
    let outcome = runtime.block_on(async {
        match spec {
            RobotSpec::Sim(w) => run_sim(&job, w, printer).await,
            RobotSpec::SimP2os(w) => run_sim_p2os(&job, w, printer).await,
            RobotSpec::P2os(dev) => run_robot(&job, &dev, printer).await,
        }
    })?;
    report(&args, &nav_map, goal, outcome)
}

/// The progress line of an event: one per leg, and the localisations.
fn progress(e: &NavEvent, json: bool) {
    let line = match e {
        NavEvent::Localised {
            place,
            inliers,
            ambiguous,
            homing_there,
            ..
        } => format!(
            "localised at {place} ({inliers} inliers{}){}",
            if *ambiguous { ", ambiguous" } else { "" },
            if *homing_there {
                "; homing there first"
            } else {
                ""
            }
        ),
        NavEvent::Planned { path, length } => {
            format!("path: {} ({length:.2} m)", path.join(" -> "))
        }
        NavEvent::Leg(l) => format!(
            "leg {} -> {}: {} steps, {:.1} s, {}",
            l.from.as_deref().unwrap_or("(localised)"),
            l.to,
            l.steps,
            l.seconds,
            match (&l.failure, l.confirmed) {
                (Some(f), _) => format!("failed: {f}"),
                (None, true) => "arrival confirmed".into(),
                (None, false) => "arrived (not confirmed)".into(),
            }
        ),
        NavEvent::Reached { goal } => format!("reached {goal}"),
        NavEvent::Stopped { reason } => format!("stopped: {reason}"),
        NavEvent::Step { .. } => return,
    };
    // With --json, stdout is the summary's alone.
    if json {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
}

/// The start pose: --start, else the map's first place facing 0.
fn start_pose(args: &NavigateArgs, map: &Map) -> Result<Pose2> {
    if let Some(s) = args.start {
        return Ok(s);
    }
    map.places()
        .first()
        .and_then(|p| p.pose)
        .map(|p| Pose2::new(p.x, p.y, 0.0))
        .context("the map's first place has no pose; give --start X,Y,HEADING")
}

/// The world of a simulated run: the one named, else the map's.
fn sim_world(name: Option<String>, camera: &MapCamera) -> Result<(World, Option<PathBuf>)> {
    let name = match name {
        Some(n) => n,
        None => camera.rendered_world().map(str::to_string).context(
            "the map does not say which rendered world it was built in; use --robot sim:WORLD",
        )?,
    };
    load_world(&name)
}

/// The image geometry of the map's panoramas, which the robot's panoramic
/// camera must take.
fn map_geometry(camera: &MapCamera) -> Result<ImageGeometry> {
    camera
        .geometry
        .clone()
        .context("the map does not record its image geometry")
}

/// The simulated panoramic camera that takes the map's panoramas (a
/// cylinder, or a camera under a mirror), as the loop's panorama source.
fn sim_camera(
    world: &World,
    dir: Option<&std::path::Path>,
    camera: &MapCamera,
    truth: PoseSource,
) -> Result<PanoramicCamera> {
    let geometry = map_geometry(camera)?;
    let config = PanoramaCameraConfig {
        camera_height: camera.camera_height.unwrap_or(1.0),
        lens: Some(geometry.clone()),
        ..PanoramaCameraConfig::default()
    };
    let scene = Arc::new(scene_of(world, dir)?);
    let lens = SimPanoramaCamera::new(scene, truth, config)?;
    Ok(PanoramicCamera::new(
        Box::new(lens),
        geometry,
        camera.extractor,
    ))
}

/// Runs the navigation, stopping the robot on Ctrl-C.
async fn navigate<R: MobileBase + Compass>(
    job: &Job<'_>,
    robot: &R,
    panorama: &mut dyn PanoramaSource,
    observer: Observer<'_>,
) -> Result<NavReport, NavFailure> {
    let parts = Robot {
        base: robot,
        compass: robot,
        panorama,
    };
    tokio::select! {
        r = job.navigator.navigate(parts, job.goal, Some(observer)) => r,
        _ = tokio::signal::ctrl_c() => {
            // The loop's future is dropped mid-step: stop the robot here.
            let _ = robot.stop().await;
            eprintln!("interrupted: the robot was sent STOP");
            Err(NavFailure { error: cataglyph_nav::NavError::Interrupted, report: Box::default() })
        }
    }
}

async fn run_sim(
    job: &Job<'_>,
    world: Option<String>,
    printer: Observer<'static>,
) -> Result<Outcome> {
    let (args, map, camera) = (job.args, job.map, job.camera);
    let (world, dir) = sim_world(world, camera)?;
    let mut config = SimRobotConfig {
        seed: args.seed,
        compass: Some(CompassNoise {
            bias: 0.0,
            sigma: args.compass_noise.to_radians(),
        }),
        ..SimRobotConfig::default()
    };
    if args.no_odometry_noise {
        config.odometry = cataglyph_sim::robot::OdometryNoise::NONE;
    }
    let robot = SimRobot::new(&world, start_pose(args, map)?, config)?;
    let mut source = sim_camera(&world, dir.as_deref(), camera, robot.truth_source())?;
    let result = navigate(job, &robot, &mut source, printer).await;
    Ok(Outcome {
        result,
        trajectory: robot.trajectory(),
        truth: Some(robot.truth()),
        world: Some(world),
    })
}

async fn run_sim_p2os(
    job: &Job<'_>,
    world: Option<String>,
    printer: Observer<'static>,
) -> Result<Outcome> {
    let (args, map, camera) = (job.args, job.map, job.camera);
    let (world, dir) = sim_world(world, camera)?;
    let sim = PioneerSim::new(PioneerSimConfig {
        start: start_pose(args, map)?,
        ..PioneerSimConfig::default()
    })
    .context("the Pioneer simulator refused its configuration")?;
    let handle = Arc::new(spawn_pty(sim, args.seed).context("opening a pseudo-terminal")?);
    let robot = P2osRobot::connect(
        handle.address(),
        P2osConfig {
            stop_on_ctrl_c: true,
            ..P2osConfig::default()
        },
    )
    .await?;
    let h = handle.clone();
    let truth: PoseSource = Arc::new(move || h.with(|s| s.truth()));
    let mut source = sim_camera(&world, dir.as_deref(), camera, truth.clone())?;
    let probe = truth.clone();
    let (trajectory, observer) = recording(printer, move || probe());
    let result = navigate(job, &robot, &mut source, observer).await;
    let _ = robot.shutdown().await;
    // What the simulator decoded: the robot must come to rest.
    let mut rest = None;
    for _ in 0..60 {
        let (v, w) = handle.with(|s| s.velocity());
        if v == 0.0 && w == 0.0 {
            rest = Some(handle.with(|s| s.commands()).0);
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    match rest {
        Some(n) => eprintln!("pioneer simulator: at rest after {n} commands"),
        None => eprintln!(
            "pioneer simulator: still moving ({:?} m/s, rad/s)",
            handle.with(|s| s.velocity())
        ),
    }
    let end = truth();
    handle.stop();
    let mut trajectory = trajectory.lock().expect("trajectory").clone();
    trajectory.push(end);
    Ok(Outcome {
        result,
        trajectory,
        truth: Some(end),
        world: Some(world),
    })
}

async fn run_robot(job: &Job<'_>, device: &str, printer: Observer<'static>) -> Result<Outcome> {
    let (args, camera) = (job.args, job.camera);
    let Some(cam) = &args.camera else {
        bail!("the robot needs --camera SOURCE (and --ptu DEVICE with --focal PIXELS for a camera on a pan-tilt unit)");
    };
    // How panoramas are taken: a sweep of the camera on the pan-tilt unit, or
    // whole from one frame, in the map's geometry (known before anything moves).
    enum Lens<'a> {
        Sweep(&'a str, f64),
        Whole(ImageGeometry),
    }
    let lens = match (&args.ptu, args.focal) {
        (Some(ptu), Some(focal)) if focal.is_finite() && focal > 0.0 => Lens::Sweep(ptu, focal),
        (Some(_), Some(_)) => bail!("--focal must be positive pixels"),
        (Some(_), None) => bail!("a camera on a pan-tilt unit needs --focal PIXELS"),
        (None, Some(_)) => {
            bail!("--focal is the focal length of the camera on the pan-tilt unit: give --ptu too")
        }
        (None, None) => Lens::Whole(map_geometry(camera)?),
    };
    let robot = Arc::new(
        P2osRobot::connect(
            device,
            P2osConfig {
                stop_on_ctrl_c: true,
                ..P2osConfig::default()
            },
        )
        .await?,
    );
    let mut cam = OpenCvCamera::open(CameraSource::parse(cam), CameraConfig::default()).await?;
    let mut source: Box<dyn PanoramaSource> = match lens {
        Lens::Sweep(ptu, focal) => {
            let ptu = Ptu46::connect(ptu, PtuConfig::default()).await?;
            let first = cam.capture().await?;
            let pinhole = Pinhole::new(first.width, first.height, focal)?;
            // Views a third overlapping, all around.
            let fov = 2.0 * (f64::from(first.width) / 2.0 / focal).atan();
            let views = (std::f64::consts::TAU / (fov * 2.0 / 3.0)).ceil() as usize;
            let base: Arc<dyn MobileBase> = robot.clone();
            Box::new(SweepSource::new(
                Box::new(ptu),
                Box::new(cam),
                Some(base),
                SweepPlan {
                    views,
                    ..SweepPlan::default()
                },
                pinhole,
                camera.extractor,
            ))
        }
        Lens::Whole(geometry) => {
            let first = cam.capture().await?;
            let (w, h) = geometry.size();
            if (first.width, first.height) != (w, h) {
                bail!(
                    "the camera gives {} x {} frames; the map's panoramas are {w} x {h}",
                    first.width,
                    first.height
                );
            }
            Box::new(PanoramicCamera::new(
                Box::new(cam),
                geometry,
                camera.extractor,
            ))
        }
    };
    let r = robot.clone();
    let (trajectory, observer) = recording(printer, move || r.state().pose);
    let result = navigate(job, robot.as_ref(), source.as_mut(), observer).await;
    let _ = robot.shutdown().await;
    let trajectory = trajectory.lock().expect("trajectory").clone();
    Ok(Outcome {
        result,
        trajectory,
        truth: None,
        world: None,
    })
}

/// Prints the summary, writes the trace and the plot; an error when the goal
/// was not reached.
fn report(args: &NavigateArgs, nav_map: &NavMap, goal: u32, outcome: Outcome) -> Result<()> {
    let (report, failure) = match &outcome.result {
        Ok(r) => (r, None),
        Err(f) => (f.report.as_ref(), Some(f.error.to_string())),
    };
    let goal_place = nav_map.place(goal).expect("resolved goal");
    let final_distance_m = match (outcome.truth, goal_place.pose) {
        (Some(t), Some(g)) => Some((t.x - g.x).hypot(t.y - g.y)),
        _ => None,
    };
    let summary = Summary {
        reached: report.reached,
        final_distance_m,
        path: report.path.clone(),
        legs: report
            .legs
            .iter()
            .map(|l| LegSummary {
                from: l.from.clone(),
                to: l.to.clone(),
                steps: l.steps,
                seconds: l.seconds,
                confirmed: l.confirmed,
            })
            .collect(),
    };
    if let Some(path) = &args.trace {
        let trace = Trace {
            summary: &summary,
            failure: failure.as_deref(),
            seconds: report.seconds,
            trajectory: outcome
                .trajectory
                .iter()
                .map(|p| [p.x, p.y, p.heading.to_degrees()])
                .collect(),
            events: &report.events,
        };
        let text = serde_json::to_string_pretty(&trace)?;
        std::fs::write(path, text).with_context(|| format!("{}", path.display()))?;
    }
    if let Some(path) = &args.plot {
        plot(path, nav_map, goal, report, &outcome)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("path: {}", summary.path.join(" -> "));
        if let Some(d) = final_distance_m {
            println!("final distance to {}: {d:.3} m", goal_place.name);
        }
        if let Some(p) = &args.plot {
            println!("plot: {}", p.display());
        }
    }
    match failure {
        Some(f) => bail!("{f}"),
        None => Ok(()),
    }
}

fn plot(
    path: &std::path::Path,
    nav_map: &NavMap,
    goal: u32,
    report: &NavReport,
    outcome: &Outcome,
) -> Result<()> {
    let places: Vec<(String, f64, f64)> = nav_map
        .places()
        .iter()
        .filter_map(|p| p.pose.map(|q| (p.name.clone(), q.x, q.y)))
        .collect();
    let index = |name: &str| places.iter().position(|p| p.0 == name);
    let edges = nav_map
        .places()
        .iter()
        .flat_map(|p| {
            nav_map
                .neighbours(p.id)
                .iter()
                .filter(move |&&q| q > p.id)
                .map(move |&q| (p.id, q))
        })
        .filter_map(|(a, b)| {
            let (a, b) = (nav_map.place(a)?, nav_map.place(b)?);
            Some((index(&a.name)?, index(&b.name)?))
        })
        .collect();
    let planned = report
        .events
        .iter()
        .rev()
        .find_map(|e| match e {
            NavEvent::Planned { path, .. } => Some(path.clone()),
            _ => None,
        })
        .unwrap_or_default();
    let goal_name = &nav_map.place(goal).expect("resolved goal").name;
    let data = NavigationPlot {
        title: format!(
            "navigation to {goal_name}: {}",
            if report.reached {
                "reached"
            } else {
                "not reached"
            }
        ),
        world: outcome.world.as_ref(),
        places: &places,
        edges,
        path: planned.iter().filter_map(|n| index(n)).collect(),
        goal: index(goal_name),
        trajectory: outcome.trajectory.iter().map(|p| (p.x, p.y)).collect(),
    };
    navigation_svg(path, &data)?;
    Ok(())
}
