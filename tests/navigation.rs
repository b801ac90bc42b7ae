//! The navigation loop end to end on the bundled robot-lab map: the simulated
//! Pioneer in the rendered lab, ten seeded start/goal pairs; the same loop
//! through the P2OS driver and the Pioneer simulator over a pseudo-terminal;
//! and a robot that cannot see or starts off the map, which must stop. Behind
//! `--ignored`, every homing signal on ten pairs in each of the robot lab,
//! the square room and the corridor.
//!
//! The figures of docs/evaluation.md come from `make eval-navigation`
//! (`cargo test --release --test navigation -- --ignored --nocapture
//! --test-threads 1`).

use std::path::PathBuf;
use std::sync::Arc;

use cataglyph_app::nav_eval::{NavEvalOptions, NavEvalRow, Site};
use cataglyph_app::navigate::{Job, Session, SimNoise};
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Gray, PlaceId, Pose2};
use cataglyph_localize::{GeometryModel, RecognizerConfig};
use cataglyph_nav::navigator::HeadingChange;
use cataglyph_nav::{
    ArrivalRule, HeadingMode, HeadingSource, HomingSignal, LostReason, NavConfig, NavError,
    NavEvent, NavFailure, NavReport, Observation, OdometryGate, PanoramaSource, PanoramicCamera,
    Recoveries, Recovery,
};
use cataglyph_render::world::{Block, Surface};
use cataglyph_render::{Scene, World};
use cataglyph_robot::sim_link::spawn_pty;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot::{P2osConfig, P2osRobot};
use cataglyph_sim::{
    PanoramaCameraConfig, PoseSource, SimPanoramaCamera, SimRobot, SimRobotConfig,
};

mod common;

/// A map with the world it was rendered in (the map says which), opened as
/// `cataglyph navigate` opens it.
struct Lab {
    session: Session,
    world: World,
    scene: Arc<Scene>,
}

/// The map at `path`, in its world.
fn site(path: &std::path::Path) -> Lab {
    let session = Session::open(path).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
    let (world, dir) = session.sim_world(None).unwrap();
    let scene = Arc::new(cataglyph_app::world::scene_of(&world, dir.as_deref()).unwrap());
    Lab {
        session,
        world,
        scene,
    }
}

/// `lab` with its map verified by the eight-point model: the loop as the
/// measurements of issues 14 and 15 ran it (on 2026-12-22, before the
/// navigation's default became the flat-world model, `Session::recognition`),
/// so that their tests go on asserting what they measured.
fn eight_point(lab: Lab) -> Lab {
    let recognition = RecognizerConfig {
        model: GeometryModel::EightPoint,
        ..Session::recognition()
    };
    let session = Session::open_with(lab.session.map.path(), recognition).unwrap();
    Lab { session, ..lab }
}

