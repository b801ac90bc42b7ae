//! The tables of a map file, its version, and what `open` checks.
//!
//! A map is identified twice: SQLite's `application_id` header field holds
//! [`APPLICATION_ID`] ("CGLY"), and the `meta` table holds `schema_version`.
//! The `state` key is `building` from the first write until
//! [`crate::MapWriter::finish`] sets it to `complete` in the last transaction,
//! together with the place and feature counts that open checks again.

use std::path::Path;

use rusqlite::{Connection, OptionalExtension};

use crate::MapError;

/// The schema version this build writes and the newest it reads.
pub const SCHEMA_VERSION: u32 = 2;

/// The first schema version with the `strips` table: maps of version 1 load
/// without strips.
pub(crate) const STRIPS_SINCE: u32 = 2;

/// SQLite `application_id` of a Cataglyph map: the bytes "CGLY".
pub const APPLICATION_ID: i32 = i32::from_be_bytes(*b"CGLY");

/// The first bytes of every SQLite 3 file.
const SQLITE_HEADER: &[u8; 16] = b"SQLite format 3\0";

/// The tables of schema version 2 (version 1 had all but `strips`).
pub(crate) const CREATE_TABLES: &str = "
CREATE TABLE meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE places (
    id INTEGER PRIMARY KEY CHECK (id BETWEEN 0 AND 4294967295),
    name TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
    x REAL,
    y REAL,
    heading REAL,
    compass REAL,
    image TEXT,
    CHECK ((x IS NULL) = (y IS NULL) AND (x IS NULL) = (heading IS NULL))
);
CREATE TABLE features (
    place INTEGER NOT NULL REFERENCES places(id),
    idx INTEGER NOT NULL,
    azimuth REAL NOT NULL,
    elevation REAL NOT NULL,
    scale REAL NOT NULL,
    descriptor BLOB,
    PRIMARY KEY (place, idx)
) WITHOUT ROWID;
CREATE TABLE edges (
    a INTEGER NOT NULL REFERENCES places(id),
    b INTEGER NOT NULL REFERENCES places(id),
    weight REAL,
    PRIMARY KEY (a, b),
    CHECK (a < b)
) WITHOUT ROWID;
CREATE TABLE strips (
    place INTEGER PRIMARY KEY REFERENCES places(id),
    columns INTEGER NOT NULL,
    rows INTEGER NOT NULL,
    top_deg REAL NOT NULL,
    bottom_deg REAL NOT NULL,
    cells BLOB NOT NULL
);
CREATE TABLE vocabulary (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    format TEXT NOT NULL,
    words INTEGER NOT NULL,
    data BLOB NOT NULL
);
";

/// The table of true poses, made with a map's first place that has one (a
/// simulated recording): optional, so that maps without it stay as they
/// were, and readers that do not know it ignore it.
pub(crate) const CREATE_TRUTHS: &str = "
CREATE TABLE truths (
    place INTEGER PRIMARY KEY REFERENCES places(id),
    x REAL NOT NULL,
    y REAL NOT NULL,
    heading REAL NOT NULL
);
";

/// The table of the features' strengths and stability marks, made with a
/// map's first feature that has a strength: optional like `truths`. A row
/// per feature with a strength; `stable` is NULL until the build marks it
/// (1: seen again from a neighbour, 0: not).
pub(crate) const CREATE_STRENGTHS: &str = "
CREATE TABLE strengths (
    place INTEGER NOT NULL REFERENCES places(id),
    idx INTEGER NOT NULL,
    contrast REAL NOT NULL,
    response REAL NOT NULL,
    stable INTEGER CHECK (stable IN (0, 1)),
    PRIMARY KEY (place, idx)
) WITHOUT ROWID;
";

/// Keys of the `meta` table.
pub(crate) mod keys {
    pub const SCHEMA_VERSION: &str = "schema_version";
    pub const STATE: &str = "state";
    pub const DETECTOR: &str = "detector";
    pub const PARAMETERS: &str = "parameters";
    pub const WRITER: &str = "writer";
    pub const PLACES: &str = "place_count";
    pub const FEATURES: &str = "feature_count";
    pub const STABILITY_MODEL: &str = "stability_model";
}

