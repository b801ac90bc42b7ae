//! A live server of the [Foxglove WebSocket protocol] (subprotocol
//! `foxglove.websocket.v1`), so that Foxglove can watch a navigation as it
//! happens.
//!
//! The navigation loop calls [`LiveServer::publish`] (or writes to it as a
//! [`Sink`]); that never waits on the network. Every client has a bounded
//! queue of its own, drained by its own writer task: when a client reads more
//! slowly than messages come (or not at all), its queue drops its oldest
//! messages and counts them in [`LiveServer::dropped`], and neither the
//! publisher nor the other clients notice.
//!
//! What the server does:
//!
//! - On connection it sends `serverInfo` (no capabilities) and an `advertise`
//!   of every channel published so far. A channel published for the first time
//!   later is advertised to every connected client then.
//! - It takes `subscribe` and `unsubscribe` from its clients. Anything else
//!   (other operations, malformed JSON, binary frames, unknown channel or
//!   subscription ids) is answered with a warning `status` and otherwise
//!   ignored.
//! - A message goes, as a binary *Message Data* frame (opcode `0x01`, the
//!   subscription id as a little-endian `u32`, the message time in
//!   nanoseconds as a little-endian `u64`, then the JSON payload), to every
//!   client subscribed to its channel.
//!
//! Channels are told apart by value (topic and schema): two `Arc`s of equal
//! channels are one channel, with one id.
//!
//! [Foxglove WebSocket protocol]: https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md

use std::collections::{HashMap, VecDeque};
use std::fmt;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Notify};
use tokio::task::{JoinHandle, JoinSet};
use tokio_tungstenite::tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tokio_tungstenite::tungstenite::http::{header, HeaderValue, StatusCode};
use tokio_tungstenite::tungstenite::protocol::WebSocketConfig;
use tokio_tungstenite::tungstenite::Message as WsMessage;
use tokio_tungstenite::WebSocketStream;

use crate::schema::Schema;
use crate::{Channel, LogError, Message, Sink};

/// The WebSocket subprotocol of the Foxglove WebSocket protocol, v1.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The opcode of a binary *Message Data* frame (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;

/// The level of a `status` message: a warning.
const STATUS_WARNING: u8 = 1;

/// Status messages queued for one client at most (more are dropped: a client
/// that sends garbage and never reads must not grow memory).
const MAX_QUEUED_STATUS: usize = 32;

/// `Arc`s of already known channels remembered by address, at most (beyond,
/// channels are looked up by value).
const MAX_CHANNEL_ALIASES: usize = 1024;

/// How long a client has to finish its WebSocket handshake.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);

/// How long a closing connection is given to send what was queued for it
/// and its close frame.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(1);

/// The largest message a client may send (its ops are small JSON).
const MAX_CLIENT_MESSAGE: usize = 1 << 20;

/// How a [`LiveServer`] serves.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveConfig {
    /// Messages queued per client at most; when a client's queue is full, its
    /// oldest message is dropped (and counted). Default 256; 0 counts as 1.
    pub queue: usize,
    /// The server's name, sent to clients in `serverInfo`. Default
    /// `cataglyph`.
    pub name: String,
}

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            queue: 256,
            name: "cataglyph".to_owned(),
        }
    }
}

/// A Foxglove WebSocket server, serving on the tokio runtime it was bound on.
///
/// Cheap to clone: the clones are handles of one server. The server stops
/// (no more connections, its clients closed) on [`close`](Self::close),
/// [`shutdown`](Self::shutdown), or when its last handle is dropped.
#[derive(Clone)]
pub struct LiveServer {
    handle: Arc<Handle>,
}

/// The handles' common part: closes the server when the last is dropped.
struct Handle {
    shared: Arc<Shared>,
}

impl Drop for Handle {
    fn drop(&mut self) {
        self.shared.close();
    }
}

