//! Reading MCAP logs back: complete files, files cut at every byte, files as
//! a killed writer leaves them (after every single write it made), files that
//! are not MCAP, corrupt files.
//!
//! The files are written with `mcap::Writer` directly, the way the project's
//! writer does: JSON messages on `jsonschema` channels, chunks uncompressed
//! (small, and closed at each flush), or no chunks.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::rc::Rc;

use cataglyph_log::read::{for_each_message, log_info, read_log, LogInfo, LoggedMessage};
use cataglyph_log::LogError;
use mcap::records::MessageHeader;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// The channels of the test logs: topic and schema name.
const CHANNELS: [(&str, &str); 3] = [
    ("/pose/odometry", "foxglove.PoseInFrame"),
    ("/camera/panorama", "foxglove.CompressedImage"),
    ("/log", "foxglove.Log"),
];

/// A file in the temporary directory, removed when dropped.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str) -> Self {
        Self(std::env::temp_dir().join(format!(
            "cataglyph-log-read-{}-{name}.mcap",
            std::process::id()
        )))
    }

    fn with(name: &str, bytes: &[u8]) -> Self {
        let file = Self::new(name);
        file.write(bytes);
        file
    }

    fn write(&self, bytes: &[u8]) {
        std::fs::write(&self.0, bytes).unwrap();
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// An in-memory file that keeps what it held after every write made to it:
/// each of those is a state a kill can leave the file in.
#[derive(Default)]
struct Recording {
    file: Cursor<Vec<u8>>,
    states: Vec<Vec<u8>>,
}

#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Recording>>);

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut r = self.0.borrow_mut();
        let n = r.file.write(buf)?;
        let state = r.file.get_ref().clone();
        r.states.push(state);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().file.seek(pos)
    }
}

/// One message to write: its channel (an index of [`CHANNELS`]), time and
/// the size of its payload.
#[derive(Debug, Clone, Copy)]
struct Spec {
    channel: usize,
    time: u64,
    size: usize,
}

/// How to write a test log.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// `Some(bytes)`: chunked, chunks closed past that many bytes (and at
    /// every flush); `None`: unchunked.
    chunk_size: Option<u64>,
    /// Whether the writer calculates chunk CRCs.
    crcs: bool,
    /// Whether the run ends cleanly (summary, footer).
    finish: bool,
}

const CHUNKED: Layout = Layout {
    chunk_size: Some(512),
    crcs: true,
    finish: true,
};

const UNCHUNKED: Layout = Layout {
    chunk_size: None,
    crcs: true,
    finish: true,
};

/// A log as written.
struct Written {
    /// The file at its end.
    bytes: Vec<u8>,
    /// Its messages, as they should be read back.
    messages: Vec<LoggedMessage>,
    /// The length of the file after each message was written (where its
    /// record ends: nothing written later moves it).
    ends: Vec<u64>,
    /// The length of the file after each flush, and how many messages were
    /// written before it.
    flushes: Vec<(u64, usize)>,
    /// The file after each write made to it, and how many messages had been
    /// written whole by then.
    states: Vec<(Vec<u8>, usize)>,
}

/// A JSON payload of about `size` bytes.
fn payload(spec: &Spec, n: usize) -> Vec<u8> {
    let filler: String = (0..spec.size)
        .map(|i| char::from(b'a' + ((i * 7 + n) % 26) as u8))
        .collect();
    format!(
        "{{\"n\":{n},\"topic\":\"{}\",\"filler\":\"{filler}\"}}",
        CHANNELS[spec.channel].0
    )
    .into_bytes()
}

fn write_log(batches: &[Vec<Spec>], layout: Layout) -> Written {
    let shared = Shared::default();
    let options = mcap::WriteOptions::new()
        .compression(None)
        .use_chunks(layout.chunk_size.is_some())
        .chunk_size(layout.chunk_size)
        .calculate_chunk_crcs(layout.crcs);
    let mut writer = options.create(shared.clone()).unwrap();
    let mut ids = Vec::new();
    for (topic, schema) in CHANNELS {
        let data = format!("{{\"title\":\"{schema}\",\"type\":\"object\"}}");
        let schema_id = writer
            .add_schema(schema, "jsonschema", data.as_bytes())
            .unwrap();
        ids.push(
            writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .unwrap(),
        );
    }
    let (mut messages, mut ends, mut flushes, mut done) = (vec![], vec![], vec![], vec![]);
    let len = |s: &Shared| s.0.borrow().file.get_ref().len() as u64;
    for batch in batches {
        for spec in batch {
            let data = payload(spec, messages.len());
            let header = MessageHeader {
                channel_id: ids[spec.channel],
                sequence: messages.len() as u32,
                log_time: spec.time,
                publish_time: spec.time,
            };
            writer.write_to_known_channel(&header, &data).unwrap();
            ends.push(len(&shared));
            done.push(shared.0.borrow().states.len());
            messages.push(LoggedMessage {
                topic: CHANNELS[spec.channel].0.to_string(),
                schema_name: CHANNELS[spec.channel].1.to_string(),
                time: spec.time,
                data,
            });
        }
        writer.flush().unwrap();
        flushes.push((len(&shared), messages.len()));
    }
    if layout.finish {
        writer.finish().unwrap();
    }
    // A writer dropped finishes its file: keep it from doing so.
    std::mem::forget(writer);
    let recording = shared.0.take();
    let states = recording
        .states
        .into_iter()
        .enumerate()
        .map(|(i, state)| (state, done.iter().filter(|&&d| d <= i + 1).count()))
        .collect();
    Written {
        bytes: recording.file.into_inner(),
        messages,
        ends,
        flushes,
        states,
    }
}

