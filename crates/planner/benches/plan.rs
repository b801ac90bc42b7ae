//! Routes on a 100 x 100 grid of places 0.5 m apart (four neighbours each):
//! Dijkstra against A*, corner to corner (every place lies on some shortest
//! route, so both settle the whole grid) and along a row (A* settles the row).
use cataglyph_core::{PlaceId, Pose2};
use cataglyph_planner::{Algorithm, Planner};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

const SIDE: u32 = 100;

fn id(x: u32, y: u32) -> PlaceId {
    PlaceId(y * SIDE + x)
}

fn places() -> impl Iterator<Item = (PlaceId, String, Option<Pose2>)> {
    (0..SIDE * SIDE).map(|i| {
        let (x, y) = (i % SIDE, i / SIDE);
        let pose = Pose2::new(f64::from(x) * 0.5, f64::from(y) * 0.5, 0.0);
        (PlaceId(i), format!("{x}_{y}"), Some(pose))
    })
}

fn edges() -> Vec<(PlaceId, PlaceId, Option<f64>)> {
    let mut edges = Vec::new();
    for y in 0..SIDE {
        for x in 0..SIDE {
            if x + 1 < SIDE {
                edges.push((id(x, y), id(x + 1, y), None));
            }
            if y + 1 < SIDE {
                edges.push((id(x, y), id(x, y + 1), None));
            }
        }
    }
    edges
}

fn bench(c: &mut Criterion) {
    c.bench_function("build_100x100", |b| {
        b.iter(|| Planner::new(places(), edges()).unwrap())
    });
    let planner = Planner::new(places(), edges()).unwrap();
    let queries = [
        ("corner_to_corner", id(0, 0), id(SIDE - 1, SIDE - 1)),
        ("along_a_row", id(10, 50), id(90, 50)),
    ];
    for (query, from, to) in queries {
        for (name, algorithm) in [
            ("dijkstra", Algorithm::Dijkstra),
            ("astar", Algorithm::AStar),
        ] {
            c.bench_function(&format!("{name}_100x100_{query}"), |b| {
                b.iter(|| {
                    planner
                        .plan_with(black_box(from), black_box(to), algorithm)
                        .unwrap()
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