impl LiveServer {
    /// Binds `addr` (e.g. `127.0.0.1:8765`; port 0 picks a free one) and
    /// serves on the current tokio runtime (in tasks of its own).
    ///
    /// # Errors
    ///
    /// [`LogError::Listen`] when `addr` cannot be bound.
    ///
    /// # Panics
    ///
    /// Outside a tokio runtime.
    pub async fn bind(addr: &str, config: LiveConfig) -> Result<LiveServer, LogError> {
        let listen_error = |source| LogError::Listen {
            addr: addr.to_owned(),
            source,
        };
        let listener = TcpListener::bind(addr).await.map_err(listen_error)?;
        let local_addr = listener.local_addr().map_err(listen_error)?;
        let (stop, _) = watch::channel(false);
        let shared = Arc::new(Shared {
            queue: config.queue.max(1),
            name: config.name,
            session_id: session_id(),
            local_addr,
            state: Mutex::new(State::default()),
            channel_count: AtomicU32::new(0),
            dropped: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            stop,
            accept_task: Mutex::new(None),
        });
        let task = tokio::spawn(accept_loop(Arc::clone(&shared), listener));
        *lock(&shared.accept_task) = Some(task);
        tracing::info!(%local_addr, "Foxglove WebSocket server listening");
        Ok(LiveServer {
            handle: Arc::new(Handle { shared }),
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.handle.shared.local_addr
    }

    /// Queues `message` for every client subscribed to its channel, and
    /// advertises the channel to every client first if it is new. Never
    /// waits on the network and needs no runtime: callable from any thread.
    /// A client whose queue is full loses its oldest queued message (counted
    /// in [`dropped`](Self::dropped)).
    pub fn publish(&self, message: &Message) {
        self.handle.shared.publish(message);
    }

    /// Clients connected now (past their handshake).
    pub fn clients(&self) -> usize {
        lock(&self.handle.shared.state).clients.len()
    }

    /// Subscriptions of all connected clients, in all.
    pub fn subscriptions(&self) -> usize {
        lock(&self.handle.shared.state)
            .clients
            .iter()
            .map(|client| client.queue().subscription_by_channel.len())
            .sum()
    }

    /// Channels known (published at least once), each advertised to clients.
    pub fn channels(&self) -> usize {
        self.handle.shared.channel_count.load(Ordering::Acquire) as usize
    }

    /// Messages dropped from the queues of clients too slow to take them, in
    /// all.
    pub fn dropped(&self) -> u64 {
        self.handle.shared.dropped.load(Ordering::Relaxed)
    }

    /// Messages handed to clients' connections (written to their sockets or
    /// buffered for them), in all.
    pub fn sent(&self) -> u64 {
        self.handle.shared.sent.load(Ordering::Relaxed)
    }

    /// Stops accepting connections and closes every client (without waiting
    /// for them to go): each is still sent what was published before, within
    /// about a second, then its close frame. Publishing afterwards does
    /// nothing. Needs no runtime.
    pub fn close(&self) {
        self.handle.shared.close();
    }

    /// [`close`](Self::close)s the server and waits until its listener is
    /// closed and its clients are gone (each is given about a second to take
    /// what was published before and its close frame).
    pub async fn shutdown(self) {
        self.handle.shared.close();
        let task = lock(&self.handle.shared.accept_task).take();
        if let Some(task) = task {
            // A task that panicked or was cancelled is gone all the same.
            let _ = task.await;
        }
    }
}

impl fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LiveServer")
            .field("local_addr", &self.local_addr())
            .field("clients", &self.clients())
            .field("channels", &self.channels())
            .field("sent", &self.sent())
            .field("dropped", &self.dropped())
            .finish()
    }
}

impl Sink for LiveServer {
    /// [`publish`](LiveServer::publish)es `message`; never fails.
    fn write(&mut self, message: &Message) -> Result<(), LogError> {
        self.publish(message);
        Ok(())
    }
}

/// The state every task of a server shares.
struct Shared {
    queue: usize,
    name: String,
    session_id: String,
    local_addr: SocketAddr,
    state: Mutex<State>,
    /// Channels known; their ids are `1..=channel_count`.
    channel_count: AtomicU32,
    dropped: AtomicU64,
    sent: AtomicU64,
    /// `true` once the server is closed.
    stop: watch::Sender<bool>,
    accept_task: Mutex<Option<JoinHandle<()>>>,
}

/// The channels and clients of a server.
#[derive(Default)]
struct State {
    closed: bool,
    /// The channels, channel `id` at `id - 1`, with the JSON of their
    /// advertisement.
    channels: Vec<(Arc<Channel>, Value)>,
    /// Channel ids by `Arc` address; every `Arc` here is kept alive in
    /// `channels` or `aliases`, so an address is never reused.
    by_address: HashMap<usize, u32>,
    by_value: HashMap<Arc<Channel>, u32>,
    aliases: Vec<Arc<Channel>>,
    clients: Vec<Arc<Client>>,
    next_client: u64,
}

