//! `cataglyph eval compass` end to end: each heading source against the
//! truth on panoramas rendered in the bundled robot lab. The short run checks
//! the rows; the ignored one asserts issue 15's figures on 200 queries
//! (`make eval-compass`, docs/evaluation.md).

use std::path::PathBuf;

mod common;
use common::{cataglyph, ok, one_line_error};

fn robot_lab() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("maps/robot-lab.sqlite")
        .to_string_lossy()
        .into_owned()
}

/// The rows of `eval compass --json` with `extra` flags.
fn rows(queries: usize, extra: &[&str]) -> Vec<serde_json::Value> {
    let map = robot_lab();
    let q = queries.to_string();
    let mut args = vec!["eval", "compass", "--map", &map, "--queries", &q, "--json"];
    args.extend_from_slice(extra);
    let out = cataglyph(&args);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v.as_array().unwrap().clone()
}

fn figure(row: &serde_json::Value, key: &str) -> f64 {
    row[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} in {row}"))
}

#[test]
fn every_source_has_a_row_and_the_visual_heading_is_close() {
    let rows = rows(9, &["--seed", "4"]);
    let sources: Vec<&str> = rows.iter().map(|r| r["source"].as_str().unwrap()).collect();
    assert_eq!(sources, ["robot", "map", "strip", "visual", "fused"]);
    for r in &rows {
        assert_eq!(
            r["n"].as_u64().unwrap() + r["failures"].as_u64().unwrap(),
            9,
            "{r}"
        );
    }
    // The verified geometry against the localised place: well under a degree.
    assert!(figure(&rows[3], "median_deg") < 0.5, "{}", rows[3]);
    // The disturbed magnetic compass (the default field of 40 degrees) is
    // much worse than the images.
    assert!(figure(&rows[0], "median_deg") > figure(&rows[3], "median_deg"));
}

#[test]
fn a_compass_without_faults_reads_its_noise_and_one_that_is_absent_reads_nothing() {
    let rows_true = rows(3, &["--compass-fault", "none", "--compass-noise", "0"]);
    assert!(figure(&rows_true[0], "max_deg") < 1e-9, "{}", rows_true[0]);
    let absent = rows(3, &["--compass-fault", "absent"]);
    assert_eq!(absent[0]["failures"], 3, "{}", absent[0]);
    // Fused without a compass is the visual heading.
    assert_eq!(absent[4]["median_deg"], absent[3]["median_deg"]);
}

#[test]
fn bad_flags_are_one_line() {
    let map = robot_lab();
    one_line_error(
        &["eval", "compass", "--map", &map, "--queries", "0"],
        "query",
    );
    one_line_error(
        &[
            "eval",
            "compass",
            "--map",
            &map,
            "--compass-fault",
            "field:x",
        ],
        "field",
    );
    one_line_error(&["eval", "compass", "--map", "no-such.sqlite"], "no-such");
}

/// Issue 15's figures on the bundled robot-lab map, 200 queries: the visual
/// heading's median error at most 0.5 degree, its 95th percentile at most 2,
/// at most 1 % without a heading; the image-difference compass alone a
/// median of at most 2 degrees.
#[test]
#[ignore = "a measurement for docs/evaluation.md (about 3 minutes); make eval-compass"]
fn the_visual_heading_meets_its_targets_on_200_queries() {
    let rows = rows(200, &[]);
    for r in &rows {
        println!("{r}");
    }
    let visual = &rows[3];
    assert!(figure(visual, "median_deg") <= 0.5, "{visual}");
    assert!(figure(visual, "p95_deg") <= 2.0, "{visual}");
    assert!(visual["failures"].as_u64().unwrap() <= 2, "{visual}");
    let strip = &rows[2];
    assert!(figure(strip, "median_deg") <= 2.0, "{strip}");
    let fused = &rows[4];
    assert!(figure(fused, "median_deg") <= 0.5, "{fused}");
}
