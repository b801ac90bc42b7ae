//! A run as a log: every panorama the loop took (PNG, with its features and
//! the matched ones as image annotations), the robot's pose, the driven and
//! planned paths, the place graph and the home vector (3D scene entities),
//! and the loop's events (as `foxglove.Log` lines and as JSON), written to an
//! MCAP file and served live to Foxglove ([`cataglyph_log`]).
//!
//! Frames: everything is in `map`, the frame of the map's poses (on the
//! robot, odometry's frame, as in the navigation plot); `/tf` places the
//! frame `robot` in it (the true pose in simulation, odometry's on the
//! robot). Times are the simulated clock's in simulation (from 0), the wall
//! clock's on the robot.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result};
use cataglyph_core::Pose2;
use cataglyph_log::live::{LiveConfig, LiveServer};
use cataglyph_log::schema::{
    self, ArrowPrimitive, Color, CompressedImage, FrameTransform, ImageAnnotations, Level,
    LinePrimitive, Point2, PointsAnnotation, Pose, PoseInFrame, SceneEntity, SceneUpdate, Schema,
    SpherePrimitive, TextPrimitive, Timestamp, Vector3,
};
use cataglyph_log::{Channel, LogError, McapLog, Message, Recorder, Sink};
use cataglyph_nav::navigator::{View, ViewPurpose, Watch};
use cataglyph_nav::{NavEvent, NavMap, Panorama};
use cataglyph_robot_api::MobileBase;
use cataglyph_sim::{PoseSource, SimRobot};
use serde::{Deserialize, Serialize};

use crate::navigate::progress_line;
use crate::plot::{navigation_svg, NavigationPlot};
use crate::record::RecordEvent;

/// The topics of a run's log.
pub mod topics {
    /// `cataglyph.Run`: the run's description (map, goal, places, graph), first.
    pub const RUN: &str = "/run";
    /// `foxglove.CompressedImage`: each panorama the loop took, PNG.
    pub const PANORAMA: &str = "/panorama";
    /// `foxglove.ImageAnnotations`: its features (yellow), the matched ones
    /// (green).
    pub const FEATURES: &str = "/panorama/features";
    /// `foxglove.FrameTransform`: the frame `robot` in `map`.
    pub const TF: &str = "/tf";
    /// `foxglove.PoseInFrame`: odometry's pose.
    pub const ODOMETRY: &str = "/pose/odometry";
    /// `foxglove.PoseInFrame`: the true pose (simulation only).
    pub const TRUTH: &str = "/pose/truth";
    /// `foxglove.SceneUpdate`: the places and the place graph.
    pub const MAP: &str = "/map";
    /// `foxglove.SceneUpdate`: the driven path and the planned path.
    pub const PATHS: &str = "/paths";
    /// `foxglove.SceneUpdate`: the last homing step's direction.
    pub const HOME_VECTOR: &str = "/home_vector";
    /// `foxglove.SceneUpdate`: where the sonar's echoes may lie after each
    /// step (points across each reading's arc, frame `robot`); only with
    /// the sonar on.
    pub const SONAR: &str = "/sonar";
    /// `foxglove.Log`: a line per event.
    pub const LOG: &str = "/log";
    /// `cataglyph.NavEvent`: each event of the loop as JSON.
    pub const EVENTS: &str = "/events";
}

/// The schema of the `/run` message.
pub const RUN_SCHEMA: Schema = Schema {
    name: "cataglyph.Run",
    json: r#"{"title":"cataglyph.Run","type":"object","properties":{"map":{"type":"string"},"goal":{"type":"string"},"robot":{"type":"string"},"world":{"type":["string","null"]},"places":{"type":"array","items":{"type":"object","properties":{"name":{"type":"string"},"x":{"type":"number"},"y":{"type":"number"}}}},"edges":{"type":"array","items":{"type":"array","items":{"type":"string"}}}}}"#,
};

/// The schema of the `/events` messages: a [`NavEvent`] as JSON, its kind in
/// `event`.
pub const EVENT_SCHEMA: Schema = Schema {
    name: "cataglyph.NavEvent",
    json: r#"{"title":"cataglyph.NavEvent","type":"object","properties":{"event":{"type":"string"}}}"#,
};

/// The default address of `--live`.
pub const DEFAULT_LIVE: &str = "127.0.0.1:8765";

/// What a run is logged to.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LogSpec {
    /// An MCAP file to write.
    pub record: Option<PathBuf>,
    /// An address to serve the Foxglove WebSocket protocol on.
    pub live: Option<String>,
}