impl Shared {
    fn publish(&self, message: &Message) {
        let mut state = lock(&self.state);
        if state.closed {
            return;
        }
        let channel_id = self.channel_id(&mut state, &message.channel);
        for client in &state.clients {
            let mut queue = client.queue();
            let Some(&subscription) = queue.subscription_by_channel.get(&channel_id) else {
                continue;
            };
            if queue.data.len() >= self.queue {
                queue.data.pop_front();
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
            queue.data.push_back(Outgoing {
                subscription,
                time: message.time,
                data: Arc::clone(&message.data),
            });
            drop(queue);
            client.wake.notify_one();
        }
    }

    /// The id of `channel`, advertised to every client if it is new.
    fn channel_id(&self, state: &mut State, channel: &Arc<Channel>) -> u32 {
        let address = Arc::as_ptr(channel) as usize;
        if let Some(&id) = state.by_address.get(&address) {
            return id;
        }
        if let Some(&id) = state.by_value.get(&**channel) {
            if state.aliases.len() < MAX_CHANNEL_ALIASES {
                state.aliases.push(Arc::clone(channel));
                state.by_address.insert(address, id);
            }
            return id;
        }
        // Ids start at 1; u32 channels are more than any run has.
        let id = u32::try_from(state.channels.len() + 1).unwrap_or(u32::MAX);
        let info = channel_json(id, channel);
        let advertise = advertise_json(std::slice::from_ref(&info));
        state.channels.push((Arc::clone(channel), info));
        state.by_address.insert(address, id);
        state.by_value.insert(Arc::clone(channel), id);
        // Known before it is advertised: a client's subscription (checked
        // against the count, without the state's lock) may come back before
        // this thread runs on, and must find the channel.
        self.channel_count.store(id, Ordering::Release);
        for client in &state.clients {
            client.push_control(advertise.clone());
        }
        tracing::debug!(topic = %channel.topic, id, "new live channel");
        id
    }

    fn channel_exists(&self, id: u32) -> bool {
        id >= 1 && id <= self.channel_count.load(Ordering::Acquire)
    }

    /// Adds `client`, its `serverInfo` and `advertise` queued first; `false`
    /// when the server is closed.
    fn register(&self, client: &Arc<Client>) -> bool {
        let mut state = lock(&self.state);
        if state.closed {
            return false;
        }
        client.push_control(server_info_json(&self.name, &self.session_id));
        let channels: Vec<Value> = state
            .channels
            .iter()
            .map(|(_, info)| info.clone())
            .collect();
        client.push_control(advertise_json(&channels));
        state.clients.push(Arc::clone(client));
        true
    }

    fn unregister(&self, id: u64) {
        lock(&self.state).clients.retain(|client| client.id != id);
    }

    fn next_client_id(&self) -> u64 {
        let mut state = lock(&self.state);
        state.next_client += 1;
        state.next_client
    }

    fn close(&self) {
        let clients = {
            let mut state = lock(&self.state);
            if state.closed {
                return;
            }
            state.closed = true;
            std::mem::take(&mut state.clients)
        };
        self.stop.send_replace(true);
        for client in clients {
            client.stop();
        }
        tracing::info!(local_addr = %self.local_addr, "Foxglove WebSocket server closed");
    }
}

/// A message queued for a client.
struct Outgoing {
    subscription: u32,
    time: u64,
    data: Arc<[u8]>,
}

/// One connected client.
struct Client {
    id: u64,
    peer: SocketAddr,
    queue: Mutex<ClientQueue>,
    /// Wakes the writer task: something was queued (or it should stop).
    wake: Notify,
    /// `true` once the client is to be closed.
    stop: watch::Sender<bool>,
}

/// What a client's writer task sends, and the client's subscriptions.
#[derive(Default)]
struct ClientQueue {
    /// JSON messages (`serverInfo`, `advertise`, `status`), sent first.
    control: VecDeque<String>,
    /// Statuses in `control`.
    statuses: usize,
    /// Messages, at most `Shared::queue`.
    data: VecDeque<Outgoing>,
    subscription_by_channel: HashMap<u32, u32>,
    channel_by_subscription: HashMap<u32, u32>,
}

/// The next frame a writer task sends.
enum Next {
    Control(String),
    Data(Outgoing),
}

impl Next {
    /// The WebSocket frame, and whether it is a message's data.
    fn frame(self) -> (WsMessage, bool) {
        match self {
            Next::Control(text) => (WsMessage::text(text), false),
            Next::Data(message) => (
                WsMessage::binary(encode_message_data(
                    message.subscription,
                    message.time,
                    &message.data,
                )),
                true,
            ),
        }
    }
}

impl Client {
    fn new(id: u64, peer: SocketAddr) -> Self {
        Self {
            id,
            peer,
            queue: Mutex::new(ClientQueue::default()),
            wake: Notify::new(),
            stop: watch::channel(false).0,
        }
    }

