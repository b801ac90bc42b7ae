//! Place-signature maps from data sets of panoramas: one place per image, its
//! features with SIFT descriptors (duplicates dropped as the localiser drops
//! them, at most the strongest N), the edges of the place graph by a rule, a
//! visual vocabulary trained on the map's own descriptors, and the provenance
//! that says how the map was made.
//!
//! ```no_run
//! use cataglyph_app::mapbuild::{build_map, BuildOptions};
//! # fn main() -> anyhow::Result<()> {
//! let built = build_map(
//!     "grid/".as_ref(),
//!     "lab.sqlite".as_ref(),
//!     &BuildOptions::default(),
//!     &|done, total| eprintln!("{done}/{total}"),
//! )?;
//! println!("{built}");
//! # Ok(()) }
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{bail, Context, Result};
use cataglyph_core::dataset::{
    Dataset, DatasetEntry, DatasetInfo, ImageSource, ENTRIES_FILE, INFO_FILE,
};
use cataglyph_core::stability::StabilityModel;
use cataglyph_core::{Feature, PlaceId, Pose2, Signature, Strip, StripSampler, StripSpec};
use cataglyph_features::{
    load_gray, DetectorKind, Extractor, Photometric, RegionOrientation, Selection,
};
use cataglyph_localize::vocabulary::{VocabularyConfig, FORMAT};
use cataglyph_localize::{stability_marks, Duplicates, PlaceRecognizer, RecognizerConfig};
use cataglyph_map::{
    DuplicatesRecord, Edge, EdgeRule, MapProvenance, MapWriter, NewPlace, StoredVocabulary,
    VocabularyRecord,
};
use rayon::prelude::*;

use crate::world::{load_world, unreachable_places, with_threads};

/// How to build a map (`cataglyph map build`'s flags).
#[derive(Debug, Clone, Copy)]
pub struct BuildOptions {
    /// The detector.
    pub detector: DetectorKind,
    /// How places are joined.
    pub edges: Edges,
    /// Words of the visual vocabulary (about; a tree of branching at most 10
    /// and the fewest levels that reach this many leaves).
    pub vocabulary_words: u32,
    /// At most this many features per place: the strongest DoG responses, or
    /// the largest MSER regions (`None`: all).
    pub max_features: Option<u32>,
    /// Store every detected feature, MSER's nested duplicates too.
    pub keep_duplicates: bool,
    /// How MSER regions are turned for their descriptors.
    pub orientation: RegionOrientation,
    /// The grey levels the detector sees (stored with the map's extractor,
    /// so that its live panoramas are mapped the same way).
    pub photometric: Photometric,
    /// Worker threads for the feature extraction (`None`: all cores).
    pub threads: Option<usize>,
    /// What to do with a place of a rendered data set that the robot cannot
    /// use (closer to a wall or a box than its radius, or walled in:
    /// [`crate::world::unreachable_places`]).
    pub unreachable: Unreachable,
}

/// What `map build` does with a place that the robot cannot use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unreachable {
    /// Keep it, with a warning (the default).
    Warn,
    /// Refuse the data set (`--strict`).
    Refuse,
    /// Leave it out of the map, with a warning (`--skip-unreachable`).
    Skip,
}

impl Default for BuildOptions {
    /// MSER, grid edges, 1000 words, every feature but duplicates, radial
    /// orientation, linear grey levels, all cores: `map build`'s defaults.
    fn default() -> Self {
        Self {
            detector: DetectorKind::Mser,
            edges: Edges::Rule(EdgeRule::Grid),
            vocabulary_words: 1000,
            max_features: None,
            keep_duplicates: false,
            orientation: RegionOrientation::Radial,
            photometric: Photometric::Linear,
            threads: None,
            unreachable: Unreachable::Warn,
        }
    }
}

/// What a build wrote.
#[derive(Debug, Clone)]
pub struct Built {
    /// The map file.
    pub path: PathBuf,
    /// Places written.
    pub places: usize,
    /// Features written, all places together.
    pub features: usize,
    /// The detector.
    pub detector: DetectorKind,
    /// Edges written.
    pub edges: usize,
    /// Words of the vocabulary (0: none could be trained).
    pub words: usize,
    /// The stability marks and model (`None`: a map without edges).
    pub stability: Option<Stability>,
    /// What went less well than asked, one line each.
    pub warnings: Vec<String>,
}

impl std::fmt::Display for Built {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {}: {} places, {} {} features, {} edges, {} vocabulary words",
            self.path.display(),
            self.places,
            self.features,
            self.detector,
            self.edges,
            self.words
        )?;
        if let Some(st) = &self.stability {
            write!(
                f,
                ", {} features stable (the model calls {} stable, {:.1} % agree)",
                st.stable,
                st.predicted,
                100.0 * st.accuracy
            )?;
        }
        Ok(())
    }
}

