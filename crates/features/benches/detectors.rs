//! MSER and DoG+SIFT on a real 2048 x 512 panorama (`panoramas/grossmugl`),
//! OpenCV called directly beside the wrapper on the same image, so that the
//! wrapper's cost (circular padding at the seam, conversion to features) shows as
//! a ratio; and the grey-level mappings of `Photometric` on the same image.
use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_features::{load_gray, DetectorKind, Extractor, Photometric};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use opencv::core::{KeyPoint, Mat, Point, Rect, Vector};
use opencv::features2d::{MSER, SIFT};
use opencv::prelude::*;

fn bench(c: &mut Criterion) {
    let path = cataglyph_testdata::path("panoramas/grossmugl/grossmugl.png");
    let mat = opencv::imgcodecs::imread(&path, opencv::imgcodecs::IMREAD_GRAYSCALE).unwrap();
    let img = load_gray(&path).unwrap();
    let geometry = ImageGeometry::Equirectangular {
        width: 2048,
        rows: 512,
        top_elevation_deg: 11.25,
        bottom_elevation_deg: -90.0,
        columns: Columns::Clockwise,
    };
    let mut g = c.benchmark_group("grossmugl_2048x512");
    g.sample_size(10);
    g.bench_function("mser_opencv", |b| {
        let mut mser = MSER::create_def().unwrap();
        b.iter(|| {
            let (mut regions, mut boxes) = (Vector::<Vector<Point>>::new(), Vector::<Rect>::new());
            mser.detect_regions(black_box(&mat), &mut regions, &mut boxes)
                .unwrap();
            regions.len()
        })
    });
    let mser = Extractor {
        descriptors: false,
        ..Extractor::new(DetectorKind::Mser)
    };
    g.bench_function("mser_cataglyph", |b| {
        b.iter(|| mser.features(black_box(&img), &geometry).unwrap().len())
    });
    let unpadded = Extractor {
        seam_padding: 0,
        ..mser
    };
    g.bench_function("mser_cataglyph_no_seam", |b| {
        b.iter(|| unpadded.features(black_box(&img), &geometry).unwrap().len())
    });
    g.bench_function("dog_sift_opencv", |b| {
        let mut sift = SIFT::create_def().unwrap();
        b.iter(|| {
            let (mut kps, mut desc) = (Vector::<KeyPoint>::new(), Mat::default());
            sift.detect_and_compute(
                black_box(&mat),
                &opencv::core::no_array(),
                &mut kps,
                &mut desc,
                false,
            )
            .unwrap();
            kps.len()
        })
    });
    let dog = Extractor::new(DetectorKind::Dog);
    g.bench_function("dog_sift_cataglyph", |b| {
        b.iter(|| dog.features(black_box(&img), &geometry).unwrap().len())
    });
    // The grey-level mappings alone (what `--photometric` adds before a
    // detector).
    for p in [Photometric::Log, Photometric::Local] {
        g.bench_function(format!("photometric_{p}"), |b| {
            b.iter(|| black_box(p.apply(black_box(&img), true)).width())
        });
    }
    let mser_sift = Extractor::new(DetectorKind::Mser);
    g.bench_function("mser_sift_cataglyph", |b| {
        b.iter(|| {
            mser_sift
                .features(black_box(&img), &geometry)
                .unwrap()
                .len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
