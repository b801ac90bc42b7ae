//! The planner's graph: places (id, name, optional pose) joined by undirected,
//! weighted edges, plus the edges blocked for the current run.

use std::collections::{HashMap, HashSet};

use cataglyph_core::{PlaceId, Pose2};
use petgraph::graph::{EdgeIndex, NodeIndex, UnGraph};
use petgraph::unionfind::UnionFind;

use crate::PlanError;

/// How much shorter than the straight line an edge may be (relative) before
/// the Euclidean heuristic counts as inadmissible: rounding, nothing more.
const STRAIGHT_LINE_SLACK: f64 = 1e-12;

/// A place as the planner holds it.
#[derive(Debug, Clone)]
pub(crate) struct Node {
    pub(crate) id: PlaceId,
    pub(crate) name: String,
    pub(crate) pose: Option<Pose2>,
}

/// The place graph the robot plans over, and the state of one run: the edges
/// blocked because a leg along them failed.
///
/// Nodes are places (their [`PlaceId`]s, as in the map) with a name and an optional
/// [`Pose2`]; edges are undirected and weighted in metres. An edge given
/// without a weight weighs the Euclidean distance between its two places when
/// both have a pose, else 1.0 (one leg).
///
/// Built from plain lists, so that any source of places can feed it: the
/// navigation crate passes the map's places and edges, e.g.
/// `Planner::new(map.places().iter().map(|p| (p.id, p.name.clone(), p.pose)),
/// map.edges().iter().map(|e| (e.a, e.b, e.weight)))`.
///
/// [`plan`](Planner::plan) searches with A* under the Euclidean heuristic when
/// it is admissible (see [`astar_admissible`](Planner::astar_admissible)) and
/// with Dijkstra otherwise; both give the same route.
#[derive(Debug, Clone)]
pub struct Planner {
    pub(crate) graph: UnGraph<Node, f64>,
    index: HashMap<PlaceId, NodeIndex>,
    by_name: HashMap<String, PlaceId>,
    /// The connected part of the (unblocked) graph each node is in.
    pub(crate) component: Vec<usize>,
    /// Per edge index: blocked for this run.
    pub(crate) blocked: Vec<bool>,
    pub(crate) blocked_count: usize,
    astar: bool,
}

impl Planner {
    /// The graph of these places and edges.
    ///
    /// `places` are `(id, name, pose)`; `edges` are `(a, b, weight)`, each
    /// pair once in either order, weights in metres. Errors: a place id or a
    /// name listed twice, a pose that is not finite, an edge naming an
    /// unknown place, an edge from a place to itself, a pair joined twice, a
    /// weight (given or computed) that is negative, NaN or infinite.
    pub fn new<P, S, E>(places: P, edges: E) -> Result<Self, PlanError>
    where
        P: IntoIterator<Item = (PlaceId, S, Option<Pose2>)>,
        S: Into<String>,
        E: IntoIterator<Item = (PlaceId, PlaceId, Option<f64>)>,
    {
        let mut graph: UnGraph<Node, f64> = UnGraph::default();
        let mut index = HashMap::new();
        let mut by_name = HashMap::new();
        for (id, name, pose) in places {
            let name: String = name.into();
            if index.contains_key(&id) {
                return Err(PlanError::DuplicatePlace(id));
            }
            if let Some(&first) = by_name.get(&name) {
                return Err(PlanError::DuplicateName {
                    name,
                    first,
                    second: id,
                });
            }
            if pose.is_some_and(|p| !(p.x.is_finite() && p.y.is_finite())) {
                return Err(PlanError::BadPose { place: id, name });
            }
            by_name.insert(name.clone(), id);
            index.insert(id, graph.add_node(Node { id, name, pose }));
        }

        let mut astar = graph.node_weights().all(|n| n.pose.is_some());
        let mut pairs = HashSet::new();
        for (a, b, weight) in edges {
            let ends = [a, b].map(|p| {
                index
                    .get(&p)
                    .copied()
                    .ok_or(PlanError::EdgeToUnknownPlace { a, b, unknown: p })
            });
            let [na, nb] = ends;
            let (na, nb) = (na?, nb?);
            if a == b {
                return Err(PlanError::SelfLoop {
                    place: a,
                    name: graph[na].name.clone(),
                });
            }
            if !pairs.insert((a.min(b), a.max(b))) {
                return Err(PlanError::DuplicateEdge {
                    a: a.min(b),
                    b: a.max(b),
                });
            }
            let straight = match (graph[na].pose, graph[nb].pose) {
                (Some(p), Some(q)) => Some(p.distance_to(&q)),
                _ => None,
            };
            let w = weight.or(straight).unwrap_or(1.0);
            if !(w.is_finite() && w >= 0.0) {
                return Err(PlanError::BadWeight { a, b, weight: w });
            }
            if let Some(s) = straight {
                astar &= w >= s - STRAIGHT_LINE_SLACK * (1.0 + s);
            }
            graph.add_edge(na, nb, w);
        }

        let mut parts = UnionFind::new(graph.node_count());
        for e in graph.raw_edges() {
            parts.union(e.source().index(), e.target().index());
        }
        let edge_count = graph.edge_count();
        Ok(Self {
            graph,
            index,
            by_name,
            component: parts.into_labeling(),
            blocked: vec![false; edge_count],
            blocked_count: 0,
            astar,
        })
    }