impl LogSpec {
    /// Whether anything is logged.
    pub fn is_on(&self) -> bool {
        self.record.is_some() || self.live.is_some()
    }
}

/// A place of [`RunInfo`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlaceInfo {
    /// Its name.
    pub name: String,
    /// Where it is, metres (the true place in simulation).
    pub x: f64,
    /// Where it is, metres.
    pub y: f64,
}

/// The run's description, the log's `/run` message: what `log plot` draws
/// besides the path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The map file's name.
    pub map: String,
    /// The goal place.
    pub goal: String,
    /// The robot (`sim`, `sim-p2os`, the device).
    pub robot: String,
    /// The simulated world (a preset name or a file), if simulated.
    pub world: Option<String>,
    /// The places with a position.
    pub places: Vec<PlaceInfo>,
    /// The place graph's edges, by name.
    pub edges: Vec<(String, String)>,
}

impl RunInfo {
    /// The description of a run to `goal` over `map` (positions by `position`).
    pub fn of(
        map_file: &Path,
        map: &NavMap,
        goal: &str,
        robot: &str,
        world: Option<String>,
        position: impl Fn(&cataglyph_nav::NavPlace) -> Option<Pose2>,
    ) -> Self {
        let places = map
            .places()
            .iter()
            .filter_map(|p| {
                position(p).map(|q| PlaceInfo {
                    name: p.name.clone(),
                    x: q.x,
                    y: q.y,
                })
            })
            .collect();
        let edges = map
            .places()
            .iter()
            .flat_map(|p| {
                map.neighbours(p.id)
                    .into_iter()
                    .filter(move |&q| q > p.id)
                    .filter_map(|q| Some((p.name.clone(), map.place(q)?.name.clone())))
            })
            .collect();
        Self {
            map: map_file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            goal: goal.to_string(),
            robot: robot.to_string(),
            world,
            places,
            edges,
        }
    }
}

/// The run's clock: nanoseconds.
pub type Clock = Arc<dyn Fn() -> u64 + Send + Sync>;

/// The wall clock: nanoseconds since the Unix epoch.
pub fn wall_clock() -> Clock {
    Arc::new(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
    })
}

/// A pose read at the moment.
pub type Probe = Box<dyn Fn() -> Pose2 + Send>;

/// Where the sonar's echoes may lie now, in the robot's frame
/// ([`cataglyph_robot_api::SonarRing::echo_points`]).
pub type SonarProbe = Box<dyn Fn() -> Vec<[f64; 2]> + Send>;

/// The sonar probe of a base that fires a ring.
fn sonar_probe(base: Arc<dyn MobileBase>) -> Option<SonarProbe> {
    let ring = base.sonar_ring()?;
    Some(Box::new(move || ring.echo_points(&base.state().sonar)))
}

/// Where a run's log reads its times and poses.
pub struct Probes {
    /// The clock.
    pub clock: Clock,
    /// Odometry's pose.
    pub odometry: Probe,
    /// The true pose (simulation only).
    pub truth: Option<Probe>,
    /// The sonar's echoes, when the base fires a ring.
    pub sonar: Option<SonarProbe>,
}

impl Probes {
    /// The simulated robot's: its simulated clock, its odometry, its truth.
    pub fn sim(robot: &SimRobot) -> Self {
        let (r, o, t) = (robot.clone(), robot.clone(), robot.clone());
        Self {
            clock: Arc::new(move || nanos(r.now())),
            odometry: Box::new(move || o.state().pose),
            truth: Some(Box::new(move || t.truth())),
            sonar: sonar_probe(Arc::new(robot.clone())),
        }
    }

    /// A base driven against the Pioneer simulator: the simulator's clock
    /// (`now`) and true pose, the base's odometry.
    pub fn pioneer_sim(
        now: impl Fn() -> Duration + Send + Sync + 'static,
        base: Arc<dyn MobileBase>,
        truth: PoseSource,
    ) -> Self {
        Self {
            clock: Arc::new(move || nanos(now())),
            sonar: sonar_probe(base.clone()),
            odometry: Box::new(move || base.state().pose),
            truth: Some(Box::new(move || truth())),
        }
    }

    /// The robot: the wall clock and the base's odometry.
    pub fn robot(base: Arc<dyn MobileBase>) -> Self {
        Self {
            clock: wall_clock(),
            sonar: sonar_probe(base.clone()),
            odometry: Box::new(move || base.state().pose),
            truth: None,
        }
    }
}

