//! End to end: the `cataglyph robot` and `cataglyph ptu` verbs against the
//! simulators, as a user runs them; Ctrl-C and a killed client included.
mod common;

use common::cataglyph;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use std::sync::Arc;

use cataglyph_core::angle::wrap_pi;
use cataglyph_robot::sim_link::{spawn_pty, spawn_tcp};
use cataglyph_robot::sim_pioneer::{Connection, PioneerSim, PioneerSimConfig};
use cataglyph_robot::sim_ptu::PtuSim;
use cataglyph_robot::{P2osConfig, P2osRobot, Ptu46, PtuConfig};

use common::runtime;

/// `robot sim` in its own process: the addresses it prints.
struct SimProcess {
    child: Child,
    robot: String,
    /// The unit's address, when `--ptu-pty` asked for one.
    ptu: Option<String>,
}

impl SimProcess {
    /// `robot sim --tcp 0` with `more` arguments.
    fn start(more: &[&str]) -> SimProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_cataglyph"))
            .args(["robot", "sim", "--tcp", "0"])
            .args(more)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut next = || lines.next().unwrap().unwrap();
        let robot = next().strip_prefix("pioneer ").unwrap().to_string();
        let ptu = more
            .contains(&"--ptu-pty")
            .then(|| next().strip_prefix("ptu ").unwrap().to_string());
        SimProcess { child, robot, ptu }
    }
}

