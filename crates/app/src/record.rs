//! Recording a data set on a robot (`cataglyph map record`): the robot drives
//! a route of waypoints by itself, or is driven from the keyboard, and takes a
//! place as it goes: it stops, takes a panorama (a pan-tilt sweep stitched on
//! the cylinder, or a whole panorama from a camera under a mirror) and writes
//! it with its odometry pose, so that `map build` makes a map of the places.
//!
//! The folder is a valid data set at every moment ([`DatasetAppender`]): a
//! recording killed mid-place keeps the places before, and recording again
//! into the same folder continues it, with the robot put back where the last
//! place was taken.
//!
//! Frames: the route's waypoints are metres in the frame of the robot's pose
//! when the recording began (x forward, y left). The data set's frame is that
//! one turned so that its x axis points to magnetic north when the compass
//! reads at the start (so that a map of it agrees with the compass), else the
//! same. Poses are what odometry says; in simulation the true pose of each
//! place is written beside it ([`cataglyph_core::dataset::TRUTH_COLUMNS`]).
//!
//! ```no_run
//! use cataglyph_app::record::{record, RecordJob, Route};
//! # async fn run() -> anyhow::Result<()> {
//! let route: Route = "1,0\n1,1\n".parse()?;
//! let job = RecordJob {
//!     route: Some(route),
//!     start: Some(cataglyph_core::Pose2::new(6.3, 1.1, 0.0)),
//!     ..RecordJob::new("target/lab-record".into())
//! };
//! let recorded = record(&job, None, &mut |e| eprintln!("{e}")).await?;
//! println!("{} places", recorded.places);
//! # Ok(()) }
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use cataglyph_core::angle::wrap_pi;
use cataglyph_core::dataset::{DatasetAppender, DatasetEntry, DatasetInfo, ImageSource};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Pose2;
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_nav::motion::{drive, halt, turn, DriveConfig, DriveOutcome};
use cataglyph_nav::{PanoramaSource, PanoramicCamera, SweepSource};
use cataglyph_panorama::GrayFiles;
use cataglyph_render::{Scene, World};
use cataglyph_robot::sim_link::spawn_pty;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::{Ptu46, PtuConfig};
use cataglyph_robot_api::{BaseState, Compass, MobileBase};
use cataglyph_sim::{
    PanTiltCameraConfig, PanoramaCameraConfig, PoseSource, SimPanoramaCamera, SimPinholeCamera,
    SimRobot,
};
use serde::{Deserialize, Serialize};
use tokio::sync::mpsc;

use crate::navigate::{
    connect, robot_source, sim_robot_config, sweep_plan, Hardware, Lens, RobotSpec, SimNoise,
};
use crate::runlog::{LogReport, LogSpec, Logging, Probes, RunLog};
use crate::world::{load_world, scene_of};

/// The recording's own file beside the data set: how it was begun, so that
/// it is continued the same way.
pub const RECORDING_FILE: &str = "recording.json";

/// The world a simulated robot records in when none is named.
pub const DEFAULT_WORLD: &str = "robot-lab";

/// Waypoints, metres, in the frame of the robot's pose at the start of the
/// recording (x forward, y left).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// The waypoints in order.
    pub waypoints: Vec<(f64, f64)>,
}

impl std::str::FromStr for Route {
    type Err = anyhow::Error;

    /// One waypoint a line, `X,Y` in metres; blank lines and `#` comments
    /// (whole lines or after a waypoint) allowed.
    fn from_str(text: &str) -> Result<Self> {
        let mut waypoints = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let parsed = line.split_once(',').and_then(|(x, y)| {
                let (x, y) = (x.trim().parse::<f64>().ok()?, y.trim().parse::<f64>().ok()?);
                (x.is_finite() && y.is_finite() && x.abs() <= 1e4 && y.abs() <= 1e4)
                    .then_some((x, y))
            });
            match parsed {
                Some(p) => waypoints.push(p),
                None => bail!(
                    "line {}: '{line}' is not a waypoint X,Y (metres, within 10 km)",
                    i + 1
                ),
            }
        }
        if waypoints.is_empty() {
            bail!("the route holds no waypoint (one X,Y a line)");
        }
        Ok(Self { waypoints })
    }
}

