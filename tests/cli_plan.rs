//! End to end: `cataglyph plan` on a map written through the library: a
//! route by names and by `#ID`, its JSON, an unknown place and a goal in
//! another part of the graph.
mod common;

use common::{cataglyph, ok, one_line_error, temp};

use std::path::{Path, PathBuf};

use cataglyph_core::{PlaceId, Pose2};
use cataglyph_map::{MapWriter, NewPlace, Provenance};

/// A 3 x 2 grid of places 0.5 m apart named `x_y` (ids 0-5, row by row),
/// joined to their four neighbours, plus a place `island` (id 6) joined to
/// nothing.
fn write_map(dir: &Path) -> PathBuf {
    let path = dir.join("grid.sqlite");
    let mut w = MapWriter::create(&path, &Provenance::new("mser", serde_json::json!({}))).unwrap();
    for i in 0..6u32 {
        let (x, y) = (i % 3, i / 3);
        let place = NewPlace::new(format!("{x}_{y}"), Vec::new()).with_pose(Pose2::new(
            f64::from(x) * 0.5,
            f64::from(y) * 0.5,
            0.0,
        ));
        assert_eq!(w.add_place(&place).unwrap(), PlaceId(i));
    }
    w.add_place(&NewPlace::new("island", Vec::new()).with_pose(Pose2::new(5.0, 5.0, 0.0)))
        .unwrap();
    for (a, b) in [(0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)] {
        w.add_edge(PlaceId(a), PlaceId(b), Some(0.5)).unwrap();
    }
    w.finish().unwrap();
    path
}

#[test]
fn plan_prints_the_route_by_names_and_as_json() {
    let dir = temp("plan-route");
    let map = write_map(&dir);
    let map = map.to_str().unwrap();

    let out = cataglyph(&["plan", "--map", map, "--from", "0_0", "--to", "2_1"]);
    ok(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    // Ties go to the lowest ids: along row 0, then up.
    assert_eq!(text, "0_0 -> 1_0 -> 2_0 -> 2_1\n1.500 m, 3 legs\n");

    let out = cataglyph(&[
        "plan", "--map", map, "--from", "#5", "--to", "0_1", "--json",
    ]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["path"], serde_json::json!(["2_1", "1_1", "0_1"]));
    assert_eq!(v["ids"], serde_json::json!([5, 4, 3]));
    assert_eq!(v["length_m"], 1.0);

    let out = cataglyph(&[
        "plan", "--map", map, "--from", "1_1", "--to", "#4", "--json",
    ]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["ids"], serde_json::json!([4]));
    assert_eq!(v["length_m"], 0.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_places_and_unreachable_goals_are_one_line_errors() {
    let dir = temp("plan-errors");
    let map = write_map(&dir);
    let map = map.to_str().unwrap();
    let code = |args: &[&str]| cataglyph(args).status.code();

    let args = ["plan", "--map", map, "--from", "0_0", "--to", "kitchen"];
    one_line_error(&args, "no place named 'kitchen'");
    assert_eq!(code(&args), Some(1));

    let args = ["plan", "--map", map, "--from", "#42", "--to", "0_0"];
    one_line_error(&args, "no place 42");
    assert_eq!(code(&args), Some(1));

    let args = ["plan", "--map", map, "--from", "0_0", "--to", "island"];
    let line = one_line_error(&args, "different parts of the graph");
    assert!(
        line.contains("no path from place 0 (0_0) to place 6 (island)"),
        "{line}"
    );
    assert_eq!(code(&args), Some(1));

    let missing = dir.join("missing.sqlite");
    let args = [
        "plan",
        "--map",
        missing.to_str().unwrap(),
        "--from",
        "0_0",
        "--to",
        "1_0",
    ];
    one_line_error(&args, "no such map file");
    assert_eq!(code(&args), Some(1));
    std::fs::remove_dir_all(&dir).unwrap();
}
