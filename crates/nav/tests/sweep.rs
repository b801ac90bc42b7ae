//! A panorama from a pan-tilt sweep (the simulated PTU-46 and pinhole camera,
//! stitched by the panorama crate) carries the bearings a panoramic camera
//! sees: its features localise against signatures taken by the other camera,
//! and its strip (from the stitched cylinder) gives the image-difference
//! compass the robot's heading against the other camera's strip.

use std::sync::Arc;

use cataglyph_core::angle::angular_difference;
use cataglyph_core::Pinhole;
use cataglyph_core::{PlaceId, Pose2, Signature, Strip, StripSpec};
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_homing::strip_rotation;
use cataglyph_localize::{PlaceRecognizer, RecognizerConfig};
use cataglyph_nav::{PanoramaSource, PanoramicCamera, SweepSource};
use cataglyph_render::{presets, Scene, TextureSearch};
use cataglyph_robot_api::acquisition::SweepPlan;
use cataglyph_robot_api::MobileBase;
use cataglyph_sim::{
    PanTiltCameraConfig, PanoramaCameraConfig, PoseSource, SimPanTilt, SimPanoramaCamera, SimRobot,
    SimRobotConfig,
};

#[test]
fn a_sweep_localises_against_panoramic_signatures() {
    let world = presets::load("robot-lab").unwrap();
    let scene = Arc::new(Scene::new(&world, &TextureSearch::standard(None)).unwrap());
    let extractor = Extractor::new(DetectorKind::Mser);
    let rt = tokio::runtime::Runtime::new().unwrap();
    // Signatures from the panoramic camera at three places.
    let places = [(6.5, 3.0), (7.5, 3.0), (7.0, 4.0)];
    let spec = StripSpec::default();
    let mut strips: Vec<Strip> = Vec::new();
    let signatures: Vec<Signature> = places
        .iter()
        .enumerate()
        .map(|(i, &(x, y))| {
            let truth: PoseSource = Arc::new(move || Pose2::new(x, y, 0.0));
            let config = PanoramaCameraConfig::default();
            let geometry = config.geometry().unwrap();
            let cam = SimPanoramaCamera::new(scene.clone(), truth, config).unwrap();
            let mut source =
                PanoramicCamera::new(Box::new(cam), geometry, extractor).with_strip(Some(spec));
            let obs = rt.block_on(source.acquire(true)).unwrap();
            strips.push(obs.strip.expect("a strip was asked for"));
            Signature::new(PlaceId(i as u32), format!("p{i}"), obs.features)
        })
        .collect();
    let recognizer = PlaceRecognizer::new(&signatures, RecognizerConfig::default()).unwrap();
    // The robot at the second place, turned, sweeps its pan-tilt camera.
    let heading = 0.6;
    let robot = SimRobot::new(
        &world,
        Pose2::new(7.5, 3.0, heading),
        SimRobotConfig::default(),
    )
    .unwrap();
    let intrinsics = Pinhole::from_hfov(640, 480, 60f64.to_radians());
    let (ptu, cam) = SimPanTilt::with_camera(
        scene.clone(),
        robot.truth_source(),
        PanTiltCameraConfig {
            intrinsics,
            ..PanTiltCameraConfig::default()
        },
    )
    .unwrap();
    let base: Arc<dyn MobileBase> = Arc::new(robot.clone());
    let pinhole = intrinsics;
    let mut sweep = SweepSource::new(
        Box::new(ptu),
        Box::new(cam),
        Some(base),
        SweepPlan {
            views: 12,
            settle: std::time::Duration::ZERO,
            ..SweepPlan::default()
        },
        pinhole,
        extractor,
    )
    .with_strip(Some(spec));
    let obs = rt.block_on(sweep.acquire(true)).unwrap();
    let loc = recognizer.localize(&obs.features).unwrap();
    let best = loc.best().unwrap();
    println!(
        "{} features from the sweep; best {} with {} inliers, heading {:.1} degrees",
        obs.features.len(),
        best.name,
        best.inliers,
        best.heading.to_degrees()
    );
    assert_eq!(best.name, "p1");
    // The place's panorama faced 0, the robot 0.6 rad: the visual compass
    // says so (the sweep's bearings are in the robot's frame).
    assert!(angular_difference(best.heading, -heading).to_degrees() < 3.0);
    // The image-difference compass over the stitched cylinder's strip
    // against the panoramic camera's at the place: the robot's heading.
    let r = strip_rotation(obs.strip.as_ref().expect("a sweep strip"), &strips[1]).unwrap();
    println!(
        "strip compass: {:.2} degrees (distinctness {:.2})",
        r.rotation.to_degrees(),
        r.distinctness
    );
    assert!(angular_difference(r.rotation, heading).to_degrees() < 3.0);
    // The robot is back at its heading after the sweep.
    assert!(angular_difference(robot.truth().heading, heading) < 0.05);
}
