//! Reading logs back: every message of an MCAP file, in file order, a
//! truncated file included.
//!
//! A run that is killed leaves its MCAP file ending anywhere: inside a chunk
//! or a record, with no summary and no footer. So the file is read the way it
//! was written, record after record from its start (messages at top level and
//! inside chunks), and never through its summary: what a [`LogInfo`] reports
//! is rebuilt from the records themselves.
//!
//! - A record or chunk cut short by the end of the file ends the read: the
//!   messages before the cut come back, [`LogInfo::complete`] is false and
//!   [`LogInfo::note`] says where the file was cut.
//! - A chunk still open when the writer was killed (its header left as the
//!   writer's placeholder, its lengths unknown) is read record by record up to
//!   the end of the file: every message written into it comes back.
//! - Corruption before the end (a record overrunning its chunk, an opcode MCAP
//!   does not define, a malformed record, a chunk failing its CRC) stops the
//!   read there, with a note; nothing panics.
//!
//! The file is streamed: one record (or, for a chunk that carries a CRC, one
//! chunk) is in memory at a time, and [`log_info`] skips the messages' data
//! without reading it into memory at all.

use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

use mcap::records::op;

use crate::LogError;

/// One message read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoggedMessage {
    /// Its channel's topic, or `(unknown channel N)` for a channel the file
    /// never declared.
    pub topic: String,
    /// The name of its channel's schema (empty for a channel without schema
    /// or an unknown channel).
    pub schema_name: String,
    /// Its log time, nanoseconds.
    pub time: u64,
    /// Its bytes (JSON in Cataglyph's logs).
    pub data: Vec<u8>,
}

/// A channel's account.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// The topic, or `(unknown channel N)` for messages on a channel the file
    /// never declared.
    pub topic: String,
    /// The name of the channel's schema: empty for a channel without schema,
    /// `(unknown schema N)` when its Schema record was never read.
    pub schema_name: String,
    /// The channel's message encoding (`json` in Cataglyph's logs; empty for an
    /// unknown channel).
    pub message_encoding: String,
    /// How many messages were read on it.
    pub messages: u64,
    /// The earliest log time of its messages, nanoseconds.
    pub first: Option<u64>,
    /// The latest log time of its messages, nanoseconds.
    pub last: Option<u64>,
}

/// What a log holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogInfo {
    /// Its channels, by topic (then by channel id), those declared without
    /// messages included.
    pub channels: Vec<ChannelInfo>,
    /// How many messages were read.
    pub messages: u64,
    /// The earliest log time, nanoseconds.
    pub start: Option<u64>,
    /// The latest log time, nanoseconds.
    pub end: Option<u64>,
    /// Whether the file ends with its footer (and the closing magic): the run
    /// ended cleanly and the read reached that end.
    pub complete: bool,
    /// What is worth knowing about the read: where an incomplete file was cut
    /// or found corrupt, chunks that could not be read. Always set when
    /// `complete` is false.
    pub note: Option<String>,
}

impl LogInfo {
    /// The account of the channel of `topic` (the first, if several channels
    /// share it).
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.iter().find(|c| c.topic == topic)
    }
}

/// Reads every message of the MCAP file at `path` in file order, a truncated
/// file included: then the messages before the cut, and `complete == false`.
///
/// Errors: [`LogError::Io`] when the file cannot be opened or read,
/// [`LogError::NotMcap`] when it does not start with MCAP's magic bytes (an
/// empty file, a PNG, a text file).
pub fn read_log(path: &Path) -> Result<(LogInfo, Vec<LoggedMessage>), LogError> {
    let mut messages = Vec::new();
    let info = scan(path, Some(&mut |m| messages.push(m)))?;
    Ok((info, messages))
}

/// What the MCAP file at `path` holds, without keeping (or reading into
/// memory) the messages' data: for `log info` on large logs.
///
/// Errors as [`read_log`].
pub fn log_info(path: &Path) -> Result<LogInfo, LogError> {
    scan(path, None)
}

/// Visits each message of the MCAP file at `path` in file order without
/// holding them all, and returns what the file holds.
///
/// Errors as [`read_log`].
pub fn for_each_message(
    path: &Path,
    mut f: impl FnMut(&LoggedMessage),
) -> Result<LogInfo, LogError> {
    scan(path, Some(&mut |m| f(&m)))
}

// ---------------------------------------------------------------------------
// The scan.

/// MCAP's magic bytes, at the start and at the end of a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A record's opcode (1 byte) and length (8 bytes).
const OPCODE_LEN: u64 = 9;

/// A Message record's fields before its data: channel id, sequence, log time,
/// publish time.
const MESSAGE_HEADER_LEN: u64 = 2 + 4 + 8 + 8;

/// A Chunk record's fields up to its compression string: message start and
/// end time, uncompressed size, uncompressed CRC, the compression's length.
const CHUNK_HEADER_FIXED: u64 = 8 + 8 + 8 + 4 + 4;

/// The longest compression name believed (MCAP's are `zstd`, `lz4`).
const MAX_COMPRESSION_NAME: u64 = 255;

