//! A 1440 x 360 panorama of `robot-lab` (2 x 2 rays per pixel) on one core, and
//! on all cores.
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::Pose2;
use cataglyph_render::{presets, Scene, Supersample, TextureSearch};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let scene = Scene::new(
        &presets::load("robot-lab").unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap();
    let g = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
    let pose = Pose2::new(7.5, 4.0, 0.0);
    let render = || {
        scene
            .render_panorama(black_box(&pose), 1.0, &g, Supersample::DEFAULT)
            .unwrap()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut group = c.benchmark_group("render");
    group.sample_size(20);
    group.bench_function("robot_lab_1440x360_one_core", |b| {
        b.iter(|| one.install(render))
    });
    group.bench_function("robot_lab_1440x360_all_cores", |b| b.iter(render));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
