//! End to end: a run logged as MCAP (`navigate --record`) and served live
//! (`navigate --live`), as a user records and watches one. The log is read
//! back with the `mcap` crate (every channel's schema, count and time order;
//! the panoramas decoded are the run's), a run killed mid-way still opens in
//! `log info`, a file that is not MCAP is one error line, `log plot` and
//! `log panorama` draw from a log, and a WebSocket client subscribed to the
//! pose channel receives the poses of a running navigation.
mod common;

use common::{cataglyph, ok, one_line_error, temp};

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cataglyph_app::navigate::{Job, Session};
use cataglyph_app::record::{record, RecordJob, Route};
use cataglyph_app::runlog::{topics, LogSpec};
use cataglyph_core::Pose2;
use cataglyph_nav::navigator::{View, Watch};
use cataglyph_nav::{NavEvent, Panorama};
use futures_util::{SinkExt, StreamExt};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::Message as WsMessage;

const BIN: &str = env!("CARGO_BIN_EXE_cataglyph");
const MAP: &str = "maps/robot-lab.sqlite";

/// Keeps the panoramas the loop showed, and counts its events.
struct Keeper {
    panoramas: Arc<Mutex<Vec<Arc<Panorama>>>>,
    events: Arc<Mutex<usize>>,
}

impl Watch for Keeper {
    fn event(&mut self, _: &NavEvent) {
        *self.events.lock().unwrap() += 1;
    }

    fn view(&mut self, view: &View<'_>) {
        if let Some(p) = &view.observation.panorama {
            self.panoramas.lock().unwrap().push(p.clone());
        }
    }
}

/// Every message of a complete MCAP file by the `mcap` crate: topic ->
/// (schema name, [(log time, data)]), and the log times in file order.
type Channels = BTreeMap<String, (String, Vec<(u64, Vec<u8>)>)>;

fn read_with_mcap(path: &Path) -> (Channels, Vec<u64>) {
    let bytes = std::fs::read(path).unwrap();
    let mut channels = Channels::new();
    let mut order = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap();
        assert_eq!(m.channel.message_encoding, "json", "{}", m.channel.topic);
        assert_eq!(
            m.channel.schema.as_ref().unwrap().encoding,
            "jsonschema",
            "{}",
            m.channel.topic
        );
        let entry = channels
            .entry(m.channel.topic.clone())
            .or_insert_with(|| (schema.clone(), Vec::new()));
        assert_eq!(entry.0, schema, "{}: one schema", m.channel.topic);
        entry.1.push((m.log_time, m.data.into_owned()));
        order.push(m.log_time);
    }
    (channels, order)
}