/// Nanoseconds of a simulated clock.
fn nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

/// The sinks of a run's log, running: the file and the live server.
pub struct Logging {
    recorder: Arc<Recorder>,
    live: Option<LiveServer>,
    file: Option<PathBuf>,
}

/// What a run's log came to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LogReport {
    /// The MCAP file written.
    pub file: Option<PathBuf>,
    /// Messages written.
    pub messages: u64,
    /// The live server's address, messages sent to its clients and dropped
    /// for slow ones.
    pub live: Option<(String, u64, u64)>,
}

impl Logging {
    /// Opens what `spec` asks for: creates the file, binds the live server
    /// (on the current runtime).
    pub async fn start(spec: &LogSpec) -> Result<Option<Self>> {
        if !spec.is_on() {
            return Ok(None);
        }
        let mut sinks: Vec<Box<dyn Sink>> = Vec::new();
        if let Some(path) = &spec.record {
            sinks.push(Box::new(McapLog::create(path)?));
        }
        let live = match &spec.live {
            Some(addr) => {
                let server = LiveServer::bind(addr, LiveConfig::default()).await?;
                // The address to connect to (a port of 0 picked one).
                eprintln!("foxglove: serving the run on ws://{}", server.local_addr());
                sinks.push(Box::new(server.clone()));
                Some(server)
            }
            None => None,
        };
        Ok(Some(Self {
            recorder: Arc::new(Recorder::start(sinks)),
            live,
            file: spec.record.clone(),
        }))
    }

    /// [`finish`](Self::finish)es the log of a run, when it has one.
    pub async fn finish_if_any(logging: Option<Self>) -> Result<Option<LogReport>> {
        match logging {
            Some(logging) => logging.finish().await.map(Some),
            None => Ok(None),
        }
    }

    /// The live server, when one runs.
    pub fn live(&self) -> Option<&LiveServer> {
        self.live.as_ref()
    }

    /// A watcher of a run that logs here: `info` first, times and poses by
    /// `probes`.
    pub fn watcher(&self, info: RunInfo, probes: Probes) -> RunLog {
        RunLog::new(self.recorder.clone(), Some(info), probes)
    }

    /// A watcher of a recording (`map record`) that logs here: feed it
    /// with [`RunLog::recording`].
    pub fn recording_watcher(&self, probes: Probes) -> RunLog {
        RunLog::new(self.recorder.clone(), None, probes)
    }

    /// Writes what is left, ends the file (its summary) and shuts the live
    /// server down: its viewers are sent what was published (within about a
    /// second each) before their connections close. Every watcher must be
    /// gone (the run over).
    pub async fn finish(self) -> Result<LogReport> {
        let recorder = Arc::try_unwrap(self.recorder)
            .map_err(|_| anyhow::anyhow!("the run's log is still being written to"))?;
        let stats = recorder.finish().context("writing the run's log")?;
        let live = match self.live {
            Some(l) => {
                let (addr, handle) = (l.local_addr().to_string(), l.clone());
                l.shutdown().await;
                Some((addr, handle.sent(), handle.dropped()))
            }
            None => None,
        };
        Ok(LogReport {
            file: self.file,
            messages: stats.messages,
            live,
        })
    }
}

impl std::fmt::Display for LogReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if let Some(p) = &self.file {
            parts.push(format!(
                "{} messages logged to {}",
                self.messages,
                p.display()
            ));
        }
        if let Some((addr, sent, dropped)) = &self.live {
            parts.push(format!(
                "live on ws://{addr}: {sent} messages sent, {dropped} dropped for slow viewers"
            ));
        }
        f.write_str(&parts.join("; "))
    }
}

/// The channels of a run's log.
struct Channels {
    run: Arc<Channel>,
    panorama: Arc<Channel>,
    features: Arc<Channel>,
    tf: Arc<Channel>,
    odometry: Arc<Channel>,
    truth: Arc<Channel>,
    map: Arc<Channel>,
    paths: Arc<Channel>,
    home: Arc<Channel>,
    sonar: Arc<Channel>,
    log: Arc<Channel>,
    events: Arc<Channel>,
}

