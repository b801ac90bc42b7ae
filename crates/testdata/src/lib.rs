//! Where the tests and benchmarks of Cataglyph find real images.
//!
//! Every file is named by its path in one layout (`homography/graf1.png`,
//! `panoramas/grossmugl/grossmugl.png`, `stitching/adobe-halfdome/halfdome-00.png`,
//! ...), and found, in order:
//!
//! 1. in the folder named by `$CATAGLYPH_DATA`, when that is set and holds the file
//!    (an override: any folder laid out the same way);
//! 2. where it is installed by default: the small hand-held stitching sequences are
//!    bundled in this crate's `data/` with their licences; the graffiti and Leuven
//!    pairs come from Debian's `opencv-doc`, the real panoramas from Debian's
//!    `stellarium-data` (`make test` installs both).
//!
//! Nothing is looked for anywhere else: no folder above the checkout is searched.
//! A file that is in neither place is an error that says which package brings it.
//!
//! ```
//! let p = cataglyph_testdata::path("stitching/vlfeat-roofs/roofs1.jpg");
//! assert!(p.is_file());
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

/// The environment variable that names an override data folder (re-exported from the core).
pub use cataglyph_core::data::DATA_ENV;

/// Where a file of the layout is installed by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// Bundled in this crate's `data/` folder, at the same relative path.
    Bundled,
    /// Installed by a Debian package, at an absolute path.
    Debian {
        /// The package that installs it.
        package: &'static str,
        /// The folder the package puts it in.
        dir: &'static str,
        /// Its name in that folder.
        file: &'static str,
    },
}

impl Origin {
    /// Where the file is installed, for a name of the layout `name`.
    pub fn path(&self, name: &str) -> PathBuf {
        match self {
            Origin::Bundled => bundled_dir().join(name),
            Origin::Debian { dir, file, .. } => Path::new(dir).join(file),
        }
    }
}

const OPENCV_DOC: &str = "opencv-doc";
const OPENCV_DATA: &str = "/usr/share/doc/opencv-doc/examples/data/";
const STELLARIUM_DATA: &str = "stellarium-data";
const LANDSCAPES: &str = "/usr/share/stellarium/landscapes/";

/// Files of the layout that Debian packages install: (relative path, package,
/// folder, file name there).
const DEBIAN: &[(&str, &str, &str, &str)] = &[
    ("homography/graf1.png", OPENCV_DOC, OPENCV_DATA, "graf1.png"),
    ("homography/graf3.png", OPENCV_DOC, OPENCV_DATA, "graf3.png"),
    (
        "homography/H1to3p.xml",
        OPENCV_DOC,
        OPENCV_DATA,
        "H1to3p.xml",
    ),
    (
        "two-view/leuvenA.jpg",
        OPENCV_DOC,
        OPENCV_DATA,
        "leuvenA.jpg",
    ),
    (
        "two-view/leuvenB.jpg",
        OPENCV_DOC,
        OPENCV_DATA,
        "leuvenB.jpg",
    ),
    (
        "two-view/essential_mat_data.txt",
        OPENCV_DOC,
        OPENCV_DATA,
        "essential_mat_data.txt",
    ),
    (
        "panoramas/grossmugl/grossmugl.png",
        STELLARIUM_DATA,
        LANDSCAPES,
        "grossmugl/grossmugl_leeberg_crop11.25_2048.png",
    ),
    (
        "panoramas/garching/garching-gl1.png",
        STELLARIUM_DATA,
        LANDSCAPES,
        "garching/garching-gl1.png",
    ),
    (
        "panoramas/garching/garching-gl2.png",
        STELLARIUM_DATA,
        LANDSCAPES,
        "garching/garching-gl2.png",
    ),
    (
        "panoramas/garching/garching-gl3.png",
        STELLARIUM_DATA,
        LANDSCAPES,
        "garching/garching-gl3.png",
    ),
    (
        "panoramas/garching/garching-gl4.png",
        STELLARIUM_DATA,
        LANDSCAPES,
        "garching/garching-gl4.png",
    ),
];

/// Why a data file could not be found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Missing {
    /// The file's path in the layout.
    pub name: String,
    /// Every place looked in, in order.
    pub looked_in: Vec<PathBuf>,
    /// The Debian package that installs it, if one does.
    pub package: Option<&'static str>,
}