/// How a map's places are joined.
#[derive(Debug, Clone, Copy)]
pub enum Edges {
    /// No edges.
    None,
    /// Edges from the poses by a rule.
    Rule(EdgeRule),
    /// A recorded route (`map record`): each place to the one recorded after
    /// it, and two places at most `within` metres apart (by their poses)
    /// whose signatures verify against each other (the essential matrix
    /// with the localiser's inliers), so that where the route comes back
    /// the graph closes a loop.
    Route {
        /// Metres.
        within: f64,
    },
}

/// How far apart `--edges route` looks for places that close a loop, metres.
pub const ROUTE_LOOP_RADIUS: f64 = 1.5;

impl std::fmt::Display for Edges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => f.write_str("none"),
            Self::Rule(EdgeRule::Grid) => f.write_str("grid"),
            Self::Rule(EdgeRule::Knn(k)) => write!(f, "knn:{k}"),
            Self::Rule(EdgeRule::Radius(m)) => write!(f, "radius:{m}"),
            Self::Route { within } => write!(f, "route:{within}"),
        }
    }
}

impl std::str::FromStr for Edges {
    type Err = String;

    /// `grid`, `knn:K`, `radius:M`, `route[:M]` or `none`.
    fn from_str(s: &str) -> Result<Self, String> {
        let expected = || {
            "expected grid, knn:K (K >= 1), radius:M (M > 0 metres), route[:M] or none".to_string()
        };
        match s.split_once(':') {
            None if s == "none" => return Ok(Edges::None),
            None if s == "route" => {
                return Ok(Edges::Route {
                    within: ROUTE_LOOP_RADIUS,
                })
            }
            Some(("route", m)) => {
                return m
                    .parse::<f64>()
                    .ok()
                    .filter(|m| m.is_finite() && *m >= 0.0)
                    .map(|within| Edges::Route { within })
                    .ok_or_else(expected)
            }
            _ => {}
        }
        s.parse::<EdgeRule>()
            .map(Edges::Rule)
            .map_err(|_| expected())
    }
}

/// A data set as `map build` reads it: the images, with their poses if the
/// data set has them.
struct Source {
    dataset: Dataset,
    /// Whether the entries' poses are real (`database_entries.csv` was there).
    posed: bool,
}

