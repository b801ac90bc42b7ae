//! P2OS client commands: numbers, arguments and their packets.

use crate::codec::{command_packet, Arg, CodecError, Packet};

/// Command numbers of the client protocol.
#[allow(missing_docs)]
pub mod id {
    pub const PULSE: u8 = 0;
    pub const OPEN: u8 = 1;
    pub const CLOSE: u8 = 2;
    pub const ENABLE: u8 = 4;
    pub const SETA: u8 = 5;
    pub const SETV: u8 = 6;
    pub const SETO: u8 = 7;
    pub const MOVE: u8 = 8;
    pub const ROTATE: u8 = 9;
    pub const SETRV: u8 = 10;
    pub const VEL: u8 = 11;
    pub const HEAD: u8 = 12;
    pub const DHEAD: u8 = 13;
    pub const CONFIG: u8 = 18;
    pub const RVEL: u8 = 21;
    pub const SETRA: u8 = 23;
    pub const SONAR: u8 = 28;
    pub const STOP: u8 = 29;
    pub const VEL2: u8 = 32;
    pub const TTY2: u8 = 42;
    pub const GETAUX: u8 = 43;
    pub const BUMPSTALL: u8 = 44;
    pub const HOSTBAUD: u8 = 50;
    pub const ESTOP: u8 = 55;
    pub const SIM_SET_POSE: u8 = 224;
    pub const SIM_RESET: u8 = 225;
    pub const SIM_EXIT: u8 = 239;
}

/// The handshake's SYNC packets share their bytes with PULSE, OPEN and CLOSE.
pub const SYNC0: u8 = id::PULSE;
/// See [`SYNC0`].
pub const SYNC1: u8 = id::OPEN;
/// See [`SYNC0`].
pub const SYNC2: u8 = id::CLOSE;

/// A client command with its argument, in the robot's units.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// Keep-alive (and SYNC0 during the handshake).
    Pulse,
    /// Start the session (and SYNC1 during the handshake).
    Open,
    /// End the session (and SYNC2 during the handshake).
    Close,
    /// Motors on or off.
    Enable(bool),
    /// Translational acceleration (positive) or deceleration (negative), mm/s^2.
    SetA(i32),
    /// Largest translational speed, mm/s.
    SetV(i32),
    /// Odometry back to 0, 0, 0.
    SetO,
    /// Move a distance, mm.
    Move(i32),
    /// Rotate at deg/s.
    Rotate(i32),
    /// Largest rotational speed, deg/s.
    SetRv(i32),
    /// Translational velocity, mm/s.
    Vel(i32),
    /// Turn to an absolute heading, degrees.
    Head(i32),
    /// Turn by a relative heading, degrees.
    DHead(i32),
    /// Ask for the configuration packet.
    Config,
    /// Rotational velocity, deg/s.
    RVel(i32),
    /// Rotational acceleration, deg/s^2.
    SetRa(i32),
    /// Sonar on or off.
    Sonar(bool),
    /// Stop, decelerating.
    Stop,
    /// Wheel speeds, each a signed multiple of the VEL2 divisor.
    Vel2 {
        /// Left wheel units.
        left: i8,
        /// Right wheel units.
        right: i8,
    },
    /// Bytes out of the auxiliary serial port.
    Tty2(Vec<u8>),
    /// Read bytes from the auxiliary port.
    GetAux(u16),
    /// Stop on bumper contact, 0..3.
    BumpStall(u8),
    /// Switch the serial rate, code 0..4.
    HostBaud(u8),
    /// Emergency stop.
    EStop,
    /// Simulator only: put the robot at a world pose (mm, mm, degrees).
    SimSetPose {
        /// x, mm.
        x: i32,
        /// y, mm.
        y: i32,
        /// Heading, degrees.
        th: i32,
    },
    /// Simulator only: back to the start.
    SimReset,
    /// Simulator only: end the simulation's connection.
    SimExit,
}

fn flag(b: bool) -> Arg {
    Arg::Int(i32::from(b))
}

impl Command {
    /// The command's packet; errors for an argument out of range.
    pub fn to_packet(&self) -> Result<Packet, CodecError> {
        use Command::*;
        let (n, arg) = match self {
            Pulse => (id::PULSE, Arg::None),
            Open => (id::OPEN, Arg::None),
            Close => (id::CLOSE, Arg::None),
            Enable(on) => (id::ENABLE, flag(*on)),
            SetA(v) => (id::SETA, Arg::Int(*v)),
            SetV(v) => (id::SETV, Arg::Int(*v)),
            SetO => (id::SETO, Arg::None),
            Move(v) => (id::MOVE, Arg::Int(*v)),
            Rotate(v) => (id::ROTATE, Arg::Int(*v)),
            SetRv(v) => (id::SETRV, Arg::Int(*v)),
            Vel(v) => (id::VEL, Arg::Int(*v)),
            Head(v) => (id::HEAD, Arg::Int(*v)),
            DHead(v) => (id::DHEAD, Arg::Int(*v)),
            Config => (id::CONFIG, Arg::None),
            RVel(v) => (id::RVEL, Arg::Int(*v)),
            SetRa(v) => (id::SETRA, Arg::Int(*v)),
            Sonar(on) => (id::SONAR, flag(*on)),
            Stop => (id::STOP, Arg::None),
            // High byte left wheel, low byte right wheel, as one signed 16-bit value.
            Vel2 { left, right } => (
                id::VEL2,
                Arg::Int(i32::from(i16::from_be_bytes([*left as u8, *right as u8]))),
            ),
            Tty2(bytes) => (id::TTY2, Arg::Str(bytes.clone())),
            GetAux(n) => (id::GETAUX, Arg::Int(i32::from(*n))),
            BumpStall(v) => (id::BUMPSTALL, Arg::Int(i32::from(*v))),
            HostBaud(v) => (id::HOSTBAUD, Arg::Int(i32::from(*v))),
            EStop => (id::ESTOP, Arg::None),
            SimSetPose { x, y, th } => {
                // Three signed 32-bit little-endian integers after the integer type byte.
                let mut data = vec![crate::codec::ARG_INT];
                for v in [x, y, th] {
                    data.extend_from_slice(&v.to_le_bytes());
                }
                return Ok(Packet::new(id::SIM_SET_POSE, data));
            }
            SimReset => (id::SIM_RESET, Arg::None),
            SimExit => (id::SIM_EXIT, Arg::None),
        };
        command_packet(n, &arg)
    }