#[test]
fn a_logged_navigation_reads_back_with_every_channel() {
    let dir = temp("runlog");
    let file = dir.join("run.mcap");
    let session = Session::open(MAP.as_ref()).unwrap();
    let job = Job {
        start: Some(Pose2::new(9.2, 7.9, 80f64.to_radians())),
        log: LogSpec {
            record: Some(file.clone()),
            live: None,
        },
        // With the sonar on: its echoes are a channel too.
        sonar: true,
        ..Job::new(session.resolve("3_8").unwrap())
    };
    let panoramas = Arc::new(Mutex::new(Vec::new()));
    let events = Arc::new(Mutex::new(0));
    let keeper = Keeper {
        panoramas: panoramas.clone(),
        events: events.clone(),
    };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let outcome = rt.block_on(session.run(&job, Box::new(keeper))).unwrap();
    assert!(outcome.report().reached, "{:?}", outcome.failure());
    let report = outcome.log.as_ref().expect("a log report");
    let (channels, order) = read_with_mcap(&file);
    let total: usize = channels.values().map(|c| c.1.len()).sum();
    assert_eq!(report.messages as usize, total);

    let expected = [
        (topics::RUN, "cataglyph.Run"),
        (topics::PANORAMA, "foxglove.CompressedImage"),
        (topics::FEATURES, "foxglove.ImageAnnotations"),
        (topics::TF, "foxglove.FrameTransform"),
        (topics::ODOMETRY, "foxglove.PoseInFrame"),
        (topics::TRUTH, "foxglove.PoseInFrame"),
        (topics::MAP, "foxglove.SceneUpdate"),
        (topics::PATHS, "foxglove.SceneUpdate"),
        (topics::HOME_VECTOR, "foxglove.SceneUpdate"),
        (topics::SONAR, "foxglove.SceneUpdate"),
        (topics::LOG, "foxglove.Log"),
        (topics::EVENTS, "cataglyph.NavEvent"),
    ];
    assert_eq!(
        channels.keys().cloned().collect::<Vec<_>>(),
        {
            let mut t: Vec<String> = expected.iter().map(|e| e.0.to_string()).collect();
            t.sort();
            t
        },
        "the channels"
    );
    for (topic, schema) in expected {
        assert_eq!(channels[topic].0, schema, "{topic}");
        let times: Vec<u64> = channels[topic].1.iter().map(|m| m.0).collect();
        assert!(
            times.windows(2).all(|w| w[0] <= w[1]),
            "{topic}: time order"
        );
    }
    assert!(
        order.windows(2).all(|w| w[0] <= w[1]),
        "messages in time order"
    );

    // Counts: one description and one map; an event is a JSON message and
    // a line; a panorama has its annotations; the poses come with every
    // event and view, and once at the start.
    let seen = panoramas.lock().unwrap().clone();
    let n_events = *events.lock().unwrap();
    let count = |t: &str| channels[t].1.len();
    assert_eq!(count(topics::RUN), 1);
    assert_eq!(count(topics::MAP), 1);
    assert_eq!(count(topics::EVENTS), n_events);
    assert_eq!(count(topics::EVENTS), outcome.report().events.len());
    assert_eq!(count(topics::LOG), n_events);
    assert_eq!(count(topics::PANORAMA), seen.len());
    assert_eq!(count(topics::FEATURES), seen.len());
    assert!(seen.len() >= 3, "{} panoramas", seen.len());
    for t in [topics::TF, topics::ODOMETRY, topics::TRUTH] {
        assert_eq!(count(t), 1 + n_events + seen.len(), "{t}");
    }
    let steps = outcome
        .report()
        .events
        .iter()
        .filter(|e| matches!(e, NavEvent::Step { .. }))
        .count();
    assert_eq!(count(topics::HOME_VECTOR), steps);
    // The sonar's echoes after each step, round the robot, in its frame.
    assert_eq!(count(topics::SONAR), steps);
    let echoes: Vec<serde_json::Value> = channels[topics::SONAR]
        .1
        .iter()
        .map(|(_, d)| serde_json::from_slice(d).unwrap())
        .collect();
    assert!(echoes
        .iter()
        .all(|m| m["entities"][0]["frame_id"] == "robot"));
    assert!(echoes.iter().any(|m| {
        m["entities"][0]["spheres"]
            .as_array()
            .is_some_and(|s| !s.is_empty())
    }));

    // The images are the run's panoramas, pixel for pixel, with their
    // annotations at the same time.
    for (i, ((t, data), pano)) in channels[topics::PANORAMA].1.iter().zip(&seen).enumerate() {
        let m: serde_json::Value = serde_json::from_slice(data).unwrap();
        assert_eq!(m["format"], "png");
        use base64::Engine;
        let png = base64::engine::general_purpose::STANDARD
            .decode(m["data"].as_str().unwrap())
            .unwrap();
        let img = image::load_from_memory(&png).unwrap().to_luma8();
        assert_eq!(
            (img.width(), img.height()),
            (pano.image.width(), pano.image.height())
        );
        assert!(img.as_raw() == pano.image.pixels(), "panorama {i} differs");
        assert_eq!(channels[topics::FEATURES].1[i].0, *t, "annotations' time");
        let notes: serde_json::Value =
            serde_json::from_slice(&channels[topics::FEATURES].1[i].1).unwrap();
        assert!(!notes["points"][0]["points"].as_array().unwrap().is_empty());
    }
    // The true pose at the end is where the run ended.
    let last: serde_json::Value =
        serde_json::from_slice(&channels[topics::TRUTH].1.last().unwrap().1).unwrap();
    let truth = outcome.truth.unwrap();
    assert!((last["pose"]["position"]["x"].as_f64().unwrap() - truth.x).abs() < 1e-9);
    assert!((last["pose"]["position"]["y"].as_f64().unwrap() - truth.y).abs() < 1e-9);

    // `log info` says the same; `log plot` and `log panorama` draw from it.
    let f = file.to_str().unwrap();
    let info = cataglyph(&["log", "info", f]);
    ok(&info);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(text.contains("complete"), "{text}");
    for (topic, schema) in expected {
        let row = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(topic))
            .unwrap_or_else(|| panic!("{topic} in {text}"));
        assert!(row.contains(schema), "{row}");
        assert_eq!(
            row.split_whitespace().nth(2),
            Some(count(topic).to_string().as_str()),
            "{row}"
        );
    }
    let svg = dir.join("nav.svg");
    ok(&cataglyph(&[
        "log",
        "plot",
        f,
        "--out",
        svg.to_str().unwrap(),
    ]));
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(
        drawn.contains("navigation to 3_8: reached"),
        "the plot's title"
    );
    let png = dir.join("pano.png");
    ok(&cataglyph(&[
        "log",
        "panorama",
        f,
        "--index",
        "0",
        "--out",
        png.to_str().unwrap(),
    ]));
    let drawn = image::open(&png).unwrap().to_rgb8();
    assert_eq!(drawn.width(), seen[0].image.width());
    // The matched features are drawn green: some pixels are.
    assert!(drawn
        .pixels()
        .any(|p| p.0[1] > 200 && p.0[0] < 60 && p.0[2] < 90));
    one_line_error(
        &["log", "panorama", f, "--index", "100000", "--out", "x.png"],
        "no panorama 100000",
    );
}

