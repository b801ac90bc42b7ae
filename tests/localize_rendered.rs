//! The localisation experiment on rendered data (issue 6's acceptance test).
//!
//! A map of the robot laboratory: the 4 x 9 grid at 1.0 m from (6.25, 1.0) that
//! `scripts/evaluation.sh` renders (1440 x 360 panoramas, 90 degrees high, the
//! camera 1 m up), MSER features with SIFT descriptors, the grid's
//! four-neighbour edges and a vocabulary trained on the map, written to a map
//! file and read back as `cataglyph map build` and `cataglyph localize` do.
//! Queries: 40 panoramas at seeded random positions between the places (at
//! least 0.15 m from every one) and random headings, under other light.
//! Required: the top hypothesis is the nearest place or a grid neighbour of it
//! for at least 95 % of the queries.
//!
//! `cargo test --test localize_rendered -- --nocapture` prints every query,
//! the share and the heading errors; `-- --ignored --nocapture` runs the same
//! queries under the other lighting variants of docs/localization.md.
use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Feature, Pose2, Signature};
use cataglyph_features::{DetectorKind, Extractor, GrayImage};
use cataglyph_localize::vocabulary::{Vocabulary, VocabularyConfig, FORMAT};
use cataglyph_localize::{PlaceRecognizer, RecognizerConfig};
use cataglyph_map::{EdgeRule, Map, MapWriter, NewPlace, PlaceGraph, Provenance, StoredVocabulary};
use cataglyph_sim::render::world::Lighting;
use cataglyph_sim::render::{presets, Scene, Supersample, TextureSearch, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const NX: u32 = 4;
const NY: u32 = 9;
const SPACING: f64 = 1.0;
const ORIGIN: [f64; 2] = [6.25, 1.0];
const CAMERA_HEIGHT: f64 = 1.0;
const QUERIES: usize = 40;

/// The camera of `cataglyph render`'s defaults: 1440 x 360, 90 degrees high.
fn geometry() -> ImageGeometry {
    ImageGeometry::cylindrical(1440, 360, 90f64.to_radians())
}

fn scene(world: &World) -> Scene {
    Scene::new(world, &TextureSearch::standard(None)).expect("the robot-lab textures load")
}

/// The features of the panorama at `pose`.
fn features(scene: &Scene, pose: &Pose2, extractor: &Extractor) -> Vec<Feature> {
    let g = geometry();
    let img = scene
        .render_panorama(pose, CAMERA_HEIGHT, &g, Supersample::DEFAULT)
        .unwrap();
    let img = GrayImage::from_raw(img.width(), img.height(), img.as_raw()).unwrap();
    extractor.features(&img, &g).unwrap()
}

/// Whether the camera can stand at `pose` (inside the room, outside every
/// box): the renderer refuses other poses before it casts a ray.
fn free(scene: &Scene, pose: &Pose2) -> bool {
    let tiny = ImageGeometry::cylindrical(8, 2, 1.0);
    scene
        .render_panorama(pose, CAMERA_HEIGHT, &tiny, Supersample::new(1).unwrap())
        .is_ok()
}

fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(TAU);
    if a > PI {
        a - TAU
    } else {
        a
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The map of the grid under the world's own light, in a map file.
struct LabMap {
    dir: PathBuf,
    map: Map,
}

impl Drop for LabMap {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn lab_map(world: &World, extractor: &Extractor, name: &str) -> LabMap {
    let lab = scene(world);
    // Place (ix, iy) named as `render grid` names it.
    let places: Vec<(String, Pose2)> = (0..NY)
        .flat_map(|iy| {
            (0..NX).map(move |ix| {
                let x = ORIGIN[0] + f64::from(ix) * SPACING;
                let y = ORIGIN[1] + f64::from(iy) * SPACING;
                (format!("{ix}_{iy}"), Pose2::new(x, y, 0.0))
            })
        })
        .collect();
    let signatures: Vec<Signature> = (0..)
        .zip(&places)
        .collect::<Vec<(u32, _)>>()
        .into_par_iter()
        .map(|(id, (name, pose))| Signature::new(id, name.clone(), features(&lab, pose, extractor)))
        .collect();
    let dir = std::env::temp_dir().join(format!(
        "cataglyph-localize-rendered-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("robot-lab.sqlite");
    let mut writer = MapWriter::create(
        &path,
        &Provenance::new("mser", serde_json::json!({ "extractor": extractor })),
    )
    .unwrap();
    for ((_, pose), s) in places.iter().zip(&signatures) {
        writer
            .add_place(&NewPlace::new(s.name.clone(), s.features.clone()).with_pose(*pose))
            .unwrap();
    }
    let posed: Vec<(u32, Pose2)> = (0..).zip(places.iter().map(|p| p.1)).collect();
    for e in EdgeRule::Grid.edges(&posed) {
        writer.add_edge(e.a, e.b, e.weight).unwrap();
    }
    // The vocabulary `map build` trains by default (about 1000 words).
    let vocabulary = PlaceRecognizer::new(signatures, RecognizerConfig::default())
        .unwrap()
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
    LabMap {
        dir,
        map: Map::open(&path).unwrap(),
    }
}

/// What the queries under one light gave.
struct Outcome {
    /// Queries whose top hypothesis is the nearest place or a grid neighbour.
    correct: usize,
    /// Queries with a top hypothesis elsewhere.
    wrong: usize,
    /// Heading errors of the correct tops, degrees.
    heading_errors: Vec<f64>,
}

impl Outcome {
    fn share(&self) -> f64 {
        self.correct as f64 / QUERIES as f64
    }
}

/// Localises the 40 seeded queries rendered in `world` against `lab`.
fn queries(lab: &LabMap, world: &World, extractor: &Extractor, verbose: bool) -> Outcome {
    let map = &lab.map;
    let graph = PlaceGraph::of(map);
    let stored = Vocabulary::from_bytes(&map.vocabulary().unwrap().data).unwrap();
    let recognizer = PlaceRecognizer::new(map.signatures(), RecognizerConfig::default())
        .unwrap()
        .with_vocabulary(stored)
        .unwrap();
    let lit = scene(world);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut poses = Vec::new();
    while poses.len() < QUERIES {
        let x = rng.gen_range(ORIGIN[0]..=ORIGIN[0] + f64::from(NX - 1) * SPACING);
        let y = rng.gen_range(ORIGIN[1]..=ORIGIN[1] + f64::from(NY - 1) * SPACING);
        let pose = Pose2::new(x, y, rng.gen_range(-PI..PI));
        let between = map
            .places()
            .iter()
            .all(|p| p.pose.unwrap().distance_to(&pose) >= 0.15);
        if between && free(&lit, &pose) {
            poses.push(pose);
        }
    }
    let results: Vec<_> = poses
        .par_iter()
        .map(|q| recognizer.localize(&features(&lit, q, extractor)).unwrap())
        .collect();
    let mut outcome = Outcome {
        correct: 0,
        wrong: 0,
        heading_errors: Vec::new(),
    };
    let (mut ambiguous, mut direction_errors) = (0, Vec::new());
    for (q, l) in poses.iter().zip(&results) {
        let nearest = map
            .places()
            .iter()
            .min_by(|a, b| {
                let d = |p: &cataglyph_map::Place| p.pose.unwrap().distance_to(q);
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let Some(top) = l.best() else {
            if verbose {
                println!("({:.2}, {:.2}): not localised", q.x, q.y);
            }
            continue;
        };
        let ok = top.place == nearest.id || graph.neighbours(nearest.id).contains(&top.place);
        let place = map.place(top.place).unwrap().pose.unwrap();
        // The place's heading relative to the query's, and the direction of the
        // place in the query's frame.
        let heading_error = wrap(top.heading - (place.heading - q.heading))
            .abs()
            .to_degrees();
        let towards = wrap((place.y - q.y).atan2(place.x - q.x) - q.heading);
        let direction_error = wrap(top.direction - towards).abs().to_degrees();
        if ok {
            outcome.correct += 1;
            outcome.heading_errors.push(heading_error);
            direction_errors.push(direction_error);
        } else {
            outcome.wrong += 1;
        }
        ambiguous += usize::from(l.ambiguous);
        if verbose {
            println!(
                "({:.2}, {:.2}, {:6.1} deg): nearest {}, top {} ({} inliers{}) {}; heading error {:.2} deg, direction error {:.1} deg",
                q.x,
                q.y,
                q.heading.to_degrees(),
                nearest.name,
                top.name,
                top.inliers,
                if l.ambiguous { ", ambiguous" } else { "" },
                if ok { "ok" } else { "WRONG" },
                heading_error,
                direction_error
            );
        }
    }
    let h = &outcome.heading_errors;
    println!(
        "{}: top = nearest or a neighbour for {} of {QUERIES} ({:.1} %), {} elsewhere, {} not localised, {ambiguous} ambiguous; \
         heading error mean {:.2}, median {:.2}, max {:.2} deg; direction error median {:.1}, max {:.1} deg",
        world.name,
        outcome.correct,
        100.0 * outcome.share(),
        outcome.wrong,
        QUERIES - outcome.correct - outcome.wrong,
        h.iter().sum::<f64>() / h.len().max(1) as f64,
        median(h.clone()),
        h.iter().copied().fold(0.0, f64::max),
        median(direction_errors.clone()),
        direction_errors.iter().copied().fold(0.0, f64::max),
    );
    outcome
}

/// The robot lab under other light.
fn relit(world: &World, name: &str, lighting: Lighting) -> World {
    let mut w = world.clone();
    w.name = format!("robot-lab-{name}");
    w.lighting = lighting;
    w
}

#[test]
fn robot_lab_queries_under_dimmed_light_find_their_place() {
    let world = presets::load("robot-lab").unwrap();
    let extractor = Extractor::new(DetectorKind::Mser);
    let lab = lab_map(&world, &extractor, "dim");
    // As `vardy-lab-dim` is to `vardy-lab`: the light at 55 %.
    let dim = relit(
        &world,
        "dim",
        Lighting {
            brightness: 0.55,
            ..world.lighting
        },
    );
    let outcome = queries(&lab, &dim, &extractor, true);
    assert!(
        outcome.share() >= 0.95,
        "{} of {QUERIES} localised at the nearest place or a neighbour",
        outcome.correct
    );
    let mean = outcome.heading_errors.iter().sum::<f64>() / outcome.heading_errors.len() as f64;
    assert!(mean < 1.0, "mean heading error {mean} degrees");
}

/// The same queries under the other lighting variants: figures for
/// docs/localization.md, no requirement.
#[test]
#[ignore = "minutes; figures for docs/localization.md"]
fn robot_lab_queries_under_other_lights() {
    let world = presets::load("robot-lab").unwrap();
    let extractor = Extractor::new(DetectorKind::Mser);
    let lab = lab_map(&world, &extractor, "lights");
    let l = world.lighting;
    for (name, lighting) in [
        ("same", l),
        (
            "bright",
            Lighting {
                brightness: 1.4,
                ..l
            },
        ),
        (
            "moderate",
            Lighting {
                brightness: 0.7,
                directional: 0.4,
                azimuth_deg: 300.0,
                elevation_deg: 35.0,
            },
        ),
        (
            "strong",
            Lighting {
                brightness: 0.8,
                directional: 0.55,
                azimuth_deg: 270.0,
                elevation_deg: 30.0,
            },
        ),
        // vardy-lab-side's light.
        (
            "side",
            Lighting {
                brightness: 0.9,
                directional: 0.7,
                azimuth_deg: 0.0,
                elevation_deg: 15.0,
            },
        ),
    ] {
        queries(&lab, &relit(&world, name, lighting), &extractor, false);
    }
}