    /// The command of a packet a client sent (what a robot does with its bytes).
    pub fn from_packet(p: &Packet) -> Result<Command, CodecError> {
        use Command::*;
        if p.id == id::SIM_SET_POSE {
            return match p.data.as_slice() {
                [crate::codec::ARG_INT, rest @ ..] if rest.len() >= 12 => {
                    let v = |k: usize| {
                        i32::from_le_bytes([rest[k], rest[k + 1], rest[k + 2], rest[k + 3]])
                    };
                    Ok(SimSetPose {
                        x: v(0),
                        y: v(4),
                        th: v(8),
                    })
                }
                _ => Err(CodecError::BadArgument(
                    "SIM_SET_POSE needs three 32-bit integers".into(),
                )),
            };
        }
        let arg = Arg::decode(&p.data)?;
        let int = |name: &str| arg.int(name);
        let small = |name: &str, max: i32| -> Result<i32, CodecError> {
            let v = arg.int(name)?;
            if (0..=max).contains(&v) {
                Ok(v)
            } else {
                Err(CodecError::BadArgument(format!(
                    "{name} {v} outside 0..={max}"
                )))
            }
        };
        Ok(match p.id {
            id::PULSE => Pulse,
            id::OPEN => Open,
            id::CLOSE => Close,
            id::ENABLE => Enable(int("ENABLE")? != 0),
            id::SETA => SetA(int("SETA")?),
            id::SETV => SetV(int("SETV")?),
            id::SETO => SetO,
            id::MOVE => Move(int("MOVE")?),
            id::ROTATE => Rotate(int("ROTATE")?),
            id::SETRV => SetRv(int("SETRV")?),
            id::VEL => Vel(int("VEL")?),
            id::HEAD => Head(int("HEAD")?),
            id::DHEAD => DHead(int("DHEAD")?),
            id::CONFIG => Config,
            id::RVEL => RVel(int("RVEL")?),
            id::SETRA => SetRa(int("SETRA")?),
            id::SONAR => Sonar(int("SONAR")? != 0),
            id::STOP => Stop,
            id::VEL2 => {
                let v = int("VEL2")?;
                let [hi, lo] = (v as i16).to_be_bytes();
                Vel2 {
                    left: hi as i8,
                    right: lo as i8,
                }
            }
            id::TTY2 => match arg {
                Arg::Str(s) => Tty2(s),
                _ => return Err(CodecError::BadArgument("TTY2 needs a string".into())),
            },
            id::GETAUX => GetAux(small("GETAUX", 255)? as u16),
            id::BUMPSTALL => BumpStall(small("BUMPSTALL", 3)? as u8),
            id::HOSTBAUD => HostBaud(small("HOSTBAUD", 4)? as u8),
            id::ESTOP => EStop,
            id::SIM_RESET => SimReset,
            id::SIM_EXIT => SimExit,
            other => return Err(CodecError::UnexpectedId(other)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_round_trips() {
        let all = [
            Command::Pulse,
            Command::Open,
            Command::Close,
            Command::Enable(true),
            Command::SetA(-400),
            Command::SetV(800),
            Command::SetO,
            Command::Move(-1000),
            Command::Rotate(30),
            Command::SetRv(100),
            Command::Vel(-300),
            Command::Head(270),
            Command::DHead(-90),
            Command::Config,
            Command::RVel(-10),
            Command::SetRa(50),
            Command::Sonar(false),
            Command::Stop,
            Command::Vel2 {
                left: -5,
                right: 12,
            },
            Command::Tty2(b"PP100 ".to_vec()),
            Command::GetAux(12),
            Command::BumpStall(2),
            Command::HostBaud(4),
            Command::EStop,
            Command::SimSetPose {
                x: -120_000,
                y: 5,
                th: 270,
            },
            Command::SimReset,
            Command::SimExit,
        ];
        for c in all {
            let p = c.to_packet().unwrap();
            let wire = p.encode().unwrap();
            let back = Command::from_packet(&Packet::decode(&wire).unwrap()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn vel2_packs_left_high_right_low() {
        let p = Command::Vel2 { left: 1, right: -1 }.to_packet().unwrap();
        // 0x01FF as a non-negative integer.
        assert_eq!(p.data, vec![0x3B, 0xFF, 0x01]);
    }

    #[test]
    fn bad_arguments_are_errors() {
        assert!(Command::Vel(100_000).to_packet().is_err());
        let p = crate::codec::command_packet(id::HOSTBAUD, &Arg::Int(9)).unwrap();
        assert!(Command::from_packet(&p).is_err());
        assert!(Command::from_packet(&Packet::new(id::VEL, vec![])).is_err());
        assert!(Command::from_packet(&Packet::new(0x99, vec![])).is_err());
        assert!(Command::from_packet(&Packet::new(id::SIM_SET_POSE, vec![0x3B, 1])).is_err());
    }
}
