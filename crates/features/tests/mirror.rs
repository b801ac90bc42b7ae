//! MSER descriptors in a mirror image survive the robot's turn when they are
//! oriented along the radial direction (`RegionOrientation::Radial`), and not
//! when they are upright: a turn rotates a mirror image about its centre.
mod common;

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::geometry::ImageGeometry;
use cataglyph_core::{Feature, Pose2};
use cataglyph_features::{DetectorKind, Extractor, RegionOrientation};
use common::{panorama, scene};

/// Vardy's mirror camera as `cataglyph render grid --mirror` renders it.
fn mirror() -> ImageGeometry {
    ImageGeometry::Mirror {
        width: 480,
        height: 480,
        center_x: 239.5,
        center_y: 239.5,
        inner_radius: 38.4,
        outer_radius: 230.4,
        inner_elevation_deg: -45.0,
        outer_elevation_deg: 30.0,
    }
}

/// Of the features of `a` that have a feature of `b` at the same world bearing
/// (the robot turned by `turn`), the share whose descriptor's nearest
/// neighbour among all of `b` is at that bearing (MSER's nested regions give
/// twins there); and how many such features there are.
fn descriptor_survival(a: &[Feature], b: &[Feature], turn: f64) -> (f64, usize) {
    let tol = 0.4f64.to_radians();
    let same_place = |fa: &Feature, fb: &Feature| {
        wrap_pi(fb.bearing.azimuth + turn - fa.bearing.azimuth).abs() < tol
            && (fb.bearing.elevation - fa.bearing.elevation).abs() < tol
    };
    let (mut pairs, mut kept) = (0, 0);
    for fa in a {
        let Some(da) = &fa.descriptor else { continue };
        if !b.iter().any(|fb| same_place(fa, fb)) {
            continue;
        }
        let nearest = b
            .iter()
            .filter_map(|fb| Some((fb, da.distance_squared(fb.descriptor.as_ref()?)?)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(fb, _)| fb);
        pairs += 1;
        kept += usize::from(nearest.is_some_and(|fb| same_place(fa, fb)));
    }
    (kept as f64 / pairs.max(1) as f64, pairs)
}

#[test]
fn radial_descriptors_survive_a_turn_of_the_mirror_image() {
    let lab = scene("vardy-lab");
    let g = mirror();
    let turn = 40f64.to_radians();
    let at = |heading: f64| panorama(&lab, Pose2::new(2.7, 3.6, heading), &g);
    let (before, after) = (at(0.0), at(turn));
    let share = |orientation: RegionOrientation| {
        let ex = Extractor {
            orientation,
            ..Extractor::new(DetectorKind::Mser)
        };
        let a = ex.features(&before, &g).unwrap();
        let b = ex.features(&after, &g).unwrap();
        descriptor_survival(&a, &b, turn)
    };
    let (radial, n_radial) = share(RegionOrientation::Radial);
    let (upright, n_upright) = share(RegionOrientation::Upright);
    eprintln!(
        "turned 40 degrees: radial {:.1} % of {n_radial} pairs, upright {:.1} % of {n_upright}",
        radial * 100.0,
        upright * 100.0
    );
    assert!(n_radial >= 50, "{n_radial} pairs");
    assert!(radial >= 0.6, "radial descriptors kept {radial}");
    assert!(upright <= 0.3, "upright descriptors kept {upright}");
}
