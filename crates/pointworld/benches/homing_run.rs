//! One homing run of the `paper` preset (by the ALV, and by the ALV over matched
//! landmarks), and a batch of 200 (one condition of `cataglyph sim paper`).
use cataglyph_pointworld::{run_batch, run_random, PointSignal, SimConfig};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let cfg = SimConfig::paper();
    c.bench_function("homing_run_paper", |b| {
        let mut i = 0;
        b.iter(|| {
            i += 1;
            run_random(black_box(&cfg), 1, i, false)
        })
    });
    let matched = SimConfig {
        signal: PointSignal::AlvMatched,
        ..SimConfig::paper()
    };
    c.bench_function("homing_run_paper_alv_matched", |b| {
        let mut i = 0;
        b.iter(|| {
            i += 1;
            run_random(black_box(&matched), 1, i, false)
        })
    });
    let mut g = c.benchmark_group("batch");
    g.sample_size(10);
    g.bench_function("homing_200_runs_paper", |b| {
        b.iter(|| run_batch(black_box(&cfg), 200, 1))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
