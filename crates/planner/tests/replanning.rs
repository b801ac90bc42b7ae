//! Replanning as the navigation loop does it: a leg fails, its edge is blocked
//! for the run, and the next route goes round it, or nowhere when it was the
//! only bridge.

use cataglyph_core::{PlaceId, Pose2};
use cataglyph_planner::{PlanError, Planner};

/// Two 3 x 3 rooms of places 1 m apart (ids 0-8 and 9-17, row by row), joined
/// by a single doorway edge from 5 (right middle of the first) to 12 (left
/// middle of the second), 2 m long.
fn two_rooms() -> Planner {
    let mut places = Vec::new();
    let mut edges = Vec::new();
    for room in 0..2u32 {
        for i in 0..9u32 {
            let (x, y) = (i % 3 + room * 4, i / 3);
            let id = room * 9 + i;
            places.push((
                PlaceId(id),
                format!("{x}_{y}"),
                Some(Pose2::new(f64::from(x), f64::from(y), 0.0)),
            ));
            if i % 3 < 2 {
                edges.push((PlaceId(id), PlaceId(id + 1), None));
            }
            if i < 6 {
                edges.push((PlaceId(id), PlaceId(id + 3), None));
            }
        }
    }
    edges.push((PlaceId(5), PlaceId(12), Some(2.0)));
    Planner::new(places, edges).unwrap()
}

#[test]
fn a_blocked_leg_is_avoided_and_the_route_grows() {
    let mut p = two_rooms();
    let first = p.plan(PlaceId(3), PlaceId(5)).unwrap();
    assert_eq!(first.places, vec![PlaceId(3), PlaceId(4), PlaceId(5)]);
    assert_eq!(first.length, 2.0);

    // The leg 3 -> 4 fails: go round through the row above or below.
    let second = p.replan(PlaceId(3), PlaceId(4), PlaceId(5)).unwrap();
    assert_eq!(
        second.places,
        [3, 0, 1, 2, 5].map(PlaceId),
        "the lower row, lower ids"
    );
    assert_eq!(second.length, 4.0);
    assert!(second.legs().all(|(a, b)| !p.is_blocked(a, b)));

    // Then 0 -> 1 fails too.
    p.block(PlaceId(0), PlaceId(1)).unwrap();
    let third = p.plan(PlaceId(3), PlaceId(5)).unwrap();
    assert_eq!(
        third.places,
        [3, 6, 7, 4, 5].map(PlaceId),
        "back to the middle at 7 -> 4"
    );
    assert_eq!(
        p.blocked(),
        [(0, 1), (3, 4)].map(|(a, b)| (PlaceId(a), PlaceId(b)))
    );

    // A new run forgets the failures.
    p.unblock_all();
    assert_eq!(p.plan(PlaceId(3), PlaceId(5)).unwrap(), first);
}

#[test]
fn blocking_the_only_bridge_makes_the_other_room_unreachable() {
    let mut p = two_rooms();
    let across = p.plan(PlaceId(0), PlaceId(17)).unwrap();
    assert!(across.legs().any(|leg| leg == (PlaceId(5), PlaceId(12))));
    assert_eq!(across.length, 3.0 + 2.0 + 3.0);

    let e = p.replan(PlaceId(5), PlaceId(12), PlaceId(17)).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::Blocked {
                from: PlaceId(5),
                to: PlaceId(17),
                blocked: 1,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "no path from place 5 (2_1) to place 17 (6_2): every path crosses one of the 1 blocked edges"
    );
    // Inside a room all is well.
    assert_eq!(p.plan(PlaceId(0), PlaceId(8)).unwrap().length, 4.0);
    p.unblock_all();
    assert_eq!(p.plan(PlaceId(0), PlaceId(17)).unwrap(), across);
}

#[test]
fn blocking_what_is_not_an_edge_is_an_error() {
    let mut p = two_rooms();
    let e = p.block(PlaceId(0), PlaceId(4)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no edge between place 0 (0_0) and place 4 (1_1)"
    );
    assert_eq!(
        p.block(PlaceId(0), PlaceId(99)),
        Err(PlanError::UnknownPlace(PlaceId(99)))
    );
    assert!(matches!(
        p.replan(PlaceId(0), PlaceId(8), PlaceId(17)),
        Err(PlanError::UnknownEdge { .. })
    ));
    assert!(p.blocked().is_empty(), "a failed block blocks nothing");
}
