//! Data sets of panoramas: a folder of images with `database_entries.csv`
//! (`X [mm], Y [mm], Z [mm], Heading [degrees], Filename`, the convention of the
//! BoB robotics image databases) and `dataset.json` (the image geometry).
//! Plain grids of files named `<x>_<y>.<ext>` load too, given a spacing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::geometry::{GeometryError, ImageGeometry};
use crate::Pose2;

/// The name of the entries file.
pub const ENTRIES_FILE: &str = "database_entries.csv";
/// The name of the geometry file.
pub const INFO_FILE: &str = "dataset.json";
/// The header of the entries file as written.
pub const ENTRIES_HEADER: &str = "X [mm], Y [mm], Z [mm], Heading [degrees], Filename";
/// The columns of the true pose that a simulated recording adds after
/// [`ENTRIES_HEADER`]'s (readers that do not know them skip them).
pub const TRUTH_COLUMNS: [&str; 3] = ["True X [mm]", "True Y [mm]", "True Heading [degrees]"];

/// What can go wrong reading or writing a data set.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// `dataset.json` is not valid.
    #[error("{path}: {message}")]
    Info {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A line of the entries file is not valid.
    #[error("{path}:{line}: {message}")]
    Entries {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The data set holds no image.
    #[error("{0}: the data set holds no image")]
    Empty(PathBuf),
    /// The geometry does not describe an image.
    #[error("{path}: {source}")]
    Geometry {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: GeometryError,
    },
}

/// The contents of `dataset.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetInfo {
    /// How the pixels of every image map to bearings.
    pub geometry: ImageGeometry,
    /// Where the images came from: a rendered world, or anything else in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<ImageSource>,
}

/// Where the images of a data set came from.
///
/// Written in `dataset.json` (and so in a map's provenance) as one string, as
/// data sets have always had it: `rendered world 'NAME'` (followed by
/// anything, kept as `detail`) for a rendered world, any other text as it is.
/// Every reader and writer goes through this type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ImageSource {
    /// Rendered in a world of the renderer.
    Rendered {
        /// The world: a preset's name or a world file.
        world: String,
        /// What follows the quoted name (` at 4 x 9`, a pose), as written;
        /// empty when nothing does.
        detail: String,
    },
    /// Anything else (a robot, a camera, a note), as written.
    Other(String),
}

const RENDERED: &str = "rendered world '";

impl ImageSource {
    /// Images rendered in `world`.
    pub fn rendered(world: impl Into<String>) -> Self {
        Self::Rendered {
            world: world.into(),
            detail: String::new(),
        }
    }

    /// The rendered world, if the images were rendered.
    pub fn world(&self) -> Option<&str> {
        match self {
            Self::Rendered { world, .. } => Some(world),
            Self::Other(_) => None,
        }
    }
}

impl std::fmt::Display for ImageSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Rendered { world, detail } => write!(f, "{RENDERED}{world}'{detail}"),
            Self::Other(text) => f.write_str(text),
        }
    }
}

impl From<&str> for ImageSource {
    /// Reads the written form: a rendered world (a name in quotes that is not
    /// empty), else any text.
    fn from(text: &str) -> Self {
        let rendered = text.strip_prefix(RENDERED).and_then(|rest| {
            let (world, after) = rest.split_once('\'')?;
            (!world.is_empty()).then(|| Self::Rendered {
                world: world.to_string(),
                detail: after.to_string(),
            })
        });
        rendered.unwrap_or_else(|| Self::Other(text.to_string()))
    }
}

impl Serialize for ImageSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for ImageSource {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Ok(Self::from(text.as_str()))
    }
}

/// One image of a data set and where it was taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetEntry {
    /// Position (metres) and compass heading (radians) of the camera; column 0 of
    /// the image looks along the heading.
    pub pose: Pose2,
    /// Camera height, metres.
    pub z: f64,
    /// The image file, relative to the data set's folder.
    pub file: PathBuf,
    /// Where the camera truly was, when the images were taken in a simulation
    /// whose poses come from noisy odometry ([`TRUTH_COLUMNS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<Pose2>,
}

