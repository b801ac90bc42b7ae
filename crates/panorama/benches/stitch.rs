//! 18 rendered pan-tilt views of 640 x 480 (60 degrees field, 20 degree steps)
//! into a 360 degree panorama: this crate's stitcher beside OpenCV's own
//! `Stitcher` (cylindrical warper) on the same images in the same run. Before
//! timing, both are asked where they put each view (alignment): the worst pan
//! error against the renderer's truth. Then the cost of gain compensation on
//! the same views: estimating the gains alone, and the whole stitch with it
//! and without.

use cataglyph_core::Pose2;
use cataglyph_panorama::cylinder::{warp, Warped};
use cataglyph_panorama::gain::estimate_gains;
use cataglyph_panorama::stitch::register_sequence;
use cataglyph_panorama::{stitch, GainOptions, Gray, GrayFiles, Pinhole, StitchOptions};
use cataglyph_render::{presets, Scene, Supersample, TextureSearch};
use criterion::{criterion_group, criterion_main, Criterion};
use opencv::core::{Mat, Vector};
use opencv::prelude::*;
use opencv::stitching::{
    CylindricalWarper, Detail_BestOf2NearestRangeMatcher, Detail_FeaturesMatcher, Stitcher,
    Stitcher_Mode, WarperCreator,
};

const PANS: usize = 18;

fn views() -> (Vec<Gray>, Pinhole) {
    let world = presets::load("robot-lab").expect("preset");
    let scene = Scene::new(&world, &TextureSearch::standard(None)).expect("textures");
    let k = Pinhole::from_hfov(640, 480, 60f64.to_radians());
    let pose = Pose2::new(7.5, 4.0, 0.0);
    let imgs = (0..PANS)
        .map(|i| {
            let pan = (20.0 * i as f64).to_radians();
            scene
                .render_pinhole(&pose, 1.0, pan, 0.0, &k, Supersample::DEFAULT)
                .expect("render")
        })
        .collect();
    (imgs, k)
}

fn bgr(imgs: &[Gray]) -> Vector<Mat> {
    imgs.iter()
        .map(|g| {
            let m = Mat::new_rows_cols_with_data(g.height() as i32, g.width() as i32, g.pixels())
                .expect("mat")
                .try_clone()
                .expect("mat");
            let mut c = Mat::default();
            opencv::imgproc::cvt_color(&m, &mut c, opencv::imgproc::COLOR_GRAY2BGR, 0)
                .expect("bgr");
            c
        })
        .collect()
}

/// OpenCV's panorama stitcher with the cylindrical warper; with `neighbours`,
/// only successive images are matched (what this crate assumes too), else
/// every pair (OpenCV's default).
fn opencv_stitcher(neighbours: bool) -> opencv::core::Ptr<Stitcher> {
    let mut s = Stitcher::create(Stitcher_Mode::PANORAMA).expect("stitcher");
    let warper: opencv::core::Ptr<WarperCreator> =
        opencv::core::Ptr::new(CylindricalWarper::default()).into();
    s.set_warper(warper).expect("set warper");
    if neighbours {
        let m = Detail_BestOf2NearestRangeMatcher::new(2, false, 0.3, 6, 6).expect("matcher");
        let m: opencv::core::Ptr<Detail_FeaturesMatcher> = opencv::core::Ptr::new(m).into();
        s.set_features_matcher(m).expect("set matcher");
    }
    s
}

/// Worst pan error (degrees) of OpenCV's cameras: the relative rotation of
/// each camera to the first about the vertical axis.
fn opencv_alignment(s: &opencv::core::Ptr<Stitcher>) -> Option<f64> {
    let cams = s.cameras().ok()?;
    if cams.len() != PANS {
        return None;
    }
    let rot = |i: usize| -> Option<[[f64; 3]; 3]> {
        let r = cams.get(i).ok()?.r();
        let mut m = [[0.0; 3]; 3];
        for (a, row) in m.iter_mut().enumerate() {
            for (b, v) in row.iter_mut().enumerate() {
                *v = f64::from(*r.at_2d::<f32>(a as i32, b as i32).ok()?);
            }
        }
        Some(m)
    };
    let r0 = rot(0)?;
    let mut yaws = Vec::new();
    for i in 0..PANS {
        let ri = rot(i)?;
        // rel = r0^T ri; its rotation about the camera's y (down) axis.
        let rel = |a: usize, b: usize| (0..3).map(|k| r0[k][a] * ri[k][b]).sum::<f64>();
        let yaw = rel(0, 2).atan2(rel(2, 2)).to_degrees();
        yaws.push(yaw);
    }
    // OpenCV's sign convention may be either way round: take the better one.
    let err = |sign: f64| {
        yaws.iter()
            .enumerate()
            .map(|(i, y)| cataglyph_core::angle::angular_difference_deg(sign * y, 20.0 * i as f64))
            .fold(0.0, f64::max)
    };
    Some(err(1.0).min(err(-1.0)))
}

