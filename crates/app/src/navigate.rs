//! A navigation run as the command line, the example and the end-to-end tests
//! make it: which robot (the simulated one, the P2OS driver against the
//! protocol simulator over a pseudo-terminal, or the robot), its panorama source
//! in the map's camera geometry, the loop, and what comes out (summary, trace,
//! plot).
//!
//! ```no_run
//! use cataglyph_app::navigate::{Job, Session};
//! # fn main() -> anyhow::Result<()> {
//! let session = Session::open("maps/robot-lab.sqlite".as_ref())?;
//! let job = Job {
//!     start: Some(cataglyph_core::Pose2::new(6.3, 1.1, 45f64.to_radians())),
//!     ..Job::new(session.resolve("3_8")?)
//! };
//! let runtime = tokio::runtime::Runtime::new()?;
//! let outcome = runtime.block_on(session.run(&job, cataglyph_nav::on_events(|_| {})))?;
//! println!("{:?}", session.summary(&outcome).final_distance_m);
//! # Ok(()) }
//! ```

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{PlaceId, Pose2, StripSpec};
use cataglyph_features::Extractor;
use cataglyph_localize::{GeometryModel, RecognizerConfig};
use cataglyph_map::Map;
use cataglyph_nav::navigator::{Claim, HeadingChange, Observer, Recovery, View, Watch};
use cataglyph_nav::{
    MapCamera, NavConfig, NavEvent, NavFailure, NavMap, NavReport, Navigator, PanoramaSource,
    PanoramicCamera, Robot, SweepSource,
};
use cataglyph_panorama::Pinhole;
use cataglyph_render::{Scene, World};
use cataglyph_robot::camera::{CameraConfig, CameraSource, OpenCvCamera};
use cataglyph_robot::sim_link::spawn_pty;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::{P2osConfig, P2osRobot, Ptu46, PtuConfig};
use cataglyph_robot_api::acquisition::SweepPlan;
use cataglyph_robot_api::{Camera, Compass, MobileBase};
use cataglyph_sim::{
    CompassFaults, CompassNoise, Floorplan, OdometryNoise, PanoramaCameraConfig, PoseSource,
    SimPanoramaCamera, SimRobot, SimRobotConfig, SimSonar, SonarNoise,
};
use serde::Serialize;

use crate::runlog::{draw_run, LogReport, LogSpec, Logging, Probes, RunInfo};
use crate::world::{load_world, scene_of};

/// Which robot runs the loop.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotSpec {
    /// The simulated robot in a rendered world (default: the map's).
    Sim {
        /// A preset name or a world file.
        world: Option<String>,
    },
    /// The P2OS driver talking to the Pioneer simulator over a pseudo-terminal,
    /// the camera rendered in a world (default: the map's).
    SimP2os {
        /// A preset name or a world file.
        world: Option<String>,
    },
    /// The robot: a serial device or `tcp://HOST:PORT`.
    P2os {
        /// The address.
        device: String,
    },
}

impl Default for RobotSpec {
    fn default() -> Self {
        Self::Sim { world: None }
    }
}

impl std::str::FromStr for RobotSpec {
    type Err = String;

    /// `sim[:WORLD]`, `sim-p2os[:WORLD]`, `p2os:DEVICE` or `tcp://HOST:PORT`.
    fn from_str(s: &str) -> Result<Self, String> {
        let world = |w: &str| Some(w.to_string()).filter(|w| !w.is_empty());
        Ok(match s.split_once(':') {
            _ if s == "sim" => Self::Sim { world: None },
            _ if s == "sim-p2os" => Self::SimP2os { world: None },
            _ if s.starts_with("tcp://") => Self::P2os {
                device: s.to_string(),
            },
            Some(("sim", w)) => Self::Sim { world: world(w) },
            Some(("sim-p2os", w)) => Self::SimP2os { world: world(w) },
            Some(("p2os", dev)) if !dev.is_empty() => Self::P2os {
                device: dev.to_string(),
            },
            _ => {
                return Err(format!(
                    "--robot '{s}': expected sim[:WORLD], sim-p2os[:WORLD], p2os:DEVICE or tcp://HOST:PORT"
                ))
            }
        })
    }
}

