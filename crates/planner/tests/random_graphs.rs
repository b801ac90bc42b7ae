//! Small random place graphs, routes checked against brute force: every
//! simple path from start to goal enumerated, the shortest kept, ties to the
//! least sequence of ids. Dijkstra and A* must both give exactly that route,
//! with and without blocked edges, and the right error where there is none.
//!
//! Seeded: proptest draws a seed (from a fixed seed of its own) and ChaCha8
//! builds the graph from it, so a failure names the seed that rebuilds it.

use cataglyph_core::{PlaceId, Pose2};
use cataglyph_planner::{Algorithm, PlanError, Planner, Route};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random graph as lists, and a random set of edges to block.
struct Case {
    places: Vec<(PlaceId, String, Option<Pose2>)>,
    edges: Vec<(PlaceId, PlaceId, Option<f64>)>,
    blocked: Vec<(PlaceId, PlaceId)>,
}

fn case(seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = rng.gen_range(1..=7u32);
    // Ids neither dense nor in order.
    let mut ids: Vec<PlaceId> = (0..n)
        .map(|i| PlaceId(i * 3 + rng.gen_range(0..3)))
        .collect();
    for i in (1..ids.len()).rev() {
        ids.swap(i, rng.gen_range(0..=i));
    }
    let posed = rng.gen_bool(0.7);
    let places: Vec<_> = ids
        .iter()
        .map(|&id| {
            let pose = (posed || rng.gen_bool(0.3))
                .then(|| Pose2::new(rng.gen_range(0.0..3.0), rng.gen_range(0.0..3.0), 0.0));
            (id, format!("p{id}"), pose)
        })
        .collect();
    let density = rng.gen_range(0.2..0.9);
    // How weights are given: from the poses, small integers (many ties),
    // longer than the line (A* admissible), or anything.
    let style = rng.gen_range(0..4);
    let mut edges = Vec::new();
    let mut blocked = Vec::new();
    for i in 0..places.len() {
        for j in i + 1..places.len() {
            if !rng.gen_bool(density) {
                continue;
            }
            let line = match (places[i].2, places[j].2) {
                (Some(p), Some(q)) => p.distance_to(&q),
                _ => 1.0,
            };
            let weight = match style {
                0 => None,
                1 => Some(f64::from(rng.gen_range(0..=3u8))),
                2 => Some(line * rng.gen_range(1.0..2.0)),
                _ => Some(rng.gen_range(0.0..4.0)),
            };
            let (a, b) = if rng.gen_bool(0.5) {
                (places[i].0, places[j].0)
            } else {
                (places[j].0, places[i].0)
            };
            edges.push((a, b, weight));
            if rng.gen_bool(0.15) {
                blocked.push((a, b));
            }
        }
    }
    Case {
        places,
        edges,
        blocked,
    }
}

/// The least-ids shortest simple path from `from` to `to` over the edges not
/// blocked, by enumeration; `None` where there is no path.
fn brute_force(p: &Planner, c: &Case, from: PlaceId, to: PlaceId) -> Option<Route> {
    fn extend(
        p: &Planner,
        c: &Case,
        to: PlaceId,
        path: &mut Vec<PlaceId>,
        length: f64,
        all: &mut Vec<(Vec<PlaceId>, f64)>,
    ) {
        let u = *path.last().unwrap();
        if u == to {
            all.push((path.clone(), length));
            return;
        }
        for &(v, _, _) in &c.places {
            if path.contains(&v) || p.is_blocked(u, v) {
                continue;
            }
            if let Some(w) = p.weight(u, v) {
                path.push(v);
                extend(p, c, to, path, length + w, all);
                path.pop();
            }
        }
    }
    let mut all = Vec::new();
    extend(p, c, to, &mut vec![from], 0.0, &mut all);
    let best = all.iter().map(|(_, l)| *l).fold(f64::INFINITY, f64::min);
    all.into_iter()
        .filter(|(_, l)| *l <= best + 1e-9 * (1.0 + best))
        .min_by(|x, y| x.0.cmp(&y.0))
        .map(|(places, length)| Route { places, length })
}

fn check(p: &Planner, c: &Case) -> Result<(), TestCaseError> {
    for &(from, _, _) in &c.places {
        for &(to, _, _) in &c.places {
            let expected = brute_force(p, c, from, to);
            for algorithm in [Algorithm::Dijkstra, Algorithm::AStar] {
                let got = p.plan_with(from, to, algorithm);
                match (&expected, got) {
                    (Some(e), Ok(r)) => {
                        prop_assert_eq!(&r.places, &e.places, "{:?} {} -> {}", algorithm, from, to);
                        prop_assert!((r.length - e.length).abs() <= 1e-9 * (1.0 + e.length));
                    }
                    (None, Err(PlanError::Unreachable { .. } | PlanError::Blocked { .. })) => {}
                    (e, got) => prop_assert!(
                        false,
                        "{:?} {} -> {}: expected {:?}, got {:?}",
                        algorithm,
                        from,
                        to,
                        e,
                        got
                    ),
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1000,
        rng_seed: RngSeed::Fixed(20_240_611),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn routes_are_the_least_ids_shortest_paths(seed in any::<u64>()) {
        let mut c = case(seed);
        let mut p = Planner::new(c.places.clone(), c.edges.clone()).unwrap();
        let blocked = std::mem::take(&mut c.blocked);
        check(&p, &c)?;
        for &(a, b) in &blocked {
            p.block(a, b).unwrap();
        }
        check(&p, &c)?;
        // Blocked goals that the open graph reaches are `Blocked`, never
        // `Unreachable`.
        for &(from, _, _) in &c.places {
            for &(to, _, _) in &c.places {
                if let Err(PlanError::Blocked { .. }) = p.plan(from, to) {
                    let mut open = p.clone();
                    open.unblock_all();
                    prop_assert!(open.plan(from, to).is_ok());
                }
            }
        }
    }
}