    /// Number of places.
    pub fn len(&self) -> usize {
        self.graph.node_count()
    }

    /// Whether there are no places.
    pub fn is_empty(&self) -> bool {
        self.graph.node_count() == 0
    }

    /// Number of edges (blocked ones included).
    pub fn edge_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// Whether A* with the Euclidean heuristic finds shortest routes here:
    /// every place has a pose and no edge is shorter than the straight line
    /// between its places (beyond rounding). When it is false, the heuristic
    /// could overestimate, so [`plan`](Planner::plan) and
    /// [`Algorithm::AStar`](crate::Algorithm::AStar) use Dijkstra instead.
    pub fn astar_admissible(&self) -> bool {
        self.astar
    }

    /// Whether a place is in the graph.
    pub fn contains(&self, place: PlaceId) -> bool {
        self.index.contains_key(&place)
    }

    /// The name of a place.
    pub fn name(&self, place: PlaceId) -> Option<&str> {
        self.index.get(&place).map(|&n| self.graph[n].name.as_str())
    }

    /// The names of places (a route's, for printing); an error for a place
    /// that is not in the graph.
    pub fn names(&self, places: &[PlaceId]) -> Result<Vec<&str>, PlanError> {
        places
            .iter()
            .map(|&p| self.name(p).ok_or(PlanError::UnknownPlace(p)))
            .collect()
    }

    /// The place with this name.
    pub fn place_by_name(&self, name: &str) -> Option<PlaceId> {
        self.by_name.get(name).copied()
    }

    /// The place a person means: its name, or `#ID` for its id. A name wins
    /// over the `#ID` reading, so a place named `#4` is found by its name.
    pub fn find(&self, place: &str) -> Result<PlaceId, PlanError> {
        if let Some(id) = self.place_by_name(place) {
            return Ok(id);
        }
        match place.strip_prefix('#').map(str::parse::<PlaceId>) {
            Some(Ok(id)) if self.contains(id) => Ok(id),
            Some(Ok(id)) => Err(PlanError::UnknownPlace(id)),
            _ => Err(PlanError::UnknownName(place.to_string())),
        }
    }

    /// The places an edge joins to a place, ascending by id (blocked edges
    /// included: they are blocked for a run, not gone); empty for a place
    /// that is not in the graph.
    pub fn neighbours(&self, place: PlaceId) -> Vec<PlaceId> {
        let mut n: Vec<PlaceId> = self
            .index
            .get(&place)
            .map(|&i| self.graph.neighbors(i).map(|j| self.graph[j].id).collect())
            .unwrap_or_default();
        n.sort_unstable();
        n
    }

    /// The weight of the edge between two places, in metres.
    pub fn weight(&self, a: PlaceId, b: PlaceId) -> Option<f64> {
        self.edge(a, b).ok().map(|e| self.graph[e])
    }

    /// Blocks the edge between two places for this run: routes planned from
    /// now on avoid it (the navigation loop calls this when the leg between
    /// them failed). Blocking a blocked edge again is no error; an unknown
    /// place or a pair no edge joins is.
    pub fn block(&mut self, a: PlaceId, b: PlaceId) -> Result<(), PlanError> {
        let e = self.edge(a, b)?;
        if !self.blocked[e.index()] {
            self.blocked[e.index()] = true;
            self.blocked_count += 1;
        }
        Ok(())
    }