/// The bundled map of the robot lab.
fn lab() -> Lab {
    let lab = site(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/robot-lab.sqlite"));
    assert_eq!(lab.world.name, "robot-lab");
    lab
}

/// The bundled map of the square room.
fn square_room() -> Lab {
    let room = site(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/square-room.sqlite"));
    assert_eq!(room.world.name, "square-room");
    room
}

/// A map of the corridor, rendered and built as `scripts/evaluation.sh`
/// renders its grid (2 x 30 places 0.6 m apart), with `map build`'s defaults.
fn corridor() -> Lab {
    let dir = common::temp("navigation-corridor");
    let grid = dir.join("grid");
    let mut args = vec!["render", "grid", "--world", "corridor"];
    args.extend(common::paper_grid("corridor"));
    args.extend(["--out", grid.to_str().unwrap()]);
    common::ok(&common::cataglyph(&args));
    let map = dir.join("corridor.sqlite");
    common::ok(&common::map_build(&grid, &map, &["--edges", "grid"]));
    let corridor = site(&map);
    assert_eq!(corridor.world.name, "corridor");
    corridor
}

impl Lab {
    /// The simulated panoramic camera of the map's geometry on `truth`, as
    /// `cataglyph navigate` sets it up.
    fn camera(&self, truth: PoseSource) -> PanoramicCamera {
        assert_eq!(
            PanoramaCameraConfig::default().geometry().ok(),
            self.session.camera.geometry,
            "the map's panoramas are the simulated camera's"
        );
        self.session
            .sim_camera_in(self.scene.clone(), truth)
            .unwrap()
    }

    fn pose(&self, name: &str) -> Pose2 {
        self.session.places.place_named(name).unwrap().pose.unwrap()
    }
}

use common::runtime;

/// The loop with `config` on the simulated robot and a camera.
fn navigate(
    lab: &Lab,
    config: NavConfig,
    robot: &SimRobot,
    camera: &mut PanoramicCamera,
    goal: PlaceId,
) -> Result<NavReport, NavFailure> {
    let job = Job {
        config,
        ..Job::new(goal)
    };
    runtime().block_on(lab.session.drive(&job, robot, camera, None))
}

/// One simulated navigation; the report (or the failure's) and the robot.
fn simulate(
    lab: &Lab,
    start: Pose2,
    goal: PlaceId,
    config: NavConfig,
    seed: u64,
) -> (Result<NavReport, NavError>, NavReport, SimRobot) {
    simulate_with(lab, start, goal, config, SimNoise::default(), seed)
}

/// [`simulate`] on a robot that drives blind: no sonar, only a contact
/// stops a drive.
fn simulate_blind(
    lab: &Lab,
    start: Pose2,
    goal: PlaceId,
    config: NavConfig,
    seed: u64,
) -> (Result<NavReport, NavError>, NavReport, SimRobot) {
    let job = Job {
        sonar: false,
        ..sim_job(start, goal, config, SimNoise::default(), seed)
    };
    run_job(lab, &job)
}

/// [`simulate`] with the simulated robot's noise and compass faults.
fn simulate_with(
    lab: &Lab,
    start: Pose2,
    goal: PlaceId,
    config: NavConfig,
    noise: SimNoise,
    seed: u64,
) -> (Result<NavReport, NavError>, NavReport, SimRobot) {
    run_job(lab, &sim_job(start, goal, config, noise, seed))
}

/// The simulated robot as `cataglyph navigate` makes it: the default
/// odometry and compass noise (with `noise`'s faults), seeded, from
/// `start` to `goal` with `config`.
fn sim_job(start: Pose2, goal: PlaceId, config: NavConfig, noise: SimNoise, seed: u64) -> Job {
    Job {
        config,
        start: Some(start),
        noise,
        seed,
        ..Job::new(goal)
    }
}

impl Lab {
    /// The map in its world, as the navigation benchmark runs it.
    fn site(&self) -> Site<'_> {
        Site {
            session: &self.session,
            world: self.world.clone(),
            scene: self.scene.clone(),
        }
    }
}

/// The seed of the pairs of every navigation measurement here.
const PAIRS: u64 = 2026;

/// `n` seeded pairs of the navigation benchmark ([`Site::pairs`]): start
/// near a random place (within 0.15 m, any heading, where the robot can
/// stand), goal at least four edges away.
fn pairs(lab: &Lab, n: usize) -> Vec<(Pose2, PlaceId, PlaceId)> {
    lab.site().pairs(n, PAIRS).unwrap()
}

/// Ten seeded navigations in `lab` with `signal`, as the homing signals were
/// measured (docs/evaluation.md): the loop without recovery, on a robot
/// without sonar; the goals reached within 0.3 m.
fn evaluate(lab: &Lab, signal: HomingSignal) -> usize {
    evaluate_with(
        lab,
        &signal.to_string(),
        measured(signal),
        &SimNoise::default(),
    )
}

/// The loop as the homing signals and the heading sources were measured:
/// `signal`, nothing tried to recover (the blind robot of
/// [`evaluate_with`]).
fn measured(signal: HomingSignal) -> NavConfig {
    NavConfig {
        signal,
        recovery: Recoveries::none(),
        ..NavConfig::default()
    }
}

/// Ten seeded navigations of the navigation benchmark
/// ([`Site::evaluate`]) in `lab` with `config` on a robot with `noise`
/// and without sonar (`label` names them in the output): the goals reached
/// within 0.3 m.
fn evaluate_with(lab: &Lab, label: &str, config: NavConfig, noise: &SimNoise) -> usize {
    let options = NavEvalOptions {
        runs: 10,
        seed: PAIRS,
        config,
        noise: noise.clone(),
        sonar: false,
        ..NavEvalOptions::default()
    };
    let (runs, row) = lab
        .site()
        .evaluate(&options, |r| println!("{} {label} {r}", lab.world.name))
        .unwrap();
    let steps: u32 = runs.iter().map(|r| r.steps).sum();
    let legs: usize = runs.iter().map(|r| r.legs).sum();
    let max_ratio = runs.iter().map(|r| r.path_ratio).fold(0.0, f64::max);
    println!(
        "{} {label}: {}/10 within 0.3 m; path length ratio (driven / shortest path of the graph) median {:.2}, max {max_ratio:.2}; {:.1} steps per leg; misses by cause {:?}",
        lab.world.name,
        row.reached,
        row.median_path_ratio,
        f64::from(steps) / legs.max(1) as f64,
        row.failures_by_cause
    );
    row.reached
}

/// The navigation test: the ten pairs with the loop's and the robot's
/// defaults (the sonar, the recoveries).
#[test]
fn ten_random_navigations_in_the_robot_lab() {
    let options = NavEvalOptions {
        runs: 10,
        seed: PAIRS,
        ..NavEvalOptions::default()
    };
    let row = benchmark(&lab(), options, "default");
    assert!(row.reached >= 9, "{row:?}");
    assert_eq!(row.contacts, 0, "{row:?}");
}

/// Every signal on the ten pairs of one world: the matched ALV must reach
/// every goal (issue 14's target); the plain ALV, the stable ALV and scale
/// space are measured, and none may beat the matched ALV. The stable ALV
/// must reach at least `stable_at_least` goals (what it reached on
/// 2026-12-22, docs/evaluation.md; the target, 8, is not met).
fn every_signal(lab: &Lab, stable_at_least: usize) {
    let matched = evaluate(lab, HomingSignal::AlvMatched);
    let scale = evaluate(lab, HomingSignal::Scale);
    let plain = evaluate(lab, HomingSignal::Alv);
    let stable = evaluate(lab, HomingSignal::AlvStable);
    println!(
        "{}: alv-matched {matched}/10, scale {scale}/10, alv {plain}/10, alv-stable {stable}/10",
        lab.world.name
    );
    assert_eq!(matched, 10, "the matched ALV reached {matched} of 10 goals");
    assert!(scale <= matched && plain <= matched && stable <= matched);
    assert!(
        stable >= stable_at_least,
        "the stable ALV reached {stable} of 10, {stable_at_least} before"
    );
}

/// The homing signals in the robot lab (docs/evaluation.md).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 15 minutes); make eval-navigation"]
fn every_signal_in_the_robot_lab() {
    every_signal(&eight_point(lab()), 6);
}

/// The homing signals in the square room (docs/evaluation.md).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 15 minutes); make eval-navigation"]
fn every_signal_in_the_square_room() {
    every_signal(&eight_point(square_room()), 8);
}

/// The homing signals in the corridor (docs/evaluation.md).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 15 minutes); make eval-navigation"]
fn every_signal_in_the_corridor() {
    every_signal(&eight_point(corridor()), 0);
}

/// A robot with the compass faults `faults`.
fn faulty(faults: &str) -> SimNoise {
    SimNoise {
        compass_faults: faults.parse().unwrap(),
        ..SimNoise::default()
    }
}

/// Issue 15: a robot without a compass navigates by the visual heading
/// (the default when the compass gives nothing): every goal with the default
/// signal, nine of ten with the matched ALV aligned by it; the plain ALV is
/// measured.
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 10 minutes); make eval-navigation"]
fn without_a_compass_in_the_robot_lab() {
    let lab = eight_point(lab());
    let none = faulty("absent");
    let run = |signal: HomingSignal| {
        evaluate_with(
            &lab,
            &format!("{signal} no-compass"),
            measured(signal),
            &none,
        )
    };
    let essential = run(HomingSignal::Essential);
    let matched = run(HomingSignal::AlvMatched);
    let plain = run(HomingSignal::Alv);
    println!(
        "no compass, visual heading: essential {essential}/10, alv-matched {matched}/10, alv {plain}/10"
    );
    assert_eq!(
        essential, 10,
        "the default signal reached {essential} of 10"
    );
    assert!(matched >= 9, "the matched ALV reached {matched} of 10");
}

