//! Shortest routes: Dijkstra, or A* under the Euclidean heuristic, then a walk
//! that breaks ties between routes of equal length by the lowest place ids.
//!
//! The search runs backwards, from the goal, and keeps settling nodes until
//! every node that lies on some shortest route has its exact distance to the
//! goal. The route is then walked forwards from the start along "tight" edges
//! (`d(u) = w(u, v) + d(v)`), taking the lowest id at every fork that can still
//! reach the goal without revisiting a place. Dijkstra and A* therefore return
//! the same route, the lexicographically least of the shortest ones.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use cataglyph_core::PlaceId;
use petgraph::graph::NodeIndex;
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};

use crate::{PlanError, Planner};

/// Lengths that differ by less than this (relative to 1 m + the route's
/// length) are equal: sums of the same weights in another order round
/// differently.
const TIE: f64 = 1e-9;

/// No node (the goal's parent, an unreached node's).
const NONE: usize = usize::MAX;

/// Which search finds the route. Both return the same route; A* settles fewer
/// places when the goal lies in one direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Algorithm {
    /// Dijkstra's algorithm: always available.
    Dijkstra,
    /// A* with the straight-line distance as heuristic. Used only where
    /// [`Planner::astar_admissible`] holds (every place has a pose, no edge
    /// shorter than the straight line); elsewhere the heuristic could
    /// overestimate and miss the shortest route, so Dijkstra runs instead.
    AStar,
}

/// A route through the place graph: the places from start to goal, and its
/// length (the sum of its edges' weights, metres).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// Place ids, start first, goal last; one place when start is the goal.
    pub places: Vec<PlaceId>,
    /// Length, metres (0 for a route of one place).
    pub length: f64,
}

impl Route {
    /// The legs of the route, `(from, to)` in order: what the robot homes along.
    pub fn legs(&self) -> impl Iterator<Item = (PlaceId, PlaceId)> + '_ {
        self.places.windows(2).map(|w| (w[0], w[1]))
    }
}

/// A node in the search's queue, least `f` first (then lowest index, so that
/// the order never depends on the heap's internals).
#[derive(Debug, PartialEq)]
struct Queued {
    f: f64,
    node: usize,
}

impl Eq for Queued {}

impl Ord for Queued {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// What the backward search leaves: per node, its distance to the goal, the
/// next node towards the goal, and whether that distance is final.
struct Distances {
    to_goal: Vec<f64>,
    parent: Vec<usize>,
    settled: Vec<bool>,
}

impl Planner {
    /// The shortest route from `start` to `goal` avoiding blocked edges: A*
    /// where [`astar_admissible`](Planner::astar_admissible), else Dijkstra.
    ///
    /// Among routes of equal length the one whose sequence of ids is least
    /// wins (at each fork, the lowest id). Errors: an unknown start or goal,
    /// a goal in another part of the graph, a goal only blocked edges lead to.
    pub fn plan(&self, start: PlaceId, goal: PlaceId) -> Result<Route, PlanError> {
        self.plan_with(start, goal, Algorithm::AStar)
    }

    /// [`plan`](Planner::plan) with a given search;
    /// [`Algorithm::AStar`] falls back to Dijkstra where the heuristic is not
    /// admissible.
    pub fn plan_with(
        &self,
        start: PlaceId,
        goal: PlaceId,
        algorithm: Algorithm,
    ) -> Result<Route, PlanError> {
        let (s, g) = (self.node(start)?, self.node(goal)?);
        if s == g {
            return Ok(Route {
                places: vec![start],
                length: 0.0,
            });
        }
        let names = || (self.graph[s].name.clone(), self.graph[g].name.clone());
        if self.component[s.index()] != self.component[g.index()] {
            let (from_name, to_name) = names();
            return Err(PlanError::Unreachable {
                from: start,
                from_name,
                to: goal,
                to_name,
            });
        }
        let astar = algorithm == Algorithm::AStar && self.astar_admissible();
        let d = self.distances(s, g, astar);
        if !d.settled[s.index()] {
            let (from_name, to_name) = names();
            return Err(PlanError::Blocked {
                from: start,
                from_name,
                to: goal,
                to_name,
                blocked: self.blocked_count,
            });
        }
        Ok(self.walk(&d, s, g))
    }

    /// The leg from `current` to `failed_next` failed: blocks that edge and
    /// plans again from `current` to `goal` (the navigation loop's call).
    /// Where the robot ended up somewhere else, call
    /// [`block`](Planner::block) and [`plan`](Planner::plan) instead.
    pub fn replan(
        &mut self,
        current: PlaceId,
        failed_next: PlaceId,
        goal: PlaceId,
    ) -> Result<Route, PlanError> {
        self.block(current, failed_next)?;
        self.plan(current, goal)
    }