impl Channels {
    fn new() -> Self {
        Self {
            run: Channel::new(topics::RUN, RUN_SCHEMA),
            panorama: Channel::new(topics::PANORAMA, schema::COMPRESSED_IMAGE),
            features: Channel::new(topics::FEATURES, schema::IMAGE_ANNOTATIONS),
            tf: Channel::new(topics::TF, schema::FRAME_TRANSFORM),
            odometry: Channel::new(topics::ODOMETRY, schema::POSE_IN_FRAME),
            truth: Channel::new(topics::TRUTH, schema::POSE_IN_FRAME),
            map: Channel::new(topics::MAP, schema::SCENE_UPDATE),
            paths: Channel::new(topics::PATHS, schema::SCENE_UPDATE),
            home: Channel::new(topics::HOME_VECTOR, schema::SCENE_UPDATE),
            sonar: Channel::new(topics::SONAR, schema::SCENE_UPDATE),
            log: Channel::new(topics::LOG, schema::LOG),
            events: Channel::new(topics::EVENTS, EVENT_SCHEMA),
        }
    }
}

/// The frame of the map's poses.
const MAP_FRAME: &str = "map";
/// The frame of the camera's panoramas.
const PANORAMA_FRAME: &str = "panorama";
/// The robot's frame (its pose in the map's on `/tf`).
const ROBOT_FRAME: &str = "robot";

const GREY: Color = Color::rgb(0.6, 0.6, 0.6);
const BLUE: Color = Color::rgb(0.2, 0.4, 1.0);
const RED: Color = Color::rgb(0.9, 0.2, 0.2);
const GREEN: Color = Color::rgb(0.1, 0.85, 0.2);
const YELLOW: Color = Color::rgb(1.0, 0.85, 0.1);

/// Watches a run and hands what it sees to the log's recorder: nothing
/// here waits on the file or a viewer (images are encoded on the
/// recorder's thread).
pub struct RunLog {
    recorder: Arc<Recorder>,
    channels: Channels,
    clock: Clock,
    odometry: Probe,
    truth: Option<Probe>,
    sonar: Option<SonarProbe>,
    places: HashMap<String, (f64, f64)>,
    driven: Vec<Vector3>,
    odometry_path: Vec<Vector3>,
    /// The robot's pose at the last step's panorama (the home vector's foot).
    at_view: Option<Pose2>,
}

impl RunLog {
    fn new(
        recorder: Arc<Recorder>,
        info: Option<RunInfo>,
        Probes {
            clock,
            odometry,
            truth,
            sonar,
        }: Probes,
    ) -> Self {
        let mut log = Self {
            recorder,
            channels: Channels::new(),
            clock,
            odometry,
            truth,
            sonar,
            places: info
                .iter()
                .flat_map(|i| &i.places)
                .map(|p| (p.name.clone(), (p.x, p.y)))
                .collect(),
            driven: Vec::new(),
            odometry_path: Vec::new(),
            at_view: None,
        };
        let t = (log.clock)();
        if let Some(info) = &info {
            log.json(&log.channels.run, t, info);
            log.map_scene(t, info);
        }
        log.poses(t);
        log
    }

    /// An event of a recording: the poses, the event (JSON and a line) and,
    /// for a place, its panorama (read from the data set's file on the
    /// recorder's thread).
    pub fn recording(&mut self, event: &RecordEvent) {
        let t = (self.clock)();
        self.poses(t);
        self.json(&self.channels.events, t, event);
        self.json(
            &self.channels.log,
            t,
            &schema::Log::new(t, Level::Info, "record", event.to_string()),
        );
        if let RecordEvent::Place { image, .. } = event {
            let (file, channel) = (image.clone(), self.channels.panorama.clone());
            self.recorder
                .send(cataglyph_log::Payload::Later(Box::new(move || {
                    let png = std::fs::read(&file).map_err(|source| LogError::Io {
                        path: file.clone(),
                        source,
                    })?;
                    image_message(&channel, t, Encoded::Png(png))
                })));
            self.recorder.flush();
        }
    }

    fn json(&self, channel: &Arc<Channel>, time: u64, value: &impl Serialize) {
        match serde_json::to_vec(value) {
            Ok(data) => self.recorder.send(Message {
                channel: channel.clone(),
                time,
                data: data.into(),
            }),
            Err(e) => tracing::warn!(topic = %channel.topic, error = %e, "not logged"),
        }
    }

    /// The pose the scene shows: the truth when known, else odometry's.
    fn pose(&self) -> Pose2 {
        self.truth
            .as_ref()
            .map_or_else(|| (self.odometry)(), |t| t())
    }

