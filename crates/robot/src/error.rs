//! The errors of the robot crate.

use cataglyph_robot_api::DeviceError;
use thiserror::Error;

use crate::codec::CodecError;

/// Everything that can go wrong talking to the robot, the pan-tilt unit or the camera.
#[derive(Debug, Error)]
pub enum RobotError {
    /// An address that is neither a device path nor `tcp://host:port`.
    #[error("bad address {0:?}: expected a device such as /dev/ttyUSB0 or tcp://host:port")]
    BadAddress(String),
    /// The device does not exist.
    #[error("{port}: no such device")]
    NoDevice {
        /// The address.
        port: String,
    },
    /// Another program holds the device.
    #[error("{port}: busy, another program has it open")]
    Busy {
        /// The address.
        port: String,
    },
    /// The device or server could not be opened.
    #[error("{port}: cannot open: {message}")]
    Open {
        /// The address.
        port: String,
        /// Why.
        message: String,
    },
    /// Nothing came back at any rate tried.
    #[error("{port}: no answer to SYNC at {tried} ({})", no_answer_hint(port))]
    NoAnswer {
        /// The address.
        port: String,
        /// The rates tried, for people.
        tried: String,
    },
    /// Bytes came back, but never a valid P2OS packet.
    #[error("{port}: not a Pioneer: {bytes} bytes came back without one valid P2OS packet")]
    NotPioneer {
        /// The address.
        port: String,
        /// How many bytes were seen.
        bytes: u64,
    },
    /// The handshake began and then went wrong.
    #[error("{port}: handshake failed: {reason}")]
    Handshake {
        /// The address.
        port: String,
        /// What went wrong.
        reason: String,
    },
    /// A robot whose conversion factors are not known.
    #[error("robot {class}/{subclass} is not supported (known subclasses: {known})")]
    UnknownRobot {
        /// Its class.
        class: String,
        /// Its subclass.
        subclass: String,
        /// The subclasses known.
        known: String,
    },
    /// The robot stopped answering.
    #[error("link to the robot lost: {0}")]
    LinkLost(String),
    /// The session was closed (shutdown, Ctrl-C, drop).
    #[error("connection closed: {0}")]
    Closed(String),
    /// A packet or argument that does not encode or decode.
    #[error("protocol: {0}")]
    Codec(#[from] CodecError),
    /// A value outside what the hardware can do.
    #[error("out of range: {0}")]
    OutOfRange(String),
    /// No answer in time.
    #[error("timed out: {0}")]
    Timeout(String),
    /// The pan-tilt unit said nothing to its start-up commands.
    #[error("{port}: no answer from the pan-tilt unit to its start-up ({hint})")]
    PtuSilent {
        /// The port, or the robot's AUX port.
        port: String,
        /// What to check.
        hint: &'static str,
    },
    /// The pan-tilt unit answered with an error.
    #[error("pan-tilt unit: {0}")]
    Ptu(String),
    /// An axis of the pan-tilt unit ran into its limit.
    #[error("pan-tilt unit: the {0} axis hit its limit")]
    PtuLimit(&'static str),
    /// The camera failed.
    #[error("camera: {0}")]
    Camera(String),
    /// An I/O error on the link.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
}

/// The crate's result type.
pub type Result<T, E = RobotError> = std::result::Result<T, E>;

/// What a driver's error is to the navigation loop: the cases it tells apart
/// keep their kind, and an error of the connection (which a connected driver
/// cannot meet) reads as a lost link, with its message.
impl From<RobotError> for DeviceError {
    fn from(e: RobotError) -> Self {
        match e {
            RobotError::LinkLost(m) => DeviceError::LinkLost(m),
            RobotError::Closed(m) => DeviceError::Closed(m),
            RobotError::OutOfRange(m) => DeviceError::OutOfRange(m),
            RobotError::Timeout(m) => DeviceError::Timeout(m),
            RobotError::Ptu(m) => DeviceError::PanTilt(m),
            RobotError::PtuLimit(axis) => {
                DeviceError::PanTilt(format!("the {axis} axis hit its limit"))
            }
            RobotError::Camera(m) => DeviceError::Camera(m),
            RobotError::Codec(c) => DeviceError::Protocol(c.to_string()),
            RobotError::Io(e) => DeviceError::Io(e),
            e @ (RobotError::BadAddress(_)
            | RobotError::NoDevice { .. }
            | RobotError::Busy { .. }
            | RobotError::Open { .. }
            | RobotError::NoAnswer { .. }
            | RobotError::PtuSilent { .. }
            | RobotError::NotPioneer { .. }
            | RobotError::Handshake { .. }
            | RobotError::UnknownRobot { .. }) => DeviceError::LinkLost(e.to_string()),
        }
    }
}

/// What to check when a robot does not answer: the cable of a serial port,
/// the server of a TCP address.
fn no_answer_hint(port: &str) -> &'static str {
    if port.starts_with("tcp://") {
        "is the robot's server running, and does it forward to the robot?"
    } else {
        "is the robot on and the cable in?"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn device_errors_read_as_the_driver_errors_did() {
        let cases = [
            RobotError::LinkLost("no SIP for 2 s".into()),
            RobotError::Closed("Ctrl-C".into()),
            RobotError::OutOfRange("speed 9 m/s".into()),
            RobotError::Timeout("turn".into()),
            RobotError::Ptu("! Maximum allowable pan position exceeded".into()),
            RobotError::PtuLimit("pan"),
            RobotError::Camera("no frame".into()),
        ];
        for e in cases {
            let before = e.to_string();
            assert_eq!(DeviceError::from(e).to_string(), before);
        }
        let e = DeviceError::from(RobotError::PtuLimit("tilt"));
        assert!(
            matches!(&e, DeviceError::PanTilt(m) if m == "the tilt axis hit its limit"),
            "{e}"
        );
        // A robot behind a TCP server has no cable to check.
        let tcp = RobotError::NoAnswer {
            port: "tcp://10.0.0.2:8101".into(),
            tried: "9600 baud".into(),
        };
        assert!(tcp.to_string().contains("server"), "{tcp}");
        assert!(!tcp.to_string().contains("cable"), "{tcp}");
        let serial = RobotError::NoAnswer {
            port: "/dev/ttyS0".into(),
            tried: "9600 and 115200 baud".into(),
        };
        assert!(serial.to_string().contains("cable"), "{serial}");
        let e = DeviceError::from(RobotError::NoDevice {
            port: "/dev/ttyS9".into(),
        });
        assert!(
            matches!(&e, DeviceError::LinkLost(m) if m.contains("no such device")),
            "{e}"
        );
    }
}
