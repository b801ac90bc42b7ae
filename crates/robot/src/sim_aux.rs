//! The simulated Pioneer's auxiliary serial port: TTY2 sends bytes to the
//! device plugged in (a simulated PTU-46, or nothing), GETAUX asks for the
//! bytes it sent, and they go back in a SERAUX packet once as many as asked
//! are there.

use std::collections::VecDeque;
use std::time::Duration;

use crate::aux_port::{seraux_packet, SERAUX_MAX};
use crate::codec::Packet;
use crate::sim_link::{Device, Outgoing};
use crate::sim_ptu::PtuSim;

/// Bytes from the auxiliary port the robot holds for GETAUX; beyond this the
/// oldest are lost, as in the firmware's ring buffer.
const AUX_BUFFER: usize = 512;

/// The auxiliary serial port: what is plugged in, and the bytes it sent that
/// no GETAUX has asked for yet.
#[derive(Debug, Clone)]
pub(crate) struct AuxPort {
    device: Option<PtuSim>,
    from_device: VecDeque<u8>,
    /// Bytes the last GETAUX asked for and did not get yet.
    wanted: usize,
}

impl AuxPort {
    pub(crate) fn new(device: Option<PtuSim>) -> Self {
        AuxPort {
            device,
            from_device: VecDeque::new(),
            wanted: 0,
        }
    }

    pub(crate) fn device(&self) -> Option<&PtuSim> {
        self.device.as_ref()
    }

    fn take(&mut self, out: Vec<Outgoing>) {
        for o in out {
            self.from_device.extend(o.bytes);
        }
        let over = self.from_device.len().saturating_sub(AUX_BUFFER);
        self.from_device.drain(..over);
    }

    /// Runs the device up to `now`; when it wants to be run next.
    pub(crate) fn advance(&mut self, now: Duration) -> Option<Duration> {
        let (out, wake) = self.device.as_mut()?.poll(now);
        self.take(out);
        wake
    }

    pub(crate) fn send(&mut self, bytes: &[u8], now: Duration) {
        if let Some(d) = self.device.as_mut() {
            let out = d.receive(bytes, now);
            self.take(out);
        }
    }

    /// GETAUX: 0 empties the buffer, `n` asks for `n` bytes.
    pub(crate) fn ask(&mut self, n: u16) {
        if n == 0 {
            self.from_device.clear();
            self.wanted = 0;
        } else {
            self.wanted = usize::from(n).min(SERAUX_MAX);
        }
    }

    /// The SERAUX answer to the GETAUX pending, once the bytes are there.
    pub(crate) fn answer(&mut self) -> Option<Packet> {
        if self.wanted == 0 || self.from_device.len() < self.wanted {
            return None;
        }
        let bytes: Vec<u8> = self.from_device.drain(..self.wanted).collect();
        self.wanted = 0;
        Some(seraux_packet(&bytes))
    }
}