    /// The poses now, and the driven path through them.
    fn poses(&mut self, t: u64) {
        let odometry = (self.odometry)();
        let truth = self.truth.as_ref().map(|f| f());
        let stamp = Timestamp::from_nanos(t);
        let in_map = |p: Pose2| PoseInFrame {
            timestamp: stamp,
            frame_id: MAP_FRAME.into(),
            pose: Pose::planar(p.x, p.y, p.heading),
        };
        self.json(&self.channels.odometry, t, &in_map(odometry));
        if let Some(p) = truth {
            self.json(&self.channels.truth, t, &in_map(p));
        }
        let shown = truth.unwrap_or(odometry);
        self.json(
            &self.channels.tf,
            t,
            &FrameTransform {
                timestamp: stamp,
                parent_frame_id: MAP_FRAME.into(),
                child_frame_id: ROBOT_FRAME.into(),
                translation: Vector3 {
                    x: shown.x,
                    y: shown.y,
                    z: 0.0,
                },
                rotation: schema::Quaternion::yaw(shown.heading),
            },
        );
        let point = |p: Pose2| Vector3 {
            x: p.x,
            y: p.y,
            z: 0.0,
        };
        let moved = |path: &[Vector3], p: Vector3| {
            path.last()
                .is_none_or(|q| (q.x - p.x).hypot(q.y - p.y) > 1e-3)
        };
        if moved(&self.driven, point(shown)) {
            self.driven.push(point(shown));
        }
        let mut entities = vec![line(
            t,
            "driven",
            self.driven.clone(),
            RED,
            0.03,
            &format!(
                "driven ({})",
                if truth.is_some() { "truth" } else { "odometry" }
            ),
        )];
        if truth.is_some() {
            if moved(&self.odometry_path, point(odometry)) {
                self.odometry_path.push(point(odometry));
            }
            entities.push(line(
                t,
                "odometry",
                self.odometry_path.clone(),
                GREY,
                0.015,
                "driven (odometry)",
            ));
        }
        self.json(
            &self.channels.paths,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
        );
    }

    /// The places (spheres, named) and the graph (lines).
    fn map_scene(&self, t: u64, info: &RunInfo) {
        let mut places = SceneEntity::new(t, MAP_FRAME, "places");
        for p in &info.places {
            let goal = p.name == info.goal;
            places.spheres.push(SpherePrimitive {
                pose: Pose::planar(p.x, p.y, 0.0),
                size: Vector3 {
                    x: 0.12,
                    y: 0.12,
                    z: 0.12,
                },
                color: if goal { GREEN } else { BLUE },
            });
            places.texts.push(TextPrimitive {
                pose: Pose::planar(p.x, p.y + 0.12, 0.0),
                billboard: true,
                font_size: 12.0,
                scale_invariant: true,
                color: Color::rgb(0.9, 0.9, 0.9),
                text: p.name.clone(),
            });
        }
        let mut points = Vec::new();
        for (a, b) in &info.edges {
            if let (Some(&(ax, ay)), Some(&(bx, by))) = (self.places.get(a), self.places.get(b)) {
                points.push(Vector3 {
                    x: ax,
                    y: ay,
                    z: 0.0,
                });
                points.push(Vector3 {
                    x: bx,
                    y: by,
                    z: 0.0,
                });
            }
        }
        let mut graph = line(t, "graph", points, GREY, 0.01, "place graph");
        graph.lines[0].kind = schema::LINE_LIST;
        self.json(
            &self.channels.map,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![places, graph],
            },
        );
    }

    fn planned(&self, t: u64, path: &[String]) {
        let points = path
            .iter()
            .filter_map(|n| self.places.get(n))
            .map(|&(x, y)| Vector3 { x, y, z: 0.02 })
            .collect();
        self.json(
            &self.channels.paths,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![line(t, "planned", points, BLUE, 0.04, "planned path")],
            },
        );
    }

    fn home_vector(&self, t: u64, at: Pose2, direction_deg: f64, length: f64) {
        let mut e = SceneEntity::new(t, MAP_FRAME, "home_vector");
        let length = length.clamp(0.1, 1.0);
        e.arrows.push(ArrowPrimitive {
            pose: Pose::planar(at.x, at.y, direction_deg.to_radians()),
            shaft_length: length,
            shaft_diameter: 0.03,
            head_length: 0.1,
            head_diameter: 0.08,
            color: YELLOW,
        });
        self.json(
            &self.channels.home,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![e],
            },
        );
    }

    /// Where the sonar's echoes may lie now, round the robot.
    fn echoes(&self, t: u64) {
        let Some(probe) = &self.sonar else {
            return;
        };
        let mut e = SceneEntity::new(t, ROBOT_FRAME, "sonar");
        e.spheres = probe()
            .into_iter()
            .map(|[x, y]| SpherePrimitive {
                pose: Pose::planar(x, y, 0.0),
                size: Vector3 {
                    x: 0.04,
                    y: 0.04,
                    z: 0.04,
                },
                color: RED,
            })
            .collect();
        self.json(
            &self.channels.sonar,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities: vec![e],
            },
        );
    }

    /// The panorama (encoded on the recorder's thread) and its features.
    fn panorama(&self, t: u64, panorama: &Arc<Panorama>, view: &View<'_>) {
        let stamp = Timestamp::from_nanos(t);
        let pano = panorama.clone();
        let channel = self.channels.panorama.clone();
        self.recorder
            .send(cataglyph_log::Payload::Later(Box::new(move || {
                image_message(&channel, t, Encoded::Gray(&pano.image))
            })));
        let pixels = |bearings: &mut dyn Iterator<Item = &cataglyph_core::Bearing>| {
            bearings
                .filter_map(|b| panorama.pixel(b))
                .map(|(x, y)| Point2 { x, y })
                .collect::<Vec<_>>()
        };
        let all = pixels(&mut view.observation.features.iter().map(|f| &f.bearing));
        let matched = pixels(&mut view.matched.iter().map(|m| &m.query));
        let points = |points: Vec<Point2>, color: Color, size: f64| PointsAnnotation {
            timestamp: stamp,
            kind: schema::POINTS,
            points,
            outline_color: color,
            outline_colors: Vec::new(),
            fill_color: color,
            thickness: size,
        };
        let what = match view.purpose {
            ViewPurpose::Localise => "localising".to_string(),
            ViewPurpose::Step { leg, to } => format!("leg {leg} to {to}"),
            ViewPurpose::Confirm { to } => format!("confirming {to}"),
        };
        let text = format!(
            "{what}: {} features, {} {} with {}",
            view.observation.features.len(),
            view.matched.len(),
            if view.verified { "verified" } else { "matched" },
            view.place.unwrap_or("no place")
        );
        self.json(
            &self.channels.features,
            t,
            &ImageAnnotations {
                circles: Vec::new(),
                points: vec![points(all, YELLOW, 3.0), points(matched, GREEN, 6.0)],
                texts: vec![schema::TextAnnotation {
                    timestamp: stamp,
                    position: Point2 { x: 8.0, y: 20.0 },
                    text,
                    font_size: 16.0,
                    text_color: Color::rgb(1.0, 1.0, 1.0),
                    background_color: Color {
                        r: 0.0,
                        g: 0.0,
                        b: 0.0,
                        a: 0.6,
                    },
                }],
            },
        );
    }
}

