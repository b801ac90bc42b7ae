//! `cataglyph eval homing`: homing from the features of a data set with each
//! homing signal, every ordered pair, scored as in the paper's Table 4.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_app::homing_eval::evaluate_signals;
use cataglyph_app::plot::floor_chart;
use cataglyph_core::dataset::Dataset;
use cataglyph_core::Feature;
use cataglyph_features::homing::{dataset_features, HomingEvaluation};
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_homing::{ElevationBand, HomingSignal};
use cataglyph_localize::LandmarkSource;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Home every ordered pair of a data set's places; one row per (signal, detector, band).
    ///
    /// Example: cataglyph eval homing --dataset grid/ --signal all --detector all --band all,lower,deg:20 --plot homes.svg
    Homing(HomingArgs),
    /// The return ratio of a map's places: the simulated robot homes to each from rings around it.
    ///
    /// Example: cataglyph eval catchment --map maps/square-room.sqlite --signal alv-matched,alv --plot catchment.svg
    #[command(allow_negative_numbers = true)]
    Catchment(crate::catchment::CatchmentArgs),
    /// Each heading source (magnetic compass, visual fixes, fused) against the truth on rendered queries.
    ///
    /// Example: cataglyph eval compass --map maps/robot-lab.sqlite --queries 200 --json
    Compass(crate::compass::CompassArgs),
    /// The navigation benchmark: seeded start/goal pairs over the map's places (goal at least 4 edges away, start near a place at a random heading), navigated by the simulated robot; reached within 0.3 m, final distances, path ratios, the misses by cause.
    ///
    /// Example: cataglyph eval navigate --map maps/robot-lab.sqlite --runs 20 --seed 1 --json
    Navigate(crate::nav_eval::NavEvalArgs),
}

