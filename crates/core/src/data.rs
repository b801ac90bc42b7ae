//! Where the real image data lives: the folder named by `CATAGLYPH_DATA`, or the
//! `shared/data` folder beside the checkout (found from the current directory
//! upwards).

use std::path::PathBuf;

/// The environment variable that names the data folder.
pub const DATA_ENV: &str = "CATAGLYPH_DATA";

/// The data folder, if there is one: `$CATAGLYPH_DATA`, else the first
/// `shared/data` found in the current directory or one of its ancestors.
pub fn data_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os(DATA_ENV) {
        return Some(PathBuf::from(d));
    }
    let cwd = std::env::current_dir().ok()?;
    cwd.ancestors()
        .map(|a| a.join("shared").join("data"))
        .find(|p| p.is_dir())
}
