//! `cataglyph map`: build place-signature maps from data sets (the build itself
//! is [`cataglyph_app::mapbuild`]), and look into them.

use std::io::{BufWriter, IsTerminal, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_app::mapbuild::{build_map, BuildOptions, Edges, Unreachable};
use cataglyph_features::{DetectorKind, Photometric, RegionOrientation};
use cataglyph_map::export::{write_json, MapSummary};
use cataglyph_map::Map;
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

#[derive(Subcommand)]
pub enum MapCommand {
    /// A map from a data set of panoramas: one place per image, its features
    /// with SIFT descriptors, the edges of the place graph and a visual vocabulary.
    ///
    /// Example: cataglyph map build --dataset grid/ --out maps/lab.sqlite --edges grid
    Build(BuildArgs),
    /// The robot records a data set of panoramas: it drives a route of
    /// waypoints by itself (or is driven from the keyboard) and takes a place
    /// every metre and at each waypoint, with the pose from odometry.
    ///
    /// Example: cataglyph map record --robot sim:robot-lab --start 6.3,1.1,90 --route route.txt --out lab-record/
    Record(Box<crate::record::RecordArgs>),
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
    /// metres apart), route[:M] (a recorded route: each place to the next,
    /// and places at most M metres apart, default 1.5, whose signatures
    /// verify: loops of the route) or none.
    #[arg(long, default_value = "grid")]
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
    /// The grey levels the detector and the descriptors see: linear (the
    /// paper's), log (a light that dims or brightens a surface by a factor
    /// becomes an offset, which MSER and SIFT do not see) or local (each
    /// level against the mean of the levels round it, in log: the factor
    /// cancels inside a surface however dark it is). Stored with the map: its
    /// live panoramas are mapped the same way.
    #[arg(long, default_value = "linear")]
    photometric: Photometric,
    /// Worker threads for the feature extraction (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Refuse a rendered data set with a place that the robot cannot use
    /// (closer to a wall or a box than its radius, or walled in: no way
    /// from it to another place keeps the avoidance's clearance) instead of
    /// warning.
    #[arg(long, conflicts_with = "skip_unreachable")]
    strict: bool,
    /// Leave out the places of a rendered data set that the robot cannot
    /// use (each one named in a warning).
    #[arg(long)]
    skip_unreachable: bool,
}

pub fn run(cmd: MapCommand) -> Result<()> {
    match cmd {
        MapCommand::Build(args) => build(&args),
        MapCommand::Record(args) => crate::record::run(*args),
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
    let options = BuildOptions {
        detector: args.detector,
        edges: args.edges,
        vocabulary_words: args.vocabulary_words,
        max_features: args.max_features,
        keep_duplicates: args.keep_duplicates,
        orientation: args.orientation,
        photometric: args.photometric,
        threads: args.threads,
        unreachable: match (args.strict, args.skip_unreachable) {
            (true, _) => Unreachable::Refuse,
            (false, true) => Unreachable::Skip,
            (false, false) => Unreachable::Warn,
        },
    };
    let bar = progress(0, "features");
    let built = build_map(&args.dataset, &args.out, &options, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    let built = built?;
    for w in &built.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!("{built}");
    Ok(())
}
