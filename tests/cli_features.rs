//! End to end: `cataglyph features` and `cataglyph eval homing`.
mod common;

use common::{cataglyph, ok, one_line_error, small_room_grid, temp};

#[test]
fn features_of_a_rendered_panorama() {
    let dir = temp("one");
    let pano = dir.join("p.png");
    let p = pano.to_str().unwrap();
    ok(&cataglyph(&[
        "render",
        "panorama",
        "--world",
        "square-room",
        "--at",
        "2,1.7",
        "--width",
        "720",
        "--rows",
        "180",
        "--out",
        p,
    ]));
    let draw = dir.join("drawn.png");
    let o = cataglyph(&[
        "features",
        "--image",
        p,
        "--detector",
        "mser",
        "--json",
        "--draw",
        draw.to_str().unwrap(),
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let n = v["count"].as_u64().unwrap();
    assert!(n > 50, "{n} features");
    assert_eq!(v["geometry"]["width"], 720);
    for f in v["features"].as_array().unwrap() {
        let az = f["azimuth_deg"].as_f64().unwrap();
        let el = f["elevation_deg"].as_f64().unwrap();
        assert!((0.0..360.0).contains(&az) && el.abs() <= 45.0 + 1e-9);
    }
    let drawn = image::open(&draw).unwrap();
    assert_eq!((drawn.width(), drawn.height()), (720, 180));
    let o = cataglyph(&["features", "--image", p, "--detector", "dog"]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("dog features"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn eval_homing_rows_and_plot() {
    let dir = temp("eval");
    let grid = dir.join("grid");
    ok(&cataglyph(&[
        "render",
        "grid",
        "--world",
        "square-room",
        "--nx",
        "3",
        "--ny",
        "2",
        "--spacing",
        "0.6",
        "--width",
        "720",
        "--rows",
        "120",
        "--vfov",
        "40",
        "--out",
        grid.to_str().unwrap(),
    ]));
    let plot = dir.join("homes.svg");
    let o = cataglyph(&[
        "eval",
        "homing",
        "--dataset",
        grid.to_str().unwrap(),
        "--detector",
        "all",
        "--band",
        "all,lower",
        "--json",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    ok(&o);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        for k in [
            "signal",
            "detector",
            "band",
            "mean",
            "median",
            "std",
            "score",
            "best_home",
            "n",
            "missing",
            "le90",
            "le10",
        ] {
            assert!(!r[k].is_null(), "{k} missing in {r}");
        }
        assert_eq!(r["n"], 30);
        assert!((0.0..=1.0).contains(&r["le90"].as_f64().unwrap()));
    }
    assert!(rows.iter().all(|r| r["signal"] == "alv"));
    assert_eq!(rows[0]["detector"], "mser");
    assert_eq!(rows[1]["band"], "lower");
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.contains("<svg") && svg.contains("polyline"));
    // one home: 5 tasks
    let o = cataglyph(&[
        "eval",
        "homing",
        "--dataset",
        grid.to_str().unwrap(),
        "--home",
        "1_1",
        "--json",
    ]);
    ok(&o);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rows[0]["n"], 5);
    let table = cataglyph(&["eval", "homing", "--dataset", grid.to_str().unwrap()]);
    ok(&table);
    assert!(String::from_utf8_lossy(&table.stdout)
        .starts_with("| signal | detector | band | mean | median |"));
    std::fs::remove_dir_all(dir).unwrap();
}

/// Every homing signal on the same pairs: one row each, and the ALV over
/// matched landmarks homes at least as well as the plain ALV.
#[test]
fn eval_homing_every_signal() {
    let dir = temp("signals");
    let grid = small_room_grid(&dir);
    let o = cataglyph(&[
        "eval",
        "homing",
        "--dataset",
        grid.to_str().unwrap(),
        "--signal",
        "all",
        "--json",
    ]);
    ok(&o);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    let signals: Vec<&str> = rows.iter().map(|r| r["signal"].as_str().unwrap()).collect();
    assert_eq!(
        signals,
        ["alv", "alv-stable", "alv-matched", "scale", "essential"]
    );
    let score = |k: usize| rows[k]["score"].as_f64().unwrap();
    eprintln!("scores: {:?}", (0..5).map(score).collect::<Vec<_>>());
    assert!(rows.iter().all(|r| r["n"] == 72));
    assert!(
        score(2) >= score(0),
        "alv-matched {} < alv {}",
        score(2),
        score(0)
    );
    let table = cataglyph(&[
        "eval",
        "homing",
        "--dataset",
        grid.to_str().unwrap(),
        "--signal",
        "scale,alv",
        "--home",
        "1_1",
    ]);
    ok(&table);
    let text = String::from_utf8_lossy(&table.stdout);
    let first: Vec<&str> = text
        .lines()
        .skip(2)
        .map(|l| l.split(" | ").next().unwrap())
        .collect();
    assert_eq!(first, ["| scale", "| alv"], "{text}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// Issue 14: Table 4 of the stable ALV against the paper's ALV in the
/// paper's three rooms (the grids of `scripts/evaluation.sh`, MSER, +-20
/// and +-10 degrees): the stable ALV scores higher in both bands of the
/// square room and the corridor and in the +-20 band of the lab, and within
/// 0.01 of the ALV in the lab's +-10 band (docs/evaluation.md).
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 3 minutes in release); make eval-homing"]
fn table_4_the_stable_alv_against_the_alv() {
    let dir = temp("table-4");
    for (world, grid_args) in common::PAPER_ROOMS {
        let grid = dir.join(world);
        let mut args = vec![
            "render",
            "grid",
            "--world",
            world,
            "--out",
            grid.to_str().unwrap(),
        ];
        args.extend_from_slice(&grid_args);
        ok(&cataglyph(&args));
        let o = cataglyph(&[
            "eval",
            "homing",
            "--dataset",
            grid.to_str().unwrap(),
            "--detector",
            "mser",
            "--signal",
            "alv,alv-stable",
            "--band",
            "deg:20,deg:10",
            "--json",
        ]);
        ok(&o);
        let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
        let score = |signal: &str, band: &str| {
            rows.iter()
                .find(|r| r["signal"] == signal && r["band"] == band)
                .and_then(|r| r["score"].as_f64())
                .unwrap()
        };
        for band in ["deg:20", "deg:10"] {
            let (plain, stable) = (score("alv", band), score("alv-stable", band));
            println!("{world} {band}: alv {plain:.4}, alv-stable {stable:.4}");
            if world == "robot-lab" && band == "deg:10" {
                assert!(
                    stable > plain - 0.01,
                    "{world} {band}: {stable} against {plain}"
                );
            } else {
                assert!(stable > plain, "{world} {band}: {stable} against {plain}");
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_input_is_one_clear_line() {
    let dir = temp("bad");
    let junk = dir.join("junk.png");
    std::fs::write(&junk, b"no image here").unwrap();
    let small = dir.join("small.png");
    image::GrayImage::new(40, 20).save(&small).unwrap();
    let geo = dir.join("geo.json");
    std::fs::write(&geo, r#"{"geometry": {"kind": "cylindrical", "width": 720, "rows": 180, "focal": 100, "horizon_row": 90}}"#).unwrap();
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("dataset.json"), r#"{"geometry": {"kind": "cylindrical", "width": 720, "rows": 180, "focal": 100, "horizon_row": 90}}"#).unwrap();
    std::fs::write(
        empty.join("database_entries.csv"),
        "X [mm], Y [mm], Z [mm], Heading [degrees], Filename\n",
    )
    .unwrap();
    let (j, s, g, e) = (
        junk.to_str().unwrap(),
        small.to_str().unwrap(),
        geo.to_str().unwrap(),
        empty.to_str().unwrap(),
    );
    let cases: &[(&[&str], &str)] = &[
        (&["features", "--image", j], "cannot read"),
        (&["features", "--image", "no-such.png"], "no such file"),
        (&["features", "--image", s, "--geometry", g], "720 x 180"),
        (
            &["features", "--image", s, "--detector", "harris"],
            "unknown detector",
        ),
        (&["eval", "homing", "--dataset", e], "no image"),
        (
            &["eval", "homing", "--dataset", e, "--band", "middle"],
            "elevation band",
        ),
        (
            &["eval", "homing", "--dataset", "no-such-dir"],
            "no-such-dir",
        ),
        (
            &["eval", "homing", "--dataset", e, "--signal", "compass"],
            "homing signal 'compass'",
        ),
        (
            &["eval", "homing", "--dataset", e, "--signal", ""],
            "homing signal ''",
        ),
    ];
    for (args, word) in cases {
        one_line_error(args, word);
    }
    // A folder without dataset.json: the OS error is said once.
    let line = one_line_error(
        &["eval", "homing", "--dataset", dir.to_str().unwrap()],
        "dataset.json",
    );
    assert_eq!(
        line.to_lowercase().matches("no such file").count(),
        1,
        "{line}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}
