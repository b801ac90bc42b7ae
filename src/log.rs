//! `cataglyph log`: a run's MCAP log (`navigate --record`, `map record
//! --record`) looked at without Foxglove: what it holds, the navigation plot
//! drawn from it, a panorama with its features.

use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_app::runlog::{annotated_panorama, draw_run, LoggedRun};
use cataglyph_app::world::load_world;
use clap::Subcommand;

/// `cataglyph log`.
#[derive(Subcommand)]
pub enum LogCommand {
    /// The channels of a log, their message counts and time range. A log cut
    /// short (the process killed) is read up to the cut.
    ///
    /// Example: cataglyph log info run.mcap
    Info {
        /// The MCAP file.
        file: PathBuf,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// The navigation plot of a logged run (as `navigate --plot` draws it):
    /// places, graph, last planned path, goal and the driven path (the true
    /// one in simulation).
    ///
    /// Example: cataglyph log plot run.mcap --out nav.svg
    Plot {
        /// The MCAP file.
        file: PathBuf,
        /// The SVG to write.
        #[arg(long)]
        out: PathBuf,
        /// The world to draw (a preset or a world file); default: the one
        /// the log names, when it can be found.
        #[arg(long)]
        world: Option<String>,
    },
    /// A logged panorama with its features drawn (matched ones green), as
    /// Foxglove's image panel shows it.
    ///
    /// Example: cataglyph log panorama run.mcap --index 3 --out pano.png
    Panorama {
        /// The MCAP file.
        file: PathBuf,
        /// Which panorama, from 0; default: the last.
        #[arg(long)]
        index: Option<usize>,
        /// The image to write (PNG).
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cmd: LogCommand) -> Result<()> {
    match cmd {
        LogCommand::Info { file, json } => {
            let info = cataglyph_log::read::log_info(&file)?;
            if json {
                let channels: Vec<_> = info
                    .channels
                    .iter()
                    .map(|c| {
                        serde_json::json!({
                            "topic": c.topic,
                            "schema": c.schema_name,
                            "encoding": c.message_encoding,
                            "messages": c.messages,
                            "first_ns": c.first,
                            "last_ns": c.last,
                        })
                    })
                    .collect();
                let out = serde_json::json!({
                    "file": file,
                    "messages": info.messages,
                    "start_ns": info.start,
                    "end_ns": info.end,
                    "complete": info.complete,
                    "note": info.note,
                    "channels": channels,
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                print!("{info}");
            }
            Ok(())
        }
        LogCommand::Plot { file, out, world } => {
            let run = LoggedRun::read(&file)?;
            if let Some(note) = &run.note {
                eprintln!("{}: {note}", file.display());
            }
            let world = match world.or_else(|| run.info.world.clone()) {
                Some(w) => match load_world(&w) {
                    Ok((w, _)) => Some(w),
                    Err(e) => {
                        eprintln!("drawn without the world: {e}");
                        None
                    }
                },
                None => None,
            };
            draw_run(
                &out,
                &run.info,
                &run.planned(),
                run.reached(),
                world.as_ref(),
                &run.trajectory,
            )?;
            println!(
                "plot: {} ({} poses, {} panoramas{})",
                out.display(),
                run.trajectory.len(),
                run.panoramas,
                if run.true_path { ", true path" } else { "" }
            );
            Ok(())
        }
        LogCommand::Panorama { file, index, out } => {
            let (picture, count) = annotated_panorama(&file, index)?;
            picture
                .save(&out)
                .with_context(|| format!("writing {}", out.display()))?;
            println!(
                "panorama {} of {count}: {}",
                index.unwrap_or(count.saturating_sub(1)),
                out.display()
            );
            Ok(())
        }
    }
}
