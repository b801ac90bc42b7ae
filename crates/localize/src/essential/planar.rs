//! The flat-world model (Valgren and Lilienthal 2008, cited in Section 2.3):
//! on a flat floor the robot turns about the vertical axis and moves in the
//! floor plane.
//!
//! With `R = Rz(theta)` and `t = (tx, ty, 0)`, `E = [t]x R` has only four
//! non-zero entries:
//!
//! ```text
//!     [ 0  0  a ]      a = ty,  b = -tx,
//! E = [ 0  0  b ]      c = tx sin(theta) - ty cos(theta),
//!     [ c  d  0 ]      d = tx cos(theta) + ty sin(theta),
//! ```
//!
//! so `f2^T E f1 = a f2x f1z + b f2y f1z + c f2z f1x + d f2z f1y = 0` is linear
//! in `(a, b, c, d)`, and `a^2 + b^2 = c^2 + d^2` (two degrees of freedom: the
//! turn and the direction of travel). Writing `u = tx + i ty`, the last row is
//! `d + i c = conj(u) e^{i theta}`, which gives `theta` back.
//!
//! A bearing on the horizon (`z = 0`) in both panoramas gives the equation
//! `0 = 0`: under planar motion such a point lies in the plane of both centres
//! and tells nothing. Features above or below the horizon carry the geometry.

use nalgebra::{Matrix4, Rotation3, Unit, Vector3, Vector4};

use super::decompose::best_by_cheirality;
use super::{Correspondence, RelativePose, DEFAULT_MIN_PARALLAX};
use crate::ransac::Estimator;

/// Eigenvalue ratio under which a direction counts as a null direction.
const DEGENERACY: f64 = 1e-10;

/// The row of the linear planar equation for one correspondence.
fn row(c: &Correspondence) -> Vector4<f64> {
    let (f1, f2) = (c.first, c.second);
    Vector4::new(f2.x * f1.z, f2.y * f1.z, f2.z * f1.x, f2.z * f1.y)
}

/// `M^T M` for the planar equations of `data`, its eigenvalues in ascending
/// order with their eigenvectors; `None` for non-finite input.
fn normal_eigen(data: &[Correspondence]) -> Option<([f64; 4], [Vector4<f64>; 4])> {
    let mut mtm = Matrix4::zeros();
    for c in data {
        let r = row(c);
        mtm += r * r.transpose();
    }
    if !mtm.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = nalgebra::SymmetricEigen::try_new(mtm, f64::EPSILON, 500)?;
    let mut order = [0, 1, 2, 3];
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    Some((
        order.map(|k| eig.eigenvalues[k]),
        order.map(|k| eig.eigenvectors.column(k).into_owned()),
    ))
}

/// The two poses (`t` and `-t`) of a planar essential vector `(a, b, c, d)`
/// that satisfies `a^2 + b^2 = c^2 + d^2` up to rounding; `None` if it is
/// (close to) zero in either half.
fn poses_of(v: &Vector4<f64>) -> Option<[RelativePose; 2]> {
    let (a, b, c, d) = (v[0], v[1], v[2], v[3]);
    let (tx, ty) = (-b, a);
    let n = tx.hypot(ty);
    if !(n > 1e-9 && c.hypot(d) > 1e-9) {
        return None;
    }
    // e^{i theta} = (d + i c) u / |u|^2.
    let theta = (d * ty + c * tx).atan2(d * tx - c * ty);
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), theta);
    let t = Unit::new_unchecked(Vector3::new(tx / n, ty / n, 0.0));
    Some([
        RelativePose::new(rotation, t),
        RelativePose::new(rotation, -t),
    ])
}

/// The pose of planar motion that the correspondences see in front, from the
/// essential vector `v`.
fn pose_of(v: &Vector4<f64>, data: &[Correspondence], min_parallax: f64) -> Option<RelativePose> {
    best_by_cheirality(poses_of(v)?, data, min_parallax)
}

/// The linear flat-world solver: the least-squares `(a, b, c, d)` of three or
/// more correspondences, with both halves scaled to unit length to meet the
/// constraint `a^2 + b^2 = c^2 + d^2`, decomposed with the cheirality check.
/// `None` for fewer than three points, a degenerate set (for instance every
/// bearing on the horizon), or a solution behind the panoramas.
pub fn planar_linear(data: &[Correspondence], min_parallax: f64) -> Option<RelativePose> {
    if data.len() < 3 {
        return None;
    }
    let (values, vectors) = normal_eigen(data)?;
    if values[3] <= 0.0 || values[1] <= DEGENERACY * values[3] {
        return None;
    }
    let v = vectors[0];
    let (ab, cd) = (v[0].hypot(v[1]), v[2].hypot(v[3]));
    if !(ab > 1e-9 && cd > 1e-9) {
        return None;
    }
    let balanced = Vector4::new(v[0] / ab, v[1] / ab, v[2] / cd, v[3] / cd);
    pose_of(&balanced, data, min_parallax)
}

