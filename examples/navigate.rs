//! Navigate the simulated Pioneer through the bundled robot-lab map, as a
//! library user would write it: open the map, put a simulated robot with its
//! panoramic camera in the rendered lab, and let the loop localise, plan and
//! home from place to place.
//!
//! ```sh
//! cargo run --release --example navigate -- --goal 3_8 --start 6.3,1.1,45
//! ```
//!
//! On the robot the same loop takes a `P2osRobot` (base and compass) and a
//! `SweepSource` (the PTU-46 and its camera) instead; see `cataglyph navigate`.
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use cataglyph_core::Pose2;
use cataglyph_localize::RecognizerConfig;
use cataglyph_map::Map;
use cataglyph_nav::{MapCamera, NavConfig, NavEvent, NavMap, Navigator, PanoramicCamera, Robot};
use cataglyph_sim::render::{presets, Scene, TextureSearch};
use cataglyph_sim::robot::{PanoramaCameraConfig, SimPanoramaCamera, SimRobot, SimRobotConfig};
use clap::Parser;

/// One navigation in the robot lab.
#[derive(Parser)]
struct Args {
    /// The map.
    #[arg(long, default_value = "maps/robot-lab.sqlite")]
    map: PathBuf,
    /// The goal place.
    #[arg(long, default_value = "3_8")]
    goal: String,
    /// Start: X,Y,HEADING (metres, degrees).
    #[arg(long, default_value = "6.3,1.1,45")]
    start: String,
    /// Seed of the odometry and compass noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let v: Vec<f64> = args
        .start
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()
        .context("--start X,Y,HEADING")?;
    let [x, y, heading] = v[..] else {
        anyhow::bail!("--start takes three numbers: X,Y,HEADING");
    };
    let start = Pose2::new(x, y, heading.to_radians());

    // The map, and how its panoramas were taken.
    let map = Map::open(&args.map)?;
    let camera = MapCamera::of(map.provenance())?;
    let places = NavMap::new(&map, RecognizerConfig::default())?;
    let goal = places.resolve(&args.goal)?.id;

    // The simulated robot in the rendered lab, with noisy odometry and compass.
    let world = presets::load("robot-lab")?;
    let scene = Arc::new(Scene::new(&world, &TextureSearch::standard(None))?);
    let robot = SimRobot::new(
        &world,
        start,
        SimRobotConfig {
            seed: args.seed,
            ..SimRobotConfig::default()
        },
    )?;
    let config = PanoramaCameraConfig::default();
    let geometry = config.geometry()?;
    let lens = SimPanoramaCamera::new(scene, robot.truth_source(), config)?;
    let mut panorama = PanoramicCamera::new(Box::new(lens), geometry, camera.extractor);

    // The loop, printing each leg as it ends.
    let navigator = Navigator::new(&places, NavConfig::default())?;
    let runtime = tokio::runtime::Runtime::new()?;
    let result = runtime.block_on(navigator.navigate(
        Robot {
            base: &robot,
            compass: &robot,
            panorama: &mut panorama,
        },
        goal,
        Some(Box::new(|e: &NavEvent| {
            if let NavEvent::Leg(leg) = e {
                println!(
                    "{} -> {}: {} steps, confirmed {}",
                    leg.from.as_deref().unwrap_or("(start)"),
                    leg.to,
                    leg.steps,
                    leg.confirmed
                );
            }
        })),
    ));
    let truth = robot.truth();
    let target = places
        .place(goal)
        .and_then(|p| p.pose)
        .context("goal pose")?;
    let distance = (truth.x - target.x).hypot(truth.y - target.y);
    match result {
        Ok(report) => println!(
            "reached {} in {:.1} s along {}; {distance:.3} m from it",
            report.goal,
            report.seconds,
            report.path.join(" -> ")
        ),
        Err(failure) => println!("stopped: {failure}; {distance:.3} m from the goal"),
    }
    Ok(())
}