/// `make run`'s navigation (eleven legs) with `extra` arguments, started.
fn make_run(extra: &[&str], stderr: Stdio) -> Child {
    Command::new(BIN)
        .args([
            "navigate",
            "--map",
            MAP,
            "--goal",
            "3_8",
            "--start",
            "6.3,1.1,45",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap()
}

#[test]
fn a_killed_run_still_opens_with_what_was_written() {
    let dir = temp("runlog-kill");
    let file = dir.join("run.mcap");
    let mut child = make_run(&["--record", file.to_str().unwrap()], Stdio::null());
    // Wait for several panoramas to be flushed, then kill it mid-run.
    let began = Instant::now();
    while std::fs::metadata(&file).map_or(0, |m| m.len()) < 3_000_000 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(began.elapsed() < Duration::from_secs(300), "no log written");
        std::thread::sleep(Duration::from_millis(20));
    }
    kill(Pid::from_raw(child.id() as i32), Signal::SIGKILL).unwrap();
    child.wait().unwrap();

    let out = cataglyph(&["log", "info", file.to_str().unwrap(), "--json"]);
    ok(&out);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["complete"], false, "{info}");
    assert!(info["note"].is_string(), "{info}");
    let count = |topic: &str| {
        info["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["topic"] == topic)
            .map_or(0, |c| c["messages"].as_u64().unwrap())
    };
    assert_eq!(count(topics::RUN), 1);
    assert!(count(topics::PANORAMA) >= 3, "{info}");
    // Every message the `mcap` crate's own reader finds before the cut is
    // there (it stops at the first incomplete record).
    let bytes = std::fs::read(&file).unwrap();
    let by_mcap = mcap::MessageStream::new(&bytes)
        .unwrap()
        .take_while(Result::is_ok)
        .count() as u64;
    assert!(info["messages"].as_u64().unwrap() >= by_mcap, "{info}");
    // The plot draws the run up to the kill.
    let svg = dir.join("nav.svg");
    ok(&cataglyph(&[
        "log",
        "plot",
        file.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ]));
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("not reached"));
}

#[test]
fn a_file_that_is_not_mcap_is_one_error_line() {
    one_line_error(&["log", "info", "README.md"], "not an MCAP file");
    one_line_error(
        &["log", "plot", "README.md", "--out", "x.svg"],
        "not an MCAP file",
    );
    one_line_error(&["log", "info", "no-such-file.mcap"], "no-such-file.mcap");
}

