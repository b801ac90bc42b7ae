//! `cataglyph map`: build place-signature maps from data sets, and look into them.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_core::dataset::{Dataset, DatasetEntry, DatasetInfo, ENTRIES_FILE, INFO_FILE};
use cataglyph_core::{Feature, Pose2, Signature};
use cataglyph_features::{DetectorKind, Extractor, GrayImage, Region, RegionOrientation};
use cataglyph_localize::vocabulary::{VocabularyConfig, FORMAT};
use cataglyph_localize::{Duplicates, PlaceRecognizer, RecognizerConfig};
use cataglyph_map::export::{write_json, MapSummary};
use cataglyph_map::{EdgeRule, Map, MapWriter, NewPlace, Provenance, StoredVocabulary};
use cataglyph_nav::camera::keys;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

#[derive(Subcommand)]
pub enum MapCommand {
    /// A map from a data set of panoramas: one place per image, its features
    /// with SIFT descriptors, the edges of the place graph and a visual vocabulary.
    ///
    /// Example: cataglyph map build --dataset grid/ --out maps/lab.sqlite --edges grid
    Build(BuildArgs),
    /// What a map holds: places, features, edges, vocabulary, how it was made.
    ///
    /// Example: cataglyph map info maps/lab.sqlite --json
    Info {
        /// The map file.
        map: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// The whole map as JSON, for people and other tools (angles in degrees).
    ///
    /// Example: cataglyph map export maps/lab.sqlite --out lab.json
    Export {
        /// The map file.
        map: PathBuf,
        /// Where to write the JSON.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The settings of `cataglyph map build`.
#[derive(Args)]
pub struct BuildArgs {
    /// The data set: a folder with dataset.json (the image geometry) and
    /// database_entries.csv (the poses), as `cataglyph render grid` writes it. A
    /// folder with dataset.json and images only gives places without poses
    /// (then only `--edges none` works).
    #[arg(long)]
    dataset: PathBuf,
    /// The map file to write; it must not exist.
    #[arg(long)]
    out: PathBuf,
    /// mser or dog.
    #[arg(long, default_value = "mser")]
    detector: DetectorKind,
    /// Edges of the place graph: grid (the four neighbours of a regular grid),
    /// knn:K (each place to its K nearest), radius:M (every pair at most M
    /// metres apart) or none.
    #[arg(long, default_value = "grid", value_parser = parse_edges)]
    edges: Edges,
    /// Words of the visual vocabulary (about; a tree of branching at most 10
    /// and the fewest levels that reach this many leaves).
    #[arg(long, default_value = "1000", value_parser = clap::value_parser!(u32).range(2..=1_000_000))]
    vocabulary_words: u32,
    /// Keep at most this many features per place: the strongest DoG responses,
    /// or the largest MSER regions (default: all).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    max_features: Option<u32>,
    /// Store every detected feature. By default, of the regions MSER reports
    /// several times (nearly the same bearing and size: a nested family) only
    /// the first is kept, as the localiser would keep it
    /// (`RecognizerConfig::duplicates`), so the map is smaller and loses nothing.
    #[arg(long)]
    keep_duplicates: bool,
    /// How MSER regions are turned for their descriptors: radial (in a mirror
    /// image, away from its centre, so a place is recognised at any heading)
    /// or upright (as in the image; the two agree for panoramas).
    #[arg(long, default_value = "radial")]
    orientation: RegionOrientation,
    /// Worker threads for the feature extraction (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// How `map build` joins places.
#[derive(Debug, Clone, Copy)]
pub enum Edges {
    /// No edges.
    None,
    /// Edges from the poses by a rule.
    Rule(EdgeRule),
}

impl std::fmt::Display for Edges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::Rule(EdgeRule::Grid) => f.write_str("grid"),
            Self::Rule(EdgeRule::Knn(k)) => write!(f, "knn:{k}"),
            Self::Rule(EdgeRule::Radius(m)) => write!(f, "radius:{m}"),
        }
    }
}

fn parse_edges(s: &str) -> Result<Edges, String> {
    if s == "none" {
        return Ok(Edges::None);
    }
    s.parse::<EdgeRule>()
        .map(Edges::Rule)
        .map_err(|_| "expected grid, knn:K (K >= 1), radius:M (M > 0 metres) or none".to_string())
}

pub fn run(cmd: MapCommand) -> Result<()> {
    match cmd {
        MapCommand::Build(args) => build(&args),
        MapCommand::Info { map, json } => {
            let summary = MapSummary::of(&Map::open(&map)?);
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                print!("{}", summary.to_text());
            }
            Ok(())
        }
        MapCommand::Export { map, out } => {
            let map = Map::open(&map)?;
            let file = std::fs::File::create(&out).with_context(|| format!("{}", out.display()))?;
            let mut writer = BufWriter::new(file);
            write_json(&map, &mut writer)?;
            writer
                .flush()
                .with_context(|| format!("{}", out.display()))?;
            eprintln!("wrote {} places to {}", map.places().len(), out.display());
            Ok(())
        }
    }
}

