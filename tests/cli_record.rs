//! End to end: `cataglyph map record` as a user runs it. A route driven in
//! the simulated robot lab and the map built from it; a recording killed
//! (SIGKILL, Ctrl-C) mid-route and continued; the errors a user meets (a bad
//! route, a folder of other files, a full disk, a PTU that does not answer, a
//! camera of the wrong size), each one line with the robot stopped and the
//! places so far intact; and the keyboard drive through a pseudo-terminal.
//!
//! The robot's own path (`--robot tcp://...`) runs against the project's
//! Pioneer simulator in this process, with an image sequence as its camera.
mod common;
#[path = "common/sim.rs"]
mod sim;

use common::{cataglyph, map_build, ok, one_line_error, temp};

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use cataglyph_app::record::Route;
use cataglyph_core::angle::wrap_pi;
use cataglyph_core::dataset::{Dataset, DatasetEntry, ENTRIES_FILE, TRUTH_COLUMNS};
use cataglyph_core::Pose2;
use cataglyph_robot::sim_link::SimHandle;
use cataglyph_robot::sim_pioneer::{Connection, PioneerSim, PioneerSimConfig};
use cataglyph_robot::tokio;
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const BIN: &str = env!("CARGO_BIN_EXE_cataglyph");

/// Where the simulated robot starts: the free floor of robot-lab, facing +y.
const START: &str = "6.25,1.0,90";

