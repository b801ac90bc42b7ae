//! Map files from outside: a round trip, and every kind of bad file the issue
//! names (truncated, random bytes, a newer schema, a build killed half-way)
//! giving its own clear error, never a panic.
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Pose2, Strip, StripSpec};
use cataglyph_map::{Map, MapError, MapWriter, NewPlace, Provenance, StoredVocabulary};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A fresh, empty folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cataglyph-map-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn features(rng: &mut ChaCha8Rng, n: usize) -> Vec<Feature> {
    (0..n)
        .map(|i| Feature {
            bearing: Bearing::new(
                rng.gen_range(0.0..std::f64::consts::TAU),
                rng.gen_range(-0.6..0.6),
            ),
            scale: rng.gen_range(0.0..0.1),
            // Every fifth feature has no descriptor.
            strength: None,
            descriptor: (i % 5 != 0)
                .then(|| Descriptor((0..128).map(|_| f32::from(rng.gen::<u8>())).collect())),
        })
        .collect()
}

/// A strip of random grey levels with a few cells without value.
fn strip(rng: &mut ChaCha8Rng) -> Strip {
    let spec = StripSpec::default();
    let cells = (0..spec.columns * spec.rows)
        .map(|i| {
            if i % 97 == 0 {
                f32::NAN
            } else {
                f32::from(rng.gen_range(1u8..=255))
            }
        })
        .collect();
    Strip::from_cells(spec, cells).unwrap()
}

fn place(rng: &mut ChaCha8Rng, i: u32) -> NewPlace {
    let p = NewPlace::new(format!("{}_{}", i % 5, i / 5), features(rng, 40));
    // Every place but the third has a strip.
    let p = if i % 3 == 2 {
        p
    } else {
        p.with_strip(strip(rng))
    };
    p.with_pose(Pose2::new(
        f64::from(i % 5) * 0.5,
        f64::from(i / 5) * 0.5,
        0.1,
    ))
    .with_compass(0.25)
    .with_image(format!("{}_{}.png", i % 5, i / 5))
}

/// A complete map of `n` places on a 5-wide grid with its edges and a vocabulary.
fn write_map(path: &Path, n: u32) -> Vec<NewPlace> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut w = MapWriter::create(
        path,
        &Provenance::new("mser", serde_json::json!({"delta": 5, "min_area": 60})),
    )
    .unwrap();
    let places: Vec<NewPlace> = (0..n).map(|i| place(&mut rng, i)).collect();
    for p in &places {
        w.add_place(p).unwrap();
    }
    for i in 0..n {
        if i % 5 != 4 && i + 1 < n {
            w.add_edge(PlaceId(i), PlaceId(i + 1), Some(0.5)).unwrap();
        }
        if i + 5 < n {
            w.add_edge(PlaceId(i + 5), PlaceId(i), Some(0.5)).unwrap();
        }
    }
    w.set_vocabulary(&StoredVocabulary {
        format: "CGVOCAB1".into(),
        words: 3,
        data: vec![1, 2, 3],
    })
    .unwrap();
    w.finish().unwrap();
    places
}

