//! `cataglyph eval homing`: ALV homing from the features of a data set, every
//! ordered pair, scored as in the paper's Table 4.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_app::plot::floor_chart;
use cataglyph_core::dataset::Dataset;
use cataglyph_core::Feature;
use cataglyph_features::homing::{dataset_features, evaluate, HomingEvaluation};
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_homing::ElevationBand;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Home every ordered pair of a data set's places; one row per (detector, band).
    ///
    /// Example: cataglyph eval homing --dataset grid/ --detector all --band all,lower,deg:20 --plot homes.svg
    Homing(HomingArgs),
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
    detector: DetectorKind,
    band: ElevationBand,
    eval: HomingEvaluation,
}

pub fn run(cmd: EvalCommand) -> Result<()> {
    let EvalCommand::Homing(args) = cmd;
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
    let mut rows = Vec::new();
    for &detector in &detectors {
        let started = std::time::Instant::now();
        let features = extract(&ds, detector)?;
        let extracted = started.elapsed();
        for &band in &bands {
            let eval = evaluate(&ds, &features, band, homes.as_deref())
                .with_context(|| "no homing task: every place is at the same position")?;
            rows.push(Row {
                detector,
                band,
                eval,
            });
        }
        eprintln!(
            "{}: features of {} images in {:.2} s; {} band(s) x {} tasks homed in {:.3} s",
            detector.name(),
            ds.entries.len(),
            extracted.as_secs_f64(),
            bands.len(),
            rows.last().map_or(0, |r| r.eval.metrics.n),
            (started.elapsed() - extracted).as_secs_f64()
        );
    }
    if args.json {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                let m = &r.eval.metrics;
                serde_json::json!({
                    "detector": r.detector.name(),
                    "band": r.band.to_string(),
                    "mean": m.mean,
                    "median": m.median,
                    "std": m.std,
                    "score": m.score,
                    "best_home": ds.entries[m.best_home].name(),
                    "n": m.n,
                    "le90": m.le90,
                    "le10": m.le10,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("| detector | band | mean | median | std | score | best home | n | <= 90 deg | <= 10 deg |");
        println!("|---|---|---:|---:|---:|---:|---|---:|---:|---:|");
        for r in &rows {
            let m = &r.eval.metrics;
            println!(
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.4} | {} | {} | {:.1} % | {:.1} % |",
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
            &format!("{} {}", first.detector.name().to_uppercase(), first.band),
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

fn extract(ds: &Dataset, detector: DetectorKind) -> Result<Vec<Vec<Feature>>> {
    let bar = ProgressBar::new(ds.entries.len() as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} images ({elapsed}, {eta} left)")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("{} features", detector.name()));
    // Homing needs bearings only: no descriptors.
    let ex = Extractor {
        descriptors: false,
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
