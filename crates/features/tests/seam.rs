//! The 360 degree seam: a panorama wraps around, so turning the robot must turn
//! its features and nothing else.
mod common;

use cataglyph_core::angle::angular_difference;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Feature, Pose2};
use cataglyph_features::{DetectorKind, Extractor};

/// Share of `a`'s features (turned by `turn`) that have a feature of `b` within `tol` radians.
fn matched(a: &[Feature], b: &[Feature], turn: f64, tol: f64) -> f64 {
    let hits = a
        .iter()
        .filter(|fa| {
            let t = fa.bearing.rotated(turn);
            b.iter().any(|fb| {
                angular_difference(t.azimuth, fb.bearing.azimuth) <= tol
                    && (t.elevation - fb.bearing.elevation).abs() <= tol
            })
        })
        .count();
    hits as f64 / a.len() as f64
}

#[test]
fn two_headings_give_the_same_features_up_to_the_rotation() {
    let scene = common::scene("robot-lab");
    let g = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
    let pixel = std::f64::consts::TAU / 1440.0;
    // A whole number of columns: the seam cuts the room in another place while
    // every pixel stays what it was. (Turns by a fraction of a column resample
    // the image, which changes the detectors' output by itself: at 0.25 column
    // 91 % of MSER and 83 % of DoG features match; docs/evaluation.md.)
    let turn = 143.0 * pixel;
    for kind in [DetectorKind::Mser, DetectorKind::Dog] {
        let ex = Extractor {
            descriptors: false,
            ..Extractor::new(kind)
        };
        let a = ex
            .features(&common::panorama(&scene, Pose2::new(7.5, 4.0, 0.0), &g), &g)
            .unwrap();
        let b = ex
            .features(
                &common::panorama(&scene, Pose2::new(7.5, 4.0, turn), &g),
                &g,
            )
            .unwrap();
        // The robot turned left by `turn`: every robot-frame bearing is `turn` smaller.
        let share = matched(&a, &b, -turn, pixel);
        let back = matched(&b, &a, turn, pixel);
        assert!(a.len() > 100, "{kind}: only {} features", a.len());
        assert!(
            share >= 0.9 && back >= 0.9,
            "{kind}: {:.1} % and {:.1} % matched",
            share * 100.0,
            back * 100.0
        );
    }
}

#[test]
fn a_region_on_the_seam_is_found_once_at_the_right_azimuth() {
    let scene = common::scene("square-room");
    let g = ImageGeometry::cylindrical(1440, 360, 90f64.to_radians());
    let pixel = std::f64::consts::TAU / 1440.0;
    let ex = Extractor {
        descriptors: false,
        ..Extractor::new(DetectorKind::Mser)
    };
    // The same place at heading 0 and turned by half a turn: features near the
    // seam of one panorama sit in the middle of the other.
    let a = ex
        .features(&common::panorama(&scene, Pose2::new(2.0, 1.7, 0.0), &g), &g)
        .unwrap();
    let b = ex
        .features(
            &common::panorama(&scene, Pose2::new(2.0, 1.7, std::f64::consts::PI), &g),
            &g,
        )
        .unwrap();
    let near_seam: Vec<Feature> = a
        .iter()
        .filter(|f| angular_difference(f.bearing.azimuth, 0.0) < 20.0 * pixel)
        .cloned()
        .collect();
    assert!(
        near_seam.len() >= 5,
        "only {} features near the seam",
        near_seam.len()
    );
    let share = matched(&near_seam, &b, -std::f64::consts::PI, pixel);
    assert!(
        share >= 0.9,
        "{:.1} % of the seam's features found in the middle of the turned panorama",
        share * 100.0
    );
    // never twice: no two features of a panorama at the same bearing and size
    for (i, f) in a.iter().enumerate() {
        let twins = a[i + 1..]
            .iter()
            .filter(|g| {
                angular_difference(f.bearing.azimuth, g.bearing.azimuth) < 1e-9
                    && (f.bearing.elevation - g.bearing.elevation).abs() < 1e-9
                    && (f.scale - g.scale).abs() < 1e-9
            })
            .count();
        assert_eq!(twins, 0, "feature {i} found twice");
    }
}
