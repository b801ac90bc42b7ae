//! Runs a simulated device on a pseudo-terminal or a TCP port, with the link's
//! faults and, on a pseudo-terminal, the serial rate the client chose.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::net::TcpListener;
use tokio::task::JoinHandle;
use tokio::time::Instant;

use crate::faults::{FaultConfig, FaultInjector, FaultStats};
use crate::pty::PtyMaster;

/// One write of a simulated device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outgoing {
    /// The bytes.
    pub bytes: Vec<u8>,
    /// A SIP (which the dropped-SIP fault may leave out).
    pub is_sip: bool,
}

impl Outgoing {
    /// An answer to the client.
    pub fn reply(bytes: Vec<u8>) -> Self {
        Outgoing {
            bytes,
            is_sip: false,
        }
    }
    /// A periodic status packet.
    pub fn sip(bytes: Vec<u8>) -> Self {
        Outgoing {
            bytes,
            is_sip: true,
        }
    }
}

/// The protocol side of a simulator; time is the simulation's, since its start.
pub trait Device: Send + 'static {
    /// Bytes from the client.
    fn receive(&mut self, bytes: &[u8], now: Duration) -> Vec<Outgoing>;
    /// Time has passed: what to send, and when to be polled next.
    fn poll(&mut self, now: Duration) -> (Vec<Outgoing>, Option<Duration>);
    /// The serial rate the device listens at, if it has one.
    fn baud(&self) -> Option<u32>;
    /// Whether the device asked to end the connection (and forget it asked).
    fn take_exit(&mut self) -> bool;
}

/// The device, the faults and the link counters, shared with the handle.
struct Shared<D> {
    device: D,
    faults: FaultInjector,
    garbled_in: u64,
    bytes_in: u64,
    bytes_out: u64,
}

/// A running simulator: its address and a way into its state.
pub struct SimHandle<D> {
    shared: Arc<Mutex<Shared<D>>>,
    start: Instant,
    task: JoinHandle<()>,
    address: String,
}

/// Link counters of a simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct LinkCounters {
    /// Bytes read from the client.
    pub bytes_in: u64,
    /// Bytes written to the client.
    pub bytes_out: u64,
    /// Bytes that arrived at a rate other than the device's, and were lost.
    pub garbled_in: u64,
    /// What the fault injection did.
    pub faults: FaultStats,
}

impl<D: Device> SimHandle<D> {
    /// Where a client connects: a `/dev/pts/N` path or `tcp://127.0.0.1:PORT`.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// Simulation time now.
    pub fn now(&self) -> Duration {
        self.start.elapsed()
    }

    /// Runs `f` on the device (to read its truth, or change it).
    pub fn with<R>(&self, f: impl FnOnce(&mut D) -> R) -> R {
        f(&mut lock(&self.shared).device)
    }

    /// Sets the link's faults from now on.
    pub fn set_faults(&self, cfg: FaultConfig) {
        lock(&self.shared).faults.set(cfg);
    }

    /// The link's counters.
    pub fn counters(&self) -> LinkCounters {
        let s = lock(&self.shared);
        LinkCounters {
            bytes_in: s.bytes_in,
            bytes_out: s.bytes_out,
            garbled_in: s.garbled_in,
            faults: s.faults.stats(),
        }
    }

    /// Stops the simulator.
    pub fn stop(&self) {
        self.task.abort();
    }
}

impl<D> Drop for SimHandle<D> {
    fn drop(&mut self) {
        self.task.abort();
    }
}

fn lock<D>(m: &Mutex<Shared<D>>) -> MutexGuard<'_, Shared<D>> {
    // A panic elsewhere must not take the simulator down with a poisoned lock.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why a served connection ended.
enum End {
    Eof,
    Exit,
}

/// Serves one client on one stream until it closes or the device exits.
async fn serve<D: Device, S: AsyncRead + AsyncWrite + Unpin>(
    stream: &mut S,
    shared: &Mutex<Shared<D>>,
    start: Instant,
    client_baud: &(dyn Fn() -> Option<u32> + Send + Sync),
) -> std::io::Result<End> {
    let mut buf = [0u8; 512];
    loop {
        let now = start.elapsed();
        let (writes, wake, exit) = {
            let mut s = lock(shared);
            let (out, wake) = s.device.poll(now);
            let exit = s.device.take_exit();
            let mut writes = prepare(&mut s, out, client_baud());
            writes.extend(s.faults.flush());
            (writes, wake, exit)
        };
        write_all(stream, shared, writes).await?;
        if exit {
            return Ok(End::Exit);
        }
        let wake_at = start + wake.unwrap_or(now + Duration::from_millis(100));
        tokio::select! {
            r = stream.read(&mut buf) => {
                let n = r?;
                if n == 0 {
                    return Ok(End::Eof);
                }
                let writes = {
                    let mut s = lock(shared);
                    s.bytes_in += n as u64;
                    let mut bytes = buf[..n].to_vec();
                    s.faults.incoming(&mut bytes);
                    let device_baud = s.device.baud();
                    if device_baud.is_some() && client_baud().is_some() && device_baud != client_baud() {
                        // At the wrong rate the bytes are noise to the device.
                        s.garbled_in += bytes.len() as u64;
                        Vec::new()
                    } else {
                        let out = s.device.receive(&bytes, start.elapsed());
                        prepare(&mut s, out, client_baud())
                    }
                };
                write_all(stream, shared, writes).await?;
            }
            _ = tokio::time::sleep_until(wake_at) => {}
        }
    }
}

