//! The live Foxglove WebSocket server, driven by a tokio-tungstenite client.

use std::sync::Arc;
use std::time::Duration;

use cataglyph_log::live::{LiveConfig, LiveServer, SUBPROTOCOL};
use cataglyph_log::schema::Schema;
use cataglyph_log::{Channel, Message, Sink};
use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::Message as WsMessage;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

type Ws = WebSocketStream<MaybeTlsStream<TcpStream>>;

/// How long anything may take before a test fails (a guard, not a pace).
const GUARD: Duration = Duration::from_secs(10);

const POSE: Schema = Schema {
    name: "test.Pose",
    json: r#"{"type":"object","properties":{"x":{"type":"number"}}}"#,
};
const LOG: Schema = Schema {
    name: "test.Log",
    json: r#"{"type":"object","properties":{"text":{"type":"string"}}}"#,
};

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

fn message(channel: &Arc<Channel>, time: u64, data: String) -> Message {
    Message {
        channel: Arc::clone(channel),
        time,
        data: Arc::from(data.into_bytes()),
    }
}

async fn server(queue: usize) -> LiveServer {
    LiveServer::bind(
        "127.0.0.1:0",
        LiveConfig {
            queue,
            ..LiveConfig::default()
        },
    )
    .await
    .expect("bind a free port")
}

async fn connect(server: &LiveServer) -> Ws {
    let mut request = format!("ws://{}/", server.local_addr())
        .into_client_request()
        .unwrap();
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    let (ws, response) = tokio::time::timeout(GUARD, tokio_tungstenite::connect_async(request))
        .await
        .expect("handshake in time")
        .expect("handshake");
    assert_eq!(
        response.headers().get("Sec-WebSocket-Protocol").unwrap(),
        SUBPROTOCOL
    );
    ws
}

/// The next text or binary frame.
async fn next(ws: &mut Ws) -> WsMessage {
    loop {
        let frame = tokio::time::timeout(GUARD, ws.next())
            .await
            .expect("a frame in time")
            .expect("the connection open")
            .expect("a frame");
        match frame {
            WsMessage::Text(_) | WsMessage::Binary(_) => return frame,
            WsMessage::Ping(_) | WsMessage::Pong(_) | WsMessage::Frame(_) => {}
            WsMessage::Close(close) => panic!("closed by the server: {close:?}"),
        }
    }
}

async fn next_json(ws: &mut Ws) -> Value {
    match next(ws).await {
        WsMessage::Text(text) => serde_json::from_str(text.as_str()).expect("JSON"),
        other => panic!("expected a text frame, got {other:?}"),
    }
}

/// The next binary frame as (subscription, time, payload), skipping
/// `status` messages (and failing on any other JSON).
async fn next_data(ws: &mut Ws) -> (u32, u64, Vec<u8>) {
    loop {
        match next(ws).await {
            WsMessage::Binary(bytes) => return parse_data(&bytes),
            WsMessage::Text(text) => {
                let value: Value = serde_json::from_str(text.as_str()).unwrap();
                assert_eq!(value["op"], "status", "unexpected {value}");
            }
            _ => unreachable!(),
        }
    }
}

fn parse_data(bytes: &[u8]) -> (u32, u64, Vec<u8>) {
    assert!(
        bytes.len() >= 13,
        "a message data frame has 13 header bytes"
    );
    assert_eq!(bytes[0], 0x01, "message data opcode");
    let subscription = u32::from_le_bytes(bytes[1..5].try_into().unwrap());
    let time = u64::from_le_bytes(bytes[5..13].try_into().unwrap());
    (subscription, time, bytes[13..].to_vec())
}

async fn send(ws: &mut Ws, value: Value) {
    ws.send(WsMessage::text(value.to_string())).await.unwrap();
}

/// Reads serverInfo and the first advertise; the advertised channels by
/// topic, as (id, channel JSON).
async fn handshake(ws: &mut Ws) -> Vec<(String, u64, Value)> {
    let info = next_json(ws).await;
    assert_eq!(info["op"], "serverInfo");
    assert_eq!(info["name"], "cataglyph");
    assert_eq!(info["capabilities"], json!([]));
    assert!(info["sessionId"].is_string());
    let advertise = next_json(ws).await;
    assert_eq!(advertise["op"], "advertise", "{advertise}");
    channels_of(&advertise)
}

