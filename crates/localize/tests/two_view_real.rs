//! Relative pose on a real two-view pair, beside OpenCV (issue 6).
//!
//! The Leuven street pair of OpenCV's samples (`two-view/` of the shared data,
//! camera matrix `K` given, no ground-truth pose): SIFT keypoints and
//! descriptors by OpenCV, matched by our matcher (ratio test and mutual
//! check). The matched pixels become unit bearings `K^-1 [u v 1]` for our
//! eight-point RANSAC (angular error, seeded), and go as they are, with the
//! same `K`, to OpenCV's `findEssentialMat` (RANSAC) and `recoverPose`. The two
//! relative poses must agree within 1 degree in rotation and 5 degrees in
//! translation direction.
//!
//! Both poses are in OpenCV's camera frame (x right, y down, z forward): the
//! bearings are made in that frame, and the eight-point solver works in
//! whatever frame its bearings are given. Both use the same convention,
//! `X2 = R X1 + t` (a point's coordinates in the first camera's frame to the
//! second's), so they compare as they are, the sign of `t` included.
//!
//! cargo test -p cataglyph-localize --test two_view_real -- --nocapture
use std::path::Path;

use cataglyph_localize::essential::refine::{refine, Motion};
use cataglyph_localize::essential::{rotation_error, Correspondence, EightPoint, RelativePose};
use cataglyph_localize::matching::{match_descriptors, DescriptorSet, MatchConfig};
use cataglyph_localize::ransac::{ransac, RansacConfig};
use nalgebra::{Matrix3, Rotation3, Vector3};
use opencv::core::{KeyPoint, Mat, Point2d, Vector};
use opencv::features2d::SIFT;
use opencv::prelude::*;
use opencv::{calib3d, imgcodecs};

/// OpenCV's RANSAC threshold (Sampson distance, pixels).
const PIXEL_THRESHOLD: f64 = 1.0;

/// Our RANSAC threshold in pixels at the focal length (the angle is this over
/// `f`). Ours judges the larger of the two epipolar angles, one per image,
/// where a Sampson distance of 1 px is about 1.4 px in each image; at 2 px our
/// inlier count is close to OpenCV's and the pose barely depends on the seed
/// (at 1 px the two still agree, but which of several near-equal models wins
/// changes more from seed to seed).
const OUR_PIXEL_THRESHOLD: f64 = 2.0;

/// The camera matrix of `essential_mat_data.txt`: the three rows of numbers
/// after the two image names.
fn camera_matrix(path: &Path) -> Matrix3<f64> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: cannot read: {e}", path.display()));
    let rows: Vec<Vec<f64>> = text
        .lines()
        .filter_map(|l| {
            let v: Result<Vec<f64>, _> = l.split_whitespace().map(str::parse).collect();
            v.ok().filter(|v| v.len() == 3)
        })
        .collect();
    assert_eq!(rows.len(), 3, "{}: expected 3 rows of K", path.display());
    Matrix3::from_fn(|r, c| rows[r][c])
}

/// OpenCV's SIFT (its default parameters) on a grey image: keypoint
/// positions in OpenCV's pixel convention (the centre of the top-left pixel
/// is (0, 0), as for `K`) and the descriptors.
fn sift(path: &Path) -> (Vec<Point2d>, DescriptorSet) {
    let name = path.to_str().expect("a UTF-8 path");
    let img = imgcodecs::imread(name, imgcodecs::IMREAD_GRAYSCALE).unwrap();
    assert!(!img.empty(), "{}: cannot read the image", path.display());
    let mut sift = SIFT::create(0, 3, 0.04, 10.0, 1.6).unwrap();
    let (mut keypoints, mut descriptors) = (Vector::<KeyPoint>::new(), Mat::default());
    sift.detect_and_compute(
        &img,
        &opencv::core::no_array(),
        &mut keypoints,
        &mut descriptors,
        false,
    )
    .unwrap();
    let points = keypoints
        .iter()
        .map(|k| Point2d::new(f64::from(k.pt().x), f64::from(k.pt().y)))
        .collect();
    let rows: Vec<&[f32]> = (0..descriptors.rows())
        .map(|i| descriptors.at_row::<f32>(i).unwrap())
        .collect();
    let set = DescriptorSet::new(descriptors.cols() as usize, rows).unwrap();
    (points, set)
}

/// The unit bearing `K^-1 [u v 1]`, normalised, in the camera frame.
fn bearing(k_inv: &Matrix3<f64>, p: &Point2d) -> Vector3<f64> {
    (k_inv * Vector3::new(p.x, p.y, 1.0)).normalize()
}

fn to_matrix(m: &Mat, rows: usize, cols: usize) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(rows, cols, |r, c| {
        *m.at_2d::<f64>(r as i32, c as i32).unwrap()
    })
}

/// The angle between two directions, degrees.
fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}

fn describe(name: &str, r: &Rotation3<f64>, t: &Vector3<f64>) {
    let (axis, angle) = r
        .axis_angle()
        .map_or((Vector3::z(), 0.0), |(a, g)| (a.into_inner(), g));
    eprintln!(
        "{name}: rotation {:.3} deg about ({:+.4}, {:+.4}, {:+.4}), t = ({:+.4}, {:+.4}, {:+.4})",
        angle.to_degrees(),
        axis.x,
        axis.y,
        axis.z,
        t.x,
        t.y,
        t.z
    );
}