impl Route {
    /// Reads a route file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the route {}", path.display()))?;
        text.parse()
            .with_context(|| format!("route {}", path.display()))
    }

    /// Where places are taken along the route, from the start (0, 0): every
    /// leg from one waypoint to the next cut into equal parts of at most
    /// `every` metres, a place at each cut and at each waypoint. A waypoint
    /// on the one before adds nothing.
    pub fn stations(&self, every: f64) -> Vec<(f64, f64)> {
        let mut out = vec![(0.0, 0.0)];
        let mut from = (0.0, 0.0);
        for &to in &self.waypoints {
            let length = (to.0 - from.0).hypot(to.1 - from.1);
            let parts = (length / every - 1e-9).ceil();
            if parts >= 1.0 {
                for k in 1..=parts as usize {
                    let f = k as f64 / parts;
                    out.push((from.0 + f * (to.0 - from.0), from.1 + f * (to.1 - from.1)));
                }
            }
            from = to;
        }
        out
    }
}

/// How a recording is begun and continued ([`RECORDING_FILE`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RecordingState {
    /// The heading of the robot's pose at the start of the recording in the
    /// data set's frame (the compass's then, when it read), degrees: the
    /// route's frame.
    start_heading_deg: f64,
    /// Metres between places along a route.
    every_m: f64,
    /// The route, if the robot drives one.
    route: Option<Route>,
}

/// One recording: the robot, its camera, where the data set goes and how the
/// places are taken.
#[derive(Debug, Clone)]
pub struct RecordJob {
    /// The data set's folder: new or empty, or a recording to continue.
    pub out: PathBuf,
    /// Which robot (default: the simulated one in [`DEFAULT_WORLD`]).
    pub robot: RobotSpec,
    /// The robot's camera (the robot only).
    pub hardware: Hardware,
    /// The geometry of a camera that takes whole panoramas (a camera under
    /// a mirror): required on the robot without a pan-tilt unit; in
    /// simulation the rendered camera's (default: the renderer's cylinder).
    pub geometry: Option<ImageGeometry>,
    /// Height of the camera above the floor, metres (the data set's Z).
    pub camera_height: f64,
    /// A place every this many metres along the route.
    pub every: f64,
    /// The waypoints the robot drives itself (none: keyboard or nothing).
    pub route: Option<Route>,
    /// Where a simulated robot starts a new recording (a continued one starts
    /// where its last place truly was).
    pub start: Option<Pose2>,
    /// The simulated robot's noise.
    pub noise: SimNoise,
    /// The seed of the simulation's noise.
    pub seed: u64,
    /// How the base drives.
    pub drive: DriveConfig,
    /// Where the recording is logged (an MCAP file, a live Foxglove server).
    pub log: LogSpec,
}

impl RecordJob {
    /// A recording into `out` with `map record`'s defaults: the simulated
    /// robot in [`DEFAULT_WORLD`], a place every metre, the default noise.
    pub fn new(out: PathBuf) -> Self {
        Self {
            out,
            robot: RobotSpec::default(),
            hardware: Hardware::default(),
            geometry: None,
            camera_height: 1.0,
            every: 1.0,
            route: None,
            start: None,
            noise: SimNoise::default(),
            seed: 1,
            drive: DriveConfig::default(),
            log: LogSpec::default(),
        }
    }
}

/// A key of the keyboard drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// Drive forward (faster with each press).
    Forward,
    /// Drive backward.
    Back,
    /// Turn left.
    Left,
    /// Turn right.
    Right,
    /// Stop.
    Stop,
    /// Stop and take a place here.
    Record,
    /// Stop and finish.
    Quit,
}

