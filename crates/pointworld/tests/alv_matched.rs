//! The ALV over corresponding landmarks in the point world (issue 14): under the
//! paper's occlusion experiment it reaches the paper's 85 %, which the plain ALV
//! of this point world does not.
use cataglyph_pointworld::{run_batch, run_random, PointSignal, SimConfig};

/// The preset `paper`, homing by `signal`, with a fresh fraction `occlusion` of
/// the features removed before every projection.
fn paper(signal: PointSignal, occlusion: f64) -> SimConfig {
    SimConfig {
        occlusion,
        signal,
        ..SimConfig::paper()
    }
}

#[test]
fn matched_alv_reaches_85_percent_under_half_occlusion() {
    let matched = run_batch(&paper(PointSignal::AlvMatched, 0.5), 300, 1);
    let alv = run_batch(&paper(PointSignal::Alv, 0.5), 300, 1);
    assert!(matched.success_rate >= 0.85, "alv-matched: {matched:?}");
    assert!(
        matched.success_rate > alv.success_rate,
        "alv-matched {matched:?}, alv {alv:?}"
    );
    // Noise-free, the home vector over whichever landmarks the two views share
    // (about a quarter of them here) never points away from the goal: the
    // paths stay nearly straight.
    assert!(
        matched.mean_path_ratio.unwrap() < 1.1,
        "alv-matched: {matched:?}"
    );
}

#[test]
fn matched_alv_arrives_straight_in_the_papers_room() {
    let s = run_batch(&paper(PointSignal::AlvMatched, 0.0), 300, 1);
    assert_eq!(s.successes, 300, "{s:?}");
    assert!(s.mean_path_ratio.unwrap() < 1.05, "{s:?}");
}

#[test]
fn extra_features_do_not_move_the_matched_alv() {
    // Extra features have no world identity, so they join no pair: noise-free
    // and unoccluded, the matched runs with and without them are the same runs
    // (the extras are drawn after the world, the start and the goal).
    let clean = paper(PointSignal::AlvMatched, 0.0);
    let cluttered = SimConfig {
        extra: 100,
        ..clean.clone()
    };
    for i in 0..20 {
        let a = run_random(&clean, 8, i, true);
        let b = run_random(&cluttered, 8, i, true);
        assert!(a.success(), "run {i}: {:?}", a.failure);
        assert_eq!(a, b, "run {i}");
    }
}
