//! Worlds by name or file, their scenes, the places of a world where the
//! robot cannot stand, and work on a chosen number of threads.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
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

/// A place where the robot cannot stand: closer to a wall or to an obstacle
/// it cannot pass under than its radius.
#[derive(Debug, Clone, PartialEq)]
pub struct Unreachable {
    /// The place.
    pub name: String,
    /// Where it is, metres.
    pub x: f64,
    /// Where it is, metres.
    pub y: f64,
    /// Its distance to the nearest wall or obstacle, metres (negative
    /// inside one).
    pub clearance: f64,
    /// That wall or obstacle.
    pub obstacle: String,
    /// The robot's radius, metres.
    pub radius: f64,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "place {} at ({:.2}, {:.2}) is {:.3} m from {}, less than the robot's radius {:.3} m: the robot cannot stand there",
            self.name, self.x, self.y, self.clearance, self.obstacle, self.radius
        )
    }
}

/// The places of `places` (name, x, y) where the simulated robot (the
/// default body: [`SimRobotConfig`]'s radius and height) cannot stand in
/// `world`: closer than its radius to a wall or to a box it cannot pass
/// under.
pub fn unreachable_places(
    world: &World,
    places: &[(String, f64, f64)],
) -> Result<Vec<Unreachable>> {
    let body = SimRobotConfig::default();
    let floor = Floorplan::from_world(world, body.height)?;
    Ok(places
        .iter()
        .filter_map(|(name, x, y)| {
            let (clearance, obstacle) = floor.nearest(*x, *y);
            (clearance < body.radius).then(|| Unreachable {
                name: name.clone(),
                x: *x,
                y: *y,
                clearance,
                obstacle: obstacle.to_string(),
                radius: body.radius,
            })
        })
        .collect())
}
