//! P2OS packet framing: the checksum, packets, command arguments and a stream
//! decoder that finds packets in a byte stream with junk in it.
//!
//! Pure: no I/O. The layout is the one of `docs/p2os.md`:
//! `FA FB | N | ID | data ... | CK_hi CK_lo`, N counting the bytes after itself.

use thiserror::Error;

/// The two bytes every packet starts with.
pub const HEADER: [u8; 2] = [0xFA, 0xFB];
/// The largest length byte a packet may carry.
pub const MAX_LEN: usize = 200;
/// The smallest length byte: an ID and the checksum.
pub const MIN_LEN: usize = 3;

/// Argument type byte of a non-negative integer.
pub const ARG_INT: u8 = 0x3B;
/// Argument type byte of a negative integer (the magnitude follows).
pub const ARG_NEG_INT: u8 = 0x1B;
/// Argument type byte of a string (a length byte and the bytes follow).
pub const ARG_STR: u8 = 0x2B;

/// What can be wrong with a packet or its contents.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CodecError {
    /// The packet would not fit the length byte.
    #[error("packet too long: {0} bytes of data, at most {max}", max = MAX_LEN - MIN_LEN)]
    TooLong(usize),
    /// The frame does not start with `FA FB`.
    #[error("no FA FB header")]
    NoHeader,
    /// The length byte is outside 3..=200 or disagrees with the frame.
    #[error("bad length byte {0}")]
    BadLength(usize),
    /// The checksum does not match.
    #[error("bad checksum: sent {sent:04X}, computed {computed:04X}")]
    BadChecksum {
        /// The checksum in the frame.
        sent: u16,
        /// The checksum of the frame's bytes.
        computed: u16,
    },
    /// A packet is shorter than its kind needs.
    #[error("{what}: {len} bytes, need {need}")]
    Truncated {
        /// Which kind of packet.
        what: &'static str,
        /// How many bytes it had.
        len: usize,
        /// How many it needs.
        need: usize,
    },
    /// An argument has an unknown type byte or a value out of range.
    #[error("bad argument: {0}")]
    BadArgument(String),
    /// A packet has an ID this decoder does not expect here.
    #[error("unexpected packet ID {0:#04X}")]
    UnexpectedId(u8),
}

/// The P2OS checksum of the bytes from the ID on (checksum itself excluded).
///
/// Big-endian 16-bit words added modulo 2^16; an odd last byte is XORed in.
pub fn checksum(bytes: &[u8]) -> u16 {
    let mut chunks = bytes.chunks_exact(2);
    let mut sum = chunks.by_ref().fold(0u16, |s, w| {
        s.wrapping_add(u16::from_be_bytes([w[0], w[1]]))
    });
    if let [last] = chunks.remainder() {
        sum ^= u16::from(*last);
    }
    sum
}

/// One packet: its ID and the bytes between the ID and the checksum.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// The ID byte: a command number client to robot, a packet type robot to client.
    pub id: u8,
    /// The bytes after the ID, checksum excluded.
    pub data: Vec<u8>,
}

impl Packet {
    /// A packet of the given ID and data.
    pub fn new(id: u8, data: Vec<u8>) -> Self {
        Packet { id, data }
    }

    /// The bytes on the wire, header and checksum included.
    pub fn encode(&self) -> Result<Vec<u8>, CodecError> {
        let n = self.data.len() + MIN_LEN;
        if n > MAX_LEN {
            return Err(CodecError::TooLong(self.data.len()));
        }
        let mut out = Vec::with_capacity(n + 3);
        out.extend_from_slice(&HEADER);
        out.push(n as u8);
        out.push(self.id);
        out.extend_from_slice(&self.data);
        let ck = checksum(&out[3..]);
        out.extend_from_slice(&ck.to_be_bytes());
        Ok(out)
    }

    /// Decodes one complete frame (header to checksum, nothing more).
    pub fn decode(frame: &[u8]) -> Result<Packet, CodecError> {
        if frame.len() < 3 || frame[..2] != HEADER {
            return Err(CodecError::NoHeader);
        }
        let n = usize::from(frame[2]);
        if !(MIN_LEN..=MAX_LEN).contains(&n) || frame.len() != n + 3 {
            return Err(CodecError::BadLength(n));
        }
        let body = &frame[3..frame.len() - 2];
        let sent = u16::from_be_bytes([frame[frame.len() - 2], frame[frame.len() - 1]]);
        let computed = checksum(body);
        if sent != computed {
            return Err(CodecError::BadChecksum { sent, computed });
        }
        Ok(Packet::new(body[0], body[1..].to_vec()))
    }
}