/// The robot's camera (on the robot only).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Hardware {
    /// The pan-tilt unit's serial device, `tcp://HOST:PORT`, or `aux` (on the
    /// robot's auxiliary serial port): its camera sweeps round and the views
    /// are stitched. Without it the camera takes whole
    /// panoramas itself, in the map's geometry (a camera under a mirror).
    pub ptu: Option<String>,
    /// The camera: a device number, a video file or a GStreamer pipeline.
    pub camera: Option<String>,
    /// The focal length in pixels of the camera on the pan-tilt unit.
    pub focal: Option<f64>,
}

/// The simulated robot's noise.
#[derive(Debug, Clone, PartialEq)]
pub struct SimNoise {
    /// Standard deviation of the simulated compass, radians.
    pub compass_sigma: f64,
    /// What is wrong with the simulated compass (none, absent, a bias, an
    /// indoor disturbance field, dropouts), in both simulators.
    pub compass_faults: CompassFaults,
    /// Whether odometry is noisy (the simulator's default noise) or perfect.
    pub odometry: bool,
}

impl Default for SimNoise {
    fn default() -> Self {
        Self {
            compass_sigma: 3f64.to_radians(),
            compass_faults: CompassFaults::none(),
            odometry: true,
        }
    }
}

/// One navigation run: the goal, the loop's settings, the robot and where it
/// starts.
#[derive(Debug, Clone)]
pub struct Job {
    /// The goal's place id ([`Session::resolve`]).
    pub goal: PlaceId,
    /// The loop's settings.
    pub config: NavConfig,
    /// Which robot.
    pub robot: RobotSpec,
    /// The robot's camera (the robot only).
    pub hardware: Hardware,
    /// Where a simulated robot starts; default: at the map's first place,
    /// heading 0.
    pub start: Option<Pose2>,
    /// The simulated robot's noise.
    pub noise: SimNoise,
    /// The seed of the simulation's noise (the loop's is `NavConfig::seed`).
    pub seed: u64,
    /// Where the run is logged (an MCAP file, a live Foxglove server).
    pub log: LogSpec,
    /// Fire the sonar ring (the simulated robot's, the Pioneer simulator's
    /// hearing the world, the robot's) so that the loop avoids what it
    /// hears ([`NavConfig::avoid`]); on by default (`false` drives blind,
    /// stopped by contact only).
    pub sonar: bool,
}

impl Job {
    /// A run to `goal` with the loop's default settings, on the simulated robot
    /// in the map's world, from the map's first place, with the default noise
    /// and seed 1 (`navigate`'s defaults).
    pub fn new(goal: PlaceId) -> Self {
        Self {
            goal,
            config: NavConfig::default(),
            robot: RobotSpec::default(),
            hardware: Hardware::default(),
            start: None,
            noise: SimNoise::default(),
            seed: 1,
            log: LogSpec::default(),
            sonar: true,
        }
    }
}

/// The loop's view of a robot that is its own compass.
fn parts<'a, R: MobileBase + Compass>(
    robot: &'a R,
    panorama: &'a mut dyn PanoramaSource,
) -> Robot<'a> {
    Robot {
        base: robot,
        compass: robot,
        panorama,
    }
}

/// An opened map, ready for runs.
pub struct Session {
    /// The map.
    pub map: Map,
    /// How its panoramas were taken.
    pub camera: MapCamera,
    /// Its places, graph and recogniser.
    pub places: NavMap,
}

/// The result of a run, with what the summary and the plot need.
pub struct Outcome {
    /// The goal's place id.
    pub goal: PlaceId,
    /// The report, or the failure with the report so far.
    pub result: Result<NavReport, NavFailure>,
    /// The driven trajectory: the true pose in simulation, odometry on the
    /// robot; the start first.
    pub trajectory: Vec<Pose2>,
    /// The true final pose (simulation only).
    pub truth: Option<Pose2>,
    /// The world of a simulated run.
    pub world: Option<World>,
    /// What the run's log came to, when it was logged.
    pub log: Option<LogReport>,
}

impl Outcome {
    /// The report, whether or not the goal was reached.
    pub fn report(&self) -> &NavReport {
        match &self.result {
            Ok(r) => r,
            Err(f) => f.report.as_ref(),
        }
    }

    /// Why the run failed, if it did.
    pub fn failure(&self) -> Option<String> {
        self.result.as_ref().err().map(|f| f.error.to_string())
    }
}

