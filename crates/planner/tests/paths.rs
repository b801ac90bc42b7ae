//! Shortest routes on grids of places, as the robot's map lays them out:
//! lengths against the grid's geometry and against petgraph's Dijkstra,
//! Dijkstra against A*, ties, one-place routes, unknown and unreachable goals.

use cataglyph_core::{PlaceId, Pose2};
use cataglyph_planner::{Algorithm, PlanError, Planner};
use petgraph::graph::UnGraph;

/// Places as the planner takes them: id, name, pose.
type Places = Vec<(PlaceId, String, Option<Pose2>)>;
/// Edges as the planner takes them: the two places, the weight if given.
type Edges = Vec<(PlaceId, PlaceId, Option<f64>)>;

/// A `w` x `h` grid of places `spacing` apart, id `y * w + x`, named `x_y`;
/// four neighbours, and the diagonals too when `diagonals`.
fn grid(w: u32, h: u32, spacing: f64, diagonals: bool) -> (Places, Edges) {
    let id = |x: u32, y: u32| PlaceId(y * w + x);
    let places = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let pose = Pose2::new(f64::from(x) * spacing, f64::from(y) * spacing, 0.0);
            (PlaceId(i), format!("{x}_{y}"), Some(pose))
        })
        .collect();
    let mut edges = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if x + 1 < w {
                edges.push((id(x, y), id(x + 1, y), None));
            }
            if y + 1 < h {
                edges.push((id(x, y), id(x, y + 1), None));
            }
            if diagonals && x + 1 < w && y + 1 < h {
                edges.push((id(x, y), id(x + 1, y + 1), None));
                edges.push((id(x + 1, y), id(x, y + 1), None));
            }
        }
    }
    (places, edges)
}

fn planner(w: u32, h: u32, spacing: f64, diagonals: bool) -> Planner {
    let (places, edges) = grid(w, h, spacing, diagonals);
    Planner::new(places, edges).unwrap()
}

#[test]
fn a_grid_route_is_as_long_as_the_city_block_distance() {
    let p = planner(5, 4, 0.5, false);
    assert!(p.astar_admissible());
    let from = p.place_by_name("0_0").unwrap();
    let to = p.place_by_name("4_3").unwrap();
    for algorithm in [Algorithm::Dijkstra, Algorithm::AStar] {
        let r = p.plan_with(from, to, algorithm).unwrap();
        assert!(
            (r.length - 3.5).abs() < 1e-12,
            "{algorithm:?}: {}",
            r.length
        );
        // Ties between the C(7, 3) shortest routes go to the lowest ids: along
        // row 0 first (id + 1 < id + 5), then up the last column.
        assert_eq!(
            p.names(&r.places).unwrap(),
            ["0_0", "1_0", "2_0", "3_0", "4_0", "4_1", "4_2", "4_3"]
        );
        // Backwards, the lowest ids first again: from 4_3 (id 19) the lower
        // neighbour is 4_2 (id 14), not 3_3 (id 18), so down the column first.
        let back = p.plan_with(to, from, algorithm).unwrap();
        assert_eq!(
            p.names(&back.places).unwrap(),
            ["4_3", "4_2", "4_1", "4_0", "3_0", "2_0", "1_0", "0_0"]
        );
    }
}

#[test]
fn dijkstra_and_astar_agree_with_petgraph_on_every_pair() {
    let (w, h) = (6, 5);
    let (places, edges) = grid(w, h, 0.5, true);
    let p = Planner::new(places.clone(), edges.clone()).unwrap();
    assert!(p.astar_admissible());
    let mut reference: UnGraph<(), f64> = UnGraph::default();
    let nodes: Vec<_> = places.iter().map(|_| reference.add_node(())).collect();
    for &(a, b, _) in &edges {
        let (a, b) = (a.0 as usize, b.0 as usize);
        let d = places[a].2.unwrap().distance_to(&places[b].2.unwrap());
        reference.add_edge(nodes[a], nodes[b], d);
    }
    for from in 0..w * h {
        let lengths =
            petgraph::algo::dijkstra(&reference, nodes[from as usize], None, |e| *e.weight());
        for to in 0..w * h {
            let d = p
                .plan_with(PlaceId(from), PlaceId(to), Algorithm::Dijkstra)
                .unwrap();
            let a = p
                .plan_with(PlaceId(from), PlaceId(to), Algorithm::AStar)
                .unwrap();
            assert_eq!(d, a, "{from} -> {to}");
            assert!(
                (d.length - lengths[&nodes[to as usize]]).abs() < 1e-9,
                "{from} -> {to}"
            );
            assert_eq!(
                (d.places[0], *d.places.last().unwrap()),
                (PlaceId(from), PlaceId(to))
            );
            let sum: f64 = d.legs().map(|(x, y)| p.weight(x, y).unwrap()).sum();
            assert!((sum - d.length).abs() < 1e-12);
        }
    }
    // The diagonal is the short cut: corner to corner of a 6 x 5 grid is four
    // diagonals and one straight step.
    let r = p.plan(PlaceId(0), PlaceId(w * h - 1)).unwrap();
    assert!((r.length - (4.0 * 0.5 * 2f64.sqrt() + 0.5)).abs() < 1e-12);
}