/// Issue 15: a magnetic compass in an indoor disturbance field (a bias of up
/// to 40 degrees that varies over metres): the compass alone is measured,
/// the compass fused with the visual fixes reaches every goal.
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 15 minutes); make eval-navigation"]
fn with_a_disturbed_compass_in_the_robot_lab() {
    let lab = eight_point(lab());
    let field = faulty("field:40");
    let run = |signal: HomingSignal, mode: HeadingMode| {
        let config = NavConfig {
            heading: Some(mode),
            ..measured(signal)
        };
        evaluate_with(
            &lab,
            &format!("{signal} field:40 --compass {mode}"),
            config,
            &field,
        )
    };
    let essential_robot = run(HomingSignal::Essential, HeadingMode::Robot);
    let essential_fused = run(HomingSignal::Essential, HeadingMode::Fused);
    let matched_robot = run(HomingSignal::AlvMatched, HeadingMode::Robot);
    let matched_fused = run(HomingSignal::AlvMatched, HeadingMode::Fused);
    println!(
        "field:40: essential robot {essential_robot}/10, fused {essential_fused}/10; alv-matched robot {matched_robot}/10, fused {matched_fused}/10"
    );
    assert_eq!(essential_fused, 10, "fused reached {essential_fused} of 10");
    assert!(matched_fused >= matched_robot);
}

/// One navigation of the robot lab without a compass: the loop takes the
/// heading from its images (the default for a robot whose compass gives
/// nothing), every step's heading from a visual fix.
#[test]
fn a_robot_without_a_compass_navigates_by_its_images() {
    let lab = lab();
    let (start, _, goal) = pairs(&lab, 1)[0];
    let (result, report, robot) =
        simulate_with(&lab, start, goal, NavConfig::default(), faulty("absent"), 0);
    let end = robot.truth();
    let g = lab.session.places.place(goal).unwrap().pose.unwrap();
    let distance = (end.x - g.x).hypot(end.y - g.y);
    assert!(
        result.is_ok() && distance <= 0.3,
        "{result:?}, {distance:.3} m"
    );
    let sources: Vec<HeadingSource> = report
        .events
        .iter()
        .filter_map(|e| match e {
            NavEvent::Step { heading_source, .. } => Some(*heading_source),
            _ => None,
        })
        .collect();
    assert!(!sources.is_empty());
    assert!(
        sources
            .iter()
            .all(|s| matches!(s, HeadingSource::Map | HeadingSource::Strip)),
        "{sources:?}"
    );
}

/// A compass that stops answering: with `--compass robot` the loop bridges
/// the gaps on odometry (each gap an event) and stops the robot once it has
/// driven the set distance without a reading; a compass that never reads
/// stops it before it moves.
#[test]
fn a_compass_that_stops_reading_is_bridged_then_stops_the_robot() {
    let lab = lab();
    let (start, _, goal) = pairs(&lab, 1)[0];
    let robot_mode = NavConfig {
        heading: Some(HeadingMode::Robot),
        ..NavConfig::default()
    };
    // Never a reading: no heading, no motion.
    let (result, _, robot) = simulate_with(&lab, start, goal, robot_mode, faulty("absent"), 0);
    let e = result.unwrap_err();
    assert!(
        matches!(e, NavError::Lost(LostReason::NoHeading { .. })),
        "{e}"
    );
    assert!(robot.is_stopped());
    assert_eq!(Pose2::path_length(&robot.trajectory()), 0.0);
    // Most readings dropped: odometry carries the heading between them.
    let (result, report, robot) =
        simulate_with(&lab, start, goal, robot_mode, faulty("dropout:0.7:3"), 0);
    let changes: Vec<HeadingChange> = report
        .events
        .iter()
        .filter_map(|e| match e {
            NavEvent::Heading { change, .. } => Some(*change),
            _ => None,
        })
        .collect();
    assert!(
        changes.contains(&HeadingChange::Lost),
        "{changes:?} {result:?} {:?}",
        report.events
    );
    assert!(changes.contains(&HeadingChange::Regained), "{changes:?}");
    // Either it got there, or it stopped for the stale heading, at rest.
    match result {
        Ok(_) => {}
        Err(NavError::Lost(LostReason::StaleHeading {
            driven_m, limit_m, ..
        })) => {
            assert!(driven_m > limit_m)
        }
        Err(e) => panic!("{e}"),
    }
    assert!(robot.is_stopped());
}