/// One leg as the summary gives it.
#[derive(Debug, Clone, Serialize)]
pub struct LegSummary {
    /// The place the leg started from (none for the first leg after a
    /// localisation off the path).
    pub from: Option<String>,
    /// The place it homed to.
    pub to: String,
    /// Steps taken.
    pub steps: u32,
    /// Seconds it took.
    pub seconds: f64,
    /// Whether the arrival was confirmed by the place's signature.
    pub confirmed: bool,
}

/// What a run comes to (`navigate --json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Whether the goal was reached.
    pub reached: bool,
    /// The true distance to the goal at the end (simulation only).
    pub final_distance_m: Option<f64>,
    /// The places passed, in order.
    pub path: Vec<String>,
    /// Every leg.
    pub legs: Vec<LegSummary>,
}

/// What `navigate --trace` writes.
#[derive(Serialize)]
struct Trace<'a> {
    summary: &'a Summary,
    failure: Option<&'a str>,
    seconds: f64,
    /// x, y (metres), heading (degrees).
    trajectory: Vec<[f64; 3]>,
    events: &'a [NavEvent],
}

impl Session {
    /// Opens `map`, its places recognised as a navigation recognises them
    /// ([`Session::recognition`]).
    pub fn open(map: &Path) -> Result<Self> {
        Self::open_with(map, Self::recognition())
    }

    /// How a navigation recognises places: the recogniser's defaults with
    /// the flat-world model ([`GeometryModel::PlanarTwoPoint`]). A robot on
    /// a floor turns about the vertical and moves in the plane; the general
    /// essential matrix (the paper's, and the recogniser's default for data
    /// sets) also lets the rotation tilt, and a tilt takes up the parallax of
    /// landmarks that lie on one side of the robot, so that a robot 0.2 to
    /// 0.7 m from a place in a room with few landmarks is taken to stand at
    /// it (docs/evaluation.md).
    pub fn recognition() -> RecognizerConfig {
        RecognizerConfig {
            model: GeometryModel::PlanarTwoPoint,
            ..RecognizerConfig::default()
        }
    }

    /// Opens `map`, its places recognised with `recognition`.
    pub fn open_with(map: &Path, recognition: RecognizerConfig) -> Result<Self> {
        let map = Map::open(map)?;
        let camera = MapCamera::of(map.provenance())?;
        let places = NavMap::new(&map, recognition)?;
        Ok(Self {
            map,
            camera,
            places,
        })
    }

    /// The place id of `goal`: a place name or `#ID`.
    pub fn resolve(&self, goal: &str) -> Result<PlaceId> {
        Ok(self.places.resolve(goal)?.id)
    }

    /// Checks `job` before anything moves: its goal and its loop settings.
    pub fn check(&self, job: &Job) -> Result<()> {
        self.places
            .place(job.goal)
            .with_context(|| format!("no place #{} in the map", job.goal))?;
        Navigator::new(&self.places, job.config)?;
        Ok(())
    }

    /// The start pose: `start`, else the map's first place (where it truly
    /// is, for a map recorded in simulation) facing 0.
    pub fn start_pose(&self, start: Option<Pose2>) -> Result<Pose2> {
        if let Some(s) = start {
            return Ok(s);
        }
        self.map
            .places()
            .first()
            .and_then(|p| self.world_pose(p.id))
            .map(|p| Pose2::new(p.x, p.y, 0.0))
            .context("the map's first place has no pose; give --start X,Y,HEADING")
    }

    /// The world of a simulated run: the one named, else the map's; with the
    /// folder of its file.
    pub fn sim_world(&self, name: Option<&str>) -> Result<(World, Option<PathBuf>)> {
        let name = match name {
            Some(n) => n,
            None => self.camera.rendered_world().context(
                "the map does not say which rendered world it was built in; use --robot sim:WORLD",
            )?,
        };
        load_world(name)
    }

    /// The image geometry of the map's panoramas, which the robot's panoramic
    /// camera must take.
    pub fn geometry(&self) -> Result<ImageGeometry> {
        self.camera
            .geometry
            .clone()
            .context("the map does not record its image geometry")
    }

    /// The simulated panoramic camera that takes the map's panoramas (a
    /// cylinder, or a camera under a mirror) in `world`, at the height the map
    /// records, as the loop's panorama source.
    pub fn sim_camera(
        &self,
        world: &World,
        dir: Option<&Path>,
        truth: PoseSource,
    ) -> Result<PanoramicCamera> {
        self.sim_camera_in(Arc::new(scene_of(world, dir)?), truth)
    }