/// What happened during a recording, for the user.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum RecordEvent {
    /// The recording began: a new one, or one continued with `places`
    /// places so far.
    Began {
        /// Places already in the data set.
        places: usize,
        /// The heading of the recording's start in the data set's frame
        /// (the compass's, when it read), degrees.
        start_heading_deg: f64,
    },
    /// A place was taken.
    Place {
        /// Its name.
        name: String,
        /// Its panorama, in the data set's folder.
        image: PathBuf,
        /// Its pose in the data set's frame (odometry).
        pose: Pose2,
        /// Places in the data set now.
        places: usize,
    },
    /// The robot is on its way to a station of the route.
    Heading {
        /// The station's number (0 = the start).
        station: usize,
        /// Stations on the route.
        of: usize,
    },
    /// The keyboard drive's command now.
    Drive {
        /// Forward speed, m/s.
        speed: f64,
        /// Turn rate, degrees a second.
        turn_deg_s: f64,
        /// The robot's pose in the data set's frame.
        pose: Pose2,
    },
}

impl std::fmt::Display for RecordEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pose = |p: &Pose2| {
            format!(
                "({:.2}, {:.2}) m, {:.1} deg",
                p.x,
                p.y,
                p.heading.to_degrees()
            )
        };
        match self {
            Self::Began {
                places: 0,
                start_heading_deg,
            } => write!(
                f,
                "recording a new data set (the start faces {start_heading_deg:.1} deg)"
            ),
            Self::Began { places, .. } => {
                write!(f, "continuing a recording of {places} places")
            }
            Self::Place {
                name,
                pose: p,
                places,
                ..
            } => {
                write!(f, "place {name} at {} ({places} so far)", pose(p))
            }
            Self::Heading { station, of } => write!(f, "to station {station} of {of}"),
            Self::Drive {
                speed,
                turn_deg_s,
                pose: p,
            } => write!(
                f,
                "drive {speed:.2} m/s, turn {turn_deg_s:.0} deg/s, at {}",
                pose(p)
            ),
        }
    }
}

/// What a recording wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The data set's folder.
    pub dir: PathBuf,
    /// Places in the data set.
    pub places: usize,
    /// Places this run added.
    pub added: usize,
    /// What the recording's log came to, when it was logged.
    pub log: Option<LogReport>,
}

/// Records `job`: sets up its robot and camera, takes the places (along the
/// route, from `keys`, or one place where the robot stands when neither is
/// given), and shuts the robot down; the robot is stopped on every way out,
/// Ctrl-C included. `observer` sees every event.
pub async fn record(
    job: &RecordJob,
    keys: Option<mpsc::Receiver<Key>>,
    observer: &mut (dyn FnMut(&RecordEvent) + Send),
) -> Result<Recorded> {
    if !(job.every.is_finite() && job.every >= 0.1) {
        bail!("--every must be at least 0.1 m, got {}", job.every);
    }
    if !(job.camera_height.is_finite() && job.camera_height > 0.0) {
        bail!(
            "the camera height must be positive metres, got {}",
            job.camera_height
        );
    }
    if job.route.is_some() && keys.is_some() {
        bail!("--route and --teleop exclude each other: the robot drives itself, or is driven");
    }
    let logging = Logging::start(&job.log).await?;
    let log = logging.as_ref();
    let recorded = match &job.robot {
        RobotSpec::Sim { world } => record_sim(job, world.as_deref(), keys, observer, log).await,
        RobotSpec::SimP2os { world } => {
            record_sim_p2os(job, world.as_deref(), keys, observer, log).await
        }
        RobotSpec::P2os { device } => record_robot(job, device, keys, observer, log).await,
    };
    let log = Logging::finish_if_any(logging).await?;
    Ok(Recorded { log, ..recorded? })
}

/// `observer`, and the log's `watcher` when there is one.
fn logged<'a>(
    observer: &'a mut (dyn FnMut(&RecordEvent) + Send),
    mut watcher: Option<RunLog>,
) -> impl FnMut(&RecordEvent) + Send + 'a {
    move |e| {
        observer(e);
        if let Some(w) = watcher.as_mut() {
            w.recording(e);
        }
    }
}