#[test]
fn through_the_p2os_driver_over_a_pseudo_terminal() {
    let lab = lab();
    let (start, goal) = (
        lab.pose("0_2"),
        lab.session.places.place_named("2_3").unwrap().id,
    );
    let sim = PioneerSim::new(PioneerSimConfig {
        start: Pose2::new(start.x + 0.05, start.y - 0.05, 0.4),
        ..PioneerSimConfig::default()
    })
    .unwrap();
    let rt = runtime();
    let handle = {
        let _inside = rt.enter();
        Arc::new(spawn_pty(sim, 7).unwrap())
    };
    let h = handle.clone();
    let truth: PoseSource = Arc::new(move || h.with(|s| s.truth()));
    let mut camera = lab.camera(truth.clone());
    let job = Job::new(goal);
    let report = rt.block_on(async {
        let robot = P2osRobot::connect(handle.address(), P2osConfig::default())
            .await
            .unwrap();
        let r = lab.session.drive(&job, &robot, &mut camera, None).await;
        robot.shutdown().await.unwrap();
        r
    });
    let end = truth();
    let g = lab.pose("2_3");
    let distance = (end.x - g.x).hypot(end.y - g.y);
    let report = report.unwrap_or_else(|f| panic!("{}: {:?}", f.error, f.report.legs));
    println!(
        "over the pty: {:?}, {distance:.3} m from the goal",
        report.path
    );
    assert!(report.reached && distance <= 0.3, "{distance:.3} m");
    // The bytes: the simulator decoded commands and comes to rest (it
    // decelerates as the real robot does).
    let at_rest = (0..60).any(|_| {
        std::thread::sleep(std::time::Duration::from_millis(50));
        let (v, w) = handle.with(|s| s.velocity());
        v.abs() < 1e-9 && w.abs() < 1e-9
    });
    assert!(at_rest, "left moving: {:?}", handle.with(|s| s.velocity()));
    assert!(handle.with(|s| s.commands()).0 > 10);
    handle.stop();
}

/// Issue 17's benchmark on both bundled maps with the defaults (the
/// essential signal, the sonar, the recoveries): twenty seeded pairs each
/// (`cataglyph eval navigate --runs 20 --seed 1`), at least 19 reached
/// within 0.3 m, no drive against an obstacle, every miss with its cause.
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 15 minutes); make eval-navigation"]
fn twenty_navigations_on_each_bundled_map() {
    for lab in [lab(), square_room()] {
        let row = twenty(&lab, NavEvalOptions::default(), "default");
        assert!(row.reached >= 19, "{row:?}");
        assert_eq!(row.contacts, 0, "{row:?}");
    }
}

/// `job` on the simulated robot in `lab`'s world: the result, the report
/// (the failure's when it failed) and the robot.
fn run_job(lab: &Lab, job: &Job) -> (Result<NavReport, NavError>, NavReport, SimRobot) {
    let robot = lab.session.sim_robot(&lab.world, job).unwrap();
    let mut camera = lab.camera(robot.truth_source());
    match runtime().block_on(lab.session.drive(job, &robot, &mut camera, None)) {
        Ok(r) => (Ok(r.clone()), r, robot),
        Err(f) => (Err(f.error), *f.report, robot),
    }
}

/// The nearest the simulated robot's centre came to a wall or a box over its
/// whole trajectory, metres (its radius, 0.25 m, is contact).
fn closest_approach(robot: &SimRobot) -> f64 {
    let floor = robot.floorplan();
    robot
        .trajectory()
        .iter()
        .map(|p| floor.clearance(p.x, p.y))
        .fold(f64::INFINITY, f64::min)
}

/// The lab with grey boxes added after the map was made.
fn lab_with(lab: Lab, boxes: &[([f64; 2], [f64; 2], f64)]) -> Lab {
    let mut world = lab.world.clone();
    let grey = Surface::Color { color: 0.45 };
    for (k, &(center, size, yaw_deg)) in boxes.iter().enumerate() {
        world.boxes.push(Block {
            name: format!("dropped box {k}"),
            center,
            size: [size[0], size[1], 0.45],
            z: 0.0,
            yaw_deg,
            sides: grey.clone(),
            top: grey.clone(),
            faces: Default::default(),
        });
    }
    Lab {
        scene: Arc::new(cataglyph_app::world::scene_of(&world, None).unwrap()),
        world,
        session: lab.session,
    }
}

/// A pocket of three boxes dropped round place 1_5, open behind, its end
/// across the leg to 2_5: from 1_5 the sonar hears no way towards 2_5
/// within the detour. The robot backs straight off (a `Recovery` event)
/// rather than giving the leg up at once, never touches a box, and ends at
/// rest, at the goal or stopped with the cause.
#[test]
fn with_the_sonar_a_robot_in_a_pocket_backs_off() {
    let lab = lab();
    let (a, b) = (lab.pose("1_5"), lab.pose("2_5"));
    let (ux, uy) = {
        let d = (b.x - a.x).hypot(b.y - a.y);
        ((b.x - a.x) / d, (b.y - a.y) / d)
    };
    let yaw = uy.atan2(ux).to_degrees();
    let at = |along: f64, across: f64| {
        [
            a.x + ux * along - uy * across,
            a.y + uy * along + ux * across,
        ]
    };
    let pocket = lab_with(
        lab,
        &[
            (at(0.45, 0.0), [0.1, 1.0], yaw),
            (at(0.15, 0.45), [0.7, 0.1], yaw),
            (at(0.15, -0.45), [0.7, 0.1], yaw),
        ],
    );
    let goal = pocket.session.resolve("3_5").unwrap();
    let job = Job {
        start: Some(Pose2::new(a.x, a.y, yaw.to_radians())),
        seed: 3,
        sonar: true,
        ..Job::new(goal)
    };
    let (_, report, robot) = run_job(&pocket, &job);
    let backed: Vec<f64> = report
        .events
        .iter()
        .filter_map(|e| match e {
            NavEvent::Recovery {
                driven_m,
                strategy: Recovery::BackOff,
                ..
            } => Some(*driven_m),
            _ => None,
        })
        .collect();
    assert!(!backed.is_empty(), "{:?}", report.legs);
    assert!(backed.iter().all(|d| (d - 0.25).abs() < 0.03), "{backed:?}");
    let closest = closest_approach(&robot);
    assert!(closest > 0.25 + 1e-3, "came within {closest:.4} m");
    assert!(robot.is_stopped());
}