    /// Distances to `goal`, exact for every node on a shortest route from
    /// `start` (unless `start` cannot be reached over unblocked edges).
    fn distances(&self, start: NodeIndex, goal: NodeIndex, astar: bool) -> Distances {
        let n = self.graph.node_count();
        let mut d = Distances {
            to_goal: vec![f64::INFINITY; n],
            parent: vec![NONE; n],
            settled: vec![false; n],
        };
        let from = self.graph[start].pose;
        // The search runs from the goal, so A* aims at the start.
        let h = |v: usize| match (astar, from, self.graph[NodeIndex::new(v)].pose) {
            (true, Some(p), Some(q)) => p.distance_to(&q),
            _ => 0.0,
        };
        let mut queue = BinaryHeap::new();
        d.to_goal[goal.index()] = 0.0;
        queue.push(Queued {
            f: h(goal.index()),
            node: goal.index(),
        });
        // Once the start is settled, keep settling whatever could still tie
        // with its distance, so the walk sees every shortest route.
        let mut bound = f64::INFINITY;
        while let Some(Queued { f, node: v }) = queue.pop() {
            if f > bound {
                break;
            }
            if d.settled[v] {
                continue;
            }
            d.settled[v] = true;
            if v == start.index() {
                bound = d.to_goal[v] + tie(d.to_goal[v]);
            }
            for e in self.graph.edges(NodeIndex::new(v)) {
                let u = if e.source().index() == v {
                    e.target().index()
                } else {
                    e.source().index()
                };
                if self.blocked[e.id().index()] || d.settled[u] {
                    continue;
                }
                let through = d.to_goal[v] + e.weight();
                if through < d.to_goal[u] {
                    d.to_goal[u] = through;
                    d.parent[u] = v;
                    queue.push(Queued {
                        f: through + h(u),
                        node: u,
                    });
                }
            }
        }
        d
    }

    /// The least-ids shortest route from `start` (settled) to `goal`.
    fn walk(&self, d: &Distances, start: NodeIndex, goal: NodeIndex) -> Route {
        let tol = tie(d.to_goal[start.index()]);
        let mut visited = vec![false; self.graph.node_count()];
        let mut places = vec![self.graph[start].id];
        let mut length = 0.0;
        let mut u = start.index();
        visited[u] = true;
        while u != goal.index() {
            let mut next: Vec<(PlaceId, usize, f64)> = self
                .tight(d, u, tol)
                .filter(|&(v, _)| !visited[v])
                .map(|(v, w)| (self.graph[NodeIndex::new(v)].id, v, w))
                .collect();
            next.sort_by_key(|&(id, _, _)| id);
            let Some(&(id, v, w)) = next
                .iter()
                .find(|&&(_, v, _)| self.reaches_goal(d, v, goal.index(), &visited, tol))
            else {
                // Unreachable: the parent chain from `u` stays tight and free of
                // visited places. Should rounding ever defeat that, the
                // search's own shortest route is still a right answer.
                return self.parent_chain(d, start, goal);
            };
            visited[v] = true;
            places.push(id);
            length += w;
            u = v;
        }
        Route { places, length }
    }

    /// The unblocked edges `u -> v` to settled nodes that lie on a shortest
    /// route to the goal: `w + d(v) = d(u)`, within `tol`.
    fn tight<'a>(
        &'a self,
        d: &'a Distances,
        u: usize,
        tol: f64,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        self.graph
            .edges(NodeIndex::new(u))
            .filter(|e| !self.blocked[e.id().index()])
            .map(move |e| {
                let v = if e.source().index() == u {
                    e.target().index()
                } else {
                    e.source().index()
                };
                (v, *e.weight())
            })
            .filter(move |&(v, w)| d.settled[v] && d.to_goal[v] + w <= d.to_goal[u] + tol)
    }

    /// Whether the goal can be reached from `v` along tight edges without
    /// visiting a place in `visited`. The search's parent chain almost always
    /// shows it at once; zero-length edges can need a real search.
    fn reaches_goal(
        &self,
        d: &Distances,
        v: usize,
        goal: usize,
        visited: &[bool],
        tol: f64,
    ) -> bool {
        let mut x = v;
        while x != goal && x != NONE && !visited[x] {
            x = d.parent[x];
        }
        if x == goal {
            return true;
        }
        let mut seen = visited.to_vec();
        seen[v] = true;
        let mut stack = vec![v];
        while let Some(x) = stack.pop() {
            if x == goal {
                return true;
            }
            for (y, _) in self.tight(d, x, tol) {
                if !seen[y] {
                    seen[y] = true;
                    stack.push(y);
                }
            }
        }
        false
    }

    /// The search's own route: the parent chain from `start` to `goal`.
    fn parent_chain(&self, d: &Distances, start: NodeIndex, goal: NodeIndex) -> Route {
        let mut places = vec![self.graph[start].id];
        let mut x = start.index();
        while x != goal.index() && d.parent[x] != NONE {
            x = d.parent[x];
            places.push(self.graph[NodeIndex::new(x)].id);
        }
        Route {
            places,
            length: d.to_goal[start.index()],
        }
    }
}

/// The tolerance for ties on a route of about this length.
fn tie(length: f64) -> f64 {
    TIE * (1.0 + length)
}

