//! The paper's Section 4.1, as tests: homing in the point world.
use cataglyph_pointworld::{run_batch, run_random, SimConfig};

#[test]
fn noise_free_runs_from_many_random_starts_all_arrive() {
    let cfg = SimConfig::paper();
    for i in 0..300 {
        let o = run_random(&cfg, 2024, i, false);
        assert!(o.success(), "run {i} failed: {:?}", o.failure);
        assert!(o.final_distance <= cfg.arrival_radius);
        // a descent direction every step: the path is close to straight
        assert!(
            o.path_ratio() < 1.5,
            "run {i}: path ratio {}",
            o.path_ratio()
        );
    }
}

#[test]
fn noise_free_runs_arrive_with_few_features_and_one_wall() {
    for (walls, features) in [(1, 100), (4, 20), (2, 50)] {
        let cfg = SimConfig {
            walls,
            features,
            ..SimConfig::paper()
        };
        let s = run_batch(&cfg, 100, 11);
        assert!(
            s.success_rate >= 0.97,
            "{walls} walls, {features} features: {s:?}"
        );
    }
}

#[test]
fn success_falls_with_noise() {
    let rate = |noise| {
        run_batch(
            &SimConfig {
                noise,
                ..SimConfig::paper()
            },
            200,
            3,
        )
        .success_rate
    };
    let (none, some, much) = (rate(0.0), rate(0.05), rate(0.1));
    assert!(none > some && some > much, "{none} {some} {much}");
    assert!(none - much > 0.1, "{none} {much}");
}

#[test]
fn success_falls_with_occlusion() {
    let rate = |occlusion| {
        run_batch(
            &SimConfig {
                occlusion,
                ..SimConfig::paper()
            },
            200,
            4,
        )
        .success_rate
    };
    let (none, half, most) = (rate(0.0), rate(0.5), rate(0.9));
    assert!(none > half && half > most, "{none} {half} {most}");
}

#[test]
fn success_rises_with_feature_count() {
    // Under a disturbance (30 % occlusion) more reliable features home better.
    let rate = |features| {
        run_batch(
            &SimConfig {
                features,
                occlusion: 0.3,
                ..SimConfig::paper()
            },
            200,
            5,
        )
        .success_rate
    };
    let (few, many, most) = (rate(20), rate(200), rate(1000));
    assert!(few < many && many < most, "{few} {many} {most}");
}

#[test]
fn empty_projections_break_limit_two() {
    // A field of view so narrow that almost nothing is seen: runs end on limit 2
    // (or have no home snapshot at all), never on a panic or a hang.
    let cfg = SimConfig {
        features: 5,
        vfov: 0.2f64.to_radians(),
        ..SimConfig::paper()
    };
    let s = run_batch(&cfg, 50, 6);
    assert!(s.failures[1] + s.failures[3] > 0, "{s:?}");
}
