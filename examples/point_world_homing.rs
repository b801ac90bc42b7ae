//! Home once in the paper's point world, as a library user would: build a world,
//! pick a start and a goal, run ALV homing, print what happened.
//!
//! ```sh
//! cargo run --release --example point_world_homing -- --noise 0.02 --seed 5
//! cargo run --release --example point_world_homing -- --occlusion 0.5 --signal alv-matched
//! ```
use anyhow::Result;
use cataglyph_core::Pose2;
use cataglyph_pointworld::{run_homing, PointSignal, PointWorld, SimConfig};
use clap::Parser;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One homing run from (0.5, 0.5) to the far corner of the paper's room.
#[derive(Parser)]
struct Args {
    /// Noise on feature positions, metres.
    #[arg(long, default_value = "0")]
    noise: f64,
    /// Fraction of features hidden before each projection.
    #[arg(long, default_value = "0")]
    occlusion: f64,
    /// Seed of the world and the disturbances.
    #[arg(long, default_value = "1")]
    seed: u64,
    /// What to home by: alv, or alv-matched (the ALV over the landmarks shared
    /// with the goal's snapshot).
    #[arg(long, default_value = "alv")]
    signal: PointSignal,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let config = SimConfig {
        noise: args.noise,
        occlusion: args.occlusion,
        signal: args.signal,
        ..SimConfig::paper()
    };
    config.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let world = PointWorld::generate(&config, &mut rng);
    let start = Pose2::new(0.5, 0.5, 0.0);
    let goal = Pose2::new(config.width - 0.5, config.length - 0.5, 1.0);
    let run = run_homing(&world, &config, start, goal, &mut rng, true);
    println!(
        "{} after {} steps: path {:.2} m for {:.2} m straight, {:.3} m from the goal",
        if run.success() { "arrived" } else { "failed" },
        run.steps,
        run.path_length,
        run.straight_distance,
        run.final_distance
    );
    if let Some(f) = run.failure {
        println!("limit broken: {f:?}");
    }
    Ok(())
}
