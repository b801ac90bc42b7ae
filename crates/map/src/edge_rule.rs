//! The edge rules of `map build`: which places with poses the place graph
//! joins. The graph itself, walked by the planner, is
//! `cataglyph_planner::Planner`; the map only stores its edges.

use std::str::FromStr;

use cataglyph_core::{PlaceId, Pose2};

use crate::{Edge, MapError};

/// How `map build` joins places that have poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EdgeRule {
    /// The four neighbours of a regular grid: every pair at most the grid
    /// spacing (the smallest distance between two places) apart, 5 % slack.
    Grid,
    /// Each place to its `k` nearest places.
    Knn(usize),
    /// Every pair at most this many metres apart.
    Radius(f64),
}

impl FromStr for EdgeRule {
    type Err = MapError;

    /// `grid`, `knn:K` (K >= 1) or `radius:M` (M > 0, metres).
    fn from_str(s: &str) -> Result<Self, MapError> {
        let bad = || {
            MapError::Invalid(format!(
                "edge rule '{s}': expected grid, knn:K (K >= 1) or radius:M (M > 0 metres)"
            ))
        };
        match s.split_once(':') {
            None if s == "grid" => Ok(Self::Grid),
            Some(("knn", k)) => k
                .parse()
                .ok()
                .filter(|&k| k >= 1)
                .map(Self::Knn)
                .ok_or_else(bad),
            Some(("radius", m)) => m
                .parse::<f64>()
                .ok()
                .filter(|m| m.is_finite() && *m > 0.0)
                .map(Self::Radius)
                .ok_or_else(bad),
            _ => Err(bad()),
        }
    }
}

impl EdgeRule {
    /// The edges among places with poses, weighted by distance (metres),
    /// sorted, each once with `a < b`. Places at one position are not joined.
    pub fn edges(&self, places: &[(PlaceId, Pose2)]) -> Vec<Edge> {
        let dist = |i: usize, j: usize| places[i].1.distance_to(&places[j].1);
        let n = places.len();
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        match *self {
            Self::Grid => {
                let spacing = (0..n)
                    .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                    .map(|(i, j)| dist(i, j))
                    .filter(|&d| d > 0.0)
                    .fold(f64::INFINITY, f64::min);
                pairs.extend((0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).filter(
                    |&(i, j)| {
                        let d = dist(i, j);
                        d > 0.0 && d <= spacing * 1.05
                    },
                ));
            }
            Self::Radius(r) => {
                pairs.extend((0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).filter(
                    |&(i, j)| {
                        let d = dist(i, j);
                        d > 0.0 && d <= r
                    },
                ));
            }
            Self::Knn(k) => {
                for i in 0..n {
                    let mut others: Vec<usize> =
                        (0..n).filter(|&j| j != i && dist(i, j) > 0.0).collect();
                    others.sort_by(|&a, &b| dist(i, a).total_cmp(&dist(i, b)).then(a.cmp(&b)));
                    pairs.extend(others.into_iter().take(k).map(|j| (i.min(j), i.max(j))));
                }
            }
        }
        let mut edges: Vec<Edge> = pairs
            .into_iter()
            .map(|(i, j)| {
                let (a, b) = (places[i].0.min(places[j].0), places[i].0.max(places[j].0));
                Edge {
                    a,
                    b,
                    weight: Some(dist(i, j)),
                }
            })
            .collect();
        edges.sort_by_key(|e| (e.a, e.b));
        edges.dedup_by_key(|e| (e.a, e.b));
        edges
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(w: u32, h: u32, spacing: f64) -> Vec<(PlaceId, Pose2)> {
        (0..w * h)
            .map(|i| {
                (
                    PlaceId(i),
                    Pose2::new((i % w) as f64 * spacing, (i / w) as f64 * spacing, 0.0),
                )
            })
            .collect()
    }

    #[test]
    fn grid_rule_joins_four_neighbours() {
        let places = grid(4, 3, 0.5);
        let edges = EdgeRule::Grid.edges(&places);
        // 3 rows of 3 horizontal edges, 4 columns of 2 vertical ones.
        assert_eq!(edges.len(), 3 * 3 + 4 * 2);
        assert!(edges
            .iter()
            .all(|e| (e.weight.unwrap() - 0.5).abs() < 1e-12));
    }

    #[test]
    fn knn_and_radius_rules() {
        let places = grid(5, 5, 1.0);
        let knn = EdgeRule::Knn(1).edges(&places);
        assert!(knn.iter().all(|e| (e.weight.unwrap() - 1.0).abs() < 1e-12));
        let radius = EdgeRule::Radius(1.5).edges(&places);
        // Horizontal, vertical and diagonal neighbours.
        assert_eq!(radius.len(), 2 * 5 * 4 + 2 * 4 * 4);
        assert!(radius
            .windows(2)
            .all(|w| (w[0].a, w[0].b) < (w[1].a, w[1].b)));
    }

    #[test]
    fn rules_parse_and_bad_rules_are_errors() {
        assert_eq!("grid".parse::<EdgeRule>().unwrap(), EdgeRule::Grid);
        assert_eq!("knn:4".parse::<EdgeRule>().unwrap(), EdgeRule::Knn(4));
        assert_eq!(
            "radius:1.5".parse::<EdgeRule>().unwrap(),
            EdgeRule::Radius(1.5)
        );
        for bad in [
            "",
            "knn",
            "knn:0",
            "knn:-1",
            "radius:0",
            "radius:nan",
            "radius:inf",
            "mesh",
            "grid:2",
        ] {
            assert!(bad.parse::<EdgeRule>().is_err(), "{bad}");
        }
    }
}
