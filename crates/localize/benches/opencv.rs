//! Our eight-point RANSAC beside OpenCV's `findEssentialMat` on the same 1000
//! correspondences with 30 % outliers (issue 6). OpenCV needs pinhole points,
//! so every point of this data set lies in front of both cameras (a 90 degree
//! field of view along x); ours gets the same correspondences as unit bearings,
//! OpenCV as normalised image coordinates (`K = I`, threshold = the same
//! angle). One thread for both.
//!
//! cargo bench -p cataglyph-localize --bench opencv
use std::time::Duration;

use cataglyph_localize::essential::refine::{refine, Motion};
use cataglyph_localize::essential::{rotation_error, Correspondence, EightPoint, PlanarTwoPoint};
use cataglyph_localize::ransac::{ransac, RansacConfig};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{Rotation3, Unit, Vector3};
use opencv::calib3d;
use opencv::core::{Mat, Point2d, Vector};
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A camera looking along +x (the robot's forward axis): image coordinates
/// `(-y / x, -z / x)` (right, down).
fn project(v: &Vector3<f64>) -> Point2d {
    Point2d::new(-v.y / v.x, -v.z / v.x)
}

fn in_view(v: &Vector3<f64>) -> bool {
    v.x > 0.0 && (v.y / v.x).abs() < 1.0 && (v.z / v.x).abs() < 1.0
}

struct Data {
    bearings: Vec<Correspondence>,
    first: Vector<Point2d>,
    second: Vector<Point2d>,
    rotation: Rotation3<f64>,
}

/// 1000 correspondences, 30 % random, inliers 2 to 10 m ahead with 0.2 degree
/// noise; the second camera 0.6 m away, turned by 0.3 rad.
fn data(planar: bool) -> Data {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let noise = Normal::new(0.0, 0.2f64.to_radians()).unwrap();
    let axis = if planar {
        Vector3::z_axis()
    } else {
        Unit::new_normalize(Vector3::new(0.1, 0.2, 1.0))
    };
    let turn = Rotation3::from_axis_angle(&axis, 0.3);
    let centre = if planar {
        Vector3::new(0.2, 0.55, 0.0)
    } else {
        Vector3::new(0.2, 0.55, 0.15)
    };
    let to_second = turn.inverse();
    let noisy = |v: Vector3<f64>, rng: &mut ChaCha8Rng| {
        (v.normalize() + Vector3::new(noise.sample(rng), noise.sample(rng), noise.sample(rng)))
            .normalize()
    };
    let mut bearings = Vec::new();
    while bearings.len() < 1000 {
        let (f1, f2) = if rng.gen_bool(0.3) {
            let r = |rng: &mut ChaCha8Rng| {
                Vector3::new(1.0, rng.gen_range(-0.95..0.95), rng.gen_range(-0.95..0.95))
            };
            (r(&mut rng).normalize(), r(&mut rng).normalize())
        } else {
            let x1 = Vector3::new(1.0, rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                * rng.gen_range(2.0..10.0);
            let x2 = to_second * (x1 - centre);
            (noisy(x1, &mut rng), noisy(x2, &mut rng))
        };
        if in_view(&f1) && in_view(&f2) {
            bearings.push(Correspondence::from_vectors(&f1, &f2).unwrap());
        }
    }
    let first = bearings.iter().map(|c| project(&c.first)).collect();
    let second = bearings.iter().map(|c| project(&c.second)).collect();
    Data {
        bearings,
        first,
        second,
        rotation: to_second,
    }
}

/// OpenCV's essential matrix and pose on normalised points.
fn opencv_pose(d: &Data, method: i32, threshold: f64) -> (Mat, Mat, i32) {
    let k = Mat::eye(3, 3, opencv::core::CV_64F)
        .unwrap()
        .to_mat()
        .unwrap();
    let mut mask = Mat::default();
    let e = calib3d::find_essential_mat(
        &d.first, &d.second, &k, method, 0.999, threshold, 1000, &mut mask,
    )
    .unwrap();
    let (mut r, mut t) = (Mat::default(), Mat::default());
    let inliers =
        calib3d::recover_pose_estimated(&e, &d.first, &d.second, &k, &mut r, &mut t, &mut mask)
            .unwrap();
    (e, r, inliers)
}

fn bench(c: &mut Criterion) {
    opencv::core::set_num_threads(1).unwrap();
    let threshold = 0.6f64.to_radians();
    let config = RansacConfig::default();
    for planar in [false, true] {
        let d = data(planar);
        let kind = if planar { "planar" } else { "general" };
        // The same answer first: rotation errors against the truth.
        let ours = ransac(&EightPoint::default(), &d.bearings, &config).unwrap();
        let inliers: Vec<Correspondence> = ours.inliers.iter().map(|&i| d.bearings[i]).collect();
        let refined = refine(&ours.model, &inliers, Motion::General, 20);
        let (_, r, cv_inliers) = opencv_pose(&d, calib3d::USAC_DEFAULT, threshold);
        let m = |i, j| *r.at_2d::<f64>(i, j).unwrap();
        // OpenCV's camera frame is (right, down, forward) = (-y, -z, x) of ours.
        let to_cv = nalgebra::Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        let r_cv = nalgebra::Matrix3::new(
            m(0, 0),
            m(0, 1),
            m(0, 2),
            m(1, 0),
            m(1, 1),
            m(1, 2),
            m(2, 0),
            m(2, 1),
            m(2, 2),
        );
        let r_ours_frame = Rotation3::from_matrix(&(to_cv.transpose() * r_cv * to_cv));
        eprintln!(
            "{kind}: ours {} inliers after {} samples, rotation error {:.3} deg ({:.3} deg refined); OpenCV USAC {cv_inliers} inliers, rotation error {:.3} deg",
            ours.inliers.len(),
            ours.iterations,
            rotation_error(ours.model.rotation(), &d.rotation).to_degrees(),
            rotation_error(refined.rotation(), &d.rotation).to_degrees(),
            rotation_error(&r_ours_frame, &d.rotation).to_degrees(),
        );
        c.bench_function(&format!("{kind}_1000_30pct/ours_eight_point"), |b| {
            b.iter(|| ransac(&EightPoint::default(), black_box(&d.bearings), &config).unwrap())
        });
        if planar {
            c.bench_function(&format!("{kind}_1000_30pct/ours_planar_two_point"), |b| {
                b.iter(|| {
                    ransac(&PlanarTwoPoint::default(), black_box(&d.bearings), &config).unwrap()
                })
            });
        }
        c.bench_function(
            &format!("{kind}_1000_30pct/opencv_find_essential_mat_usac"),
            |b| {
                let k = Mat::eye(3, 3, opencv::core::CV_64F)
                    .unwrap()
                    .to_mat()
                    .unwrap();
                b.iter(|| {
                    let mut mask = Mat::default();
                    calib3d::find_essential_mat(
                        &d.first,
                        &d.second,
                        &k,
                        calib3d::USAC_DEFAULT,
                        0.999,
                        threshold,
                        1000,
                        &mut mask,
                    )
                    .unwrap()
                })
            },
        );
        c.bench_function(
            &format!("{kind}_1000_30pct/opencv_find_essential_mat_ransac"),
            |b| {
                let k = Mat::eye(3, 3, opencv::core::CV_64F)
                    .unwrap()
                    .to_mat()
                    .unwrap();
                b.iter(|| {
                    let mut mask = Mat::default();
                    calib3d::find_essential_mat(
                        &d.first,
                        &d.second,
                        &k,
                        calib3d::RANSAC,
                        0.999,
                        threshold,
                        1000,
                        &mut mask,
                    )
                    .unwrap()
                })
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3)).sample_size(30);
    targets = bench
}
criterion_main!(benches);