/// The arguments of a recording in the simulated robot lab along `route`.
fn sim_args(out: &Path, route: &Path, every: &str) -> Vec<String> {
    [
        "map",
        "record",
        "--robot",
        "sim:robot-lab",
        "--start",
        START,
        "--route",
        route.to_str().unwrap(),
        "--every",
        every,
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The recording in `dir`, checked whole: it loads, every line of its
/// entries file is a whole row, its images are p000.png, p001.png, ... in
/// order, each there and decoding to the data set's size.
fn recorded(dir: &Path) -> Vec<DatasetEntry> {
    let set = Dataset::load(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let text = std::fs::read_to_string(dir.join(ENTRIES_FILE)).unwrap();
    assert!(text.ends_with('\n'), "a half row: {text}");
    let columns = text.lines().next().unwrap().split(',').count();
    for line in text.lines().skip(1) {
        assert_eq!(line.split(',').count(), columns, "a broken row: {line}");
    }
    assert_eq!(text.lines().count() - 1, set.entries.len(), "{text}");
    let size = set.info.geometry.size();
    for (i, e) in set.entries.iter().enumerate() {
        assert_eq!(e.file, PathBuf::from(format!("p{i:03}.png")), "{text}");
        let image = image::open(set.image_path(i))
            .unwrap_or_else(|err| panic!("{}: {err}", e.file.display()));
        assert_eq!(
            (image.width(), image.height()),
            size,
            "{}",
            e.file.display()
        );
    }
    set.entries
}

/// Checks each place of a simulated recording against the route's
/// `stations` (metres in the start's frame): by odometry the robot stood on
/// its station, and odometry drifted from the true pose (both taken from the
/// first place) by no more than a few centimetres and a few percent of the
/// way driven.
fn check_route(entries: &[DatasetEntry], stations: &[(f64, f64)]) {
    let distance = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
    let odo0 = entries[0].pose.inverse();
    let truth0 = entries[0]
        .truth
        .expect("the true pose of place 0")
        .inverse();
    let mut driven = 0.0;
    for (k, e) in entries.iter().enumerate() {
        if k > 0 {
            driven += distance(stations[k - 1], stations[k]);
        }
        let odo = odo0.compose(&e.pose);
        let truth = truth0.compose(&e.truth.expect("a true pose"));
        assert!(
            distance((odo.x, odo.y), stations[k]) < 0.06,
            "place {k} at {odo:?} by odometry, station {:?}",
            stations[k]
        );
        let drift = distance((odo.x, odo.y), (truth.x, truth.y));
        assert!(
            drift < 0.05 + 0.05 * driven,
            "place {k}: odometry {odo:?}, truly {truth:?} after {driven:.2} m"
        );
        let turn = wrap_pi(odo.heading - truth.heading).to_degrees().abs();
        assert!(turn < 5.0, "place {k}: heading off by {turn:.1} deg");
    }
}

/// `map build --edges route` of `dataset`, then `map info --json` of it.
fn build_map(dataset: &Path, map: &Path) -> serde_json::Value {
    let o = map_build(dataset, map, &["--edges", "route"]);
    ok(&o);
    let o = cataglyph(&["map", "info", map.to_str().unwrap(), "--json"]);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The error of a recording that failed, from its stderr: progress lines,
/// then exactly one error line, last, and no panic.
fn error_line(err: &str) -> String {
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{err}"
    );
    let lines: Vec<&str> = err.trim_end().lines().collect();
    let errors: Vec<&&str> = lines.iter().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert_eq!(lines.last(), errors.first().copied(), "{err}");
    lines.last().unwrap().to_string()
}

// 1. A route in simulation.

#[test]
fn a_route_in_sim_records_its_stations_and_builds_a_map() {
    let dir = temp("record-route");
    let out = dir.join("rec");
    // 2 m ahead, then 1 m to the right: at most 0.7 m apart, the first leg
    // is cut in three (0.67 m), the second in two (0.5 m).
    let route = write(&dir, "route.txt", "# an L\n2,0\n\n2,-1 # the corner\n");
    let o = cataglyph(&strs(&sim_args(&out, &route, "0.7")));
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("6 places (6 recorded now)"), "{text}");
    let err = stderr(&o);
    assert_eq!(
        err.lines().filter(|l| l.starts_with("place ")).count(),
        6,
        "{err}"
    );

    let entries = recorded(&out);
    let header = std::fs::read_to_string(out.join(ENTRIES_FILE)).unwrap();
    let header = header.lines().next().unwrap();
    for column in TRUTH_COLUMNS {
        assert!(header.contains(column), "{header}");
    }
    let stations = [
        (0.0, 0.0),
        (2.0 / 3.0, 0.0),
        (4.0 / 3.0, 0.0),
        (2.0, 0.0),
        (2.0, -0.5),
        (2.0, -1.0),
    ];
    assert_eq!(entries.len(), stations.len());
    // The first place is where the robot was put.
    let t0 = entries[0].truth.unwrap();
    assert!(t0.distance_to(&Pose2::new(6.25, 1.0, 0.0)) < 1e-6, "{t0:?}");
    assert!(
        wrap_pi(t0.heading - 90f64.to_radians()).abs() < 1e-6,
        "{t0:?}"
    );
    check_route(&entries, &stations);

    let info = build_map(&out, &dir.join("map.sqlite"));
    let places = info["places"].as_u64().unwrap();
    assert_eq!(places, entries.len() as u64, "{info}");
    assert!(info["edges"].as_u64().unwrap() >= places - 1, "{info}");
    let _ = std::fs::remove_dir_all(&dir);
}

// 2. Killed and continued.

/// The route of the kill tests: 3 m ahead, 2 m right, 2 m back, a place
/// every 0.5 m: 15 stations.
const LONG_ROUTE: &str = "3,0\n3,-2\n1,-2\n";

/// Runs `args` until its stderr shows the `n`th place, waits a pause drawn
/// from `seed` (0 to 40 ms, to land anywhere in the next place), sends
/// `signal`, and returns how it ended and its stderr.
fn record_until(args: &[String], n: usize, signal: Signal, seed: u64) -> (ExitStatus, String) {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pause = Duration::from_millis(ChaCha8Rng::seed_from_u64(seed).gen_range(0..=40));
    let mut err = String::new();
    let mut places = 0;
    let mut sent = false;
    for line in BufReader::new(child.stderr.take().unwrap()).lines() {
        let line = line.unwrap();
        places += usize::from(line.starts_with("place "));
        err.push_str(&line);
        err.push('\n');
        if places == n && !sent {
            std::thread::sleep(pause);
            kill(Pid::from_raw(child.id() as i32), signal).unwrap();
            sent = true;
        }
    }
    let status = child.wait().unwrap();
    assert!(sent, "the recording ended before {n} places: {err}");
    (status, err)
}

/// Kills a recording of [`LONG_ROUTE`] with `signal` after `n` places, checks
/// what it left, continues it with the same command and checks the whole.
/// Returns the stderr of the killed run.
fn kill_and_continue(name: &str, signal: Signal, n: usize, seed: u64) -> String {
    use std::os::unix::process::ExitStatusExt;
    let dir = temp(name);
    let out = dir.join("rec");
    let route_file = write(&dir, "route.txt", LONG_ROUTE);
    let stations = LONG_ROUTE.parse::<Route>().unwrap().stations(0.5);
    assert_eq!(stations.len(), 15);
    let args = sim_args(&out, &route_file, "0.5");

    let (status, err) = record_until(&args, n, signal, seed);
    assert!(!status.success(), "{err}");
    if signal == Signal::SIGKILL {
        assert_eq!(status.signal(), Some(Signal::SIGKILL as i32), "{err}");
    }
    let kept = recorded(&out);
    assert!(
        (n..stations.len()).contains(&kept.len()),
        "{} places after the kill: {err}",
        kept.len()
    );
    check_route(&kept, &stations);
    // What is left builds.
    let info = build_map(&out, &dir.join("killed.sqlite"));
    assert_eq!(
        info["places"].as_u64().unwrap(),
        kept.len() as u64,
        "{info}"
    );

    // Another route into the same folder is refused, and changes nothing.
    let other = write(&dir, "other.txt", "3,0\n3,2\n");
    let mut changed = args.clone();
    let at = changed.iter().position(|a| a == "--route").unwrap() + 1;
    changed[at] = other.to_str().unwrap().to_string();
    let line = one_line_error(&strs(&changed), "--route");
    assert!(line.contains("was recorded along a route"), "{line}");
    assert_eq!(recorded(&out), kept);

    // The same command continues: the missing stations, each once, the
    // robot put back where the last place truly was.
    let o = cataglyph(&strs(&args));
    ok(&o);
    let again = stderr(&o);
    assert!(
        again.contains(&format!("continuing a recording of {} places", kept.len())),
        "{again}"
    );
    let all = recorded(&out);
    assert_eq!(all.len(), stations.len(), "{again}");
    assert_eq!(
        &all[..kept.len()],
        &kept[..],
        "the kept rows are as they were"
    );
    check_route(&all, &stations);
    let info = build_map(&out, &dir.join("map.sqlite"));
    assert_eq!(info["places"].as_u64().unwrap(), stations.len() as u64);
    assert!(info["edges"].as_u64().unwrap() >= stations.len() as u64 - 1);
    let _ = std::fs::remove_dir_all(&dir);
    err
}

#[test]
fn a_recording_killed_mid_route_loads_and_continues() {
    kill_and_continue("record-kill", Signal::SIGKILL, 3, 11);
}

#[test]
fn ctrl_c_mid_route_keeps_the_places_and_continues() {
    let err = kill_and_continue("record-int", Signal::SIGINT, 4, 12);
    let line = error_line(&err);
    assert!(
        line.contains("interrupted") && line.contains("STOP"),
        "{line}"
    );
    assert!(line.contains("kept"), "{line}");
}

// 3. Errors: one line, the robot stopped, the places so far intact.

#[test]
fn a_bad_route_line_is_named_and_nothing_is_written() {
    let dir = temp("record-bad-route");
    let out = dir.join("rec");
    let route = write(&dir, "route.txt", "1,0\n# a comment\n2,x\n");
    let line = one_line_error(&strs(&sim_args(&out, &route, "1")), "line 3");
    assert!(line.contains("route.txt") && line.contains("2,x"), "{line}");
    assert!(!out.exists(), "a bad route wrote {}", out.display());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn teleop_without_a_terminal_is_refused() {
    let dir = temp("record-no-tty");
    let out = dir.join("rec");
    let out = out.to_str().unwrap();
    // `output()` gives the child no standard input.
    let line = one_line_error(
        &["map", "record", "--start", START, "--teleop", "--out", out],
        "terminal",
    );
    assert!(line.contains("--teleop"), "{line}");
    // Driven, or driving itself: not both.
    let route = write(&dir, "route.txt", "1,0\n");
    let mut args = sim_args(&dir.join("rec"), &route, "1");
    args.push("--teleop".into());
    one_line_error(&strs(&args), "cannot be used with");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_of_other_files_is_refused_untouched() {
    let dir = temp("record-occupied");
    let out = dir.join("rec");
    std::fs::create_dir_all(&out).unwrap();
    write(&out, "notes.txt", "mine\n");
    let route = write(&dir, "route.txt", "0.5,0\n");
    let line = one_line_error(&strs(&sim_args(&out, &route, "0.5")), "holds files");
    assert!(line.contains("rec"), "{line}");
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["notes.txt"]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine\n"
    );

    // A data set that map record did not write is not continued either.
    let other = dir.join("other");
    ok(&cataglyph(&strs(&sim_args(&other, &route, "0.5"))));
    std::fs::remove_file(other.join("recording.json")).unwrap();
    let before = recorded(&other);
    one_line_error(&strs(&sim_args(&other, &route, "0.5")), "recording.json");
    assert_eq!(recorded(&other), before);
    let _ = std::fs::remove_dir_all(&dir);
}

// The robot's path: the P2OS driver against the project's Pioneer simulator
// here, the camera an image sequence.

/// A test on the robot's path: its scratch folder, and the Pioneer
/// simulator with the runtime that serves it.
struct Rig {
    dir: PathBuf,
    sim: SimHandle<PioneerSim>,
    _rt: tokio::runtime::Runtime,
}

impl Rig {
    fn new(name: &str) -> Rig {
        let rt = common::runtime();
        let sim = sim::pioneer_tcp(&rt, PioneerSimConfig::default(), 5);
        Rig {
            dir: temp(name),
            sim,
            _rt: rt,
        }
    }
}

/// Checks that the simulated robot came to rest and its link was closed.
fn assert_stopped(sim: &SimHandle<PioneerSim>) {
    let t = Instant::now();
    while sim.with(|d| d.rest_since()).is_none() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "the robot never stopped"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(sim.with(|d| d.connection()), Connection::Idle, "no CLOSE");
}

/// A camera frame: a few bright blocks on dark (features, and a PNG of a
/// few kilobytes) or seeded noise (a PNG as large as its pixels).
#[derive(Clone, Copy)]
enum Frame {
    Blocks(u32, u32),
    Noise(u32, u32),
}

/// Writes `frames` as the image sequence `frame_000.png`, ... in `dir` and
/// returns the camera source that plays them.
fn camera(dir: &Path, frames: &[Frame]) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (k, f) in frames.iter().enumerate() {
        let image = match *f {
            Frame::Blocks(w, h) => image::GrayImage::from_fn(w, h, |x, y| {
                let block = (x / 40 + k as u32) % 3 == 0 && (y / 30) % 2 == 1;
                image::Luma([if block { 220 } else { 30 }])
            }),
            Frame::Noise(w, h) => image::GrayImage::from_fn(w, h, |_, _| image::Luma([rng.gen()])),
        };
        image.save(dir.join(format!("frame_{k:03}.png"))).unwrap();
    }
    dir.join("frame_%03d.png").to_str().unwrap().to_string()
}

/// A geometry file of a cylindrical camera of `w` x `h` pixels, 90 degrees high.
fn geometry(dir: &Path, w: u32, h: u32) -> PathBuf {
    let json = serde_json::json!({"geometry": {
        "kind": "cylindrical",
        "width": w,
        "rows": h,
        "focal": f64::from(h) / 2.0,
        "horizon_row": (f64::from(h) - 1.0) / 2.0,
        "columns": "clockwise",
    }});
    let path = dir.join("geometry.json");
    std::fs::write(&path, json.to_string()).unwrap();
    path
}

/// The arguments of a recording on the robot at `address` with the camera
/// `camera` taking whole panoramas of `geometry`, along `route`.
fn robot_args(
    address: &str,
    camera: &str,
    geometry: &Path,
    route: &Path,
    out: &Path,
) -> Vec<String> {
    [
        "map",
        "record",
        "--robot",
        address,
        "--camera",
        camera,
        "--geometry",
        geometry.to_str().unwrap(),
        "--route",
        route.to_str().unwrap(),
        "--every",
        "0.5",
        "--speed",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn a_full_disk_names_the_file_stops_the_robot_and_keeps_the_rows() {
    let rig = Rig::new("record-full-disk");
    let dir = &rig.dir;
    let out = dir.join("rec");
    // The first frame is the camera's check; then one a place: the third
    // place's is noise, too large for the limit below.
    let blocks = Frame::Blocks(720, 180);
    let source = camera(
        dir,
        &[blocks, blocks, blocks, Frame::Noise(720, 180), blocks],
    );
    let geometry = geometry(dir, 720, 180);
    let route = write(dir, "route.txt", "1,0\n");
    let args = robot_args(rig.sim.address(), &source, &geometry, &route, &out);
    // Files up to 40 blocks (20 or 40 KB, as the shell counts): the index and
    // the blocks' PNGs fit, the noise's (130 KB) does not. SIGXFSZ ignored,
    // so that the write fails as a full disk's does.
    let o = Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 40; exec \"$0\" \"$@\"")
        .arg(BIN)
        .args(&args)
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    let line = error_line(&err);
    assert!(line.contains("p002.png"), "{line}");
    assert_stopped(&rig.sim);
    let kept = recorded(&out);
    assert_eq!(kept.len(), 2, "{err}");
    let info = build_map(&out, &dir.join("map.sqlite"));
    assert_eq!(info["places"].as_u64().unwrap(), 2, "{info}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_ptu_that_does_not_answer_is_one_line_and_the_robot_stops() {
    let rig = Rig::new("record-ptu");
    let dir = &rig.dir;
    let out = dir.join("rec");
    let source = camera(dir, &[Frame::Blocks(320, 240); 3]);
    // A listener that never answers, and a port that nobody listens on.
    let silent = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let closed = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let closed_port = closed.local_addr().unwrap().port();
    drop(closed);
    for (ptu, word) in [
        (
            format!("tcp://{}", silent.local_addr().unwrap()),
            "no answer",
        ),
        (format!("tcp://127.0.0.1:{closed_port}"), "127.0.0.1"),
    ] {
        let out = out.to_str().unwrap();
        let args = [
            "map",
            "record",
            "--robot",
            rig.sim.address(),
            "--ptu",
            &ptu,
            "--camera",
            &source,
            "--focal",
            "500",
            "--out",
            out,
        ];
        let line = one_line_error(&args, word);
        assert!(line.contains(ptu.trim_start_matches("tcp://")), "{line}");
        assert_stopped(&rig.sim);
    }
    assert!(!out.join(ENTRIES_FILE).exists());
    let _ = std::fs::remove_dir_all(dir);
}

/// `text` with the sizes written `W x H` written `WxH`.
fn sizes(text: &str) -> String {
    text.replace(" x ", "x")
}

#[test]
fn a_camera_frame_of_the_wrong_size_names_both_sizes() {
    let rig = Rig::new("record-frame-size");
    let dir = &rig.dir;
    let geometry = geometry(dir, 720, 180);
    let route = write(dir, "route.txt", "0.5,0\n");

    // The camera's frames are 320 x 240; the geometry's panoramas 720 x 180.
    // (A frame of another size mid-recording cannot be made this way: an
    // image sequence plays back at its first frame's size.)
    let source = camera(dir, &[Frame::Blocks(320, 240); 3]);
    let out = dir.join("rec");
    let args = robot_args(rig.sim.address(), &source, &geometry, &route, &out);
    let line = sizes(&one_line_error(&strs(&args), "320"));
    assert!(
        line.contains("320x240") && line.contains("720x180"),
        "{line}"
    );
    assert_stopped(&rig.sim);
    assert!(!out.join(ENTRIES_FILE).exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn ctrl_c_on_the_robot_sends_stop_and_keeps_the_places() {
    let rig = Rig::new("record-robot-int");
    let dir = &rig.dir;
    let out = dir.join("rec");
    let source = camera(dir, &[Frame::Blocks(720, 180); 6]);
    let geometry = geometry(dir, 720, 180);
    let route = write(dir, "route.txt", "2,0\n");
    let mut child = Command::new(BIN)
        .args(robot_args(
            rig.sim.address(),
            &source,
            &geometry,
            &route,
            &out,
        ))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = String::new();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    // After the second place, once the robot is on its way to the third.
    let mut places = 0;
    while places < 2 {
        let line = lines.next().expect("the recording ended early").unwrap();
        places += usize::from(line.starts_with("place "));
        err.push_str(&line);
        err.push('\n');
    }
    let t = Instant::now();
    while rig.sim.with(|d| d.velocity().0) < 0.1 {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "never drove on: {err}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    for line in lines {
        err.push_str(&line.unwrap());
        err.push('\n');
    }
    assert!(!child.wait().unwrap().success(), "{err}");
    let line = error_line(&err);
    assert!(line.contains("interrupted"), "{line}");
    assert_stopped(&rig.sim);
    assert_eq!(recorded(&out).len(), 2, "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

// 4. The keyboard drive through a pseudo-terminal.

/// What the program wrote on the terminal so far, read by a thread.
struct Screen {
    bytes: mpsc::Receiver<Vec<u8>>,
    text: String,
}

impl Screen {
    /// Reads until `done` holds for what came since byte `from`; returns the
    /// end of the text then. Gives up (failing the test) after a minute.
    fn wait_for(&mut self, from: usize, what: &str, done: impl Fn(&str) -> bool) -> usize {
        let deadline = Instant::now() + Duration::from_secs(60);
        while !done(&self.text[from..]) {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.bytes.recv_timeout(left) {
                Ok(b) => self.text.push_str(&String::from_utf8_lossy(&b)),
                Err(_) => panic!("no {what} on the terminal: {}", self.text),
            }
        }
        self.text.len()
    }
}

/// The poses `at (X, Y) m, H deg` in `text`.
fn poses(text: &str) -> Vec<Pose2> {
    text.split("at (")
        .skip(1)
        .filter_map(|rest| {
            let (xy, rest) = rest.split_once(") m, ")?;
            let (x, y) = xy.split_once(", ")?;
            let h = rest.split_once(" deg")?.0;
            Some(Pose2::new(
                x.parse().ok()?,
                y.parse().ok()?,
                h.parse::<f64>().ok()?.to_radians(),
            ))
        })
        .collect()
}

#[test]
fn teleop_through_a_pseudo_terminal_drives_and_records_with_r() {
    use nix::sys::termios::tcgetattr;
    let dir = temp("record-teleop");
    let out = dir.join("rec");
    let pty = nix::pty::openpty(None, None).unwrap();
    let before = tcgetattr(&pty.slave).unwrap();
    let end = || Stdio::from(pty.slave.try_clone().unwrap());
    let mut child = Command::new(BIN)
        .args([
            "map",
            "record",
            "--robot",
            "sim:robot-lab",
            "--start",
            START,
            "--teleop",
        ])
        .arg("--out")
        .arg(&out)
        .stdin(end())
        .stdout(end())
        .stderr(end())
        .spawn()
        .unwrap();
    let mut keys = std::fs::File::from(pty.master);
    let mut master = keys.try_clone().unwrap();
    let (tx, rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        // Ends when the last end of the terminal closes.
        while let Ok(n @ 1..) = master.read(&mut buf) {
            if tx.send(buf[..n].to_vec()).is_err() {
                break;
            }
        }
    });
    let mut screen = Screen {
        bytes: rx,
        text: String::new(),
    };
    let mut press = |key: &[u8]| keys.write_all(key).unwrap();

    let at = screen.wait_for(0, "key help", |t| t.contains("r records a place"));
    // Forward, until the pose shown has moved 10 cm; then a place.
    press(b"\x1b[A");
    let at = screen.wait_for(at, "a drive forward", |t| {
        t.contains("drive 0.10 m/s") && poses(t).last().is_some_and(|p| p.x.hypot(p.y) > 0.1)
    });
    press(b"r");
    let at = screen.wait_for(at, "place p000", |t| t.contains("place p000"));
    let first = *poses(&screen.text[..at]).last().unwrap();
    // Left, until the heading shown has turned 10 degrees; then a place.
    press(b"\x1b[D");
    let at = screen.wait_for(at, "a turn", |t| {
        t.contains("turn 15 deg/s")
            && poses(t)
                .last()
                .is_some_and(|p| wrap_pi(p.heading - first.heading) > 10f64.to_radians())
    });
    press(b"r");
    let at = screen.wait_for(at, "place p001", |t| t.contains("place p001"));
    press(b" ");
    let at = screen.wait_for(at, "a stop", |t| t.contains("drive 0.00 m/s, turn 0 deg/s"));
    press(b"q");
    screen.wait_for(at, "the summary", |t| {
        t.contains("2 places (2 recorded now)")
    });
    let status = child.wait().unwrap();
    assert!(status.success(), "{}", screen.text);
    assert!(!screen.text.contains("error"), "{}", screen.text);

    // The terminal is as it was before raw mode.
    let after = tcgetattr(&pty.slave).unwrap();
    assert_eq!(after.local_flags, before.local_flags);
    assert_eq!(after.input_flags, before.input_flags);
    assert_eq!(after.output_flags, before.output_flags);
    assert_eq!(after.control_flags, before.control_flags);
    drop(pty.slave);
    reader.join().unwrap();

    let places = recorded(&out);
    assert_eq!(places.len(), 2, "{}", screen.text);
    // The first place is ahead of the start, the second turned left there.
    assert!(places[0].pose.x.hypot(places[0].pose.y) > 0.1, "{places:?}");
    assert!(
        places[1].pose.distance_to(&places[0].pose) < 0.05,
        "{places:?}"
    );
    let turned = wrap_pi(places[1].pose.heading - places[0].pose.heading);
    assert!(turned > 10f64.to_radians(), "{places:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