impl Drop for SimProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn status_drive_and_ptu_goto_against_the_simulators() {
    let sim = SimProcess::start(&["--ptu-pty"]);
    let ptu = sim.ptu.clone().unwrap();
    assert!(sim.robot.starts_with("tcp://127.0.0.1:"), "{}", sim.robot);
    assert!(ptu.starts_with("/dev/"), "{ptu}");
    let out = cataglyph(&["robot", "status", "--port", &sim.robot]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("Sim (Pioneer p2at)"), "{text}");
    assert!(text.contains("13.0 V"), "{text}");
    let out = cataglyph(&[
        "robot",
        "drive",
        "--port",
        &sim.robot,
        "--forward",
        "0.3",
        "--turn",
        "-45",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["x_m"].as_f64().unwrap() > 0.29, "{v}");
    assert!(
        (v["heading_deg"].as_f64().unwrap() + 45.0).abs() < 2.5,
        "{v}"
    );
    let out = cataglyph(&["ptu", "goto", "--port", &ptu, "--pan", "30", "--tilt", "-5"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let pan: f64 = text.split_whitespace().nth(1).unwrap().parse().unwrap();
    // One position of the unit is 0.0514 degrees.
    assert!((pan - 30.0).abs() < 0.06, "{text}");
}

#[test]
fn bad_input_is_one_clear_line_and_a_failure() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["robot", "status", "--port", "/dev/cataglyph-none"],
            "no such device",
        ),
        (&["robot", "status", "--port", "udp://x:1"], "bad address"),
        (
            &["ptu", "goto", "--port", "/dev/cataglyph-none", "--pan", "1"],
            "no such device",
        ),
        (
            &[
                "robot",
                "drive",
                "--port",
                "tcp://127.0.0.1:9",
                "--speed",
                "5",
            ],
            "--speed",
        ),
        (&["robot", "sim", "--corrupt", "2"], "--corrupt"),
    ];
    for (args, word) in cases {
        let t = Instant::now();
        let out = cataglyph(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(word),
            "{args:?}: {err}"
        );
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}

/// Runs `robot drive` against a simulator in this process, then `signal`s it.
fn drive_then(signal: &str) -> (std::process::ExitStatus, String, Duration, Connection) {
    let rt = runtime();
    let sim = rt.block_on(async {
        let robot = PioneerSim::new(PioneerSimConfig::default()).unwrap();
        spawn_tcp(robot, "127.0.0.1:0", 41).await.unwrap()
    });
    let mut child = Command::new(env!("CARGO_BIN_EXE_cataglyph"))
        .args([
            "robot",
            "drive",
            "--port",
            sim.address(),
            "--forward",
            "5",
            "--speed",
            "0.4",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while sim.with(|d| d.velocity().0) < 0.3 {
        assert!(t.elapsed() < Duration::from_secs(20), "never drove");
        std::thread::sleep(Duration::from_millis(20));
    }
    let sent = sim.now();
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let status = child.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    let t = Instant::now();
    while sim.with(|d| d.rest_since()).is_none() {
        assert!(t.elapsed() < Duration::from_secs(10), "robot never stopped");
        std::thread::sleep(Duration::from_millis(20));
    }
    let stopped = sim.with(|d| d.rest_since()).unwrap();
    let conn = sim.with(|d| d.connection());
    (status, err, stopped.saturating_sub(sent), conn)
}

#[test]
fn ctrl_c_sends_stop_and_close() {
    let (status, err, latency, conn) = drive_then("-INT");
    assert!(!status.success());
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(conn, Connection::Idle, "CLOSE arrived");
    // STOP decelerates at 0.3 m/s^2 from 0.4 m/s or less.
    assert!(latency < Duration::from_secs(2), "{latency:?}");
}

#[test]
fn a_killed_client_leaves_the_robot_to_its_watchdog() {
    let (status, _, latency, conn) = drive_then("-KILL");
    assert!(!status.success());
    assert_eq!(conn, Connection::Open, "nobody said CLOSE");
    eprintln!(
        "robot at rest {:.2} s after its client was killed",
        latency.as_secs_f64()
    );
    assert!(latency <= Duration::from_millis(2500), "{latency:?}");
}

/// `robot drive --forward D --turn A` against the Pioneer simulator on a
/// pseudo-terminal, with the P2AT's accelerations (300 mm/s^2 both ways, 100
/// deg/s^2): every drive from 0.1 to 2 m, either way, ends within 1 cm and
/// every turn within 1 degree of what was asked, on the simulator's truth.
#[test]
fn drive_ends_where_it_was_asked_on_the_truth() {
    let rt = runtime();
    let mut cases: Vec<(f64, f64)> = Vec::new();
    for d in [0.1, 0.5, 1.0, 2.0] {
        for a in [90.0, -45.0, 180.0] {
            cases.push((d, a));
        }
    }
    cases.extend([(-0.5, 90.0), (-1.0, -45.0), (0.3, 0.0)]);
    // All at once: each drive has its own simulator and its own process.
    let runs: Vec<_> = cases
        .iter()
        .enumerate()
        .map(|(k, &(d, a))| {
            let sim = {
                let _inside = rt.enter();
                spawn_pty(
                    PioneerSim::new(PioneerSimConfig::default()).unwrap(),
                    60 + k as u64,
                )
                .unwrap()
            };
            let child = Command::new(env!("CARGO_BIN_EXE_cataglyph"))
                .args(["robot", "drive", "--port", sim.address(), "--json"])
                .arg(format!("--forward={d}"))
                .arg(format!("--turn={a}"))
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            (d, a, sim, child)
        })
        .collect();
    for (d, a, sim, child) in runs {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "--forward {d} --turn {a}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let truth = sim.with(|s| s.truth());
        let (dx, dy) = (truth.x - d, truth.y);
        let turned = wrap_pi(truth.heading - a.to_radians()).to_degrees();
        eprintln!(
            "--forward {d} --turn {a}: {:+.1} mm along, {:+.1} mm across, {turned:+.2} degrees",
            dx * 1000.0,
            dy * 1000.0
        );
        assert!(dx.hypot(dy) <= 0.01, "--forward {d}: ended at {truth:?}");
        assert!(turned.abs() <= 1.0, "--turn {a}: ended at {truth:?}");
        // The odometry it printed is the simulator's, to its units.
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let odo = sim.with(|s| s.odometry());
        assert!((v["x_m"].as_f64().unwrap() - odo.x).abs() < 0.002, "{v}");
    }
}

/// `robot sim --ptu-aux`: the robot's AUX port carries a PTU-46, which the
/// driver reaches through P2OS.
#[test]
fn sim_with_a_ptu_on_the_aux_port() {
    let sim = SimProcess::start(&["--ptu-aux"]);
    let rt = runtime();
    let pan = rt.block_on(async {
        let robot = Arc::new(
            P2osRobot::connect(&sim.robot, P2osConfig::default())
                .await
                .unwrap(),
        );
        let mut ptu = Ptu46::over_aux(robot.clone(), PtuConfig::default())
            .await
            .unwrap();
        ptu.goto_deg(-60.0, 10.0).await.unwrap();
        let (pan, _) = ptu.position_deg().await.unwrap();
        robot.shutdown().await.unwrap();
        pan
    });
    drop(sim);
    // One position of the unit is 0.0514 degrees.
    assert!((pan + 60.0).abs() < 0.06, "{pan}");
    // The simulators' own handle tells where the unit points, for a camera.
    let sim = {
        let _inside = rt.enter();
        let cfg = PioneerSimConfig {
            aux_ptu: Some(Default::default()),
            ..PioneerSimConfig::default()
        };
        spawn_pty(PioneerSim::new(cfg).unwrap(), 3).unwrap()
    };
    assert_eq!(
        sim.with(|s| s.aux_ptu().map(PtuSim::pan_tilt)),
        Some((0.0, 0.0))
    );
}
