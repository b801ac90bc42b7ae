//! `cataglyph navigate` end to end: the summary, the trace and the plot, bad
//! input as one error line, and Ctrl-C stopping the robot.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use common::{cataglyph, map_build, mirror_grid, ok, one_line_error, small_room_grid, temp};

const MAP: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/robot-lab.sqlite");

#[test]
fn a_short_navigation_prints_its_summary_trace_and_plot() {
    let dir = temp("navigate");
    let (trace, plot) = (dir.join("trace.json"), dir.join("nav.svg"));
    let out = cataglyph(&[
        "navigate",
        "--map",
        MAP,
        "--goal",
        "1_2",
        "--start",
        "6.3,2.05,120",
        "--json",
        "--trace",
        trace.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    ok(&out);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["reached"], true, "{summary}");
    let d = summary["final_distance_m"].as_f64().unwrap();
    assert!(d < 0.3, "{d}");
    let path: Vec<&str> = summary["path"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(path.first(), Some(&"0_1"));
    assert_eq!(path.last(), Some(&"1_2"));
    for leg in summary["legs"].as_array().unwrap() {
        for key in ["from", "to", "steps", "seconds", "confirmed"] {
            assert!(leg.get(key).is_some(), "{leg}");
        }
    }
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    assert!(trace["trajectory"].as_array().unwrap().len() > 10);
    assert!(trace["events"]
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e["event"] == "reached"));
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("1_2"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A robot with a camera under a mirror: a map built from rendered mirror
/// images of `vardy-lab` (its 480 x 480 ring images), and the simulated robot,
/// started turned away from the map's heading, taking the same ring images.
#[test]
fn a_mirror_camera_navigates_on_a_map_of_mirror_images() {
    let dir = temp("navigate-mirror");
    let map = dir.join("mirror.sqlite");
    ok(&map_build(&mirror_grid(&dir, 3, 3, 0.9), &map, &[]));
    let map = map.to_str().unwrap();
    let out = cataglyph(&[
        "navigate",
        "--map",
        map,
        "--goal",
        "2_2",
        "--start",
        "1.5,1.3,30",
        "--json",
    ]);
    ok(&out);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["reached"], true, "{summary}");
    let d = summary["final_distance_m"].as_f64().unwrap();
    assert!(d < 0.3, "{d}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_one_error_line() {
    one_line_error(&["navigate", "--map", MAP, "--goal", "9_9"], "9_9");
    one_line_error(
        &[
            "navigate", "--map", MAP, "--goal", "1_2", "--robot", "roomba",
        ],
        "--robot",
    );
    one_line_error(
        &["navigate", "--map", MAP, "--goal", "1_2", "--start", "1,2"],
        "X,Y,HEADING",
    );
    one_line_error(
        &["navigate", "--map", "no/such.sqlite", "--goal", "1_2"],
        "no/such.sqlite",
    );
    one_line_error(
        &[
            "navigate", "--map", MAP, "--goal", "1_2", "--homing", "magic",
        ],
        "magic",
    );
    // Inside a desk: the simulated robot refuses the start.
    one_line_error(
        &[
            "navigate",
            "--map",
            MAP,
            "--goal",
            "1_2",
            "--start",
            "1.0,1.5,0",
        ],
        "start",
    );
    // The robot needs its camera; a focal length belongs to a camera on a
    // pan-tilt unit, and such a camera needs one. All before anything connects.
    let robot = [
        "navigate",
        "--map",
        MAP,
        "--goal",
        "1_2",
        "--robot",
        "p2os:/dev/null",
    ];
    one_line_error(&robot, "--camera");
    let with = |extra: &[&'static str]| [&robot[..], extra].concat();
    one_line_error(&with(&["--camera", "0", "--focal", "500"]), "--ptu");
    one_line_error(&with(&["--camera", "0", "--ptu", "/dev/null"]), "--focal");
    one_line_error(
        &with(&["--camera", "0", "--ptu", "/dev/null", "--focal=-3"]),
        "--focal",
    );
}

/// Issue 14: `--homing alv-stable` on a map without stability marks (one
/// built without edges has none, as has one built before the marks) is one
/// error line that says to rebuild it, before the robot moves.
#[test]
fn the_stable_alv_on_a_map_without_marks_says_to_rebuild_it() {
    let dir = temp("no-marks");
    let map = dir.join("bare.sqlite");
    let built = map_build(&small_room_grid(&dir), &map, &["--edges", "none"]);
    ok(&built);
    assert!(
        String::from_utf8_lossy(&built.stderr).contains("alv-stable cannot use it"),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let e = one_line_error(
        &[
            "navigate",
            "--map",
            map.to_str().unwrap(),
            "--goal",
            "1_1",
            "--homing",
            "alv-stable",
        ],
        "rebuild",
    );
    assert!(e.contains("alv-stable"), "{e}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// Ctrl-C during a navigation through the P2OS driver: the robot is sent STOP
/// and the simulator behind the pseudo-terminal comes to rest.
#[test]
fn ctrl_c_stops_the_robot() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_cataglyph"))
        .args([
            "navigate",
            "--map",
            MAP,
            "--goal",
            "3_8",
            "--start",
            "6.3,1.05,0",
            "--robot",
            "sim-p2os",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the robot is under way: the first leg has ended.
    let stdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let leg = lines
        .by_ref()
        .map_while(Result::ok)
        .find(|l| l.starts_with("leg "));
    assert!(leg.is_some(), "no leg before the output ended");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("interrupted: the robot was sent STOP"),
        "{err}"
    );
    assert!(err.contains("pioneer simulator: at rest"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `eval navigate`: seeded pairs over the map, a row with the misses by
/// cause and every run's details; the same seed gives the same pairs.
#[test]
fn eval_navigate_reports_its_runs_and_their_causes() {
    let args = [
        "eval", "navigate", "--map", MAP, "--runs", "2", "--seed", "5", "--json",
    ];
    let out = cataglyph(&args);
    ok(&out);
    let row: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(row["world"], "robot-lab");
    assert_eq!(row["runs"], 2);
    let details = row["details"].as_array().unwrap();
    assert_eq!(details.len(), 2);
    let misses: u64 = row["failures_by_cause"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(row["reached"].as_u64().unwrap() + misses, 2);
    for d in details {
        assert!(d["edges"].as_u64().unwrap() >= 4, "{d}");
        assert_eq!(d["reached"], d["final_m"].as_f64().unwrap() <= 0.3);
        assert_eq!(d["cause"].is_null(), d["reached"].as_bool().unwrap(), "{d}");
        for k in ["median_final_m", "p90_final_m", "median_path_ratio"] {
            assert!(row[k].as_f64().unwrap().is_finite(), "{k}");
        }
        assert!(d["recoveries"].is_object(), "{d}");
    }
    // The sonar is on by default: every step says what it made of it.
    assert!(row["detours"].is_u64() && row["recoveries"].is_object());
    // The lines on stderr name each run.
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.lines().filter(|l| l.contains(" run ")).count(),
        2,
        "{err}"
    );
    one_line_error(&["eval", "navigate", "--map", MAP, "--runs", "0"], "--runs");
    // Blind and without recovery, as the loop was before issue 17's item 6:
    // the same pairs, no recovery tried (a replan round a failed leg, the
    // loop's own, would still say `other-neighbour`).
    let mut blind = args.to_vec();
    blind.extend(["--no-sonar", "--no-recovery"]);
    let out = cataglyph(&blind);
    ok(&out);
    let row: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(row["detours"], 0);
    let tried: Vec<&String> = row["recoveries"]
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| *k != "other-neighbour")
        .collect();
    assert!(tried.is_empty(), "{tried:?}");
}
