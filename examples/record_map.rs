//! Record a route in the simulated robot lab and build a map of it, as a
//! library user would write `cataglyph map record` and `cataglyph map build
//! --edges route`: the simulated Pioneer drives a loop of waypoints by itself,
//! stops every metre to take a panorama, writes each with its odometry pose
//! into a data set, and the map joins the places along the route (and where
//! the route comes back to where it began).
//!
//! ```sh
//! cargo run --release --example record_map -- target/record_map
//! ```
//!
//! Running it again with the same folder continues the recording (here: finds
//! it complete) and builds the map anew. On the robot the same `RecordJob`
//! takes `RobotSpec::P2os` with the camera in `RecordJob::hardware`; see
//! `examples/navigate_robot.rs` for that wiring.
use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_app::mapbuild::{build_map, BuildOptions, Edges, ROUTE_LOOP_RADIUS};
use cataglyph_app::navigate::Session;
use cataglyph_app::record::{record, RecordJob, Route};
use cataglyph_core::dataset::ENTRIES_FILE;
use cataglyph_core::Pose2;
use clap::Parser;

/// The route: metres in the frame of the start pose (x forward, y left). From
/// the start, 3 m ahead, 1.5 m to the right, 3 m back and home again: a loop
/// of 9 m, a place every metre.
const ROUTE: &str = "
3.0, 0.0     # up the lab
3.0, -1.5    # across
0.0, -1.5    # back down
0.0, 0.0     # to the start: the map closes the loop here
";

/// Where the robot starts in the lab: X, Y (metres), heading (degrees), at
/// the foot of the lab's free floor, facing up it.
const START: (f64, f64, f64) = (6.5, 1.5, 90.0);

/// Record a route in the robot lab and build its map.
#[derive(Parser)]
struct Args {
    /// The folder for the data set (`OUT/dataset`) and the map (`OUT/map.sqlite`).
    #[arg(default_value = "target/record_map")]
    out: PathBuf,
    /// Seed of the odometry and compass noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (x, y, heading) = START;
    let dataset = args.out.join("dataset");
    let map = args.out.join("map.sqlite");

    // The recording: the simulated robot (the default `RobotSpec`) in the
    // robot lab, with noisy odometry and compass. A new recording starts at
    // `START`; one continued starts where its last place was. The poses it
    // prints are in the data set's frame: the start at the origin, x towards
    // the compass's north there.
    let new = !dataset.join(ENTRIES_FILE).is_file();
    let job = RecordJob {
        route: Some(ROUTE.parse::<Route>()?),
        every: 1.0,
        start: new.then(|| Pose2::new(x, y, heading.to_radians())),
        seed: args.seed,
        ..RecordJob::new(dataset.clone())
    };
    let runtime = tokio::runtime::Runtime::new()?;
    let recorded = runtime.block_on(record(&job, None, &mut |e| println!("{e}")))?;
    println!(
        "recorded {} places into {} ({} this run)",
        recorded.places,
        recorded.dir.display(),
        recorded.added
    );

    // The map: one place per panorama, MSER features, edges along the route
    // and between places within 1.5 m whose signatures verify.
    if map.exists() {
        std::fs::remove_file(&map)
            .with_context(|| format!("removing the old {}", map.display()))?;
    }
    let options = BuildOptions {
        edges: Edges::Route {
            within: ROUTE_LOOP_RADIUS,
        },
        ..BuildOptions::default()
    };
    let built = build_map(&dataset, &map, &options, &|_, _| {})?;
    println!("{built}");
    for w in &built.warnings {
        println!("warning: {w}");
    }

    // What the loop will navigate: each place, where odometry put it, and its
    // neighbours in the graph; then a path across the loop.
    let session = Session::open(&map)?;
    let places = session.places.places();
    for p in places {
        let at = p
            .pose
            .map_or("no pose".into(), |q| format!("({:.2}, {:.2})", q.x, q.y));
        let next: Vec<&str> = session
            .places
            .neighbours(p.id)
            .into_iter()
            .map(|q| session.name(q))
            .collect();
        println!("{} at {at}: {}", p.name, next.join(", "));
    }
    let (first, middle) = (&places[0], &places[places.len() / 2]);
    let path = session.places.planner().plan(first.id, middle.id)?;
    let names: Vec<&str> = path.places.iter().map(|&q| session.name(q)).collect();
    println!(
        "path {} -> {}: {} ({:.2} m)",
        first.name,
        middle.name,
        names.join(" -> "),
        path.length
    );
    Ok(())
}
