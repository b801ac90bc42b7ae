//! A run's log as an MCAP file.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::schema::Schema;
use crate::{Channel, LogError, Message, Sink};

/// Chunks close at this many bytes (and at every [`Sink::flush`]): a kill
/// loses at most the chunk being filled.
const CHUNK_BYTES: u64 = 1 << 20;

/// An MCAP file being written: channels declared as their first message
/// comes, messages in chunks (uncompressed: panoramas are PNG already),
/// each chunk closed and flushed to the file at [`Sink::flush`] so that what
/// was flushed survives a kill; [`Sink::finish`] writes the summary and
/// footer.
pub struct McapLog {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    schemas: HashMap<Schema, u16>,
    channels: HashMap<String, u16>,
    sequence: u32,
}

impl McapLog {
    /// Creates (or replaces) the log at `path`.
    pub fn create(path: &Path) -> Result<Self, LogError> {
        let file = File::create(path).map_err(|source| LogError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(concat!("cataglyph-log ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| Self::error(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: Some(writer),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequence: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn error(path: &Path, e: mcap::McapError) -> LogError {
        LogError::Mcap {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    fn finished(path: &Path) -> LogError {
        LogError::Mcap {
            path: path.to_path_buf(),
            message: "the log was finished".into(),
        }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, LogError> {
        self.writer
            .as_mut()
            .ok_or_else(|| Self::finished(&self.path))
    }

    /// The id of `channel`, declared (with its schema) on first use.
    fn channel_id(&mut self, channel: &Channel) -> Result<u16, LogError> {
        if let Some(&id) = self.channels.get(&channel.topic) {
            return Ok(id);
        }
        let path = self.path.clone();
        let schema = match self.schemas.get(&channel.schema) {
            Some(&id) => id,
            None => {
                let s = channel.schema;
                let id = self
                    .writer()?
                    .add_schema(s.name, Schema::ENCODING, s.json.as_bytes())
                    .map_err(|e| Self::error(&path, e))?;
                self.schemas.insert(s, id);
                id
            }
        };
        let id = self
            .writer()?
            .add_channel(
                schema,
                &channel.topic,
                Channel::MESSAGE_ENCODING,
                &BTreeMap::new(),
            )
            .map_err(|e| Self::error(&path, e))?;
        self.channels.insert(channel.topic.clone(), id);
        Ok(id)
    }
}

impl Sink for McapLog {
    fn write(&mut self, message: &Message) -> Result<(), LogError> {
        let channel_id = self.channel_id(&message.channel)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: message.time,
            publish_time: message.time,
        };
        let path = &self.path;
        let writer = self.writer.as_mut().ok_or_else(|| Self::finished(path))?;
        writer
            .write_to_known_channel(&header, &message.data)
            .map_err(|e| Self::error(path, e))
    }

    fn flush(&mut self) -> Result<(), LogError> {
        let path = self.path.clone();
        match self.writer.as_mut() {
            Some(w) => w.flush().map_err(|e| Self::error(&path, e)),
            None => Ok(()),
        }
    }

    fn finish(&mut self) -> Result<(), LogError> {
        let path = self.path.clone();
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|e| Self::error(&path, e))?;
            let mut file = w.into_inner();
            std::io::Write::flush(&mut file).map_err(|source| LogError::Io { path, source })?;
        }
        Ok(())
    }
}

impl Drop for McapLog {
    fn drop(&mut self) {
        // A log dropped unfinished (an error on the way out) still gets its
        // summary where it can.
        let _ = self.finish();
    }
}
