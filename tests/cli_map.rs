//! End to end: `cataglyph map info` and `cataglyph map export` on a map written
//! through the library, and on files that are not maps.
mod common;

use common::{cataglyph, map_build, ok, one_line_error, small_room_grid, temp};

use std::path::PathBuf;

use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Pose2};
use cataglyph_map::{MapWriter, NewPlace, Provenance};

/// Three places on a line, 0.5 m apart, each with two features.
fn write_map(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("line.sqlite");
    let mut w = MapWriter::create(
        &path,
        &Provenance::new("mser", serde_json::json!({"delta": 5})),
    )
    .unwrap();
    for i in 0..3u32 {
        let features = vec![
            Feature {
                bearing: Bearing::new(std::f64::consts::FRAC_PI_2, 0.1),
                scale: 0.01,
                strength: None,
                descriptor: Some(Descriptor(vec![f32::from(i as u8); 128])),
            },
            Feature::at(Bearing::horizontal(std::f64::consts::PI)),
        ];
        let place = NewPlace::new(format!("{i}_0"), features)
            .with_pose(Pose2::new(
                f64::from(i) * 0.5,
                0.0,
                std::f64::consts::FRAC_PI_2,
            ))
            .with_image(format!("{i}_0.png"));
        w.add_place(&place).unwrap();
    }
    w.add_edge(PlaceId(0), PlaceId(1), Some(0.5)).unwrap();
    w.add_edge(PlaceId(1), PlaceId(2), Some(0.5)).unwrap();
    w.finish().unwrap();
    path
}

