//! `cataglyph eval navigate`: the navigation benchmark, seeded start/goal
//! pairs over a map's places navigated by the simulated robot
//! ([`cataglyph_app::nav_eval`]).

use std::path::PathBuf;

use crate::navigate::{LoopArgs, RecognitionArgs};
use anyhow::{bail, Result};
use cataglyph_app::nav_eval::{NavEvalOptions, Site};
use cataglyph_nav::HomingSignal;
use clap::Args;

#[derive(Args)]
pub struct NavEvalArgs {
    /// The map (its places need poses: a map built from a rendered grid or
    /// recorded in simulation).
    #[arg(long)]
    map: PathBuf,
    /// The rendered world to run in (default: the one the map was made in).
    #[arg(long)]
    world: Option<String>,
    /// Start/goal pairs to navigate.
    #[arg(long, default_value_t = 20)]
    runs: usize,
    /// Seed of the pairs (run i's simulated noise is seeded with i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The homing signal of the legs (see `navigate --help`).
    #[arg(long, default_value = "essential")]
    homing: HomingSignal,
    #[command(flatten)]
    recognition: RecognitionArgs,
    #[command(flatten)]
    rules: LoopArgs,
    /// Drive blind: do not fire the simulated robot's sonar (see
    /// `navigate --help`).
    #[arg(long)]
    no_sonar: bool,
    /// Print the row as JSON (with every run under "details") instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: NavEvalArgs) -> Result<()> {
    if args.runs == 0 {
        bail!("--runs must be at least 1");
    }
    let session = args.recognition.open(&args.map)?;
    let site = Site::open(&session, args.world.as_deref())?;
    let options = NavEvalOptions {
        runs: args.runs,
        seed: args.seed,
        world: args.world.clone(),
        config: args.rules.config(args.homing),
        sonar: !args.no_sonar,
        ..NavEvalOptions::default()
    };
    let (runs, row) = site.evaluate(&options, |r| eprintln!("{} {r}", site.world.name))?;
    if args.json {
        let mut value = serde_json::to_value(&row)?;
        value["details"] = serde_json::to_value(&runs)?;
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{}: {}/{} reached (within {} m); final distance median {:.3} m, p90 {:.3} m; path ratio median {:.2}",
            row.world,
            row.reached,
            row.runs,
            cataglyph_app::nav_eval::REACHED_WITHIN,
            row.median_final_m,
            row.p90_final_m,
            row.median_path_ratio
        );
        if !args.no_sonar {
            println!("  sonar: {} detours", row.detours);
        }
        println!("  {} drives against an obstacle", row.contacts);
        for (strategy, n) in &row.recoveries {
            println!(
                "  {n} recoveries: {}",
                serde_json::to_value(strategy)?.as_str().unwrap_or("")
            );
        }
        for (cause, n) in &row.failures_by_cause {
            println!(
                "  {n} missed: {}",
                serde_json::to_value(cause)?.as_str().unwrap_or("")
            );
        }
    }
    Ok(())
}
