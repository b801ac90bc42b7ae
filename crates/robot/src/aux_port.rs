//! The robot's auxiliary serial port, through P2OS: TTY2 sends bytes out of
//! it, GETAUX asks for bytes that came in, and the robot answers with SERAUX
//! packets (ID `B0`) that carry them. A device on that port (a PTU-46 on the
//! robot, as ARIA's `ArDPPTU` can drive it) is then a byte line like a serial
//! port of the host: [`AuxLine`].
//!
//! GETAUX `n` asks for `n` bytes, and the firmware answers only once it holds
//! that many; a reader of replies of unknown length asks for one at a time.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::Notify;

use crate::codec::{CodecError, Packet, MAX_LEN, MIN_LEN};
use crate::commands::Command;
use crate::error::{Result, RobotError};
use crate::P2osRobot;
use cataglyph_robot_api::{LinkState, MobileBase};

/// ID of the packet that carries bytes from the auxiliary port (SERAUXpac).
pub const SERAUX_ID: u8 = 0xB0;
/// The most bytes one SERAUX packet carries: all of a packet's data.
pub const SERAUX_MAX: usize = MAX_LEN - MIN_LEN;
/// The most bytes one TTY2 command carries: a packet's data less the
/// string argument's type and length bytes.
pub const TTY2_MAX: usize = SERAUX_MAX - 2;
/// Bytes from the port kept for a reader; beyond this the oldest are
/// dropped (a robot that sends SERAUX packets nobody asked for).
const INBOX_BYTES: usize = 4096;
/// How often a reader waiting for bytes looks at the link.
const LINK_CHECK: Duration = Duration::from_millis(100);

/// The bytes a SERAUX packet carries; any other packet is an error.
pub fn seraux_bytes(p: &Packet) -> Result<&[u8], CodecError> {
    if p.id == SERAUX_ID {
        Ok(&p.data)
    } else {
        Err(CodecError::UnexpectedId(p.id))
    }
}

/// The SERAUX packet of bytes from the port (what a robot sends), at most
/// [`SERAUX_MAX`] of them; the rest is left out.
pub fn seraux_packet(bytes: &[u8]) -> Packet {
    Packet::new(SERAUX_ID, bytes[..bytes.len().min(SERAUX_MAX)].to_vec())
}

/// Bytes from the auxiliary port that the driver's link task has taken in
/// and no reader has read yet.
pub(crate) struct AuxInbox {
    bytes: Mutex<VecDeque<u8>>,
    arrived: Notify,
    dropped: AtomicU64,
}

impl AuxInbox {
    pub(crate) fn new() -> Self {
        AuxInbox {
            bytes: Mutex::new(VecDeque::new()),
            arrived: Notify::new(),
            dropped: AtomicU64::new(0),
        }
    }

    /// Takes bytes in, dropping the oldest beyond [`INBOX_BYTES`].
    pub(crate) fn push(&self, data: &[u8]) {
        if data.is_empty() {
            return;
        }
        let mut b = self.bytes.lock().unwrap();
        b.extend(data);
        let over = b.len().saturating_sub(INBOX_BYTES);
        if over > 0 {
            b.drain(..over);
            self.dropped.fetch_add(over as u64, Ordering::Relaxed);
        }
        drop(b);
        self.arrived.notify_one();
    }

    fn take(&self, buf: &mut [u8]) -> usize {
        let mut b = self.bytes.lock().unwrap();
        let n = buf.len().min(b.len());
        for (slot, byte) in buf.iter_mut().zip(b.drain(..n)) {
            *slot = byte;
        }
        n
    }

    fn clear(&self) {
        self.bytes.lock().unwrap().clear();
    }
}

/// A byte line to the device on a connected robot's auxiliary serial port.
pub struct AuxLine {
    robot: Arc<P2osRobot>,
}

impl AuxLine {
    /// The auxiliary port of `robot`.
    pub fn new(robot: Arc<P2osRobot>) -> Self {
        AuxLine { robot }
    }

    /// What to call the line in messages.
    pub fn name(&self) -> String {
        format!("the AUX port of {}", self.robot.endpoint())
    }