/// The minimal flat-world solver: two correspondences leave a two-dimensional
/// null space `x = cos(s) n1 + sin(s) n2`; the constraint
/// `x^T diag(1, 1, -1, -1) x = 0` becomes `A cos 2s + B sin 2s = -C`, with zero
/// or two solutions for `s` (up to the sign of `x`). Every solution is decomposed
/// with the cheirality check on the two points; the result has 0 to 2 poses.
pub fn planar_two_point(data: &[Correspondence], min_parallax: f64) -> Vec<RelativePose> {
    if data.len() != 2 {
        return Vec::new();
    }
    let Some((values, vectors)) = normal_eigen(data) else {
        return Vec::new();
    };
    if values[3] <= 0.0 || values[2] <= DEGENERACY * values[3] {
        return Vec::new();
    }
    let (n1, n2) = (vectors[0], vectors[1]);
    let q =
        |x: &Vector4<f64>, y: &Vector4<f64>| x[0] * y[0] + x[1] * y[1] - x[2] * y[2] - x[3] * y[3];
    let (q11, q12, q22) = (q(&n1, &n1), q(&n1, &n2), q(&n2, &n2));
    let (a, b, c) = (0.5 * (q11 - q22), q12, 0.5 * (q11 + q22));
    let r = a.hypot(b);
    if r <= 1e-12 || c.abs() > r {
        return Vec::new();
    }
    let phi = b.atan2(a);
    let delta = (-c / r).acos();
    [phi + delta, phi - delta]
        .into_iter()
        .filter_map(|two_s| {
            let s = 0.5 * two_s;
            pose_of(&(n1 * s.cos() + n2 * s.sin()), data, min_parallax)
        })
        .collect()
}

/// The minimal two-point flat-world estimator for [`crate::ransac`]; its refit
/// on all inliers uses the linear solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarTwoPoint {
    /// Smallest parallax at which a depth's sign counts (radians).
    pub min_parallax: f64,
}

/// The linear flat-world estimator for [`crate::ransac`], sampling three
/// correspondences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarLinear {
    /// Smallest parallax at which a depth's sign counts (radians).
    pub min_parallax: f64,
}

impl Default for PlanarTwoPoint {
    fn default() -> Self {
        Self {
            min_parallax: DEFAULT_MIN_PARALLAX,
        }
    }
}

impl Default for PlanarLinear {
    fn default() -> Self {
        Self {
            min_parallax: DEFAULT_MIN_PARALLAX,
        }
    }
}

impl Estimator for PlanarTwoPoint {
    type Datum = Correspondence;
    type Model = RelativePose;
    const MIN_SAMPLES: usize = 2;

    fn estimate(&self, sample: &[Correspondence]) -> Vec<RelativePose> {
        planar_two_point(sample, self.min_parallax)
    }

    fn refit(&self, inliers: &[Correspondence]) -> Vec<RelativePose> {
        planar_linear(inliers, self.min_parallax)
            .into_iter()
            .collect()
    }

    fn residual(&self, model: &RelativePose, datum: &Correspondence) -> f64 {
        model.angular_error(datum, self.min_parallax)
    }
}

impl Estimator for PlanarLinear {
    type Datum = Correspondence;
    type Model = RelativePose;
    const MIN_SAMPLES: usize = 3;

    fn estimate(&self, sample: &[Correspondence]) -> Vec<RelativePose> {
        planar_linear(sample, self.min_parallax)
            .into_iter()
            .collect()
    }

    fn residual(&self, model: &RelativePose, datum: &Correspondence) -> f64 {
        model.angular_error(datum, self.min_parallax)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::essential::rotation_error;
    use crate::essential::test_scene::{observe, pose, sphere_points};
    use cataglyph_core::angle::angular_difference;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn both_solvers_recover_planar_motion(heading in -3.1f64..3.1, az in -3.1f64..3.1, dist in 0.2f64..2.0) {
            let centre = Vector3::new(az.cos(), az.sin(), 0.0) * dist;
            let truth = pose(Rotation3::from_axis_angle(&Vector3::z_axis(), heading), &centre);
            let data = observe(&truth, &centre, &sphere_points(30));
            let lin = planar_linear(&data, DEFAULT_MIN_PARALLAX).unwrap();
            prop_assert!(rotation_error(lin.rotation(), truth.rotation()) < 1e-8);
            prop_assert!(angular_difference(lin.heading(), heading) < 1e-8);
            prop_assert!(angular_difference(lin.direction_azimuth(), az) < 1e-8);
            // Any two points above or below the horizon.
            let two = planar_two_point(&[data[3], data[17]], DEFAULT_MIN_PARALLAX);
            prop_assert!(!two.is_empty() && two.len() <= 2);
            prop_assert!(two.iter().any(|p| rotation_error(p.rotation(), truth.rotation()) < 1e-7
                && (p.translation().into_inner() - truth.translation().into_inner()).norm() < 1e-7));
        }
    }

    #[test]
    fn horizon_points_are_degenerate() {
        let centre = Vector3::new(1.0, 0.5, 0.0);
        let truth = pose(Rotation3::from_axis_angle(&Vector3::z_axis(), 0.4), &centre);
        let flat: Vec<_> = (0..6)
            .map(|i| Vector3::new((i as f64).cos() * 4.0, (i as f64).sin() * 4.0, 0.0))
            .collect();
        let data = observe(&truth, &centre, &flat);
        assert!(planar_linear(&data, DEFAULT_MIN_PARALLAX).is_none());
        assert!(planar_two_point(&data[..2], DEFAULT_MIN_PARALLAX).is_empty());
        assert!(planar_two_point(&[data[0]; 2], DEFAULT_MIN_PARALLAX).is_empty());
        assert!(planar_two_point(&data[..1], DEFAULT_MIN_PARALLAX).is_empty());
        assert!(planar_linear(&data[..2], DEFAULT_MIN_PARALLAX).is_none());
    }
}