/// The true pose of the last place of a recording in `dir`, if it has one.
fn last_truth(dir: &Path) -> Option<Pose2> {
    cataglyph_core::dataset::Dataset::load(dir)
        .ok()?
        .entries
        .last()?
        .truth
}

/// A simulated robot's start: the last place's true pose when continuing,
/// else `job.start`.
fn sim_start(job: &RecordJob) -> Result<Pose2> {
    // A continued recording's robot stands where its last place truly was,
    // whatever --start says: the same command continues it.
    match (last_truth(&job.out), job.start) {
        (Some(t), _) => Ok(t),
        (None, Some(s)) => Ok(s),
        (None, None) => bail!(
            "a simulated robot needs --start X,Y,HEADING (metres, degrees) for a new recording"
        ),
    }
}

/// The world a simulated robot records in (`world_name`, else
/// [`DEFAULT_WORLD`]): its name, itself and its scene for the cameras.
fn sim_world(world_name: Option<&str>) -> Result<(&str, World, Arc<Scene>)> {
    let name = world_name.unwrap_or(DEFAULT_WORLD);
    let (world, dir) = load_world(name)?;
    let scene = Arc::new(scene_of(&world, dir.as_deref())?);
    Ok((name, world, scene))
}

fn rendered_source(world: &str) -> ImageSource {
    ImageSource::Rendered {
        world: world.to_string(),
        detail: " recorded by map record, poses from odometry".into(),
    }
}

async fn record_sim(
    job: &RecordJob,
    world_name: Option<&str>,
    keys: Option<mpsc::Receiver<Key>>,
    observer: &mut (dyn FnMut(&RecordEvent) + Send),
    logging: Option<&Logging>,
) -> Result<Recorded> {
    let (name, world, scene) = sim_world(world_name)?;
    let robot = SimRobot::new(
        &world,
        sim_start(job)?,
        sim_robot_config(&job.noise, job.seed),
    )?;
    let config = PanoramaCameraConfig {
        camera_height: job.camera_height,
        lens: job.geometry.clone(),
        ..PanoramaCameraConfig::default()
    };
    let geometry = config.geometry()?;
    let lens = SimPanoramaCamera::new(scene, robot.truth_source(), config)?;
    let mut source = PanoramicCamera::new(Box::new(lens), geometry, extractor());
    let info = DatasetInfo {
        geometry: source.geometry(),
        source: Some(rendered_source(name)),
    };
    let truth = robot.truth_source();
    let watcher = logging.map(|l| l.recording_watcher(Probes::sim(&robot)));
    let mut observer = logged(observer, watcher);
    interruptible(&robot, async {
        take_places(
            job,
            &robot,
            &mut source,
            info,
            Some(truth),
            keys,
            &mut observer,
        )
        .await
    })
    .await
}