/// A data set as `map build` reads it: the images, with their poses if the
/// data set has them, and `dataset.json` as written.
struct Source {
    dataset: Dataset,
    /// Whether the entries' poses are real (`database_entries.csv` was there).
    posed: bool,
    /// `dataset.json` as JSON, whole.
    info: serde_json::Value,
}

fn load_source(dir: &Path) -> Result<Source> {
    if !dir.is_dir() {
        bail!("{}: no such data set folder", dir.display());
    }
    let info_path = dir.join(INFO_FILE);
    if !info_path.is_file() {
        bail!(
            "{}: not a data set (no {INFO_FILE} with the image geometry)",
            dir.display()
        );
    }
    let text = std::fs::read_to_string(&info_path)
        .with_context(|| format!("reading {}", info_path.display()))?;
    let info: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not JSON", info_path.display()))?;
    if dir.join(ENTRIES_FILE).is_file() {
        let dataset = Dataset::load(dir)?;
        return Ok(Source {
            dataset,
            posed: true,
            info,
        });
    }
    // Images only: every image file of the folder, by name, without a pose.
    let parsed: DatasetInfo = serde_json::from_value(info.clone())
        .with_context(|| format!("{}: not a data set description", info_path.display()))?;
    parsed
        .geometry
        .validate()
        .with_context(|| info_path.display().to_string())?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| PathBuf::from(e.file_name())))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| IMAGES.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: the data set holds no image", dir.display());
    }
    let dataset = Dataset {
        root: dir.to_path_buf(),
        info: parsed,
        entries: files
            .into_iter()
            .map(|file| DatasetEntry {
                pose: Pose2::new(0.0, 0.0, 0.0),
                z: 0.0,
                file,
            })
            .collect(),
    };
    Ok(Source {
        dataset,
        posed: false,
        info,
    })
}

/// Image file extensions of a data set without an entries file.
const IMAGES: &[&str] = &["png", "jpg", "jpeg", "bmp", "pgm", "ppm", "tif", "tiff"];

/// The vocabulary tree for about `words` words: branching at most 10, the
/// fewest levels whose leaves reach `words`.
fn vocabulary_config(words: u32) -> VocabularyConfig {
    let words = f64::from(words.max(2));
    let depth = (words.log10().ceil() as usize).max(1);
    // The smallest branching with branching^depth >= words (10 at most, since
    // 10^depth >= words); the epsilon keeps exact powers exact.
    let branching = ((words.powf(1.0 / depth as f64) - 1e-9).ceil() as usize).clamp(2, 10);
    VocabularyConfig {
        branching,
        depth,
        ..VocabularyConfig::default()
    }
}

