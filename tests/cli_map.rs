//! End to end: `cataglyph map info` and `cataglyph map export` on a map written
//! through the library, and on files that are not maps.
mod common;

use common::{cataglyph, one_line_error, temp};

use std::path::PathBuf;

use cataglyph_core::{Bearing, Descriptor, Feature, Pose2};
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
    w.add_edge(0, 1, Some(0.5)).unwrap();
    w.add_edge(1, 2, Some(0.5)).unwrap();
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
        text.contains("places               3 (3 with a pose)"),
        "{text}"
    );
    assert!(
        text.contains("features             6 (3 with a descriptor)"),
        "{text}"
    );
    assert!(text.contains("detector             mser"), "{text}");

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
    assert_eq!(v["schema_version"], 1);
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