/// A command argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Arg {
    /// No argument.
    None,
    /// A signed integer; its magnitude must fit 16 bits.
    Int(i32),
    /// A string of bytes (at most 255, and the packet limit).
    Str(Vec<u8>),
}

impl Arg {
    /// Appends the argument's wire form to `out`.
    pub fn encode_into(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        match self {
            Arg::None => {}
            Arg::Int(v) => {
                let magnitude = u16::try_from(v.unsigned_abs()).map_err(|_| {
                    CodecError::BadArgument(format!("{v} does not fit 16 bits of magnitude"))
                })?;
                out.push(if *v >= 0 { ARG_INT } else { ARG_NEG_INT });
                out.extend_from_slice(&magnitude.to_le_bytes());
            }
            Arg::Str(s) => {
                let len = u8::try_from(s.len())
                    .map_err(|_| CodecError::BadArgument(format!("string of {} bytes", s.len())))?;
                out.push(ARG_STR);
                out.push(len);
                out.extend_from_slice(s);
            }
        }
        Ok(())
    }

    /// Reads an argument from a command packet's data (empty data is `Arg::None`).
    pub fn decode(data: &[u8]) -> Result<Arg, CodecError> {
        match data {
            [] => Ok(Arg::None),
            [ARG_INT, lo, hi, ..] => Ok(Arg::Int(i32::from(u16::from_le_bytes([*lo, *hi])))),
            [ARG_NEG_INT, lo, hi, ..] => Ok(Arg::Int(-i32::from(u16::from_le_bytes([*lo, *hi])))),
            [ARG_STR, len, rest @ ..] => {
                let len = usize::from(*len);
                rest.get(..len)
                    .map(|s| Arg::Str(s.to_vec()))
                    .ok_or(CodecError::Truncated {
                        what: "string argument",
                        len: rest.len(),
                        need: len,
                    })
            }
            [t, ..] => Err(CodecError::BadArgument(format!(
                "type byte {t:#04X} with {} bytes",
                data.len()
            ))),
        }
    }

    /// The integer, or an error naming the command that needed one.
    pub fn int(&self, command: &str) -> Result<i32, CodecError> {
        match self {
            Arg::Int(v) => Ok(*v),
            other => Err(CodecError::BadArgument(format!(
                "{command} needs an integer, got {other:?}"
            ))),
        }
    }
}

/// A command packet: command number and argument.
pub fn command_packet(id: u8, arg: &Arg) -> Result<Packet, CodecError> {
    let mut data = Vec::new();
    arg.encode_into(&mut data)?;
    Ok(Packet::new(id, data))
}

/// Counts of what a [`StreamDecoder`] kept and dropped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DecoderStats {
    /// Valid packets decoded.
    pub packets: u64,
    /// Candidate packets dropped for a bad checksum.
    pub bad_checksum: u64,
    /// Candidate headers dropped for a length byte outside 3..=200.
    pub bad_length: u64,
    /// Incomplete candidates given up because a complete valid packet began inside them.
    pub overrun: u64,
    /// Bytes dropped in all (junk between packets and the first byte of every bad candidate).
    pub dropped_bytes: u64,
}

impl DecoderStats {
    /// Everything that was not a clean packet: bad checksums, lengths and overruns.
    pub fn errors(&self) -> u64 {
        self.bad_checksum + self.bad_length + self.overrun
    }
}

/// Finds packets in a byte stream.
///
/// Junk before a header is skipped; a candidate with a bad length or checksum loses
/// only its first byte, so that a valid packet starting inside it is still found.
/// A candidate waiting for bytes is given up as soon as a complete valid packet
/// starts inside it: a corrupted length byte must not hold back the packets behind it.
#[derive(Debug, Clone, Default)]
pub struct StreamDecoder {
    buf: Vec<u8>,
    stats: DecoderStats,
}