/// Turns the device's writes into what goes on the line, faults applied.
fn prepare<D: Device>(s: &mut Shared<D>, out: Vec<Outgoing>, client: Option<u32>) -> Vec<Vec<u8>> {
    let mismatch = matches!((s.device.baud(), client), (Some(d), Some(c)) if d != c);
    let mut writes = Vec::new();
    for o in out {
        if o.is_sip && s.faults.drop_sip() {
            continue;
        }
        let bytes = if mismatch {
            s.faults.garble(o.bytes.len())
        } else {
            o.bytes
        };
        writes.extend(s.faults.outgoing(&bytes));
    }
    writes
}

async fn write_all<D, S: AsyncWrite + Unpin>(
    stream: &mut S,
    shared: &Mutex<Shared<D>>,
    writes: Vec<Vec<u8>>,
) -> std::io::Result<()> {
    let pieces = writes.len();
    for w in writes {
        // A line nobody reads fills up; a real robot's bytes are lost then too.
        match tokio::time::timeout(Duration::from_millis(200), stream.write_all(&w)).await {
            Ok(r) => r?,
            Err(_) => continue,
        }
        lock(shared).bytes_out += w.len() as u64;
        if pieces > 1 {
            // Let the pieces arrive as separate reads.
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    }
    stream.flush().await
}

fn new_shared<D>(device: D, seed: u64) -> Arc<Mutex<Shared<D>>> {
    Arc::new(Mutex::new(Shared {
        device,
        faults: FaultInjector::new(seed),
        garbled_in: 0,
        bytes_in: 0,
        bytes_out: 0,
    }))
}

/// Runs `device` on a new pseudo-terminal; clients open [`SimHandle::address`].
pub fn spawn_pty<D: Device>(device: D, seed: u64) -> std::io::Result<SimHandle<D>> {
    let mut pty = PtyMaster::open()?;
    // The pseudo-terminal keeps the rate the client set; the device compares
    // it with its own, as a real line would garble bytes at the wrong rate.
    let probe = pty.baud_probe()?;
    let address = pty.path().display().to_string();
    let shared = new_shared(device, seed);
    let start = Instant::now();
    let task = {
        let shared = shared.clone();
        tokio::spawn(async move {
            loop {
                let rate = || probe.client_baud();
                match serve(&mut pty, &shared, start, &rate).await {
                    // A pseudo-terminal's master sees no end of a client; an
                    // exit asked by the client just starts over.
                    Ok(_) => continue,
                    Err(e) => {
                        tracing::warn!("simulator pty: {e}");
                        break;
                    }
                }
            }
        })
    };
    Ok(SimHandle {
        shared,
        start,
        task,
        address,
    })
}

/// Runs `device` on a TCP port (`bind` as `127.0.0.1:0` for a free one), one
/// client at a time like a serial line; the device keeps its state between
/// clients, as a robot does when a cable is pulled and plugged in again.
pub async fn spawn_tcp<D: Device>(
    device: D,
    bind: &str,
    seed: u64,
) -> std::io::Result<SimHandle<D>> {
    let listener = TcpListener::bind(bind).await?;
    let address = format!("tcp://{}", listener.local_addr()?);
    let shared = new_shared(device, seed);
    let start = Instant::now();
    let task = {
        let shared = shared.clone();
        tokio::spawn(async move {
            let no_rate = || None;
            loop {
                let accepted = tokio::select! {
                    a = listener.accept() => a,
                    _ = tokio::time::sleep(Duration::from_millis(50)) => {
                        // No client: the robot lives on (and its watchdog with it);
                        // what it sends goes nowhere.
                        let _ = lock(&shared).device.poll(start.elapsed());
                        continue;
                    }
                };
                let Ok((mut stream, _)) = accepted else {
                    continue;
                };
                let _ = stream.set_nodelay(true);
                match serve(&mut stream, &shared, start, &no_rate).await {
                    Ok(End::Eof | End::Exit) => {}
                    Err(e) => tracing::debug!("simulator tcp client: {e}"),
                }
            }
        })
    };
    Ok(SimHandle {
        shared,
        start,
        task,
        address,
    })
}