#[cfg(test)]
mod tests {
    use cataglyph_core::Pose2;

    use super::*;

    /// A square 0-1-2-3 of unit edges with a diagonal 0-2 of `diagonal`.
    fn square(diagonal: f64) -> Planner {
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        Planner::new(
            corners.iter().enumerate().map(|(i, &(x, y))| {
                (
                    PlaceId(i as u32),
                    format!("c{i}"),
                    Some(Pose2::new(x, y, 0.0)),
                )
            }),
            [
                (PlaceId(0), PlaceId(1), None),
                (PlaceId(1), PlaceId(2), None),
                (PlaceId(2), PlaceId(3), None),
                (PlaceId(3), PlaceId(0), None),
                (PlaceId(0), PlaceId(2), Some(diagonal)),
            ],
        )
        .unwrap()
    }

    #[test]
    fn a_short_cut_is_taken_and_a_long_one_is_not() {
        let p = square(1.5);
        assert!(p.astar_admissible());
        let r = p.plan(PlaceId(0), PlaceId(2)).unwrap();
        assert_eq!(r.places, ids(&[0, 2]));
        assert!((r.length - 1.5).abs() < 1e-12);
        let r = square(2.5).plan(PlaceId(0), PlaceId(2)).unwrap();
        assert_eq!(
            r.places,
            vec![PlaceId(0), PlaceId(1), PlaceId(2)],
            "the lower of two equal corners"
        );
        assert!((r.length - 2.0).abs() < 1e-12);
    }

    #[test]
    fn an_edge_shorter_than_the_line_falls_back_to_dijkstra() {
        // A "wormhole" 0-2 of 0.1 m: A* would still find it here, but its
        // heuristic is not admissible, so both searches are Dijkstra.
        let p = square(0.1);
        assert!(!p.astar_admissible());
        for a in [Algorithm::Dijkstra, Algorithm::AStar] {
            assert_eq!(
                p.plan_with(PlaceId(0), PlaceId(2), a).unwrap().places,
                vec![PlaceId(0), PlaceId(2)]
            );
        }
    }

    /// Place ids from numbers.
    fn ids(v: &[u32]) -> Vec<PlaceId> {
        v.iter().copied().map(PlaceId).collect()
    }

    /// Places 0..n without poses, named `p{i}`, joined by weighted edges.
    fn unposed(n: u32, (pairs, weights): Edges) -> Planner {
        Planner::new(
            (0..n).map(|i| (PlaceId(i), format!("p{i}"), None)),
            pairs
                .iter()
                .zip(weights)
                .map(|(&(a, b), &w)| (PlaceId(a), PlaceId(b), Some(w))),
        )
        .unwrap()
    }

    #[test]
    fn zero_length_edges_neither_trap_the_walk_nor_strand_it() {
        let cases: [Case; 3] = [
            // 0, 1 and 2 are one spot (zero-length edges among them), 1 and 2
            // each 1 m from 3: the least ids route to 3 goes through all of
            // them, once; and back from 2 to 0 costs nothing.
            (4, ZERO_SPOT, 0, 3, &[0, 1, 2, 3], 1.0),
            (4, ZERO_SPOT, 2, 0, &[2, 0], 0.0),
            // From 0 to 4 over zero-length edges: the lowest tight neighbour,
            // 1, is a dead end once 0 is visited (its only way on is back
            // through 0), so the fork is skipped.
            (5, FORK, 0, 4, &[0, 2, 3, 4], 1.0),
        ];
        for (n, edges, from, to, route, length) in cases {
            let r = unposed(n, edges).plan(PlaceId(from), PlaceId(to)).unwrap();
            assert_eq!(r.places, ids(route), "{from} -> {to}");
            assert_eq!(r.length, length, "{from} -> {to}");
        }
    }

    /// Edges as pairs of places and their weights.
    type Edges = (&'static [(u32, u32)], &'static [f64]);
    /// A route to find: places, edges, from, to, the route, its length.
    type Case = (u32, Edges, u32, u32, &'static [u32], f64);
    const ZERO_SPOT: Edges = (
        &[(0, 1), (1, 2), (0, 2), (1, 3), (2, 3)],
        &[0.0, 0.0, 0.0, 1.0, 1.0],
    );
    const FORK: Edges = (
        &[(0, 1), (0, 2), (2, 3), (3, 4), (1, 4)],
        &[0.0, 0.0, 0.0, 1.0, 1.5],
    );

    #[test]
    fn legs_pair_consecutive_places() {
        let r = Route {
            places: vec![PlaceId(4), PlaceId(2), PlaceId(9)],
            length: 2.0,
        };
        assert_eq!(
            r.legs().collect::<Vec<_>>(),
            vec![(PlaceId(4), PlaceId(2)), (PlaceId(2), PlaceId(9))]
        );
        let one = Route {
            places: vec![PlaceId(4)],
            length: 0.0,
        };
        assert_eq!(one.legs().count(), 0);
    }
}