/// One of issue 17's rooms (`docs/worlds.md`), rendered and built as
/// `scripts/eval-rooms.sh` renders and builds it (its documented grid,
/// MSER, without the places the robot cannot use: the box yard's walled-in
/// 2_2), opened in `world` (the room or its changed variant).
fn room(name: &str, world: &str) -> Lab {
    room_built(name, world, &[])
}

/// [`room`] with `flags` added to its `map build`.
fn room_built(name: &str, world: &str, flags: &[&str]) -> Lab {
    let (_, grid_flags) = common::HARDER_ROOMS
        .iter()
        .find(|r| r.0 == name)
        .unwrap_or_else(|| panic!("{name} is not one of the rooms"));
    let mut build = vec!["--skip-unreachable"];
    build.extend(flags);
    built(name, world, grid_flags, &build)
}

/// A map of the preset `name` rendered on a grid (`render grid` with
/// `render`) and built with MSER and grid edges (`map build` with
/// `build`), opened in `world`.
fn built(name: &str, world: &str, render: &[&str], build: &[&str]) -> Lab {
    // A folder of its own for each room built: tests that build the same
    // room run side by side in one process.
    static BUILT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = BUILT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = common::temp(&format!("navigation-{name}-{k}"));
    let grid = dir.join("grid");
    let mut args = vec!["render", "grid", "--world", name];
    args.extend(render);
    args.extend(["--out", grid.to_str().unwrap()]);
    common::ok(&common::cataglyph(&args));
    let map = dir.join(format!("{name}.sqlite"));
    let mut flags = vec!["--detector", "mser", "--edges", "grid"];
    flags.extend(build);
    common::ok(&common::map_build(&grid, &map, &flags));
    let mut lab = site(&map);
    lab.world = cataglyph_render::presets::load(world).unwrap();
    lab.scene = Arc::new(cataglyph_app::world::scene_of(&lab.world, None).unwrap());
    lab
}

/// The office (see [`room`]) in `world`.
fn office(world: &str) -> Lab {
    room("office", world)
}

/// Issue 17's sonar, measured: twenty runs of seed 1 with the sonar on in
/// the changed office (boxes moved, a box dropped on a leg, the map from
/// the original): no drive ever ends against an obstacle, and the goals are
/// reached as the issue asks (17 of 20 in a changed world). The bundled
/// maps run with the sonar in `twenty_navigations_on_each_bundled_map`.
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 5 minutes); make eval-navigation"]
fn twenty_navigations_with_the_sonar() {
    let options = NavEvalOptions {
        sonar: true,
        ..NavEvalOptions::default()
    };
    let row = twenty(&office("office-changed"), options, "sonar");
    assert_eq!(row.contacts, 0, "{row:?}");
    assert!(row.detours > 0, "{row:?}");
    assert!(row.reached >= 17, "{row:?}");
}

/// Issue 17's run in the lab (1_7 to 3_5, seed 109): the straight leg from
/// 1_5 to 2_5 passes 0.2 m from the column. The robot meets it at most once
/// and reaches the goal (at the filing it drove into it seven times
/// and stopped 1.27 m short).
#[test]
fn the_column_in_the_lab_is_met_at_most_once() {
    let lab = lab();
    let goal = lab.session.resolve("3_5").unwrap();
    let config = NavConfig {
        seed: 109,
        ..NavConfig::default()
    };
    let start = Pose2::new(7.149, 7.957, 61.3f64.to_radians());
    let (result, report, robot) = simulate(&lab, start, goal, config, 109);
    let end = robot.truth();
    let g = lab.pose("3_5");
    let distance = (end.x - g.x).hypot(end.y - g.y);
    assert!(result.is_ok(), "{result:?}");
    assert!(distance <= 0.3, "{distance:.3} m from 3_5");
    let blocked = report
        .legs
        .iter()
        .filter(|l| l.failure.as_deref().is_some_and(|f| f.contains("blocked")))
        .count();
    assert!(blocked <= 1, "{:?}", report.legs);
}