#[test]
fn a_map_reads_back_as_written() {
    let dir = scratch("round-trip");
    let path = dir.join("grid.sqlite");
    let written = write_map(&path, 20);
    let map = Map::open(&path).unwrap();
    assert_eq!(map.provenance().detector, "mser");
    assert_eq!(map.provenance().parameters["min_area"], 60);
    assert_eq!(map.places().len(), 20);
    for (i, (got, want)) in map.places().iter().zip(&written).enumerate() {
        assert_eq!(got.id, PlaceId(i as u32));
        assert_eq!(got.name, want.name);
        assert_eq!(got.pose, want.pose);
        assert_eq!(got.compass, want.compass);
        assert_eq!(got.image, want.image);
        assert_eq!(got.features, want.features);
        // NaN is no value on both sides: compare the stored bytes.
        assert_eq!(
            got.strip.as_ref().map(Strip::to_bytes),
            want.strip.as_ref().map(Strip::to_bytes)
        );
        assert_eq!(got.strip.is_some(), i % 3 != 2);
    }
    assert_eq!(map.schema_version(), 2);
    assert_eq!(map.place(PlaceId(7)).unwrap().name, "2_1");
    assert_eq!(map.signatures()[3].features.len(), 40);
    // 4 rows of 4 horizontal edges, 5 columns of 3 vertical ones.
    assert_eq!(map.edges().len(), 16 + 15);
    assert!(map.edges().iter().all(|e| e.a < e.b));
    // The stored graph, as the planner (the one place graph) reads it.
    let graph = map.place_graph().unwrap();
    assert_eq!(graph.neighbours(PlaceId(6)), [1, 5, 7, 11].map(PlaceId));
    assert_eq!(map.vocabulary().unwrap().data, vec![1, 2, 3]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_content_is_refused_when_written() {
    let dir = scratch("bad-content");
    let path = dir.join("m.sqlite");
    let mut w = MapWriter::create(&path, &Provenance::new("dog", serde_json::Value::Null)).unwrap();
    assert!(matches!(
        MapWriter::create(&path, &Provenance::new("dog", serde_json::Value::Null)),
        Err(MapError::Exists(_))
    ));
    let nowhere = dir.join("no-such-folder").join("m.sqlite");
    let e = MapWriter::create(&nowhere, &Provenance::new("dog", serde_json::Value::Null))
        .err()
        .unwrap();
    assert!(
        matches!(e, MapError::Create { .. }) && e.to_string().contains("no-such-folder"),
        "{e}"
    );
    let f = |d: Vec<f32>| Feature {
        bearing: Bearing::new(0.0, 0.0),
        scale: 0.0,
        strength: None,
        descriptor: Some(Descriptor(d)),
    };
    let a = w
        .add_place(&NewPlace::new("a", vec![f(vec![1.0; 4])]))
        .unwrap();
    for bad in [
        NewPlace::new("", vec![]),
        NewPlace::new("a", vec![]),
        NewPlace::new("b", vec![f(vec![1.0; 5])]),
        NewPlace::new("c", vec![f(vec![f32::NAN; 4])]),
        NewPlace::new("d", vec![]).with_pose(Pose2 {
            x: f64::NAN,
            y: 0.0,
            heading: 0.0,
        }),
        NewPlace::new(
            "e",
            vec![Feature {
                scale: -1.0,
                ..f(vec![1.0; 4])
            }],
        ),
        NewPlace::new(
            "g",
            vec![Feature {
                bearing: Bearing {
                    azimuth: 0.0,
                    elevation: 2.0,
                },
                ..f(vec![1.0; 4])
            }],
        ),
    ] {
        let e = w.add_place(&bad).unwrap_err();
        assert!(matches!(e, MapError::Invalid(_)), "{bad:?}: {e}");
    }
    // The failed places left nothing: "b" is free and the next id is 1.
    let b = w.add_place(&NewPlace::new("b", vec![])).unwrap();
    assert_eq!(b, PlaceId(1));
    assert!(w.add_edge(a, a, None).is_err());
    assert!(w.add_edge(a, PlaceId(9), None).is_err());
    assert!(w.add_edge(a, b, Some(-1.0)).is_err());
    w.add_edge(b, a, None).unwrap();
    assert!(w.add_edge(a, b, None).is_err());
    w.finish().unwrap();
    let map = Map::open(&path).unwrap();
    assert_eq!(map.places().len(), 2);
    assert_eq!(map.edges().len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn message(e: &MapError) -> String {
    let s = e.to_string();
    assert_eq!(s.lines().count(), 1, "{s}");
    s
}

#[test]
fn missing_empty_truncated_and_random_files() {
    let dir = scratch("bad-files");
    let missing = Map::open(dir.join("nothing.sqlite")).unwrap_err();
    assert!(matches!(missing, MapError::NotFound(_)), "{missing}");
    assert!(message(&missing).contains("no such map file"));

    let empty = dir.join("empty.sqlite");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(
        Map::open(&empty).unwrap_err(),
        MapError::NotAMap { .. }
    ));

    let good = dir.join("good.sqlite");
    write_map(&good, 30);
    let bytes = std::fs::read(&good).unwrap();
    for keep in [10, 99, 4096, bytes.len() / 2, bytes.len() - 1000] {
        let cut = dir.join(format!("cut-{keep}.sqlite"));
        std::fs::write(&cut, &bytes[..keep]).unwrap();
        let e = Map::open(&cut).unwrap_err();
        let text = message(&e);
        match keep {
            10 | 99 => assert!(matches!(e, MapError::NotAMap { .. }), "{keep}: {text}"),
            _ => assert!(matches!(e, MapError::Corrupt { .. }), "{keep}: {text}"),
        }
    }

    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for n in [1usize, 100, 5000, 70_000] {
        let noise: Vec<u8> = (0..n).map(|_| rng.gen()).collect();
        let file = dir.join(format!("noise-{n}.sqlite"));
        std::fs::write(&file, &noise).unwrap();
        let e = Map::open(&file).unwrap_err();
        assert!(matches!(e, MapError::NotAMap { .. }), "{n}: {e}");
        assert!(message(&e).contains("not a Cataglyph map"));
        // Random pages behind a valid-looking header.
        let mut forged = bytes[..100].to_vec();
        forged.extend(&noise);
        std::fs::write(&file, &forged).unwrap();
        let e = Map::open(&file).unwrap_err();
        assert!(
            matches!(e, MapError::Corrupt { .. } | MapError::NotAMap { .. }),
            "{n}: {e}"
        );
        message(&e);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn another_applications_database_is_not_a_map() {
    let dir = scratch("foreign");
    let path = dir.join("other.sqlite");
    let conn = rusqlite::Connection::open(&path).unwrap();
    conn.execute_batch("CREATE TABLE t (x); INSERT INTO t VALUES (1);")
        .unwrap();
    drop(conn);
    let e = Map::open(&path).unwrap_err();
    assert!(matches!(e, MapError::NotAMap { .. }), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_newer_schema_is_refused_with_the_versions() {
    let dir = scratch("newer");
    let path = dir.join("future.sqlite");
    write_map(&path, 3);
    let conn = rusqlite::Connection::open(&path).unwrap();
    conn.execute(
        "UPDATE meta SET value = '7' WHERE key = 'schema_version'",
        [],
    )
    .unwrap();
    drop(conn);
    let e = Map::open(&path).unwrap_err();
    assert!(
        matches!(
            e,
            MapError::NewerSchema {
                found: 7,
                supported: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(message(&e).contains("newer"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_map_of_schema_version_1_loads_without_strips() {
    let dir = scratch("version-1");
    let path = dir.join("old.sqlite");
    let written = write_map(&path, 6);
    // What version 1 wrote: no strips table.
    let conn = rusqlite::Connection::open(&path).unwrap();
    conn.execute_batch(
        "DROP TABLE strips; UPDATE meta SET value = '1' WHERE key = 'schema_version'",
    )
    .unwrap();
    drop(conn);
    let map = Map::open(&path).unwrap();
    assert_eq!(map.schema_version(), 1);
    assert!(map.places().iter().all(|p| p.strip.is_none()));
    for (got, want) in map.places().iter().zip(&written) {
        assert_eq!(got.features, want.features);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_damaged_strip_is_corrupt() {
    let dir = scratch("bad-strip");
    for (i, damage) in [
        "UPDATE strips SET cells = x'0102' WHERE place = 1",
        "UPDATE strips SET columns = -4 WHERE place = 1",
        "UPDATE strips SET top_deg = -40 WHERE place = 1",
        "UPDATE strips SET cells = 'text' WHERE place = 1",
        "PRAGMA foreign_keys = OFF; INSERT INTO strips VALUES (99, 360, 12, 15, -15, x'00')",
    ]
    .iter()
    .enumerate()
    {
        let path = dir.join(format!("m{i}.sqlite"));
        write_map(&path, 3);
        let conn = rusqlite::Connection::open(&path).unwrap();
        conn.execute_batch(damage).unwrap();
        drop(conn);
        let e = Map::open(&path).unwrap_err();
        assert!(
            matches!(e, MapError::Corrupt { .. }) && message(&e).contains("strip"),
            "{damage}: {e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tampered_content_is_corrupt() {
    let dir = scratch("tampered");
    let cases = [
        "UPDATE features SET descriptor = x'0907' WHERE place = 1 AND idx = 1",
        "UPDATE features SET descriptor = 'text' WHERE place = 1 AND idx = 1",
        "DELETE FROM features WHERE place = 2 AND idx = 39",
        "DELETE FROM features WHERE place = 2 AND idx = 3",
        "UPDATE features SET azimuth = 'north' WHERE place = 0 AND idx = 0",
        "UPDATE meta SET value = '{' WHERE key = 'parameters'",
        "DROP TABLE edges",
        "UPDATE meta SET value = 'x' WHERE key = 'schema_version'",
    ];
    for (i, sql) in cases.iter().enumerate() {
        let path = dir.join(format!("t{i}.sqlite"));
        write_map(&path, 3);
        let conn = rusqlite::Connection::open(&path).unwrap();
        conn.execute_batch(sql).unwrap();
        drop(conn);
        let e = Map::open(&path).unwrap_err();
        assert!(matches!(e, MapError::Corrupt { .. }), "{sql}: {e}");
        message(&e);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_build_that_does_not_finish_does_not_load() {
    let dir = scratch("unfinished");
    let path = dir.join("half.sqlite");
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut w =
        MapWriter::create(&path, &Provenance::new("mser", serde_json::Value::Null)).unwrap();
    // More than one transaction's worth, so some places are committed.
    for i in 0..150 {
        w.add_place(&place(&mut rng, i)).unwrap();
    }
    drop(w);
    let e = Map::open(&path).unwrap_err();
    assert!(matches!(e, MapError::Incomplete(_)), "{e}");
    assert!(message(&e).contains("interrupted"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Set by [`a_build_killed_half_way_does_not_load`] for the child process it
/// starts: the path of the map the child builds until it is killed.
const CHILD_ENV: &str = "CATAGLYPH_MAP_KILL_CHILD";

/// The child side of the kill test: builds a map without end, noting after each
/// place how many it has added. Does nothing unless started by the parent.
#[test]
#[ignore = "run only as the child process of a_build_killed_half_way_does_not_load"]
fn child_builds_until_killed() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let path = PathBuf::from(path);
    let progress = path.with_extension("progress");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut w =
        MapWriter::create(&path, &Provenance::new("mser", serde_json::Value::Null)).unwrap();
    for i in 0.. {
        w.add_place(&place(&mut rng, i)).unwrap();
        std::fs::write(&progress, i.to_string()).unwrap();
    }
}

#[test]
fn a_build_killed_half_way_does_not_load() {
    let dir = scratch("killed");
    let path = dir.join("killed.sqlite");
    let progress = path.with_extension("progress");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_builds_until_killed",
            "--ignored",
            "--nocapture",
        ])
        .env(CHILD_ENV, &path)
        .spawn()
        .unwrap();
    // Wait until several transactions are committed and one is open.
    let start = Instant::now();
    loop {
        let done: u32 = std::fs::read_to_string(&progress)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        if done >= 3 * cataglyph_map::store::BATCH as u32 + 10 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the child made no progress"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the child ended on its own"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let e = Map::open(&path).unwrap_err();
    assert!(matches!(e, MapError::Incomplete(_)), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

proptest! {
#![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Any byte of a map changed: open gives a map or an error, never a panic.
    #[test]
    fn damaged_maps_never_panic(flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let dir = scratch("flips");
        let path = dir.join("m.sqlite");
        write_map(&path, 4);
        let mut bytes = std::fs::read(&path).unwrap();
        for (pos, val) in flips {
            let len = bytes.len();
            bytes[pos % len] = val;
        }
        std::fs::write(&path, &bytes).unwrap();
        if let Err(e) = Map::open(&path) {
            prop_assert_eq!(e.to_string().lines().count(), 1);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// The byte change that CI's random proptest case found: SQLite then quotes the
/// edges table's statement, line breaks and all, and the error kept them.
#[test]
fn a_damaged_schema_is_reported_on_one_line() {
    let dir = scratch("schema");
    let path = dir.join("m.sqlite");
    write_map(&path, 4);
    let mut bytes = std::fs::read(&path).unwrap();
    // A backtick inside the edges table's statement in the schema.
    let at = bytes
        .windows(18)
        .position(|w| w == b"CREATE TABLE edges")
        .unwrap();
    bytes[at + 21] = 96;
    std::fs::write(&path, &bytes).unwrap();
    let e = Map::open(&path).unwrap_err();
    assert_eq!(e.to_string().lines().count(), 1, "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn true_poses_read_back_and_a_map_without_them_has_no_table() {
    let dir = scratch("truths");
    // Without true poses: no `truths` table, so such maps stay as they were.
    let plain = dir.join("plain.sqlite");
    write_map(&plain, 3);
    let conn = rusqlite::Connection::open(&plain).unwrap();
    let tables: i64 = conn
        .query_row(
            "SELECT count(*) FROM sqlite_master WHERE name = 'truths'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(tables, 0);
    assert!(Map::open(&plain)
        .unwrap()
        .places()
        .iter()
        .all(|p| p.truth.is_none()));
    // With them (a simulated recording): each place keeps its own.
    let path = dir.join("recorded.sqlite");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut w =
        MapWriter::create(&path, &Provenance::new("mser", serde_json::Value::Null)).unwrap();
    let truth = Pose2::new(6.25, 1.5, 1.0);
    w.add_place(&place(&mut rng, 0).with_truth(truth)).unwrap();
    w.add_place(&place(&mut rng, 1)).unwrap();
    let bad = place(&mut rng, 2).with_truth(Pose2::new(f64::NAN, 0.0, 0.0));
    assert!(matches!(w.add_place(&bad), Err(MapError::Invalid(_))));
    w.finish().unwrap();
    let map = Map::open(&path).unwrap();
    assert_eq!(map.places().len(), 2);
    assert_eq!(map.places()[0].truth, Some(truth));
    assert_eq!(map.places()[1].truth, None);
    std::fs::remove_dir_all(&dir).unwrap();
}
