//! The stable ALV and the map: a map made before stability marks still
//! loads and navigates with every other signal, and `alv-stable` on it is
//! one clear error that says to rebuild it; a map with a model gives each
//! place the snapshot of the features the model calls stable.
use std::path::{Path, PathBuf};

use cataglyph_core::stability::StabilityModel;
use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Pose2, Strength};
use cataglyph_homing::HomingSignal;
use cataglyph_localize::RecognizerConfig;
use cataglyph_map::{Map, MapWriter, NewPlace, Provenance};
use cataglyph_nav::{NavConfig, NavMap, Navigator};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "cataglyph-nav-stability-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Twenty features round the horizon, turned by `turn` radians; contrast
/// rises with the index.
fn features(strong: bool, turn: f64) -> Vec<Feature> {
    (0..20)
        .map(|i| Feature {
            bearing: Bearing::new(f64::from(i) * 0.31 + turn, 0.0),
            scale: 0.02,
            descriptor: Some(Descriptor(vec![f32::from(i as u8); 8])),
            strength: strong.then(|| Strength {
                contrast: f64::from(i) / 20.0,
                response: 0.0,
            }),
        })
        .collect()
}

/// Two places a metre apart, joined; with strengths, marks (the high
/// contrast half stable) and a model when `stable`.
fn two_places(path: &Path, stable: bool) -> Map {
    let mut w = MapWriter::create(path, &Provenance::new("mser", serde_json::json!({}))).unwrap();
    for (i, x) in [0.0, 1.0].into_iter().enumerate() {
        let place = NewPlace::new(format!("{i}_0"), features(stable, 0.2 * i as f64))
            .with_pose(Pose2::new(x, 0.0, 0.0))
            .with_compass(0.0);
        w.add_place(&place).unwrap();
    }
    w.add_edge(PlaceId(0), PlaceId(1), Some(1.0)).unwrap();
    if stable {
        let marks: Vec<bool> = (0..20).map(|i| i >= 10).collect();
        for p in [PlaceId(0), PlaceId(1)] {
            w.set_stability(p, &marks).unwrap();
        }
        let f = features(true, 0.0);
        let model = StabilityModel::fit(f.iter().zip(marks.iter().copied())).unwrap();
        w.set_stability_model(&model).unwrap();
    }
    w.finish().unwrap();
    Map::open(path).unwrap()
}

fn config(signal: HomingSignal) -> NavConfig {
    NavConfig {
        signal,
        ..NavConfig::default()
    }
}

#[test]
fn a_map_without_stability_marks_says_to_rebuild_it() {
    let dir = scratch("old");
    let map = two_places(&dir.join("old.sqlite"), false);
    let nav = NavMap::new(&map, RecognizerConfig::default()).unwrap();
    assert!(nav.places().iter().all(|p| p.stable.is_none()));
    assert_eq!(
        nav.stable_gradient(PlaceId(0), NavConfig::default().band),
        None
    );
    for signal in HomingSignal::ALL {
        let made = Navigator::new(&nav, config(signal));
        if signal == HomingSignal::AlvStable {
            let e = made
                .err()
                .expect("alv-stable on a map without marks")
                .to_string();
            assert!(
                !e.contains('\n') && e.contains("rebuild") && e.contains("alv-stable"),
                "{e}"
            );
        } else {
            assert!(made.is_ok(), "{signal}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_map_with_a_model_gives_each_place_its_stable_features() {
    let dir = scratch("new");
    let map = two_places(&dir.join("new.sqlite"), true);
    let nav = NavMap::new(&map, RecognizerConfig::default()).unwrap();
    let model = nav.stability().unwrap();
    for (i, p) in nav.places().iter().enumerate() {
        let stable = p.stable.as_ref().unwrap();
        // The model learnt the marks: the high-contrast half.
        let want: Vec<Bearing> = features(true, 0.2 * i as f64)
            .iter()
            .filter(|f| model.is_stable(f) == Some(true))
            .map(|f| f.bearing)
            .collect();
        assert_eq!(stable, &want);
        assert!(stable.len() >= 8 && stable.len() <= 12, "{}", stable.len());
    }
    assert!(Navigator::new(&nav, config(HomingSignal::AlvStable)).is_ok());
    // The home vector from one place to the other, a metre apart, is the
    // gradient of each: the same length both ways.
    let band = NavConfig::default().band;
    let (g0, g1) = (
        nav.stable_gradient(PlaceId(0), band).unwrap(),
        nav.stable_gradient(PlaceId(1), band).unwrap(),
    );
    assert!(g0 > 0.01 && (g0 - g1).abs() < 1e-9, "{g0} {g1}");
    std::fs::remove_dir_all(&dir).unwrap();
}
