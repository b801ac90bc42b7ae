//! Registration of two cylinder images by a translation (t_x, t_y) from
//! matched local features, as the paper does (Section 2.1): SIFT keypoints on
//! each projected image, nearest-neighbour matches with Lowe's ratio test, and
//! a robust fit of the one translation most matches agree on (every match is a
//! one-point hypothesis; the best-supported one is refined on its inliers).
//!
//! A translation `t` from image a to image b is where b sits on the common
//! cylinder relative to a: a scene point at column u in a is at u - t_x in b.

use opencv::core::{DMatch, KeyPoint, Mat, Vector};
use opencv::features2d::{BFMatcher, SIFT};
use opencv::prelude::*;
use serde::Serialize;

use crate::cylinder::Warped;
use crate::Result;

/// How a translation was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Matched local features, robust fit.
    Features,
    /// Coarse-to-fine maximisation of normalised correlation.
    Correlation,
}

/// A registered translation between two cylinder images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Translation {
    /// Columns, b relative to a.
    pub tx: f64,
    /// Rows, b relative to a.
    pub ty: f64,
    /// How it was found.
    pub method: Method,
    /// The evidence: inlier matches (features) or the correlation (0..1).
    pub support: f64,
}

/// Settings of the feature registration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureOptions {
    /// Keep at most this many keypoints per image (0: all).
    pub max_keypoints: i32,
    /// Lowe's ratio: a match is kept when its nearest descriptor is closer than
    /// this share of the second nearest.
    pub ratio: f32,
    /// A match agrees with a translation within this many pixels.
    pub tolerance: f64,
    /// Fewer agreeing matches than this is no registration.
    pub min_inliers: usize,
    /// With a starting guess, hypotheses farther than this (pixels) from it are
    /// not considered.
    pub guess_window: f64,
}

impl Default for FeatureOptions {
    fn default() -> Self {
        Self {
            max_keypoints: 2000,
            ratio: 0.75,
            tolerance: 1.5,
            min_inliers: 12,
            guess_window: 80.0,
        }
    }
}

/// The keypoints of one cylinder image and their SIFT descriptors.
pub struct Keypoints {
    points: Vec<(f64, f64)>,
    descriptors: Mat,
}

impl Keypoints {
    /// How many keypoints.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// SIFT keypoints of a cylinder image, away from the edge of the camera's view
/// (the black border would make corners of its own).
pub fn keypoints(w: &Warped, opts: &FeatureOptions) -> Result<Keypoints> {
    let img = cataglyph_features::gray_to_mat(&w.image)?;
    let mut mask = Mat::default();
    let kernel = opencv::imgproc::get_structuring_element(
        opencv::imgproc::MORPH_RECT,
        opencv::core::Size::new(9, 9),
        opencv::core::Point::new(-1, -1),
    )?;
    opencv::imgproc::erode(
        &cataglyph_features::gray_to_mat(&w.mask)?,
        &mut mask,
        &kernel,
        opencv::core::Point::new(-1, -1),
        1,
        opencv::core::BORDER_CONSTANT,
        opencv::core::Scalar::all(0.0),
    )?;
    let mut sift = SIFT::create(opts.max_keypoints, 3, 0.04, 10.0, 1.6)?;
    let mut kps = Vector::<KeyPoint>::new();
    let mut descriptors = Mat::default();
    sift.detect_and_compute(&img, &mask, &mut kps, &mut descriptors, false)?;
    let points = kps
        .iter()
        .map(|k| (f64::from(k.pt().x), f64::from(k.pt().y)))
        .collect();
    Ok(Keypoints {
        points,
        descriptors,
    })
}

/// The translation from image a to image b that the most ratio-test matches
/// agree on; `None` when fewer than `min_inliers` agree. With `guess` (from the
/// pan-tilt unit) only hypotheses near it are tried: the guess narrows the
/// search, the matches give the answer.
pub fn feature_translation(
    a: &Keypoints,
    b: &Keypoints,
    guess: Option<(f64, f64)>,
    opts: &FeatureOptions,
) -> Result<Option<Translation>> {
    if a.len() < 2 || b.len() < 2 {
        return Ok(None);
    }
    let matcher = BFMatcher::create(opencv::core::NORM_L2, false)?;
    let mut knn = Vector::<Vector<DMatch>>::new();
    matcher.knn_train_match(
        &a.descriptors,
        &b.descriptors,
        &mut knn,
        2,
        &Mat::default(),
        false,
    )?;
    let mut shifts = Vec::new();
    for m in knn.iter() {
        if m.len() < 2 {
            continue;
        }
        let (m0, m1) = (m.get(0)?, m.get(1)?);
        if m0.distance < opts.ratio * m1.distance {
            let pa = a.points[m0.query_idx as usize];
            let pb = b.points[m0.train_idx as usize];
            shifts.push((pa.0 - pb.0, pa.1 - pb.1));
        }
    }
    if let Some(g) = guess {
        shifts.retain(|s| (s.0 - g.0).hypot(s.1 - g.1) <= opts.guess_window);
    }
    Ok(
        robust_translation(&shifts, opts.tolerance, opts.min_inliers).map(|(tx, ty, n)| {
            Translation {
                tx,
                ty,
                method: Method::Features,
                support: n as f64,
            }
        }),
    )
}

/// The one translation most of `shifts` agree on within `tol`, refined as the
/// mean of its inliers, with their count; outliers (wrong matches, moving
/// things) have no say. `None` under `min_inliers`.
pub fn robust_translation(
    shifts: &[(f64, f64)],
    tol: f64,
    min_inliers: usize,
) -> Option<(f64, f64, usize)> {
    let support = |c: (f64, f64)| {
        shifts
            .iter()
            .filter(|s| (s.0 - c.0).hypot(s.1 - c.1) <= tol)
            .count()
    };
    let mut best = (0usize, (0.0, 0.0));
    for &s in shifts {
        let n = support(s);
        if n > best.0 {
            best = (n, s);
        }
    }
    let mut centre = best.1;
    let mut count = best.0;
    // Refine: the mean of the inliers, twice (the first hypothesis is one
    // noisy match; its mean moves towards the consensus).
    for _ in 0..3 {
        let inl: Vec<_> = shifts
            .iter()
            .filter(|s| (s.0 - centre.0).hypot(s.1 - centre.1) <= tol)
            .collect();
        if inl.is_empty() {
            return None;
        }
        let n = inl.len() as f64;
        centre = (
            inl.iter().map(|s| s.0).sum::<f64>() / n,
            inl.iter().map(|s| s.1).sum::<f64>() / n,
        );
        count = inl.len();
    }
    (count >= min_inliers.max(1)).then_some((centre.0, centre.1, count))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn robust_fit_rejects_outliers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut shifts: Vec<(f64, f64)> = (0..40)
            .map(|_| {
                (
                    -123.4 + rng.gen_range(-0.5..0.5),
                    2.0 + rng.gen_range(-0.5..0.5),
                )
            })
            .collect();
        shifts.extend((0..60).map(|_| (rng.gen_range(-500.0..500.0), rng.gen_range(-50.0..50.0))));
        let (tx, ty, n) = robust_translation(&shifts, 1.5, 10).unwrap();
        assert!(
            (tx + 123.4).abs() < 0.2 && (ty - 2.0).abs() < 0.2,
            "{tx} {ty}"
        );
        assert!((40..=42).contains(&n));
        assert!(robust_translation(&shifts[40..], 1.5, 10).is_none());
        assert!(robust_translation(&[], 1.5, 1).is_none());
    }
}