/// The longest Schema or Channel record believed: a longer one is corruption.
const MAX_DEFINITION_LEN: u64 = 64 << 20;

/// The length the writer puts in a chunk's header until the chunk is closed.
const PLACEHOLDER: u64 = u64::MAX;

/// How the read ended.
#[derive(Debug)]
enum Ending {
    /// At the footer and the closing magic, with `trailing` bytes after them.
    Footer { trailing: u64 },
    /// At the end of the file, at a record boundary, without footer.
    NoFooter,
    /// The file ends inside `what` (which says at what offset it starts).
    Cut { what: String },
    /// The file is corrupt at offset `at`: `what`.
    Corrupt { at: u64, what: String },
}

/// Why a step of the scan did not go on.
enum Halt {
    /// The read is over.
    Ended(Ending),
    /// The system refused a read.
    Io(io::Error),
}

type Step<T = ()> = Result<T, Halt>;

fn cut<T>(at: u64, what: impl fmt::Display) -> Step<T> {
    Err(Halt::Ended(Ending::Cut {
        what: format!("{what} at offset {at}"),
    }))
}

fn corrupt<T>(at: u64, what: impl Into<String>) -> Step<T> {
    Err(Halt::Ended(Ending::Corrupt {
        at,
        what: what.into(),
    }))
}

/// Bytes read in order, at known offsets of the file.
trait Source {
    /// The offset in the file of the next byte.
    fn pos(&self) -> u64;
    /// Reads `buf.len()` bytes.
    fn read_exact(&mut self, buf: &mut [u8]) -> Step;
    /// Passes over `n` bytes.
    fn skip(&mut self, n: u64) -> Step;

    /// Reads `n` bytes into a new buffer.
    fn read_vec(&mut self, n: u64) -> Step<Vec<u8>> {
        let Ok(len) = usize::try_from(n) else {
            return corrupt(
                self.pos(),
                format!("a field of {n} bytes, too long to hold"),
            );
        };
        let mut buf = vec![0; len];
        self.read_exact(&mut buf)?;
        Ok(buf)
    }

    /// Reads a record's opcode and length.
    fn opcode_len(&mut self) -> Step<(u8, u64)> {
        let mut buf = [0; OPCODE_LEN as usize];
        self.read_exact(&mut buf)?;
        let len = u64::from_le_bytes(buf[1..].try_into().expect("8 bytes"));
        Ok((buf[0], len))
    }
}

/// The file, buffered.
struct FileSource {
    input: BufReader<File>,
    pos: u64,
}

impl Source for FileSource {
    fn pos(&self) -> u64 {
        self.pos
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> Step {
        match self.input.read_exact(buf) {
            Ok(()) => {
                self.pos += buf.len() as u64;
                Ok(())
            }
            // Every read is checked against the file's length first: the
            // file shrank while being read.
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
                cut(self.pos, "a record (the file shrank while it was read)")
            }
            Err(e) => Err(Halt::Io(e)),
        }
    }

    fn skip(&mut self, n: u64) -> Step {
        let Ok(offset) = i64::try_from(n) else {
            return corrupt(self.pos, format!("a field of {n} bytes, too long to skip"));
        };
        self.input.seek_relative(offset).map_err(Halt::Io)?;
        self.pos += n;
        Ok(())
    }
}

/// A chunk's records, read into memory (to check their CRC first).
struct MemSource {
    data: Vec<u8>,
    at: usize,
    /// The offset in the file of `data[0]`.
    base: u64,
}

impl Source for MemSource {
    fn pos(&self) -> u64 {
        self.base + self.at as u64
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> Step {
        let Some(bytes) = self.data.get(self.at..self.at + buf.len()) else {
            return corrupt(self.pos(), "a record overrunning its chunk");
        };
        buf.copy_from_slice(bytes);
        self.at += buf.len();
        Ok(())
    }

    fn skip(&mut self, n: u64) -> Step {
        match usize::try_from(n)
            .ok()
            .filter(|&n| n <= self.data.len() - self.at)
        {
            Some(n) => {
                self.at += n;
                Ok(())
            }
            None => corrupt(self.pos(), "a record overrunning its chunk"),
        }
    }
}

/// A channel as declared by its Channel record, and its messages so far.
struct ChannelState {
    topic: String,
    schema_name: String,
    message_encoding: String,
    tally: Tally,
}

/// Messages counted and their time range.
#[derive(Default, Clone, Copy)]
struct Tally {
    messages: u64,
    first: Option<u64>,
    last: Option<u64>,
}

impl Tally {
    fn add(&mut self, time: u64) {
        self.messages += 1;
        self.first = Some(self.first.map_or(time, |t| t.min(time)));
        self.last = Some(self.last.map_or(time, |t| t.max(time)));
    }
}

/// What the records said so far.
struct State<'v> {
    /// The file's length when it was opened: the read goes no further.
    len: u64,
    /// Schema names by id.
    schemas: HashMap<u16, String>,
    channels: BTreeMap<u16, ChannelState>,
    /// Messages on channels never declared, by channel id.
    unknown: BTreeMap<u16, Tally>,
    total: Tally,
    /// Where messages go; `None` when only counted (their data then skipped).
    visit: Option<&'v mut dyn FnMut(LoggedMessage)>,
    /// Things worth telling that did not stop the read.
    notes: Vec<String>,
}