#[test]
fn ties_go_to_the_lowest_ids_whatever_the_input_order() {
    // A diamond 7 - {2, 5} - 9 of equal sides, listed in two orders.
    let places = [
        (PlaceId(9), "top"),
        (PlaceId(5), "left"),
        (PlaceId(7), "bottom"),
        (PlaceId(2), "right"),
    ];
    let edges = [(7, 5), (5, 9), (7, 2), (2, 9)].map(|(a, b)| (PlaceId(a), PlaceId(b)));
    let forward = Planner::new(
        places.map(|(i, n)| (i, n, None)),
        edges.map(|(a, b)| (a, b, Some(1.0))),
    )
    .unwrap();
    let mut reversed_places = places;
    reversed_places.reverse();
    let mut reversed_edges = edges.map(|(a, b)| (b, a));
    reversed_edges.reverse();
    let backward = Planner::new(
        reversed_places.map(|(i, n)| (i, n, None)),
        reversed_edges.map(|(a, b)| (a, b, Some(1.0))),
    )
    .unwrap();
    for p in [&forward, &backward] {
        assert_eq!(
            p.plan(PlaceId(7), PlaceId(9)).unwrap().places,
            vec![PlaceId(7), PlaceId(2), PlaceId(9)]
        );
        assert_eq!(
            p.plan(PlaceId(9), PlaceId(7)).unwrap().places,
            vec![PlaceId(9), PlaceId(2), PlaceId(7)]
        );
        assert_eq!(
            p.plan(PlaceId(5), PlaceId(2)).unwrap().places,
            vec![PlaceId(5), PlaceId(7), PlaceId(2)]
        );
    }
}

#[test]
fn start_and_goal_alike_is_a_route_of_one_place() {
    let p = planner(3, 3, 0.5, false);
    for algorithm in [Algorithm::Dijkstra, Algorithm::AStar] {
        let r = p.plan_with(PlaceId(4), PlaceId(4), algorithm).unwrap();
        assert_eq!(r.places, vec![PlaceId(4)]);
        assert_eq!(r.length, 0.0);
        assert_eq!(r.legs().count(), 0);
    }
    // Even a place without edges.
    let lonely = Planner::new([(PlaceId(3), "alone", None)], []).unwrap();
    assert_eq!(
        lonely.plan(PlaceId(3), PlaceId(3)).unwrap().places,
        vec![PlaceId(3)]
    );
}

#[test]
fn unknown_places_are_errors() {
    let p = planner(3, 3, 0.5, false);
    assert_eq!(
        p.plan(PlaceId(0), PlaceId(99)),
        Err(PlanError::UnknownPlace(PlaceId(99)))
    );
    assert_eq!(
        p.plan(PlaceId(42), PlaceId(0)),
        Err(PlanError::UnknownPlace(PlaceId(42)))
    );
    assert_eq!(
        p.plan(PlaceId(42), PlaceId(42)),
        Err(PlanError::UnknownPlace(PlaceId(42)))
    );
    assert_eq!(p.find("9_9"), Err(PlanError::UnknownName("9_9".into())));
    assert_eq!(
        p.find("#12").unwrap_err().to_string(),
        "no place 12 in the graph"
    );
}

#[test]
fn a_goal_in_another_part_of_the_graph_is_unreachable() {
    // Two 2 x 2 grids side by side, not joined; the second lacks poses, so
    // only Dijkstra can run.
    let (mut places, mut edges) = grid(2, 2, 0.5, false);
    places.extend((10..14).map(|i| (PlaceId(i), format!("b{i}"), None)));
    edges.extend([
        (PlaceId(10), PlaceId(11), None),
        (PlaceId(11), PlaceId(13), None),
        (PlaceId(13), PlaceId(12), None),
        (PlaceId(12), PlaceId(10), None),
    ]);
    let p = Planner::new(places, edges).unwrap();
    assert!(!p.astar_admissible());
    assert_eq!(
        p.plan(PlaceId(10), PlaceId(13)).unwrap().length,
        2.0,
        "unit weights without poses"
    );
    let e = p.plan(PlaceId(3), PlaceId(13)).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::Unreachable {
                from: PlaceId(3),
                to: PlaceId(13),
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "no path from place 3 (1_1) to place 13 (b13): they are in different parts of the graph"
    );
}