#[test]
fn info_prints_the_table_and_json() {
    let dir = temp("info");
    let map = write_map(&dir);
    let out = cataglyph(&["map", "info", map.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("places               3 (3 with a pose, 0 with a strip)"),
        "{text}"
    );
    assert!(
        text.contains("features             6 (3 with a descriptor)"),
        "{text}"
    );
    assert!(text.contains("detector             mser"), "{text}");
    assert!(text.contains("stability            none"), "{text}");

    let out = cataglyph(&["map", "info", map.to_str().unwrap(), "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["places"], 3);
    assert_eq!(v["edges"], 2);
    assert_eq!(v["descriptor_length"], 128);
    assert_eq!(v["provenance"]["parameters"]["delta"], 5);
    assert_eq!(v["extent"], serde_json::json!([0.0, 0.0, 1.0, 0.0]));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_the_whole_map_in_degrees() {
    let dir = temp("export");
    let map = write_map(&dir);
    let json = dir.join("line.json");
    let out = cataglyph(&[
        "map",
        "export",
        map.to_str().unwrap(),
        "--out",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["format"], "cataglyph-map");
    assert_eq!(v["schema_version"], 2);
    let places = v["places"].as_array().unwrap();
    assert_eq!(places.len(), 3);
    assert_eq!(places[2]["name"], "2_0");
    assert_eq!(places[2]["image"], "2_0.png");
    assert_eq!(places[2]["pose"]["x"], 1.0);
    assert!((places[2]["pose"]["heading_deg"].as_f64().unwrap() - 90.0).abs() < 1e-9);
    let f = &places[1]["features"];
    assert!((f[0]["azimuth_deg"].as_f64().unwrap() - 90.0).abs() < 1e-9);
    assert_eq!(f[0]["descriptor"].as_array().unwrap().len(), 128);
    assert_eq!(f[0]["descriptor"][0], 1.0);
    assert!(f[1].get("descriptor").is_none());
    assert_eq!(
        v["edges"][1],
        serde_json::json!({"a": 1, "b": 2, "weight": 0.5})
    );
    assert!(v["vocabulary"].is_null());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_maps_and_paths_are_one_clear_line() {
    let dir = temp("bad");
    let map = write_map(&dir);
    let noise = dir.join("noise.sqlite");
    std::fs::write(
        &noise,
        (0..5000u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let missing = dir.join("missing.sqlite");
    let nowhere = dir.join("no-such-dir").join("x.json");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["map", "info", missing.to_str().unwrap()],
            "no such map file",
        ),
        (
            vec!["map", "info", noise.to_str().unwrap()],
            "not a Cataglyph map",
        ),
        (
            vec!["map", "export", noise.to_str().unwrap(), "--out", "x.json"],
            "not a Cataglyph map",
        ),
        (
            vec![
                "map",
                "export",
                map.to_str().unwrap(),
                "--out",
                nowhere.to_str().unwrap(),
            ],
            "x.json",
        ),
        (vec!["map", "export", map.to_str().unwrap()], "required"),
    ];
    for (args, word) in cases {
        one_line_error(&args, word);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn build_makes_a_map_of_a_rendered_grid() {
    let dir = temp("build");
    let grid = small_room_grid(&dir);
    let map = dir.join("room.sqlite");
    let build = |out: &std::path::Path, extra: &[&str]| map_build(&grid, out, extra);
    let o = build(&map, &[]);
    ok(&o);
    assert!(o.stdout.is_empty());
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(
        said.contains("9 places") && said.contains("12 edges"),
        "{said}"
    );

    let info = cataglyph(&["map", "info", map.to_str().unwrap(), "--json"]);
    ok(&info);
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(v["places"], 9);
    assert_eq!(v["places_with_pose"], 9);
    assert_eq!(v["edges"], 12, "the grid's four-neighbour edges");
    assert_eq!(v["descriptor_length"], 128);
    assert_eq!(v["features"], v["described_features"]);
    assert!(v["features"].as_u64().unwrap() > 9 * 50, "{v}");
    assert!(v["vocabulary_words"].as_u64().unwrap() > 10, "{v}");
    // Issue 14: the features seen again from a neighbour are marked stable,
    // some but not all, and the model that predicts the mark is stored.
    let stable = v["stable_features"].as_u64().unwrap();
    assert!(
        stable > 0 && stable < v["features"].as_u64().unwrap(),
        "{v}"
    );
    assert_eq!(v["stability_model"], true);
    assert!(said.contains("features stable"), "{said}");
    let p = &v["provenance"];
    assert_eq!(p["detector"], "mser");
    assert_eq!(p["parameters"]["extractor"]["detector"]["mser"]["delta"], 5);
    assert_eq!(p["parameters"]["dataset"]["geometry"]["width"], 720);
    assert_eq!(p["parameters"]["camera_height"], 1.0);
    assert_eq!(p["parameters"]["edges"], "grid");
    let text = cataglyph(&["map", "info", map.to_str().unwrap()]);
    ok(&text);
    assert!(String::from_utf8_lossy(&text.stdout)
        .contains("places               9 (9 with a pose, 9 with a strip)"));

    // Places are named after their images and keep their poses.
    let json = dir.join("room.json");
    ok(&cataglyph(&[
        "map",
        "export",
        map.to_str().unwrap(),
        "--out",
        json.to_str().unwrap(),
    ]));
    let e: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let centre = e["places"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "1_1")
        .unwrap();
    assert_eq!(centre["image"], "1_1.png");
    let first = &centre["features"][0];
    assert!(first["contrast"].as_f64().unwrap() >= 0.0, "{first}");
    assert!(first["stable"].is_boolean(), "{first}");
    assert_eq!(e["stability_model"]["attributes"][0], "log_size");
    assert!((centre["pose"]["x"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert!((centre["pose"]["y"].as_f64().unwrap() - 1.7).abs() < 1e-9);

    // The same data set and settings give the same bytes, whatever the threads.
    let again = dir.join("again.sqlite");
    ok(&build(&again, &["--threads", "1"]));
    assert!(
        std::fs::read(&map).unwrap() == std::fs::read(&again).unwrap(),
        "two builds differ"
    );

    // Other rules, a feature cap, the DoG detector.
    let knn = dir.join("knn.sqlite");
    ok(&build(
        &knn,
        &[
            "--edges",
            "knn:2",
            "--detector",
            "dog",
            "--max-features",
            "40",
            "--vocabulary-words",
            "100",
        ],
    ));
    let v: serde_json::Value = serde_json::from_slice(
        &cataglyph(&["map", "info", knn.to_str().unwrap(), "--json"]).stdout,
    )
    .unwrap();
    assert_eq!(v["provenance"]["detector"], "dog");
    assert_eq!(v["features"], 9 * 40);
    assert!(v["vocabulary_words"].as_u64().unwrap() <= 100);
    assert!(v["edges"].as_u64().unwrap() >= 9);
    let extractor = |v: &serde_json::Value| v["provenance"]["parameters"]["extractor"].clone();
    let plain: serde_json::Value = serde_json::from_slice(
        &cataglyph(&["map", "info", map.to_str().unwrap(), "--json"]).stdout,
    )
    .unwrap();
    assert!(extractor(&plain).get("photometric").is_none(), "{plain}");

    // Log and local grey levels: stored with the extractor, and a panorama
    // of the grid localised with them at its own place.
    for photometric in ["log", "local"] {
        let mapped = dir.join(format!("{photometric}.sqlite"));
        ok(&build(&mapped, &["--photometric", photometric]));
        let v: serde_json::Value = serde_json::from_slice(
            &cataglyph(&["map", "info", mapped.to_str().unwrap(), "--json"]).stdout,
        )
        .unwrap();
        assert_eq!(extractor(&v)["photometric"], photometric, "{v}");
        let found = cataglyph(&[
            "localize",
            "--map",
            mapped.to_str().unwrap(),
            "--panorama",
            grid.join("1_1.png").to_str().unwrap(),
            "--json",
        ]);
        ok(&found);
        let found: serde_json::Value = serde_json::from_slice(&found.stdout).unwrap();
        assert_eq!(
            found["hypotheses"][0]["name"], "1_1",
            "{photometric}: {found}"
        );
    }

    // Bad input: one line each, and no map left behind.
    let no_poses = dir.join("no-poses");
    std::fs::create_dir_all(&no_poses).unwrap();
    std::fs::copy(grid.join("dataset.json"), no_poses.join("dataset.json")).unwrap();
    std::fs::copy(grid.join("0_0.png"), no_poses.join("a.png")).unwrap();
    let broken = dir.join("broken");
    std::fs::create_dir_all(&broken).unwrap();
    for f in ["dataset.json", "database_entries.csv"] {
        std::fs::copy(grid.join(f), broken.join(f)).unwrap();
    }
    std::fs::write(broken.join("0_0.png"), b"not an image").unwrap();
    let (g, m, n, b) = (
        grid.to_str().unwrap(),
        map.to_str().unwrap(),
        no_poses.to_str().unwrap(),
        broken.to_str().unwrap(),
    );
    let fresh = dir.join("fresh.sqlite");
    let f = fresh.to_str().unwrap();
    let missing = dir.join("missing");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "map",
                "build",
                "--dataset",
                missing.to_str().unwrap(),
                "--out",
                f,
            ],
            "no such data set",
        ),
        (
            vec!["map", "build", "--dataset", g, "--out", m],
            "already exists",
        ),
        (
            vec![
                "map",
                "build",
                "--dataset",
                g,
                "--out",
                f,
                "--photometric",
                "gamma",
            ],
            "expected linear, log or local",
        ),
        (
            vec![
                "map",
                "build",
                "--dataset",
                g,
                "--out",
                f,
                "--edges",
                "mesh",
            ],
            "knn:K",
        ),
        (
            vec![
                "map",
                "build",
                "--dataset",
                g,
                "--out",
                f,
                "--edges",
                "knn:0",
            ],
            "knn:K",
        ),
        (vec!["map", "build", "--dataset", n, "--out", f], "no poses"),
        (vec!["map", "build", "--dataset", b, "--out", f], "0_0.png"),
        (
            vec![
                "map",
                "build",
                "--dataset",
                g,
                "--out",
                f,
                "--detector",
                "harris",
            ],
            "unknown detector",
        ),
        (
            vec!["map", "build", "--dataset", g, "--out", f, "--threads", "0"],
            "threads",
        ),
        (vec!["map", "build", "--dataset", g], "required"),
    ];
    for (args, word) in cases {
        one_line_error(&args, word);
        assert!(!fresh.exists(), "{args:?} left a map behind");
    }
    // Without poses, a map without edges.
    ok(&cataglyph(&[
        "map",
        "build",
        "--dataset",
        n,
        "--out",
        f,
        "--edges",
        "none",
    ]));
    let v: serde_json::Value =
        serde_json::from_slice(&cataglyph(&["map", "info", f, "--json"]).stdout).unwrap();
    assert_eq!(v["places"], 1);
    assert_eq!(v["places_with_pose"], 0);
    assert_eq!(v["edges"], 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Places where the robot cannot stand: the square room's bundled grid has
/// two within the robot's radius of the desk (3_0 at 0.21 m, 4_0 at
/// 0.05 m). `render grid` warns of them (`--strict` refuses before
/// rendering); `map build` warns, refuses with `--strict`, and leaves them
/// out with `--skip-unreachable`.
#[test]
fn places_where_the_robot_cannot_stand_are_named() {
    let dir = temp("map-unreachable");
    let grid = dir.join("grid");
    let g = grid.to_str().unwrap();
    let render = |strict: bool| {
        let mut args = vec!["render", "grid", "--world", "square-room"];
        args.extend(common::paper_grid("square-room"));
        args.extend([
            "--width",
            "360",
            "--rows",
            "90",
            "--supersample",
            "1",
            "--out",
            g,
        ]);
        if strict {
            args.push("--strict");
        }
        cataglyph(&args)
    };
    let refused = render(true);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("2 of the grid's places are unreachable") && err.contains("3_0"),
        "{err}"
    );
    assert!(
        !grid.join("dataset.json").exists(),
        "refused before rendering"
    );
    let rendered = render(false);
    ok(&rendered);
    let err = String::from_utf8_lossy(&rendered.stderr);
    for place in ["place 3_0", "place 4_0"] {
        assert!(
            err.lines()
                .any(|l| l.starts_with("warning: ") && l.contains(place) && l.contains("desk")),
            "{err}"
        );
    }

    let warned = map_build(&grid, &dir.join("all.sqlite"), &[]);
    ok(&warned);
    let err = String::from_utf8_lossy(&warned.stderr);
    assert!(err.contains("warning: place 4_0"), "{err}");
    assert!(err.contains("20 places"), "{err}");
    let strict = dir.join("strict.sqlite");
    one_line_error(
        &[
            "map",
            "build",
            "--dataset",
            g,
            "--out",
            strict.to_str().unwrap(),
            "--strict",
        ],
        "2 places are unreachable",
    );
    assert!(!strict.exists());
    let skipped = map_build(&grid, &dir.join("skip.sqlite"), &["--skip-unreachable"]);
    ok(&skipped);
    let err = String::from_utf8_lossy(&skipped.stderr);
    assert!(err.contains("18 places"), "{err}");
    assert!(
        err.contains("place 3_0") && err.contains("left out"),
        "{err}"
    );
}
