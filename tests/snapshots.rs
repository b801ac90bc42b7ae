//! A place's live snapshot is the same kind of feature set as its stored one:
//! the robot's panoramas for a map go through the map's feature selection
//! (its duplicates rule and feature limit), so that at a place's own pose the
//! ALV home vector to that place vanishes. Without the selection (MSER's
//! nested twins kept, as the live panorama did before) it does not.

use std::path::PathBuf;
use std::sync::Arc;

use cataglyph_app::navigate::Session;
use cataglyph_core::Bearing;
use cataglyph_features::Selection;
use cataglyph_homing::{home_vector, Snapshot};
use cataglyph_nav::{NavConfig, PanoramaSource, PanoramicCamera};
use cataglyph_sim::SimPanoramaCamera;

fn square_room() -> (Session, Arc<cataglyph_render::Scene>) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("maps/square-room.sqlite");
    let session = Session::open(&path).unwrap();
    let (world, dir) = session.sim_world(None).unwrap();
    let scene = Arc::new(cataglyph_app::world::scene_of(&world, dir.as_deref()).unwrap());
    (session, scene)
}

/// The band's bearings of a panorama taken at the place `name`, through the
/// map's camera with `selection`.
fn live_snapshot(
    session: &Session,
    scene: &Arc<cataglyph_render::Scene>,
    name: &str,
    selection: Selection,
) -> (Snapshot, Snapshot) {
    let place = session.places.place_named(name).unwrap();
    let pose = place.pose.unwrap();
    let lens = SimPanoramaCamera::new(
        scene.clone(),
        Arc::new(move || pose),
        cataglyph_sim::PanoramaCameraConfig {
            camera_height: session.camera.camera_height.unwrap(),
            lens: session.camera.geometry.clone(),
            ..Default::default()
        },
    )
    .unwrap();
    let mut extractor = session.camera.extractor;
    extractor.selection = selection;
    let mut camera = PanoramicCamera::new(Box::new(lens), session.geometry().unwrap(), extractor);
    let features = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
        .block_on(camera.acquire(false))
        .unwrap()
        .features;
    let band = NavConfig::default().band;
    let in_band = |b: &[Bearing]| band.select(b, |b| b).copied().collect::<Vec<_>>();
    let live: Vec<Bearing> = features.iter().map(|f| f.bearing).collect();
    (
        Snapshot::new(in_band(&live), pose.heading),
        Snapshot::new(in_band(&place.bearings), place.compass),
    )
}

#[test]
fn at_its_own_pose_a_place_homes_nowhere() {
    let (session, scene) = square_room();
    let selection = session.camera.extractor.selection;
    assert!(
        selection.duplicates.is_some(),
        "the bundled map drops duplicates"
    );
    for name in ["0_0", "2_1", "4_3"] {
        let (live, stored) = live_snapshot(&session, &scene, name, selection);
        assert_eq!(live.bearings.len(), stored.bearings.len(), "{name}");
        let v = home_vector(&live, &stored).unwrap();
        assert!(v.magnitude() < 1e-9, "{name}: home vector {:?}", v.0);
        // The panorama as it was taken before: every feature, twins too.
        let (all, _) = live_snapshot(&session, &scene, name, Selection::default());
        assert!(all.bearings.len() > stored.bearings.len(), "{name}");
        let off = home_vector(&all, &stored).unwrap().magnitude();
        assert!(off > 1e-4, "{name}: without the selection {off}");
        println!(
            "{name}: {} live features in the band with the map's selection (home vector 0), {} without ({off:.4})",
            live.bearings.len(),
            all.bearings.len()
        );
    }
}
