//! A map written with its vocabulary, read back, and localised against: how
//! `cataglyph map build` and `cataglyph localize` put the two crates together.
use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId};
use cataglyph_localize::vocabulary::{Vocabulary, VocabularyConfig, FORMAT};
use cataglyph_localize::{PlaceRecognizer, RecognizerConfig};
use cataglyph_map::{Map, MapWriter, NewPlace, Provenance, StoredVocabulary};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The scene of place `k`: 200 points within 6 m of it, each with its own
/// descriptor (seeded by `k`, so every place sees different landmarks).
fn points(k: u64) -> Vec<(Vector3<f64>, Vec<f32>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    (0..200)
        .map(|_| {
            let p = Vector3::new(
                rng.gen_range(-6.0..6.0),
                rng.gen_range(-6.0..6.0),
                rng.gen_range(-1.0..1.5),
            );
            (p, (0..128).map(|_| f32::from(rng.gen::<u8>())).collect())
        })
        .collect()
}

fn features(pts: &[(Vector3<f64>, Vec<f32>)], eye: Vector3<f64>) -> Vec<Feature> {
    pts.iter()
        .map(|(p, d)| Feature {
            bearing: Bearing::from_vector(&(p - eye)).unwrap(),
            scale: 0.01,
            strength: None,
            descriptor: Some(Descriptor(d.clone())),
        })
        .collect()
}

#[test]
fn a_stored_vocabulary_localises_like_a_fresh_one() {
    let dir = std::env::temp_dir().join(format!("cataglyph-localize-map-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.sqlite");

    let places: Vec<_> = (0..12).map(points).collect();
    let mut writer =
        MapWriter::create(&path, &Provenance::new("synthetic", serde_json::json!({}))).unwrap();
    for (k, pts) in places.iter().enumerate() {
        writer
            .add_place(&NewPlace::new(
                format!("p{k}"),
                features(pts, Vector3::zeros()),
            ))
            .unwrap();
    }
    // The vocabulary from the map's own descriptors, as map build makes it.
    let signatures: Vec<_> = (0..12u32)
        .map(|k| {
            cataglyph_core::Signature::new(
                PlaceId(k),
                format!("p{k}"),
                features(&places[k as usize], Vector3::zeros()),
            )
        })
        .collect();
    let fresh = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    let vocabulary = fresh
        .train_vocabulary(&VocabularyConfig {
            depth: 3,
            ..VocabularyConfig::default()
        })
        .unwrap();
    writer
        .set_vocabulary(&StoredVocabulary {
            format: FORMAT.into(),
            words: vocabulary.words() as u64,
            data: vocabulary.to_bytes(),
        })
        .unwrap();
    writer.finish().unwrap();

    let map = Map::open(&path).unwrap();
    let stored = map.vocabulary().unwrap();
    assert_eq!(stored.format, FORMAT);
    let loaded = Vocabulary::from_bytes(&stored.data).unwrap();
    assert_eq!(loaded, vocabulary);
    let from_map = PlaceRecognizer::new(
        map.signatures(),
        RecognizerConfig {
            shortlist: Some(3),
            ..RecognizerConfig::default()
        },
    )
    .unwrap()
    .with_vocabulary(loaded)
    .unwrap();
    // The robot 0.4 m from place 7 sees its points again.
    let query = features(&places[7], Vector3::new(0.3, 0.25, 0.0));
    let best = from_map.localize(&query).unwrap();
    assert_eq!(best.best().unwrap().place, PlaceId(7));
    assert_eq!(best.best().unwrap().name, "p7");
    // Direction towards the place seen from the robot: back to the origin.
    let truth = (-0.25f64).atan2(-0.3);
    assert!(
        cataglyph_core::angle::angular_difference(best.best().unwrap().direction, truth)
            .to_degrees()
            < 1.0
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