async fn record_sim_p2os(
    job: &RecordJob,
    world_name: Option<&str>,
    keys: Option<mpsc::Receiver<Key>>,
    observer: &mut (dyn FnMut(&RecordEvent) + Send),
    logging: Option<&Logging>,
) -> Result<Recorded> {
    let (name, _, scene) = sim_world(world_name)?;
    let sim = PioneerSim::new(PioneerSimConfig {
        start: sim_start(job)?,
        compass: job.noise.compass_faults.clone(),
        ..PioneerSimConfig::default()
    })
    .context("the Pioneer simulator refused its configuration")?;
    let handle = Arc::new(spawn_pty(sim, job.seed).context("opening a pseudo-terminal")?);
    let ptu_handle = Arc::new(
        spawn_pty(PtuSim::new(PtuSimConfig::default()), job.seed)
            .context("opening a pseudo-terminal")?,
    );
    let robot = Arc::new(connect(handle.address(), false).await?);
    let ptu = Ptu46::connect(ptu_handle.address(), PtuConfig::default()).await?;
    let h = handle.clone();
    let truth: PoseSource = Arc::new(move || h.with(|s| s.truth()));
    let p = ptu_handle.clone();
    let camera_config = PanTiltCameraConfig {
        camera_height: job.camera_height,
        ..PanTiltCameraConfig::default()
    };
    let pinhole = camera_config.intrinsics;
    let camera = SimPinholeCamera::on(
        scene,
        truth.clone(),
        Arc::new(move || p.with(|s| s.pan_tilt())),
        &camera_config,
    )?;
    let mut source = SweepSource::new(
        Box::new(ptu),
        Box::new(camera),
        Some(robot.clone() as Arc<dyn MobileBase>),
        sweep_plan(pinhole.width, pinhole.fx),
        pinhole,
        extractor(),
    );
    let info = DatasetInfo {
        geometry: source.geometry(),
        source: Some(rendered_source(name)),
    };
    let watcher = logging.map(|l| {
        let h = handle.clone();
        l.recording_watcher(Probes::pioneer_sim(
            move || h.now(),
            robot.clone(),
            truth.clone(),
        ))
    });
    let mut observer = logged(observer, watcher);
    let result = interruptible(robot.as_ref(), async {
        take_places(
            job,
            robot.as_ref(),
            &mut source,
            info,
            Some(truth),
            keys,
            &mut observer,
        )
        .await
    })
    .await;
    let _ = robot.shutdown().await;
    handle.stop();
    ptu_handle.stop();
    result
}

async fn record_robot(
    job: &RecordJob,
    device: &str,
    keys: Option<mpsc::Receiver<Key>>,
    observer: &mut (dyn FnMut(&RecordEvent) + Send),
    logging: Option<&Logging>,
) -> Result<Recorded> {
    let lens = Lens::of(&job.hardware, || {
        job.geometry.clone().context(
            "a camera that takes whole panoramas needs --geometry FILE (the image geometry, as in a data set's dataset.json); a camera on a pan-tilt unit needs --ptu DEVICE and --focal PIXELS",
        )
    })?;
    let robot = Arc::new(connect(device, false).await?);
    let result = async {
        let mut source = robot_source(&lens, robot.clone(), extractor(), None).await?;
        let info = DatasetInfo {
            geometry: source.geometry(),
            source: Some(ImageSource::Other(format!(
                "recorded by map record on {device}, poses from odometry"
            ))),
        };
        let watcher = logging.map(|l| l.recording_watcher(Probes::robot(robot.clone())));
        let mut observer = logged(observer, watcher);
        interruptible(robot.as_ref(), async {
            take_places(
                job,
                robot.as_ref(),
                source.as_mut(),
                info,
                None,
                keys,
                &mut observer,
            )
            .await
        })
        .await
    }
    .await;
    let _ = robot.shutdown().await;
    result
}

/// The extractor a source is made with: recording takes images only.
fn extractor() -> Extractor {
    Extractor::new(DetectorKind::Mser)
}

/// Runs `work`, stopping `base` when it fails or on Ctrl-C. Ctrl-C is
/// listened for before `work` first runs (else the signal's default would
/// kill the process) and seen whenever `work` waits; a simulated robot's
/// work never waits by itself, so [`Recorder`] yields at every station and
/// place.
async fn interruptible<T>(
    base: &dyn MobileBase,
    work: impl std::future::Future<Output = Result<T>>,
) -> Result<T> {
    let result = tokio::select! {
        biased;
        _ = tokio::signal::ctrl_c() => Err(anyhow::anyhow!("interrupted: the robot was sent STOP; the places recorded so far are kept")),
        r = work => r,
    };
    if result.is_err() {
        // A robot with a problem stops.
        let _ = base.stop().await;
    }
    result
}

/// Readings of the compass at the start whose circular mean turns the frame.
const ALIGN_READINGS: usize = 10;

