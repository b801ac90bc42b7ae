//! The log grey levels (`Photometric::Log`) and the levels against the local
//! mean (`Photometric::Local`): a light that changes a surface's grey by a
//! factor changes MSER's regions on linear levels and much less on the
//! others: the same room rendered under a dimmer light and under light from
//! another side keeps most of its regions (on linear levels, about half of
//! them move or go).
mod common;

use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Feature, Pose2};
use cataglyph_features::{DetectorKind, Extractor, Photometric};
use cataglyph_render::{presets, Scene, TextureSearch};

/// Share of `a`'s features with a feature of `b` at the same bearing
/// (within a pixel) and size (within 10 %).
fn kept(a: &[Feature], b: &[Feature], pixel: f64) -> f64 {
    let hits = a
        .iter()
        .filter(|fa| {
            b.iter().any(|fb| {
                cataglyph_core::angle::angular_difference(fa.bearing.azimuth, fb.bearing.azimuth)
                    <= pixel
                    && (fa.bearing.elevation - fb.bearing.elevation).abs() <= pixel
                    && (fa.scale / fb.scale).ln().abs() < 0.1
            })
        })
        .count();
    hits as f64 / a.len() as f64
}

fn extractor(photometric: Photometric) -> Extractor {
    Extractor {
        descriptors: false,
        photometric,
        ..Extractor::new(DetectorKind::Mser)
    }
}

#[test]
fn the_log_map_is_monotonic_and_keeps_the_range() {
    let log = |v| Photometric::Log.level(v).unwrap();
    for v in 1..=255u8 {
        assert!(log(v) >= log(v - 1));
        assert_eq!(Photometric::Linear.level(v), Some(v));
    }
    // Dark levels are spread, bright ones compressed.
    assert!(log(32) > 64 && log(224) > 240);
}

#[test]
fn a_dimmer_light_moves_fewer_regions_on_log_levels() {
    let g = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
    let pixel = std::f64::consts::TAU / 1440.0;
    let pose = Pose2::new(3.0, 2.0, 0.3);
    let bright = common::panorama(&common::scene("vardy-lab"), pose, &g);
    let dim = common::panorama(&common::scene("vardy-lab-dim"), pose, &g);
    let mut side = presets::load("vardy-lab").unwrap();
    side.lighting.directional = 0.6;
    side.lighting.azimuth_deg = 270.0;
    let side = common::panorama(
        &Scene::new(&side, &TextureSearch::standard(None)).unwrap(),
        pose,
        &g,
    );
    let shares = |p: Photometric| {
        let ex = extractor(p);
        let a = ex.features(&bright, &g).unwrap();
        let b = ex.features(&dim, &g).unwrap();
        let c = ex.features(&side, &g).unwrap();
        assert!(a.len() > 100, "{p}: {} features", a.len());
        (kept(&a, &b, pixel), kept(&a, &c, pixel))
    };
    let (linear_dim, linear_side) = shares(Photometric::Linear);
    let (log_dim, log_side) = shares(Photometric::Log);
    let (local_dim, local_side) = shares(Photometric::Local);
    eprintln!("kept under the dim light: linear {linear_dim:.3}, log {log_dim:.3}, local {local_dim:.3}; from the side: linear {linear_side:.3}, log {log_side:.3}, local {local_side:.3}");
    assert!(
        log_dim >= 0.85 && log_dim > linear_dim + 0.2,
        "{log_dim} {linear_dim}"
    );
    assert!(
        log_side >= 0.8 && log_side > linear_side + 0.2,
        "{log_side} {linear_side}"
    );
    // Levels against the local mean keep more than log levels do: a factor
    // cancels wherever the window lies inside one face.
    assert!(
        local_dim >= 0.93 && local_dim > log_dim,
        "{local_dim} {log_dim}"
    );
    assert!(
        local_side >= 0.9 && local_side > log_side,
        "{local_side} {log_side}"
    );
}
