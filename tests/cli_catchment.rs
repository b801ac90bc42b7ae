//! End to end: `cataglyph eval catchment` on the bundled square-room map, and
//! (ignored, asserting) the return ratio of every place of the bundled maps.
mod common;

use common::{cataglyph, ok, one_line_error, temp};

#[test]
fn catchment_rows_and_plot() {
    let dir = temp("catchment");
    let svg = dir.join("catchment.svg");
    let out = cataglyph(&[
        "eval",
        "catchment",
        "--map",
        "maps/square-room.sqlite",
        "--places",
        "2_1",
        "--radius",
        "0.5",
        "--per-ring",
        "2",
        "--signal",
        "alv-matched",
        "--json",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    ok(&out);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    // One row for the place and one for all, of the one signal.
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert_eq!(rows[0]["place"], "2_1");
    assert_eq!(rows[1]["place"], "all");
    for r in &rows {
        assert_eq!(r["signal"], "alv-matched");
        assert_eq!(r["starts"], 4, "two rings of two starts, all on free floor");
        let ratio = r["return_ratio"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&ratio));
        for k in ["returned", "mean_path_ratio", "mean_steps"] {
            assert!(r.get(k).is_some(), "{k} missing in {r}");
        }
    }
    // Half a metre from a place of the square room, the matched ALV returns.
    assert!(rows[1]["returned"].as_u64().unwrap() >= 3, "{rows:?}");
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(drawn.contains("<svg") && drawn.contains("catchment of 2_1"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn catchment_refuses_bad_input() {
    let map = "maps/square-room.sqlite";
    one_line_error(
        &["eval", "catchment", "--map", map, "--signal", "compass"],
        "compass",
    );
    one_line_error(
        &["eval", "catchment", "--map", map, "--radius", "-1"],
        "radius",
    );
    one_line_error(
        &["eval", "catchment", "--map", map, "--per-ring", "0"],
        "start per ring",
    );
    one_line_error(
        &["eval", "catchment", "--map", map, "--places", "9_9"],
        "9_9",
    );
    one_line_error(
        &["eval", "catchment", "--map", map, "--plot-place", "2_1"],
        "--plot",
    );
}

/// The return ratio over every place of `map` of each of `signals`
/// (comma-separated, in that order), over rings 0.25 to 1.5 m with
/// `per_ring` starts each.
///
/// With the eight-point model: the return ratios of docs/evaluation.md were
/// measured with it (2026-12-22), before the navigation's default became
/// the flat-world model.
fn return_ratios(map: &str, signals: &str, per_ring: &str) -> Vec<f64> {
    return_ratios_with(map, signals, per_ring, "eight-point")
}

/// [`return_ratios`] with the geometry model `model` verifying the
/// arrivals.
fn return_ratios_with(map: &str, signals: &str, per_ring: &str, model: &str) -> Vec<f64> {
    let out = cataglyph(&[
        "eval",
        "catchment",
        "--map",
        map,
        "--signal",
        signals,
        "--per-ring",
        per_ring,
        "--model",
        model,
        "--json",
    ]);
    ok(&out);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let ratios: Vec<f64> = signals
        .split(',')
        .map(|signal| {
            rows.iter()
                .find(|r| r["place"] == "all" && r["signal"] == signal)
                .unwrap()["return_ratio"]
                .as_f64()
                .unwrap()
        })
        .collect();
    println!("{map}: return ratio of {signals}: {ratios:.3?}");
    ratios
}

/// `alv-matched` against `alv`, four starts per ring (24 per place): the
/// issue's targets (the matched ALV at least 0.95 in the square room and the
/// robot lab; the plain ALV below it).
fn matched_and_plain(map: &str) -> (f64, f64) {
    let r = return_ratios(map, "alv-matched,alv", "4");
    (r[0], r[1])
}

#[test]
#[ignore = "a measurement for docs/evaluation.md (about 30 minutes in release); make eval-catchment"]
fn return_ratio_in_the_square_room() {
    let (matched, plain) = matched_and_plain("maps/square-room.sqlite");
    assert!(matched >= 0.95, "alv-matched {matched}");
    assert!(plain <= matched, "alv {plain} above alv-matched {matched}");
}

#[test]
#[ignore = "a measurement for docs/evaluation.md (about two hours in release); make eval-catchment"]
fn return_ratio_in_the_robot_lab() {
    let (matched, plain) = matched_and_plain("maps/robot-lab.sqlite");
    assert!(matched >= 0.95, "alv-matched {matched}");
    assert!(plain <= matched, "alv {plain} above alv-matched {matched}");
}

/// Issue 14: the stable ALV returns from more starts than the paper's ALV
/// in the square room (two starts per ring, 167 on free floor round the
/// bundled map's 18 places; measured 2026-12-22: 0.539 against 0.365,
/// docs/evaluation.md).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 30 minutes in release); make eval-catchment"]
fn the_stable_alv_returns_more_often_than_the_alv_in_the_square_room() {
    let r = return_ratios("maps/square-room.sqlite", "alv-stable,alv", "2");
    assert!(r[0] > r[1], "alv-stable {}, alv {}", r[0], r[1]);
}

/// Issue 14: the matched ALV's return ratio over every place of vardy-lab's
/// mirror grid (10 x 17 at 0.3 m, 170 places, built as docs/evaluation.md
/// says), one start per ring (921 on free floor), with the flat-world model
/// of the navigation's default: at least 0.95 (measured 2026-12-22: 916 of
/// 921, 0.995; this test 0.995 in 659 s).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 11 minutes in release); make eval-catchment"]
fn return_ratio_in_vardy_lab() {
    let dir = temp("catchment-vardy");
    let grid = common::mirror_grid(&dir, 10, 17, 0.3);
    let map = dir.join("vardy-lab.sqlite");
    ok(&common::map_build(
        &grid,
        &map,
        &["--detector", "mser", "--edges", "grid"],
    ));
    let r = return_ratios_with(map.to_str().unwrap(), "alv-matched", "1", "planar");
    assert!(r[0] >= 0.95, "alv-matched {}", r[0]);
    let _ = std::fs::remove_dir_all(&dir);
}
