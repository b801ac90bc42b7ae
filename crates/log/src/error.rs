//! What goes wrong while logging or reading a log.

use std::path::PathBuf;

/// An error of a log file, a live server or a message.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be created, written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The file does not start with MCAP's magic bytes.
    #[error("{0}: not an MCAP file (no MCAP magic at its start)")]
    NotMcap(PathBuf),
    /// The MCAP library refused a record.
    #[error("{path}: {message}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The library's message.
        message: String,
    },
    /// A message could not be encoded.
    #[error("cannot encode a message on {topic}: {message}")]
    Encode {
        /// The channel's topic.
        topic: String,
        /// Why.
        message: String,
    },
    /// The live server could not listen.
    #[error("cannot serve Foxglove on {addr}: {source}")]
    Listen {
        /// The address asked for.
        addr: String,
        /// What the system said.
        source: std::io::Error,
    },
}