/// A few batches on the three channels, some messages out of time order.
fn batches() -> Vec<Vec<Spec>> {
    let mut t = 1_000_000_000;
    (0..6)
        .map(|b| {
            (0..5)
                .map(|i| {
                    t += 33_000_000;
                    Spec {
                        channel: (b + i) % 3,
                        time: if i == 3 { t - 50_000_000 } else { t },
                        size: if (b + i) % 3 == 1 { 150 } else { 20 },
                    }
                })
                .collect()
        })
        .collect()
}

/// Checks what a read of a file cut at `cut` of `written` gave: a prefix of
/// the messages, holding every one whose record is whole before the cut.
fn check_cut(written: &Written, cut: usize, read: Result<(LogInfo, Vec<LoggedMessage>), LogError>) {
    if cut < 8 {
        assert!(
            matches!(read, Err(LogError::NotMcap(_))),
            "cut at {cut}: {read:?}"
        );
        return;
    }
    let (info, messages) = read.unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
    let whole = written.ends.iter().filter(|&&e| e <= cut as u64).count();
    assert!(
        messages.len() <= written.messages.len()
            && messages[..] == written.messages[..messages.len()],
        "cut at {cut}: not a prefix"
    );
    assert!(
        messages.len() >= whole,
        "cut at {cut}: {} messages of the {whole} written before it ({:?})",
        messages.len(),
        info.note
    );
    for &(flushed, count) in &written.flushes {
        if flushed <= cut as u64 {
            assert!(messages.len() >= count, "cut at {cut}, after a flush");
        }
    }
    assert_eq!(info.messages, messages.len() as u64);
    let complete = cut == written.bytes.len();
    assert_eq!(info.complete, complete, "cut at {cut}: {:?}", info.note);
    if !complete {
        let note = info.note.as_deref().unwrap_or_default();
        assert!(note.contains(&cut.to_string()), "cut at {cut}: {note}");
    }
}

#[test]
fn a_complete_file_reads_back_whole() {
    for (name, layout) in [("chunked", CHUNKED), ("unchunked", UNCHUNKED)] {
        let written = write_log(&batches(), layout);
        let file = TempFile::with(&format!("complete-{name}"), &written.bytes);
        let (info, messages) = read_log(file.path()).unwrap();
        assert_eq!(messages, written.messages, "{name}");
        assert!(info.complete, "{name}");
        assert_eq!(info.note, None, "{name}");
        assert_eq!(info.messages, 30);

        // Per channel: count and time range, by topic.
        let topics: Vec<&str> = info.channels.iter().map(|c| c.topic.as_str()).collect();
        assert_eq!(topics, ["/camera/panorama", "/log", "/pose/odometry"]);
        for channel in &info.channels {
            let times: Vec<u64> = written
                .messages
                .iter()
                .filter(|m| m.topic == channel.topic)
                .map(|m| m.time)
                .collect();
            let schema = CHANNELS.iter().find(|c| c.0 == channel.topic).unwrap().1;
            assert_eq!(channel.schema_name, schema);
            assert_eq!(channel.message_encoding, "json");
            assert_eq!(channel.messages, times.len() as u64);
            assert_eq!(channel.first, times.iter().min().copied());
            assert_eq!(channel.last, times.iter().max().copied());
        }
        let times = written.messages.iter().map(|m| m.time);
        assert_eq!(info.start, times.clone().min());
        assert_eq!(info.end, times.max());

        // The other two entry points tell the same.
        assert_eq!(log_info(file.path()).unwrap(), info);
        let mut visited = Vec::new();
        let visit_info = for_each_message(file.path(), |m| visited.push(m.clone())).unwrap();
        assert_eq!(visit_info, info);
        assert_eq!(visited, written.messages);
    }
}

