//! The examples run as a user runs them: `record_map` records a route in the
//! simulated lab and builds its map; `navigate_robot`, the real robot's
//! wiring, runs against the protocol simulators of the Pioneer and the PTU-46
//! on pseudo-terminals, with a camera that plays back an image sequence.
//!
//! The examples are built with cargo (a no-op after `cargo test`, which
//! builds them), in the profile and target folder of this test.
mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

use cataglyph_core::dataset::Dataset;
use cataglyph_core::Pose2;
use cataglyph_map::Map;
use cataglyph_robot::sim_link::{spawn_pty, SimHandle};
use cataglyph_robot::sim_pioneer::{Connection, PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::{PtuSim, PtuSimConfig};
use cataglyph_robot::tokio;
use rand::{Rng, SeedableRng};

/// The example `name`, built once for all the tests of this file.
fn example(name: &str) -> PathBuf {
    static BUILT: OnceLock<Mutex<HashMap<String, PathBuf>>> = OnceLock::new();
    let mut built = BUILT.get_or_init(Default::default).lock().unwrap();
    if let Some(p) = built.get(name) {
        return p.clone();
    }
    // This test runs from <target>/<profile>/deps; the example lands in
    // <target>/<profile>/examples.
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
    let profile = profile_dir
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "-j2", "--quiet", "--example", name])
        .arg("--manifest-path")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .arg("--target-dir")
        .arg(profile_dir.parent().unwrap());
    match profile.as_str() {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    let status = cmd.status().expect("cargo runs");
    assert!(status.success(), "building the example {name}");
    let path = profile_dir.join("examples").join(name);
    assert!(path.is_file(), "{} after the build", path.display());
    built.insert(name.to_string(), path.clone());
    path
}