    /// [`Session::sim_camera`] in a scene already loaded.
    pub fn sim_camera_in(&self, scene: Arc<Scene>, truth: PoseSource) -> Result<PanoramicCamera> {
        let geometry = self.geometry()?;
        let config = PanoramaCameraConfig {
            camera_height: self.camera.camera_height.unwrap_or(1.0),
            lens: Some(geometry.clone()),
            ..PanoramaCameraConfig::default()
        };
        let lens = SimPanoramaCamera::new(scene, truth, config)?;
        Ok(
            PanoramicCamera::new(Box::new(lens), geometry, self.camera.extractor)
                .with_strip(self.camera.strip),
        )
    }

    /// Whether the simulated robot can stand at `pose` in `world` (its body
    /// clear of walls and boxes) with the map's camera inside `scene`: a
    /// start or a query the simulation can take.
    pub fn can_stand(&self, world: &World, scene: &Scene, pose: Pose2) -> bool {
        let eye = nalgebra::Vector3::new(pose.x, pose.y, self.camera.camera_height.unwrap_or(1.0));
        scene.check_eye(&eye).is_ok()
            && SimRobot::new(world, pose, SimRobotConfig::default()).is_ok()
    }

    /// The simulated robot of `job` in `world`.
    pub fn sim_robot(&self, world: &World, job: &Job) -> Result<SimRobot> {
        let mut config = sim_robot_config(&job.noise, job.seed);
        config.sonar = job.sonar.then(SonarNoise::default);
        Ok(SimRobot::new(world, self.start_pose(job.start)?, config)?)
    }

    /// Runs `job`: sets up its robot, navigates to the goal (stopping the robot
    /// on Ctrl-C), and shuts the robot down. `observer` sees every event.
    pub async fn run(&self, job: &Job, observer: Observer<'static>) -> Result<Outcome> {
        // Checked before the log's file is created.
        self.check(job)?;
        let logging = Logging::start(&job.log).await?;
        self.dispatch(job, observer, logging).await
    }

    /// [`Session::run`] logging to `logging` (started by the caller, who may
    /// want its live server's address first) instead of `job.log`.
    pub async fn run_logged(
        &self,
        job: &Job,
        observer: Observer<'static>,
        logging: Option<Logging>,
    ) -> Result<Outcome> {
        self.check(job)?;
        self.dispatch(job, observer, logging).await
    }

    /// `job` on its robot, checked.
    async fn dispatch(
        &self,
        job: &Job,
        observer: Observer<'static>,
        logging: Option<Logging>,
    ) -> Result<Outcome> {
        match &job.robot {
            RobotSpec::Sim { world } => {
                self.run_sim(job, world.as_deref(), observer, logging).await
            }
            RobotSpec::SimP2os { world } => {
                self.run_sim_p2os(job, world.as_deref(), observer, logging)
                    .await
            }
            RobotSpec::P2os { device } => self.run_robot(job, device, observer, logging).await,
        }
    }

    /// The loop of `job` on `robot` with its panorama source: localise, plan,
    /// home node to node to the goal. The robot is stopped on every way out.
    pub async fn drive<R: MobileBase + Compass>(
        &self,
        job: &Job,
        robot: &R,
        panorama: &mut dyn PanoramaSource,
        observer: Option<Observer<'_>>,
    ) -> Result<NavReport, NavFailure> {
        let navigator = self.navigator(job)?;
        navigator
            .navigate(parts(robot, panorama), job.goal, observer)
            .await
    }

    /// One homing leg of `job` on `robot` to the goal from where the robot
    /// stands, by the signal alone ([`Navigator::home`]). The robot is
    /// stopped on every way out.
    pub async fn home<R: MobileBase + Compass>(
        &self,
        job: &Job,
        robot: &R,
        panorama: &mut dyn PanoramaSource,
    ) -> Result<NavReport, NavFailure> {
        let navigator = self.navigator(job)?;
        navigator.home(parts(robot, panorama), job.goal, None).await
    }