fn bench(c: &mut Criterion) {
    let (imgs, cam) = views();
    let opts = StitchOptions::default();
    let ours = stitch(&imgs, &cam, None, &opts).expect("stitch");
    let our_err = ours
        .registration
        .pans
        .iter()
        .enumerate()
        .map(|(i, p)| {
            cataglyph_core::angle::angular_difference_deg(p.to_degrees(), 20.0 * i as f64)
        })
        .fold(0.0, f64::max);
    let mats = bgr(&imgs);
    eprintln!(
        "alignment, worst pan error: cataglyph {our_err:.4} deg ({} x {}, loop error {:.4} %)",
        ours.image.width(),
        ours.image.height(),
        100.0 * ours.registration.loop_error.unwrap_or(f64::NAN)
    );
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("panorama");
    std::fs::create_dir_all(&dir).expect("folder");
    ours.image
        .save_png(&dir.join("bench-cataglyph.png"))
        .expect("png");
    for neighbours in [false, true] {
        let mut s = opencv_stitcher(neighbours);
        let mut pano = Mat::default();
        // OpenCV's stitcher is not deterministic on these views: it may
        // return a status, or throw (an image too large to remap).
        let status = s.stitch(&mats, &mut pano);
        eprintln!(
            "alignment, worst pan error: OpenCV Stitcher{} {:?} deg ({status:?}, {} x {})",
            if neighbours { " (neighbours)" } else { "" },
            opencv_alignment(&s),
            pano.cols(),
            pano.rows()
        );
        if !pano.empty() {
            let png = dir.join(format!("bench-opencv-stitcher-{neighbours}.png"));
            opencv::imgcodecs::imwrite(&png, &pano, &Vector::new()).expect("png");
        }
    }
    let mut g = c.benchmark_group("stitch_18_views_640x480");
    g.sample_size(10);
    g.bench_function("cataglyph", |b| {
        b.iter(|| stitch(&imgs, &cam, None, &opts).expect("stitch"))
    });
    // Timed: OpenCV's default matcher (all pairs), whatever it returns.
    g.bench_function("opencv_stitcher_cylindrical", |b| {
        b.iter(|| {
            let mut s = opencv_stitcher(false);
            let mut pano = Mat::default();
            let status = s.stitch(&mats, &mut pano).ok();
            (status, pano)
        })
    });
    g.finish();
}

/// Gain compensation's share of a stitch: the gains estimated from the views'
/// cylinder images (what it adds to `register_sequence`), beside the whole
/// stitch with compensation and without.
fn bench_gain(c: &mut Criterion) {
    let (imgs, cam) = views();
    let with = StitchOptions::default();
    let without = StitchOptions {
        gain: GainOptions::off(),
        ..with
    };
    let reg = register_sequence(&imgs, &cam, None, &with).expect("register");
    let warped: Vec<Warped> = imgs
        .iter()
        .map(|g| warp(g, &cam, reg.scale()).expect("warp"))
        .collect();
    let mut g = c.benchmark_group("gain_18_views_640x480");
    g.sample_size(10);
    g.bench_function("estimate_gains", |b| {
        b.iter(|| estimate_gains(&warped, &reg, &with.gain))
    });
    g.bench_function("stitch_with_gain_compensation", |b| {
        b.iter(|| stitch(&imgs, &cam, None, &with).expect("stitch"))
    });
    g.bench_function("stitch_without_gain_compensation", |b| {
        b.iter(|| stitch(&imgs, &cam, None, &without).expect("stitch"))
    });
    g.finish();
}

criterion_group!(benches, bench, bench_gain);
criterion_main!(benches);
