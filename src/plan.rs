//! `cataglyph plan`: the shortest route of places through a map's place graph.

use cataglyph_core::PlaceId;
use std::path::PathBuf;

use anyhow::{Context, Result};
use cataglyph_map::Map;
use cataglyph_planner::Planner;
use clap::Args;
use serde::Serialize;

/// The shortest route between two places of a map, over its place graph
/// (edge weights in metres; A* where every place has a pose, else Dijkstra).
///
/// Example: cataglyph plan --map maps/lab.sqlite --from 0_0 --to '#17' --json
#[derive(Args)]
pub struct PlanArgs {
    /// The map file.
    #[arg(long)]
    map: PathBuf,
    /// Where the route starts: a place name, or #ID for a place id (quote it
    /// in the shell).
    #[arg(long)]
    from: String,
    /// Where the route ends: a place name, or #ID.
    #[arg(long)]
    to: String,
    /// Print JSON instead of the route.
    #[arg(long)]
    json: bool,
}

/// The route as `--json` prints it.
#[derive(Serialize)]
struct RouteJson<'a> {
    path: Vec<&'a str>,
    ids: &'a [PlaceId],
    length_m: f64,
}

pub fn run(args: PlanArgs) -> Result<()> {
    let map = Map::open(&args.map)?;
    let at = || args.map.display().to_string();
    let planner = Planner::new(
        map.places().iter().map(|p| (p.id, p.name.clone(), p.pose)),
        map.edges().iter().map(|e| (e.a, e.b, e.weight)),
    )
    .with_context(at)?;
    let from = planner.find(&args.from).with_context(at)?;
    let to = planner.find(&args.to).with_context(at)?;
    let route = planner.plan(from, to).with_context(at)?;
    let path = planner.names(&route.places)?;
    if args.json {
        let json = RouteJson {
            path,
            ids: &route.places,
            length_m: route.length,
        };
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!("{}", path.join(" -> "));
        let legs = route.legs().count();
        println!(
            "{:.3} m, {} leg{}",
            route.length,
            legs,
            if legs == 1 { "" } else { "s" }
        );
    }
    Ok(())
}
