use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong with a map file, worded for the person who gave the path.
#[derive(Debug, Error)]
pub enum MapError {
    /// No file at the path.
    #[error("{}: no such map file", .0.display())]
    NotFound(PathBuf),
    /// The file exists and is not a Cataglyph map.
    #[error("{}: not a Cataglyph map ({})", path.display(), one_line(reason))]
    NotAMap {
        /// The file.
        path: PathBuf,
        /// What it is instead.
        reason: String,
    },
    /// The file is a map but damaged.
    #[error("{}: the map is corrupt ({})", path.display(), one_line(detail))]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// A map written by a newer version of Cataglyph.
    #[error("{}: map schema version {found} is newer than this program reads (up to {supported}); update Cataglyph", path.display())]
    NewerSchema {
        /// The file.
        path: PathBuf,
        /// Its schema version.
        found: u32,
        /// The newest version this build reads.
        supported: u32,
    },
    /// A map whose build never finished.
    #[error("{}: the map is incomplete (its build was interrupted); build it again", .0.display())]
    Incomplete(PathBuf),
    /// `MapWriter::create` on a path that exists.
    #[error("{}: already exists; remove it or choose another path", .0.display())]
    Exists(PathBuf),
    /// The map file cannot be created (no such folder, no permission).
    #[error("{}: cannot create the map file ({})", path.display(), one_line(&source.to_string()))]
    Create {
        /// The file.
        path: PathBuf,
        /// SQLite's reason.
        source: rusqlite::Error,
    },
    /// A place or edge that cannot be stored as given.
    #[error("invalid map content: {0}")]
    Invalid(String),
    /// A file-system error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// An SQLite error not covered above.
    #[error("map database: {}", one_line(&.0.to_string()))]
    Sqlite(#[from] rusqlite::Error),
    /// Writing the JSON export failed.
    #[error("map export: {0}")]
    Export(#[from] serde_json::Error),
}

/// `text` on one line: SQLite quotes schema statements, line breaks and all, in
/// its messages, and an error is one line.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_quoting_sql_stay_on_one_line() {
        let e = MapError::Corrupt {
            path: "m.sqlite".into(),
            detail: "malformed schema \"TABLE edges (\n    a INTEGER,\n    b INTEGER\n)\"".into(),
        };
        assert_eq!(
            e.to_string(),
            "m.sqlite: the map is corrupt (malformed schema \"TABLE edges ( a INTEGER, b INTEGER )\")"
        );
    }
}
