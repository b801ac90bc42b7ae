//! Rendered truth: the renderer's pan-tilt views of a textured room stitched
//! blind, their features (from the original views) against the features of
//! the renderer's own panorama of the same spot; and its mirror camera.

mod common;

use cataglyph_core::angle::angular_difference_deg;
use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::{Feature, Pose2};
use cataglyph_features::{DetectorKind, Extractor};
use cataglyph_panorama::features::sweep_features;
use cataglyph_panorama::mirror::{mirror_features, unwrap};
use cataglyph_panorama::{stitch, Gray, Pinhole, StitchOptions};
use cataglyph_render::{presets, Scene, Supersample, TextureSearch};
use common::*;

fn scene(name: &str) -> Scene {
    Scene::new(
        &presets::load(name).unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap()
}

/// Azimuth differences (degrees) of features matched by descriptor (mutual
/// nearest neighbours passing a 0.8 ratio test), `offset_deg` added to `a`.
fn matched_azimuth_errors(a: &[Feature], b: &[Feature], offset_deg: f64) -> Vec<f64> {
    let d = |x: &Feature, y: &Feature| {
        x.descriptor
            .as_ref()
            .zip(y.descriptor.as_ref())
            .and_then(|(p, q)| p.distance_squared(q))
            .unwrap_or(f32::INFINITY)
    };
    let nearest = |x: &Feature, set: &[Feature]| {
        let mut best = (f32::INFINITY, f32::INFINITY, usize::MAX);
        for (j, y) in set.iter().enumerate() {
            let dd = d(x, y);
            if dd < best.0 {
                best = (dd, best.0, j);
            } else if dd < best.1 {
                best.1 = dd;
            }
        }
        best
    };
    let mut errs = Vec::new();
    for (i, x) in a.iter().enumerate() {
        let (d0, d1, j) = nearest(x, b);
        if j == usize::MAX || d0 > 0.64 * d1 {
            continue;
        }
        if nearest(&b[j], a).2 != i {
            continue;
        }
        errs.push(angular_difference_deg(
            x.bearing.azimuth.to_degrees() + offset_deg,
            b[j].bearing.azimuth.to_degrees(),
        ));
    }
    errs
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The renderer's panorama at the resolution of the views.
fn rendered_features(sc: &Scene, pose: &Pose2, focal: f64, rows: u32) -> Vec<Feature> {
    let geo = ImageGeometry::Cylindrical {
        width: (std::f64::consts::TAU * focal).round() as u32,
        rows,
        focal,
        horizon_row: (f64::from(rows) - 1.0) / 2.0,
        columns: Columns::Clockwise,
    };
    let g = sc
        .render_panorama(pose, 1.0, &geo, Supersample::DEFAULT)
        .unwrap();
    Extractor::new(DetectorKind::Mser)
        .features(&g, &geo)
        .unwrap()
}

fn render_views(sc: &Scene, pose: &Pose2, k: &Pinhole, pans_deg: &[f64]) -> Vec<Gray> {
    pans_deg
        .iter()
        .map(|p| {
            sc.render_pinhole(pose, 1.0, p.to_radians(), 0.0, k, Supersample::DEFAULT)
                .unwrap()
        })
        .collect()
}

#[test]
fn stitched_features_agree_with_the_rendered_panorama() {
    let sc = scene("robot-lab");
    let pose = Pose2::new(7.5, 4.0, 0.0);
    let k = Pinhole::from_hfov(640, 480, 60f64.to_radians());
    let truth = pans_deg(0.0, 20.0, 18);
    let views = render_views(&sc, &pose, &k, &truth);
    let cam = Pinhole::with_principal_point(640, 480, k.fx, k.cx, k.cy).unwrap();
    let pano = stitch(&views, &cam, None, &StitchOptions::default()).unwrap();
    save(&pano.image, "rendered", "robot-lab");
    let reg = &pano.registration;
    assert!(reg.closed);
    for (p, t) in reg.pans.iter().zip(&truth) {
        assert!(
            pan_error_deg(p.to_degrees(), *t) < 0.1,
            "{} vs {t}",
            p.to_degrees()
        );
    }
    let ours = sweep_features(&views, reg, &Extractor::new(DetectorKind::Mser)).unwrap();
    let theirs = rendered_features(&sc, &pose, k.fx, 480);
    let errs = matched_azimuth_errors(&ours, &theirs, 0.0);
    let med = median(errs.clone());
    eprintln!(
        "robot-lab: {} stitched features, {} rendered, {} matched, median bearing difference {med:.4} deg",
        ours.len(),
        theirs.len(),
        errs.len()
    );
    assert!(errs.len() > 100, "{} matches", errs.len());
    assert!(med < 0.3, "median {med} deg");
    // Features in the overlaps enter once: every bearing is seen by about
    // three views (60 degree field, 20 degree steps), so the views hold about
    // three times the features of one panorama; the stitched set holds about
    // as many as the renderer's panorama.
    let ex = Extractor {
        seam_padding: 0,
        ..Extractor::new(DetectorKind::Mser)
    };
    let per_view: usize = views
        .iter()
        .map(|v| {
            let geo = ImageGeometry::cylindrical(v.width(), v.height(), 1.0);
            ex.regions(v, &geo).unwrap().len()
        })
        .sum();
    eprintln!("{per_view} regions in the views, {} kept", ours.len());
    assert!(2 * ours.len() < per_view, "{} of {per_view}", ours.len());
    let ratio = ours.len() as f64 / theirs.len() as f64;
    assert!((0.7..1.5).contains(&ratio), "{ratio}");
}

#[test]
fn partial_sweep_features_keep_their_bearings() {
    let sc = scene("robot-lab");
    let pose = Pose2::new(7.5, 4.0, 0.0);
    let k = Pinhole::from_hfov(480, 360, 40f64.to_radians());
    let truth = pans_deg(-140.0, 15.0, 19);
    let views = render_views(&sc, &pose, &k, &truth);
    let cam = Pinhole::with_principal_point(480, 360, k.fx, k.cx, k.cy).unwrap();
    let pano = stitch(&views, &cam, None, &StitchOptions::default()).unwrap();
    save(&pano.image, "rendered", "robot-lab-partial");
    assert!(!pano.registration.closed);
    assert!(pano.coverage().coverage_deg < 330.0);
    let ours = sweep_features(
        &views,
        &pano.registration,
        &Extractor::new(DetectorKind::Mser),
    )
    .unwrap();
    let theirs = rendered_features(&sc, &pose, k.fx, 360);
    // Relative to the first image, which looked at -140 degrees.
    let errs = matched_azimuth_errors(&ours, &theirs, -140.0);
    let med = median(errs.clone());
    eprintln!("partial: {} matched, median {med:.4} deg", errs.len());
    assert!(
        errs.len() > 50 && med < 0.3,
        "{} matched, median {med}",
        errs.len()
    );
}

#[test]
fn mirror_image_unwraps_onto_the_rendered_strip() {
    let sc = scene("vardy-lab");
    let pose = Pose2::new(2.7, 3.6, 0.0);
    let size = 400u32;
    let raw_geo = ImageGeometry::vardy_mirror(size);
    let raw = sc
        .render_panorama(&pose, 1.0, &raw_geo, Supersample::DEFAULT)
        .unwrap();
    let (strip, geo) = unwrap(&raw, &raw_geo).unwrap();
    save(&strip, "rendered", "vardy-mirror-unwrapped");
    let direct = sc
        .render_panorama(&pose, 1.0, &geo, Supersample::DEFAULT)
        .unwrap();
    save(&direct, "rendered", "vardy-equirect");
    // Correlation of the unwrapped strip with the renderer's own strip.
    let (a, b) = (strip.pixels(), direct.pixels());
    let n = a.len() as f64;
    let ma = a.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let mb = b.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (x, y) = (f64::from(x) - ma, f64::from(y) - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    let ncc = sab / (saa * sbb).sqrt();
    eprintln!("mirror unwrap vs rendered strip: correlation {ncc:.4}");
    assert!(ncc > 0.9, "{ncc}");
    // Features on the raw ring go straight to bearings. The ring turns every
    // region by its azimuth, so upright descriptors do not match those of the
    // strip: pair them by place instead. A raw feature counts as found when the
    // renderer's strip has one within 1 degree of similar size (by chance that
    // happens to a few percent of them at this density).
    let ex = Extractor::new(DetectorKind::Mser);
    let ours = mirror_features(&raw, &raw_geo, &ex).unwrap();
    let theirs = ex.features(&direct, &geo).unwrap();
    let dist = |a: &Feature, b: &Feature| {
        (a.bearing.to_unit_vector().dot(&b.bearing.to_unit_vector()))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    };
    let near: Vec<f64> = ours
        .iter()
        .filter_map(|a| {
            theirs
                .iter()
                .filter(|b| (a.scale / b.scale.max(1e-9)).ln().abs() < 0.3)
                .map(|b| dist(a, b))
                .min_by(f64::total_cmp)
                .filter(|d| *d < 1.0)
        })
        .collect();
    let share = near.len() as f64 / ours.len() as f64;
    let med = median(near.clone());
    eprintln!(
        "mirror features: {} on the ring, {} on the strip, {:.0} % found within 1 degree, median {med:.3} deg",
        ours.len(),
        theirs.len(),
        100.0 * share
    );
    assert!(ours.len() > 50 && share > 0.4 && med < 0.5, "{share} {med}");
}