#[test]
fn large_messages_read_back() {
    // Panorama-sized messages, larger than the reader's buffer and than the
    // chunks, with small ones between them.
    let batches = vec![
        vec![
            Spec {
                channel: 1,
                time: 5,
                size: 3 << 20,
            },
            Spec {
                channel: 0,
                time: 6,
                size: 10,
            },
        ],
        vec![Spec {
            channel: 1,
            time: 7,
            size: 700_000,
        }],
    ];
    for (name, layout) in [("chunked", CHUNKED), ("unchunked", UNCHUNKED)] {
        let written = write_log(&batches, layout);
        let file = TempFile::with(&format!("large-{name}"), &written.bytes);
        let (info, messages) = read_log(file.path()).unwrap();
        assert!(messages == written.messages, "{name}");
        assert!(info.complete);
        assert_eq!(log_info(file.path()).unwrap(), info);
        // Cut inside the big message (the first): none.
        let cut = written.ends[0] as usize - 1000;
        file.write(&written.bytes[..cut]);
        let (info, messages) = read_log(file.path()).unwrap();
        assert!(messages.is_empty() && !info.complete);
        let cut = written.ends[1] as usize + 10;
        file.write(&written.bytes[..cut]);
        let (_, messages) = read_log(file.path()).unwrap();
        assert_eq!(messages.len(), 2);
    }
}

#[test]
fn a_file_cut_at_every_byte_gives_the_messages_before_the_cut() {
    for (name, layout) in [("chunked", CHUNKED), ("unchunked", UNCHUNKED)] {
        let written = write_log(&batches(), layout);
        let file = TempFile::new(&format!("cut-{name}"));
        for cut in 0..=written.bytes.len() {
            file.write(&written.bytes[..cut]);
            let read = read_log(file.path());
            if cut % 7 == 0 {
                // The info alone (data skipped) counts the same.
                if let Ok((info, _)) = &read {
                    assert_eq!(&log_info(file.path()).unwrap(), info, "cut at {cut}");
                }
            }
            check_cut(&written, cut, read);
        }
        // A cut right after each flush: every message before it.
        for &(flushed, count) in &written.flushes {
            file.write(&written.bytes[..flushed as usize]);
            let (info, messages) = read_log(file.path()).unwrap();
            assert_eq!(messages, written.messages[..count], "{name}");
            assert!(!info.complete);
        }
    }
}

#[test]
fn a_killed_writer_leaves_every_message_it_wrote_readable() {
    // The file after each single write the writer made: chunks still open
    // (their headers the writer's placeholders), headers half rewritten,
    // records half written. No summary, no footer.
    for (name, layout) in [
        ("chunked", CHUNKED),
        (
            "chunked-no-crc",
            Layout {
                crcs: false,
                ..CHUNKED
            },
        ),
        (
            "unchunked",
            Layout {
                finish: false,
                ..UNCHUNKED
            },
        ),
    ] {
        let written = write_log(
            &batches(),
            Layout {
                finish: false,
                ..layout
            },
        );
        let file = TempFile::new(&format!("killed-{name}"));
        assert!(written.states.len() > 100);
        for (i, (state, whole)) in written.states.iter().enumerate() {
            file.write(state);
            let (info, messages) =
                read_log(file.path()).unwrap_or_else(|e| panic!("{name}, after write {i}: {e}"));
            assert!(
                messages.len() >= *whole
                    && messages.len() <= written.messages.len()
                    && messages[..] == written.messages[..messages.len()],
                "{name}, after write {i}: {} messages, {whole} written ({:?})",
                messages.len(),
                info.note
            );
            assert!(!info.complete && info.note.is_some());
        }
    }
}

#[test]
fn what_is_not_mcap_says_so() {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let random: Vec<u8> = (0..7)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed as u8
        })
        .collect();
    let cases: [(&str, &[u8]); 5] = [
        ("empty", b""),
        ("png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10"),
        ("text", b"time,x,y\n0.0,1.0,2.0\n"),
        ("random", &random),
        ("magic-cut", b"\x89MCAP"),
    ];
    for (name, bytes) in cases {
        let file = TempFile::with(&format!("not-{name}"), bytes);
        for result in [
            read_log(file.path()).map(|r| r.0),
            log_info(file.path()),
            for_each_message(file.path(), |_| {}),
        ] {
            match result {
                Err(LogError::NotMcap(path)) => assert_eq!(path, file.path()),
                other => panic!("{name}: {other:?}"),
            }
        }
        let message = read_log(file.path()).unwrap_err().to_string();
        assert!(!message.contains('\n') && message.contains("not an MCAP file"));
    }
}