impl fmt::Display for Missing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let places: Vec<String> = self
            .looked_in
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        write!(
            f,
            "test data '{}' not found (looked in: {})",
            self.name,
            if places.is_empty() {
                "nowhere".into()
            } else {
                places.join(", ")
            }
        )?;
        match self.package {
            Some(p) => write!(
                f,
                "; it comes with Debian's {p}: run `make test-deps` (or `apt-get install \
                 --no-install-recommends {p}`), or set ${DATA_ENV} to a folder that holds '{}'",
                self.name
            ),
            None => write!(
                f,
                "; no package installs it: set ${DATA_ENV} to a folder that holds it"
            ),
        }
    }
}

impl std::error::Error for Missing {}

/// Where `name` (a path of the layout) is installed by default, if the layout
/// knows it: bundled when the bundled folder holds it, else the Debian file.
pub fn origin(name: &str) -> Option<Origin> {
    if let Some(&(_, package, dir, file)) = DEBIAN.iter().find(|e| e.0 == name) {
        return Some(Origin::Debian { package, dir, file });
    }
    bundled_dir()
        .join(name)
        .is_file()
        .then_some(Origin::Bundled)
}

/// This crate's folder of bundled data.
pub fn bundled_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// The file `name` of the layout, or why it cannot be had.
pub fn find(name: &str) -> Result<PathBuf, Missing> {
    find_with(name, std::env::var_os(DATA_ENV).map(PathBuf::from))
}

fn find_with(name: &str, override_dir: Option<PathBuf>) -> Result<PathBuf, Missing> {
    let mut looked_in = Vec::new();
    if let Some(d) = override_dir {
        let p = d.join(name);
        if p.is_file() {
            return Ok(p);
        }
        looked_in.push(p);
    }
    let origin = origin(name).unwrap_or(Origin::Bundled);
    let default = origin.path(name);
    let package = match origin {
        Origin::Debian { package, .. } => Some(package),
        Origin::Bundled => None,
    };
    if default.is_file() {
        return Ok(default);
    }
    looked_in.push(default);
    Err(Missing {
        name: name.to_string(),
        looked_in,
        package,
    })
}

/// The file `name` of the layout; panics with the [`Missing`] message (which says
/// how to get it) when it cannot be found. For tests and benchmarks, which must
/// fail rather than skip when their data is absent.
pub fn path(name: &str) -> PathBuf {
    find(name).unwrap_or_else(|e| panic!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bundled_file_is_found_without_the_override() {
        let p = find_with("stitching/vlfeat-roofs/roofs1.jpg", None).unwrap();
        assert!(p.starts_with(bundled_dir()));
    }

    #[test]
    fn the_override_comes_first_and_falls_back_to_the_default() {
        let dir = std::env::temp_dir().join(format!("cataglyph-testdata-{}", std::process::id()));
        let name = "stitching/vlfeat-roofs/roofs1.jpg";
        std::fs::create_dir_all(dir.join("stitching/vlfeat-roofs")).unwrap();
        std::fs::write(dir.join(name), b"x").unwrap();
        assert_eq!(find_with(name, Some(dir.clone())).unwrap(), dir.join(name));
        let other = "stitching/vlfeat-roofs/roofs2.jpg";
        assert!(find_with(other, Some(dir.clone()))
            .unwrap()
            .starts_with(bundled_dir()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_missing_file_says_how_to_get_it() {
        let e = find_with("panoramas/nowhere.png", None).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("panoramas/nowhere.png"), "{text}");
        assert!(text.contains(DATA_ENV), "{text}");
        assert!(!text.contains('\n'), "{text}");
    }

    #[test]
    fn a_debian_file_names_its_package() {
        let e = Missing {
            name: "homography/graf1.png".into(),
            looked_in: vec![],
            package: Some(OPENCV_DOC),
        };
        assert!(e.to_string().contains("opencv-doc"));
        assert!(matches!(
            origin("homography/graf1.png"),
            Some(Origin::Debian {
                package: "opencv-doc",
                ..
            })
        ));
    }

    #[test]
    fn the_layout_never_looks_above_the_checkout() {
        // Without the override, a file of the layout is looked for in exactly one
        // place: its default, never a folder found from the working directory.
        let e = find_with("two-view/nowhere.jpg", None).unwrap_err();
        assert_eq!(
            e.looked_in,
            vec![bundled_dir().join("two-view/nowhere.jpg")]
        );
    }
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
