//! End to end: the `cataglyph sim` verbs as a user runs them.
mod common;

use common::{cataglyph, one_line_error};

#[test]
fn bad_input_is_one_clear_line_and_a_failure() {
    let cases: &[(&[&str], &str)] = &[
        (&["sim", "homing", "--features", "-3"], "zero or more"),
        (&["sim", "homing", "--extra", "-1"], "zero or more"),
        (&["sim", "homing", "--occlusion", "1.5"], "occlusion"),
        (&["sim", "homing", "--occlusion", "-0.2"], "occlusion"),
        (&["sim", "homing", "--runs", "0"], "runs"),
        (&["sim", "paper", "--runs", "0"], "runs"),
        (&["sim", "homing", "--preset", "kitchen"], "unknown preset"),
        (&["sim", "homing", "--walls", "7"], "walls"),
        (&["sim", "homing", "--signal", "matched"], "unknown signal"),
        (&["sim", "homing", "--signal", "scale"], "scale"),
        (&["sim", "homing", "--noise", "-1"], "noise"),
        (&["sim", "homing", "--features", "many"], "whole number"),
        (&["sim", "homing", "--width", "nan"], "width"),
        (
            &[
                "sim",
                "homing",
                "--plot",
                "/nonexistent-dir/x.svg",
                "--runs",
                "1",
            ],
            "x.svg",
        ),
    ];
    for (args, word) in cases {
        one_line_error(args, word);
    }
}

#[test]
fn homing_json_reports_the_batch() {
    let out = cataglyph(&["sim", "homing", "--runs", "20", "--seed", "3", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], 20);
    assert_eq!(v["success_rate"], 1.0);
    assert!(v["mean_steps"].as_f64().unwrap() > 1.0);
    assert!(v["mean_path_ratio"].as_f64().unwrap() >= 0.9);
    assert_eq!(v["signal"], "alv");
    // The same batch by the matched ALV.
    let out = cataglyph(&[
        "sim",
        "homing",
        "--runs",
        "20",
        "--seed",
        "3",
        "--signal",
        "alv-matched",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["signal"], "alv-matched");
    assert_eq!(v["success_rate"], 1.0);
}

#[test]
fn paper_json_has_every_experiment() {
    let out = cataglyph(&["sim", "paper", "--runs", "4", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    for e in ["noise", "occlusion", "extra", "features", "walls"] {
        assert!(rows.iter().any(|r| r["experiment"] == e), "{e} missing");
    }
    for r in &rows {
        assert_eq!(r["runs"], 4);
        let s = r["success_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&s));
        assert!(r["value"].is_number());
        assert!(r["paper"].is_null() || (0.0..=1.0).contains(&r["paper"].as_f64().unwrap()));
    }
    let noise_05 = rows
        .iter()
        .find(|r| r["experiment"] == "noise" && r["value"] == 0.05)
        .unwrap();
    assert_eq!(noise_05["paper"], 0.05);
}

#[test]
fn plot_is_an_svg_of_the_room() {
    let dir = std::env::temp_dir().join(format!("cataglyph-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("runs.svg");
    let out = cataglyph(&[
        "sim",
        "homing",
        "--runs",
        "2",
        "--plot",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    std::fs::remove_dir_all(&dir).unwrap();
}
