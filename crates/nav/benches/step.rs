//! What one homing step of the loop costs on the bundled robot-lab map: the
//! rendered panorama, its features with and without descriptors, the
//! essential-matrix check against one place, the matched ALV's, the stable
//! ALV's and the scale-space home vector against it, a global localisation, and the
//! visual heading fixes on top of it: the verified geometry's (given the
//! localisation) and the image-difference compass's (the panorama's strip
//! against the place's, and the strip itself).
//!
//! ```sh
//! cargo bench -p cataglyph-nav --bench step
//! ```
use std::path::PathBuf;
use std::sync::Arc;

use cataglyph_core::Pose2;
use cataglyph_core::{Strip, StripSampler};
use cataglyph_features::Extractor;
use cataglyph_localize::{LandmarkSource, RecognizerConfig};
use cataglyph_map::Map;
use cataglyph_nav::heading::{map_fix, strip_fix, HeadingConfig};
use cataglyph_nav::places::{matched_vector, scale_vector};
use cataglyph_nav::source::frame_to_gray;
use cataglyph_nav::{MapCamera, NavConfig, NavMap};
use cataglyph_render::{presets, Scene, TextureSearch};
use cataglyph_robot_api::Camera;
use cataglyph_sim::{PanoramaCameraConfig, PoseSource, SimPanoramaCamera};
use criterion::{criterion_group, criterion_main, Criterion};

fn step(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../maps/robot-lab.sqlite");
    let map = Map::open(&path).expect("the bundled map");
    let camera = MapCamera::of(map.provenance()).unwrap();
    let nav = NavMap::new(&map, RecognizerConfig::default()).unwrap();
    let geometry = camera.geometry.clone().unwrap();
    let world = presets::load("robot-lab").unwrap();
    let scene = Arc::new(Scene::new(&world, &TextureSearch::standard(None)).unwrap());
    // Between places 1_2 and 1_3, turned.
    let truth: PoseSource = Arc::new(|| Pose2::new(7.3, 3.4, 0.5));
    let mut cam = SimPanoramaCamera::new(scene, truth, PanoramaCameraConfig::default()).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap();
    let frame = rt.block_on(cam.capture()).unwrap();
    let image = frame_to_gray(&frame).unwrap();
    let bare = Extractor {
        descriptors: false,
        ..camera.extractor
    };
    let features = camera.extractor.features(&image, &geometry).unwrap();
    let target = nav.place_named("1_3").unwrap().id;

    let mut g = c.benchmark_group("homing step");
    g.sample_size(10);
    g.bench_function("render the panorama (1440 x 360, 2 x 2 rays)", |b| {
        b.iter(|| rt.block_on(cam.capture()).unwrap())
    });
    g.bench_function("MSER regions to bearings", |b| {
        b.iter(|| bare.features(&image, &geometry).unwrap())
    });
    g.bench_function("MSER with SIFT descriptors", |b| {
        b.iter(|| camera.extractor.features(&image, &geometry).unwrap())
    });
    g.bench_function("verify against the next place", |b| {
        b.iter(|| {
            nav.recognizer()
                .localize_among(&features, &[target])
                .unwrap()
        })
    });
    let band = NavConfig::default().band;
    let home = nav.place(target).unwrap().compass;
    g.bench_function("matched ALV home vector against the next place", |b| {
        b.iter(|| {
            let pairs = nav
                .shared_landmarks(&features, target, band, LandmarkSource::Matches)
                .unwrap();
            matched_vector(&pairs, 0.5, home).unwrap()
        })
    });
    let model = nav.stability().unwrap();
    let stable_home = cataglyph_homing::Snapshot::new(
        band.select(nav.place(target).unwrap().stable.as_deref().unwrap(), |b| b)
            .copied()
            .collect(),
        home,
    );
    g.bench_function("stable ALV home vector against the next place", |b| {
        b.iter(|| {
            let kept = model.stable(&features).unwrap();
            let bearings: Vec<_> = kept.iter().map(|f| f.bearing).collect();
            let now = cataglyph_homing::Snapshot::new(
                band.select(&bearings, |b| b).copied().collect(),
                0.5,
            );
            cataglyph_homing::home_vector(&now, &stable_home).unwrap()
        })
    });
    g.bench_function("scale-space home vector against the next place", |b| {
        b.iter(|| {
            let pairs = nav
                .shared_landmarks(&features, target, band, LandmarkSource::Matches)
                .unwrap();
            scale_vector(&pairs, 0.5).unwrap()
        })
    });
    g.bench_function("localise among all 36 places", |b| {
        b.iter(|| nav.recognizer().localize(&features).unwrap())
    });
    // The heading on top of localisation.
    let place = nav.place(target).unwrap();
    let located = nav
        .recognizer()
        .localize_among(&features, &[target])
        .unwrap();
    let verified = located.best().expect("the panorama verifies against 1_3");
    g.bench_function("visual heading fix from the verified geometry", |b| {
        b.iter(|| map_fix(place, verified))
    });
    let spec = camera.strip.expect("the bundled map stores strips");
    let sampler = StripSampler::new(&geometry, spec, 0.0).unwrap();
    g.bench_function("the panorama's strip (360 x 12)", |b| {
        b.iter(|| sampler.strip(&image).unwrap())
    });
    let strip = Strip::of_image(&image, &geometry, spec).unwrap();
    let min = HeadingConfig::default().min_distinctness;
    g.bench_function(
        "visual heading fix from the image-difference compass",
        |b| b.iter(|| strip_fix(place, &strip, min).unwrap()),
    );
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