/// OpenCV's pose of the matched pixels: `findEssentialMat` (RANSAC, p =
/// 0.999, `PIXEL_THRESHOLD`) then `recoverPose` on its inliers. Returns R, t,
/// the RANSAC inlier mask and how many inliers passed the cheirality check.
fn opencv_pose(
    first: &Vector<Point2d>,
    second: &Vector<Point2d>,
    k: &Matrix3<f64>,
) -> (Rotation3<f64>, Vector3<f64>, Vec<bool>, i32) {
    let k_rows: Vec<[f64; 3]> = (0..3).map(|r| [k[(r, 0)], k[(r, 1)], k[(r, 2)]]).collect();
    let k_cv = Mat::from_slice_2d(&k_rows).unwrap();
    opencv::core::set_rng_seed(0x5eed).unwrap();
    let mut mask = Mat::default();
    let e = calib3d::find_essential_mat(
        first,
        second,
        &k_cv,
        calib3d::RANSAC,
        0.999,
        PIXEL_THRESHOLD,
        1000,
        &mut mask,
    )
    .unwrap();
    assert_eq!(
        (e.rows(), e.cols()),
        (3, 3),
        "OpenCV found no single essential matrix"
    );
    let ransac_mask: Vec<bool> = (0..first.len() as i32)
        .map(|i| *mask.at::<u8>(i).unwrap() != 0)
        .collect();
    let (mut r, mut t) = (Mat::default(), Mat::default());
    let front =
        calib3d::recover_pose_estimated(&e, first, second, &k_cv, &mut r, &mut t, &mut mask)
            .unwrap();
    let r = Matrix3::from_iterator(to_matrix(&r, 3, 3).iter().copied());
    let t = to_matrix(&t, 3, 1);
    (
        Rotation3::from_matrix(&r),
        Vector3::new(t[0], t[1], t[2]).normalize(),
        ransac_mask,
        front,
    )
}

#[test]
fn eight_point_ransac_agrees_with_opencv_on_the_leuven_pair() {
    let data = cataglyph_testdata::path;
    let k = camera_matrix(&data("two-view/essential_mat_data.txt"));
    let k_inv = k.try_inverse().expect("an invertible K");
    let focal = 0.5 * (k[(0, 0)] + k[(1, 1)]);

    let (points_a, set_a) = sift(&data("two-view/leuvenA.jpg"));
    let (points_b, set_b) = sift(&data("two-view/leuvenB.jpg"));
    let matches = match_descriptors(&set_a, &set_b, &MatchConfig::default());
    eprintln!(
        "SIFT: {} and {} keypoints, {} matches (ratio 0.8, mutual)",
        points_a.len(),
        points_b.len(),
        matches.len()
    );
    assert!(matches.len() >= 100, "too few matches: {}", matches.len());

    let first: Vector<Point2d> = matches.iter().map(|m| points_a[m.query]).collect();
    let second: Vector<Point2d> = matches.iter().map(|m| points_b[m.train]).collect();
    let correspondences: Vec<Correspondence> = matches
        .iter()
        .map(|m| Correspondence {
            first: bearing(&k_inv, &points_a[m.query]),
            second: bearing(&k_inv, &points_b[m.train]),
        })
        .collect();

    // Ours: a pixel threshold as an angle (one pixel at the focal length
    // subtends 1 / f radians).
    let config = RansacConfig {
        threshold: OUR_PIXEL_THRESHOLD / focal,
        seed: 6,
        ..RansacConfig::default()
    };
    let ours = ransac(&EightPoint::default(), &correspondences, &config)
        .expect("our RANSAC found no essential matrix");
    let pose: &RelativePose = &ours.model;
    let inliers: Vec<Correspondence> = ours.inliers.iter().map(|&i| correspondences[i]).collect();
    let refined = refine(pose, &inliers, Motion::General, 20);

    let (r_cv, t_cv, cv_mask, cv_front) = opencv_pose(&first, &second, &k);
    let cv_inliers = cv_mask.iter().filter(|&&b| b).count();
    let shared = ours.inliers.iter().filter(|&&i| cv_mask[i]).count();

    describe("ours  ", pose.rotation(), &pose.translation().into_inner());
    describe(
        "ours refined",
        refined.rotation(),
        &refined.translation().into_inner(),
    );
    describe("OpenCV", &r_cv, &t_cv);
    eprintln!(
        "inliers: ours {} of {} after {} samples (threshold {:.4} deg, {OUR_PIXEL_THRESHOLD} px); OpenCV {cv_inliers} \
         (RANSAC, {PIXEL_THRESHOLD} px), {cv_front} in front after recoverPose; {shared} in both",
        ours.inliers.len(),
        correspondences.len(),
        ours.iterations,
        config.threshold.to_degrees(),
    );
    let rotation_diff = rotation_error(pose.rotation(), &r_cv).to_degrees();
    let translation_diff = angle_deg(&pose.translation().into_inner(), &t_cv);
    eprintln!(
        "ours vs OpenCV: rotation {rotation_diff:.4} deg, translation direction \
         {translation_diff:.4} deg (refined: {:.4} deg, {:.4} deg)",
        rotation_error(refined.rotation(), &r_cv).to_degrees(),
        angle_deg(&refined.translation().into_inner(), &t_cv),
    );
    eprintln!("no ground-truth pose comes with this pair: OpenCV is the reference");
    assert!(
        rotation_diff < 1.0,
        "rotation differs by {rotation_diff} deg"
    );
    assert!(
        translation_diff < 5.0,
        "translation direction differs by {translation_diff} deg"
    );
}