impl StreamDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds bytes from the stream.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buf.extend_from_slice(bytes);
    }

    /// What was kept and dropped so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes held, waiting for the rest of a packet.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Forgets the bytes held (after a baud change, say) without counting them.
    pub fn clear(&mut self) {
        self.buf.clear();
    }

    fn drop_front(&mut self, n: usize) {
        self.buf.drain(..n);
        self.stats.dropped_bytes += n as u64;
    }

    /// The next valid packet, or `None` until more bytes arrive.
    pub fn next_packet(&mut self) -> Option<Packet> {
        loop {
            match find_header(&self.buf) {
                Some(0) => {}
                Some(p) => self.drop_front(p),
                None => {
                    // Keep a trailing FA: it may be the first half of a header.
                    let keep = usize::from(self.buf.last() == Some(&HEADER[0]));
                    let n = self.buf.len() - keep;
                    self.drop_front(n);
                    return None;
                }
            }
            if self.buf.len() < 3 {
                return None;
            }
            let n = usize::from(self.buf[2]);
            if !(MIN_LEN..=MAX_LEN).contains(&n) {
                self.stats.bad_length += 1;
                self.drop_front(1);
                continue;
            }
            let total = n + 3;
            if self.buf.len() < total {
                if valid_packet_within(&self.buf[1..]) {
                    self.stats.overrun += 1;
                    self.drop_front(1);
                    continue;
                }
                return None;
            }
            match Packet::decode(&self.buf[..total]) {
                Ok(p) => {
                    self.buf.drain(..total);
                    self.stats.packets += 1;
                    return Some(p);
                }
                Err(_) => {
                    self.stats.bad_checksum += 1;
                    self.drop_front(1);
                }
            }
        }
    }
}

fn find_header(buf: &[u8]) -> Option<usize> {
    buf.windows(2).position(|w| w == HEADER)
}

