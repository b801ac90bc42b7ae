//! Rotation and translation direction from an essential matrix, with the
//! cheirality check done on bearings.
//!
//! An essential matrix gives four poses (two rotations, two signs of the
//! translation). The right one is the one under which the matched rays meet in
//! front of both panoramas: a positive depth along each bearing, not a positive
//! z, since a panorama sees all around.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::{Correspondence, RelativePose};

/// Where the two rays of a correspondence meet under a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cheirality {
    /// At positive depth along both bearings.
    Front,
    /// At negative depth along at least one bearing.
    Behind,
    /// The rays are too close to parallel to tell (a distant point).
    Unresolved,
}

/// Which side of the two panoramas the rays of `c` meet on under `pose`.
///
/// With `a = R f1` and `b = f2`, both in the second frame, the point is
/// `X2 = l1 a + t = l2 b`; crossing with `b` and `a` gives the depths
/// `l1 = (b x t).(a x b) / |a x b|^2` and `l2 = (a x t).(a x b) / |a x b|^2`.
/// Their signs are trusted only when the parallax `|a x b|` exceeds
/// `sin(min_parallax)`.
pub fn cheirality(pose: &RelativePose, c: &Correspondence, min_parallax: f64) -> Cheirality {
    let a = pose.rotation() * c.first;
    let b = c.second;
    let t = pose.translation().into_inner();
    let axb = a.cross(&b);
    if axb.norm() <= min_parallax.sin() {
        return Cheirality::Unresolved;
    }
    let l1 = b.cross(&t).dot(&axb);
    let l2 = a.cross(&t).dot(&axb);
    if l1 > 0.0 && l2 > 0.0 {
        Cheirality::Front
    } else {
        Cheirality::Behind
    }
}

/// How many correspondences meet in front minus how many meet behind under a
/// pose: the score the cheirality check maximises.
pub(crate) fn cheirality_score(
    pose: &RelativePose,
    data: &[Correspondence],
    min_parallax: f64,
) -> i64 {
    data.iter()
        .map(|c| match cheirality(pose, c, min_parallax) {
            Cheirality::Front => 1,
            Cheirality::Behind => -1,
            Cheirality::Unresolved => 0,
        })
        .sum()
}

/// The candidate among `poses` that most correspondences see in front; `None`
/// when no candidate has more points in front than behind.
pub(crate) fn best_by_cheirality(
    poses: impl IntoIterator<Item = RelativePose>,
    data: &[Correspondence],
    min_parallax: f64,
) -> Option<RelativePose> {
    poses
        .into_iter()
        .map(|p| (cheirality_score(&p, data, min_parallax), p))
        .filter(|(score, _)| *score > 0)
        .max_by_key(|(score, _)| *score)
        .map(|(_, p)| p)
}

/// The four poses of an essential matrix (Hartley and Zisserman, Result 9.19):
/// with `E = U diag(s1, s2, s3) V^T` (singular values in descending order),
/// `R = U W V^T` or `U W^T V^T` and `t = +-u3`. A matrix that is not exactly
/// essential is treated as its nearest essential matrix. `None` for a zero or
/// non-finite matrix, or where the SVD does not converge.
pub fn pose_candidates(e: &Matrix3<f64>) -> Option<[RelativePose; 4]> {
    if !e.iter().all(|v| v.is_finite()) {
        return None;
    }
    // `try_svd` sorts the singular values in descending order, so the null
    // direction of E is the third column of U and third row of V^T.
    let svd = e.try_svd(true, true, f64::EPSILON, 200)?;
    if svd.singular_values[0] <= 0.0 {
        return None;
    }
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    // A rotation needs det +1: flipping the null column of U or row of V^T
    // only changes the sign of the (zero) third singular value's term.
    if u.determinant() < 0.0 {
        u.column_mut(2).neg_mut();
    }
    if v_t.determinant() < 0.0 {
        v_t.row_mut(2).neg_mut();
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let r1 = Rotation3::from_matrix_unchecked(u * w * v_t);
    let r2 = Rotation3::from_matrix_unchecked(u * w.transpose() * v_t);
    let t = Unit::try_new(Vector3::from(u.column(2)), 1e-12)?;
    let pose = RelativePose::new;
    Some([pose(r1, t), pose(r1, -t), pose(r2, t), pose(r2, -t)])
}

/// The pose of an essential matrix that the correspondences `data` see in
/// front (see [`cheirality`]); `None` when no candidate has more of them in
/// front than behind, or `E` has no decomposition.
pub fn decompose(
    e: &Matrix3<f64>,
    data: &[Correspondence],
    min_parallax: f64,
) -> Option<RelativePose> {
    best_by_cheirality(pose_candidates(e)?, data, min_parallax)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::essential::rotation_error;
    use crate::essential::test_scene::{observe, pose, sphere_points};
    use crate::essential::DEFAULT_MIN_PARALLAX;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn recovers_the_true_pose(roll in -0.5f64..0.5, pitch in -0.5f64..0.5, yaw in -3.1f64..3.1,
                                  cx in -1.0f64..1.0, cy in -1.0f64..1.0, cz in -1.0f64..1.0) {
            let centre = Vector3::new(cx, cy, cz);
            prop_assume!(centre.norm() > 0.1);
            let truth = pose(Rotation3::from_euler_angles(roll, pitch, yaw), &centre);
            let data = observe(&truth, &centre, &sphere_points(40));
            let e = truth.essential() * -3.0; // any scale and sign
            let got = decompose(&e, &data, DEFAULT_MIN_PARALLAX).unwrap();
            prop_assert!(rotation_error(got.rotation(), truth.rotation()) < 1e-7);
            prop_assert!((got.translation().into_inner() - truth.translation().into_inner()).norm() < 1e-7);
        }
    }

    #[test]
    fn zero_and_non_finite_matrices_give_nothing() {
        assert!(pose_candidates(&Matrix3::zeros()).is_none());
        let mut e = Matrix3::identity();
        e[(1, 2)] = f64::NAN;
        assert!(pose_candidates(&e).is_none());
    }

    #[test]
    fn cheirality_of_a_point_ahead_and_behind() {
        let pose = RelativePose::planar(0.0, &Vector3::y()).unwrap();
        let x1 = Vector3::new(2.0, 0.0, 0.0);
        let x2 = pose.rotation() * (x1 - Vector3::y());
        let c = Correspondence::from_vectors(&x1, &x2).unwrap();
        assert_eq!(
            cheirality(&pose, &c, DEFAULT_MIN_PARALLAX),
            Cheirality::Front
        );
        let flipped = Correspondence {
            first: -c.first,
            second: -c.second,
        };
        assert_eq!(
            cheirality(&pose, &flipped, DEFAULT_MIN_PARALLAX),
            Cheirality::Behind
        );
        let far = Correspondence::from_vectors(&Vector3::x(), &Vector3::x()).unwrap();
        assert_eq!(
            cheirality(&pose, &far, DEFAULT_MIN_PARALLAX),
            Cheirality::Unresolved
        );
    }
}
