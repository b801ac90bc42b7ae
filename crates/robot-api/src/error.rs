//! The one error of the device traits.

use thiserror::Error;

/// What a device behind the traits can report: small on purpose, so that a
/// driver of any protocol maps its own errors onto it and the navigation loop
/// can tell the cases it treats differently (a lost link, a value outside
/// the hardware's range, a device that did not answer in time).
#[derive(Debug, Error)]
pub enum DeviceError {
    /// The device stopped answering.
    #[error("link to the robot lost: {0}")]
    LinkLost(String),
    /// The session was closed on purpose (shutdown, Ctrl-C, drop).
    #[error("connection closed: {0}")]
    Closed(String),
    /// A command outside what the hardware can do.
    #[error("out of range: {0}")]
    OutOfRange(String),
    /// No answer in time.
    #[error("timed out: {0}")]
    Timeout(String),
    /// The pan-tilt unit refused or failed a move.
    #[error("pan-tilt unit: {0}")]
    PanTilt(String),
    /// The camera failed.
    #[error("camera: {0}")]
    Camera(String),
    /// The bytes on the link did not decode or encode.
    #[error("protocol: {0}")]
    Protocol(String),
    /// An I/O error on the link.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
}

/// The result of a device call.
pub type DeviceResult<T> = std::result::Result<T, DeviceError>;