    fn navigator(&self, job: &Job) -> Result<Navigator<'_>, NavFailure> {
        Navigator::new(&self.places, job.config).map_err(|error| NavFailure {
            error,
            report: Box::default(),
        })
    }

    /// [`Session::drive`], stopping the robot on Ctrl-C.
    async fn navigate<R: MobileBase + Compass>(
        &self,
        job: &Job,
        robot: &R,
        panorama: &mut dyn PanoramaSource,
        observer: Observer<'_>,
    ) -> Result<NavReport, NavFailure> {
        tokio::select! {
            r = self.drive(job, robot, panorama, Some(observer)) => r,
            _ = tokio::signal::ctrl_c() => {
                // The loop's future is dropped mid-step: stop the robot here.
                let _ = robot.stop().await;
                eprintln!("interrupted: the robot was sent STOP");
                Err(NavFailure { error: cataglyph_nav::NavError::Interrupted, report: Box::default() })
            }
        }
    }

    async fn run_sim(
        &self,
        job: &Job,
        world: Option<&str>,
        observer: Observer<'static>,
        logging: Option<Logging>,
    ) -> Result<Outcome> {
        let name = self.world_name(world);
        let (world, dir) = self.sim_world(world)?;
        let robot = self.sim_robot(&world, job)?;
        let mut source = self.sim_camera(&world, dir.as_deref(), robot.truth_source())?;
        let observer = match &logging {
            Some(l) => {
                let info = self.run_info(job, "sim", name);
                cataglyph_nav::both(observer, Box::new(l.watcher(info, Probes::sim(&robot))))
            }
            None => observer,
        };
        let result = self.navigate(job, &robot, &mut source, observer).await;
        Ok(Outcome {
            goal: job.goal,
            result,
            trajectory: robot.trajectory(),
            truth: Some(robot.truth()),
            world: Some(world),
            log: Logging::finish_if_any(logging).await?,
        })
    }

    async fn run_sim_p2os(
        &self,
        job: &Job,
        world: Option<&str>,
        observer: Observer<'static>,
        logging: Option<Logging>,
    ) -> Result<Outcome> {
        let name = self.world_name(world);
        let (world, dir) = self.sim_world(world)?;
        let mut sim = PioneerSim::new(PioneerSimConfig {
            start: self.start_pose(job.start)?,
            compass: job.noise.compass_faults.clone(),
            ..PioneerSimConfig::default()
        })
        .context("the Pioneer simulator refused its configuration")?;
        if job.sonar {
            // The simulator's sonar hears the world the cameras render.
            let floor = Floorplan::from_world(&world, SimRobotConfig::default().height)?;
            sim = sim.with_sonar(Box::new(SimSonar::new(
                floor,
                SonarNoise::default(),
                job.seed,
            )?));
        }
        let handle = Arc::new(spawn_pty(sim, job.seed).context("opening a pseudo-terminal")?);
        let robot = connect(handle.address(), job.sonar).await?;
        let h = handle.clone();
        let truth: PoseSource = Arc::new(move || h.with(|s| s.truth()));
        let mut source = self.sim_camera(&world, dir.as_deref(), truth.clone())?;
        let probe = truth.clone();
        let (trajectory, observer) = recording(observer, move || probe());
        let robot = Arc::new(robot);
        let observer = match &logging {
            Some(l) => {
                let h = handle.clone();
                let probes = Probes::pioneer_sim(move || h.now(), robot.clone(), truth.clone());
                let info = self.run_info(job, "sim-p2os", name);
                cataglyph_nav::both(observer, Box::new(l.watcher(info, probes)))
            }
            None => observer,
        };
        let result = self
            .navigate(job, robot.as_ref(), &mut source, observer)
            .await;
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
            goal: job.goal,
            result,
            trajectory,
            truth: Some(end),
            world: Some(world),
            log: Logging::finish_if_any(logging).await?,
        })
    }

    async fn run_robot(
        &self,
        job: &Job,
        device: &str,
        observer: Observer<'static>,
        logging: Option<Logging>,
    ) -> Result<Outcome> {
        let lens = Lens::of(&job.hardware, || self.geometry())?;
        let robot = Arc::new(connect(device, job.sonar).await?);
        let mut source = robot_source(
            &lens,
            robot.clone(),
            self.camera.extractor,
            self.camera.strip,
        )
        .await?;
        let r = robot.clone();
        let (trajectory, observer) = recording(observer, move || r.state().pose);
        let observer = match &logging {
            Some(l) => {
                let info = self.run_info(job, device, None);
                let probes = Probes::robot(robot.clone());
                cataglyph_nav::both(observer, Box::new(l.watcher(info, probes)))
            }
            None => observer,
        };
        let result = self
            .navigate(job, robot.as_ref(), source.as_mut(), observer)
            .await;
        let _ = robot.shutdown().await;
        let trajectory = trajectory.lock().expect("trajectory").clone();
        Ok(Outcome {
            goal: job.goal,
            result,
            trajectory,
            truth: None,
            world: None,
            log: Logging::finish_if_any(logging).await?,
        })
    }

    /// What `outcome` comes to.
    pub fn summary(&self, outcome: &Outcome) -> Summary {
        let report = outcome.report();
        let goal = self.world_pose(outcome.goal);
        let final_distance_m = match (outcome.truth, goal) {
            (Some(t), Some(g)) => Some((t.x - g.x).hypot(t.y - g.y)),
            _ => None,
        };
        Summary {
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
        }
    }

    /// Where the place `id` is in a simulated world: its true pose when the
    /// map was recorded in simulation (its pose is odometry's), else its pose.
    pub fn world_pose(&self, id: PlaceId) -> Option<Pose2> {
        let place = self.map.places().iter().find(|p| p.id == id)?;
        place.truth.or(place.pose)
    }

    /// The name of the world a simulated run asks for (`name`), else the
    /// map's.
    fn world_name(&self, name: Option<&str>) -> Option<String> {
        name.or(self.camera.rendered_world()).map(str::to_string)
    }

    /// The description of `job` for its log.
    fn run_info(&self, job: &Job, robot: &str, world: Option<String>) -> RunInfo {
        RunInfo::of(
            self.map.path(),
            &self.places,
            self.name(job.goal),
            robot,
            world,
            |p| self.world_pose(p.id),
        )
    }

    /// The name of the place `id`.
    pub fn name(&self, id: PlaceId) -> &str {
        self.places.place(id).map(|p| p.name.as_str()).unwrap_or("")
    }

    /// Writes every event, the driven trajectory and the summary of `outcome`
    /// as JSON to `path`.
    pub fn write_trace(&self, path: &Path, outcome: &Outcome) -> Result<()> {
        let report = outcome.report();
        let failure = outcome.failure();
        let summary = self.summary(outcome);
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
        std::fs::write(path, text).with_context(|| format!("{}", path.display()))
    }

    /// Draws the map's places, the graph, the last planned path and the driven
    /// trajectory of `outcome` (SVG) to `path`.
    pub fn plot(&self, path: &Path, outcome: &Outcome) -> Result<()> {
        let report = outcome.report();
        let info = RunInfo::of(
            self.map.path(),
            &self.places,
            self.name(outcome.goal),
            "",
            None,
            |p| self.world_pose(p.id),
        );
        let planned = report
            .events
            .iter()
            .rev()
            .find_map(|e| match e {
                NavEvent::Planned { path, .. } => Some(path.clone()),
                _ => None,
            })
            .unwrap_or_default();
        let trajectory: Vec<(f64, f64)> = outcome.trajectory.iter().map(|p| (p.x, p.y)).collect();
        draw_run(
            path,
            &info,
            &planned,
            report.reached,
            outcome.world.as_ref(),
            &trajectory,
        )
    }
}