/// The places of a rendered data set that the robot cannot use, by
/// `what`: warnings (a place left out says so), or the refusal. A data set
/// of other images, or whose world cannot be loaded here, is not checked
/// (a warning says why for the latter).
fn standing(dir: &Path, source: &mut Source, what: Unreachable) -> Result<Vec<String>> {
    let Some(ImageSource::Rendered { world, .. }) = &source.dataset.info.source else {
        return Ok(Vec::new());
    };
    if !source.posed {
        return Ok(Vec::new());
    }
    let world = match load_world(world) {
        Ok((w, _)) => w,
        Err(e) => {
            return Ok(vec![format!(
                "which places the robot can use is not checked: {e:#}"
            )])
        }
    };
    let places: Vec<(String, f64, f64)> = source
        .dataset
        .entries
        .iter()
        .map(|e| {
            let p = e.truth.unwrap_or(e.pose);
            (e.name(), p.x, p.y)
        })
        .collect();
    let bad = unreachable_places(&world, &places)?;
    match what {
        Unreachable::Refuse if !bad.is_empty() => bail!(
            "{}: {} places are unreachable (--strict): {}",
            dir.display(),
            bad.len(),
            bad[0]
        ),
        Unreachable::Refuse | Unreachable::Warn => {
            Ok(bad.iter().map(ToString::to_string).collect())
        }
        Unreachable::Skip => {
            source
                .dataset
                .entries
                .retain(|e| !bad.iter().any(|u| u.name == e.name()));
            Ok(bad.iter().map(|u| format!("{u}; left out")).collect())
        }
    }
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
        });
    }
    // Images only: every image file of the folder, by name, without a pose.
    let parsed: DatasetInfo = serde_json::from_value(info)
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
                truth: None,
            })
            .collect(),
    };
    Ok(Source {
        dataset,
        posed: false,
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

/// How `map build` drops duplicate features: as the localiser's default does,
/// unless `--keep-duplicates`.
fn dedup(options: &BuildOptions) -> Option<Duplicates> {
    if options.keep_duplicates {
        None
    } else {
        RecognizerConfig::default().duplicates
    }
}

/// Builds the map `out` (which must not exist) from the data set `dataset`;
/// `progress(done, total)` after each image. A failure removes the file.
pub fn build_map(
    dataset: &Path,
    out: &Path,
    options: &BuildOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Built> {
    let mut source = load_source(dataset)?;
    let early = standing(dataset, &mut source, options.unreachable)?;
    let ds = &source.dataset;
    if !matches!(options.edges, Edges::None) && !source.posed {
        bail!(
            "{}: the data set has no poses (no {ENTRIES_FILE}), and --edges {} needs them; use --edges none",
            dataset.display(),
            options.edges
        );
    }
    let mut names = std::collections::HashSet::new();
    for e in &ds.entries {
        if !names.insert(e.name()) {
            bail!(
                "{}: two images are named '{}' (a place is named after its image without the extension)",
                dataset.display(),
                e.name()
            );
        }
    }
    let extractor = Extractor {
        orientation: options.orientation,
        photometric: options.photometric,
        selection: Selection {
            duplicates: dedup(options),
            max_features: options.max_features,
        },
        ..Extractor::new(options.detector)
    };
    let vocabulary = vocabulary_config(options.vocabulary_words);
    let heights: Vec<f64> = ds.entries.iter().map(|e| e.z).collect();
    let camera_height =
        (source.posed && heights.iter().all(|&z| z == heights[0])).then(|| heights[0]);
    let made = MapProvenance {
        camera_height,
        dataset: Some(ds.info.clone()),
        duplicates: extractor.selection.duplicates.map(DuplicatesRecord::from),
        edges: Some(options.edges.to_string()),
        extractor: Some(serde_json::to_value(extractor).context("the extractor as JSON")?),
        max_features: extractor.selection.max_features,
        strip: Some(StripSpec::default()),
        vocabulary: Some(VocabularyRecord {
            branching: vocabulary.branching,
            depth: vocabulary.depth,
            format: FORMAT.into(),
            iterations: vocabulary.iterations,
            max_training: vocabulary.max_training,
            seed: vocabulary.seed,
        }),
    };
    let writer = MapWriter::create(out, &made.to_record(options.detector.name()))?;
    // The map is written only by this run from here on: a failure removes it
    // (an interrupted build leaves a file that never loads, see the map crate).
    match fill(writer, options, &source, &extractor, &vocabulary, progress) {
        Ok(mut built) => {
            built.warnings.splice(0..0, early);
            Ok(built)
        }
        Err(e) => {
            for suffix in ["", "-journal"] {
                let mut p = out.as_os_str().to_os_string();
                p.push(suffix);
                let _ = std::fs::remove_file(PathBuf::from(p));
            }
            Err(e)
        }
    }
}

/// Extracts the features of every image and writes the places, edges and
/// vocabulary; says what was written.
fn fill(
    mut writer: MapWriter,
    options: &BuildOptions,
    source: &Source,
    extractor: &Extractor,
    vocabulary: &VocabularyConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Built> {
    let ds = &source.dataset;
    let geometry = &ds.info.geometry;
    let done = AtomicUsize::new(0);
    let total = ds.entries.len();
    // One sampler for every panorama: they share the data set's geometry.
    let sampler = StripSampler::new(geometry, StripSpec::default(), 0.0)
        .context("the strips of the data set's geometry")?;
    let views: Vec<(Vec<Feature>, Strip)> = with_threads(options.threads, || {
        (0..ds.entries.len())
            .into_par_iter()
            .map(|i| {
                let path = ds.image_path(i);
                let img = load_gray(&path)?;
                let features = extractor
                    .features(&img, geometry)
                    .with_context(|| path.display().to_string())?;
                let strip = sampler
                    .strip(&img)
                    .with_context(|| path.display().to_string())?;
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                Ok((features, strip))
            })
            .collect::<Vec<Result<_>>>()
            // The first failure in the data set's order, whichever thread met
            // one first: the same error every run.
            .into_iter()
            .collect::<Result<Vec<_>>>()
    })?;

    let mut signatures = Vec::with_capacity(views.len());
    let mut posed = Vec::new();
    for (entry, (features, strip)) in ds.entries.iter().zip(views) {
        let mut place = NewPlace::new(entry.name(), features)
            .with_image(entry.file.display().to_string())
            .with_strip(strip);
        if source.posed {
            place = place.with_pose(entry.pose).with_compass(entry.pose.heading);
        }
        if let Some(truth) = entry.truth {
            place = place.with_truth(truth);
        }
        let id = writer.add_place(&place)?;
        if source.posed {
            posed.push((id, entry.pose));
        }
        signatures.push(Signature::new(id, place.name, place.features));
    }
    let feature_count: usize = signatures.iter().map(|s| s.features.len()).sum();

    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default())?;
    let edges = match options.edges {
        Edges::None => Vec::new(),
        Edges::Rule(rule) => rule.edges(&posed),
        Edges::Route { within } => route_edges(&posed, &signatures, &recognizer, within)?,
    };
    for e in &edges {
        writer.add_edge(e.a, e.b, e.weight)?;
    }

    let mut warnings = Vec::new();
    let stability = mark_stability(&mut writer, &signatures, &edges, &recognizer)?;
    if stability.is_none() {
        warnings.push(
            "no stability marks (the map has no edges): --homing alv-stable cannot use it".into(),
        );
    }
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
            warnings.push(format!(
                "no vocabulary ({e}); localize will verify every place"
            ));
            0
        }
    };
    let path = writer.finish()?;
    Ok(Built {
        path,
        places: ds.entries.len(),
        features: feature_count,
        detector: extractor.detector.kind(),
        edges: edges.len(),
        words,
        stability,
        warnings,
    })
}

/// Marks every feature of the map stable when a graph neighbour of its
/// place sees it again ([`stability_marks`]), fits the model that predicts
/// the mark from a feature's attributes, and stores both; what was marked,
/// or `None` for a map without edges (no neighbours to see a feature from).
fn mark_stability(
    writer: &mut MapWriter,
    signatures: &[Signature],
    edges: &[Edge],
    recognizer: &PlaceRecognizer,
) -> Result<Option<Stability>> {
    if edges.is_empty() {
        return Ok(None);
    }
    let places: Vec<(PlaceId, &[Feature])> = signatures
        .iter()
        .map(|s| (s.id, s.features.as_slice()))
        .collect();
    let pairs: Vec<(PlaceId, PlaceId)> = edges.iter().map(|e| (e.a, e.b)).collect();
    let marks = stability_marks(recognizer, &places, &pairs, 1)?;
    for (s, m) in signatures.iter().zip(&marks) {
        writer.set_stability(s.id, m)?;
    }
    let samples = signatures
        .iter()
        .zip(&marks)
        .flat_map(|(s, m)| s.features.iter().zip(m.iter().copied()));
    let model = StabilityModel::fit(samples).context("fitting the stability model")?;
    writer.set_stability_model(&model)?;
    Ok(Some(Stability {
        stable: marks.iter().flatten().filter(|&&m| m).count(),
        accuracy: model.training.accuracy(),
        predicted: (model.training.true_stable + model.training.false_stable) as usize,
    }))
}

/// What the build marked stable ([`mark_stability`]).
#[derive(Debug, Clone, Copy)]
pub struct Stability {
    /// Features marked stable, all places together.
    pub stable: usize,
    /// Features the model calls stable, all places together.
    pub predicted: usize,
    /// The share of features whose mark the model predicts.
    pub accuracy: f64,
}

/// The edges of a recorded route: each place to the next, and the pairs
/// within `within` metres whose signatures verify. Weighted by the
/// distance of their poses, so that the planner's straight-line heuristic
/// stays admissible however far odometry drifted.
fn route_edges(
    posed: &[(PlaceId, Pose2)],
    signatures: &[Signature],
    recognizer: &PlaceRecognizer,
    within: f64,
) -> Result<Vec<Edge>> {
    let edge = |i: usize, j: usize| Edge {
        a: posed[i].0,
        b: posed[j].0,
        weight: Some(posed[i].1.distance_to(&posed[j].1)),
    };
    let mut edges: Vec<Edge> = (1..posed.len()).map(|i| edge(i - 1, i)).collect();
    for i in 0..posed.len() {
        for j in i + 2..posed.len() {
            if posed[i].1.distance_to(&posed[j].1) > within {
                continue;
            }
            let evidence = recognizer.against(&signatures[i].features, posed[j].0)?;
            if evidence.verified.is_some() {
                edges.push(edge(i, j));
            }
        }
    }
    Ok(edges)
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
        assert!(matches!("none".parse::<Edges>(), Ok(Edges::None)));
        assert!(matches!(
            "knn:3".parse::<Edges>(),
            Ok(Edges::Rule(EdgeRule::Knn(3)))
        ));
        assert_eq!(
            "radius:1.5".parse::<Edges>().unwrap().to_string(),
            "radius:1.5"
        );
        assert!("mesh".parse::<Edges>().unwrap_err().contains("knn:K"));
        assert_eq!("route".parse::<Edges>().unwrap().to_string(), "route:1.5");
        assert_eq!("route:2".parse::<Edges>().unwrap().to_string(), "route:2");
        assert!("route:-1".parse::<Edges>().is_err());
    }
}