fn channels_of(advertise: &Value) -> Vec<(String, u64, Value)> {
    advertise["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_owned(),
                c["id"].as_u64().unwrap(),
                c.clone(),
            )
        })
        .collect()
}

fn id_of(channels: &[(String, u64, Value)], topic: &str) -> u64 {
    channels
        .iter()
        .find(|(t, _, _)| t == topic)
        .unwrap_or_else(|| panic!("{topic} advertised in {channels:?}"))
        .1
}

/// Polls `condition` until it holds (failing after [`GUARD`]).
async fn until(what: &str, condition: impl Fn() -> bool) {
    let deadline = tokio::time::Instant::now() + GUARD;
    while !condition() {
        assert!(tokio::time::Instant::now() < deadline, "waited for {what}");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn subscribed_client_gets_its_channel_only_in_order() {
    let server = server(4096).await;
    let pose = Channel::new("/pose", POSE);
    let log = Channel::new("/log", LOG);
    server.publish(&message(&pose, 1, r#"{"x":0}"#.into()));
    server.publish(&message(&log, 2, r#"{"text":"before"}"#.into()));

    let mut ws = connect(&server).await;
    let channels = handshake(&mut ws).await;
    assert_eq!(channels.len(), 2);
    let (_, pose_id, pose_json) = channels.iter().find(|c| c.0 == "/pose").unwrap();
    assert_eq!(
        *pose_json,
        json!({"id": pose_id, "topic": "/pose", "encoding": "json", "schemaName": "test.Pose",
               "schema": POSE.json, "schemaEncoding": "jsonschema"})
    );
    let log_id = id_of(&channels, "/log");
    assert_ne!(*pose_id, log_id);
    until("the client", || server.clients() == 1).await;

    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": pose_id}]}),
    )
    .await;
    until("the subscription", || server.subscriptions() == 1).await;

    // A seeded interleaving of both channels; the pose ones are expected.
    let mut rng = Rng(0x5eed);
    let mut expected = Vec::new();
    for i in 0..400u64 {
        let time = 1_000 + i * 10 + rng.next() % 10;
        if rng.next() % 2 == 0 {
            let data = format!(r#"{{"x":{}}}"#, rng.next() % 1000);
            expected.push((time, data.clone().into_bytes()));
            server.publish(&message(&pose, time, data));
        } else {
            // A fresh Arc of an equal channel is the same channel.
            let log_again = Channel::new("/log", LOG);
            server.publish(&message(&log_again, time, format!(r#"{{"text":"{i}"}}"#)));
        }
    }
    assert!(expected.len() > 100);
    for (time, data) in &expected {
        let (subscription, got_time, payload) = next_data(&mut ws).await;
        assert_eq!(subscription, 7);
        assert_eq!(got_time, *time);
        assert_eq!(&payload, data);
    }
    assert_eq!(server.channels(), 2, "equal channels share an id");
    until("every message counted sent", || {
        server.sent() == expected.len() as u64
    })
    .await;
    assert_eq!(server.dropped(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn channel_first_published_later_is_advertised() {
    let server = server(256).await;
    let mut ws = connect(&server).await;
    assert!(handshake(&mut ws).await.is_empty());
    until("the client", || server.clients() == 1).await;

    let late = Channel::new("/late", LOG);
    server.publish(&message(&late, 5, r#"{"text":"first"}"#.into()));
    let advertise = next_json(&mut ws).await;
    assert_eq!(advertise["op"], "advertise");
    let channels = channels_of(&advertise);
    assert_eq!(channels.len(), 1);
    assert_eq!(channels[0].2["schemaName"], "test.Log");
    let late_id = id_of(&channels, "/late");

    // Again: no second advertise, and a subscription gets its messages.
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 0, "channelId": late_id}]}),
    )
    .await;
    until("the subscription", || server.subscriptions() == 1).await;
    server.publish(&message(&late, 6, r#"{"text":"second"}"#.into()));
    let (subscription, time, payload) = next_data(&mut ws).await;
    assert_eq!((subscription, time), (0, 6));
    assert_eq!(payload, br#"{"text":"second"}"#);

    // A second client gets it in its first advertise.
    let mut other = connect(&server).await;
    let channels = handshake(&mut other).await;
    assert_eq!(id_of(&channels, "/late"), late_id);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalled_client_neither_slows_the_publisher_nor_other_clients() {
    const MESSAGES: u64 = 20_000;
    let server = server(256).await;
    let channel = Channel::new("/image", POSE);
    server.publish(&message(&channel, 0, r#"{"x":0}"#.into()));

    let mut stalled = connect(&server).await;
    let id = id_of(&handshake(&mut stalled).await, "/image");
    send(
        &mut stalled,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": id}]}),
    )
    .await;
    let mut reader = connect(&server).await;
    handshake(&mut reader).await;
    send(
        &mut reader,
        json!({"op": "subscribe", "subscriptions": [{"id": 2, "channelId": id}]}),
    )
    .await;
    until("both subscriptions", || server.subscriptions() == 2).await;

    // The stalled client never reads again; a plain thread publishes ~200 MB.
    let publisher = {
        let mut sink = server.clone();
        let channel = Arc::clone(&channel);
        std::thread::spawn(move || {
            let mut rng = Rng(42);
            let pad: String = (0..10_000)
                .map(|_| char::from(b'a' + (rng.next() % 26) as u8))
                .collect();
            let mut published = 0u64;
            for time in 1..=MESSAGES {
                let data = format!(r#"{{"x":{time},"pad":"{pad}"}}"#);
                sink.write(&message(&channel, time, data)).unwrap();
                published += 1;
            }
            published
        })
    };

    // The reading client keeps up as it can, and gets the newest message.
    let mut last = 0;
    let mut received = 0u64;
    while last != MESSAGES {
        let (subscription, time, payload) =
            tokio::time::timeout(Duration::from_secs(60), next_data(&mut reader))
                .await
                .expect("the reader is served");
        assert_eq!(subscription, 2);
        assert!(time > last, "in order: {time} after {last}");
        let value: Value = serde_json::from_slice(&payload).unwrap();
        assert_eq!(value["x"], time);
        last = time;
        received += 1;
    }
    let published = tokio::task::spawn_blocking(move || publisher.join().unwrap())
        .await
        .unwrap();
    assert_eq!(published, MESSAGES);
    assert!(received > 0);
    assert!(
        server.dropped() > 0,
        "the stalled client's queue dropped its oldest"
    );
    assert!(server.sent() >= received);

    // The stalled client goes: it is removed; the reader stays.
    drop(stalled);
    until("the stalled client removed", || server.clients() == 1).await;
    server.publish(&message(&channel, MESSAGES + 1, r#"{"x":0}"#.into()));
    let (_, time, _) = next_data(&mut reader).await;
    assert_eq!(time, MESSAGES + 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_client_frames_are_survived() {
    let server = server(256).await;
    let channel = Channel::new("/pose", POSE);
    server.publish(&message(&channel, 1, r#"{"x":1}"#.into()));
    let mut ws = connect(&server).await;
    let id = id_of(&handshake(&mut ws).await, "/pose");

    ws.send(WsMessage::text("garbage {")).await.unwrap();
    send(&mut ws, json!({"op": "fly", "to": "the moon"})).await;
    send(&mut ws, json!({"op": "subscribe", "subscriptions": "all"})).await;
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 999}]}),
    )
    .await;
    send(
        &mut ws,
        json!({"op": "unsubscribe", "subscriptionIds": [42]}),
    )
    .await;
    ws.send(WsMessage::binary(vec![1u8, 2, 3])).await.unwrap();
    ws.send(WsMessage::Ping(vec![9u8].into())).await.unwrap();
    for _ in 0..6 {
        let status = next_json(&mut ws).await;
        assert_eq!(status["op"], "status", "{status}");
        assert_eq!(status["level"], 1);
        assert!(status["message"].is_string());
    }
    assert_eq!(server.clients(), 1);
    assert_eq!(server.subscriptions(), 0);

    // A second subscription of one channel, or a reused id, is refused too.
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": id}, {"id": 2, "channelId": id}]}),
    )
    .await;
    let status = next_json(&mut ws).await;
    assert_eq!(status["op"], "status");
    until("the subscription", || server.subscriptions() == 1).await;
    server.publish(&message(&channel, 2, r#"{"x":2}"#.into()));
    assert_eq!(next_data(&mut ws).await, (1, 2, br#"{"x":2}"#.to_vec()));

    // Another client is served all the same.
    let mut other = connect(&server).await;
    assert_eq!(id_of(&handshake(&mut other).await, "/pose"), id);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unsubscribe_stops_the_messages() {
    let server = server(4096).await;
    let a = Channel::new("/a", POSE);
    let b = Channel::new("/b", LOG);
    server.publish(&message(&a, 0, "{}".into()));
    server.publish(&message(&b, 0, "{}".into()));
    let mut ws = connect(&server).await;
    let channels = handshake(&mut ws).await;
    let (a_id, b_id) = (id_of(&channels, "/a"), id_of(&channels, "/b"));

    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 10, "channelId": a_id}]}),
    )
    .await;
    until("the subscription", || server.subscriptions() == 1).await;
    for time in 1..=50 {
        server.publish(&message(&a, time, "{}".into()));
    }
    for time in 1..=50 {
        assert_eq!(next_data(&mut ws).await, (10, time, b"{}".to_vec()));
    }

    // Unsubscribe from /a, then subscribe to /b: the server takes them in
    // order, so once a /b message comes, /a is unsubscribed.
    send(
        &mut ws,
        json!({"op": "unsubscribe", "subscriptionIds": [10]}),
    )
    .await;
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 11, "channelId": b_id}]}),
    )
    .await;
    let mut time = 100;
    loop {
        time += 1;
        server.publish(&message(&a, time, "{}".into()));
        server.publish(&message(&b, time, "{}".into()));
        if let Ok((subscription, _, _)) =
            tokio::time::timeout(Duration::from_millis(20), next_data(&mut ws)).await
        {
            if subscription == 11 {
                break;
            }
            assert_eq!(subscription, 10);
        }
    }
    for _ in 0..50 {
        time += 1;
        server.publish(&message(&a, time, "{}".into()));
    }
    let marker = time + 1;
    server.publish(&message(&b, marker, "{}".into()));
    loop {
        let (subscription, got, _) = next_data(&mut ws).await;
        assert_eq!(
            subscription, 11,
            "an /a message at {got} after unsubscribing"
        );
        if got == marker {
            break;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn client_without_the_subprotocol_is_refused() {
    let server = server(256).await;
    let result = tokio::time::timeout(
        GUARD,
        tokio_tungstenite::connect_async(format!("ws://{}/", server.local_addr())),
    )
    .await
    .expect("an answer in time");
    assert!(result.is_err(), "a handshake without {SUBPROTOCOL}");
    assert_eq!(server.clients(), 0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_closes_clients_and_stops_listening() {
    let server = server(256).await;
    let addr = server.local_addr();
    let mut ws = connect(&server).await;
    handshake(&mut ws).await;
    until("the client", || server.clients() == 1).await;

    let handle = server.clone();
    server.shutdown().await;
    assert_eq!(handle.clients(), 0);
    // The client sees its connection end.
    loop {
        match tokio::time::timeout(GUARD, ws.next())
            .await
            .expect("closed in time")
        {
            Some(Ok(WsMessage::Close(_))) | None | Some(Err(_)) => break,
            Some(Ok(_)) => {}
        }
    }
    // Publishing after shutdown does nothing, from any thread.
    let channel = Channel::new("/after", LOG);
    std::thread::spawn(move || handle.publish(&message(&channel, 1, "{}".into())))
        .join()
        .unwrap();
    assert!(
        TcpStream::connect(addr).await.is_err(),
        "no longer listening"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn what_was_published_before_a_shutdown_still_reaches_a_subscriber() {
    let server = server(256).await;
    let channel = Channel::new("/pose", POSE);
    server.publish(&message(&channel, 0, r#"{"x":0}"#.into()));
    let mut ws = connect(&server).await;
    let channels = handshake(&mut ws).await;
    let (_, id, _) = channels.iter().find(|(t, _, _)| t == "/pose").unwrap();
    send(
        &mut ws,
        json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": id}]}),
    )
    .await;
    until("the subscription", || server.subscriptions() == 1).await;
    // Published, then the server shut down at once: the client reads
    // nothing until it is over.
    for i in 1..=100 {
        server.publish(&message(&channel, i, format!(r#"{{"x":{i}}}"#)));
    }
    server.shutdown().await;
    for i in 1..=100 {
        let (subscription, time, payload) = next_data(&mut ws).await;
        assert_eq!((subscription, time), (7, i));
        assert_eq!(payload, format!(r#"{{"x":{i}}}"#).into_bytes());
    }
    // Then the close frame.
    loop {
        match tokio::time::timeout(GUARD, ws.next())
            .await
            .expect("closed in time")
        {
            Some(Ok(WsMessage::Close(_))) | None => break,
            Some(Ok(WsMessage::Ping(_) | WsMessage::Pong(_))) => {}
            other => panic!("after the messages, the close: {other:?}"),
        }
    }
}
