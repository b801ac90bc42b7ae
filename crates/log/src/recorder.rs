//! The thread that writes a run's messages, so that the control loop hands
//! them over and goes on.

use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

use crate::{LogError, Message, Sink};

/// What the loop hands over: a message, or the work that makes one (an
/// image to encode), done on the recorder's thread.
pub enum Payload {
    /// A message ready to write.
    Ready(Message),
    /// A message to make first.
    Later(Box<dyn FnOnce() -> Result<Message, LogError> + Send>),
}

impl From<Message> for Payload {
    fn from(m: Message) -> Self {
        Self::Ready(m)
    }
}

/// What a recorder wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecorderStats {
    /// Messages handed to every sink.
    pub messages: u64,
    /// Messages that could not be made or written to some sink.
    pub errors: u64,
}

enum Job {
    Payload(Payload),
    Flush,
}

/// Writes messages to its sinks on a thread of its own. [`Recorder::send`]
/// never waits (the queue is unbounded: nothing handed over is lost, a slow
/// disk costs memory, not the robot's time); after each batch (the queue
/// empty) every sink is flushed, so a file holds what was handed over up to
/// a moment ago. [`Recorder::finish`] writes the rest and ends the sinks.
pub struct Recorder {
    tx: Option<Sender<Job>>,
    thread: Option<JoinHandle<Result<RecorderStats, LogError>>>,
}

impl Recorder {
    /// A recorder writing to `sinks`.
    pub fn start(sinks: Vec<Box<dyn Sink>>) -> Self {
        let (tx, rx) = channel();
        let thread = std::thread::Builder::new()
            .name("cataglyph-log".into())
            .spawn(move || write_all(rx, sinks))
            .expect("spawning the log writer's thread");
        Self {
            tx: Some(tx),
            thread: Some(thread),
        }
    }

    /// Hands `payload` over; never waits.
    pub fn send(&self, payload: impl Into<Payload>) {
        if let Some(tx) = &self.tx {
            // The thread ends only at `finish` (or after a panic, reported
            // there): a failed send has nowhere else to go.
            let _ = tx.send(Job::Payload(payload.into()));
        }
    }

    /// Asks the sinks to make what they hold durable now.
    pub fn flush(&self) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(Job::Flush);
        }
    }

    /// Writes everything handed over, ends every sink (a file's summary and
    /// footer) and says what was written; the first error of a sink, if
    /// one failed.
    pub fn finish(mut self) -> Result<RecorderStats, LogError> {
        self.end()
    }

    fn end(&mut self) -> Result<RecorderStats, LogError> {
        drop(self.tx.take());
        match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|_| {
                Err(LogError::Encode {
                    topic: "(all)".into(),
                    message: "the log writer's thread panicked".into(),
                })
            }),
            None => Ok(RecorderStats::default()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Err(e) = self.end() {
            tracing::warn!(error = %e, "the run's log");
        }
    }
}

fn write_all(rx: Receiver<Job>, mut sinks: Vec<Box<dyn Sink>>) -> Result<RecorderStats, LogError> {
    let mut stats = RecorderStats::default();
    let mut first_error: Option<LogError> = None;
    let mut fail = |e: LogError, stats: &mut RecorderStats| {
        stats.errors += 1;
        if first_error.is_none() {
            tracing::warn!(error = %e, "the run's log");
            first_error = Some(e);
        }
    };
    let mut job = rx.recv().ok();
    while let Some(j) = job {
        match j {
            Job::Payload(p) => {
                let message = match p {
                    Payload::Ready(m) => Ok(m),
                    Payload::Later(make) => make(),
                };
                match message {
                    Ok(m) => {
                        let mut ok = true;
                        for s in &mut sinks {
                            if let Err(e) = s.write(&m) {
                                ok = false;
                                fail(e, &mut stats);
                            }
                        }
                        if ok {
                            stats.messages += 1;
                        }
                    }
                    Err(e) => fail(e, &mut stats),
                }
            }
            Job::Flush => {}
        }
        job = match rx.try_recv() {
            Ok(j) => Some(j),
            Err(TryRecvError::Empty) => {
                // The batch is written: make it durable, then wait.
                for s in &mut sinks {
                    if let Err(e) = s.flush() {
                        fail(e, &mut stats);
                    }
                }
                rx.recv().ok()
            }
            Err(TryRecvError::Disconnected) => None,
        };
    }
    for s in &mut sinks {
        if let Err(e) = s.finish() {
            fail(e, &mut stats);
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(stats),
    }
}
