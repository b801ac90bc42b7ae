//! The environment variable that names an override folder of real image data
//! (textures for the renderer, images for the tests), laid out as
//! `textures/`, `homography/`, `panoramas/`, ... Nothing needs it: the renderer's
//! textures are bundled, and the tests find theirs where the project installs
//! them (`cataglyph-testdata`).

/// The environment variable that names the override data folder.
pub const DATA_ENV: &str = "CATAGLYPH_DATA";
