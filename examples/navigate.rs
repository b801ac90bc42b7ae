//! Navigate the simulated Pioneer through the bundled robot-lab map, as a
//! library user would write it: open the map, put a simulated robot with the
//! map's panoramic camera in the rendered lab, and let the loop localise, plan
//! and home from place to place. The same calls as `cataglyph navigate`
//! (`cataglyph_app::navigate`).
//!
//! ```sh
//! cargo run --release --example navigate -- --goal 3_8 --start 6.3,1.1,45
//! ```
//!
//! On the robot the same session takes `RobotSpec::P2os` with the camera (and
//! the PTU-46) in `Job::hardware`; see `cataglyph navigate --help`.
use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_app::navigate::{Job, Session};
use cataglyph_core::Pose2;
use cataglyph_nav::NavEvent;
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

    // The map, and a run to the goal on the simulated robot in the map's own
    // rendered world, with noisy odometry and compass.
    let session = Session::open(&args.map)?;
    let job = Job {
        start: Some(Pose2::new(x, y, heading.to_radians())),
        seed: args.seed,
        ..Job::new(session.resolve(&args.goal)?)
    };

    // The loop, printing each leg as it ends.
    let runtime = tokio::runtime::Runtime::new()?;
    let outcome = runtime.block_on(session.run(
        &job,
        Box::new(|e: &NavEvent| {
            if let NavEvent::Leg(leg) = e {
                println!(
                    "{} -> {}: {} steps, confirmed {}",
                    leg.from.as_deref().unwrap_or("(start)"),
                    leg.to,
                    leg.steps,
                    leg.confirmed
                );
            }
        }),
    ))?;
    let summary = session.summary(&outcome);
    let distance = summary.final_distance_m.context("the goal's pose")?;
    match &outcome.result {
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
