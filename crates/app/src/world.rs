//! Worlds by name or file, their scenes, and work on a chosen number of threads.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use cataglyph_render::{presets, Scene, TextureSearch, World};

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