impl DatasetEntry {
    /// The file name without its extension: the place's name.
    pub fn name(&self) -> String {
        self.file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// A data set: its folder, its geometry and its images.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// The folder holding the images.
    pub root: PathBuf,
    /// `dataset.json`.
    pub info: DatasetInfo,
    /// The images, in file order.
    pub entries: Vec<DatasetEntry>,
}

impl Dataset {
    /// Reads `dataset.json` and `database_entries.csv` from `dir`.
    pub fn load(dir: &Path) -> Result<Self, DatasetError> {
        let info = read_info(dir)?;
        let path = dir.join(ENTRIES_FILE);
        let text = read(&path)?;
        let entries = parse_entries(&text, &path)?;
        if entries.is_empty() {
            return Err(DatasetError::Empty(dir.to_path_buf()));
        }
        Ok(Self {
            root: dir.to_path_buf(),
            info,
            entries,
        })
    }

    /// Reads a plain grid: every file of `dir` named `<x>_<y>.<ext>` (integers,
    /// an image extension) is the place (x * spacing, y * spacing), heading 0.
    /// The geometry comes from `dir/dataset.json` unless `geometry` is given.
    pub fn load_grid(
        dir: &Path,
        spacing: f64,
        geometry: Option<ImageGeometry>,
    ) -> Result<Self, DatasetError> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(DatasetError::Info {
                path: dir.to_path_buf(),
                message: format!("grid spacing must be positive, got {spacing}"),
            });
        }
        let info = match geometry {
            Some(geometry) => DatasetInfo {
                geometry,
                source: None,
            },
            None => read_info(dir)?,
        };
        let io = |source| DatasetError::Io {
            path: dir.to_path_buf(),
            source,
        };
        let mut cells = Vec::new();
        for item in std::fs::read_dir(dir).map_err(io)? {
            let name = item.map_err(io)?.file_name();
            if let Some((x, y)) = grid_cell(&name.to_string_lossy()) {
                cells.push((x, y, PathBuf::from(name)));
            }
        }
        cells.sort();
        if cells.is_empty() {
            return Err(DatasetError::Empty(dir.to_path_buf()));
        }
        let entries = cells
            .into_iter()
            .map(|(x, y, file)| DatasetEntry {
                pose: Pose2::new(f64::from(x) * spacing, f64::from(y) * spacing, 0.0),
                z: 0.0,
                file,
                truth: None,
            })
            .collect();
        Ok(Self {
            root: dir.to_path_buf(),
            info,
            entries,
        })
    }

    /// Writes `dataset.json` and `database_entries.csv` into the root folder
    /// (the images are the caller's). Each file is written whole to a temporary
    /// name, then renamed, so that a crash never leaves half a file.
    pub fn write_index(&self) -> Result<(), DatasetError> {
        let info = serde_json::to_string_pretty(&self.info).expect("the info serialises");
        write_atomic(&self.root.join(INFO_FILE), info.as_bytes())?;
        let with_truth = self.entries.iter().any(|e| e.truth.is_some());
        let mut csv = entries_header(with_truth);
        for e in &self.entries {
            csv.push_str(&entry_row(e, with_truth));
        }
        write_atomic(&self.root.join(ENTRIES_FILE), csv.as_bytes())
    }

    /// The full path of entry `i`'s image.
    pub fn image_path(&self, i: usize) -> PathBuf {
        self.root.join(&self.entries[i].file)
    }
}

/// The first line of an entries file, with the truth columns or without.
fn entries_header(with_truth: bool) -> String {
    let mut line = String::from(ENTRIES_HEADER);
    if with_truth {
        for c in TRUTH_COLUMNS {
            line.push_str(", ");
            line.push_str(c);
        }
    }
    line.push('\n');
    line
}

/// One line of an entries file (a missing truth is written as the pose).
fn entry_row(e: &DatasetEntry, with_truth: bool) -> String {
    let mut line = format!(
        "{}, {}, {}, {}, {}",
        round_mm(e.pose.x * 1000.0),
        round_mm(e.pose.y * 1000.0),
        round_mm(e.z * 1000.0),
        round_mm(e.pose.heading.to_degrees()),
        e.file.display()
    );
    if with_truth {
        let t = e.truth.unwrap_or(e.pose);
        let _ = write!(
            line,
            ", {}, {}, {}",
            round_mm(t.x * 1000.0),
            round_mm(t.y * 1000.0),
            round_mm(t.heading.to_degrees())
        );
    }
    line.push('\n');
    line
}

