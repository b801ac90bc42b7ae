//! `cataglyph localize`: which place of a map a panorama was taken at.

use cataglyph_core::PlaceId;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use cataglyph_features::{load_gray, Extractor};
use cataglyph_localize::{GeometryModel, Hypothesis, Localization, RecognizerConfig};
use cataglyph_map::Map;
use cataglyph_nav::places::recognizer;
use cataglyph_nav::MapCamera;
use clap::Args;
use serde::Serialize;

use crate::features::read_geometry;

/// Below this median parallax (radians, about a degree) the query stands at
/// the place and the direction towards it is undefined.
const MIN_PARALLAX: f64 = 0.0175;

/// Where a panorama was taken: its features matched against every place of a
/// map and verified by the essential matrix, ranked by verified inliers.
///
/// The features are found with the detector and parameters the map was built
/// with. An empty list (exit status 0) means "not localised": no place has
/// enough verified inliers. Any error exits non-zero.
///
/// Example: cataglyph localize --map maps/robot-lab.sqlite --panorama pano.png --json
#[derive(Args)]
pub struct LocalizeArgs {
    /// The map file.
    #[arg(long)]
    map: PathBuf,
    /// The query panorama.
    #[arg(long)]
    panorama: PathBuf,
    /// Its geometry: a dataset.json (or a bare geometry). Default: the geometry
    /// of the data set the map was built from, as the map records it.
    #[arg(long)]
    geometry: Option<PathBuf>,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Show at most this many hypotheses.
    #[arg(long, default_value = "5", value_parser = clap::value_parser!(u32).range(1..))]
    top: u32,
    /// The two-view model that verifies the matches: `eight-point` (the
    /// paper's general essential matrix, for a camera that moves anyhow),
    /// `planar` (a robot on a floor, as `navigate` verifies) or
    /// `planar-linear`.
    #[arg(long, default_value_t = RecognizerConfig::default().model)]
    model: GeometryModel,
}

/// One hypothesis as printed (degrees).
#[derive(Serialize)]
struct Row {
    place: PlaceId,
    name: String,
    inliers: usize,
    probability: f64,
    heading_deg: f64,
    /// `None` where the query stands at the place (parallax below a degree).
    direction_deg: Option<f64>,
    /// The median parallax of the inliers.
    parallax_deg: f64,
}

impl Row {
    fn of(h: &Hypothesis) -> Self {
        Self {
            place: h.place,
            name: h.name.clone(),
            inliers: h.inliers,
            probability: h.probability,
            heading_deg: h.heading.to_degrees(),
            direction_deg: (h.parallax >= MIN_PARALLAX).then(|| h.direction.to_degrees()),
            parallax_deg: h.parallax.to_degrees(),
        }
    }
}

/// What `--json` prints.
#[derive(Serialize)]
struct Output {
    hypotheses: Vec<Row>,
    ambiguous: bool,
}

pub fn run(args: LocalizeArgs) -> Result<()> {
    let map = Map::open(&args.map)?;
    let camera = MapCamera::of(map.provenance()).with_context(|| args.map.display().to_string())?;
    let extractor = camera.extractor;
    let (geometry, from) = match (&args.geometry, camera.geometry) {
        (Some(p), _) => (read_geometry(p)?, p.display().to_string()),
        (None, Some(g)) => (g, "recorded in the map".to_string()),
        (None, None) => bail!(
            "{}: the map records no image geometry; give the panorama's with --geometry",
            args.map.display()
        ),
    };
    let img = load_gray(&args.panorama)?;
    let features = extractor
        .features(&img, &geometry)
        .with_context(|| format!("{} (geometry {from})", args.panorama.display()))?;
    let config = RecognizerConfig {
        model: args.model,
        ..RecognizerConfig::default()
    };
    let localization = recognizer(&map, config)
        .with_context(|| args.map.display().to_string())?
        .localize(&features)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&output(&localization, args.top))?
        );
    } else {
        print!(
            "{}",
            table(
                &localization,
                &args,
                features.len(),
                &extractor,
                &from,
                &map
            )
        );
    }
    Ok(())
}

fn output(l: &Localization, top: u32) -> Output {
    Output {
        hypotheses: l
            .hypotheses
            .iter()
            .take(top as usize)
            .map(Row::of)
            .collect(),
        ambiguous: l.ambiguous,
    }
}

fn table(
    l: &Localization,
    args: &LocalizeArgs,
    features: usize,
    extractor: &Extractor,
    geometry_from: &str,
    map: &Map,
) -> String {
    let mut s = format!(
        "{}: {} {} features (geometry {geometry_from}) against {} places of {}\n",
        args.panorama.display(),
        features,
        extractor.detector.kind(),
        map.places().len(),
        args.map.display()
    );
    if l.hypotheses.is_empty() {
        s.push_str("not localised: no place has enough verified inliers\n");
        return s;
    }
    s.push_str(&format!(
        "{:>5}  {:<16} {:>7} {:>11} {:>11} {:>13} {:>12}\n",
        "place", "name", "inliers", "probability", "heading_deg", "direction_deg", "parallax_deg"
    ));
    for r in output(l, args.top).hypotheses {
        let direction = r
            .direction_deg
            .map_or_else(|| "-".to_string(), |d| format!("{d:.1}"));
        s.push_str(&format!(
            "{:>5}  {:<16} {:>7} {:>11.3} {:>11.1} {:>13} {:>12.2}\n",
            r.place, r.name, r.inliers, r.probability, r.heading_deg, direction, r.parallax_deg
        ));
    }
    s.push_str(if l.ambiguous {
        "ambiguous: the second place has nearly as many inliers as the first\n"
    } else {
        "not ambiguous\n"
    });
    s
}
