//! Speed of global localisation (issue 6): the eight-point and planar RANSAC on
//! synthetic correspondences, descriptor matching, and a query against maps of
//! 100, 1000 and 10,000 places of 500 features each, with the vocabulary
//! shortlist. Everything measured runs on one thread; only the set-up (training
//! the vocabulary, indexing the map) uses rayon, and the command below keeps
//! that on one thread too.
//!
//! RAYON_NUM_THREADS=1 cargo bench -p cataglyph-localize --bench localize
use std::time::Duration;

use cataglyph_core::{Bearing, Descriptor, Feature, PlaceId, Signature};
use cataglyph_localize::essential::{Correspondence, EightPoint, PlanarTwoPoint, RelativePose};
use cataglyph_localize::matching::{match_descriptors, DescriptorSet, MatchConfig};
use cataglyph_localize::ransac::{ransac, Estimator, RansacConfig};
use cataglyph_localize::vocabulary::VocabularyConfig;
use cataglyph_localize::{PlaceRecognizer, RecognizerConfig};
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, UnitSphere};

fn unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from(UnitSphere.sample(rng))
}

fn noisy(rng: &mut ChaCha8Rng, v: &Vector3<f64>) -> Vector3<f64> {
    let n = Normal::new(0.0, 0.2f64.to_radians()).unwrap();
    (v.normalize() + Vector3::new(n.sample(rng), n.sample(rng), n.sample(rng))).normalize()
}

/// `n` correspondences, a fraction `outliers` of them random, the rest of
/// points 2 to 10 m away all around, 0.2 degree noise.
fn correspondences(seed: u64, n: usize, outliers: f64, planar: bool) -> Vec<Correspondence> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (rotation, centre) = if planar {
        (
            Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7),
            Vector3::new(0.6, -0.5, 0.0),
        )
    } else {
        (
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.2, -0.3, 1.0)), 0.9),
            Vector3::new(0.6, -0.5, 0.2),
        )
    };
    (0..n)
        .map(|_| {
            if rng.gen_bool(outliers) {
                return Correspondence::from_vectors(&unit(&mut rng), &unit(&mut rng)).unwrap();
            }
            let x1 = unit(&mut rng) * rng.gen_range(2.0..10.0);
            let x2 = rotation.inverse() * (x1 - centre);
            Correspondence::from_vectors(&noisy(&mut rng, &x1), &noisy(&mut rng, &x2)).unwrap()
        })
        .collect()
}

fn bench_ransac(c: &mut Criterion) {
    let config = RansacConfig::default();
    let general = correspondences(1, 1000, 0.3, false);
    c.bench_function("eight_point_ransac_1000_30pct_outliers", |b| {
        b.iter(|| ransac(&EightPoint::default(), black_box(&general), &config).unwrap())
    });
    let sample: Vec<Correspondence> = correspondences(5, 8, 0.0, false);
    c.bench_function("eight_point_minimal_solve", |b| {
        b.iter(|| EightPoint::default().estimate(black_box(&sample)))
    });
    let planar = correspondences(2, 1000, 0.3, true);
    c.bench_function("planar_two_point_ransac_1000_30pct_outliers", |b| {
        b.iter(|| ransac(&PlanarTwoPoint::default(), black_box(&planar), &config).unwrap())
    });
    let planar = correspondences(3, 200, 0.5, true);
    c.bench_function("planar_two_point_ransac_200_50pct_outliers", |b| {
        b.iter(|| ransac(&PlanarTwoPoint::default(), black_box(&planar), &config).unwrap())
    });
}

fn sift_like(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..128).map(|_| f32::from(rng.gen::<u8>())).collect()
}

fn bench_matching(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let a: Vec<Vec<f32>> = (0..500).map(|_| sift_like(&mut rng)).collect();
    let b: Vec<Vec<f32>> = (0..500).map(|_| sift_like(&mut rng)).collect();
    let (a, b) = (
        DescriptorSet::new(128, a.iter().map(|d| d.as_slice())).unwrap(),
        DescriptorSet::new(128, b.iter().map(|d| d.as_slice())).unwrap(),
    );
    c.bench_function("match_500_by_500_sift", |bench| {
        bench.iter(|| match_descriptors(black_box(&a), black_box(&b), &MatchConfig::default()))
    });
}

/// Place `k` of a synthetic map: 500 points around it, as features.
fn place_points(k: u32) -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + u64::from(k));
    (0..500)
        .map(|_| unit(&mut rng) * rng.gen_range(2.0..10.0))
        .collect()
}

fn signature(k: u32) -> Signature {
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from(k));
    let features = place_points(k)
        .iter()
        .map(|p| Feature {
            bearing: Bearing::from_vector(p).unwrap(),
            scale: 0.0,
            strength: None,
            descriptor: Some(Descriptor(sift_like(&mut rng))),
        })
        .collect();
    Signature::new(PlaceId(k), format!("p{k}"), features)
}

/// The robot 0.5 m from place `k`, turned by 0.8 rad: half of the place's
/// features seen again with changed descriptors, and 250 strangers.
fn query_near(k: u32) -> Vec<Feature> {
    let place = signature(k);
    let truth = RelativePose::planar(0.8, &Vector3::new(0.4, 0.3, 0.0)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut features: Vec<Feature> = place_points(k)
        .iter()
        .zip(&place.features)
        .step_by(2)
        .map(|(p, f)| {
            // Query = first frame: the place sees x2 = R x1 + t.
            let x1 = truth.rotation().inverse() * (p - truth.translation().into_inner() * 0.5);
            let d: Vec<f32> = f
                .descriptor
                .as_ref()
                .unwrap()
                .0
                .iter()
                .map(|v| (v + rng.gen_range(-6.0..6.0f32)).clamp(0.0, 255.0))
                .collect();
            Feature {
                bearing: Bearing::from_vector(&noisy(&mut rng, &x1)).unwrap(),
                scale: 0.0,
                strength: None,
                descriptor: Some(Descriptor(d)),
            }
        })
        .collect();
    features.extend((0..250).map(|_| Feature {
        bearing: Bearing::from_vector(&unit(&mut rng)).unwrap(),
        scale: 0.0,
        strength: None,
        descriptor: Some(Descriptor(sift_like(&mut rng))),
    }));
    features
}

fn bench_query(c: &mut Criterion) {
    let mut group = c.benchmark_group("query_500_features");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    for places in [100u32, 1000, 10_000] {
        let recognizer =
            PlaceRecognizer::new((0..places).map(signature), RecognizerConfig::default()).unwrap();
        let vocabulary = recognizer
            .train_vocabulary(&VocabularyConfig::default())
            .unwrap();
        let words = vocabulary.words();
        let recognizer = recognizer.with_vocabulary(vocabulary).unwrap();
        let target = places / 3;
        let query = query_near(target);
        let found = recognizer.localize(&query).unwrap();
        let best = found.best().expect("the query is localised");
        eprintln!(
            "{places} places, {words} words: top place {} (true {target}), {} inliers of {} matches, heading {:.2} deg (true 45.84)",
            best.place,
            best.inliers,
            best.matches,
            best.heading.to_degrees()
        );
        group.bench_with_input(BenchmarkId::new("map_places", places), &query, |b, q| {
            b.iter(|| recognizer.localize(black_box(q)).unwrap())
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30)
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench_ransac, bench_matching, bench_query
}
criterion_main!(benches);