#[test]
fn a_live_client_receives_the_poses_of_a_running_navigation() {
    let mut child = make_run(&["--live", "127.0.0.1:0"], Stdio::piped());
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // The run's stderr, kept for the failure message.
    let said = Arc::new(Mutex::new(String::new()));
    let reader = {
        let said = Arc::clone(&said);
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(addr) = line.strip_prefix("foxglove: serving the run on ") {
                    let _ = tx.send(addr.to_string());
                }
                let mut said = said.lock().unwrap();
                said.push_str(&line);
                said.push('\n');
            }
        })
    };
    let url = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the live server's address on stderr");
    let rt = tokio::runtime::Runtime::new().unwrap();
    let (poses, end, subscribed) = rt.block_on(async move {
        let mut request = url.into_client_request().unwrap();
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            "foxglove.websocket.v1".parse().unwrap(),
        );
        let (mut ws, _) = tokio_tungstenite::connect_async(request).await.unwrap();
        let mut subscribed = false;
        let mut poses: Vec<(f64, f64)> = Vec::new();
        let deadline = tokio::time::Instant::now() + Duration::from_secs(600);
        let mut end = String::from("no status");
        while poses.len() < 8 {
            let frame = tokio::time::timeout_at(deadline, ws.next())
                .await
                .expect("poses in time");
            let frame = match frame {
                Some(Ok(frame)) => frame,
                other => {
                    end = format!("{end}; the connection ended: {other:?}");
                    break;
                }
            };
            match frame {
                WsMessage::Text(text) => {
                    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                    if v["op"] == "status" {
                        end = format!("{end}; status {}", v["message"]);
                    }
                    if v["op"] == "advertise" && !subscribed {
                        if let Some(c) = v["channels"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .find(|c| c["topic"] == topics::TRUTH)
                        {
                            assert_eq!(c["schemaName"], "foxglove.PoseInFrame");
                            let sub = serde_json::json!({
                                "op": "subscribe",
                                "subscriptions": [{"id": 1, "channelId": c["id"]}],
                            });
                            ws.send(WsMessage::Text(sub.to_string().into()))
                                .await
                                .unwrap();
                            subscribed = true;
                        }
                    }
                }
                WsMessage::Binary(data) => {
                    assert_eq!(data[0], 1, "message data");
                    assert_eq!(u32::from_le_bytes(data[1..5].try_into().unwrap()), 1);
                    let v: serde_json::Value = serde_json::from_slice(&data[13..]).unwrap();
                    assert_eq!(v["frame_id"], "map");
                    let p = &v["pose"]["position"];
                    poses.push((p["x"].as_f64().unwrap(), p["y"].as_f64().unwrap()));
                }
                WsMessage::Close(close) => end = format!("{end}; closed by the server: {close:?}"),
                _ => {}
            }
        }
        (poses, end, subscribed)
    });
    let _ = child.kill();
    let status = child.wait().unwrap();
    reader.join().unwrap();
    assert!(
        poses.len() >= 8,
        "{} poses ({end}; subscribed: {subscribed}; the run {status}, its stderr:\n{})",
        poses.len(),
        said.lock().unwrap()
    );
    // The robot moved while the client watched.
    let (a, b) = (poses[0], *poses.last().unwrap());
    assert!((a.0 - b.0).hypot(a.1 - b.1) > 0.05, "{poses:?}");
}

#[test]
fn a_recording_is_logged_with_each_place_panorama() {
    let dir = temp("runlog-record");
    let file = dir.join("record.mcap");
    let job = RecordJob {
        robot: "sim:robot-lab".parse().unwrap(),
        start: Some(Pose2::new(6.25, 1.0, 90f64.to_radians())),
        route: Some("0.6,0\n".parse::<Route>().unwrap()),
        every: 0.3,
        log: LogSpec {
            record: Some(file.clone()),
            live: None,
        },
        ..RecordJob::new(dir.join("set"))
    };
    let rt = tokio::runtime::Runtime::new().unwrap();
    let recorded = rt.block_on(record(&job, None, &mut |_| {})).unwrap();
    assert_eq!(recorded.places, 3);
    let (channels, _) = read_with_mcap(&file);
    assert_eq!(channels[topics::PANORAMA].1.len(), 3);
    assert_eq!(channels[topics::PANORAMA].0, "foxglove.CompressedImage");
    // Each logged panorama is the data set's image.
    for (i, (_, data)) in channels[topics::PANORAMA].1.iter().enumerate() {
        let m: serde_json::Value = serde_json::from_slice(data).unwrap();
        use base64::Engine;
        let png = base64::engine::general_purpose::STANDARD
            .decode(m["data"].as_str().unwrap())
            .unwrap();
        assert_eq!(
            png,
            std::fs::read(dir.join(format!("set/p{i:03}.png"))).unwrap()
        );
    }
    let places = channels[topics::EVENTS]
        .1
        .iter()
        .filter(|(_, d)| {
            serde_json::from_slice::<serde_json::Value>(d).unwrap()["event"] == "place"
        })
        .count();
    assert_eq!(places, 3);
    assert!(!channels[topics::TRUTH].1.is_empty());
    // A recording is no navigation: `log plot` says so, `log info` reads it.
    let f = file.to_str().unwrap();
    one_line_error(
        &["log", "plot", f, "--out", "x.svg"],
        "not the log of a navigation run",
    );
    ok(&cataglyph(&["log", "info", f]));
    assert_eq!(recorded.log.unwrap().messages as usize, {
        channels.values().map(|c| c.1.len()).sum::<usize>()
    });
}
