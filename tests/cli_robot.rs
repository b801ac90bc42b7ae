//! End to end: the `cataglyph robot` and `cataglyph ptu` verbs against the
//! simulators, as a user runs them; Ctrl-C and a killed client included.
mod common;

use common::cataglyph;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cataglyph_robot::sim_link::spawn_tcp;
use cataglyph_robot::sim_pioneer::{Connection, PioneerSim, PioneerSimConfig};
use cataglyph_robot::tokio;

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// `robot sim` in its own process: the addresses it prints.
struct SimProcess {
    child: Child,
    robot: String,
    ptu: String,
}

impl SimProcess {
    fn start() -> SimProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_cataglyph"))
            .args(["robot", "sim", "--tcp", "0", "--ptu-pty"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut next = || lines.next().unwrap().unwrap();
        let robot = next().strip_prefix("pioneer ").unwrap().to_string();
        let ptu = next().strip_prefix("ptu ").unwrap().to_string();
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
    let sim = SimProcess::start();
    assert!(sim.robot.starts_with("tcp://127.0.0.1:"), "{}", sim.robot);
    assert!(sim.ptu.starts_with("/dev/"), "{}", sim.ptu);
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
    let out = cataglyph(&[
        "ptu", "goto", "--port", &sim.ptu, "--pan", "30", "--tilt", "-5",
    ]);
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
