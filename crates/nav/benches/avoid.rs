//! What the sonar's avoidance layer adds to the loop: at each control tick
//! of a guarded drive, the echoes of the ring's readings and the free run
//! ahead ([`Guard::ahead`]); before each step, the way round the echoes
//! ([`Guard::way`]: a way found, and the worst case, all 41 directions
//! tried). The readings are the simulated
//! P2AT ring's in the robot lab, between desks. A control tick itself (one
//! state of the simulated base) is measured beside it for scale.
//!
//! ```sh
//! cargo bench -p cataglyph-nav --bench avoid
//! ```
use cataglyph_core::Pose2;
use cataglyph_nav::avoid::{AvoidConfig, Guard};
use cataglyph_render::presets;
use cataglyph_robot_api::MobileBase;
use cataglyph_sim::{SimRobot, SimRobotConfig, SonarNoise};
use criterion::{criterion_group, criterion_main, Criterion};

fn avoid(c: &mut Criterion) {
    let world = presets::load("robot-lab").unwrap();
    let robot = SimRobot::new(
        &world,
        Pose2::new(2.2, 1.9, 0.3),
        SimRobotConfig {
            sonar: Some(SonarNoise::default()),
            ..SimRobotConfig::default()
        },
    )
    .unwrap();
    let guard = Guard::of_base(&robot, AvoidConfig::default())
        .unwrap()
        .expect("the sonar is on");
    let state = robot.state();
    let echoes = guard.points(&state).len();
    assert!(echoes > 0, "the ring hears the lab");
    let mut g = c.benchmark_group("avoid");
    g.bench_function("ahead per control tick", |b| {
        b.iter(|| guard.ahead(std::hint::black_box(&state), false))
    });
    g.bench_function("way before a step", |b| {
        b.iter(|| guard.way(std::hint::black_box(&state), 2.0, 0.25))
    });
    // A step no direction is free for: every direction tried, the worst.
    g.bench_function("way before a step, all 41 directions", |b| {
        b.iter(|| guard.way(std::hint::black_box(&state), 2.0, 100.0))
    });
    let rt = tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap();
    g.bench_function("simulated base tick with sonar", |b| {
        b.iter(|| rt.block_on(robot.next_state()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, avoid);
criterion_main!(benches);
