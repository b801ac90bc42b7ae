//! `cataglyph sim`: the paper's point-world simulation (Section 4.1).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cataglyph_app::plot::trajectories_svg;
use cataglyph_pointworld::experiments::{markdown_table, run_paper};
use cataglyph_pointworld::{run_batch, run_random, BatchSummary, PointSignal, SimConfig};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Subcommand)]
pub enum SimCommand {
    /// Homing runs in the point world: success rate, mean steps, mean path ratio.
    ///
    /// Example: cataglyph sim homing --noise 0.01 --occlusion 0.3 --runs 500 --seed 7
    #[command(allow_negative_numbers = true)]
    Homing {
        #[command(flatten)]
        world: WorldArgs,
        #[command(flatten)]
        batch: BatchArgs,
        /// What the robot homes by: alv (the paper's ALV of everything seen) or
        /// alv-matched (the ALV over the landmarks shared with the goal's snapshot).
        #[arg(long, default_value = "alv")]
        signal: PointSignal,
    },
    /// Every experiment of Section 4.1, with the paper's figure beside each measured one,
    /// measured with the ALV and with the ALV over matched landmarks (alv-matched).
    ///
    /// Example: cataglyph sim paper --runs 200 --seed 1 --json
    #[command(allow_negative_numbers = true)]
    Paper {
        #[command(flatten)]
        world: WorldArgs,
        #[command(flatten)]
        batch: BatchArgs,
    },
}

/// The world, the robot and the limits; each flag overrides the preset.
#[derive(Args)]
pub struct WorldArgs {
    /// Named parameter set to start from.
    #[arg(long, default_value = "paper")]
    preset: String,
    /// Room extent along x, metres.
    #[arg(long)]
    width: Option<f64>,
    /// Room extent along y, metres.
    #[arg(long)]
    length: Option<f64>,
    /// Wall height, metres.
    #[arg(long)]
    wall_height: Option<f64>,
    /// Walls carrying features, 1 to 4.
    #[arg(long, value_parser = count::<u8>)]
    walls: Option<u8>,
    /// Feature points in the world.
    #[arg(long, value_parser = count::<usize>)]
    features: Option<usize>,
    /// Camera height above the floor, metres.
    #[arg(long)]
    camera_height: Option<f64>,
    /// Vertical field of view of the panoramic camera, degrees.
    #[arg(long)]
    vfov: Option<f64>,
    /// Gaussian noise on feature positions (standard deviation, metres), per projection.
    #[arg(long)]
    noise: Option<f64>,
    /// Fraction of features removed before each projection, 0 to 1.
    #[arg(long)]
    occlusion: Option<f64>,
    /// Extra random features per projection.
    #[arg(long, value_parser = count::<usize>)]
    extra: Option<usize>,
    /// Step length, metres.
    #[arg(long)]
    step: Option<f64>,
    /// Arrival radius, metres.
    #[arg(long)]
    arrival: Option<f64>,
    /// Distance of starts and goals from the walls, metres.
    #[arg(long)]
    margin: Option<f64>,
    /// Smallest start-goal distance, metres.
    #[arg(long)]
    min_distance: Option<f64>,
    /// Failure limit: most steps.
    #[arg(long, value_parser = count::<u32>)]
    max_steps: Option<u32>,
    /// Failure limit: most empty projections in a row.
    #[arg(long, value_parser = count::<u32>)]
    max_empty: Option<u32>,
    /// Failure limit: longest path over the straight distance.
    #[arg(long)]
    max_path_ratio: Option<f64>,
}