/// The scan that the three entry points share.
fn scan(path: &Path, visit: Option<&mut dyn FnMut(LoggedMessage)>) -> Result<LogInfo, LogError> {
    let io_error = |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = File::open(path).map_err(io_error)?;
    let len = file.metadata().map_err(io_error)?.len();
    let mut input = BufReader::with_capacity(256 << 10, file);

    let mut magic = [0; MAGIC.len()];
    let mut have = 0;
    while have < magic.len() {
        match input.read(&mut magic[have..]) {
            Ok(0) => break,
            Ok(n) => have += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(io_error(e)),
        }
    }
    if have < magic.len() || magic != *MAGIC {
        return Err(LogError::NotMcap(path.to_path_buf()));
    }

    let mut src = FileSource {
        input,
        pos: MAGIC.len() as u64,
    };
    let mut state = State {
        len,
        schemas: HashMap::new(),
        channels: BTreeMap::new(),
        unknown: BTreeMap::new(),
        total: Tally::default(),
        visit,
        notes: Vec::new(),
    };
    let ending = match state.file_records(&mut src) {
        Ok(never) => match never {},
        Err(Halt::Ended(ending)) => ending,
        Err(Halt::Io(e)) => return Err(io_error(e)),
    };
    Ok(state.into_info(ending))
}