    fn queue(&self) -> MutexGuard<'_, ClientQueue> {
        lock(&self.queue)
    }

    fn push_control(&self, text: String) {
        self.queue().control.push_back(text);
        self.wake.notify_one();
    }

    fn push_status(&self, message: &str) {
        tracing::debug!(peer = %self.peer, message, "live client warned");
        let mut queue = self.queue();
        if queue.statuses >= MAX_QUEUED_STATUS {
            return;
        }
        queue.statuses += 1;
        queue
            .control
            .push_back(status_json(STATUS_WARNING, message));
        drop(queue);
        self.wake.notify_one();
    }

    fn pop(&self) -> Option<Next> {
        let mut queue = self.queue();
        if let Some(text) = queue.control.pop_front() {
            if text.starts_with(STATUS_PREFIX) {
                queue.statuses = queue.statuses.saturating_sub(1);
            }
            return Some(Next::Control(text));
        }
        queue.data.pop_front().map(Next::Data)
    }

    fn stop(&self) {
        self.stop.send_replace(true);
        self.wake.notify_one();
    }

    /// Applies a client's text frame, queueing warnings for what it cannot.
    fn apply(&self, shared: &Shared, text: &str) {
        match parse_client_op(text) {
            ClientOp::Subscribe(subscriptions) => {
                for Subscription { id, channel_id } in subscriptions {
                    let refused = {
                        let mut queue = self.queue();
                        if !shared.channel_exists(channel_id) {
                            Some(format!("unknown channel id {channel_id}"))
                        } else if queue.channel_by_subscription.contains_key(&id) {
                            Some(format!("subscription id {id} is already in use"))
                        } else if queue.subscription_by_channel.contains_key(&channel_id) {
                            Some(format!("channel {channel_id} is already subscribed"))
                        } else {
                            queue.channel_by_subscription.insert(id, channel_id);
                            queue.subscription_by_channel.insert(channel_id, id);
                            None
                        }
                    };
                    if let Some(message) = refused {
                        self.push_status(&format!("cannot subscribe: {message}"));
                    }
                }
            }
            ClientOp::Unsubscribe(ids) => {
                for id in ids {
                    let found = {
                        let mut queue = self.queue();
                        match queue.channel_by_subscription.remove(&id) {
                            Some(channel_id) => {
                                queue.subscription_by_channel.remove(&channel_id);
                                queue.data.retain(|message| message.subscription != id);
                                true
                            }
                            None => false,
                        }
                    };
                    if !found {
                        self.push_status(&format!(
                            "cannot unsubscribe: unknown subscription id {id}"
                        ));
                    }
                }
            }
            ClientOp::Unsupported(op) => {
                self.push_status(&format!("unsupported operation {op:?}"));
            }
            ClientOp::Invalid(why) => {
                self.push_status(&format!("invalid message: {why}"));
            }
        }
    }
}

/// One subscription a client asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Subscription {
    /// The client's id of the subscription.
    pub(crate) id: u32,
    /// The channel.
    pub(crate) channel_id: u32,
}

/// A client's text frame, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum ClientOp {
    /// `subscribe`.
    Subscribe(Vec<Subscription>),
    /// `unsubscribe`, with the subscription ids.
    Unsubscribe(Vec<u32>),
    /// A well-formed operation this server does not support.
    Unsupported(String),
    /// Not an operation: why.
    Invalid(String),
}