    /// Whether the edge between two places is blocked (false where there is
    /// no such edge).
    pub fn is_blocked(&self, a: PlaceId, b: PlaceId) -> bool {
        self.edge(a, b).is_ok_and(|e| self.blocked[e.index()])
    }

    /// The blocked edges, each as `(lower id, higher id)`, ascending.
    pub fn blocked(&self) -> Vec<(PlaceId, PlaceId)> {
        let mut edges: Vec<(PlaceId, PlaceId)> = self
            .graph
            .raw_edges()
            .iter()
            .enumerate()
            .filter(|(i, _)| self.blocked[*i])
            .map(|(_, e)| {
                let (a, b) = (self.graph[e.source()].id, self.graph[e.target()].id);
                (a.min(b), a.max(b))
            })
            .collect();
        edges.sort_unstable();
        edges
    }

    /// Unblocks every edge (a new run).
    pub fn unblock_all(&mut self) {
        self.blocked.fill(false);
        self.blocked_count = 0;
    }

    /// The node of a place.
    pub(crate) fn node(&self, place: PlaceId) -> Result<NodeIndex, PlanError> {
        self.index
            .get(&place)
            .copied()
            .ok_or(PlanError::UnknownPlace(place))
    }

    /// The edge between two places.
    fn edge(&self, a: PlaceId, b: PlaceId) -> Result<EdgeIndex, PlanError> {
        let (na, nb) = (self.node(a)?, self.node(b)?);
        self.graph
            .find_edge(na, nb)
            .ok_or_else(|| PlanError::UnknownEdge {
                a,
                a_name: self.graph[na].name.clone(),
                b,
                b_name: self.graph[nb].name.clone(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: u32) -> Planner {
        Planner::new(
            (0..n).map(|i| {
                (
                    PlaceId(i),
                    format!("{i}_0"),
                    Some(Pose2::new(f64::from(i) * 0.5, 0.0, 0.0)),
                )
            }),
            (1..n).map(|i| (PlaceId(i - 1), PlaceId(i), None)),
        )
        .unwrap()
    }

    #[test]
    fn weights_default_to_the_straight_line_else_one() {
        let p = line(3);
        assert_eq!(p.weight(PlaceId(0), PlaceId(1)), Some(0.5));
        assert_eq!(p.weight(PlaceId(2), PlaceId(1)), Some(0.5));
        assert_eq!(p.weight(PlaceId(0), PlaceId(2)), None);
        assert!(p.astar_admissible());

        let p = Planner::new(
            [
                (PlaceId(1), "a", Some(Pose2::new(0.0, 0.0, 0.0))),
                (PlaceId(2), "b", None),
            ],
            [(PlaceId(1), PlaceId(2), None)],
        )
        .unwrap();
        assert_eq!(p.weight(PlaceId(1), PlaceId(2)), Some(1.0));
        assert!(!p.astar_admissible());
    }

    #[test]
    fn a_weight_below_the_straight_line_rules_out_astar() {
        let poses = [
            (PlaceId(0), "a", Some(Pose2::new(0.0, 0.0, 0.0))),
            (PlaceId(1), "b", Some(Pose2::new(3.0, 4.0, 0.0))),
        ];
        assert!(Planner::new(poses, [(PlaceId(0), PlaceId(1), Some(5.0))])
            .unwrap()
            .astar_admissible());
        assert!(Planner::new(poses, [(PlaceId(0), PlaceId(1), Some(7.5))])
            .unwrap()
            .astar_admissible());
        assert!(!Planner::new(poses, [(PlaceId(0), PlaceId(1), Some(4.9))])
            .unwrap()
            .astar_admissible());
    }

    #[test]
    fn bad_lists_are_errors() {
        let two = || [(PlaceId(0), "a", None), (PlaceId(1), "b", None)];
        assert_eq!(
            Planner::new([(PlaceId(0), "a", None), (PlaceId(0), "b", None)], []).unwrap_err(),
            PlanError::DuplicatePlace(PlaceId(0))
        );
        assert!(matches!(
            Planner::new([(PlaceId(0), "a", None), (PlaceId(1), "a", None)], []).unwrap_err(),
            PlanError::DuplicateName {
                first: PlaceId(0),
                second: PlaceId(1),
                ..
            }
        ));
        assert!(matches!(
            Planner::new(
                [(PlaceId(0), "a", Some(Pose2::new(f64::NAN, 0.0, 0.0)))],
                []
            )
            .unwrap_err(),
            PlanError::BadPose {
                place: PlaceId(0),
                ..
            }
        ));
        assert_eq!(
            Planner::new(two(), [(PlaceId(0), PlaceId(7), None)]).unwrap_err(),
            PlanError::EdgeToUnknownPlace {
                a: PlaceId(0),
                b: PlaceId(7),
                unknown: PlaceId(7)
            }
        );
        assert!(matches!(
            Planner::new(two(), [(PlaceId(1), PlaceId(1), None)]).unwrap_err(),
            PlanError::SelfLoop {
                place: PlaceId(1),
                ..
            }
        ));
        assert_eq!(
            Planner::new(
                two(),
                [
                    (PlaceId(0), PlaceId(1), None),
                    (PlaceId(1), PlaceId(0), Some(2.0))
                ]
            )
            .unwrap_err(),
            PlanError::DuplicateEdge {
                a: PlaceId(0),
                b: PlaceId(1)
            }
        );
        for w in [-0.1, f64::NAN, f64::INFINITY] {
            let e = Planner::new(two(), [(PlaceId(0), PlaceId(1), Some(w))]).unwrap_err();
            assert!(
                matches!(
                    e,
                    PlanError::BadWeight {
                        a: PlaceId(0),
                        b: PlaceId(1),
                        ..
                    }
                ),
                "{w}"
            );
            assert_eq!(e.to_string().lines().count(), 1);
        }
        assert!(Planner::new(two(), [(PlaceId(0), PlaceId(1), Some(0.0))]).is_ok());
    }

    #[test]
    fn places_are_found_by_name_or_hash_id() {
        let p = Planner::new([(PlaceId(4), "#9", None), (PlaceId(9), "hall", None)], []).unwrap();
        assert_eq!(p.place_by_name("hall"), Some(PlaceId(9)));
        assert_eq!(p.place_by_name("kitchen"), None);
        assert_eq!(p.find("hall"), Ok(PlaceId(9)));
        assert_eq!(p.find("#4"), Ok(PlaceId(4)));
        assert_eq!(p.find("#9"), Ok(PlaceId(4)), "a name wins over #ID");
        assert_eq!(p.find("#5"), Err(PlanError::UnknownPlace(PlaceId(5))));
        assert_eq!(p.find("#x"), Err(PlanError::UnknownName("#x".into())));
        assert_eq!(p.names(&[PlaceId(9), PlaceId(4)]), Ok(vec!["hall", "#9"]));
        assert_eq!(
            p.names(&[PlaceId(9), PlaceId(5)]),
            Err(PlanError::UnknownPlace(PlaceId(5)))
        );
        assert_eq!((p.len(), p.edge_count(), p.is_empty()), (2, 0, false));
    }

    #[test]
    fn neighbours_are_the_places_an_edge_joins() {
        let mut p = line(4);
        assert_eq!(p.neighbours(PlaceId(1)), [PlaceId(0), PlaceId(2)]);
        assert_eq!(p.neighbours(PlaceId(3)), [PlaceId(2)]);
        p.block(PlaceId(1), PlaceId(2)).unwrap();
        assert_eq!(p.neighbours(PlaceId(2)), [PlaceId(1), PlaceId(3)]);
        assert!(p.neighbours(PlaceId(9)).is_empty());
    }

    #[test]
    fn blocking_is_per_edge_and_checked() {
        let mut p = line(4);
        p.block(PlaceId(2), PlaceId(1)).unwrap();
        p.block(PlaceId(1), PlaceId(2)).unwrap();
        p.block(PlaceId(3), PlaceId(2)).unwrap();
        assert!(
            p.is_blocked(PlaceId(1), PlaceId(2))
                && !p.is_blocked(PlaceId(0), PlaceId(1))
                && !p.is_blocked(PlaceId(0), PlaceId(3))
        );
        assert_eq!(
            p.blocked(),
            vec![(PlaceId(1), PlaceId(2)), (PlaceId(2), PlaceId(3))]
        );
        assert_eq!(p.blocked_count, 2);
        assert!(matches!(
            p.block(PlaceId(0), PlaceId(2)),
            Err(PlanError::UnknownEdge {
                a: PlaceId(0),
                b: PlaceId(2),
                ..
            })
        ));
        assert_eq!(
            p.block(PlaceId(0), PlaceId(8)),
            Err(PlanError::UnknownPlace(PlaceId(8)))
        );
        p.unblock_all();
        assert!(p.blocked().is_empty() && p.blocked_count == 0);
    }
}
