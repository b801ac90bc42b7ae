//! A rendered grid is a data set that the data-set code reads back, both from its
//! index and as a plain `<x>_<y>` grid.
use cataglyph_core::dataset::Dataset;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_render::{presets, render_grid, GridSpec, Scene, Supersample, TextureSearch};

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cataglyph-grid-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn grid_round_trips_through_the_dataset_format() {
    let scene = Scene::new(
        &presets::load("square-room").unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap();
    let spec = GridSpec {
        nx: 3,
        ny: 2,
        spacing: 0.5,
        origin: [1.5, 1.4],
        heading: 0.0,
        camera_height: 1.0,
        geometry: ImageGeometry::cylindrical(240, 60, 80f64.to_radians()),
        supersample: Supersample::new(1).unwrap(),
    };
    let out = temp("round");
    let seen = std::sync::Mutex::new(Vec::new());
    let written = render_grid(&scene, &spec, &out, |done, total| {
        seen.lock().unwrap().push((done, total))
    })
    .unwrap();
    assert_eq!(seen.into_inner().unwrap().len(), 6);
    let read = Dataset::load(&out).unwrap();
    assert_eq!(read.info, written.info);
    assert_eq!(read.entries.len(), 6);
    for (a, b) in read.entries.iter().zip(&written.entries) {
        assert_eq!(a.file, b.file);
        assert!((a.pose.x - b.pose.x).abs() < 1e-9 && (a.pose.y - b.pose.y).abs() < 1e-9);
        let img = image::open(out.join(&a.file)).unwrap();
        assert_eq!((img.width(), img.height()), (240, 60));
    }
    // the same folder as a plain grid: positions in units of the spacing
    let grid = Dataset::load_grid(&out, 0.5, None).unwrap();
    assert_eq!(grid.entries.len(), 6);
    let last = grid.entries.iter().find(|e| e.name() == "2_1").unwrap();
    assert!((last.pose.x - 1.0).abs() < 1e-12 && (last.pose.y - 0.5).abs() < 1e-12);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_place_inside_furniture_writes_nothing() {
    let scene = Scene::new(
        &presets::load("square-room").unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap();
    let spec = GridSpec {
        nx: 4,
        ny: 4,
        spacing: 0.9,
        origin: [0.3, 0.3],
        heading: 0.0,
        camera_height: 0.5,
        geometry: ImageGeometry::cylindrical(120, 30, 1.0),
        supersample: Supersample::new(1).unwrap(),
    };
    let out = temp("furniture");
    let e = render_grid(&scene, &spec, &out, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("inside box"), "{e}");
    assert!(!out.exists(), "nothing may be written");
}