impl State<'_> {
    /// Reads the file's records, from after the magic to its end.
    fn file_records(&mut self, src: &mut FileSource) -> Step<std::convert::Infallible> {
        loop {
            let at = src.pos();
            if at == self.len {
                return Err(Halt::Ended(Ending::NoFooter));
            }
            if self.len - at < OPCODE_LEN {
                return cut(at, "a record's opcode and length");
            }
            let (opcode, len) = src.opcode_len()?;
            if opcode == 0 && len == 0 {
                // A file whose tail was allocated but never written.
                return corrupt(at, "zero bytes where a record should start");
            }
            match opcode {
                // Opcodes MCAP has not defined (reserved for the format's
                // future records): what was read as a record is not one.
                0x00 | 0x10..=0x7f => return corrupt(at, undefined(opcode)),
                op::CHUNK => self.chunk(src, at, len)?,
                _ if record_end(at, len).is_none_or(|end| end > self.len) => {
                    return cut(at, describe(opcode, len));
                }
                op::FOOTER => return self.footer(src, len),
                _ => self.record(src, at, opcode, len, false)?,
            }
        }
    }

    /// Reads a Schema, Channel or Message record (after its opcode and
    /// length, which say it lies wholly in `src`), and passes over others.
    fn record<S: Source>(
        &mut self,
        src: &mut S,
        at: u64,
        opcode: u8,
        len: u64,
        in_chunk: bool,
    ) -> Step {
        match opcode {
            op::MESSAGE => self.message(src, at, len),
            op::SCHEMA | op::CHANNEL => {
                if len > MAX_DEFINITION_LEN {
                    return corrupt(at, format!("{}, too long to be one", describe(opcode, len)));
                }
                let body = src.read_vec(len)?;
                let parsed = if opcode == op::SCHEMA {
                    self.schema(&body)
                } else {
                    self.channel(&body)
                };
                match parsed {
                    Some(()) => Ok(()),
                    None => corrupt(
                        at,
                        format!("{} whose fields overrun it", describe(opcode, len)),
                    ),
                }
            }
            // Opcodes MCAP has not defined (reserved for the format's future
            // records): what was read as a record is not one.
            0x00 | 0x10..=0x7f => corrupt(at, undefined(opcode)),
            // Other records (indexes, statistics, attachments, metadata, the
            // Header and DataEnd, and application records 0x80-0xff) hold
            // nothing to rebuild the messages from. A Chunk or Footer inside
            // a chunk is corruption.
            op::CHUNK | op::FOOTER if in_chunk => {
                corrupt(at, format!("{} inside a chunk", describe(opcode, len)))
            }
            _ => src.skip(len),
        }
    }

    fn schema(&mut self, body: &[u8]) -> Option<()> {
        let mut f = Fields(body);
        let id = f.u16()?;
        let name = f.string()?;
        let _encoding = f.string()?;
        let data_len = f.u32()?;
        f.bytes(u64::from(data_len))?;
        // A schema seen again (the summary repeats them) keeps its first
        // declaration; id 0 means "no schema" and is never declared.
        if id != 0 {
            self.schemas.entry(id).or_insert(name);
        }
        Some(())
    }

    fn channel(&mut self, body: &[u8]) -> Option<()> {
        let mut f = Fields(body);
        let id = f.u16()?;
        let schema_id = f.u16()?;
        let topic = f.string()?;
        let message_encoding = f.string()?;
        let metadata_len = f.u32()?;
        f.bytes(u64::from(metadata_len))?;
        if !self.channels.contains_key(&id) {
            let schema_name = match schema_id {
                0 => String::new(),
                id => self
                    .schemas
                    .get(&id)
                    .cloned()
                    .unwrap_or_else(|| format!("(unknown schema {id})")),
            };
            self.channels.insert(
                id,
                ChannelState {
                    topic,
                    schema_name,
                    message_encoding,
                    tally: Tally::default(),
                },
            );
        }
        Some(())
    }

    fn message<S: Source>(&mut self, src: &mut S, at: u64, len: u64) -> Step {
        if len < MESSAGE_HEADER_LEN {
            return corrupt(
                at,
                format!("{}, too short to be one", describe(op::MESSAGE, len)),
            );
        }
        let mut header = [0; MESSAGE_HEADER_LEN as usize];
        src.read_exact(&mut header)?;
        let channel_id = u16::from_le_bytes([header[0], header[1]]);
        let time = u64::from_le_bytes(header[6..14].try_into().expect("8 bytes"));
        let data_len = len - MESSAGE_HEADER_LEN;
        self.total.add(time);
        let names = match self.channels.get_mut(&channel_id) {
            Some(channel) => {
                channel.tally.add(time);
                Some((&channel.topic, &channel.schema_name))
            }
            None => {
                self.unknown.entry(channel_id).or_default().add(time);
                None
            }
        };
        let Some(visit) = self.visit.as_mut() else {
            return src.skip(data_len);
        };
        let (topic, schema_name) = match names {
            Some((topic, schema_name)) => (topic.clone(), schema_name.clone()),
            None => (unknown_topic(channel_id), String::new()),
        };
        visit(LoggedMessage {
            topic,
            schema_name,
            time,
            data: src.read_vec(data_len)?,
        });
        Ok(())
    }

    /// Reads a chunk whose opcode and length (`len`) were read at `at`.
    fn chunk(&mut self, src: &mut FileSource, at: u64, len: u64) -> Step {
        if self.len - src.pos() < CHUNK_HEADER_FIXED {
            return cut(at, "the header of a chunk");
        }
        let mut fixed = [0; CHUNK_HEADER_FIXED as usize];
        src.read_exact(&mut fixed)?;
        let uncompressed_size = u64::from_le_bytes(fixed[16..24].try_into().expect("8 bytes"));
        let crc = u32::from_le_bytes(fixed[24..28].try_into().expect("4 bytes"));
        let compression_len = u64::from(u32::from_le_bytes(
            fixed[28..32].try_into().expect("4 bytes"),
        ));
        if compression_len > MAX_COMPRESSION_NAME {
            return corrupt(
                at,
                format!("a chunk naming a compression of {compression_len} bytes"),
            );
        }
        let header_len = CHUNK_HEADER_FIXED + compression_len + 8;
        if len != PLACEHOLDER && header_len > len {
            return corrupt(
                at,
                format!("a chunk of {len} bytes, shorter than its own header"),
            );
        }
        if self.len - at - OPCODE_LEN < header_len {
            return cut(at, "the header of a chunk");
        }
        let compression = src.read_vec(compression_len)?;
        let compression = String::from_utf8_lossy(&compression).into_owned();
        let mut size = [0; 8];
        src.read_exact(&mut size)?;
        let compressed_size = u64::from_le_bytes(size);
        let data_start = src.pos();
        let this_chunk = format!("the chunk at offset {at}");

        // A chunk the writer had not closed when it was killed keeps the
        // placeholder header written when it was opened: its records run to
        // the end of the file (nothing is written after an open chunk).
        if len == PLACEHOLDER || compressed_size == PLACEHOLDER || uncompressed_size == PLACEHOLDER
        {
            if !compression.is_empty() {
                return cut(
                    at,
                    format!("an unfinished chunk compressed with {compression:?}"),
                );
            }
            let end = self.len;
            let read = self.chunk_records(src, end, true);
            within(&format!("the unfinished chunk at offset {at}"), read)?;
            return cut(at, "an unfinished chunk (never closed by its writer)");
        }

        if compressed_size > len - header_len {
            return corrupt(
                at,
                format!("a chunk of {len} bytes claiming {compressed_size} bytes of records"),
            );
        }
        let records_end = data_start.saturating_add(compressed_size);
        let chunk_end = at.saturating_add(OPCODE_LEN).saturating_add(len);

        if !compression.is_empty() {
            // Cataglyph writes its chunks uncompressed, and this build reads
            // no compression: the chunk is passed over, and said so.
            if chunk_end > self.len {
                return cut(at, format!("a chunk compressed with {compression:?}"));
            }
            self.notes.push(format!(
                "{this_chunk}, compressed with {compression:?}, is passed over: this reader decodes uncompressed chunks only"
            ));
            return src.skip(chunk_end - src.pos());
        }

        if records_end > self.len {
            // Cut inside the records: those wholly before the cut are read.
            let end = self.len;
            let read = self.chunk_records(src, end, true);
            within(&this_chunk, read)?;
            return cut(at, "a chunk");
        }
        if crc == 0 {
            let read = self.chunk_records(src, records_end, false);
            within(&this_chunk, read)?;
        } else {
            let mut records = MemSource {
                data: src.read_vec(compressed_size)?,
                at: 0,
                base: data_start,
            };
            let calculated = crc32fast::hash(&records.data);
            if calculated != crc {
                return corrupt(
                    at,
                    format!(
                        "the records of a chunk fail their CRC (0x{crc:08x} written, 0x{calculated:08x} read)"
                    ),
                );
            }
            let read = self.chunk_records(&mut records, records_end, false);
            within(&this_chunk, read)?;
        }
        if chunk_end > self.len {
            return cut(at, "the end of a chunk");
        }
        src.skip(chunk_end - records_end)
    }

    /// Reads the records of a chunk from `src` up to offset `end`. `cut_short`:
    /// `end` is where the file ends, not where the chunk's records do, so a
    /// record overrunning it was cut rather than corrupt.
    fn chunk_records<S: Source>(&mut self, src: &mut S, end: u64, cut_short: bool) -> Step {
        let overrun = |at: u64, what: String| {
            if cut_short {
                cut(at, what)
            } else {
                corrupt(at, format!("{what} running past the end of its chunk"))
            }
        };
        loop {
            let at = src.pos();
            if at >= end {
                return Ok(());
            }
            if end - at < OPCODE_LEN {
                return overrun(at, "a record's opcode and length".into());
            }
            let (opcode, len) = src.opcode_len()?;
            if opcode == 0 && len == 0 {
                return corrupt(at, "zero bytes where a record should start");
            }
            if record_end(at, len).is_none_or(|e| e > end) {
                if matches!(opcode, 0x00 | 0x10..=0x7f) {
                    return corrupt(at, undefined(opcode));
                }
                return overrun(at, describe(opcode, len));
            }
            self.record(src, at, opcode, len, true)?;
        }
    }

    /// Reads the footer (its opcode and length read, the record wholly in the
    /// file) and the closing magic.
    fn footer(&mut self, src: &mut FileSource, len: u64) -> Step<std::convert::Infallible> {
        src.skip(len)?;
        let at = src.pos();
        if self.len - at < MAGIC.len() as u64 {
            return cut(at, "the closing magic");
        }
        let mut magic = [0; MAGIC.len()];
        src.read_exact(&mut magic)?;
        if magic != *MAGIC {
            return corrupt(at, "the footer, not followed by the closing magic");
        }
        Err(Halt::Ended(Ending::Footer {
            trailing: self.len - src.pos(),
        }))
    }

    fn into_info(self, ending: Ending) -> LogInfo {
        let mut channels: Vec<(u16, ChannelInfo)> = self
            .channels
            .into_iter()
            .map(|(id, c)| {
                (
                    id,
                    ChannelInfo {
                        topic: c.topic,
                        schema_name: c.schema_name,
                        message_encoding: c.message_encoding,
                        messages: c.tally.messages,
                        first: c.tally.first,
                        last: c.tally.last,
                    },
                )
            })
            .collect();
        channels.extend(self.unknown.into_iter().map(|(id, tally)| {
            (
                id,
                ChannelInfo {
                    topic: unknown_topic(id),
                    schema_name: String::new(),
                    message_encoding: String::new(),
                    messages: tally.messages,
                    first: tally.first,
                    last: tally.last,
                },
            )
        }));
        channels.sort_by(|a, b| a.1.topic.cmp(&b.1.topic).then(a.0.cmp(&b.0)));

        let len = self.len;
        let rebuilt = "the summary is rebuilt from the records";
        let (complete, ended) = match ending {
            Ending::Footer { trailing: 0 } => (true, None),
            Ending::Footer { trailing } => (
                true,
                Some(format!(
                    "{trailing} bytes after the closing magic are ignored"
                )),
            ),
            Ending::NoFooter => (
                false,
                Some(format!(
                    "no footer: the file ends after its {len} bytes, between two records (the run did not end cleanly): {rebuilt}"
                )),
            ),
            Ending::Cut { what } => (
                false,
                Some(format!(
                    "cut short after {len} of its bytes, in {what}: {rebuilt} before the cut"
                )),
            ),
            Ending::Corrupt { at, what } => (
                false,
                Some(format!(
                    "corrupt at offset {at} of its {len} bytes: {what}; the read stops there and {rebuilt} before it"
                )),
            ),
        };
        let notes: Vec<String> = ended.into_iter().chain(self.notes).collect();
        LogInfo {
            channels: channels.into_iter().map(|(_, c)| c).collect(),
            messages: self.total.messages,
            start: self.total.first,
            end: self.total.last,
            complete,
            note: (!notes.is_empty()).then(|| notes.join("; ")),
        }
    }
}

