//! Channels, messages and where they go.

use std::sync::Arc;

use crate::schema::Schema;
use crate::LogError;

/// A message time: nanoseconds since the run's clock's epoch (the simulated
/// clock's start in simulation, the Unix epoch on the robot).
pub type Time = u64;

/// A channel: a topic and the schema of its messages (JSON-encoded).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Channel {
    /// The topic, e.g. `/pose/odometry`.
    pub topic: String,
    /// The schema of its messages.
    pub schema: Schema,
}

impl Channel {
    /// A channel of `topic` with messages of `schema`.
    pub fn new(topic: impl Into<String>, schema: Schema) -> Arc<Self> {
        Arc::new(Self {
            topic: topic.into(),
            schema,
        })
    }

    /// The message encoding of every channel: `json`.
    pub const MESSAGE_ENCODING: &'static str = "json";
}

/// One message: its channel, its time, its JSON bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// The channel.
    pub channel: Arc<Channel>,
    /// When it happened.
    pub time: Time,
    /// The message, JSON.
    pub data: Arc<[u8]>,
}

/// Where messages go: a file, a live server.
pub trait Sink: Send {
    /// Takes one message. A file writes it (in order); a live server queues
    /// it for its clients and never waits.
    fn write(&mut self, message: &Message) -> Result<(), LogError>;

    /// Makes what was written so far durable (a file) or does nothing.
    fn flush(&mut self) -> Result<(), LogError> {
        Ok(())
    }

    /// Ends the log: a file writes its summary and footer.
    fn finish(&mut self) -> Result<(), LogError> {
        self.flush()
    }
}
