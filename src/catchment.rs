//! `cataglyph eval catchment`: the return ratio of a map's places under each
//! homing signal, the simulated robot homing from rings around each place.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use cataglyph_app::catchment::{measure, plot_place, CatchmentOptions};
use cataglyph_app::world::scene_of;
use cataglyph_homing::HomingSignal;
use cataglyph_localize::LandmarkSource;
use clap::Args;

use crate::navigate::RecognitionArgs;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Args)]
pub struct CatchmentArgs {
    /// The map (its places need poses: a map built from a rendered grid).
    #[arg(long)]
    map: PathBuf,
    /// The rendered world to run in (default: the one the map was rendered in).
    #[arg(long)]
    world: Option<String>,
    /// Homing signals, comma-separated: alv, alv-stable, alv-matched, scale, essential, or all.
    #[arg(long, default_value = "alv-matched")]
    signal: String,
    /// The landmarks alv-matched and scale home on: matches or inliers.
    #[arg(long, default_value = "matches")]
    landmarks: LandmarkSource,
    /// The outermost ring of starts, metres.
    #[arg(long, default_value = "1.5")]
    radius: f64,
    /// The innermost ring and the distance between rings, metres.
    #[arg(long, default_value = "0.25")]
    ring_step: f64,
    /// Starts on each ring.
    #[arg(long, default_value = "8")]
    per_ring: u32,
    /// The places to measure, comma-separated names (default: every place).
    #[arg(long)]
    places: Option<String>,
    /// A start has returned when the robot ends this close to the place, metres.
    #[arg(long, default_value = "0.15")]
    returned_within: f64,
    /// Seed of the starts and of the simulated robot's noise.
    #[arg(long, default_value = "1")]
    seed: u64,
    /// Print a JSON array of rows instead of the table.
    #[arg(long)]
    json: bool,
    /// Draw the starts of one place (--plot-place, default the first) with the first signal to this SVG.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The place drawn by --plot.
    #[arg(long)]
    plot_place: Option<String>,
    #[command(flatten)]
    recognition: RecognitionArgs,
}

pub fn run(args: CatchmentArgs) -> Result<()> {
    let session = args.recognition.open(&args.map)?;
    let (world, dir) = session.sim_world(args.world.as_deref())?;
    let scene = Arc::new(scene_of(&world, dir.as_deref())?);
    let places = match &args.places {
        None => None,
        Some(list) => Some(
            list.split(',')
                .map(|name| Ok(session.places.resolve(name.trim())?.id))
                .collect::<Result<Vec<_>>>()?,
        ),
    };
    let options = CatchmentOptions {
        signals: HomingSignal::parse_list(&args.signal).map_err(anyhow::Error::msg)?,
        landmarks: args.landmarks,
        radius: args.radius,
        ring_step: args.ring_step,
        per_ring: args.per_ring,
        places,
        returned_within: args.returned_within,
        seed: args.seed,
    };
    let drawn_place = match (&args.plot, &args.plot_place) {
        (None, Some(_)) => bail!("--plot-place needs --plot"),
        (None, None) => None,
        (Some(_), Some(name)) => Some(session.places.resolve(name)?.name.clone()),
        (Some(_), None) => None,
    };
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template(
            "catchment [{bar:30}] {pos}/{len} homing runs ({elapsed}, {eta} left)",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let catchment = measure(&session, &world, &scene, &options, |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    eprintln!(
        "{} homing runs in {:.1} s",
        catchment.starts.len(),
        started.elapsed().as_secs_f64()
    );
    if args.json {
        println!("{}", serde_json::to_string_pretty(&catchment.rows)?);
    } else {
        let opt = |v: Option<f64>, d: usize| v.map_or("-".into(), |x| format!("{x:.d$}"));
        println!(
            "| place | signal | starts | returned | return ratio | mean path ratio | mean steps |"
        );
        println!("|---|---|---:|---:|---:|---:|---:|");
        for r in &catchment.rows {
            println!(
                "| {} | {} | {} | {} | {:.3} | {} | {} |",
                r.place,
                r.signal,
                r.starts,
                r.returned,
                r.return_ratio,
                opt(r.mean_path_ratio, 2),
                opt(r.mean_steps, 1)
            );
        }
    }
    if let Some(path) = &args.plot {
        let name = match drawn_place {
            Some(n) => n,
            None => catchment
                .starts
                .first()
                .map(|s| s.place.clone())
                .context("no start to draw")?,
        };
        plot_place(
            path,
            &session,
            &world,
            &catchment,
            &name,
            options.signals[0],
            options.returned_within,
        )?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(())
}
