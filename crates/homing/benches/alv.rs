//! The ALV home vector (Eq. 3 and 5) for 1000 bearings.
use cataglyph_core::Bearing;
use cataglyph_homing::{home_vector, Snapshot};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn snapshot(rng: &mut ChaCha8Rng, n: usize) -> Snapshot {
    let bearings = (0..n)
        .map(|_| {
            Bearing::new(
                rng.gen_range(0.0..std::f64::consts::TAU),
                rng.gen_range(-0.5..0.5),
            )
        })
        .collect();
    Snapshot::new(bearings, rng.gen_range(-3.0..3.0))
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let current = snapshot(&mut rng, 1000);
    let home = snapshot(&mut rng, 1000);
    c.bench_function("home_vector_1000_bearings", |b| {
        b.iter(|| home_vector(black_box(&current), black_box(&home)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
