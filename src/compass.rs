//! `cataglyph eval compass`: each heading source (the simulated magnetic
//! compass, the visual fixes, both fused) against the truth on panoramas
//! rendered at random poses and headings in a map's world.

use std::path::PathBuf;

use anyhow::Result;
use cataglyph_app::compass_eval::{measure, CompassEvalOptions};
use cataglyph_robot_api::CompassFaults;
use clap::Args;

use crate::navigate::RecognitionArgs;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Args)]
pub struct CompassArgs {
    /// The map (its places need poses: a map built from a rendered grid).
    #[arg(long)]
    map: PathBuf,
    /// Rendered queries.
    #[arg(long, default_value = "200")]
    queries: usize,
    /// The rendered world of the queries (default: the one the map was rendered in).
    #[arg(long)]
    world: Option<String>,
    /// Faults of the simulated magnetic compass (the `robot` and `fused` rows), as for
    /// `navigate --compass-fault`: none, or a list of absent, bias:DEG,
    /// field:DEG[:SEED[:SCALE_M]], dropout:P[:SEED].
    #[arg(long, default_value = "field:40")]
    compass_fault: CompassFaults,
    /// Standard deviation of the simulated compass, degrees.
    #[arg(long, default_value_t = 3.0)]
    compass_noise: f64,
    /// Seed of the poses, headings and compass noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the rows as a JSON array instead of the table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    recognition: RecognitionArgs,
}

pub fn run(args: CompassArgs) -> Result<()> {
    if !(args.compass_noise.is_finite() && (0.0..=90.0).contains(&args.compass_noise)) {
        anyhow::bail!("--compass-noise must be 0 to 90 degrees");
    }
    let session = args.recognition.open(&args.map)?;
    let (world, dir) = session.sim_world(args.world.as_deref())?;
    let options = CompassEvalOptions {
        queries: args.queries,
        faults: args.compass_fault,
        sigma: args.compass_noise.to_radians(),
        seed: args.seed,
    };
    let bar = ProgressBar::new(options.queries as u64).with_style(
        ProgressStyle::with_template(
            "compass [{bar:30}] {pos}/{len} queries ({elapsed}, {eta} left)",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let eval = measure(&session, &world, dir.as_deref(), &options, |done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&eval.rows)?);
    } else {
        let opt = |v: Option<f64>| v.map_or("-".into(), |x| format!("{x:.2}"));
        println!("| source | n | median deg | p95 deg | max deg | failures |");
        println!("|---|---:|---:|---:|---:|---:|");
        for r in &eval.rows {
            println!(
                "| {} | {} | {} | {} | {} | {} |",
                r.source,
                r.n,
                opt(r.median_deg),
                opt(r.p95_deg),
                opt(r.max_deg),
                r.failures
            );
        }
    }
    Ok(())
}