/// The simulated robot's settings for `noise` and `seed`.
pub(crate) fn sim_robot_config(noise: &SimNoise, seed: u64) -> SimRobotConfig {
    let mut config = SimRobotConfig {
        seed,
        compass: Some(CompassNoise {
            bias: 0.0,
            sigma: noise.compass_sigma,
            faults: noise.compass_faults.clone(),
        }),
        ..SimRobotConfig::default()
    };
    if !noise.odometry {
        config.odometry = OdometryNoise::NONE;
    }
    config
}

/// How the robot's camera takes panoramas: a sweep of the camera on the
/// pan-tilt unit, or whole from one frame in a known geometry.
pub(crate) enum Lens {
    /// The pan-tilt unit's address, the camera's, its focal length (pixels).
    Sweep {
        /// The pan-tilt unit.
        ptu: String,
        /// The camera.
        camera: String,
        /// Focal length, pixels.
        focal: f64,
    },
    /// The camera and the geometry of its frames.
    Whole {
        /// The camera.
        camera: String,
        /// Its frames' geometry.
        geometry: ImageGeometry,
    },
}

impl Lens {
    /// The lens of `hw`, checked before anything moves; `geometry` gives the
    /// geometry of a camera that takes whole panoramas.
    pub(crate) fn of(
        hw: &Hardware,
        geometry: impl FnOnce() -> Result<ImageGeometry>,
    ) -> Result<Self> {
        let Some(camera) = hw.camera.clone() else {
            bail!("the robot needs --camera SOURCE (and --ptu DEVICE with --focal PIXELS for a camera on a pan-tilt unit)");
        };
        Ok(match (&hw.ptu, hw.focal) {
            (Some(ptu), Some(focal)) if focal.is_finite() && focal > 0.0 => Lens::Sweep {
                ptu: ptu.clone(),
                camera,
                focal,
            },
            (Some(_), Some(_)) => bail!("--focal must be positive pixels"),
            (Some(_), None) => bail!("a camera on a pan-tilt unit needs --focal PIXELS"),
            (None, Some(_)) => {
                bail!(
                    "--focal is the focal length of the camera on the pan-tilt unit: give --ptu too"
                )
            }
            (None, None) => Lens::Whole {
                camera,
                geometry: geometry()?,
            },
        })
    }
}