/// The places of `job` with `robot` and `source`, into the data set of
/// `info`; `truth` gives the true pose in simulation.
async fn take_places<R: MobileBase + Compass>(
    job: &RecordJob,
    robot: &R,
    source: &mut dyn PanoramaSource,
    info: DatasetInfo,
    truth: Option<PoseSource>,
    keys: Option<mpsc::Receiver<Key>>,
    observer: &mut (dyn FnMut(&RecordEvent) + Send),
) -> Result<Recorded> {
    let state_path = job.out.join(RECORDING_FILE);
    let log = DatasetAppender::open(&job.out, &info, truth.is_some())?;
    let resumed = !log.entries().is_empty();
    let first = robot
        .next_state()
        .await
        .context("no state from the robot")?;
    let state = match read_state(&state_path)? {
        Some(old) => {
            if old.route != job.route || (job.route.is_some() && old.every_m != job.every) {
                bail!(
                    "{} was recorded {}; continue it with the same --route and --every, or record into a new folder",
                    job.out.display(),
                    describe(&old)
                );
            }
            old
        }
        None => {
            if resumed {
                bail!(
                    "{} holds a data set but no {RECORDING_FILE}: it was not recorded by map record; record into a new folder",
                    job.out.display()
                );
            }
            let heading = start_heading(robot, &first).await?;
            let s = RecordingState {
                start_heading_deg: heading.to_degrees(),
                every_m: job.every,
                route: job.route.clone(),
            };
            let text = serde_json::to_string_pretty(&s)?;
            cataglyph_panorama::write_atomically(&state_path, text.as_bytes())?;
            s
        }
    };
    // The data set's pose of the robot's odometry pose: the start at the
    // origin facing its heading, or the last place's pose where the robot
    // stands again.
    let start = Pose2::new(0.0, 0.0, state.start_heading_deg.to_radians());
    let here = match log.entries().last() {
        Some(last) => last.pose,
        None => start,
    };
    let map_from_odom = here.compose(&first.pose.inverse());
    observer(&RecordEvent::Began {
        places: log.entries().len(),
        start_heading_deg: state.start_heading_deg,
    });
    let before = log.entries().len();
    let mut recorder = Recorder {
        base: robot,
        source,
        log,
        map_from_odom,
        truth,
        z: job.camera_height,
        drive: job.drive,
    };
    match (&job.route, keys) {
        (Some(route), _) => {
            let stations: Vec<(f64, f64)> = route
                .stations(job.every)
                .into_iter()
                .map(|(x, y)| {
                    let p = start.to_world(&nalgebra::Vector2::new(x, y));
                    (p.x, p.y)
                })
                .collect();
            recorder.follow(&stations, observer).await?;
        }
        (None, Some(keys)) => recorder.teleop(keys, observer).await?,
        (None, None) => {
            let e = recorder.take().await?;
            observer(&recorder.place_event(&e));
        }
    }
    let places = recorder.log.entries().len();
    Ok(Recorded {
        dir: job.out.clone(),
        places,
        added: places - before,
        log: None,
    })
}

fn describe(s: &RecordingState) -> String {
    match &s.route {
        Some(r) => format!(
            "along a route of {} waypoints, a place every {} m",
            r.waypoints.len(),
            s.every_m
        ),
        None => "without a route".into(),
    }
}

fn read_state(path: &Path) -> Result<Option<RecordingState>> {
    if !path.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Some(serde_json::from_str(&text).with_context(|| {
        format!("{}: not a recording's state", path.display())
    })?))
}

/// The heading of the robot's start pose in the data set's frame: the
/// compass's (the circular mean of [`ALIGN_READINGS`] readings, each less the
/// odometry's turn since `first`) when it reads most of the time, else the
/// odometry heading of `first`.
async fn start_heading<R: MobileBase + Compass>(robot: &R, first: &BaseState) -> Result<f64> {
    let (mut s, mut c) = (0.0, 0.0);
    let mut n = 0;
    for _ in 0..ALIGN_READINGS {
        let state = robot
            .next_state()
            .await
            .context("no state from the robot")?;
        if let Some(h) = robot.compass_heading() {
            let d = h - (state.pose.heading - first.pose.heading);
            s += d.sin();
            c += d.cos();
            n += 1;
        }
    }
    Ok(if n * 2 > ALIGN_READINGS {
        wrap_pi(s.atan2(c))
    } else {
        first.pose.heading
    })
}