/// Runs `child` to its end (reading its output as it comes), killing it
/// after `limit`.
fn finish(child: Child, limit: Duration) -> Output {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let done = Arc::new(AtomicBool::new(false));
    let killed = Arc::new(AtomicBool::new(false));
    let watchdog = {
        let (done, killed) = (done.clone(), killed.clone());
        std::thread::spawn(move || {
            let start = Instant::now();
            while !done.load(Ordering::Relaxed) {
                if start.elapsed() > limit {
                    killed.store(true, Ordering::Relaxed);
                    let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL);
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    let out = child.wait_with_output().unwrap();
    done.store(true, Ordering::Relaxed);
    watchdog.join().unwrap();
    assert!(
        !killed.load(Ordering::Relaxed),
        "still running after {limit:?}:\n{}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    out
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn record_map_records_the_loop_and_builds_a_map_that_closes_it() {
    let dir = common::temp("example-record-map");
    let t = Instant::now();
    let out = Command::new(example("record_map"))
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let stdout = text(&out.stdout);
    println!("{stdout}record_map: {:.1} s", t.elapsed().as_secs_f64());
    assert!(out.status.success(), "{stdout}{}", text(&out.stderr));

    // The data set: a place at the start and one every metre of the 9 m
    // loop, each image beside its row, the true pose written in simulation.
    let ds = Dataset::load(&dir.join("dataset")).unwrap();
    let names: Vec<String> = ds.entries.iter().map(|e| e.name()).collect();
    let expected: Vec<String> = (0..11).map(|k| format!("p{k:03}")).collect();
    assert_eq!(names, expected);
    for e in &ds.entries {
        assert!(dir.join("dataset").join(&e.file).is_file(), "{:?}", e.file);
    }
    let truth: Vec<Pose2> = ds.entries.iter().map(|e| e.truth.unwrap()).collect();
    assert!(
        (truth[0].x - 6.5).hypot(truth[0].y - 1.5) < 0.01,
        "{:?}",
        truth[0]
    );
    // The far corner is 3 m up and 1.5 m across; the loop ends at the start.
    let (p0, p5, p10) = (ds.entries[0].pose, ds.entries[5].pose, ds.entries[10].pose);
    let d = |a: Pose2, b: Pose2| (a.x - b.x).hypot(a.y - b.y);
    assert!((d(p0, p5) - 3f64.hypot(1.5)).abs() < 0.15, "{p5:?}");
    assert!(d(p0, p10) < 0.15 && d(truth[0], truth[10]) < 0.3, "{p10:?}");
    assert!(stdout.contains("recorded 11 places"), "{stdout}");
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("place p")).count(),
        11
    );

    // The map: the same places; each joined to the next along the route, and
    // the loop closed where the route came back to its start.
    let map = Map::open(dir.join("map.sqlite")).unwrap();
    let places: Vec<String> = map.places().iter().map(|p| p.name.clone()).collect();
    assert_eq!(places, expected);
    let session = cataglyph_app::navigate::Session::open(&dir.join("map.sqlite")).unwrap();
    let id = |n: &str| session.places.place_named(n).unwrap().id;
    for k in 0..10 {
        let (a, b) = (id(&expected[k]), id(&expected[k + 1]));
        assert!(
            session.places.neighbours(a).contains(&b),
            "{} - {}",
            expected[k],
            expected[k + 1]
        );
    }
    let closing = session.places.neighbours(id("p000"));
    assert!(
        ["p008", "p009", "p010"]
            .iter()
            .any(|n| closing.contains(&id(n))),
        "p000's neighbours: {closing:?}"
    );
    // A path across the loop, no longer than the route there (4.5 m).
    let path = stdout
        .lines()
        .find(|l| l.starts_with("path p000 -> p005: p000 -> "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let metres: f64 = path
        .rsplit_once('(')
        .and_then(|(_, m)| m.strip_suffix(" m)"))
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("{path}"));
    assert!(path.contains("-> p005 (") && metres < 4.6, "{path}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `n` camera frames of 320 x 240 grey rectangles on grey, each its own
/// (they do not follow the pan), as an image sequence in `dir`; the camera
/// source that plays them.
fn frames(dir: &Path, n: u32) -> String {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(16);
    for k in 0..n {
        let mut img = image::GrayImage::from_pixel(320, 240, image::Luma([120]));
        for _ in 0..40 {
            let (w, h) = (rng.gen_range(8..60), rng.gen_range(8..60));
            let (x0, y0) = (rng.gen_range(0..320 - w), rng.gen_range(0..240 - h));
            let level = image::Luma([rng.gen_range(0..=255u8)]);
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    img.put_pixel(x, y, level);
                }
            }
        }
        img.save(dir.join(format!("frame_{k:03}.png"))).unwrap();
    }
    dir.join("frame_%03d.png").display().to_string()
}

/// The views the sweep takes where the robot stands at the start of the
/// simulators (place 1_3 of the lab map, heading 0), rendered by the
/// project's renderer and laid out in the order the sweep takes them: a
/// first frame (the example's look at the image size), the five the unit
/// reaches (pans 0, 60, 120, -120, -60 degrees), and the one behind, taken
/// after the robot's turn; `sweeps` times over, since the frames cannot follow
/// the robot if it drives. The camera source that plays them.
fn rendered_frames(dir: &Path, sweeps: usize) -> String {
    let views = dir.join("views");
    common::ok(&common::cataglyph(&[
        "render",
        "views",
        "--world",
        "robot-lab",
        "--at",
        "7.25,4,0",
        "--pans",
        "0:300:60",
        "--fov",
        "90",
        "--size",
        "320x240",
        "--out",
        views.to_str().unwrap(),
    ]));
    // view_k is at pan 60 k degrees.
    let order = [0, 1, 2, 4, 5, 3];
    let sequence = std::iter::once(0).chain((0..sweeps).flat_map(|_| order));
    for (n, k) in sequence.enumerate() {
        std::fs::copy(
            views.join(format!("view_{k:03}.png")),
            dir.join(format!("frame_{n:03}.png")),
        )
        .unwrap();
    }
    dir.join("frame_%03d.png").display().to_string()
}

/// The Pioneer and the PTU-46 simulators on pseudo-terminals, and what a
/// watcher saw of them while the example ran.
struct Bench {
    /// Runs the simulators' tasks.
    _rt: tokio::runtime::Runtime,
    pioneer: Arc<SimHandle<PioneerSim>>,
    ptu: Arc<SimHandle<PtuSim>>,
    start: Pose2,
    seen: Arc<Mutex<Seen>>,
    done: Arc<AtomicBool>,
    _turn: MutexGuard<'static, ()>,
}

/// What the watcher saw.
#[derive(Default, Debug)]
struct Seen {
    /// Pans (degrees, rounded) the unit stood still at.
    pans: Vec<i64>,
    /// The largest turn of the robot from its start heading, degrees.
    max_turn_deg: f64,
    /// Whether P2OS was open at some time.
    opened: bool,
    /// Whether the robot was turning at some time.
    turning: bool,
}

impl Bench {
    /// The simulators for one test; the tests that run them take turns (they
    /// run in real time, the example's device time-outs with them).
    fn new() -> Bench {
        static TURN: Mutex<()> = Mutex::new(());
        let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
        let rt = tokio::runtime::Runtime::new().unwrap();
        let start = Pose2::new(7.25, 4.0, 0.0);
        let (pioneer, ptu) = {
            let _inside = rt.enter();
            let sim = PioneerSim::new(PioneerSimConfig {
                start,
                ..PioneerSimConfig::default()
            })
            .unwrap();
            (
                Arc::new(spawn_pty(sim, 3).unwrap()),
                Arc::new(spawn_pty(PtuSim::new(PtuSimConfig::default()), 3).unwrap()),
            )
        };
        let seen = Arc::new(Mutex::new(Seen::default()));
        let done = Arc::new(AtomicBool::new(false));
        {
            let (pioneer, ptu, seen, done) =
                (pioneer.clone(), ptu.clone(), seen.clone(), done.clone());
            std::thread::spawn(move || {
                while !done.load(Ordering::Relaxed) {
                    let (pan, moving) = ptu.with(|s| (s.pan_tilt().0, s.moving()));
                    let (heading, w, conn) =
                        pioneer.with(|s| (s.truth().heading, s.velocity().1, s.connection()));
                    let mut seen = seen.lock().unwrap();
                    let pan = pan.to_degrees().round() as i64;
                    if !moving && seen.pans.last() != Some(&pan) {
                        seen.pans.push(pan);
                    }
                    let turn = cataglyph_core::angle::wrap_pi(heading - start.heading);
                    seen.max_turn_deg = seen.max_turn_deg.max(turn.abs().to_degrees());
                    seen.opened |= conn == Connection::Open;
                    seen.turning |= w.abs() > 0.05;
                    drop(seen);
                    std::thread::sleep(Duration::from_millis(10));
                }
            });
        }
        Bench {
            _rt: rt,
            pioneer,
            ptu,
            start,
            seen,
            done,
            _turn: turn,
        }
    }

    /// `navigate_robot` on the simulators with the camera `camera`, to the
    /// bundled lab map's place `goal`.
    fn spawn(&self, camera: &str, goal: &str) -> Child {
        let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/robot-lab.sqlite");
        Command::new(example("navigate_robot"))
            .args(["--robot", self.pioneer.address()])
            .args(["--ptu", self.ptu.address()])
            .args(["--camera", camera, "--focal", "160", "--goal", goal])
            .arg("--map")
            .arg(map)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    }

    /// Runs `navigate_robot` to its end (at most `limit`) with `camera` to
    /// `goal`, printing what it printed and how long it took; its output and
    /// its standard output and error as text.
    fn run(&self, camera: &str, goal: &str, limit: Duration) -> (Output, String, String) {
        let t = Instant::now();
        let out = finish(self.spawn(camera, goal), limit);
        let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
        println!(
            "{stdout}{stderr}navigate_robot: {:.1} s",
            t.elapsed().as_secs_f64()
        );
        (out, stdout, stderr)
    }

    /// Checks that the robot was stopped and its session closed: the
    /// simulator at rest (its decoded velocity 0) and P2OS no longer open.
    fn assert_stopped(&self) {
        assert!(
            self.at_rest(),
            "left moving: {:?}",
            self.pioneer.with(|s| s.velocity())
        );
        assert_ne!(self.pioneer.with(|s| s.connection()), Connection::Open);
    }

    /// Waits until the simulated robot is at rest (its decoded velocity 0),
    /// for at most 3 s; whether it came to rest.
    fn at_rest(&self) -> bool {
        (0..60).any(|_| {
            let now = self.pioneer.now();
            let (v, w) = self.pioneer.with(|s| {
                s.advance(now);
                s.velocity()
            });
            if v == 0.0 && w == 0.0 {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
            false
        })
    }
}

impl Drop for Bench {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        self.pioneer.stop();
        self.ptu.stop();
    }
}

/// The lines of `stderr` that are not OpenCV's own warnings.
fn error_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.contains("[ WARN:"))
        .collect()
}

#[test]
fn navigate_robot_sweeps_the_simulators_and_stops_with_one_line() {
    let bench = Bench::new();
    let dir = common::temp("example-navigate-robot");
    let camera = frames(&dir, 40);
    let (out, stdout, stderr) = bench.run(&camera, "3_8", Duration::from_secs(240));
    bench.done.store(true, Ordering::Relaxed);
    let seen = std::mem::take(&mut *bench.seen.lock().unwrap());
    println!("{seen:?}");

    // It connected to both devices and swept: six views 60 degrees apart,
    // five by the unit and the one behind the robot after a turn (the unit
    // pans +-158.9 degrees).
    assert!(stdout.contains("robot: Sim (Pioneer p2at)"), "{stdout}");
    assert!(
        stdout.contains("ptu: pans -158.9 to 158.9 deg")
            && stdout.contains("a sweep takes 6 views, 1 of them after turning the robot"),
        "{stdout}"
    );
    assert!(seen.opened, "P2OS was never opened");
    for pan in [0, 60, 120, -120, -60] {
        assert!(
            seen.pans.iter().any(|p| (p - pan).abs() <= 1),
            "no view at pan {pan}: {:?}",
            seen.pans
        );
    }
    assert!(
        seen.max_turn_deg > 15.0 && seen.turning,
        "the robot never turned for the view behind it: {seen:?}"
    );
    let (ptu_commands, ptu_errors) = bench.ptu.with(|s| s.commands());
    assert!(
        ptu_commands >= 6 && ptu_errors == 0,
        "{ptu_commands}, {ptu_errors}"
    );

    // Frames that do not follow the pan match no place: the run ends short of
    // the goal, with one line that says why, and no panic.
    assert!(!out.status.success(), "{stdout}");
    let lines = error_lines(&stderr);
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(lines[0].starts_with("navigate_robot: "), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!stdout.contains("reached 3_8"), "{stdout}");

    // The robot was stopped and its session closed: at rest, not open, facing
    // as it did before the sweep (the sweep turns it back).
    assert!(stdout.contains("robot: stopped at"), "{stdout}");
    bench.assert_stopped();
    let end = bench.pioneer.with(|s| s.truth());
    let turned = cataglyph_core::angle::wrap_pi(end.heading - bench.start.heading);
    assert!(turned.abs().to_degrees() < 5.0, "{end:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn navigate_robot_stops_the_robot_on_ctrl_c() {
    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;

    let bench = Bench::new();
    let dir = common::temp("example-navigate-robot-ctrl-c");
    let camera = frames(&dir, 40);
    let child = bench.spawn(&camera, "3_8");
    // Ctrl-C while the robot turns for the view behind it.
    let t = Instant::now();
    while !bench.seen.lock().unwrap().turning {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "the robot never turned"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    kill(Pid::from_raw(child.id() as i32), Signal::SIGINT).unwrap();
    let t = Instant::now();
    let out = finish(child, Duration::from_secs(10));
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    println!(
        "{stdout}{stderr}exit {:.1} s after SIGINT",
        t.elapsed().as_secs_f64()
    );
    assert!(!out.status.success());
    let lines = error_lines(&stderr);
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(lines[0].contains("interrupted"), "{stderr}");
    assert!(stdout.contains("robot: stopped at"), "{stdout}");
    bench.assert_stopped();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn navigate_robot_localises_in_the_lab_from_views_that_follow_the_pan() {
    // Where the views were rendered is place 1_3, where the robot stands: the
    // goal. No homing (a file cannot follow the robot's motion): this checks
    // the sweep's wiring, that the views are taken, ordered, turned into the
    // robot's frame and stitched so that the panorama localises at the place.
    let bench = Bench::new();
    let dir = common::temp("example-navigate-robot-rendered");
    let camera = rendered_frames(&dir, 3);
    let (out, stdout, stderr) = bench.run(&camera, "1_3", Duration::from_secs(240));
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(stdout.contains("localised at 1_3"), "{stdout}");
    assert!(stdout.contains("reached 1_3"), "{stdout}");
    bench.assert_stopped();
    let _ = std::fs::remove_dir_all(&dir);
}