/// With the sonar on, a box dropped after the map was made, in the middle
/// of the straight leg from 1_5 to 2_5 (the run above), is heard and driven
/// round: the robot never touches it (nor the column), turns off the homing
/// direction at least once, and reaches the goal.
#[test]
fn with_the_sonar_a_box_dropped_on_a_leg_is_driven_round() {
    let lab = lab();
    let (a, b) = (lab.pose("1_5"), lab.pose("2_5"));
    let changed = lab_with(
        lab,
        &[([(a.x + b.x) / 2.0, (a.y + b.y) / 2.0], [0.4, 0.4], 20.0)],
    );
    let goal = changed.session.resolve("3_5").unwrap();
    let job = Job {
        config: NavConfig {
            seed: 109,
            ..NavConfig::default()
        },
        start: Some(Pose2::new(7.149, 7.957, 61.3f64.to_radians())),
        seed: 109,
        sonar: true,
        ..Job::new(goal)
    };
    let (result, report, robot) = run_job(&changed, &job);
    let contacts: Vec<&str> = report
        .legs
        .iter()
        .filter_map(|l| l.failure.as_deref())
        .filter(|f| f.starts_with("blocked after"))
        .collect();
    assert!(contacts.is_empty(), "{contacts:?}");
    let sonar: Vec<_> = report
        .events
        .iter()
        .filter_map(|e| match e {
            NavEvent::Step { sonar, .. } => *sonar,
            _ => None,
        })
        .collect();
    assert!(
        !sonar.is_empty(),
        "every step says what the sonar made of it"
    );
    assert!(
        sonar.iter().any(|s| s.detour),
        "the box was heard and gone round"
    );
    // Never against anything: no tick of the trajectory stalled.
    let closest = closest_approach(&robot);
    assert!(closest > 0.25 + 1e-3, "came within {closest:.4} m");
    let end = robot.truth();
    let g = changed.pose("3_5");
    let distance = (end.x - g.x).hypot(end.y - g.y);
    assert!(
        result.is_ok() && distance <= 0.3,
        "{:?}, {distance:.3} m from 3_5",
        result.err()
    );
}

/// The square room's grid with the two places the bundled map leaves out,
/// 3_0 and 4_0, closer to the desk than the robot's radius (`map build`
/// warns of them; `maps/README.md`): the map a user gets who builds it
/// without `--skip-unreachable`, the bundled map as it was before.
/// Homing to 4_0 (eval navigate's run 3 of seed 1 on that map) blind
/// (without the sonar), the legs to them are blocked: the loop steps aside, tries the edges blocked once again
/// when no path is left, approaches from other neighbours, and stops at rest
/// with the cause in its error; no edge is blocked more often than once and
/// once per retry.
#[test]
fn an_unreachable_goal_stops_the_robot_with_the_cause() {
    let grid = common::paper_grid("square-room");
    let room = built("square-room", "square-room", &grid, &[]);
    let goal = room.session.resolve("4_0").unwrap();
    let start = Pose2::new(2.0790, 1.9166, (-55.831f64).to_radians());
    let (result, report, robot) = simulate_blind(&room, start, goal, NavConfig::default(), 3);
    let error = result.expect_err("4_0 cannot be reached");
    assert!(robot.is_stopped());
    assert!(
        matches!(
            error,
            NavError::Plan(_)
                | NavError::Lost(LostReason::Unreachable { .. } | LostReason::Unconfirmed(_))
        ),
        "{error}"
    );
    let recovered = |strategy: Recovery| {
        report
            .events
            .iter()
            .any(|e| matches!(e, NavEvent::Recovery { strategy: s, .. } if *s == strategy))
    };
    assert!(
        recovered(Recovery::SideStep)
            && recovered(Recovery::RetryEdges)
            && recovered(Recovery::OtherNeighbour),
        "{:?}",
        report.events
    );
    let blocked: Vec<(Option<&str>, &str)> = report
        .legs
        .iter()
        .filter(|l| l.failure.as_deref().is_some_and(|f| f.contains("blocked")))
        .map(|l| (l.from.as_deref(), l.to.as_str()))
        .collect();
    assert!(!blocked.is_empty());
    let most = 1 + Recoveries::default().retry_edges as usize;
    for leg in &blocked {
        assert!(
            blocked.iter().filter(|b| *b == leg).count() <= most,
            "{blocked:?}"
        );
    }
}

#[test]
fn a_blind_robot_stops_without_driving() {
    let lab = lab();
    let robot = SimRobot::new(&lab.world, lab.pose("1_3"), SimRobotConfig::default()).unwrap();
    let config = PanoramaCameraConfig {
        black_frames: true,
        ..PanoramaCameraConfig::default()
    };
    let geometry = config.geometry().unwrap();
    let cam = SimPanoramaCamera::new(lab.scene.clone(), robot.truth_source(), config).unwrap();
    let mut source = PanoramicCamera::new(Box::new(cam), geometry, lab.session.camera.extractor);
    let goal = lab.session.places.place_named("3_8").unwrap().id;
    let failure = navigate(&lab, NavConfig::default(), &robot, &mut source, goal).unwrap_err();
    assert!(
        matches!(failure.error, NavError::Blind(_)),
        "{}",
        failure.error
    );
    assert!(robot.is_stopped() && robot.stops() >= 1);
    assert_eq!(
        Pose2::path_length(&robot.trajectory()),
        0.0,
        "it drove blind"
    );
    assert!(!failure.report.reached && failure.report.failure.is_some());
}

/// The other half of the lab, behind the desks: no place of the map is
/// near, and what the robot sees matches no signature well enough to home.
/// Driving blind (no sonar) and without recovery it tries the places it
/// believed near, stays near its start and stops lost; with recovery, it
/// steps aside from the desk it drives into, reaches a place and from
/// there the goal.
#[test]
fn a_robot_off_the_map_stops_or_recovers() {
    let lab = lab();
    let start = Pose2::new(2.4, 6.6, 1.0);
    let goal = lab.session.places.place_named("3_8").unwrap().id;
    let plain = NavConfig {
        recovery: Recoveries::none(),
        ..NavConfig::default()
    };
    let (result, report, robot) = simulate_blind(&lab, start, goal, plain, 3);
    let e = result.unwrap_err();
    assert!(matches!(e, NavError::Lost(_)), "{e}");
    assert!(robot.is_stopped() && !report.reached);
    let end = robot.truth();
    assert!((end.x - start.x).hypot(end.y - start.y) < 1.5);
    let (result, report, robot) = simulate_blind(&lab, start, goal, NavConfig::default(), 3);
    let (end, g) = (robot.truth(), lab.pose("3_8"));
    assert!(
        result.is_ok() && (end.x - g.x).hypot(end.y - g.y) <= 0.3,
        "{result:?}"
    );
    assert!(report.events.iter().any(|e| matches!(
        e,
        NavEvent::Recovery {
            strategy: Recovery::SideStep,
            ..
        }
    )));
}