/// Takes places with a robot and a camera into a data set.
struct Recorder<'a> {
    base: &'a dyn MobileBase,
    source: &'a mut dyn PanoramaSource,
    log: DatasetAppender,
    /// The data set's pose of an odometry pose.
    map_from_odom: Pose2,
    truth: Option<PoseSource>,
    z: f64,
    drive: DriveConfig,
}

/// Closer than this to a station the robot is there, metres: where a place
/// is taken needs no more (its pose is odometry's wherever it stands), and a
/// second approach to a few centimetres off would be a turn on the spot.
const AT_STATION: f64 = 0.1;

/// How often the keyboard drive shows the pose while the robot moves.
const POSE_EVERY: Duration = Duration::from_secs(1);

impl Recorder<'_> {
    /// The robot's pose in the data set's frame.
    fn pose(&self) -> Pose2 {
        self.map_from_odom.compose(&self.base.state().pose)
    }

    fn place_event(&self, e: &DatasetEntry) -> RecordEvent {
        RecordEvent::Place {
            name: e.name(),
            image: self.log.root().join(&e.file),
            pose: e.pose,
            places: self.log.entries().len(),
        }
    }

    /// Stops, takes a panorama where the robot stands, and writes it.
    async fn take(&mut self) -> Result<DatasetEntry> {
        // A chance for Ctrl-C ([`interruptible`]) before each place.
        tokio::task::yield_now().await;
        halt(self.base, &self.drive).await?;
        let image = self.source.image().await.context("taking the panorama")?;
        // The pose once more: the panorama was taken at rest.
        let pose = self.pose();
        let truth = self.truth.as_ref().map(|t| t());
        let index = self.log.entries().len();
        let entry = DatasetEntry {
            pose,
            z: self.z,
            file: format!("p{index:03}.png").into(),
            truth,
        };
        let png = image.encode_png().context("encoding the panorama")?;
        self.log.append(entry.clone(), &png)?;
        Ok(entry)
    }

    /// Drives to each station from the first not taken yet (the data set
    /// holds a place for each station before) and takes a place there.
    async fn follow(
        &mut self,
        stations: &[(f64, f64)],
        observer: &mut (dyn FnMut(&RecordEvent) + Send),
    ) -> Result<()> {
        let done = self.log.entries().len();
        if done > stations.len() {
            bail!(
                "the data set holds {done} places and the route has {} stations: not this route's recording",
                stations.len()
            );
        }
        for (k, &target) in stations.iter().enumerate().skip(done) {
            // A chance for Ctrl-C ([`interruptible`]) before each leg.
            tokio::task::yield_now().await;
            observer(&RecordEvent::Heading {
                station: k,
                of: stations.len(),
            });
            self.drive_to(target).await.with_context(|| {
                format!(
                    "on the way to station {k} ({:.2}, {:.2})",
                    target.0, target.1
                )
            })?;
            let e = self.take().await?;
            observer(&self.place_event(&e));
        }
        Ok(())
    }

    /// Turns towards `target` (the data set's frame) and drives there by
    /// odometry, a second time for what the first left.
    async fn drive_to(&mut self, target: (f64, f64)) -> Result<()> {
        for _ in 0..3 {
            let p = self.pose();
            let (dx, dy) = (target.0 - p.x, target.1 - p.y);
            let distance = dx.hypot(dy);
            if distance < AT_STATION {
                return Ok(());
            }
            turn(self.base, dy.atan2(dx) - p.heading, &self.drive).await?;
            if let DriveOutcome::Blocked(m) = drive(self.base, distance, &self.drive).await? {
                bail!("blocked after {m:.2} m of {distance:.2} m: the robot is stopped against something");
            }
        }
        Ok(())
    }

    /// The keyboard drive: each key changes the command, `Record` takes a
    /// place, `Quit` (or the end of the keys) finishes. Between keys the
    /// base's states are read once a state period (a simulated base's clock
    /// runs only when read, so it moves in real time), and the pose is shown
    /// every [`POSE_EVERY`] while the robot moves.
    async fn teleop(
        &mut self,
        mut keys: mpsc::Receiver<Key>,
        observer: &mut (dyn FnMut(&RecordEvent) + Send),
    ) -> Result<()> {
        const SPEED_STEP: f64 = 0.1;
        const TURN_STEP: f64 = 15.0;
        let max_speed = self.drive.speed.max(SPEED_STEP);
        let (mut v, mut w) = (0.0f64, 0.0f64);
        let period = self
            .base
            .motion_limits()
            .state_period
            .max(Duration::from_millis(10));
        let mut clock = tokio::time::interval(period);
        clock.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut shown = Instant::now();
        loop {
            let key = tokio::select! {
                key = keys.recv() => key,
                _ = clock.tick() => {
                    self.base.next_state().await.context("no state from the robot")?;
                    if (v != 0.0 || w != 0.0) && shown.elapsed() >= POSE_EVERY {
                        shown = Instant::now();
                        observer(&RecordEvent::Drive {
                            speed: v,
                            turn_deg_s: w,
                            pose: self.pose(),
                        });
                    }
                    continue;
                }
            };
            let Some(key) = key else { break };
            match key {
                Key::Forward => v = (v + SPEED_STEP).min(max_speed),
                Key::Back => v = (v - SPEED_STEP).max(-max_speed),
                Key::Left => w = (w + TURN_STEP).min(45.0),
                Key::Right => w = (w - TURN_STEP).max(-45.0),
                Key::Stop => (v, w) = (0.0, 0.0),
                Key::Record => {
                    (v, w) = (0.0, 0.0);
                    let e = self.take().await?;
                    observer(&self.place_event(&e));
                    continue;
                }
                Key::Quit => break,
            }
            if v == 0.0 && w == 0.0 {
                halt(self.base, &self.drive).await?;
            } else {
                self.base.set_velocity(v, w.to_radians()).await?;
            }
            shown = Instant::now();
            observer(&RecordEvent::Drive {
                speed: v,
                turn_deg_s: w,
                pose: self.pose(),
            });
        }
        halt(self.base, &self.drive).await?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routes_parse_with_comments_and_name_a_bad_line() {
        let r: Route = "# a square\n1, 0\n\n1,1 # corner\n0,1\n".parse().unwrap();
        assert_eq!(r.waypoints, vec![(1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        for (text, word) in [
            ("1,0\nx,1\n", "line 2"),
            ("1;0\n", "line 1"),
            ("1,inf\n", "line 1"),
            ("# nothing\n\n", "no waypoint"),
        ] {
            let e = text.parse::<Route>().unwrap_err().to_string();
            assert!(e.contains(word), "{e}");
        }
    }

    #[test]
    fn stations_cut_each_leg_evenly_and_keep_the_waypoints() {
        let r: Route = "2.5,0\n2.5,1\n2.5,1\n".parse().unwrap();
        let s = r.stations(1.0);
        // The start, 2.5 m in three parts, 1 m in one; the repeated waypoint adds nothing.
        assert_eq!(s.len(), 5, "{s:?}");
        assert_eq!(s[0], (0.0, 0.0));
        assert!((s[1].0 - 2.5 / 3.0).abs() < 1e-12);
        assert_eq!(s[3], (2.5, 0.0));
        assert_eq!(s[4], (2.5, 1.0));
        // A leg of exactly `every` is one part.
        assert_eq!("1,0\n".parse::<Route>().unwrap().stations(1.0).len(), 2);
    }
}