/// The `--ptu` of a pan-tilt unit wired to the robot's auxiliary serial
/// port, its bytes carried by P2OS.
pub const PTU_ON_AUX: &str = "aux";

/// The panorama source of the robot's camera through `lens`, the robot
/// turning for the views its pan-tilt unit cannot reach.
pub(crate) async fn robot_source(
    lens: &Lens,
    robot: Arc<P2osRobot>,
    extractor: Extractor,
    strip: Option<StripSpec>,
) -> Result<Box<dyn PanoramaSource>> {
    let open =
        |camera: &str| OpenCvCamera::open(CameraSource::parse(camera), CameraConfig::default());
    Ok(match lens {
        Lens::Sweep { ptu, camera, focal } => {
            let mut cam = open(camera).await?;
            let ptu = if ptu == PTU_ON_AUX {
                Ptu46::over_aux(robot.clone(), PtuConfig::default()).await?
            } else {
                Ptu46::connect(ptu, PtuConfig::default()).await?
            };
            let first = cam.capture().await?;
            let pinhole = Pinhole::new(first.width, first.height, *focal)?;
            Box::new(
                SweepSource::new(
                    Box::new(ptu),
                    Box::new(cam),
                    Some(robot as Arc<dyn MobileBase>),
                    sweep_plan(first.width, *focal),
                    pinhole,
                    extractor,
                )
                .with_strip(strip),
            )
        }
        Lens::Whole { camera, geometry } => {
            let mut cam = open(camera).await?;
            let first = cam.capture().await?;
            let (w, h) = geometry.size();
            if (first.width, first.height) != (w, h) {
                bail!(
                    "the camera gives {}x{} frames; the panoramas are {w}x{h}",
                    first.width,
                    first.height
                );
            }
            Box::new(
                PanoramicCamera::new(Box::new(cam), geometry.clone(), extractor).with_strip(strip),
            )
        }
    })
}

/// The P2OS driver on `address`, sending STOP and CLOSE by itself on Ctrl-C,
/// its sonar on when `sonar`.
pub(crate) async fn connect(address: &str, sonar: bool) -> Result<P2osRobot> {
    Ok(P2osRobot::connect(
        address,
        P2osConfig {
            stop_on_ctrl_c: true,
            sonar,
            ..P2osConfig::default()
        },
    )
    .await?)
}

/// The sweep of a camera `width` pixels wide with focal `focal` on the
/// pan-tilt unit: views a third overlapping, all around.
pub fn sweep_plan(width: u32, focal: f64) -> SweepPlan {
    let fov = 2.0 * (f64::from(width) / 2.0 / focal).atan();
    SweepPlan {
        views: (std::f64::consts::TAU / (fov * 2.0 / 3.0)).ceil() as usize,
        ..SweepPlan::default()
    }
}

/// An observer that records `pose()` after every step, then passes the event
/// (and every view) on to `inner`.
fn recording(
    inner: Observer<'static>,
    pose: impl Fn() -> Pose2 + Send + 'static,
) -> (Arc<Mutex<Vec<Pose2>>>, Observer<'static>) {
    struct Recording<P> {
        inner: Observer<'static>,
        pose: P,
        trajectory: Arc<Mutex<Vec<Pose2>>>,
    }
    impl<P: Fn() -> Pose2 + Send> Watch for Recording<P> {
        fn event(&mut self, e: &NavEvent) {
            if matches!(e, NavEvent::Step { .. }) {
                self.trajectory
                    .lock()
                    .expect("trajectory")
                    .push((self.pose)());
            }
            self.inner.event(e);
        }

        fn view(&mut self, view: &View<'_>) {
            self.inner.view(view);
        }
    }
    let trajectory = Arc::new(Mutex::new(vec![pose()]));
    let observer = Box::new(Recording {
        inner,
        pose,
        trajectory: trajectory.clone(),
    });
    (trajectory, observer)
}

