//! Worlds by name or file, their scenes, the places of a world that the
//! robot cannot use, and work on a chosen number of threads.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_nav::avoid::AvoidConfig;
use cataglyph_render::{presets, Scene, TextureSearch, World};
use cataglyph_sim::{Floorplan, SimRobotConfig};

/// A preset by name, or a world file; with the folder of the file, where its
/// own textures are looked for first.
pub fn load_world(name: &str) -> Result<(World, Option<PathBuf>)> {
    let path = Path::new(name);
    if path.is_file() {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Ok((
            World::from_json(&text, name)?,
            path.parent().map(Path::to_path_buf),
        ))
    } else {
        Ok((presets::load(name)?, None))
    }
}

/// The scene of a world: textures beside its file, in `$CATAGLYPH_DATA/textures`,
/// or bundled.
pub fn scene_of(world: &World, dir: Option<&Path>) -> Result<Scene> {
    Ok(Scene::new(world, &TextureSearch::standard(dir))?)
}

/// A preset by name, or a world file, made ready to render.
pub fn load_scene(name: &str) -> Result<Scene> {
    let (world, dir) = load_world(name)?;
    scene_of(&world, dir.as_deref())
}

/// Runs `f` on `threads` worker threads (rayon's default pool when `None`).
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> Result<T> + Send,
) -> Result<T> {
    match threads {
        None => f(),
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("starting the worker threads")?
            .install(f),
    }
}

/// A place the robot cannot use: it cannot stand there, or from there it
/// cannot reach any other place of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Unreachable {
    /// The place.
    pub name: String,
    /// Where it is, metres.
    pub x: f64,
    /// Where it is, metres.
    pub y: f64,
    /// The robot's radius, metres.
    pub radius: f64,
    /// What is wrong with it.
    pub why: Why,
}

/// Why a place is [`Unreachable`].
#[derive(Debug, Clone, PartialEq)]
pub enum Why {
    /// Closer to a wall or to an obstacle it cannot pass under than the
    /// robot's radius.
    TooClose {
        /// Its distance to the nearest wall or obstacle, metres (negative
        /// inside one).
        clearance: f64,
        /// That wall or obstacle.
        obstacle: String,
    },
    /// Walled in: no other place can be reached from it by a way that
    /// keeps `margin` metres (the robot's radius and the room the sonar's
    /// avoidance keeps beside the way) from every wall and obstacle.
    WalledIn {
        /// The distance kept, metres.
        margin: f64,
    },
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "place {} at ({:.2}, {:.2}) ", self.name, self.x, self.y)?;
        match &self.why {
            Why::TooClose {
                clearance,
                obstacle,
            } => write!(
                f,
                "is {clearance:.3} m from {obstacle}, less than the robot's radius {:.3} m: the robot cannot stand there",
                self.radius
            ),
            Why::WalledIn { margin } => write!(
                f,
                "is walled in: no way from it to another place keeps {margin:.3} m (the robot's radius and the avoidance's clearance) from every wall and obstacle"
            ),
        }
    }
}

/// Cells of the free space that decides whether a place is walled in,
/// metres.
const FREE_CELL: f64 = 0.02;

/// The places of `places` (name, x, y) that the simulated robot (the
/// default body: [`SimRobotConfig`]'s radius and height) cannot use in
/// `world`: closer than its radius to a wall or to a box it cannot pass
/// under, or walled in, where no other place that it can stand on is
/// reachable by a way that keeps the sonar avoidance's clearance
/// ([`AvoidConfig`]'s default) beside it. A lone place is never walled in.
pub fn unreachable_places(
    world: &World,
    places: &[(String, f64, f64)],
) -> Result<Vec<Unreachable>> {
    let body = SimRobotConfig::default();
    let floor = Floorplan::from_world(world, body.height)?;
    let margin = body.radius + AvoidConfig::default().clearance;
    let free = floor.free_space(margin, FREE_CELL)?;
    let mut bad = Vec::new();
    let mut regions = Vec::new();
    for (name, x, y) in places {
        let (clearance, obstacle) = floor.nearest(*x, *y);
        if clearance < body.radius {
            bad.push(Unreachable {
                name: name.clone(),
                x: *x,
                y: *y,
                radius: body.radius,
                why: Why::TooClose {
                    clearance,
                    obstacle: obstacle.to_string(),
                },
            });
        } else {
            // Where it stands closer than the margin, the way out starts
            // by moving off by at most the difference.
            let reach = (margin - clearance).max(0.0) + free.cell();
            regions.push((name, *x, *y, free.region_near(*x, *y, reach)));
        }
    }
    for (name, x, y, region) in &regions {
        let shared = region.is_some_and(|r| {
            regions
                .iter()
                .any(|(other, .., o)| other != name && *o == Some(r))
        });
        if regions.len() > 1 && !shared {
            bad.push(Unreachable {
                name: (*name).clone(),
                x: *x,
                y: *y,
                radius: body.radius,
                why: Why::WalledIn { margin },
            });
        }
    }
    Ok(bad)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: u32, ny: u32, spacing: f64, origin: (f64, f64)) -> Vec<(String, f64, f64)> {
        (0..ny)
            .flat_map(|iy| {
                (0..nx).map(move |ix| {
                    let x = origin.0 + f64::from(ix) * spacing;
                    let y = origin.1 + f64::from(iy) * spacing;
                    (format!("{ix}_{iy}"), x, y)
                })
            })
            .collect()
    }

    fn named(bad: &[Unreachable]) -> Vec<(&str, bool)> {
        bad.iter()
            .map(|u| (u.name.as_str(), matches!(u.why, Why::WalledIn { .. })))
            .collect()
    }

    /// The square room's two places by the desk cannot be stood on; the
    /// box yard's middle place is walled in by its four blocks, and only
    /// in the room as the map saw it (the changed yard moved a block).
    #[test]
    fn places_by_the_desk_and_between_the_blocks() {
        let (square, _) = load_world("square-room").unwrap();
        let bad = unreachable_places(&square, &grid(5, 4, 0.5, (1.0, 0.95))).unwrap();
        assert_eq!(named(&bad), [("3_0", false), ("4_0", false)]);
        assert!(
            bad[1].to_string().contains("cannot stand there"),
            "{}",
            bad[1]
        );

        let (yard, _) = load_world("box-yard").unwrap();
        let places = grid(5, 5, 1.0, (1.0, 1.0));
        let bad = unreachable_places(&yard, &places).unwrap();
        assert_eq!(named(&bad), [("2_2", true)]);
        assert!(bad[0].to_string().contains("walled in"), "{}", bad[0]);
        let (changed, _) = load_world("box-yard-changed").unwrap();
        assert!(unreachable_places(&changed, &places).unwrap().is_empty());

        // One place alone has nowhere to go, and is not walled in for it.
        let lone = &places[12..13];
        assert!(unreachable_places(&yard, lone).unwrap().is_empty());
        // Two places, each in its own pocket: both walled in.
        let pockets = [places[12].clone(), ("out".into(), 0.5, 0.5)];
        assert_eq!(
            named(&unreachable_places(&yard, &pockets).unwrap()),
            [("2_2", true), ("out", true)]
        );
    }
}