/// Whether a complete, valid packet starts anywhere in `buf`.
fn valid_packet_within(buf: &[u8]) -> bool {
    let mut start = 0;
    while let Some(p) = find_header(&buf[start..]) {
        let at = start + p;
        if let Some(&n) = buf.get(at + 2) {
            let end = at + 3 + usize::from(n);
            if end <= buf.len() && Packet::decode(&buf[at..end]).is_ok() {
                return true;
            }
        }
        start = at + 1;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cmd(id: u8, arg: Arg) -> Vec<u8> {
        command_packet(id, &arg).unwrap().encode().unwrap()
    }

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).unwrap())
            .collect()
    }

    #[test]
    fn wire_vectors_of_the_protocol_notes() {
        let cases: &[(u8, Arg, &str)] = &[
            (0, Arg::None, "FA FB 03 00 00 00"),
            (1, Arg::None, "FA FB 03 01 00 01"),
            (2, Arg::None, "FA FB 03 02 00 02"),
            (7, Arg::None, "FA FB 03 07 00 07"),
            (29, Arg::None, "FA FB 03 1D 00 1D"),
            (55, Arg::None, "FA FB 03 37 00 37"),
            (4, Arg::Int(1), "FA FB 06 04 3B 01 00 05 3B"),
            (28, Arg::Int(1), "FA FB 06 1C 3B 01 00 1D 3B"),
            (11, Arg::Int(300), "FA FB 06 0B 3B 2C 01 37 3C"),
            (11, Arg::Int(-300), "FA FB 06 0B 1B 2C 01 37 1C"),
            (21, Arg::Int(-10), "FA FB 06 15 1B 0A 00 1F 1B"),
        ];
        for (id, arg, bytes) in cases {
            let wire = hex(bytes);
            assert_eq!(cmd(*id, arg.clone()), wire, "encode {id} {arg:?}");
            let p = Packet::decode(&wire).unwrap();
            assert_eq!(p.id, *id);
            assert_eq!(Arg::decode(&p.data).unwrap(), *arg, "decode {bytes}");
        }
    }

    #[test]
    fn odd_length_checksum_xors_the_last_byte() {
        assert_eq!(checksum(&[0x12, 0x34, 0x56]), 0x1234 ^ 0x56);
        assert_eq!(checksum(&[0xFF, 0xFF, 0xFF, 0xFF]), 0xFFFE);
    }

    #[test]
    fn decode_rejects_bad_frames() {
        let mut wire = hex("FA FB 06 0B 3B 2C 01 37 3C");
        wire[5] ^= 1;
        assert!(matches!(
            Packet::decode(&wire),
            Err(CodecError::BadChecksum { .. })
        ));
        assert_eq!(
            Packet::decode(&hex("FA FB 02 00 00")),
            Err(CodecError::BadLength(2))
        );
        assert_eq!(
            Packet::decode(&hex("FB FA 03 00 00 00")),
            Err(CodecError::NoHeader)
        );
        assert!(Packet::new(1, vec![0; 198]).encode().is_err());
        assert!(Packet::new(1, vec![0; 197]).encode().is_ok());
    }

    #[test]
    fn arguments_check_their_range_and_strings() {
        let mut out = Vec::new();
        assert!(Arg::Int(70_000).encode_into(&mut out).is_err());
        assert!(Arg::Int(-65_535).encode_into(&mut out).is_ok());
        let s = cmd(42, Arg::Str(b"PP100 ".to_vec()));
        let p = Packet::decode(&s).unwrap();
        assert_eq!(Arg::decode(&p.data).unwrap(), Arg::Str(b"PP100 ".to_vec()));
        assert!(Arg::decode(&[ARG_STR, 9, b'a']).is_err());
        assert!(Arg::decode(&[0x77, 1, 2]).is_err());
        assert!(Arg::None.int("VEL").is_err());
    }

    #[test]
    fn decoder_resynchronises_after_junk_and_a_bad_checksum() {
        let good = cmd(11, Arg::Int(300));
        let mut bad = good.clone();
        bad[6] ^= 0x40;
        let mut stream = vec![0x00, 0xFA, 0x13, 0xFB];
        stream.extend_from_slice(&bad);
        stream.extend_from_slice(&good);
        let mut d = StreamDecoder::new();
        // Byte by byte: split writes must not matter.
        let mut got = Vec::new();
        for b in &stream {
            d.push(&[*b]);
            while let Some(p) = d.next_packet() {
                got.push(p);
            }
        }
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].id, 11);
        let s = d.stats();
        assert_eq!(s.bad_checksum, 1);
        assert_eq!(s.dropped_bytes as usize, stream.len() - good.len());
    }

    #[test]
    fn a_corrupted_length_does_not_hold_back_the_next_packet() {
        // A header claiming 200 bytes, then a short valid packet: the valid one
        // comes out at once, not 200 bytes later.
        let good = cmd(29, Arg::None);
        let mut stream = vec![0xFA, 0xFB, 200, 0x33];
        stream.extend_from_slice(&good);
        let mut d = StreamDecoder::new();
        d.push(&stream);
        assert_eq!(d.next_packet().map(|p| p.id), Some(29));
        assert_eq!(d.stats().overrun, 1);
        assert_eq!(d.pending(), 0);
    }

    #[test]
    fn a_waiting_candidate_keeps_its_bytes() {
        let good = cmd(11, Arg::Int(300));
        let mut d = StreamDecoder::new();
        d.push(&good[..5]);
        assert!(d.next_packet().is_none());
        assert_eq!(d.pending(), 5);
        d.push(&good[5..]);
        assert!(d.next_packet().is_some());
        assert_eq!(d.stats().dropped_bytes, 0);
    }

    fn packet_strategy() -> impl Strategy<Value = Packet> {
        (any::<u8>(), proptest::collection::vec(any::<u8>(), 0..60))
            .prop_map(|(id, data)| Packet::new(id, data))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

        #[test]
        fn any_byte_stream_decodes_without_panicking(
            bytes in proptest::collection::vec(any::<u8>(), 0..2000),
            cuts in proptest::collection::vec(1usize..64, 1..40),
        ) {
            let mut d = StreamDecoder::new();
            let mut at = 0;
            let mut out = 0u64;
            for c in cuts.iter().cycle() {
                if at >= bytes.len() { break; }
                let end = (at + c).min(bytes.len());
                d.push(&bytes[at..end]);
                at = end;
                while let Some(p) = d.next_packet() {
                    out += p.data.len() as u64 + 6;
                }
            }
            // Every byte is a packet byte, a dropped byte, or still held.
            let s = d.stats();
            prop_assert_eq!(out + s.dropped_bytes + d.pending() as u64, bytes.len() as u64);
            prop_assert!(d.pending() <= MAX_LEN + 3 + 64);
        }

        #[test]
        fn valid_packets_inside_junk_are_all_recovered(
            parts in proptest::collection::vec(
                (proptest::collection::vec(any::<u8>(), 0..40), packet_strategy()), 1..20),
            cut in 1usize..50,
        ) {
            let mut stream = Vec::new();
            for (junk, p) in &parts {
                stream.extend_from_slice(junk);
                stream.extend_from_slice(&p.encode().unwrap());
            }
            let mut d = StreamDecoder::new();
            let mut got = Vec::new();
            for chunk in stream.chunks(cut) {
                d.push(chunk);
                while let Some(p) = d.next_packet() {
                    got.push(p);
                }
            }
            // Junk may by chance hold a valid packet of its own, so the packets
            // sent must appear in order among those decoded.
            let mut it = got.iter();
            for (_, p) in &parts {
                prop_assert!(it.any(|g| g == p), "lost {:?}", p);
            }
        }
    }
}
