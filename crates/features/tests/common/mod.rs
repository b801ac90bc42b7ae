//! Shared by the integration tests: rendered panoramas as feature-detector input.
#![allow(dead_code)]
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Gray;
use cataglyph_core::Pose2;
use cataglyph_render::{presets, Scene, Supersample, TextureSearch};

pub fn scene(name: &str) -> Scene {
    Scene::new(
        &presets::load(name).unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap()
}

pub fn panorama(scene: &Scene, pose: Pose2, g: &ImageGeometry) -> Gray {
    scene
        .render_panorama(&pose, 1.0, g, Supersample::DEFAULT)
        .unwrap()
}

pub fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cataglyph-features-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
