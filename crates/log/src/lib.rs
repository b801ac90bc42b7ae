//! Runs recorded in the robotics ecosystem's formats, so that a navigation
//! can be watched in Foxglove (or any tool that reads MCAP) as it happens and
//! afterwards.
//!
//! - [`schema`]: Foxglove's well-known message types (`foxglove.CompressedImage`,
//!   `foxglove.PoseInFrame`, `foxglove.SceneUpdate`, ...) as serde types with
//!   their JSON schemas: every channel is `json`-encoded with a `jsonschema`
//!   schema, which Foxglove reads like its protobuf schemas.
//! - [`Channel`], [`Message`], [`Sink`]: what is logged and where it goes.
//! - [`McapLog`]: an MCAP file, chunked and flushed so that a run killed
//!   half-way leaves every message written before the kill readable.
//! - [`live`]: a server of the Foxglove WebSocket protocol that never makes its
//!   publisher wait (bounded queues per client, oldest dropped and counted).
//! - [`read`]: an MCAP file read back, a truncated one included (its summary
//!   rebuilt from the records), and [`read::LogInfo`] of what it holds.
//! - [`Recorder`]: a thread that encodes and writes the messages of a run to
//!   its sinks, so that the control loop hands them over and goes on.
#![deny(missing_docs)]

mod channel;
mod error;
pub mod live;
mod mcap_file;
pub mod read;
mod recorder;
pub mod schema;

pub use channel::{Channel, Message, Sink, Time};
pub use error::LogError;
pub use mcap_file::McapLog;
pub use recorder::{Payload, Recorder, RecorderStats};

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
