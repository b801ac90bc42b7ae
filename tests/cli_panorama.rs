//! End to end: `cataglyph panorama` as a user runs it, on views the renderer
//! makes with `cataglyph render views`.
mod common;

use std::path::Path;

use common::{cataglyph, temp};

/// Renders views with `render views`; returns their files and the focal length.
fn views(dir: &Path, pans: &str, size: &str) -> (Vec<String>, f64) {
    let o = cataglyph(&[
        "render",
        "views",
        "--world",
        "robot-lab",
        "--at",
        "7.5,4",
        "--pans",
        pans,
        "--fov",
        "60",
        "--size",
        size,
        "--supersample",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("views.json")).unwrap()).unwrap();
    let focal = index["K"][0][0].as_f64().unwrap();
    let files = index["views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| dir.join(v["file"].as_str().unwrap()).display().to_string())
        .collect();
    (files, focal)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn stitch_recovers_the_pans_and_writes_geometry_and_features() {
    let dir = temp("stitch");
    let (files, focal) = views(&dir.join("views"), "0:340:20", "320x240");
    let out = dir.join("pano.png");
    let feats = dir.join("features.json");
    let focal_s = focal.to_string();
    let mut args = vec!["panorama", "stitch"];
    args.extend(files.iter().map(String::as_str));
    args.extend([
        "--focal",
        &focal_s,
        "--out",
        out.to_str().unwrap(),
        "--features",
        feats.to_str().unwrap(),
        "--json",
    ]);
    let o = cataglyph(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let width = v["width"].as_u64().unwrap() as f64;
    assert!((width - std::f64::consts::TAU * focal).abs() <= 1.0);
    assert_eq!(v["coverage_deg"].as_f64(), Some(360.0));
    let images = v["images"].as_array().unwrap();
    assert_eq!(images.len(), 18);
    for (i, im) in images.iter().enumerate() {
        let p = im["pan_deg"].as_f64().unwrap();
        let err = cataglyph_err(p, 20.0 * i as f64);
        assert!(err < 0.15, "view {i}: {p} deg");
        assert_eq!(im["file"].as_str(), Some(files[i].as_str()));
    }
    // The geometry beside the image, in the dataset.json form.
    let geo: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("pano.json")).unwrap()).unwrap();
    assert_eq!(geo["geometry"]["kind"], "cylindrical");
    assert_eq!(geo["geometry"]["columns"], "clockwise");
    assert_eq!(geo["geometry"]["width"].as_f64(), Some(width));
    let f: serde_json::Value = serde_json::from_slice(&std::fs::read(&feats).unwrap()).unwrap();
    assert!(f.as_array().unwrap().len() > 50);
    assert!(std::fs::metadata(&out).unwrap().len() > 1000);
    assert_eq!(
        files_in(&dir),
        ["features.json", "pano.json", "pano.png", "views"]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

fn cataglyph_err(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

#[test]
fn bad_input_is_one_line_and_writes_nothing() {
    let dir = temp("bad");
    let (small, focal) = views(&dir.join("a"), "0:20:20", "320x240");
    let (big, _) = views(&dir.join("b"), "40:40:20", "330x240");
    let (far, _) = views(&dir.join("c"), "0:90:90", "320x240");
    let out = dir.join("pano.png");
    let feats = dir.join("f.json");
    let focal_s = focal.to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![&small[0], &small[1], &big[0], "--focal", &focal_s],
            "differ in size",
        ),
        (vec![&small[0], &small[1], "--focal", "-5"], "focal length"),
        (vec![&small[0], &small[1], "--focal", "0"], "focal length"),
        (
            vec![&far[0], &far[1], "--focal", &focal_s],
            "do not overlap enough",
        ),
        (
            vec![&small[0], "missing.png", "--focal", &focal_s],
            "cannot read",
        ),
        (
            vec![&small[0], &small[1], "--focal", &focal_s, "--pans", "-20"],
            "pan angles",
        ),
    ];
    for (mut args, expect) in cases {
        let mut full = vec!["panorama", "stitch"];
        full.append(&mut args);
        full.extend([
            "--out",
            out.to_str().unwrap(),
            "--features",
            feats.to_str().unwrap(),
        ]);
        let o = cataglyph(&full);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{full:?}");
        let last = err.lines().last().unwrap_or("");
        assert!(
            last.starts_with("error: ") && last.contains(expect),
            "{full:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(
            files_in(&dir),
            ["a", "b", "c"],
            "nothing written for {full:?}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unwrap_writes_a_strip_and_its_geometry() {
    let dir = temp("unwrap");
    let raw = dir.join("mirror.png");
    let o = cataglyph(&[
        "render",
        "panorama",
        "--world",
        "vardy-lab",
        "--at",
        "2.7,3.6",
        "--mirror",
        "--mirror-size",
        "200",
        "--out",
        raw.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("strip.png");
    // The render's ring: radii 16 and 96, -45 to +30 degrees: horizon at 64.
    let o = cataglyph(&[
        "panorama",
        "unwrap",
        raw.to_str().unwrap(),
        "--center",
        "99.5,99.5",
        "--radii",
        "16,96",
        "--horizon",
        "64",
        "--elevations",
        "-45,30",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["width"].as_u64(),
        Some((std::f64::consts::TAU * 64.0).round() as u64)
    );
    assert_eq!(v["rows"].as_u64(), Some(80));
    let geo: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("strip.json")).unwrap()).unwrap();
    assert_eq!(geo["geometry"]["kind"], "equirectangular");
    assert_eq!(geo["geometry"]["top_elevation_deg"].as_f64(), Some(30.0));
    // A ring that does not fit the image: one error, nothing written.
    let bad = dir.join("bad.png");
    let o = cataglyph(&[
        "panorama",
        "unwrap",
        raw.to_str().unwrap(),
        "--center",
        "99.5,99.5",
        "--radii",
        "16,150",
        "--horizon",
        "64",
        "--out",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.trim().lines().count() == 1 && err.starts_with("error: "),
        "{err}"
    );
    assert!(!bad.exists() && !dir.join("bad.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