    /// Sends bytes out of the port (TTY2, in pieces of [`TTY2_MAX`]).
    pub fn write(&self, bytes: &[u8]) -> Result<()> {
        for piece in bytes.chunks(TTY2_MAX) {
            self.robot.send(Command::Tty2(piece.to_vec()))?;
        }
        Ok(())
    }

    /// Forgets what came in: the robot's buffer (GETAUX 0) and the driver's.
    pub fn flush_input(&self) -> Result<()> {
        self.robot.send(Command::GetAux(0))?;
        self.robot.aux_inbox().clear();
        Ok(())
    }

    /// Reads bytes that came in, at least one; waits for them, asking
    /// the robot for one byte at a time (GETAUX 1). Safe to cancel (under a
    /// timeout): a byte that arrives later waits for the next read. A lost
    /// link is an error.
    pub async fn read(&self, buf: &mut [u8]) -> Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        let inbox = self.robot.aux_inbox();
        let mut asked = false;
        loop {
            let n = inbox.take(buf);
            if n > 0 {
                return Ok(n);
            }
            if !asked {
                self.robot.send(Command::GetAux(1))?;
                asked = true;
            }
            tokio::select! {
                _ = inbox.arrived.notified() => {}
                _ = tokio::time::sleep(LINK_CHECK) => match self.robot.state().link {
                    LinkState::Up => {}
                    LinkState::Lost(why) => return Err(RobotError::LinkLost(why)),
                    LinkState::Closed(why) => return Err(RobotError::Closed(why)),
                },
            }
        }
    }

    /// Bytes the driver dropped because nobody read them in time.
    pub fn dropped(&self) -> u64 {
        self.robot.aux_inbox().dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn seraux_carries_its_bytes() {
        let p = seraux_packet(b"* 3090\r\n");
        assert_eq!(p.id, 0xB0);
        let wire = p.encode().unwrap();
        let back = Packet::decode(&wire).unwrap();
        assert_eq!(seraux_bytes(&back).unwrap(), b"* 3090\r\n");
        assert!(seraux_bytes(&Packet::new(0x32, vec![1])).is_err());
        // The most a packet holds, and no more.
        assert_eq!(seraux_packet(&[7; 300]).data.len(), SERAUX_MAX);
        assert!(seraux_packet(&[7; 300]).encode().is_ok());
        assert!(Command::Tty2(vec![b'x'; TTY2_MAX])
            .to_packet()
            .unwrap()
            .encode()
            .is_ok());
    }

    #[test]
    fn the_inbox_keeps_the_newest_bytes() {
        let inbox = AuxInbox::new();
        inbox.push(&[1; INBOX_BYTES]);
        inbox.push(&[2, 3]);
        assert_eq!(inbox.dropped.load(Ordering::Relaxed), 2);
        let mut buf = vec![0; INBOX_BYTES + 10];
        assert_eq!(inbox.take(&mut buf), INBOX_BYTES);
        assert_eq!(&buf[INBOX_BYTES - 2..INBOX_BYTES], &[2, 3]);
        assert_eq!(inbox.take(&mut buf), 0);
    }

    proptest! {
        /// Whatever a robot puts in a SERAUX packet, decoding it and taking
        /// it in never panics, and the bytes come out as they went in.
        #[test]
        fn any_seraux_payload_decodes(data in proptest::collection::vec(any::<u8>(), 0..=SERAUX_MAX)) {
            let p = Packet::new(SERAUX_ID, data.clone());
            let wire = p.encode().unwrap();
            let mut dec = crate::codec::StreamDecoder::new();
            dec.push(&wire);
            let back = dec.next_packet().unwrap();
            let bytes = seraux_bytes(&back).unwrap();
            prop_assert_eq!(bytes, data.as_slice());
            let inbox = AuxInbox::new();
            inbox.push(bytes);
            let mut out = vec![0; data.len()];
            prop_assert_eq!(inbox.take(&mut out), data.len());
            prop_assert_eq!(out, data);
        }
    }
}
