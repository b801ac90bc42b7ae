//! The photographs that paint the preset worlds, compiled into the crate so that
//! the presets render from any folder and from an installed binary. Where each
//! one comes from and its licence: `textures/README.md` of this crate.

/// One bundled texture: its file name (as worlds name it) and its bytes.
macro_rules! bundled {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/textures/", $name)))),*]
    };
}

/// Every bundled texture, by file name.
pub const TEXTURES: &[(&str, &[u8])] = bundled!(
    "aloeL.jpg",
    "astronaut.png",
    "basketball1.png",
    "box.png",
    "box_in_scene.png",
    "brick.png",
    "building.jpg",
    "camera.png",
    "chelsea.png",
    "coffee.png",
    "grass.png",
    "gravel.png",
    "rocket.jpg",
    "rubberwhale1.png",
);

/// Where the bundled texture `name` stands in [`TEXTURES`], if there is one.
pub fn index(name: &str) -> Option<usize> {
    TEXTURES.iter().position(|(n, _)| *n == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Surface;

    #[test]
    fn every_bundled_texture_decodes() {
        for (name, bytes) in TEXTURES {
            let img = image::load_from_memory(bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(img.width() > 0 && img.height() > 0, "{name}");
        }
    }

    #[test]
    fn every_preset_names_only_bundled_textures() {
        for name in crate::presets::NAMES {
            let world = crate::presets::load(name).unwrap();
            for s in world.surfaces() {
                if let Surface::Texture { texture, .. } = s {
                    assert!(
                        index(texture).is_some(),
                        "{name}: '{texture}' is not bundled"
                    );
                }
            }
        }
    }
}
