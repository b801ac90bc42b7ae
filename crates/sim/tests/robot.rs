//! The simulated robot, driven as the navigation drives the Pioneer: its
//! kinematics, odometry and compass statistics, collisions, faults, and the
//! cameras it carries.
use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;
use std::time::Duration;

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Pinhole, Pose2};
use cataglyph_render::{presets, Scene, Supersample, TextureSearch, World};
use cataglyph_robot::sim_link::spawn_pty;
use cataglyph_robot::sim_pioneer::{PioneerSim, PioneerSimConfig};
use cataglyph_robot_api::acquisition::{plan_views, sweep, SweepPlan};
use cataglyph_robot_api::{Camera, Compass, DeviceError, LinkState, MobileBase, PanTilt};
use cataglyph_sim::{
    CompassNoise, OdometryNoise, PanTiltCameraConfig, PanoramaCameraConfig, PoseSource, SimFaults,
    SimPanTilt, SimPanoramaCamera, SimRobot, SimRobotConfig, PTU46_LIMITS,
};

mod common;
use common::block_on;

fn lab_world() -> World {
    presets::load("robot-lab").unwrap()
}

fn lab_scene() -> Arc<Scene> {
    Arc::new(Scene::new(&lab_world(), &TextureSearch::standard(None)).unwrap())
}

/// A robot whose odometry and compass are perfect.
fn exact() -> SimRobotConfig {
    SimRobotConfig {
        odometry: OdometryNoise::NONE,
        compass: Some(CompassNoise {
            bias: 0.0,
            sigma: 0.0,
            ..CompassNoise::default()
        }),
        ..SimRobotConfig::default()
    }
}

fn robot(start: Pose2, cfg: SimRobotConfig) -> SimRobot {
    SimRobot::new(&lab_world(), start, cfg).unwrap()
}

