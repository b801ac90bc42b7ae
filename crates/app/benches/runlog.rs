//! What logging costs a navigation run: the same simulated run in the
//! bundled robot lab (localise near 3_7, one leg to 3_8, confirmed) without
//! a log, with its MCAP log, served live with no viewer, and served live to
//! a viewer that subscribes to every channel and then stops reading (its
//! socket fills; the server drops its oldest messages). Each is the whole
//! run's wall time; the ratios to the run without a log are the figures of
//! `docs/robot.md`.
//!
//! ```sh
//! cargo bench -p cataglyph-app --bench runlog
//! ```
use std::path::PathBuf;
use std::time::{Duration, Instant};

use cataglyph_app::navigate::{Job, Session};
use cataglyph_app::runlog::{topics, LogSpec, Logging};
use cataglyph_core::Pose2;
use cataglyph_nav::on_events;
use criterion::{criterion_group, criterion_main, Criterion};
use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message as WsMessage;

/// A viewer that subscribes to every channel it is told of until the first
/// panorama arrives, then never reads again (until dropped).
async fn stalled_viewer(addr: std::net::SocketAddr) -> tokio::task::JoinHandle<()> {
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        "foxglove.websocket.v1".parse().unwrap(),
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(request).await.unwrap();
    tokio::spawn(async move {
        let mut next_id = 0u32;
        let mut panorama = None;
        while let Some(Ok(frame)) = ws.next().await {
            match frame {
                WsMessage::Text(text) => {
                    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                    if v["op"] != "advertise" {
                        continue;
                    }
                    let mut subs = Vec::new();
                    for c in v["channels"].as_array().unwrap() {
                        if c["topic"] == topics::PANORAMA {
                            panorama = Some(next_id);
                        }
                        subs.push(serde_json::json!({"id": next_id, "channelId": c["id"]}));
                        next_id += 1;
                    }
                    let sub = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(WsMessage::Text(sub.to_string().into()))
                        .await
                        .unwrap();
                }
                WsMessage::Binary(data) => {
                    let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
                    if Some(sub) == panorama {
                        break;
                    }
                }
                _ => {}
            }
        }
        // Stalled: holds the connection, reads nothing.
        std::future::pending::<()>().await;
    })
}

/// A case of the benchmark: the log of each run, and whether a stalled
/// viewer watches.
type Case<'a> = Box<dyn Fn() -> (LogSpec, bool) + 'a>;

fn runlog(c: &mut Criterion) {
    let map = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../maps/robot-lab.sqlite");
    let session = Session::open(&map).expect("the bundled map");
    let job = Job {
        start: Some(Pose2::new(9.2, 7.9, 80f64.to_radians())),
        ..Job::new(session.resolve("3_8").unwrap())
    };
    let file = std::env::temp_dir().join(format!("cataglyph-bench-{}.mcap", std::process::id()));
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let mut group = c.benchmark_group("navigation run");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    // One run of `job` logged as `spec`, with a stalled viewer when asked;
    // its wall time.
    let run = |spec: LogSpec, viewer: bool| {
        rt.block_on(async {
            let logging = Logging::start(&spec).await.unwrap();
            let stalled = match (&logging, viewer) {
                (Some(l), true) => Some(stalled_viewer(l.live().unwrap().local_addr()).await),
                _ => None,
            };
            let began = Instant::now();
            let outcome = session
                .run_logged(&job, on_events(|_| {}), logging)
                .await
                .unwrap();
            let took = began.elapsed();
            assert!(outcome.report().reached, "{:?}", outcome.failure());
            if let Some(s) = stalled {
                s.abort();
            }
            took
        })
    };
    let live = || LogSpec {
        record: None,
        live: Some("127.0.0.1:0".into()),
    };
    // The run without a log last: the first cases run on a machine that
    // has just started the benchmark.
    let cases: [(&str, Case<'_>); 4] = [
        ("live, stalled viewer", Box::new(move || (live(), true))),
        ("live, no viewer", Box::new(move || (live(), false))),
        (
            "mcap log",
            Box::new(|| {
                (
                    LogSpec {
                        record: Some(file.clone()),
                        live: None,
                    },
                    false,
                )
            }),
        ),
        ("no log", Box::new(|| (LogSpec::default(), false))),
    ];
    for (name, case) in &cases {
        group.bench_function(*name, |b| {
            b.iter_custom(|iters| {
                (0..iters)
                    .map(|_| {
                        let (spec, viewer) = case();
                        run(spec, viewer)
                    })
                    .sum()
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_file(&file);
}

criterion_group!(benches, runlog);
criterion_main!(benches);