/// A scene entity of one line through `points`.
fn line(
    t: u64,
    id: &str,
    points: Vec<Vector3>,
    color: Color,
    thickness: f64,
    label: &str,
) -> SceneEntity {
    let mut e = SceneEntity::new(t, MAP_FRAME, id);
    e.metadata.push(schema::KeyValuePair {
        key: "what".into(),
        value: label.into(),
    });
    e.lines.push(LinePrimitive {
        kind: schema::LINE_STRIP,
        pose: Pose::planar(0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    e
}

/// An image for a `foxglove.CompressedImage`.
enum Encoded<'a> {
    /// To encode as PNG.
    Gray(&'a cataglyph_core::Gray),
    /// PNG already.
    Png(Vec<u8>),
}

/// The `foxglove.CompressedImage` message of `image`, PNG.
fn image_message(channel: &Arc<Channel>, t: u64, image: Encoded<'_>) -> Result<Message, LogError> {
    let encode = |message: String| LogError::Encode {
        topic: channel.topic.clone(),
        message,
    };
    let png = match image {
        Encoded::Png(png) => png,
        Encoded::Gray(gray) => {
            let mut png = Vec::new();
            cataglyph_render::encode_png(gray, &mut png).map_err(|e| encode(e.to_string()))?;
            png
        }
    };
    let data = serde_json::to_vec(&CompressedImage {
        timestamp: Timestamp::from_nanos(t),
        frame_id: PANORAMA_FRAME.into(),
        data: png,
        format: "png".into(),
    })
    .map_err(|e| encode(e.to_string()))?;
    Ok(Message {
        channel: channel.clone(),
        time: t,
        data: data.into(),
    })
}

impl Watch for RunLog {
    fn event(&mut self, event: &NavEvent) {
        let t = (self.clock)();
        self.poses(t);
        self.json(&self.channels.events, t, event);
        let (level, line) = match event {
            NavEvent::Stopped { reason } => (Level::Error, format!("stopped: {reason}")),
            NavEvent::Leg(l) if l.failure.is_some() => {
                (Level::Warning, progress_line(event).unwrap_or_default())
            }
            NavEvent::Step {
                leg,
                to,
                step,
                signal,
                direction_deg,
                driven_m,
                features,
                ..
            } => (
                Level::Debug,
                format!(
                    "leg {leg} to {to}, step {step} ({signal}): {direction_deg:.1} deg, {driven_m:.2} m, {features} features"
                ),
            ),
            _ => (Level::Info, progress_line(event).unwrap_or_default()),
        };
        self.json(
            &self.channels.log,
            t,
            &schema::Log::new(t, level, "navigate", line),
        );
        match event {
            NavEvent::Planned { path, .. } => self.planned(t, path),
            NavEvent::Step {
                direction_deg,
                driven_m,
                ..
            } => {
                let at = self.at_view.unwrap_or_else(|| self.pose());
                self.home_vector(t, at, *direction_deg, *driven_m);
                self.echoes(t);
            }
            _ => {}
        }
        if matches!(
            event,
            NavEvent::Leg(_) | NavEvent::Reached { .. } | NavEvent::Stopped { .. }
        ) {
            self.recorder.flush();
        }
    }

    fn view(&mut self, view: &View<'_>) {
        let t = (self.clock)();
        self.poses(t);
        if matches!(view.purpose, ViewPurpose::Step { .. }) {
            self.at_view = Some(self.pose());
        }
        if let Some(p) = &view.observation.panorama {
            self.panorama(t, p, view);
        }
    }
}

/// A run read back from its log: what `log plot` draws.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedRun {
    /// The run's description.
    pub info: RunInfo,
    /// The events, in order.
    pub events: Vec<serde_json::Value>,
    /// The driven path: the true poses when logged, else odometry's.
    pub trajectory: Vec<(f64, f64)>,
    /// Whether `trajectory` is the truth.
    pub true_path: bool,
    /// Panoramas logged.
    pub panoramas: usize,
    /// What the reader said (a file cut short).
    pub note: Option<String>,
}

impl LoggedRun {
    /// Reads the run logged in `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let mut info = None;
        let mut events = Vec::new();
        let (mut truth, mut odometry) = (Vec::new(), Vec::new());
        let mut panoramas = 0;
        let mut bad = None;
        let log_info = cataglyph_log::read::for_each_message(path, |m| {
            let parse = |bad: &mut Option<String>| -> Option<serde_json::Value> {
                match serde_json::from_slice(&m.data) {
                    Ok(v) => Some(v),
                    Err(e) => {
                        bad.get_or_insert_with(|| format!("{} at {} ns: {e}", m.topic, m.time));
                        None
                    }
                }
            };
            match m.topic.as_str() {
                topics::RUN => {
                    if let Some(v) = parse(&mut bad) {
                        match serde_json::from_value::<RunInfo>(v) {
                            Ok(i) => info = Some(i),
                            Err(e) => {
                                bad.get_or_insert_with(|| format!("{}: {e}", topics::RUN));
                            }
                        }
                    }
                }
                topics::EVENTS => events.extend(parse(&mut bad)),
                topics::TRUTH | topics::ODOMETRY => {
                    if let Some(p) =
                        parse(&mut bad).and_then(|v| serde_json::from_value::<PoseInFrame>(v).ok())
                    {
                        let xy = (p.pose.position.x, p.pose.position.y);
                        let path = if m.topic == topics::TRUTH {
                            &mut truth
                        } else {
                            &mut odometry
                        };
                        if path.last() != Some(&xy) {
                            path.push(xy);
                        }
                    }
                }
                topics::PANORAMA => panoramas += 1,
                _ => {}
            }
        })?;
        if let Some(b) = bad {
            anyhow::bail!(
                "{}: a message is not what its channel says: {b}",
                path.display()
            );
        }
        let Some(info) = info else {
            anyhow::bail!(
                "{}: no {} message: not the log of a navigation run (a recording's, or another program's); `log info` and `log panorama` read any",
                path.display(),
                topics::RUN
            );
        };
        let true_path = !truth.is_empty();
        Ok(Self {
            info,
            events,
            trajectory: if true_path { truth } else { odometry },
            true_path,
            panoramas,
            note: log_info.note,
        })
    }

    /// The last planned path, by place name.
    pub fn planned(&self) -> Vec<String> {
        self.events
            .iter()
            .rev()
            .find(|e| e["event"] == "planned")
            .and_then(|e| serde_json::from_value(e["path"].clone()).ok())
            .unwrap_or_default()
    }

    /// Whether the goal was reached (a `reached` event).
    pub fn reached(&self) -> bool {
        self.events.iter().any(|e| e["event"] == "reached")
    }
}

/// Draws a run to an SVG file: the places and graph of `info`, the planned
/// path (names), the goal, the driven `trajectory` and, when known, the
/// world.
pub fn draw_run(
    path: &Path,
    info: &RunInfo,
    planned: &[String],
    reached: bool,
    world: Option<&cataglyph_render::World>,
    trajectory: &[(f64, f64)],
) -> Result<()> {
    let places: Vec<(String, f64, f64)> = info
        .places
        .iter()
        .map(|p| (p.name.clone(), p.x, p.y))
        .collect();
    let index = |name: &str| places.iter().position(|p| p.0 == name);
    let data = NavigationPlot {
        title: format!(
            "navigation to {}: {}",
            info.goal,
            if reached { "reached" } else { "not reached" }
        ),
        world,
        places: &places,
        edges: info
            .edges
            .iter()
            .filter_map(|(a, b)| Some((index(a)?, index(b)?)))
            .collect(),
        path: planned.iter().filter_map(|n| index(n)).collect(),
        goal: index(&info.goal),
        trajectory: trajectory.to_vec(),
    };
    navigation_svg(path, &data)?;
    Ok(())
}

/// The `index`th panorama of the log at `path` (the last one when `None`)
/// with its annotations drawn as Foxglove's image panel draws them: each
/// feature a dot, the matched ones larger and green. With the number of
/// panoramas in the log.
pub fn annotated_panorama(path: &Path, index: Option<usize>) -> Result<(image::RgbImage, usize)> {
    // Only the chosen panorama is kept (the last one seen, without an
    // index): a log holds hundreds of them.
    let mut count = 0;
    let mut chosen: Option<(u64, Vec<u8>)> = None;
    let mut notes: HashMap<u64, Vec<u8>> = HashMap::new();
    cataglyph_log::read::for_each_message(path, |m| match m.topic.as_str() {
        topics::PANORAMA => {
            if index.is_none_or(|i| i == count) {
                chosen = Some((m.time, m.data.clone()));
            }
            count += 1;
        }
        topics::FEATURES => {
            notes.insert(m.time, m.data.clone());
        }
        _ => {}
    })?;
    let chosen = match (chosen, index) {
        (Some(c), _) => c,
        (None, Some(i)) => {
            anyhow::bail!("{}: no panorama {i}; the log has {count}", path.display())
        }
        (None, None) => anyhow::bail!("{}: the log has no panorama", path.display()),
    };
    let message: CompressedImage = serde_json::from_slice(&chosen.1)
        .with_context(|| format!("{}: a {} message", path.display(), topics::PANORAMA))?;
    let mut picture = image::load_from_memory(&message.data)
        .with_context(|| format!("{}: the panorama's {}", path.display(), message.format))?
        .to_rgb8();
    if let Some(data) = notes.get(&chosen.0) {
        let annotations: ImageAnnotations = serde_json::from_slice(data)
            .with_context(|| format!("{}: a {} message", path.display(), topics::FEATURES))?;
        for set in &annotations.points {
            let c = set.outline_color;
            let rgb = image::Rgb([c.r, c.g, c.b].map(|v| (v.clamp(0.0, 1.0) * 255.0) as u8));
            for p in &set.points {
                dot(&mut picture, p.x, p.y, set.thickness / 2.0, rgb);
            }
        }
    }
    Ok((picture, count))
}

/// A filled disc of `radius` pixels at `(x, y)`.
fn dot(img: &mut image::RgbImage, x: f64, y: f64, radius: f64, colour: image::Rgb<u8>) {
    let r = radius.max(1.0);
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let (x0, x1) = ((x - r).floor().max(0.0), (x + r).ceil().min(w - 1.0));
    let (y0, y1) = ((y - r).floor().max(0.0), (y + r).ceil().min(h - 1.0));
    if x0 > x1 || y0 > y1 {
        return;
    }
    for py in y0 as u32..=y1 as u32 {
        for px in x0 as u32..=x1 as u32 {
            if (f64::from(px) - x).hypot(f64::from(py) - y) <= r {
                img.put_pixel(px, py, colour);
            }
        }
    }
}