/// Numbers without binary noise (1500 rather than 1500.0000000000002), to 1e-9.
fn round_mm(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn read(path: &Path) -> Result<String, DatasetError> {
    std::fs::read_to_string(path).map_err(|source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn read_info(dir: &Path) -> Result<DatasetInfo, DatasetError> {
    let path = dir.join(INFO_FILE);
    let text = read(&path)?;
    let info: DatasetInfo = serde_json::from_str(&text).map_err(|e| DatasetError::Info {
        path: path.clone(),
        message: e.to_string(),
    })?;
    info.geometry
        .validate()
        .map_err(|source| DatasetError::Geometry { path, source })?;
    Ok(info)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    let tmp = path.with_extension("tmp");
    let io = |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// A data set written one image at a time, as a robot records it: every
/// moment the folder is a valid data set of the images so far.
///
/// `dataset.json` is written first (whole, then renamed); each image is written
/// whole under a temporary name and renamed before its row is appended to
/// `database_entries.csv` and synced. A process killed at any point leaves
/// the rows of the images written before, and at most an image without a
/// row, which the next append of that name replaces. Opening a folder that
/// holds a data set continues it.
#[derive(Debug)]
pub struct DatasetAppender {
    root: PathBuf,
    entries: Vec<DatasetEntry>,
    with_truth: bool,
    file: std::fs::File,
}

impl DatasetAppender {
    /// Opens `dir` for appending: a folder that is missing or empty gets
    /// `info` and an entries file with its header (the truth columns when
    /// `with_truth`); a folder that holds a data set is continued, when its
    /// geometry is `info`'s (the truth columns as its header has them). A
    /// last row cut short by a crash is dropped.
    pub fn open(dir: &Path, info: &DatasetInfo, with_truth: bool) -> Result<Self, DatasetError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| DatasetError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let entries_path = dir.join(ENTRIES_FILE);
        let info_path = dir.join(INFO_FILE);
        if info_path.is_file() {
            let old = read_info(dir)?;
            if old.geometry != info.geometry {
                return Err(DatasetError::Info {
                    path: info_path,
                    message: "the data set was recorded with another camera geometry; record into a new folder".into(),
                });
            }
            let mut text = if entries_path.is_file() {
                read(&entries_path)?
            } else {
                String::new()
            };
            // A row cut short: everything after the last line end goes.
            let whole = text.rfind('\n').map_or(0, |i| i + 1);
            if whole < text.len() || text.is_empty() {
                text.truncate(whole);
                if text.is_empty() {
                    text = entries_header(with_truth);
                }
                write_atomic(&entries_path, text.as_bytes())?;
            }
            let entries = parse_entries(&text, &entries_path)?;
            let with_truth = text
                .lines()
                .next()
                .is_some_and(|h| h.contains(TRUTH_COLUMNS[0]));
            let file = std::fs::OpenOptions::new()
                .append(true)
                .open(&entries_path)
                .map_err(io(&entries_path))?;
            return Ok(Self {
                root: dir.to_path_buf(),
                entries,
                with_truth,
                file,
            });
        }
        let occupied = std::fs::read_dir(dir).map_err(io(dir))?.next().is_some();
        if occupied {
            return Err(DatasetError::Info {
                path: dir.to_path_buf(),
                message: "holds files but no data set; record into an empty or new folder".into(),
            });
        }
        let text = serde_json::to_string_pretty(info).expect("the info serialises");
        write_atomic(&info_path, text.as_bytes())?;
        write_atomic(&entries_path, entries_header(with_truth).as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&entries_path)
            .map_err(io(&entries_path))?;
        Ok(Self {
            root: dir.to_path_buf(),
            entries: Vec::new(),
            with_truth,
            file,
        })
    }

    /// The rows so far, in order.
    pub fn entries(&self) -> &[DatasetEntry] {
        &self.entries
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Writes `image` (an encoded image file) as `entry.file`, then appends
    /// and syncs its row. The file must be a plain name not used by an
    /// earlier row.
    pub fn append(&mut self, entry: DatasetEntry, image: &[u8]) -> Result<(), DatasetError> {
        use std::io::Write as _;
        let path = self.root.join(&entry.file);
        let plain = entry.file.components().count() == 1
            && entry.file.file_name().is_some()
            && !entry.file.to_string_lossy().contains([',', '\n', '\r']);
        if !plain || self.entries.iter().any(|e| e.file == entry.file) {
            return Err(DatasetError::Info {
                path,
                message: "not a new plain file name for an image of the data set".into(),
            });
        }
        write_atomic(&path, image)?;
        let row = entry_row(&entry, self.with_truth);
        let entries_path = self.root.join(ENTRIES_FILE);
        let io = |source| DatasetError::Io {
            path: entries_path.clone(),
            source,
        };
        self.file.write_all(row.as_bytes()).map_err(io)?;
        self.file.sync_data().map_err(io)?;
        self.entries.push(entry);
        Ok(())
    }
}

const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "bmp", "pgm", "ppm", "tif", "tiff"];

/// `<x>_<y>.<image extension>` -> (x, y).
fn grid_cell(name: &str) -> Option<(i32, i32)> {
    let (stem, ext) = name.rsplit_once('.')?;
    if !IMAGE_EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str()) {
        return None;
    }
    let (x, y) = stem.split_once('_')?;
    Some((x.parse().ok()?, y.parse().ok()?))
}

/// Parses the entries file: columns found by their header names, so that files
/// with more columns (as BoB robotics writes them) load too.
fn parse_entries(text: &str, path: &Path) -> Result<Vec<DatasetEntry>, DatasetError> {
    let err = |line: usize, message: String| DatasetError::Entries {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Ok(Vec::new());
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let column = |want: &str| {
        names
            .iter()
            .position(|n| n.eq_ignore_ascii_case(want))
            .ok_or_else(|| err(1, format!("no column '{want}' in the header")))
    };
    let (cx, cy, cz, ch, cf) = (
        column("X [mm]")?,
        column("Y [mm]")?,
        column("Z [mm]")?,
        column("Heading [degrees]")?,
        column("Filename")?,
    );
    // The true pose, when all three of its columns are there.
    let truth = TRUTH_COLUMNS
        .iter()
        .map(|c| names.iter().position(|n| n.eq_ignore_ascii_case(c)))
        .collect::<Option<Vec<usize>>>();
    let mut entries = Vec::new();
    for (i, line) in lines {
        let line_no = i + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(err(
                line_no,
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let num = |c: usize| -> Result<f64, DatasetError> {
            fields[c]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        line_no,
                        format!("'{}' is not a number ({})", fields[c], names[c]),
                    )
                })
        };
        let file = PathBuf::from(fields[cf]);
        if fields[cf].is_empty()
            || file.is_absolute()
            || file.components().any(|c| c.as_os_str() == "..")
        {
            return Err(err(
                line_no,
                format!("'{}' is not a file name inside the data set", fields[cf]),
            ));
        }
        let truth = match &truth {
            Some(t) => Some(Pose2::new(
                num(t[0])? / 1000.0,
                num(t[1])? / 1000.0,
                num(t[2])?.to_radians(),
            )),
            None => None,
        };
        entries.push(DatasetEntry {
            pose: Pose2::new(num(cx)? / 1000.0, num(cy)? / 1000.0, num(ch)?.to_radians()),
            z: num(cz)? / 1000.0,
            file,
            truth,
        });
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("cataglyph-dataset-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn write_then_load_round_trip() {
        let dir = temp("round");
        let ds = Dataset {
            root: dir.clone(),
            info: DatasetInfo {
                geometry: ImageGeometry::cylindrical(720, 180, 1.2),
                source: Some(ImageSource::from("test")),
            },
            entries: vec![
                DatasetEntry {
                    pose: Pose2::new(1.5, 0.3, 0.0),
                    z: 1.0,
                    file: "0_0.png".into(),
                    truth: None,
                },
                DatasetEntry {
                    pose: Pose2::new(-2.0, 4.25, 1.0),
                    z: 1.0,
                    file: "a b.png".into(),
                    truth: None,
                },
            ],
        };
        ds.write_index().unwrap();
        let back = Dataset::load(&dir).unwrap();
        assert_eq!(back.info, ds.info);
        for (a, b) in back.entries.iter().zip(&ds.entries) {
            assert_eq!(a.file, b.file);
            assert!((a.pose.x - b.pose.x).abs() < 1e-9 && (a.pose.y - b.pose.y).abs() < 1e-9);
            assert!((a.pose.heading - b.pose.heading).abs() < 1e-9 && (a.z - b.z).abs() < 1e-9);
        }
        assert_eq!(back.entries[1].name(), "a b");
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn bob_style_entries_with_more_columns_load() {
        let text = "X [mm], Y [mm], Z [mm], Heading [degrees], Filename, Grid X, Grid Y\n\
                    100, 200, 0, 90, image_0.jpg, 0, 0\n";
        let e = parse_entries(text, Path::new("x.csv")).unwrap();
        assert_eq!(e.len(), 1);
        assert!((e[0].pose.y - 0.2).abs() < 1e-12);
        assert!((e[0].pose.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn bad_entries_name_the_line() {
        for (text, word) in [
            ("X [mm], Y [mm], Filename\n1, 2, a.png\n", "Z [mm]"),
            (
                "X [mm], Y [mm], Z [mm], Heading [degrees], Filename\n1, 2, 3, x, a.png\n",
                ":2:",
            ),
            (
                "X [mm], Y [mm], Z [mm], Heading [degrees], Filename\n1, 2, 3\n",
                "fields",
            ),
            (
                "X [mm], Y [mm], Z [mm], Heading [degrees], Filename\n1, 2, 3, 4, ../a.png\n",
                "inside",
            ),
            (
                "X [mm], Y [mm], Z [mm], Heading [degrees], Filename\n1, 2, 3, inf, a.png\n",
                "number",
            ),
        ] {
            let e = parse_entries(text, Path::new("x.csv"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(word), "{e} should contain {word}");
        }
    }

    #[test]
    fn grid_and_errors() {
        let dir = temp("grid");
        for name in ["0_0.png", "1_0.png", "0_-1.jpg", "notes.txt", "x_1.png"] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        let g =
            Dataset::load_grid(&dir, 0.3, Some(ImageGeometry::cylindrical(10, 10, 1.0))).unwrap();
        assert_eq!(g.entries.len(), 3);
        assert!((g.entries[0].pose.y + 0.3).abs() < 1e-12);
        assert!(Dataset::load_grid(&dir, 0.0, None).is_err());
        // no dataset.json: the error names it
        let e = Dataset::load_grid(&dir, 0.3, None).unwrap_err().to_string();
        assert!(e.contains(INFO_FILE), "{e}");
        let e = Dataset::load(&dir).unwrap_err().to_string();
        assert!(e.contains(INFO_FILE), "{e}");
        std::fs::write(
            dir.join(INFO_FILE),
            "{\"geometry\": {\"kind\": \"cylindrical\"}}",
        )
        .unwrap();
        assert!(matches!(
            Dataset::load(&dir),
            Err(DatasetError::Info { .. })
        ));
        let empty = temp("empty");
        assert!(matches!(
            Dataset::load_grid(&empty, 1.0, Some(ImageGeometry::cylindrical(10, 10, 1.0))),
            Err(DatasetError::Empty(_))
        ));
        std::fs::remove_dir_all(dir).unwrap();
        std::fs::remove_dir_all(empty).unwrap();
    }

    #[test]
    fn an_image_source_reads_and_writes_as_before() {
        for text in [
            "rendered world 'robot-lab'",
            "rendered world 'robot-lab' at 4 x 9",
            "rendered world 'robot-lab'at  4 x 9 ",
            "rendered world 'worlds/my room.json' at (1.0, 2.0, 0.0)",
            "a Pioneer in the basement",
            "rendered world ''",
            "rendered world 'unclosed",
            "",
        ] {
            let source = ImageSource::from(text);
            assert_eq!(source.to_string(), text, "{source:?}");
            let json = serde_json::to_string(&source).unwrap();
            assert_eq!(serde_json::from_str::<ImageSource>(&json).unwrap(), source);
        }
        assert_eq!(
            ImageSource::from("rendered world 'robot-lab' at 4 x 9").world(),
            Some("robot-lab")
        );
        assert_eq!(ImageSource::from("rendered world ''").world(), None);
        assert_eq!(ImageSource::from("a robot").world(), None);
        assert_eq!(
            ImageSource::rendered("square-room").to_string(),
            "rendered world 'square-room'"
        );
    }
    fn entry(i: usize, truth: Option<Pose2>) -> DatasetEntry {
        DatasetEntry {
            pose: Pose2::new(i as f64 * 0.5, -0.25, 0.1 * i as f64),
            z: 1.0,
            file: format!("p{i:03}.png").into(),
            truth,
        }
    }

    #[test]
    fn an_appended_data_set_loads_at_every_moment_and_resumes() {
        let dir = temp("append");
        let info = DatasetInfo {
            geometry: ImageGeometry::cylindrical(720, 180, 1.2),
            source: Some(ImageSource::rendered("robot-lab")),
        };
        let mut rec = DatasetAppender::open(&dir, &info, true).unwrap();
        // Before any image: the folder is a data set of no image.
        assert!(matches!(Dataset::load(&dir), Err(DatasetError::Empty(_))));
        rec.append(entry(0, Some(Pose2::new(6.0, 1.0, 0.5))), b"zero")
            .unwrap();
        assert_eq!(Dataset::load(&dir).unwrap().entries.len(), 1);
        rec.append(entry(1, None), b"one").unwrap();
        // The same name twice, a path, a comma: refused, nothing written.
        for file in ["p001.png", "sub/p9.png", "a,b.png", ""] {
            let e = DatasetEntry {
                file: file.into(),
                ..entry(2, None)
            };
            assert!(rec.append(e, b"x").is_err(), "{file}");
        }
        drop(rec);
        // A crash in the middle of a row: the cut row is dropped on resume.
        let csv = dir.join(ENTRIES_FILE);
        let mut text = std::fs::read_to_string(&csv).unwrap();
        text.push_str("1000, 20");
        std::fs::write(&csv, &text).unwrap();
        let mut rec = DatasetAppender::open(&dir, &info, false).unwrap();
        assert_eq!(rec.entries().len(), 2);
        rec.append(entry(2, Some(Pose2::new(7.0, 1.0, 0.0))), b"two")
            .unwrap();
        let back = Dataset::load(&dir).unwrap();
        assert_eq!(back.info, info);
        assert_eq!(back.entries.len(), 3);
        let t = back.entries[0].truth.unwrap();
        assert!(
            (t.x - 6.0).abs() < 1e-9 && (t.heading - 0.5).abs() < 1e-9,
            "{t:?}"
        );
        // A row without a truth keeps its pose as the truth column.
        let (t, p) = (back.entries[1].truth.unwrap(), back.entries[1].pose);
        assert!(t.distance_to(&p) < 1e-9 && (t.heading - p.heading).abs() < 1e-9);
        assert!((back.entries[2].pose.x - 1.0).abs() < 1e-9);
        assert_eq!(std::fs::read(dir.join("p002.png")).unwrap(), b"two");
        // Another camera, or a folder that is something else: refused.
        let other = DatasetInfo {
            geometry: ImageGeometry::cylindrical(360, 90, 1.2),
            source: None,
        };
        let e = DatasetAppender::open(&dir, &other, true).unwrap_err();
        assert!(e.to_string().contains("another camera"), "{e}");
        let busy = temp("busy");
        std::fs::write(busy.join("notes.txt"), b"x").unwrap();
        let e = DatasetAppender::open(&busy, &info, true).unwrap_err();
        assert!(e.to_string().contains("no data set"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
        std::fs::remove_dir_all(busy).unwrap();
    }
}