#[test]
fn a_missing_or_unreadable_file_is_an_io_error() {
    let missing = TempFile::new("missing");
    match read_log(missing.path()) {
        Err(LogError::Io { path, source }) => {
            assert_eq!(path, missing.path());
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(log_info(missing.path()), Err(LogError::Io { .. })));
    // A directory opens, but does not read.
    assert!(matches!(
        log_info(&std::env::temp_dir()),
        Err(LogError::Io { .. })
    ));
}

#[test]
fn the_report_lists_each_topic_with_its_count() {
    let written = write_log(&batches(), CHUNKED);
    let file = TempFile::with("report", &written.bytes);
    let info = log_info(file.path()).unwrap();
    let report = info.to_string();
    let mut lines = report.lines();
    let head = lines.next().unwrap();
    assert!(
        head.starts_with("30 messages on 3 channels, 1.033 s to ") && head.ends_with(", complete"),
        "{report}"
    );
    let table: Vec<&str> = lines.collect();
    assert_eq!(table.len(), 4, "{report}");
    assert!(table[0].starts_with("topic"));
    for channel in &info.channels {
        let row = table
            .iter()
            .find(|l| l.starts_with(&channel.topic))
            .unwrap_or_else(|| panic!("{} missing: {report}", channel.topic));
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[1], channel.schema_name);
        assert_eq!(cells[2], channel.messages.to_string());
    }
    // The columns are aligned: every row as long as the header, but for
    // trailing blanks.
    let width = |l: &str| l.find("messages").map(|i| i + "messages".len());
    let count_end = width(table[0]).unwrap();
    for row in &table[1..] {
        let cells: Vec<&str> = row.split_whitespace().collect();
        let end = row.find(&format!(" {} ", cells[2])).unwrap() + 1 + cells[2].len();
        assert_eq!(end, count_end, "{report}");
    }

    // A cut file says so.
    file.write(&written.bytes[..written.bytes.len() / 2]);
    let report = log_info(file.path()).unwrap().to_string();
    assert!(report.lines().next().unwrap().ends_with(", incomplete"));
    assert!(report
        .lines()
        .nth(1)
        .unwrap()
        .starts_with("note: cut short"));
}

fn config(seed: u64, cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

fn spec() -> impl Strategy<Value = Spec> {
    (0..3usize, 0..2_000_000_000u64, 0..300usize).prop_map(|(channel, time, size)| Spec {
        channel,
        time,
        size,
    })
}

fn layout() -> impl Strategy<Value = Layout> {
    (
        prop_oneof![Just(None), (64..2048u64).prop_map(Some)],
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(chunk_size, crcs, finish)| Layout {
            chunk_size,
            crcs,
            finish,
        })
}

proptest! {
    #![proptest_config(config(0x00ca_7a61_7970, 48))]

    /// Random logs: read back whole, cut anywhere, killed after any write.
    #[test]
    fn random_logs_cut_or_killed_anywhere(
        batches in prop::collection::vec(prop::collection::vec(spec(), 0..6), 0..6),
        layout in layout(),
        cuts in prop::collection::vec(0.0..1.0f64, 8),
        kills in prop::collection::vec(0.0..1.0f64, 8),
    ) {
        let written = write_log(&batches, layout);
        let file = TempFile::new("random");
        file.write(&written.bytes);
        let (info, messages) = read_log(file.path()).unwrap();
        prop_assert!(messages == written.messages);
        prop_assert_eq!(info.complete, layout.finish);
        prop_assert_eq!(info.messages, written.messages.len() as u64);

        for at in cuts {
            let cut = (at * written.bytes.len() as f64) as usize;
            file.write(&written.bytes[..cut]);
            check_cut(&written, cut, read_log(file.path()));
        }
        for at in kills {
            let (state, whole) = &written.states[(at * written.states.len() as f64) as usize];
            file.write(state);
            let (info, messages) = read_log(file.path()).unwrap();
            prop_assert!(messages.len() >= *whole);
            prop_assert!(messages[..] == written.messages[..messages.len()]);
            // Complete once the writer's last write (the end magic) is made.
            prop_assert_eq!(info.complete, layout.finish && *state == written.bytes);
            prop_assert!(info.complete || info.note.is_some());
        }
    }
}

proptest! {
    #![proptest_config(config(0x0bad_b17e, 256))]

    /// Bytes overwritten anywhere after the magic: a read that ends, never
    /// a panic nor an error, and a note whenever the file is not complete.
    #[test]
    fn corrupt_bytes_never_panic(
        layout in layout(),
        hits in prop::collection::vec((0.0..1.0f64, any::<u8>()), 1..4),
    ) {
        let written = write_log(&batches(), layout);
        let mut bytes = written.bytes.clone();
        for (at, byte) in hits {
            let last = bytes.len() - 1;
            let i = 8 + (at * (bytes.len() - 8) as f64) as usize;
            bytes[i.min(last)] = byte;
        }
        let file = TempFile::with("corrupt", &bytes);
        let (info, messages) = read_log(file.path()).unwrap();
        prop_assert_eq!(info.messages, messages.len() as u64);
        prop_assert!(info.complete || info.note.is_some());
        prop_assert_eq!(log_info(file.path()).unwrap(), info);
    }
}
