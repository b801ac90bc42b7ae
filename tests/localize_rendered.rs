//! The localisation experiment on rendered data (issue 6's acceptance test).
//!
//! The map: the bundled `maps/robot-lab.sqlite`, built by `cataglyph map build`
//! from the 4 x 9 grid at 1.0 m from (6.25, 1.0) that `scripts/evaluation.sh`
//! renders (1440 x 360 panoramas, 90 degrees high, the camera 1 m up): MSER
//! features with SIFT descriptors, the grid's four-neighbour edges and a
//! vocabulary trained on the map, read as `cataglyph localize` reads it.
//! Queries: 40 panoramas at seeded random positions between the places (at
//! least 0.15 m from every one) and random headings, under other light.
//! Required: the top hypothesis is the nearest place or a grid neighbour of it
//! for at least 95 % of the queries.
//!
//! `cargo test --test localize_rendered -- --nocapture` prints every query,
//! the share and the heading errors; `-- --ignored --nocapture` runs the same
//! queries under the other lighting variants of docs/localization.md.
//!
//! The same experiment with a camera under a mirror: a map that `map build`
//! makes of rendered `vardy-lab` ring images, once with each orientation of
//! the MSER descriptors, and queries at random headings.
mod common;

use std::f64::consts::PI;
use std::path::PathBuf;

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Feature, Pose2};
use cataglyph_localize::{PlaceRecognizer, RecognizerConfig};
use cataglyph_map::Map;
use cataglyph_nav::places::recognizer;
use cataglyph_nav::MapCamera;
use cataglyph_render::world::Lighting;
use cataglyph_render::{presets, Scene, Supersample, TextureSearch, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A grid of places: its size, spacing and first place.
struct Grid {
    nx: u32,
    ny: u32,
    spacing: f64,
    origin: [f64; 2],
}

/// The grid of the bundled `maps/robot-lab.sqlite`.
const LAB_GRID: Grid = Grid {
    nx: 4,
    ny: 9,
    spacing: 1.0,
    origin: [6.25, 1.0],
};
const QUERIES: usize = 40;

fn scene(world: &World) -> Scene {
    Scene::new(world, &TextureSearch::standard(None)).expect("the robot-lab textures load")
}

/// The bundled map of the grid, the camera it records and its recogniser.
struct LabMap {
    map: Map,
    camera: MapCamera,
    geometry: ImageGeometry,
    recognizer: PlaceRecognizer,
}

fn lab_map() -> LabMap {
    open_map(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/robot-lab.sqlite"))
}

fn open_map(path: &std::path::Path) -> LabMap {
    let map = Map::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let camera = MapCamera::of(map.provenance()).unwrap();
    let geometry = camera.geometry.clone().expect("the map records its camera");
    let recognizer = recognizer(&map, RecognizerConfig::default()).unwrap();
    LabMap {
        map,
        camera,
        geometry,
        recognizer,
    }
}

impl LabMap {
    /// The features of the panorama at `pose`, taken with the map's camera.
    fn features(&self, scene: &Scene, pose: &Pose2) -> Vec<Feature> {
        let height = self.camera.camera_height.unwrap_or(1.0);
        let img = scene
            .render_panorama(pose, height, &self.geometry, Supersample::DEFAULT)
            .unwrap();
        self.camera
            .extractor
            .features(&img, &self.geometry)
            .unwrap()
    }

    /// Whether the camera can stand at `pose` (inside the room, outside every
    /// box): the renderer refuses other poses before it casts a ray.
    fn free(&self, scene: &Scene, pose: &Pose2) -> bool {
        let tiny = ImageGeometry::cylindrical(8, 2, 1.0);
        let height = self.camera.camera_height.unwrap_or(1.0);
        scene
            .render_panorama(pose, height, &tiny, Supersample::new(1).unwrap())
            .is_ok()
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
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

/// Localises the 40 seeded queries rendered in `world` over `grid` against `lab`.
fn queries(lab: &LabMap, grid: &Grid, world: &World, verbose: bool) -> Outcome {
    let map = &lab.map;
    let graph = map.place_graph().unwrap();
    let lit = scene(world);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut poses = Vec::new();
    while poses.len() < QUERIES {
        let [x0, y0] = grid.origin;
        let x = rng.gen_range(x0..=x0 + f64::from(grid.nx - 1) * grid.spacing);
        let y = rng.gen_range(y0..=y0 + f64::from(grid.ny - 1) * grid.spacing);
        let pose = Pose2::new(x, y, rng.gen_range(-PI..PI));
        let between = map
            .places()
            .iter()
            .all(|p| p.pose.unwrap().distance_to(&pose) >= 0.15);
        if between && lab.free(&lit, &pose) {
            poses.push(pose);
        }
    }
    let results: Vec<_> = poses
        .par_iter()
        .map(|q| lab.recognizer.localize(&lab.features(&lit, q)).unwrap())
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
        let heading_error = wrap_pi(top.heading - (place.heading - q.heading))
            .abs()
            .to_degrees();
        let towards = wrap_pi((place.y - q.y).atan2(place.x - q.x) - q.heading);
        let direction_error = wrap_pi(top.direction - towards).abs().to_degrees();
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
    let lab = lab_map();
    // As `vardy-lab-dim` is to `vardy-lab`: the light at 55 %.
    let dim = relit(
        &world,
        "dim",
        Lighting {
            brightness: 0.55,
            ..world.lighting
        },
    );
    let outcome = queries(&lab, &LAB_GRID, &dim, true);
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
    let lab = lab_map();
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
        queries(&lab, &LAB_GRID, &relit(&world, name, lighting), false);
    }
}

/// The mirror map's grid: 4 x 6 places at 0.9 m on `vardy-lab`'s free floor, from
/// the corner `common::mirror_grid` starts at.
const MIRROR_GRID: Grid = Grid {
    nx: 4,
    ny: 6,
    spacing: 0.9,
    origin: [1.35, 1.2],
};

/// A camera under a mirror turns its ring image with the robot. With the MSER
/// regions described along the radial direction (the default) the queries at
/// random headings find their place as the panoramas do; described upright
/// (`map build --orientation upright`), most are not localised at all.
#[test]
fn mirror_queries_at_any_heading_find_their_place() {
    let dir = common::temp("localize-mirror");
    let g = &MIRROR_GRID;
    let grid = common::mirror_grid(&dir, g.nx, g.ny, g.spacing);
    let world = presets::load("vardy-lab").unwrap();
    let mut shares = Vec::new();
    for orientation in ["radial", "upright"] {
        let map = dir.join(format!("{orientation}.sqlite"));
        common::ok(&common::map_build(
            &grid,
            &map,
            &["--orientation", orientation],
        ));
        let mut w = world.clone();
        w.name = format!("vardy-lab, descriptors {orientation}");
        shares.push(queries(&open_map(&map), g, &w, true).share());
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(shares[0] >= 0.95, "radial: {} localised", shares[0]);
    assert!(shares[1] <= 0.5, "upright: {} localised", shares[1]);
}