/// Parses a client's text frame.
pub(crate) fn parse_client_op(text: &str) -> ClientOp {
    #[derive(serde::Deserialize)]
    #[serde(rename_all = "camelCase")]
    struct SubscriptionJson {
        id: u32,
        channel_id: u32,
    }
    #[derive(serde::Deserialize)]
    struct SubscribeJson {
        subscriptions: Vec<SubscriptionJson>,
    }
    #[derive(serde::Deserialize)]
    #[serde(rename_all = "camelCase")]
    struct UnsubscribeJson {
        subscription_ids: Vec<u32>,
    }

    let value: Value = match serde_json::from_str(text) {
        Ok(value) => value,
        Err(error) => return ClientOp::Invalid(format!("not JSON ({error})")),
    };
    let Some(op) = value.get("op").and_then(Value::as_str).map(str::to_owned) else {
        return ClientOp::Invalid("not a JSON object with a string \"op\"".to_owned());
    };
    match op.as_str() {
        "subscribe" => match serde_json::from_value::<SubscribeJson>(value) {
            Ok(subscribe) => ClientOp::Subscribe(
                subscribe
                    .subscriptions
                    .into_iter()
                    .map(|s| Subscription {
                        id: s.id,
                        channel_id: s.channel_id,
                    })
                    .collect(),
            ),
            Err(error) => ClientOp::Invalid(format!("bad subscribe ({error})")),
        },
        "unsubscribe" => match serde_json::from_value::<UnsubscribeJson>(value) {
            Ok(unsubscribe) => ClientOp::Unsubscribe(unsubscribe.subscription_ids),
            Err(error) => ClientOp::Invalid(format!("bad unsubscribe ({error})")),
        },
        _ => ClientOp::Unsupported(op),
    }
}

/// A binary *Message Data* frame: opcode `0x01`, the subscription id (`u32`
/// little-endian), the time in nanoseconds (`u64` little-endian), the
/// payload.
pub(crate) fn encode_message_data(subscription: u32, time: u64, payload: &[u8]) -> Vec<u8> {
    let mut frame = Vec::with_capacity(1 + 4 + 8 + payload.len());
    frame.push(OP_MESSAGE_DATA);
    frame.extend_from_slice(&subscription.to_le_bytes());
    frame.extend_from_slice(&time.to_le_bytes());
    frame.extend_from_slice(payload);
    frame
}

/// The start of every `status` message's JSON (see [`status_json`]).
const STATUS_PREFIX: &str = r#"{"op":"status""#;

fn status_json(level: u8, message: &str) -> String {
    // serde_json writes an object's keys in sorted order unless told to
    // preserve them, so the text is written by hand around the escaped
    // message.
    let message = Value::String(message.to_owned());
    format!(r#"{STATUS_PREFIX},"level":{level},"message":{message}}}"#)
}

fn server_info_json(name: &str, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {},
        "sessionId": session_id,
    })
    .to_string()
}

fn channel_json(id: u32, channel: &Channel) -> Value {
    let Schema { name, json } = channel.schema;
    json!({
        "id": id,
        "topic": channel.topic,
        "encoding": Channel::MESSAGE_ENCODING,
        "schemaName": name,
        "schema": json,
        "schemaEncoding": Schema::ENCODING,
    })
}

fn advertise_json(channels: &[Value]) -> String {
    json!({ "op": "advertise", "channels": channels }).to_string()
}

/// A session id: when the server started, in nanoseconds since the Unix
/// epoch, and the process.
fn session_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!("{nanos}-{}", std::process::id())
}

/// Locks `mutex`, whether or not a thread panicked holding it (every state
/// here stays consistent between statements).
fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Resolves once `stop` is `true` (or its sender is gone).
async fn stopped(stop: &mut watch::Receiver<bool>) {
    let _ = stop.wait_for(|stop| *stop).await;
}