/// How many runs, which seed, what to print.
#[derive(Args)]
pub struct BatchArgs {
    /// Runs (per condition for `paper`).
    #[arg(long, default_value = "200", value_parser = count::<usize>)]
    runs: usize,
    /// Seed of every random choice.
    #[arg(long, default_value = "1")]
    seed: u64,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Draw a few trajectories of the base configuration to this SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// A non-negative whole number; a negative one is named as such.
fn count<T: std::str::FromStr>(s: &str) -> Result<T, String> {
    if s.trim_start().starts_with('-') {
        return Err(format!("must be zero or more, got {s}"));
    }
    s.parse().map_err(|_| format!("not a whole number: {s}"))
}

impl WorldArgs {
    fn config(&self) -> Result<SimConfig> {
        let mut c = SimConfig::preset(&self.preset)?;
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut c.width, self.width);
        set(&mut c.length, self.length);
        set(&mut c.wall_height, self.wall_height);
        set(&mut c.camera_height, self.camera_height);
        set(&mut c.vfov, self.vfov.map(f64::to_radians));
        set(&mut c.noise, self.noise);
        set(&mut c.occlusion, self.occlusion);
        set(&mut c.step, self.step);
        set(&mut c.arrival_radius, self.arrival);
        set(&mut c.margin, self.margin);
        set(&mut c.min_distance, self.min_distance);
        set(&mut c.max_path_ratio, self.max_path_ratio);
        c.walls = self.walls.unwrap_or(c.walls);
        c.features = self.features.unwrap_or(c.features);
        c.extra = self.extra.unwrap_or(c.extra);
        c.max_steps = self.max_steps.unwrap_or(c.max_steps);
        c.max_empty_in_row = self.max_empty.unwrap_or(c.max_empty_in_row);
        c.validate()?;
        Ok(c)
    }
}

pub fn run(cmd: SimCommand) -> Result<()> {
    match cmd {
        SimCommand::Homing {
            world,
            batch,
            signal,
        } => homing(
            &SimConfig {
                signal,
                ..world.config()?
            },
            &batch,
        ),
        SimCommand::Paper { world, batch } => paper(&world.config()?, &batch),
    }
}

fn check_runs(batch: &BatchArgs) -> Result<()> {
    if batch.runs == 0 {
        bail!("--runs must be at least 1");
    }
    Ok(())
}

fn homing(config: &SimConfig, batch: &BatchArgs) -> Result<()> {
    check_runs(batch)?;
    let BatchSummary {
        runs,
        successes,
        success_rate,
        mean_steps,
        mean_path_ratio,
        failures,
    } = run_batch(config, batch.runs, batch.seed);
    if batch.json {
        let v = serde_json::json!({
            "signal": config.signal,
            "runs": runs,
            "successes": successes,
            "success_rate": success_rate,
            "mean_steps": mean_steps,
            "mean_path_ratio": mean_path_ratio,
            "failures": {
                "too_many_steps": failures[0],
                "empty_projections": failures[1],
                "path_too_long": failures[2],
                "empty_home": failures[3],
            },
            "seed": batch.seed,
            "config": config,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let opt = |v: Option<f64>, d: usize| v.map_or("-".into(), |x| format!("{x:.d$}"));
        println!("signal:          {}", config.signal);
        println!("runs:            {runs} (seed {})", batch.seed);
        println!(
            "success rate:    {:.1} % ({successes}/{runs})",
            success_rate * 100.0
        );
        println!("mean steps:      {}", opt(mean_steps, 1));
        println!("mean path ratio: {}", opt(mean_path_ratio, 3));
        println!(
            "failures:        {} too many steps, {} empty projections, {} path too long, {} empty home",
            failures[0], failures[1], failures[2], failures[3]
        );
    }
    plot(config, batch)
}

fn paper(config: &SimConfig, batch: &BatchArgs) -> Result<()> {
    check_runs(batch)?;
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} conditions ({elapsed})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("sim paper, {} runs each", batch.runs));
    let rows = run_paper(config, batch.runs, batch.seed, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    if batch.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", markdown_table(&rows));
    }
    plot(config, batch)
}

/// The first six runs of the batch (homed by `config.signal`), recorded and drawn.
fn plot(config: &SimConfig, batch: &BatchArgs) -> Result<()> {
    let Some(path) = &batch.plot else {
        return Ok(());
    };
    let runs: Vec<_> = (0..6)
        .map(|i| run_random(config, batch.seed, i, true))
        .collect();
    trajectories_svg(path, config, &runs).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("plot written to {}", path.display());
    Ok(())
}
