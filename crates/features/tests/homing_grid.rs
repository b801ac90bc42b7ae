//! End to end on a rendered grid, as the paper's Table 4: features of each
//! panorama once, every ordered pair homed with ALV.
mod common;

use cataglyph_core::dataset::Dataset;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_features::homing::{dataset_features, evaluate};
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_homing::ElevationBand;
use cataglyph_render::{render_grid, GridSpec, Supersample};

/// The camera of the paper's stitched panoramas: a pinhole camera on a pan-tilt
/// unit sees about 20 degrees above and below the horizon.
#[test]
fn mser_homing_in_the_square_room() {
    let scene = common::scene("square-room");
    let out = common::temp("square");
    let spec = GridSpec {
        nx: 5,
        ny: 4,
        spacing: 0.5,
        origin: [1.0, 0.95],
        heading: 0.0,
        camera_height: 1.0,
        geometry: ImageGeometry::cylindrical(1440, 240, 40f64.to_radians()),
        supersample: Supersample::DEFAULT,
    };
    render_grid(&scene, &spec, &out, |_, _| {}).unwrap();
    let ds = Dataset::load(&out).unwrap();
    let ex = Extractor {
        descriptors: false,
        ..Extractor::new(DetectorKind::Mser)
    };
    let features = dataset_features(&ds, &ex, |_, _| {}).unwrap();
    assert!(features.iter().all(|f| f.len() > 50));
    let e = evaluate(&ds, &features, ElevationBand::All, None).unwrap();
    let m = &e.metrics;
    eprintln!("square-room MSER: {m:?}");
    assert_eq!(m.n, 20 * 19);
    assert!(m.score >= 0.80, "score {:.3}", m.score);
    assert!(m.le90 >= 0.85, "{:.1} % within 90 degrees", m.le90 * 100.0);
    std::fs::remove_dir_all(&out).unwrap();
}