/// Says in which chunk a read of its records ended.
fn within(chunk: &str, step: Step) -> Step {
    step.map_err(|halt| match halt {
        Halt::Ended(Ending::Cut { what }) => Halt::Ended(Ending::Cut {
            what: format!("{what}, in {chunk}"),
        }),
        Halt::Ended(Ending::Corrupt { at, what }) => Halt::Ended(Ending::Corrupt {
            at,
            what: format!("{what}, in {chunk}"),
        }),
        other => other,
    })
}

/// The topic messages on an undeclared channel are counted under.
fn unknown_topic(id: u16) -> String {
    format!("(unknown channel {id})")
}

/// Where a record of length `len` starting at `at` ends, if it can.
fn record_end(at: u64, len: u64) -> Option<u64> {
    at.checked_add(OPCODE_LEN)?.checked_add(len)
}

/// An opcode MCAP does not define, as a note names it.
fn undefined(opcode: u8) -> String {
    format!("opcode 0x{opcode:02x}, which MCAP does not define")
}

/// A record, as a note names it.
fn describe(opcode: u8, len: u64) -> String {
    let name = match opcode {
        op::HEADER => "a Header record",
        op::FOOTER => "a Footer record",
        op::SCHEMA => "a Schema record",
        op::CHANNEL => "a Channel record",
        op::MESSAGE => "a Message record",
        op::CHUNK => "a Chunk record",
        op::MESSAGE_INDEX => "a MessageIndex record",
        op::CHUNK_INDEX => "a ChunkIndex record",
        op::ATTACHMENT => "an Attachment record",
        op::ATTACHMENT_INDEX => "an AttachmentIndex record",
        op::STATISTICS => "a Statistics record",
        op::METADATA => "a Metadata record",
        op::METADATA_INDEX => "a MetadataIndex record",
        op::SUMMARY_OFFSET => "a SummaryOffset record",
        op::DATA_END => "a DataEnd record",
        _ => return format!("a record of opcode 0x{opcode:02x} and {len} bytes"),
    };
    format!("{name} of {len} bytes")
}

