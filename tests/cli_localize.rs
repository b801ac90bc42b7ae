//! End to end: `cataglyph localize` against a map built by `cataglyph map build`
//! from a rendered grid, and its answers to bad input.
mod common;

use common::{cataglyph, map_build, ok, one_line_error, small_room_grid, temp};

use std::path::{Path, PathBuf};

/// Renders a 3 x 3 grid of the square room at 0.5 m (centred: place 1_1 is at
/// 2.0, 1.7) and builds its map; returns the map.
fn room_map(dir: &Path) -> PathBuf {
    let grid = small_room_grid(dir);
    let map = dir.join("room.sqlite");
    ok(&map_build(&grid, &map, &[]));
    map
}

/// Renders a panorama of the square room with the map's camera at X,Y,HEADING.
fn panorama(dir: &Path, name: &str, at: &str) -> PathBuf {
    let out = dir.join(format!("{name}.png"));
    ok(&cataglyph(&[
        "render",
        "panorama",
        "--world",
        "square-room",
        "--at",
        at,
        "--width",
        "720",
        "--rows",
        "180",
        "--supersample",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]));
    out
}

fn localize_json(map: &Path, pano: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "localize",
        "--map",
        map.to_str().unwrap(),
        "--panorama",
        pano.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = cataglyph(&args);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

fn angle_diff_deg(a: f64, b: f64) -> f64 {
    (a - b + 540.0).rem_euclid(360.0) - 180.0
}

#[test]
fn a_panorama_at_a_place_finds_that_place() {
    let dir = temp("localize");
    let map = room_map(&dir);

    // At place 1_1, facing as the map did: that place, heading 0.
    let at = panorama(&dir, "at", "2.0,1.7,0");
    let v = localize_json(&map, &at, &[]);
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["ambiguous", "hypotheses"]);
    let top = &v["hypotheses"][0];
    let mut fields: Vec<&String> = top.as_object().unwrap().keys().collect();
    fields.sort();
    assert_eq!(
        fields,
        [
            "direction_deg",
            "heading_deg",
            "inliers",
            "name",
            "parallax_deg",
            "place",
            "probability"
        ]
    );
    assert_eq!(top["name"], "1_1", "{v}");
    assert!(top["inliers"].as_u64().unwrap() >= 12);
    assert!(top["heading_deg"].as_f64().unwrap().abs() < 2.0, "{v}");
    // Standing at the place: no direction towards it.
    assert!(top["direction_deg"].is_null(), "{v}");
    assert_eq!(v["ambiguous"], false, "{v}");
    let p: f64 = v["hypotheses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| h["probability"].as_f64().unwrap())
        .sum();
    assert!(p <= 1.0 + 1e-9);

    // The robot turned left by 40 degrees: the place's heading is 40 degrees
    // to its right (the visual compass).
    let turned = panorama(&dir, "turned", "2.0,1.7,40");
    let v = localize_json(&map, &turned, &["--top", "1"]);
    assert_eq!(v["hypotheses"].as_array().unwrap().len(), 1);
    assert_eq!(v["hypotheses"][0]["name"], "1_1", "{v}");
    let h = v["hypotheses"][0]["heading_deg"].as_f64().unwrap();
    assert!(angle_diff_deg(h, -40.0).abs() < 2.0, "{v}");

    // Between places (0.2 m from 2_1 towards 1_1): 2_1 or a neighbour.
    let between = panorama(&dir, "between", "2.3,1.75,0");
    let v = localize_json(&map, &between, &[]);
    let name = v["hypotheses"][0]["name"].as_str().unwrap();
    assert!(["2_1", "1_1", "2_0", "2_2"].contains(&name), "{v}");

    // The table, with the geometry given explicitly.
    let o = cataglyph(&[
        "localize",
        "--map",
        map.to_str().unwrap(),
        "--panorama",
        at.to_str().unwrap(),
        "--geometry",
        dir.join("at.json").to_str().unwrap(),
    ]);
    ok(&o);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains(
            "place  name             inliers probability heading_deg direction_deg parallax_deg"
        ),
        "{text}"
    );
    assert!(text.lines().nth(2).unwrap().contains("1_1"), "{text}");
    assert!(text.contains("not ambiguous"), "{text}");

    // A featureless panorama: not localised, which is not an error.
    let blank = dir.join("blank.png");
    image::GrayImage::from_pixel(720, 180, image::Luma([128]))
        .save(&blank)
        .unwrap();
    let v = localize_json(&map, &blank, &[]);
    assert_eq!(v, serde_json::json!({"hypotheses": [], "ambiguous": false}));
    let o = cataglyph(&[
        "localize",
        "--map",
        map.to_str().unwrap(),
        "--panorama",
        blank.to_str().unwrap(),
    ]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("not localised"));

    // Bad input, one line each.
    let junk = dir.join("junk.png");
    std::fs::write(&junk, b"no image here").unwrap();
    let other = dir.join("other.json");
    std::fs::write(
        &other,
        r#"{"geometry": {"kind": "cylindrical", "width": 1440, "rows": 360, "focal": 229, "horizon_row": 179.5}}"#,
    )
    .unwrap();
    let not_geometry = dir.join("not-geometry.json");
    std::fs::write(&not_geometry, r#"{"camera": "pinhole"}"#).unwrap();
    let no_geometry = dir.join("no-geometry.sqlite");
    let mut w = cataglyph_map::MapWriter::create(
        &no_geometry,
        &cataglyph_map::Provenance::new("mser", serde_json::json!({})),
    )
    .unwrap();
    w.add_place(&cataglyph_map::NewPlace::new("only", Vec::new()))
        .unwrap();
    w.finish().unwrap();
    let (m, a) = (map.to_str().unwrap(), at.to_str().unwrap());
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["localize", "--map", m, "--panorama", junk.to_str().unwrap()],
            "cannot read",
        ),
        (
            vec!["localize", "--map", m, "--panorama", "no-such.png"],
            "no such file",
        ),
        (
            vec!["localize", "--map", "no-such.sqlite", "--panorama", a],
            "no such map file",
        ),
        (
            vec!["localize", "--map", a, "--panorama", a],
            "not a Cataglyph map",
        ),
        (
            vec![
                "localize",
                "--map",
                m,
                "--panorama",
                a,
                "--geometry",
                other.to_str().unwrap(),
            ],
            "1440 x 360",
        ),
        (
            vec![
                "localize",
                "--map",
                m,
                "--panorama",
                a,
                "--geometry",
                not_geometry.to_str().unwrap(),
            ],
            "not an image geometry",
        ),
        (
            vec![
                "localize",
                "--map",
                m,
                "--panorama",
                a,
                "--geometry",
                "no-such.json",
            ],
            "no-such.json",
        ),
        (
            vec![
                "localize",
                "--map",
                no_geometry.to_str().unwrap(),
                "--panorama",
                a,
            ],
            "--geometry",
        ),
        (
            vec!["localize", "--map", m, "--panorama", a, "--top", "0"],
            "--top",
        ),
        (vec!["localize", "--map", m], "required"),
    ];
    for (args, word) in cases {
        one_line_error(&args, word);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