/// Drives `distance` metres by odometry at `speed`, as the navigation loop
/// does; the true distance at the tick the odometry said "done".
async fn drive(r: &SimRobot, speed: f64, distance: f64) -> f64 {
    let start = r.truth();
    let odo = r.state().pose;
    r.set_velocity(speed, 0.0).await.unwrap();
    for _ in 0..10_000 {
        let s = r.next_state().await.unwrap();
        if s.pose.distance_to(&odo) >= distance {
            break;
        }
    }
    let covered = r.truth().distance_to(&start);
    r.stop().await.unwrap();
    covered
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

#[test]
fn driving_one_metre_moves_the_robot_one_metre() {
    let r = robot(Pose2::new(5.0, 3.0, 0.3), exact());
    let speed = 0.4;
    let covered = block_on(drive(&r, speed, 1.0));
    // The loop sees the odometry once a tick: it stops within a tick of 1 m.
    let tick = r.config().tick;
    assert!(
        (1.0..=1.0 + speed * tick + 1e-9).contains(&covered),
        "{covered}"
    );
    // Then the robot decelerates to rest: v^2 / (2 decel) more.
    let coast = r.truth().distance_to(&Pose2::new(5.0, 3.0, 0.0)) - covered;
    let decel = r.config().decel;
    assert!(coast <= speed * speed / (2.0 * decel) + 1e-9, "{coast}");
    assert!(r.is_stopped());
    assert_eq!(r.stops(), 1);
    let t = r.truth();
    assert!((t.heading - 0.3).abs() < 1e-12, "straight: {}", t.heading);
    // odometry starts at zero, like the Pioneer's, and is exact here
    let o = r.state().pose;
    let moved = t.distance_to(&Pose2::new(5.0, 3.0, 0.0));
    assert!((o.x - moved).abs() < 1e-9 && o.y.abs() < 1e-9, "{o:?}");
    // one pose per tick, and the clock advanced by as many ticks
    let ticks = r.trajectory().len() - 1;
    assert_eq!(r.now(), Duration::from_secs_f64(ticks as f64 * tick));
    assert_eq!(r.state().updates, ticks as u64);
}

#[test]
fn turns_finish_on_the_simulated_clock_and_keep_their_direction() {
    let r = robot(Pose2::new(5.0, 3.0, 0.0), exact());
    block_on(r.turn_by(FRAC_PI_2)).unwrap();
    assert!(
        (r.truth().heading - FRAC_PI_2).abs() < 1e-9,
        "{:?}",
        r.truth()
    );
    assert!((r.state().pose.heading - FRAC_PI_2).abs() < 1e-9);
    assert!(r.is_stopped() && r.state().rot_velocity == 0.0);
    // 90 degrees at 100 degrees/s with 100 degrees/s^2 takes about 1.9 s
    let secs = r.now().as_secs_f64();
    assert!((1.5..2.5).contains(&secs), "{secs} s");
    // A turn of 270 degrees goes the long way round, counter-clockwise.
    let before = r.trajectory().len();
    block_on(r.turn_by(1.5 * PI)).unwrap();
    let path = r.trajectory();
    let turned: f64 = path[before - 1..]
        .windows(2)
        .map(|w| wrap_pi(w[1].heading - w[0].heading))
        .inspect(|d| assert!(*d >= -1e-12, "turned back by {d}"))
        .sum();
    assert!((turned - 1.5 * PI).abs() < 1e-9, "{turned}");
    assert!(wrap_pi(r.truth().heading).abs() < 1e-9);
    // a clockwise turn
    block_on(r.turn_by(-0.3)).unwrap();
    assert!((r.truth().heading + 0.3).abs() < 1e-9);
    assert!(block_on(r.turn_by(f64::NAN)).is_err());
}

#[test]
fn commands_are_clamped_to_the_pioneer() {
    let r = robot(Pose2::new(5.0, 3.0, 0.0), exact());
    block_on(async {
        r.set_velocity(3.0, 10.0).await.unwrap();
        let mut s = r.state();
        for _ in 0..60 {
            s = r.next_state().await.unwrap();
        }
        assert!((s.velocity - 0.5).abs() < 1e-12, "{}", s.velocity);
        assert!((s.rot_velocity - 100f64.to_radians()).abs() < 1e-12);
        assert!(r.set_velocity(f64::NAN, 0.0).await.is_err());
        r.stop().await.unwrap();
    });
    assert!(r.is_stopped());
}

#[test]
fn odometry_errors_have_the_configured_statistics() {
    let noise = OdometryNoise {
        distance_sigma: 0.02,
        turn_sigma: 0.03,
        drift_sigma: 1f64.to_radians(),
    };
    let (mut dist, mut turn, mut drift) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 0..400 {
        let cfg = SimRobotConfig {
            odometry: noise,
            seed,
            ..exact()
        };
        let r = robot(Pose2::new(5.0, 3.0, 0.0), cfg);
        block_on(async {
            // A leg of 2 m: the odometry's distance against the true one.
            let start = r.truth();
            drive(&r, 0.4, 2.0).await;
            let truth = r.truth().distance_to(&start);
            let odo = r.state().pose.position().norm();
            dist.push(odo / truth - 1.0);
            // its heading drifted while the true heading stayed
            drift.push(r.state().pose.heading / truth);
            assert!(r.truth().heading.abs() < 1e-12);
            // A turn of 90 degrees by odometry: the true turn errs in proportion.
            let (h0, o0) = (r.truth().heading, r.state().pose.heading);
            r.turn_by(FRAC_PI_2).await.unwrap();
            let odo_turn = wrap_pi(r.state().pose.heading - o0);
            assert!((odo_turn - FRAC_PI_2).abs() < 1e-9, "{odo_turn}");
            turn.push(wrap_pi(r.truth().heading - h0) / FRAC_PI_2 - 1.0);
        });
    }
    let n = dist.len() as f64;
    let check = |name: &str, v: &[f64], sigma: f64| {
        let (m, s) = mean_std(v);
        // the mean within 4 standard errors, the deviation within 15 %
        assert!(m.abs() < 4.0 * sigma / n.sqrt(), "{name}: mean {m}");
        assert!(
            (s / sigma - 1.0).abs() < 0.15,
            "{name}: sigma {s}, not {sigma}"
        );
    };
    check("distance", &dist, 0.02);
    check("drift", &drift, 1f64.to_radians());
    // truth = odometry / (1 + e): to first order the same sigma
    check("turn", &turn, 0.03);
}

#[test]
fn compass_has_the_configured_bias_and_noise() {
    let cfg = SimRobotConfig {
        compass: Some(CompassNoise {
            bias: 5f64.to_radians(),
            sigma: 3f64.to_radians(),
            ..CompassNoise::default()
        }),
        seed: 7,
        ..SimRobotConfig::default()
    };
    let r = robot(Pose2::new(5.0, 3.0, 3.0), cfg);
    let errors: Vec<f64> = (0..3000)
        .map(|_| {
            let s = block_on(r.next_state()).unwrap();
            assert_eq!(r.compass_heading(), s.compass);
            wrap_pi(s.compass.unwrap() - r.truth().heading)
        })
        .collect();
    let (m, s) = mean_std(&errors);
    assert!(
        (m.to_degrees() - 5.0).abs() < 0.25,
        "bias {}",
        m.to_degrees()
    );
    assert!(
        (s.to_degrees() - 3.0).abs() < 0.25,
        "sigma {}",
        s.to_degrees()
    );
    // a robot without a compass
    let r = robot(
        Pose2::new(5.0, 3.0, 0.0),
        SimRobotConfig {
            compass: None,
            ..SimRobotConfig::default()
        },
    );
    assert_eq!(block_on(r.next_state()).unwrap().compass, None);
    assert_eq!(r.compass_heading(), None);
}

/// Drives at full speed for `secs` of simulated time; the last state.
fn push_on(r: &SimRobot, secs: f64) -> cataglyph_robot_api::BaseState {
    block_on(async {
        r.set_velocity(0.5, 0.0).await.unwrap();
        let mut s = r.state();
        for _ in 0..(secs / r.config().tick) as usize {
            s = r.next_state().await.unwrap();
        }
        s
    })
}

#[test]
fn walls_and_boxes_stop_the_robot_at_its_radius() {
    // Towards the east wall (x = 10.5) from 1.5 m away.
    let r = robot(Pose2::new(9.0, 3.0, 0.0), exact());
    let s = push_on(&r, 8.0);
    let radius = r.config().radius;
    assert!(
        (r.truth().x - (10.5 - radius)).abs() < 1e-6,
        "{:?}",
        r.truth()
    );
    assert_eq!(s.stalled, (true, true));
    assert_eq!(s.velocity, 0.0);
    // the wheels did not turn against the wall: odometry says what was driven
    assert!((s.pose.x - (1.5 - radius)).abs() < 1e-6, "{:?}", s.pose);
    // backing away is free again
    let s = block_on(async {
        r.set_velocity(-0.2, 0.0).await.unwrap();
        r.next_state().await.unwrap();
        r.next_state().await.unwrap()
    });
    assert_eq!(s.stalled, (false, false));
    assert!(r.truth().x < 10.5 - radius);

    // Into the column (centre 7.8, 5.6; 0.4 m square), at an angle.
    let r = robot(Pose2::new(6.5, 5.0, (0.6f64).atan2(1.3)), exact());
    let s = push_on(&r, 8.0);
    assert_eq!(s.stalled, (true, true));
    let gap = r.floorplan().clearance(r.truth().x, r.truth().y);
    assert!((gap - radius).abs() < 1e-6, "{gap}");
    assert_eq!(r.floorplan().nearest(r.truth().x, r.truth().y).1, "column");
    // a turn in place is free even against the column
    block_on(r.turn_by(PI)).unwrap();
    assert!(!r.state().stalled.0);
}

#[test]
fn a_start_inside_furniture_is_refused() {
    let world = lab_world();
    let e = SimRobot::new(&world, Pose2::new(1.0, 1.5, 0.0), exact()).unwrap_err();
    assert!(e.to_string().contains("desk 1"), "{e}");
    let e = SimRobot::new(&world, Pose2::new(0.1, 5.0, 0.0), exact()).unwrap_err();
    assert!(e.to_string().contains("west wall"), "{e}");
    let e = SimRobot::new(&world, Pose2::new(-0.5, 5.0, 0.0), exact()).unwrap_err();
    assert!(e.to_string().contains("outside the room"), "{e}");
    assert!(
        !e.to_string().contains(" m from the"),
        "no negative distance: {e}"
    );
    let e = SimRobot::new(&world, Pose2::new(3.0, 40.0, 0.0), exact()).unwrap_err();
    assert!(e.to_string().contains("outside the room"), "{e}");
    let e = SimRobot::new(&world, Pose2::new(1.0, 1.5, 0.0), exact()).unwrap_err();
    assert!(e.to_string().contains("inside the desk 1"), "{e}");
    let bad = SimRobotConfig {
        radius: -1.0,
        ..SimRobotConfig::default()
    };
    let e = SimRobot::new(&world, Pose2::new(5.0, 3.0, 0.0), bad).unwrap_err();
    assert!(e.to_string().contains("radius"), "{e}");
}

/// A fixed sequence of legs and turns; the trajectory, odometry and compass.
fn scripted(seed: u64) -> (Vec<Pose2>, Pose2, Vec<Option<f64>>) {
    let r = robot(
        Pose2::new(5.0, 3.0, 0.5),
        SimRobotConfig {
            seed,
            ..SimRobotConfig::default()
        },
    );
    let mut compass = Vec::new();
    block_on(async {
        for (turn, leg) in [(0.4, 1.0), (-1.2, 0.7), (2.0, 1.5)] {
            r.turn_by(turn).await.unwrap();
            compass.push(r.compass_heading());
            drive(&r, 0.3, leg).await;
            compass.push(r.compass_heading());
        }
    });
    (r.trajectory(), r.odometry(), compass)
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let a = scripted(42);
    assert_eq!(a, scripted(42));
    let b = scripted(43);
    assert_ne!(a.1, b.1);
    assert_ne!(a.0, b.0);
}

#[test]
fn a_stuck_base_takes_commands_and_goes_nowhere() {
    let r = robot(Pose2::new(5.0, 3.0, 0.0), exact());
    r.set_faults(SimFaults {
        stuck: true,
        link_lost: false,
    });
    let s = push_on(&r, 3.0);
    assert_eq!(r.truth(), Pose2::new(5.0, 3.0, 0.0));
    assert_eq!(s.pose, Pose2::new(0.0, 0.0, 0.0));
    assert_eq!(s.stalled, (false, false));
    assert!(!s.moving);
    // a turn that cannot happen times out, as the driver's does
    let e = block_on(r.turn_by(1.0)).unwrap_err();
    assert!(matches!(e, DeviceError::Timeout(_)), "{e}");
    block_on(r.stop()).unwrap();
    assert_eq!(r.stops(), 1);
}

#[test]
fn a_lost_link_fails_every_command_and_drops_the_motion() {
    let r = robot(Pose2::new(5.0, 3.0, 0.0), exact());
    push_on(&r, 1.0);
    let faults = SimFaults {
        stuck: false,
        link_lost: true,
    };
    r.set_faults(faults);
    assert_eq!(r.faults(), faults);
    assert!(matches!(r.state().link, LinkState::Lost(_)));
    block_on(async {
        let lost = |e: DeviceError| assert!(matches!(e, DeviceError::LinkLost(_)), "{e}");
        lost(r.set_velocity(0.1, 0.0).await.unwrap_err());
        lost(r.next_state().await.unwrap_err());
        lost(r.turn_by(0.5).await.unwrap_err());
        lost(r.stop().await.unwrap_err());
    });
    assert_eq!(r.stops(), 0);
    // Back up: the command was dropped (the watchdog), so the robot slows to rest.
    r.set_faults(SimFaults::default());
    assert_eq!(r.state().link, LinkState::Up);
    let s = block_on(async {
        let mut s = r.state();
        for _ in 0..30 {
            s = r.next_state().await.unwrap();
        }
        s
    });
    assert!(!s.moving && r.is_stopped());
}

fn small_panorama() -> PanoramaCameraConfig {
    PanoramaCameraConfig {
        width: 360,
        rows: 90,
        supersample: Supersample::new(1).unwrap(),
        ..PanoramaCameraConfig::default()
    }
}

#[test]
fn the_panorama_camera_renders_the_scene_at_the_true_pose() {
    let scene = lab_scene();
    let r = robot(Pose2::new(6.0, 3.0, 0.7), SimRobotConfig::default());
    let cfg = small_panorama();
    let mut cam = SimPanoramaCamera::new(scene.clone(), r.truth_source(), cfg.clone()).unwrap();
    assert_eq!(
        cam.geometry(),
        &ImageGeometry::cylindrical(360, 90, PI / 2.0)
    );
    let geometry = cam.geometry().clone();
    let expected = |pose: &Pose2| {
        scene
            .render_panorama(pose, 1.0, &geometry, cfg.supersample)
            .unwrap()
            .into_pixels()
    };
    let first = block_on(cam.capture()).unwrap();
    assert_eq!(
        (first.width, first.height, first.channels, first.sequence),
        (360, 90, 1, 0)
    );
    assert_eq!(first.data, expected(&r.truth()));
    // The robot drives and turns; the camera follows its true pose, not the odometry.
    block_on(async {
        drive(&r, 0.3, 0.5).await;
        r.turn_by(0.8).await.unwrap();
    });
    let second = block_on(cam.capture()).unwrap();
    assert_eq!(second.sequence, 1);
    assert_ne!(second.data, first.data);
    assert_eq!(second.data, expected(&r.truth()));
}

/// A camera under a mirror: its frames are the ring images of its lens, and a
/// lens the renderer refuses is refused when the camera is made.
#[test]
fn a_mirror_lens_takes_ring_images() {
    let scene = lab_scene();
    let r = robot(Pose2::new(6.0, 3.0, 0.4), SimRobotConfig::default());
    let ring = ImageGeometry::Mirror {
        width: 120,
        height: 120,
        center_x: 59.5,
        center_y: 59.5,
        inner_radius: 10.0,
        outer_radius: 58.0,
        inner_elevation_deg: -45.0,
        outer_elevation_deg: 30.0,
    };
    let cfg = PanoramaCameraConfig {
        lens: Some(ring.clone()),
        supersample: Supersample::new(1).unwrap(),
        ..PanoramaCameraConfig::default()
    };
    let mut cam = SimPanoramaCamera::new(scene.clone(), r.truth_source(), cfg.clone()).unwrap();
    assert_eq!(cam.geometry(), &ring);
    let f = block_on(cam.capture()).unwrap();
    assert_eq!((f.width, f.height), (120, 120));
    let expected = scene
        .render_panorama(&r.truth(), 1.0, &ring, cfg.supersample)
        .unwrap();
    assert_eq!(f.data, expected.into_pixels());
    let bad = PanoramaCameraConfig {
        lens: Some(ImageGeometry::Mirror {
            width: 120,
            height: 120,
            center_x: 59.5,
            center_y: 59.5,
            inner_radius: 10.0,
            outer_radius: 5.0,
            inner_elevation_deg: -45.0,
            outer_elevation_deg: 30.0,
        }),
        ..cfg
    };
    let e = SimPanoramaCamera::new(scene, r.truth_source(), bad).unwrap_err();
    assert!(e.to_string().contains("radi"), "{e}");
}

#[test]
fn the_default_panorama_matches_the_rendered_grids() {
    let r = robot(Pose2::new(6.0, 3.0, 0.0), SimRobotConfig::default());
    let cam = SimPanoramaCamera::new(
        lab_scene(),
        r.truth_source(),
        PanoramaCameraConfig::default(),
    )
    .unwrap();
    // `cataglyph render grid`: cylindrical, 1440 x 360, 90 degrees, 1 m, 2 x 2 rays
    assert_eq!(
        cam.geometry(),
        &ImageGeometry::cylindrical(1440, 360, 90f64.to_radians())
    );
    assert_eq!(cam.camera_height(), 1.0);
    assert_eq!(
        PanoramaCameraConfig::default().supersample,
        Supersample::DEFAULT
    );
}

#[test]
fn black_frames_on_demand_and_bad_settings_refused() {
    let scene = lab_scene();
    let r = robot(Pose2::new(6.0, 3.0, 0.0), SimRobotConfig::default());
    let mut cam = SimPanoramaCamera::new(
        scene.clone(),
        r.truth_source(),
        PanoramaCameraConfig {
            black_frames: true,
            ..small_panorama()
        },
    )
    .unwrap();
    let f = block_on(cam.capture()).unwrap();
    assert_eq!((f.width, f.height, f.data.len()), (360, 90, 360 * 90));
    assert!(f.data.iter().all(|&p| p == 0));
    // the switch works while someone else owns the camera
    let switch = cam.black_frames();
    switch.set(false);
    let f = block_on(cam.capture()).unwrap();
    assert!(f.data.iter().any(|&p| p > 0));
    switch.set(true);
    assert!(block_on(cam.capture())
        .unwrap()
        .data
        .iter()
        .all(|&p| p == 0));

    for (cfg, word) in [
        (
            PanoramaCameraConfig {
                vfov: 0.0,
                ..small_panorama()
            },
            "field of view",
        ),
        (
            PanoramaCameraConfig {
                camera_height: 3.5,
                ..small_panorama()
            },
            "ceiling",
        ),
        (
            PanoramaCameraConfig {
                width: 0,
                ..small_panorama()
            },
            "empty",
        ),
    ] {
        let e = SimPanoramaCamera::new(scene.clone(), r.truth_source(), cfg).unwrap_err();
        assert!(e.to_string().contains(word), "{e}");
    }
    // a pose the renderer cannot use is the camera's error, not a panic
    let inside_cabinet: PoseSource = Arc::new(|| Pose2::new(10.1, 1.0, 0.0));
    let mut cam = SimPanoramaCamera::new(scene, inside_cabinet, small_panorama()).unwrap();
    let e = block_on(cam.capture()).unwrap_err();
    assert!(
        matches!(&e, DeviceError::Camera(m) if m.contains("cabinet")),
        "{e}"
    );
}

#[test]
fn a_sweep_of_the_pan_tilt_camera_returns_the_planned_views() {
    let scene = lab_scene();
    let start = Pose2::new(6.0, 3.0, 0.2);
    let r = robot(start, exact());
    let k = Pinhole::from_hfov(96, 72, 60f64.to_radians());
    let ss = Supersample::new(1).unwrap();
    let (mut ptu, mut cam) = SimPanTilt::with_camera(
        scene.clone(),
        r.truth_source(),
        PanTiltCameraConfig {
            intrinsics: k,
            supersample: ss,
            ..PanTiltCameraConfig::default()
        },
    )
    .unwrap();
    assert_eq!(ptu.limits(), PTU46_LIMITS);
    let plan = SweepPlan {
        views: 12,
        tilt: 0.1,
        settle: Duration::ZERO,
        return_heading: true,
    };
    let s = block_on(sweep(&mut ptu, &mut cam, Some(&r), &plan)).unwrap();
    let groups = plan_views(12, &PTU46_LIMITS).unwrap();
    let planned: Vec<(f64, f64, f64)> = groups
        .iter()
        .flat_map(|g| g.views.iter().map(|(a, p)| (*a, *p, g.robot_turn)))
        .collect();
    assert_eq!(s.frames.len(), planned.len());
    // the view behind needs one robot turn
    assert_eq!(s.robot_turns.len(), 1);
    for (f, (az, pan, turn)) in s.frames.iter().zip(&planned) {
        assert!(
            wrap_pi(f.azimuth - az).abs() < 1e-6,
            "{} vs {az}",
            f.azimuth
        );
        assert!((f.pan - pan).abs() < 1e-9 && (f.robot_turn - turn).abs() < 1e-6);
        assert_eq!(
            (f.frame.width, f.frame.height, f.frame.channels),
            (96, 72, 1)
        );
        // what the renderer shows from where the robot truly stood
        let pose = Pose2::new(start.x, start.y, start.heading + f.robot_turn);
        let want = scene
            .render_pinhole(&pose, 1.0, f.pan, f.tilt, &k, ss)
            .unwrap()
            .into_pixels();
        let diff = want
            .iter()
            .zip(&f.frame.data)
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs())
            .max()
            .unwrap();
        assert!(diff <= 1, "view at {az}: differs by {diff}");
    }
    // the views differ from each other, and the robot is back where it began
    assert_ne!(s.frames[0].frame.data, s.frames[6].frame.data);
    assert!(wrap_pi(r.truth().heading - start.heading).abs() < 1e-9);
    assert_eq!(block_on(ptu.position()).unwrap(), (s.frames[11].pan, 0.1));
    // a move outside the unit's range is refused
    assert!(block_on(ptu.move_to(PI, 0.0)).is_err());
    assert!(block_on(ptu.move_to(0.0, -1.0)).is_err());
}

#[test]
fn the_same_camera_sits_on_the_protocol_simulator() {
    let scene = lab_scene();
    let start = Pose2::new(7.0, 3.0, 1.2);
    let frame = block_on(async {
        let sim = PioneerSim::new(PioneerSimConfig {
            start,
            ..PioneerSimConfig::default()
        })
        .unwrap();
        let handle = Arc::new(spawn_pty(sim, 5).unwrap());
        let truth: PoseSource = {
            let h = handle.clone();
            Arc::new(move || h.with(|sim| sim.truth()))
        };
        let mut cam = SimPanoramaCamera::new(scene.clone(), truth, small_panorama()).unwrap();
        cam.capture().await.unwrap()
    });
    let want = scene
        .render_panorama(
            &start,
            1.0,
            &ImageGeometry::cylindrical(360, 90, PI / 2.0),
            Supersample::new(1).unwrap(),
        )
        .unwrap();
    assert_eq!(frame.data, want.into_pixels());
}