/// Values of the `state` key.
pub(crate) const BUILDING: &str = "building";
pub(crate) const COMPLETE: &str = "complete";

/// A `meta` value, if the key is there.
pub(crate) fn meta(conn: &Connection, key: &str) -> rusqlite::Result<Option<String>> {
    conn.query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0))
        .optional()
}

/// Checks the bytes at the start of the file before SQLite reads it: random
/// bytes and empty files get a clear "not a map" rather than SQLite's words.
pub(crate) fn check_header(path: &Path) -> Result<(), MapError> {
    use std::io::Read;
    let io = |source| MapError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut head = [0u8; 100];
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut got = 0;
    while got < head.len() {
        match file.read(&mut head[got..]).map_err(io)? {
            0 => break,
            n => got += n,
        }
    }
    let not_a_map = |reason: &str| MapError::NotAMap {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    };
    if got == 0 {
        return Err(not_a_map("the file is empty"));
    }
    if got < 100 || &head[..16] != SQLITE_HEADER {
        return Err(not_a_map("not an SQLite database"));
    }
    // application_id: big-endian at offset 68 of the database header.
    let app = i32::from_be_bytes([head[68], head[69], head[70], head[71]]);
    if app != APPLICATION_ID {
        return Err(not_a_map("an SQLite database of another application"));
    }
    Ok(())
}

/// The checks after SQLite opened the file: integrity, the schema version and
/// whether the build finished; the file's schema version.
pub(crate) fn check_open(conn: &Connection, path: &Path) -> Result<u32, MapError> {
    let corrupt = |detail: String| MapError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    let verdict: String = conn
        .query_row("PRAGMA quick_check(1)", [], |r| r.get(0))
        .map_err(|e| sqlite_error(e, path))?;
    if verdict != "ok" {
        // SQLite's report spans lines; keep the error to one.
        let lines: Vec<&str> = verdict.lines().filter(|l| !l.starts_with("***")).collect();
        return Err(corrupt(lines.join("; ")));
    }
    let version = meta(conn, keys::SCHEMA_VERSION)
        .map_err(|e| sqlite_error(e, path))?
        .ok_or_else(|| corrupt("no schema version".into()))?;
    let version: u32 = version
        .parse()
        .map_err(|_| corrupt(format!("schema version '{version}' is not a number")))?;
    if version > SCHEMA_VERSION {
        return Err(MapError::NewerSchema {
            path: path.to_path_buf(),
            found: version,
            supported: SCHEMA_VERSION,
        });
    }
    if version < 1 {
        return Err(corrupt(format!("schema version {version} does not exist")));
    }
    match meta(conn, keys::STATE)
        .map_err(|e| sqlite_error(e, path))?
        .as_deref()
    {
        Some(COMPLETE) => Ok(version),
        Some(BUILDING) => Err(MapError::Incomplete(path.to_path_buf())),
        other => Err(corrupt(format!("unknown state {other:?}"))),
    }
}

/// An SQLite error while reading `path`, sorted into the map's errors: a
/// damaged file is [`MapError::Corrupt`], a file that is no database is
/// [`MapError::NotAMap`].
pub(crate) fn sqlite_error(e: rusqlite::Error, path: &Path) -> MapError {
    use rusqlite::ErrorCode;
    match e.sqlite_error_code() {
        Some(ErrorCode::DatabaseCorrupt) => MapError::Corrupt {
            path: path.to_path_buf(),
            detail: e.to_string(),
        },
        Some(ErrorCode::NotADatabase) => MapError::NotAMap {
            path: path.to_path_buf(),
            reason: e.to_string(),
        },
        _ => match e {
            // A value of the wrong type or range: written by something else.
            rusqlite::Error::InvalidColumnType(..)
            | rusqlite::Error::FromSqlConversionFailure(..)
            | rusqlite::Error::IntegralValueOutOfRange(..) => MapError::Corrupt {
                path: path.to_path_buf(),
                detail: e.to_string(),
            },
            // A table or column missing: not the schema this version wrote.
            rusqlite::Error::SqliteFailure(_, Some(ref m)) if m.starts_with("no such") => {
                MapError::Corrupt {
                    path: path.to_path_buf(),
                    detail: m.clone(),
                }
            }
            other => MapError::Sqlite(other),
        },
    }
}