/// A panorama source that, for its first `dark` panoramas, keeps only a few
/// of the camera's features: the light went off, or a person stood in
/// front of the camera.
struct Dazzled {
    camera: PanoramicCamera,
    dark: usize,
}

impl PanoramaSource for Dazzled {
    fn acquire(
        &mut self,
        describe: bool,
    ) -> cataglyph_robot_api::BoxFuture<'_, Result<Observation, NavError>> {
        Box::pin(async move {
            let mut obs = self.camera.acquire(describe).await?;
            if self.dark > 0 {
                self.dark -= 1;
                obs.features.truncate(3);
            }
            Ok(obs)
        })
    }

    fn image(&mut self) -> cataglyph_robot_api::BoxFuture<'_, Result<Gray, NavError>> {
        self.camera.image()
    }

    fn geometry(&self) -> ImageGeometry {
        self.camera.geometry()
    }
}

/// The first panorama matches no place (three features of it are left).
/// Without recovery the robot is lost where it starts; with it, it drives
/// half a metre (it stood at no place yet), localises again and reaches the
/// goal.
#[test]
fn a_robot_that_sees_nothing_it_knows_moves_and_localises_again() {
    let lab = lab();
    let goal = lab.session.resolve("3_8").unwrap();
    let start = lab.pose("1_3");
    let run = |recovery: Recoveries| {
        let job = Job {
            config: NavConfig {
                recovery,
                ..NavConfig::default()
            },
            start: Some(start),
            seed: 5,
            ..Job::new(goal)
        };
        let robot = lab.session.sim_robot(&lab.world, &job).unwrap();
        let mut source = Dazzled {
            camera: lab.camera(robot.truth_source()),
            dark: 1,
        };
        let result = runtime().block_on(lab.session.drive(&job, &robot, &mut source, None));
        (result, robot)
    };
    let (result, robot) = run(Recoveries::none());
    let failure = result.expect_err("nothing matched");
    assert!(
        matches!(failure.error, NavError::Lost(LostReason::NoMatch { .. })),
        "{}",
        failure.error
    );
    assert!(robot.is_stopped());
    assert_eq!(Pose2::path_length(&robot.trajectory()), 0.0);
    let (result, robot) = run(Recoveries::default());
    let report = result.unwrap_or_else(|f| panic!("{}: {:?}", f.error, f.report.legs));
    let moved: Vec<f64> = report
        .events
        .iter()
        .filter_map(|e| match e {
            NavEvent::Recovery {
                strategy: Recovery::Relocalise,
                driven_m,
                ..
            } => Some(*driven_m),
            _ => None,
        })
        .collect();
    assert_eq!(moved.len(), 1, "{:?}", report.events);
    assert!((moved[0] - 0.5).abs() < 0.05, "{moved:?}");
    let (end, g) = (robot.truth(), lab.pose("3_8"));
    assert!((end.x - g.x).hypot(end.y - g.y) <= 0.3);
}

/// Twenty runs of seed 1 of `options` in `lab` (labelled `label` in the
/// output): the row, with every miss's cause given.
fn twenty(lab: &Lab, options: NavEvalOptions, label: &str) -> NavEvalRow {
    let options = NavEvalOptions {
        runs: 20,
        seed: 1,
        ..options
    };
    benchmark(lab, options, label)
}

/// The runs of `options` in `lab` (labelled `label` in the output): the
/// row, with every miss's cause given.
fn benchmark(lab: &Lab, options: NavEvalOptions, label: &str) -> NavEvalRow {
    let (runs, row) = lab
        .site()
        .evaluate(&options, |r| println!("{} {label} {r}", lab.world.name))
        .unwrap();
    println!("{label} {}", serde_json::to_string(&row).unwrap());
    assert!(runs.iter().all(|r| r.reached == r.cause.is_none()));
    row
}

