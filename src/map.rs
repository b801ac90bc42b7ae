//! `cataglyph map`: look into place-signature maps.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_map::export::{write_json, MapSummary};
use cataglyph_map::Map;
use clap::Subcommand;

#[derive(Subcommand)]
pub enum MapCommand {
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

pub fn run(cmd: MapCommand) -> Result<()> {
    match cmd {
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
