//! Replanning as the navigation loop does it: a leg fails, its edge is blocked
//! for the run, and the next route goes round it, or nowhere when it was the
//! only bridge.

use cataglyph_core::Pose2;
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
                id,
                format!("{x}_{y}"),
                Some(Pose2::new(f64::from(x), f64::from(y), 0.0)),
            ));
            if i % 3 < 2 {
                edges.push((id, id + 1, None));
            }
            if i < 6 {
                edges.push((id, id + 3, None));
            }
        }
    }
    edges.push((5, 12, Some(2.0)));
    Planner::new(places, edges).unwrap()
}

#[test]
fn a_blocked_leg_is_avoided_and_the_route_grows() {
    let mut p = two_rooms();
    let first = p.plan(3, 5).unwrap();
    assert_eq!(first.places, vec![3, 4, 5]);
    assert_eq!(first.length, 2.0);

    // The leg 3 -> 4 fails: go round through the row above or below.
    let second = p.replan(3, 4, 5).unwrap();
    assert_eq!(
        second.places,
        vec![3, 0, 1, 2, 5],
        "the lower row, lower ids"
    );
    assert_eq!(second.length, 4.0);
    assert!(second.legs().all(|(a, b)| !p.is_blocked(a, b)));

    // Then 0 -> 1 fails too.
    p.block(0, 1).unwrap();
    let third = p.plan(3, 5).unwrap();
    assert_eq!(
        third.places,
        vec![3, 6, 7, 4, 5],
        "back to the middle at 7 -> 4"
    );
    assert_eq!(p.blocked(), vec![(0, 1), (3, 4)]);

    // A new run forgets the failures.
    p.unblock_all();
    assert_eq!(p.plan(3, 5).unwrap(), first);
}

#[test]
fn blocking_the_only_bridge_makes_the_other_room_unreachable() {
    let mut p = two_rooms();
    let across = p.plan(0, 17).unwrap();
    assert!(across.legs().any(|leg| leg == (5, 12)));
    assert_eq!(across.length, 3.0 + 2.0 + 3.0);

    let e = p.replan(5, 12, 17).unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::Blocked {
                from: 5,
                to: 17,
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
    assert_eq!(p.plan(0, 8).unwrap().length, 4.0);
    p.unblock_all();
    assert_eq!(p.plan(0, 17).unwrap(), across);
}

#[test]
fn blocking_what_is_not_an_edge_is_an_error() {
    let mut p = two_rooms();
    let e = p.block(0, 4).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no edge between place 0 (0_0) and place 4 (1_1)"
    );
    assert_eq!(p.block(0, 99), Err(PlanError::UnknownPlace(99)));
    assert!(matches!(
        p.replan(0, 8, 17),
        Err(PlanError::UnknownEdge { .. })
    ));
    assert!(p.blocked().is_empty(), "a failed block blocks nothing");
}