/// Little-endian fields of a record's body.
struct Fields<'a>(&'a [u8]);

impl Fields<'_> {
    fn bytes(&mut self, n: u64) -> Option<&[u8]> {
        let n = usize::try_from(n).ok().filter(|&n| n <= self.0.len())?;
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Some(head)
    }

    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.bytes(2)?.try_into().ok()?))
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.bytes(4)?.try_into().ok()?))
    }

    fn string(&mut self) -> Option<String> {
        let len = self.u32()?;
        Some(String::from_utf8_lossy(self.bytes(u64::from(len))?).into_owned())
    }
}

// ---------------------------------------------------------------------------
// The report.

/// A time in seconds with 3 decimals (rounded to the millisecond).
struct Seconds(u64);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ms = self.0 / 1_000_000 + u64::from(self.0 % 1_000_000 >= 500_000);
        let text = format!("{}.{:03}", ms / 1000, ms % 1000);
        f.pad(&text)
    }
}

fn plural(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The report that `cataglyph log info` prints: a line of messages, time
/// range and completeness (and the note, if any), then a table of the
/// channels.
impl fmt::Display for LogInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} on {}",
            plural(self.messages, "message", "messages"),
            plural(self.channels.len() as u64, "channel", "channels"),
        )?;
        if let (Some(start), Some(end)) = (self.start, self.end) {
            write!(
                f,
                ", {} s to {} s ({} s)",
                Seconds(start),
                Seconds(end),
                Seconds(end.saturating_sub(start))
            )?;
        }
        writeln!(
            f,
            ", {}",
            if self.complete {
                "complete"
            } else {
                "incomplete"
            }
        )?;
        if let Some(note) = &self.note {
            writeln!(f, "note: {note}")?;
        }
        if self.channels.is_empty() {
            return Ok(());
        }

        let time = |t: Option<u64>| t.map_or_else(|| "-".to_string(), |t| Seconds(t).to_string());
        let rows: Vec<[String; 5]> = self
            .channels
            .iter()
            .map(|c| {
                [
                    c.topic.clone(),
                    c.schema_name.clone(),
                    c.messages.to_string(),
                    time(c.first),
                    time(c.last),
                ]
            })
            .collect();
        let header = ["topic", "schema", "messages", "first (s)", "last (s)"].map(String::from);
        let mut widths = [0; 5];
        for row in std::iter::once(&header).chain(&rows) {
            for (width, cell) in widths.iter_mut().zip(row) {
                *width = (*width).max(cell.chars().count());
            }
        }
        for row in std::iter::once(&header).chain(&rows) {
            let [topic, schema, count, first, last] = row;
            let line = format!(
                "{topic:<w0$}  {schema:<w1$}  {count:>w2$}  {first:>w3$}  {last:>w4$}",
                w0 = widths[0],
                w1 = widths[1],
                w2 = widths[2],
                w3 = widths[3],
                w4 = widths[4],
            );
            writeln!(f, "{}", line.trim_end())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record: opcode, length, body.
    fn rec(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut out = vec![opcode];
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(body);
        out
    }

    fn string(s: &str) -> Vec<u8> {
        let mut out = (s.len() as u32).to_le_bytes().to_vec();
        out.extend_from_slice(s.as_bytes());
        out
    }

    fn schema(id: u16, name: &str) -> Vec<u8> {
        let mut body = id.to_le_bytes().to_vec();
        body.extend(string(name));
        body.extend(string("jsonschema"));
        body.extend(string("{}"));
        rec(op::SCHEMA, &body)
    }

    fn channel(id: u16, schema_id: u16, topic: &str) -> Vec<u8> {
        let mut body = id.to_le_bytes().to_vec();
        body.extend(schema_id.to_le_bytes());
        body.extend(string(topic));
        body.extend(string("json"));
        body.extend(0u32.to_le_bytes());
        rec(op::CHANNEL, &body)
    }

    fn message(channel_id: u16, time: u64, data: &[u8]) -> Vec<u8> {
        let mut body = channel_id.to_le_bytes().to_vec();
        body.extend(7u32.to_le_bytes());
        body.extend(time.to_le_bytes());
        body.extend(time.to_le_bytes());
        body.extend_from_slice(data);
        rec(op::MESSAGE, &body)
    }

    fn header() -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        let mut body = string("");
        body.extend(string("test"));
        out.extend(rec(op::HEADER, &body));
        out
    }

    /// A chunk as the writer leaves it while it is open: placeholder lengths.
    fn open_chunk(records: &[u8]) -> Vec<u8> {
        let mut out = vec![op::CHUNK];
        out.extend(u64::MAX.to_le_bytes());
        out.extend(0u64.to_le_bytes());
        out.extend(0u64.to_le_bytes());
        out.extend(u64::MAX.to_le_bytes());
        out.extend(u32::MAX.to_le_bytes());
        out.extend(string(""));
        out.extend(u64::MAX.to_le_bytes());
        out.extend_from_slice(records);
        out
    }

    /// A closed chunk, with its CRC if `with_crc`.
    fn chunk(records: &[u8], with_crc: bool) -> Vec<u8> {
        let mut body = Vec::new();
        body.extend(0u64.to_le_bytes());
        body.extend(0u64.to_le_bytes());
        body.extend((records.len() as u64).to_le_bytes());
        body.extend(
            if with_crc {
                crc32fast::hash(records)
            } else {
                0
            }
            .to_le_bytes(),
        );
        body.extend(string(""));
        body.extend((records.len() as u64).to_le_bytes());
        body.extend_from_slice(records);
        rec(op::CHUNK, &body)
    }

    fn read_bytes(name: &str, bytes: &[u8]) -> Result<(LogInfo, Vec<LoggedMessage>), LogError> {
        let path = std::env::temp_dir().join(format!(
            "cataglyph-log-read-unit-{}-{name}.mcap",
            std::process::id()
        ));
        std::fs::write(&path, bytes).unwrap();
        let read = read_log(&path);
        std::fs::remove_file(&path).unwrap();
        read
    }

    #[test]
    fn seconds_round_to_the_millisecond() {
        assert_eq!(Seconds(0).to_string(), "0.000");
        assert_eq!(Seconds(1_234_499_999).to_string(), "1.234");
        assert_eq!(Seconds(1_234_500_000).to_string(), "1.235");
        assert_eq!(Seconds(59_999_600_000).to_string(), "60.000");
        assert_eq!(format!("{:>8}", Seconds(1_500_000_000)), "   1.500");
        assert!(!Seconds(u64::MAX).to_string().is_empty());
    }

    #[test]
    fn an_open_chunk_gives_every_record_written_into_it() {
        let mut records = schema(1, "foxglove.Log");
        records.extend(channel(1, 1, "/log"));
        records.extend(message(1, 10, b"{\"a\":1}"));
        records.extend(message(1, 20, b"{\"a\":2}"));
        let mut file = header();
        file.extend(open_chunk(&records));
        let (info, messages) = read_bytes("open", &file).unwrap();
        assert_eq!(messages.len(), 2);
        assert_eq!(messages[1].data, b"{\"a\":2}");
        assert_eq!(messages[1].schema_name, "foxglove.Log");
        assert!(!info.complete);
        let note = info.note.unwrap();
        assert!(note.contains("unfinished"), "{note}");

        // Half of the last message written: the first only.
        let (info, messages) = read_bytes("open-half", &file[..file.len() - 4]).unwrap();
        assert_eq!(messages.len(), 1);
        assert!(info.note.unwrap().contains("cut short"));
    }

    #[test]
    fn a_chunk_failing_its_crc_stops_the_read() {
        let mut first = schema(1, "s");
        first.extend(channel(1, 1, "/a"));
        first.extend(message(1, 1, b"1"));
        let mut file = header();
        file.extend(chunk(&first, true));
        let bad_at = file.len();
        let mut second = chunk(&message(1, 2, b"2"), true);
        let last = second.len() - 1;
        second[last] = b'3';
        file.extend(second);
        file.extend(chunk(&message(1, 3, b"4"), true));
        let (info, messages) = read_bytes("crc", &file).unwrap();
        assert_eq!(messages.len(), 1);
        let note = info.note.unwrap();
        assert!(
            note.contains("CRC") && note.contains(&format!("offset {bad_at}")),
            "{note}"
        );

        // Without CRCs, the chunk's records are read as they are.
        let mut file = header();
        file.extend(chunk(&first, false));
        file.extend(chunk(&message(1, 2, b"3"), false));
        let (info, messages) = read_bytes("no-crc", &file).unwrap();
        assert_eq!(messages.len(), 2);
        assert!(info.note.unwrap().contains("no footer"));
    }

    #[test]
    fn messages_on_undeclared_channels_are_counted_apart() {
        let mut file = header();
        file.extend(schema(1, "s"));
        file.extend(channel(1, 1, "/a"));
        file.extend(channel(2, 9, "/b"));
        file.extend(message(1, 5, b"x"));
        file.extend(message(4, 6, b"y"));
        file.extend(message(2, 7, b"z"));
        let (info, messages) = read_bytes("unknown", &file).unwrap();
        assert_eq!(messages[1].topic, "(unknown channel 4)");
        assert_eq!(messages[1].schema_name, "");
        let topics: Vec<_> = info.channels.iter().map(|c| c.topic.as_str()).collect();
        assert_eq!(topics, ["(unknown channel 4)", "/a", "/b"]);
        assert_eq!(info.channels[0].messages, 1);
        assert_eq!(info.channels[2].schema_name, "(unknown schema 9)");
        assert_eq!((info.start, info.end), (Some(5), Some(7)));
    }

    #[test]
    fn corruption_stops_the_read_with_a_note() {
        let mut good = header();
        good.extend(schema(1, "s"));
        good.extend(channel(1, 1, "/a"));
        good.extend(message(1, 5, b"x"));
        let at = good.len();

        // A reserved opcode.
        let mut file = good.clone();
        file.extend(rec(0x42, b"abc"));
        file.extend(message(1, 6, b"y"));
        let (info, messages) = read_bytes("opcode", &file).unwrap();
        assert_eq!(messages.len(), 1);
        let note = info.note.unwrap();
        assert!(
            note.starts_with(&format!("corrupt at offset {at}")),
            "{note}"
        );

        // Zeros where the records stop: a tail never written.
        let mut file = good.clone();
        file.extend([0; 100]);
        let (info, messages) = read_bytes("zeros", &file).unwrap();
        assert_eq!(messages.len(), 1);
        assert!(info.note.unwrap().contains("zero bytes"));

        // A length running past the end.
        let mut file = good.clone();
        file.push(op::MESSAGE);
        file.extend((u64::MAX - 3).to_le_bytes());
        file.extend([1; 40]);
        let (info, _) = read_bytes("length", &file).unwrap();
        assert!(info.note.unwrap().contains("cut short"));

        // A message too short to hold its header, a channel whose fields
        // overrun it.
        let mut file = good.clone();
        file.extend(rec(op::MESSAGE, &[1, 0, 0]));
        let (info, _) = read_bytes("short", &file).unwrap();
        assert!(info.note.unwrap().contains("too short"));
        let mut file = good.clone();
        let mut bad_channel = channel(3, 1, "/c");
        bad_channel[9 + 4] = 200;
        file.extend(bad_channel);
        let (info, _) = read_bytes("overrun", &file).unwrap();
        assert!(info.note.unwrap().contains("overrun"));

        // A record overrunning its (closed) chunk.
        let mut records = message(1, 6, b"y");
        records.truncate(records.len() - 1);
        let mut file = good.clone();
        file.extend(chunk(&records, false));
        let (info, messages) = read_bytes("chunk-overrun", &file).unwrap();
        assert_eq!(messages.len(), 1);
        let note = info.note.unwrap();
        assert!(
            note.contains("corrupt") && note.contains("running past the end of its chunk"),
            "{note}"
        );
    }

    #[test]
    fn compressed_chunks_are_passed_over_and_said_so() {
        let mut body = Vec::new();
        body.extend([0; 8 + 8 + 8 + 4]);
        body.extend(string("zstd"));
        body.extend(5u64.to_le_bytes());
        body.extend([9; 5]);
        let mut file = header();
        file.extend(schema(1, "s"));
        file.extend(channel(1, 1, "/a"));
        file.extend(rec(op::CHUNK, &body));
        file.extend(message(1, 5, b"x"));
        let (info, messages) = read_bytes("zstd", &file).unwrap();
        assert_eq!(messages.len(), 1);
        assert!(info.note.unwrap().contains("\"zstd\", is passed over"));
    }

    #[test]
    fn the_report_is_a_line_and_a_table() {
        let info = LogInfo {
            channels: vec![
                ChannelInfo {
                    topic: "/camera/panorama".into(),
                    schema_name: "foxglove.CompressedImage".into(),
                    message_encoding: "json".into(),
                    messages: 12,
                    first: Some(0),
                    last: Some(1_100_000_000),
                },
                ChannelInfo {
                    topic: "/pose".into(),
                    schema_name: "foxglove.PoseInFrame".into(),
                    message_encoding: "json".into(),
                    messages: 0,
                    first: None,
                    last: None,
                },
            ],
            messages: 12,
            start: Some(0),
            end: Some(1_100_000_000),
            complete: false,
            note: Some("cut short".into()),
        };
        let text = info.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines,
            [
                "12 messages on 2 channels, 0.000 s to 1.100 s (1.100 s), incomplete",
                "note: cut short",
                "topic             schema                    messages  first (s)  last (s)",
                "/camera/panorama  foxglove.CompressedImage        12      0.000     1.100",
                "/pose             foxglove.PoseInFrame             0          -         -",
            ]
        );
    }
}