/// At most `max` of the features, the most salient (DoG: strongest response;
/// MSER: largest region), in their detection order.
fn strongest(
    located: Vec<(Region, Feature)>,
    kind: DetectorKind,
    max: Option<u32>,
) -> Vec<Feature> {
    let Some(max) = max.map(|m| m as usize).filter(|&m| m < located.len()) else {
        return located.into_iter().map(|(_, f)| f).collect();
    };
    let salience = |r: &Region| match kind {
        DetectorKind::Dog => r.response,
        DetectorKind::Mser => r.area,
    };
    let mut order: Vec<usize> = (0..located.len()).collect();
    // Stable: equal salience keeps the detection order.
    order.sort_by(|&a, &b| salience(&located[b].0).total_cmp(&salience(&located[a].0)));
    let mut keep = vec![false; located.len()];
    for &i in &order[..max] {
        keep[i] = true;
    }
    located
        .into_iter()
        .zip(keep)
        .filter_map(|((_, f), k)| k.then_some(f))
        .collect()
}

/// How `map build` drops duplicate features: as the localiser's default does,
/// unless `--keep-duplicates`.
fn dedup(args: &BuildArgs) -> Option<Duplicates> {
    if args.keep_duplicates {
        None
    } else {
        RecognizerConfig::default().duplicates
    }
}

/// The located features less every later duplicate of an earlier one
/// ([`Duplicates::distinct`]), regions kept with their features.
/// A progress bar on standard error when it is a terminal, hidden otherwise.
fn progress(len: usize, what: &str) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    ProgressBar::with_draw_target(Some(len as u64), target).with_style(
        ProgressStyle::with_template(&format!(
            "{what} [{{bar:30}}] {{pos}}/{{len}} ({{elapsed}}, {{eta}} left)"
        ))
        .expect("static template")
        .progress_chars("=> "),
    )
}

fn build(args: &BuildArgs) -> Result<()> {
    let source = load_source(&args.dataset)?;
    let ds = &source.dataset;
    if let Edges::Rule(rule) = args.edges {
        if !source.posed {
            bail!(
                "{}: the data set has no poses (no {ENTRIES_FILE}), and --edges {} needs them; use --edges none",
                args.dataset.display(),
                Edges::Rule(rule)
            );
        }
    }
    let mut names = std::collections::HashSet::new();
    for e in &ds.entries {
        if !names.insert(e.name()) {
            bail!(
                "{}: two images are named '{}' (a place is named after its image without the extension)",
                args.dataset.display(),
                e.name()
            );
        }
    }
    let extractor = Extractor {
        orientation: args.orientation,
        ..Extractor::new(args.detector)
    };
    let vocabulary = vocabulary_config(args.vocabulary_words);
    let heights: Vec<f64> = ds.entries.iter().map(|e| e.z).collect();
    let camera_height =
        (source.posed && heights.iter().all(|&z| z == heights[0])).then(|| heights[0]);
    let parameters = serde_json::json!({
        keys::EXTRACTOR: extractor,
        keys::DATASET: source.info,
        keys::CAMERA_HEIGHT: camera_height,
        "max_features": args.max_features,
        "duplicates": dedup(args).map(|d| serde_json::json!({
            "angle_deg": d.angle.to_degrees(),
            "scale_ratio": d.scale_ratio,
        })),
        "edges": args.edges.to_string(),
        "vocabulary": {
            "format": FORMAT,
            "branching": vocabulary.branching,
            "depth": vocabulary.depth,
            "iterations": vocabulary.iterations,
            "max_training": vocabulary.max_training,
            "seed": vocabulary.seed,
        },
    });
    let writer = MapWriter::create(
        &args.out,
        &Provenance::new(args.detector.name(), parameters),
    )?;
    // The map is written only by this run from here on: a failure removes it
    // (an interrupted build leaves a file that never loads, see the map crate).
    match fill(writer, args, &source, &extractor, &vocabulary) {
        Ok(summary) => {
            eprintln!("{summary}");
            Ok(())
        }
        Err(e) => {
            for suffix in ["", "-journal"] {
                let mut p = args.out.clone().into_os_string();
                p.push(suffix);
                let _ = std::fs::remove_file(PathBuf::from(p));
            }
            Err(e)
        }
    }
}

