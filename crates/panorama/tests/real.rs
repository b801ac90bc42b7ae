//! Real content, exact truth: pinhole views cropped out of real 360 degree
//! panoramas at known pan angles (a simulated rotating camera seeing a real
//! scene), stitched back blind.

mod common;

use cataglyph_panorama::register::Method;
use cataglyph_panorama::stitch::{register_sequence, StitchOptions};
use cataglyph_panorama::{stitch, Gray, Pinhole};
use common::*;

fn views(src: &Source, cam: &Pinhole, pans_deg: &[f64]) -> Vec<Gray> {
    pans_deg
        .iter()
        .map(|p| src.view(cam, p.to_radians()))
        .collect()
}

/// Stitches blind and checks every pan against the truth; returns the worst
/// error (degrees) and the loop error.
fn blind(src: &Source, cam: &Pinhole, truth: &[f64], name: &str) -> (f64, f64) {
    let imgs = views(src, cam, truth);
    let pano = stitch(&imgs, cam, None, &StitchOptions::default()).unwrap();
    save(&pano.image, "real", name);
    let reg = &pano.registration;
    assert!(reg.closed, "{name}: the loop should close");
    let worst = reg
        .pans
        .iter()
        .zip(truth)
        .map(|(p, t)| pan_error_deg(p.to_degrees(), t - truth[0]))
        .fold(0.0, f64::max);
    let loop_err = reg.loop_error.unwrap().abs();
    eprintln!(
        "{name}: worst pan error {worst:.4} deg, loop error {:.4} %",
        100.0 * loop_err
    );
    assert!(worst < 0.1, "{name}: worst pan error {worst} deg");
    assert!(loop_err < 0.005, "{name}: loop error {loop_err}");
    assert_eq!(pano.geometry.size().0, reg.width);
    assert!((pano.coverage().coverage_deg - 360.0).abs() < 1e-9);
    (worst, loop_err)
}

#[test]
fn grossmugl_blind_stitch_recovers_the_pans() {
    // Principal point near the top: the panorama only reaches 11.25 degrees up.
    let cam = Pinhole::with_principal_point(320, 240, 300.0, 159.5, 20.0).unwrap();
    blind(&grossmugl(), &cam, &pans_deg(0.0, 20.0, 18), "grossmugl");
}

#[test]
fn garching_blind_stitch_recovers_irregular_pans() {
    let cam = Pinhole::new(480, 360, 500.0).unwrap();
    // Irregular steps, starting away from zero, turning counter-clockwise.
    let mut truth = vec![37.0];
    for step in [
        21.5, 18.0, 24.25, 19.0, 22.0, 17.5, 23.0, 20.75, 18.5, 21.0, 19.25, 22.5, 20.0, 18.75,
        23.5, 19.5,
    ] {
        truth.push(truth.last().unwrap() + step);
    }
    blind(&garching(), &cam, &truth, "garching");
}

#[test]
fn clockwise_sweep_and_pan_guesses() {
    let src = grossmugl();
    let cam = Pinhole::with_principal_point(320, 240, 300.0, 159.5, 20.0).unwrap();
    // Turning right: pans decrease; recovered pans are counter-clockwise in [0, 360).
    let truth: Vec<f64> = pans_deg(0.0, -20.0, 18);
    let imgs = views(&src, &cam, &truth);
    // The pan-tilt unit's readings are off by up to 2 degrees: a guess only.
    let guess: Vec<f64> = truth
        .iter()
        .enumerate()
        .map(|(i, t)| (t + if i % 2 == 0 { 1.7 } else { -2.0 }).to_radians())
        .collect();
    let reg = register_sequence(&imgs, &cam, Some(&guess), &StitchOptions::default()).unwrap();
    assert!(reg.closed);
    for (p, t) in reg.pans.iter().zip(&truth) {
        assert!(
            pan_error_deg(p.to_degrees(), *t) < 0.1,
            "{} vs {t}",
            p.to_degrees()
        );
    }
}

#[test]
fn partial_sweep_is_marked_and_keeps_its_pans() {
    // The PTU-46 turns about +-158 degrees: views from -140 to +140.
    let src = grossmugl();
    let cam = Pinhole::with_principal_point(320, 240, 300.0, 159.5, 20.0).unwrap();
    let truth = pans_deg(-140.0, 20.0, 15);
    let pano = stitch(
        &views(&src, &cam, &truth),
        &cam,
        None,
        &StitchOptions::default(),
    )
    .unwrap();
    save(&pano.image, "real", "partial");
    let reg = &pano.registration;
    assert!(!reg.closed);
    for (p, t) in reg.pans.iter().zip(&truth) {
        assert!(pan_error_deg(p.to_degrees(), t + 140.0) < 0.1);
    }
    let cov = pano.coverage();
    // 280 degrees of pans plus one field of view (56 degrees).
    let fov = 2.0 * (160.0f64 / 300.0).atan().to_degrees();
    assert!((cov.coverage_deg - (280.0 + fov)).abs() < 0.5, "{cov:?}");
    assert_eq!(cov.missing_deg.len(), 1);
    let [a, b] = cov.missing_deg[0];
    // Relative to the first image (at -140): the sweep covers -fov/2 .. 280 + fov/2.
    assert!(
        (a - (280.0 + fov / 2.0)).abs() < 0.5 && (b - (360.0 - fov / 2.0)).abs() < 0.5,
        "{a} {b}"
    );
    // The missing sector is black.
    let c = (pano.geometry.size().0 as f64 * (1.0 - (a + b) / 2.0 / 360.0)) as u32;
    assert!((0..pano.image.height()).all(|y| pano.image.get(c, y) == Some(0)));
}

#[test]
fn low_texture_registers_through_correlation() {
    let src = low_texture();
    let cam = Pinhole::new(320, 240, 300.0).unwrap();
    let truth = pans_deg(0.0, 30.0, 12);
    let imgs = views(&src, &cam, &truth);
    let reg = register_sequence(&imgs, &cam, None, &StitchOptions::default()).unwrap();
    assert!(
        reg.links
            .iter()
            .all(|l| l.translation.method == Method::Correlation),
        "{:?}",
        reg.links
            .iter()
            .map(|l| l.translation.method)
            .collect::<Vec<_>>()
    );
    assert!(reg.closed);
    for (p, t) in reg.pans.iter().zip(&truth) {
        assert!(
            pan_error_deg(p.to_degrees(), *t) < 0.2,
            "{} vs {t}",
            p.to_degrees()
        );
    }
    // With the fallback switched off the same sequence is one clear error.
    let no_fallback = StitchOptions {
        use_correlation: false,
        ..StitchOptions::default()
    };
    let e = register_sequence(&imgs, &cam, None, &no_fallback).unwrap_err();
    assert!(e.to_string().contains("do not overlap enough"), "{e}");
}

#[test]
fn too_little_overlap_is_an_error() {
    let src = grossmugl();
    let cam = Pinhole::with_principal_point(320, 240, 300.0, 159.5, 20.0).unwrap();
    // 90 degree steps with a 56 degree field: no overlap.
    let imgs = views(&src, &cam, &[0.0, 90.0, 180.0]);
    let e = stitch(&imgs, &cam, None, &StitchOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("images 0 and 1 do not overlap"),
        "{e}"
    );
}