/// The progress line of an event, for people: one per leg, the localisations,
/// the plans, the end; none for a step.
pub fn progress_line(e: &NavEvent) -> Option<String> {
    Some(match e {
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
        NavEvent::Unreachable {
            place,
            blocked_legs,
        } => {
            format!("{place} is blocked at every approach ({blocked_legs} legs to it blocked): not tried again")
        }
        NavEvent::Stopped { reason } => format!("stopped: {reason}"),
        NavEvent::Recovery {
            to,
            strategy,
            driven_m,
            ..
        } => match strategy {
            Recovery::BackOff => {
                format!("recovery on the leg to {to}: the sonar heard no way on, backed off {driven_m:.2} m")
            }
            Recovery::SideStep => {
                format!("recovery on the leg to {to}: the drive was blocked, backed off and stepped aside ({driven_m:.2} m)")
            }
            Recovery::Relocalise => {
                format!("recovery: no place matched, drove {driven_m:.2} m to localise again")
            }
            Recovery::OtherNeighbour => {
                format!("recovery: the new path approaches {to} from another neighbour")
            }
            Recovery::RetryEdges => format!(
                "recovery: every path to {to} crossed a blocked edge; the edges blocked once are tried again"
            ),
            Recovery::GoalInView => {
                format!("recovery: the goal {to} is in view, homing to it directly")
            }
            Recovery::LastMetre => format!(
                "recovery: no signature matched where the homing signal arrived, within the last metre of {to}: arrival taken"
            ),
        },
        NavEvent::Implausible {
            claim,
            place,
            off_m,
            allowed_m,
        } => format!(
            "{}: odometry puts the robot {off_m:.2} m from {place} (at most {allowed_m:.2} m): {}",
            match claim {
                Claim::Arrival => "arrival",
                Claim::Confirmation => "confirmation",
                Claim::Localisation => "localisation",
            },
            match claim {
                Claim::Arrival => "homing on",
                Claim::Confirmation | Claim::Localisation => "not there",
            }
        ),
        NavEvent::HeadingMode {
            mode,
            by_default,
            compass_reads,
        } => format!(
            "heading: {mode}{}",
            match (by_default, compass_reads) {
                (true, true) => " (default: the compass reads)",
                (true, false) => " (default: the compass gives no reading)",
                (false, _) => "",
            }
        ),
        NavEvent::Heading {
            change,
            heading_deg,
            odometry_m,
        } => {
            match change {
                HeadingChange::Lost => {
                    format!("heading: no reading or fix; odometry from {heading_deg:.1} deg")
                }
                HeadingChange::Regained => {
                    format!("heading: fixed again at {heading_deg:.1} deg after {odometry_m:.2} m on odometry")
                }
                HeadingChange::Outlier { off_deg } => {
                    format!("heading: a visual fix {off_deg:.1} deg off the corrected compass, set aside")
                }
                HeadingChange::BiasReset { bias_deg } => {
                    format!("heading: the compass's bias is now {bias_deg:.1} deg")
                }
            }
        }
        NavEvent::Step { .. } => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_specs_parse() {
        assert_eq!("sim".parse(), Ok(RobotSpec::Sim { world: None }));
        assert_eq!(
            "sim:square-room".parse(),
            Ok(RobotSpec::Sim {
                world: Some("square-room".into())
            })
        );
        assert_eq!("sim-p2os:".parse(), Ok(RobotSpec::SimP2os { world: None }));
        assert_eq!(
            "p2os:/dev/ttyS0".parse(),
            Ok(RobotSpec::P2os {
                device: "/dev/ttyS0".into()
            })
        );
        assert_eq!(
            "tcp://127.0.0.1:8101".parse(),
            Ok(RobotSpec::P2os {
                device: "tcp://127.0.0.1:8101".into()
            })
        );
        for bad in ["p2os:", "robot", "simulated"] {
            assert!(bad.parse::<RobotSpec>().unwrap_err().contains("expected"));
        }
    }

    #[test]
    fn a_sweep_overlaps_its_views_by_a_third() {
        // 640 px at focal 320: 90 degrees a view, 60 degrees apart, 6 views.
        assert_eq!(sweep_plan(640, 320.0).views, 6);
    }
}
