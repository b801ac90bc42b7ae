//! Maps the robot records itself (`cataglyph map record`), then navigates:
//! a route of 32 places through the robot lab driven by the simulated robot
//! with noisy odometry, the map built with `--edges route`, and ten seeded
//! navigations between recorded places; the same route recorded through the
//! P2OS driver and the Pioneer simulator with the PTU-46 simulator sweeping a
//! rendered pinhole camera, navigated the same way. Both are long (minutes of
//! navigation each) and run with `make eval-record`.

use std::path::{Path, PathBuf};

use cataglyph_app::mapbuild::{build_map, BuildOptions, Edges, ROUTE_LOOP_RADIUS};
use cataglyph_app::navigate::{Job, RobotSpec, Session};
use cataglyph_app::record::{record, RecordJob, Route};
use cataglyph_core::Pose2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The route of `maps/routes/robot-lab.txt` and its start.
fn lab_route() -> (Route, Pose2) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/routes/robot-lab.txt");
    (
        Route::load(&path).unwrap(),
        Pose2::new(5.5, 1.0, 90f64.to_radians()),
    )
}

mod common;
use common::runtime;

/// Records the lab's route with `robot` into `dir` and builds `map` from it;
/// the number of places.
fn record_and_build(robot: RobotSpec, dir: &Path, map: &Path) -> usize {
    let _ = std::fs::remove_dir_all(dir);
    let _ = std::fs::remove_file(map);
    let (route, start) = lab_route();
    let job = RecordJob {
        robot,
        route: Some(route),
        start: Some(start),
        ..RecordJob::new(dir.to_path_buf())
    };
    let recorded = runtime()
        .block_on(record(&job, None, &mut |e| println!("{e}")))
        .unwrap();
    let options = BuildOptions {
        edges: Edges::Route {
            within: ROUTE_LOOP_RADIUS,
        },
        ..BuildOptions::default()
    };
    let built = build_map(dir, map, &options, &|_, _| {}).unwrap();
    println!("{built}");
    assert_eq!(built.places, recorded.places);
    // The route's loops close: more edges than the chain of the recording.
    assert!(built.edges > built.places - 1, "{built}");
    recorded.places
}

/// `n` seeded navigations between recorded places at least 2.5 m apart (where
/// they truly are), the robot starting within 0.15 m of a place at a random
/// heading: how many end within 0.3 m of their goal's true position.
///
/// With the eight-point model, as docs/robot.md measured it (before the
/// navigation's default became the flat-world model).
fn navigate_between_places(map: &Path, robot: RobotSpec, n: usize) -> usize {
    let recognition = cataglyph_localize::RecognizerConfig {
        model: cataglyph_localize::GeometryModel::EightPoint,
        ..Session::recognition()
    };
    let session = Session::open_with(map, recognition).unwrap();
    let (world, dir) = session.sim_world(None).unwrap();
    let scene = cataglyph_app::world::scene_of(&world, dir.as_deref()).unwrap();
    let places = session.map.places();
    assert!(
        places.iter().all(|p| p.truth.is_some()),
        "the map stores the true poses"
    );
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let rt = runtime();
    let mut reached = 0;
    let mut runs = 0;
    while runs < n {
        let a = &places[rng.gen_range(0..places.len())];
        let b = &places[rng.gen_range(0..places.len())];
        let (ta, tb) = (a.truth.unwrap(), b.truth.unwrap());
        if ta.distance_to(&tb) < 2.5 {
            continue;
        }
        let start = cataglyph_app::nav_eval::start_near(&mut rng, ta);
        if !session.can_stand(&world, &scene, start) {
            continue;
        }
        let job = Job {
            start: Some(start),
            robot: robot.clone(),
            seed: runs as u64 + 1,
            ..Job::new(b.id)
        };
        let outcome = rt
            .block_on(session.run(&job, cataglyph_nav::on_events(|_| {})))
            .unwrap();
        let summary = session.summary(&outcome);
        let d = summary.final_distance_m.unwrap();
        let ok = summary.reached && d <= 0.3;
        reached += usize::from(ok);
        println!(
            "run {runs}: {} -> {} ({:.2} m apart): {} at {d:.3} m{}",
            a.name,
            b.name,
            ta.distance_to(&tb),
            if ok { "reached" } else { "MISSED" },
            outcome
                .failure()
                .map(|f| format!(" ({f})"))
                .unwrap_or_default()
        );
        runs += 1;
    }
    println!("{reached}/{n} goals reached within 0.3 m");
    reached
}

#[test]
#[ignore = "minutes: make eval-record"]
fn a_route_recorded_in_the_lab_makes_a_map_that_navigates() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("recorded-lab");
    let map = out.with_extension("sqlite");
    let places = record_and_build(RobotSpec::Sim { world: None }, &out, &map);
    assert!(places >= 30, "{places} places");
    let reached = navigate_between_places(&map, RobotSpec::Sim { world: None }, 10);
    assert!(reached >= 9, "{reached} of 10");
}

#[test]
#[ignore = "minutes: make eval-record"]
fn a_route_recorded_through_the_p2os_driver_and_the_ptu_makes_a_map_that_navigates() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("recorded-lab-p2os");
    let map = out.with_extension("sqlite");
    let places = record_and_build(RobotSpec::SimP2os { world: None }, &out, &map);
    assert!(places >= 30, "{places} places");
    let reached = navigate_between_places(&map, RobotSpec::SimP2os { world: None }, 4);
    assert!(reached >= 3, "{reached} of 4");
}