/// Extracts the features of every image and writes the places, edges and
/// vocabulary; returns the line that says what was written.
fn fill(
    mut writer: MapWriter,
    args: &BuildArgs,
    source: &Source,
    extractor: &Extractor,
    vocabulary: &VocabularyConfig,
) -> Result<String> {
    let ds = &source.dataset;
    let geometry = &ds.info.geometry;
    let duplicates = dedup(args);
    let bar = progress(ds.entries.len(), "features");
    let features: Vec<Vec<Feature>> = crate::render::with_threads(args.threads, || {
        (0..ds.entries.len())
            .into_par_iter()
            .map(|i| {
                let path = ds.image_path(i);
                let img = GrayImage::load(&path)?;
                let located = extractor
                    .located(&img, geometry)
                    .with_context(|| path.display().to_string())?;
                bar.inc(1);
                let located = match duplicates {
                    Some(d) => {
                        let kept = d.kept(&located, |(_, f)| f);
                        let mut located = located.into_iter().map(Some).collect::<Vec<_>>();
                        kept.into_iter().filter_map(|i| located[i].take()).collect()
                    }
                    None => located,
                };
                Ok(strongest(
                    located,
                    extractor.detector.kind,
                    args.max_features,
                ))
            })
            .collect::<Vec<Result<_>>>()
            // The first failure in the data set's order, whichever thread met
            // one first: the same error every run.
            .into_iter()
            .collect::<Result<Vec<_>>>()
    })?;
    bar.finish_and_clear();

    let mut signatures = Vec::with_capacity(features.len());
    let mut posed = Vec::new();
    for (entry, features) in ds.entries.iter().zip(features) {
        let mut place =
            NewPlace::new(entry.name(), features).with_image(entry.file.display().to_string());
        if source.posed {
            place = place.with_pose(entry.pose).with_compass(entry.pose.heading);
        }
        let id = writer.add_place(&place)?;
        if source.posed {
            posed.push((id, entry.pose));
        }
        signatures.push(Signature::new(id, place.name, place.features));
    }
    let feature_count: usize = signatures.iter().map(|s| s.features.len()).sum();

    let edges = match args.edges {
        Edges::None => Vec::new(),
        Edges::Rule(rule) => rule.edges(&posed),
    };
    for e in &edges {
        writer.add_edge(e.a, e.b, e.weight)?;
    }

    let recognizer = PlaceRecognizer::new(signatures, RecognizerConfig::default())?;
    let words = match recognizer.train_vocabulary(vocabulary) {
        Ok(v) => {
            writer.set_vocabulary(&StoredVocabulary {
                format: FORMAT.into(),
                words: v.words() as u64,
                data: v.to_bytes(),
            })?;
            v.words()
        }
        Err(e) => {
            eprintln!("warning: no vocabulary ({e}); localize will verify every place");
            0
        }
    };
    let path = writer.finish()?;
    Ok(format!(
        "wrote {}: {} places, {} {} features, {} edges, {} vocabulary words",
        path.display(),
        ds.entries.len(),
        feature_count,
        extractor.detector.kind,
        edges.len(),
        words
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vocabulary_sizes() {
        let shape = |w| {
            let c = vocabulary_config(w);
            (c.branching, c.depth)
        };
        assert_eq!(shape(10_000), (10, 4));
        assert_eq!(shape(1000), (10, 3));
        assert_eq!(shape(500), (8, 3));
        assert_eq!(shape(100), (10, 2));
        assert_eq!(shape(20), (5, 2));
        assert_eq!(shape(2), (2, 1));
    }

    #[test]
    fn edge_rules_parse() {
        assert!(matches!(parse_edges("none"), Ok(Edges::None)));
        assert!(matches!(
            parse_edges("knn:3"),
            Ok(Edges::Rule(EdgeRule::Knn(3)))
        ));
        assert_eq!(parse_edges("radius:1.5").unwrap().to_string(), "radius:1.5");
        assert!(parse_edges("mesh").unwrap_err().contains("knn:K"));
    }
}