async fn accept_loop(shared: Arc<Shared>, listener: TcpListener) {
    let mut stop = shared.stop.subscribe();
    let mut connections = JoinSet::new();
    loop {
        tokio::select! {
            () = stopped(&mut stop) => break,
            accepted = listener.accept() => match accepted {
                Ok((stream, peer)) => {
                    connections.spawn(serve(Arc::clone(&shared), stream, peer));
                }
                Err(error) => {
                    // E.g. out of file descriptors: wait a little, go on.
                    tracing::warn!(%error, "live server cannot accept a connection");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
        }
    }
    drop(listener);
    while connections.join_next().await.is_some() {}
}

/// Picks the Foxglove subprotocol, or refuses a client that does not offer it.
#[allow(clippy::result_large_err)] // The signature tungstenite asks for.
fn choose_subprotocol(
    request: &Request,
    mut response: Response,
) -> Result<Response, ErrorResponse> {
    let offered = request
        .headers()
        .get_all(header::SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .filter_map(|value| value.to_str().ok())
        .flat_map(|value| value.split(','))
        .any(|protocol| protocol.trim() == SUBPROTOCOL);
    if offered {
        response.headers_mut().insert(
            header::SEC_WEBSOCKET_PROTOCOL,
            HeaderValue::from_static(SUBPROTOCOL),
        );
        Ok(response)
    } else {
        let mut refusal = ErrorResponse::new(Some(format!(
            "this server speaks the WebSocket subprotocol {SUBPROTOCOL} only"
        )));
        *refusal.status_mut() = StatusCode::BAD_REQUEST;
        Err(refusal)
    }
}

/// Serves one connection, from its handshake to its end.
async fn serve(shared: Arc<Shared>, stream: TcpStream, peer: SocketAddr) {
    // Frames are small and latency matters more than packets.
    let _ = stream.set_nodelay(true);
    let mut config = WebSocketConfig::default();
    config.max_message_size = Some(MAX_CLIENT_MESSAGE);
    config.max_frame_size = Some(MAX_CLIENT_MESSAGE);
    let handshake =
        tokio_tungstenite::accept_hdr_async_with_config(stream, choose_subprotocol, Some(config));
    let mut server_stop = shared.stop.subscribe();
    let ws = tokio::select! {
        () = stopped(&mut server_stop) => return,
        result = tokio::time::timeout(HANDSHAKE_TIMEOUT, handshake) => match result {
            Ok(Ok(ws)) => ws,
            Ok(Err(error)) => {
                tracing::debug!(%peer, %error, "live client's handshake failed");
                return;
            }
            Err(_) => {
                tracing::debug!(%peer, "live client's handshake timed out");
                return;
            }
        },
    };
    let client = Arc::new(Client::new(shared.next_client_id(), peer));
    if !shared.register(&client) {
        return;
    }
    tracing::debug!(%peer, "live client connected");
    let (sink, stream) = ws.split();
    let writer = tokio::spawn(write_loop(Arc::clone(&shared), Arc::clone(&client), sink));
    read_loop(&shared, &client, stream).await;
    client.stop();
    let _ = writer.await;
    shared.unregister(client.id);
    tracing::debug!(%peer, "live client gone");
}

type WsSink = SplitSink<WebSocketStream<TcpStream>, WsMessage>;
type WsSource = SplitStream<WebSocketStream<TcpStream>>;

/// Takes a client's frames until it goes or is stopped.
async fn read_loop(shared: &Shared, client: &Client, mut source: WsSource) {
    let mut stop = client.stop.subscribe();
    loop {
        let frame = tokio::select! {
            () = stopped(&mut stop) => return,
            frame = source.next() => frame,
        };
        match frame {
            Some(Ok(WsMessage::Text(text))) => client.apply(shared, text.as_str()),
            Some(Ok(WsMessage::Binary(_))) => client.push_status(
                "binary client messages are not supported (the server has no clientPublish capability)",
            ),
            // tungstenite answers pings itself.
            Some(Ok(WsMessage::Ping(_) | WsMessage::Pong(_) | WsMessage::Frame(_))) => {}
            Some(Ok(WsMessage::Close(_))) | None => return,
            Some(Err(error)) => {
                tracing::debug!(peer = %client.peer, %error, "live client's connection failed");
                return;
            }
        }
    }
}

/// Sends a client what is queued for it until it goes or is stopped, then
/// stops it (so that its reader ends too). Stopped, it still sends what was
/// queued before (a viewer sees the end of the run), then its close frame,
/// within [`CLOSE_TIMEOUT`].
async fn write_loop(shared: Arc<Shared>, client: Arc<Client>, mut sink: WsSink) {
    let mut stop = client.stop.subscribe();
    let ended = write_frames(&shared, &client, &mut sink, &mut stop).await;
    client.stop();
    if ended == Ended::Stopped {
        let _ = tokio::time::timeout(CLOSE_TIMEOUT, async {
            while let Some(next) = client.pop() {
                let (frame, is_data) = next.frame();
                if sink.feed(frame).await.is_err() {
                    return;
                }
                if is_data {
                    shared.sent.fetch_add(1, Ordering::Relaxed);
                }
            }
            let _ = sink.close().await;
        })
        .await;
    }
}

#[derive(Debug, PartialEq, Eq)]
enum Ended {
    Stopped,
    Failed,
}

async fn write_frames(
    shared: &Shared,
    client: &Client,
    sink: &mut WsSink,
    stop: &mut watch::Receiver<bool>,
) -> Ended {
    loop {
        if *stop.borrow() {
            return Ended::Stopped;
        }
        let Some(next) = client.pop() else {
            // Nothing queued: push out what is buffered, then wait.
            let flushed = tokio::select! {
                () = stopped(stop) => return Ended::Stopped,
                flushed = sink.flush() => flushed,
            };
            if flushed.is_err() {
                return Ended::Failed;
            }
            tokio::select! {
                () = stopped(stop) => return Ended::Stopped,
                () = client.wake.notified() => {}
            }
            continue;
        };
        let (frame, is_data) = next.frame();
        // `feed` waits while the socket takes nothing (a client that does
        // not read): meanwhile its queue drops its oldest messages.
        let fed = tokio::select! {
            () = stopped(stop) => return Ended::Stopped,
            fed = sink.feed(frame) => fed,
        };
        if let Err(error) = fed {
            tracing::debug!(peer = %client.peer, %error, "cannot write to a live client");
            return Ended::Failed;
        }
        if is_data {
            shared.sent.fetch_add(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_data_frame_layout() {
        let frame = encode_message_data(0x0403_0201, 0x0c0b_0a09_0807_0605, b"{}");
        assert_eq!(
            frame,
            [1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, b'{', b'}'],
            "opcode, u32 LE subscription, u64 LE time, payload"
        );
        assert_eq!(encode_message_data(7, 0, b"").len(), 13);
    }

    #[test]
    fn parses_subscribe_and_unsubscribe() {
        assert_eq!(
            parse_client_op(
                r#"{"op":"subscribe","subscriptions":[{"id":0,"channelId":3},{"id":1,"channelId":5}]}"#
            ),
            ClientOp::Subscribe(vec![
                Subscription {
                    id: 0,
                    channel_id: 3
                },
                Subscription {
                    id: 1,
                    channel_id: 5
                },
            ])
        );
        assert_eq!(
            parse_client_op(r#"{"subscriptionIds":[0,1],"op":"unsubscribe"}"#),
            ClientOp::Unsubscribe(vec![0, 1])
        );
    }

    #[test]
    fn tells_unsupported_from_invalid() {
        assert_eq!(
            parse_client_op(r#"{"op":"getParameters","parameterNames":[]}"#),
            ClientOp::Unsupported("getParameters".to_owned())
        );
        for text in [
            "garbage",
            "",
            "[1,2]",
            r#"{"op":7}"#,
            r#"{"nop":"subscribe"}"#,
            r#"{"op":"subscribe"}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":1}]}"#,
            r#"{"op":"unsubscribe","subscriptionIds":"all"}"#,
        ] {
            assert!(
                matches!(parse_client_op(text), ClientOp::Invalid(_)),
                "{text:?} is not a valid op"
            );
        }
    }

    #[test]
    fn server_json_messages() {
        let status: Value = serde_json::from_str(&status_json(1, "bad \"quote\"\n")).unwrap();
        assert_eq!(
            status,
            json!({"op": "status", "level": 1, "message": "bad \"quote\"\n"})
        );
        assert!(status_json(1, "x").starts_with(STATUS_PREFIX));

        let info: Value = serde_json::from_str(&server_info_json("robot", "s1")).unwrap();
        assert_eq!(
            info,
            json!({"op": "serverInfo", "name": "robot", "capabilities": [],
                   "supportedEncodings": [], "metadata": {}, "sessionId": "s1"})
        );

        let schema = Schema {
            name: "foxglove.Log",
            json: r#"{"type":"object"}"#,
        };
        let channel = Channel::new("/log", schema);
        let advertise: Value =
            serde_json::from_str(&advertise_json(&[channel_json(3, &channel)])).unwrap();
        assert_eq!(
            advertise,
            json!({"op": "advertise", "channels": [{
                "id": 3, "topic": "/log", "encoding": "json",
                "schemaName": "foxglove.Log", "schema": r#"{"type":"object"}"#,
                "schemaEncoding": "jsonschema",
            }]})
        );
    }
}
