//! The features' strengths, stability marks and stability model: stored,
//! read back, refused when they cannot be right, and absent (not an error)
//! in a map made before them.
use std::path::PathBuf;

use cataglyph_core::stability::StabilityModel;
use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Strength};
use cataglyph_map::{Map, MapError, MapWriter, NewPlace, Provenance};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "cataglyph-map-stability-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `n` features with strengths (contrast i / n) when `strong`.
fn features(n: usize, strong: bool) -> Vec<Feature> {
    (0..n)
        .map(|i| Feature {
            bearing: Bearing::new(i as f64 * 0.3, 0.05 * (i % 7) as f64 - 0.15),
            scale: 0.01 + 0.002 * i as f64,
            descriptor: Some(Descriptor(vec![f32::from(i as u8); 8])),
            strength: strong.then(|| Strength {
                contrast: i as f64 / n as f64,
                response: 0.0,
            }),
        })
        .collect()
}

fn writer(path: &std::path::Path) -> MapWriter {
    MapWriter::create(path, &Provenance::new("mser", serde_json::json!({}))).unwrap()
}

#[test]
fn strengths_marks_and_the_model_read_back_as_written() {
    let dir = scratch("round-trip");
    let path = dir.join("m.sqlite");
    let mut w = writer(&path);
    let a = w
        .add_place(&NewPlace::new("a", features(12, true)))
        .unwrap();
    let b = w.add_place(&NewPlace::new("b", features(6, true))).unwrap();
    w.add_edge(a, b, None).unwrap();
    let marks_a: Vec<bool> = (0..12).map(|i| i >= 6).collect();
    let marks_b = vec![false, true, false, true, true, true];
    w.set_stability(a, &marks_a).unwrap();
    w.set_stability(b, &marks_b).unwrap();
    let fa = features(12, true);
    let model = StabilityModel::fit(fa.iter().zip(marks_a.iter().copied())).unwrap();
    w.set_stability_model(&model).unwrap();
    w.finish().unwrap();

    let map = Map::open(&path).unwrap();
    assert_eq!(map.places()[0].features, fa);
    assert_eq!(map.places()[0].stable.as_deref(), Some(&marks_a[..]));
    assert_eq!(map.places()[1].stable.as_deref(), Some(&marks_b[..]));
    // JSON keeps the numbers to their last digit or so.
    let got = map.stability_model().unwrap();
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-12 * x.abs().max(1.0))
    };
    assert_eq!(got.attributes, model.attributes);
    assert!(close(&got.weights, &model.weights) && close(&got.mean, &model.mean));
    assert!(close(&got.spread, &model.spread) && close(&[got.bias], &[model.bias]));
    assert_eq!(got.training, model.training);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_map_made_before_stability_loads_without_it() {
    let dir = scratch("old");
    let path = dir.join("m.sqlite");
    let mut w = writer(&path);
    w.add_place(&NewPlace::new("a", features(5, false)))
        .unwrap();
    // Strengths but no marks yet (a build between the two steps).
    w.add_place(&NewPlace::new("b", features(5, true))).unwrap();
    w.finish().unwrap();
    let map = Map::open(&path).unwrap();
    assert!(map.places().iter().all(|p| p.stable.is_none()));
    assert!(map.places()[0]
        .features
        .iter()
        .all(|f| f.strength.is_none()));
    assert!(map.places()[1]
        .features
        .iter()
        .all(|f| f.strength.is_some()));
    assert_eq!(map.stability_model(), None);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn marks_and_models_that_cannot_be_right_are_refused() {
    let dir = scratch("refused");
    let path = dir.join("m.sqlite");
    let mut w = writer(&path);
    let a = w.add_place(&NewPlace::new("a", features(4, true))).unwrap();
    let bare = w
        .add_place(&NewPlace::new("b", features(4, false)))
        .unwrap();
    let message = |e: MapError| e.to_string();
    assert!(message(w.set_stability(a, &[true; 3]).unwrap_err()).contains("3 stability marks"));
    assert!(message(w.set_stability(PlaceId(9), &[]).unwrap_err()).contains("not in the map"));
    assert!(message(w.set_stability(bare, &[true; 4]).unwrap_err()).contains("strength"));
    let mut bad = StabilityModel::fit(features(4, true).iter().map(|f| (f, true))).unwrap();
    bad.threshold = 1.5;
    assert!(w.set_stability_model(&bad).is_err());
    let mut nan = features(1, true);
    nan[0].strength = Some(Strength {
        contrast: f64::NAN,
        response: 0.0,
    });
    assert!(w.add_place(&NewPlace::new("c", nan)).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tampered_strengths_and_models_are_corrupt() {
    let dir = scratch("tampered");
    for (i, sql) in [
        "UPDATE strengths SET response = 'strong' WHERE place = 0 AND idx = 1",
        "UPDATE strengths SET contrast = -1 WHERE place = 0 AND idx = 1",
        "PRAGMA foreign_keys = OFF; INSERT INTO strengths VALUES (0, 99, 0.1, 0.0, 1)",
        "UPDATE meta SET value = '{' WHERE key = 'stability_model'",
    ]
    .iter()
    .enumerate()
    {
        let path = dir.join(format!("t{i}.sqlite"));
        let mut w = writer(&path);
        let a = w.add_place(&NewPlace::new("a", features(4, true))).unwrap();
        w.set_stability(a, &[true, false, true, false]).unwrap();
        let f = features(4, true);
        let model = StabilityModel::fit(f.iter().zip([true, false, true, false])).unwrap();
        w.set_stability_model(&model).unwrap();
        w.finish().unwrap();
        let conn = rusqlite::Connection::open(&path).unwrap();
        conn.execute_batch(sql).unwrap();
        drop(conn);
        let e = Map::open(&path).unwrap_err();
        assert!(matches!(e, MapError::Corrupt { .. }), "{sql}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