/// Each of issue 17's rooms in itself and in its changed variant (on the
/// room's map), with the least runs of twenty to reach there: `least`
/// holds (room, least in it, least in its changed variant).
/// Each is built when the iteration comes to it.
fn harder_rooms(least: [(&'static str, usize, usize); 4]) -> impl Iterator<Item = (Lab, usize)> {
    least.into_iter().flat_map(|(name, here, changed)| {
        [
            (name.to_string(), here),
            (format!("{name}-changed"), changed),
        ]
        .into_iter()
        .map(move |(world, least)| (room(name, &world), least))
    })
}

/// Issue 17's items 4, 5 and 6, measured: twenty runs of seed 1 in each of
/// the rooms of `docs/worlds.md` and their changed variants (the map from
/// the original) with the loop's defaults (the flat-world model, the spread
/// rule, the odometry gate, the recoveries, no sonar), each at least what
/// docs/evaluation.md reports; in the tiled hall the median rule without
/// the gate and without recovery (the loop before) reaches far fewer.
/// The essential step that nothing verifies is the ALV's, and a verified
/// direction is never refused, as when these were measured (before dead
/// reckoning and the direction gate became the default).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 35 minutes); make eval-navigation"]
fn twenty_navigations_in_each_harder_room() {
    let measured = NavConfig {
        dead_reckoning: false,
        odometry_gate: Some(OdometryGate {
            direction_margin: None,
            ..OdometryGate::default()
        }),
        ..NavConfig::default()
    };
    let before = NavConfig {
        arrival_rule: ArrivalRule::Median,
        odometry_gate: None,
        recovery: Recoveries::none(),
        ..measured
    };
    for (lab, least) in harder_rooms([
        ("plain-room", 20, 17),
        ("tiled-hall", 20, 18),
        ("box-yard", 17, 2),
        ("office", 18, 19),
    ]) {
        let world = lab.world.name.clone();
        let blind = NavEvalOptions {
            sonar: false,
            config: measured,
            ..NavEvalOptions::default()
        };
        let reached = twenty(&lab, blind.clone(), "default").reached;
        assert!(reached >= least, "{world}: {reached} of 20 reached");
        if world.starts_with("tiled-hall") {
            let options = NavEvalOptions {
                config: before,
                ..blind
            };
            let reached_before = twenty(&lab, options, "median-no-gate").reached;
            assert!(
                reached_before + 5 <= reached,
                "{world}: {reached_before} before"
            );
        }
    }
}

/// The same rooms with the sonar on (the default): no drive ends against an
/// obstacle, and the goals are reached at least as often as
/// docs/evaluation.md reports (the 19 and 17 of 20 are met in the
/// plain room, the tiled hall, the office, the box yard without its
/// walled-in middle place and their changed variants, but not in the
/// changed box yard, whose light leaves too little to match).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 45 minutes); make eval-navigation"]
fn twenty_navigations_in_each_harder_room_with_the_sonar() {
    for (lab, least) in harder_rooms([
        ("plain-room", 20, 20),
        ("tiled-hall", 20, 18),
        ("box-yard", 20, 7),
        ("office", 20, 20),
    ]) {
        let options = NavEvalOptions {
            sonar: true,
            ..NavEvalOptions::default()
        };
        let row = twenty(&lab, options, "sonar");
        assert_eq!(row.contacts, 0, "{row:?}");
        assert!(row.reached >= least, "{row:?}");
    }
}

/// Issue 17's changed light, with the grey levels against the local mean
/// (`map build --photometric local`): in the changed box yard (light from
/// another side) twenty runs of seed 1 with the defaults reach at least
/// four more goals on the room's local map than on its linear one (3 and 9
/// when measured, `docs/evaluation.md`, "Levels against the local mean";
/// 8 and 12 since an unverified essential step follows dead reckoning,
/// "Dead reckoning where nothing verifies"; 9 and 15 since the walled-in
/// 2_2 is left out of the map, "Places the robot cannot leave"; 7 and 17
/// with the direction gate, "A verified direction that odometry refuses"),
/// and the local map the 17 of 20 (on these pairs: seed 3's give 14).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 20 minutes); make eval-navigation"]
fn local_levels_reach_more_goals_under_the_changed_light() {
    let linear = twenty(
        &room("box-yard", "box-yard-changed"),
        NavEvalOptions::default(),
        "linear",
    );
    let local = twenty(
        &room_built("box-yard", "box-yard-changed", &["--photometric", "local"]),
        NavEvalOptions::default(),
        "local",
    );
    assert!(local.reached >= linear.reached + 4, "{linear:?} {local:?}");
    assert!(local.reached >= 17, "{local:?}");
    assert_eq!(local.contacts, 0, "{local:?}");
}

/// Issue 17's repeating texture: in the tiled hall the facade, the floor's
/// tiles and the shelves repeat, and from 0_1 the view matches 0_0 (1 m
/// away) and places 2 m along the hall without parallax. Run 7 of the
/// benchmark's ten (0_1 to 5_0) arrived at once where it started, three
/// legs in a row, and stopped with no path left. Odometry tells the copies
/// apart: it refuses the arrivals it cannot have driven, and the run
/// reaches the goal; on the images' word alone (the median rule, no gate,
/// and nothing tried to recover) it does not.
#[test]
fn in_the_tiled_hall_odometry_tells_the_copies_apart() {
    let hall = room("tiled-hall", "tiled-hall");
    let site = hall.site();
    let pair = site.pairs(10, 1).unwrap()[7];
    assert_eq!(hall.session.places.place(pair.1).unwrap().name, "0_1");
    assert_eq!(hall.session.places.place(pair.2).unwrap().name, "5_0");
    let job = |config: NavConfig| Job {
        config,
        start: Some(pair.0),
        seed: 7,
        ..Job::new(pair.2)
    };
    let (result, report, robot) = run_job(&hall, &job(NavConfig::default()));
    let end = robot.truth();
    let goal = hall.pose("5_0");
    assert!(result.is_ok(), "{result:?} {:?}", report.legs);
    assert!((end.x - goal.x).hypot(end.y - goal.y) <= 0.3, "{end:?}");
    let refused = report
        .events
        .iter()
        .filter(
            |e| matches!(e, NavEvent::Implausible { off_m, allowed_m, .. } if off_m > allowed_m),
        )
        .count();
    assert!(refused > 0, "{:?}", report.legs);
    // Nothing tried to recover, as the loop was then.
    let images_only = NavConfig {
        arrival_rule: ArrivalRule::Median,
        odometry_gate: None,
        recovery: Recoveries::none(),
        ..NavConfig::default()
    };
    let (result, report, _) = run_job(&hall, &job(images_only));
    assert!(result.is_err(), "{:?}", report.legs);
    assert!(
        report.legs.iter().any(|l| l.steps == 0
            && l.failure
                .as_deref()
                .is_some_and(|f| f.starts_with("arrived where"))),
        "{:?}",
        report.legs
    );
}