#[derive(Args)]
pub struct HomingArgs {
    /// The data set folder (database_entries.csv + dataset.json, or a plain grid with --grid-spacing).
    #[arg(long)]
    dataset: PathBuf,
    /// Read the folder as a plain grid of <x>_<y> images this many metres apart.
    #[arg(long)]
    grid_spacing: Option<f64>,
    /// mser, dog or all.
    #[arg(long, default_value = "mser")]
    detector: String,
    /// Homing signals, comma-separated: alv, alv-stable, alv-matched, scale, essential, or all.
    /// The essential signal uses every feature: its rows are the same in every band.
    #[arg(long, default_value = "alv")]
    signal: String,
    /// The landmarks alv-matched and scale home on: matches (every descriptor match) or inliers (the verified geometry's).
    #[arg(long, default_value = "matches")]
    landmarks: LandmarkSource,
    /// Elevation bands, comma-separated: all, upper, lower, deg:N.
    #[arg(long, default_value = "all")]
    band: String,
    /// The home place (its name or index), or all.
    #[arg(long, default_value = "all")]
    home: String,
    /// Print a JSON array of rows instead of the table.
    #[arg(long)]
    json: bool,
    /// Draw the places and their home vectors (first row; the chosen home, else the best) to this SVG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

struct Row {
    signal: HomingSignal,
    detector: DetectorKind,
    band: ElevationBand,
    eval: HomingEvaluation,
}

pub fn run(cmd: EvalCommand) -> Result<()> {
    match cmd {
        EvalCommand::Homing(args) => homing(args),
        EvalCommand::Catchment(args) => crate::catchment::run(args),
        EvalCommand::Compass(args) => crate::compass::run(args),
        EvalCommand::Navigate(args) => crate::nav_eval::run(args),
    }
}

fn homing(args: HomingArgs) -> Result<()> {
    let signals = HomingSignal::parse_list(&args.signal).map_err(anyhow::Error::msg)?;
    let detectors: Vec<DetectorKind> = match args.detector.as_str() {
        "all" => vec![DetectorKind::Mser, DetectorKind::Dog],
        one => vec![one.parse().map_err(anyhow::Error::msg)?],
    };
    let bands: Vec<ElevationBand> = args
        .band
        .split(',')
        .map(|b| b.parse::<ElevationBand>())
        .collect::<Result<_, _>>()?;
    let ds = match args.grid_spacing {
        Some(s) => Dataset::load_grid(&args.dataset, s, None)?,
        None => Dataset::load(&args.dataset)?,
    };
    if ds.entries.len() < 2 {
        bail!(
            "{}: homing needs at least two places, the data set has {}",
            args.dataset.display(),
            ds.entries.len()
        );
    }
    let home = match args.home.as_str() {
        "all" => None,
        id => Some(place_index(&ds, id)?),
    };
    let homes = home.map(|h| vec![h]);
    let descriptors = signals.iter().any(|s| s.needs_descriptors());
    let mut rows = Vec::new();
    for &detector in &detectors {
        let started = std::time::Instant::now();
        let features = extract(&ds, detector, descriptors)?;
        let extracted = started.elapsed();
        let bar = bar(&format!("{} pairs homed", detector.name()));
        let evals = evaluate_signals(
            &ds,
            &features,
            &signals,
            &bands,
            args.landmarks,
            homes.as_deref(),
            |done, total| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            },
        )?;
        bar.finish_and_clear();
        let tasks = evals.first().map_or(0, |e| e.eval.metrics.n);
        rows.extend(evals.into_iter().map(|e| Row {
            signal: e.signal,
            detector,
            band: e.band,
            eval: e.eval,
        }));
        eprintln!(
            "{}: features of {} images in {:.2} s; {} signal(s) x {} band(s) x {} tasks homed in {:.3} s",
            detector.name(),
            ds.entries.len(),
            extracted.as_secs_f64(),
            signals.len(),
            bands.len(),
            tasks,
            (started.elapsed() - extracted).as_secs_f64()
        );
    }
    // Signals outer, then detectors, then bands: the default (one signal) is
    // today's order.
    rows.sort_by_key(|r| signals.iter().position(|&s| s == r.signal));
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                let m = &r.eval.metrics;
                serde_json::json!({
                    "signal": r.signal.name(),
                    "detector": r.detector.name(),
                    "band": r.band.to_string(),
                    "mean": m.mean,
                    "median": m.median,
                    "std": m.std,
                    "score": m.score,
                    "best_home": ds.entries[m.best_home].name(),
                    "n": m.n,
                    "missing": m.missing,
                    "le90": m.le90,
                    "le10": m.le10,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("| signal | detector | band | mean | median | std | score | best home | n | <= 90 deg | <= 10 deg |");
        println!("|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|");
        for r in &rows {
            let m = &r.eval.metrics;
            println!(
                "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.4} | {} | {} | {:.1} % | {:.1} % |",
                r.signal,
                r.detector.name().to_uppercase(),
                r.band,
                m.mean,
                m.median,
                m.std,
                m.score,
                ds.entries[m.best_home].name(),
                m.n,
                m.le90 * 100.0,
                m.le10 * 100.0
            );
        }
    }
    if let Some(path) = &args.plot {
        let first = &rows[0];
        let h = home.unwrap_or(first.eval.metrics.best_home);
        plot_home_vectors(
            path,
            &ds,
            &first.eval,
            h,
            &format!(
                "{} {} {}",
                first.signal,
                first.detector.name().to_uppercase(),
                first.band
            ),
        )
        .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("plot written to {}", path.display());
    }
    Ok(())
}

fn place_index(ds: &Dataset, id: &str) -> Result<usize> {
    if let Some(i) = ds.entries.iter().position(|e| e.name() == id) {
        return Ok(i);
    }
    match id.parse::<usize>() {
        Ok(i) if i < ds.entries.len() => Ok(i),
        _ => bail!("no place '{id}' in the data set (names are the image files without extension)"),
    }
}

/// A progress bar on stderr over `what`.
fn bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({elapsed}, {eta} left)")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// The features of every image of `ds`, with descriptors when a signal
/// matches them (the plain ALV needs bearings only).
fn extract(ds: &Dataset, detector: DetectorKind, descriptors: bool) -> Result<Vec<Vec<Feature>>> {
    let bar = bar(&format!("{} features of images", detector.name()));
    bar.set_length(ds.entries.len() as u64);
    let ex = Extractor {
        descriptors,
        ..Extractor::new(detector)
    };
    let f = dataset_features(ds, &ex, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    Ok(f)
}

/// The paper's Figures 8, 10 and 11: each place a circle, and from each a line
/// along its computed home vector towards `home` (filled red).
fn plot_home_vectors(
    path: &Path,
    ds: &Dataset,
    eval: &HomingEvaluation,
    home: usize,
    title: &str,
) -> Result<()> {
    let pts: Vec<(f64, f64)> = ds.entries.iter().map(|e| (e.pose.x, e.pose.y)).collect();
    let (min_x, max_x) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (min_y, max_y) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    // Lines as long as 0.4 of the smallest distance between two places.
    let mut step = f64::MAX;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            let d = (a.0 - b.0).hypot(a.1 - b.1);
            if d > 0.0 {
                step = step.min(d);
            }
        }
    }
    let len = 0.4 * step;
    let pad = step.max(0.1);
    let (w, h) = (max_x - min_x + 2.0 * pad, max_y - min_y + 2.0 * pad);
    let scale = 700.0 / w.max(h);
    let root = SVGBackend::new(path, ((w * scale) as u32 + 60, (h * scale) as u32 + 80))
        .into_drawing_area();
    root.fill(&WHITE)?;
    let caption = format!("{title}: home vectors towards {}", ds.entries[home].name());
    let mut chart = floor_chart(
        &root,
        &caption,
        min_x - pad..max_x + pad,
        min_y - pad..max_y + pad,
    )?;
    for t in eval.tasks.iter().filter(|t| t.to == home) {
        let (x, y) = pts[t.from];
        if let Some(d) = t.computed {
            let colour = if t.error_deg() <= 90.0 {
                BLUE
            } else {
                RGBColor(200, 60, 60)
            };
            chart.draw_series(LineSeries::new(
                [(x, y), (x + len * d.cos(), y + len * d.sin())],
                colour.stroke_width(2),
            ))?;
        }
    }
    chart.draw_series(
        pts.iter()
            .map(|&p| Circle::new(p, 4, BLACK.stroke_width(1))),
    )?;
    chart.draw_series([Circle::new(pts[home], 7, RED.filled())])?;
    root.present()?;
    Ok(())
}
