//! What can go wrong building a planner or asking it for a route, worded for
//! the person who gave the places: one line, the place's id and its name.

use cataglyph_core::PlaceId;
use thiserror::Error;

/// An error of the planner: a graph that cannot be built as given, or a
/// route that cannot be planned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanError {
    /// Two places with the same id.
    #[error("place {0} is listed twice")]
    DuplicatePlace(PlaceId),
    /// Two places with the same name (a name must say which place it is).
    #[error("places {first} and {second} are both named '{name}'")]
    DuplicateName {
        /// The name.
        name: String,
        /// The place listed first.
        first: PlaceId,
        /// The place listed second.
        second: PlaceId,
    },
    /// A place whose position is not finite.
    #[error("{}: its pose is not finite", label(*place, name))]
    BadPose {
        /// The place.
        place: PlaceId,
        /// Its name.
        name: String,
    },
    /// An edge naming a place that is not in the list of places.
    #[error("the edge {a}-{b} names place {unknown}, which is not in the graph")]
    EdgeToUnknownPlace {
        /// One end as given.
        a: PlaceId,
        /// The other end as given.
        b: PlaceId,
        /// The end that is not a place.
        unknown: PlaceId,
    },
    /// An edge from a place to itself.
    #[error("an edge from {} to itself", label(*place, name))]
    SelfLoop {
        /// The place.
        place: PlaceId,
        /// Its name.
        name: String,
    },
    /// The same pair of places joined twice.
    #[error("the edge {a}-{b} is listed twice")]
    DuplicateEdge {
        /// One end.
        a: PlaceId,
        /// The other end.
        b: PlaceId,
    },
    /// An edge weight that is not a length: negative, NaN or infinite (given,
    /// or computed from poses).
    #[error("the edge {a}-{b} has weight {weight}, which is not a length (finite, >= 0)")]
    BadWeight {
        /// One end.
        a: PlaceId,
        /// The other end.
        b: PlaceId,
        /// The weight.
        weight: f64,
    },
    /// A place id that is not in the graph.
    #[error("no place {0} in the graph")]
    UnknownPlace(PlaceId),
    /// A place name (or `#ID`) that is not in the graph.
    #[error("no place named '{0}' in the graph")]
    UnknownName(String),
    /// Two places of the graph that no edge joins.
    #[error("no edge between {} and {}", label(*a, a_name), label(*b, b_name))]
    UnknownEdge {
        /// One place.
        a: PlaceId,
        /// Its name.
        a_name: String,
        /// The other place.
        b: PlaceId,
        /// Its name.
        b_name: String,
    },
    /// The goal is in another connected part of the graph than the start.
    #[error(
        "no path from {} to {}: they are in different parts of the graph",
        label(*from, from_name),
        label(*to, to_name)
    )]
    Unreachable {
        /// The start.
        from: PlaceId,
        /// Its name.
        from_name: String,
        /// The goal.
        to: PlaceId,
        /// Its name.
        to_name: String,
    },
    /// Start and goal are connected, but every path between them crosses an
    /// edge blocked for this run.
    #[error(
        "no path from {} to {}: every path crosses one of the {blocked} blocked edges",
        label(*from, from_name),
        label(*to, to_name)
    )]
    Blocked {
        /// The start.
        from: PlaceId,
        /// Its name.
        from_name: String,
        /// The goal.
        to: PlaceId,
        /// Its name.
        to_name: String,
        /// How many edges are blocked.
        blocked: usize,
    },
}

/// `place 3 (0_3)`, or `place 3` for a place without a name.
fn label(id: PlaceId, name: &str) -> String {
    if name.is_empty() {
        format!("place {id}")
    } else {
        format!("place {id} ({name})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_places() {
        let e = PlanError::Unreachable {
            from: PlaceId(3),
            from_name: "0_3".into(),
            to: PlaceId(17),
            to_name: "4_2".into(),
        };
        assert_eq!(
            e.to_string(),
            "no path from place 3 (0_3) to place 17 (4_2): they are in different parts of the graph"
        );
        let e = PlanError::SelfLoop {
            place: PlaceId(5),
            name: String::new(),
        };
        assert_eq!(e.to_string(), "an edge from place 5 to itself");
    }
}
