//! Nonlinear refinement of a relative pose on its inliers: an improvement
//! beside the paper's linear refit, switched on with
//! [`crate::RecognizerConfig::refine`] and measured against it in the
//! synthetic accuracy tests.
//!
//! The eight-point refit minimises an algebraic error, which weighs the
//! correspondences unevenly. Levenberg-Marquardt here minimises the sum of
//! squared signed sines of the two epipolar angles of each inlier (the angle
//! of `f2` to the epipolar plane of `f1`, and of `f1` to that of `f2`) over the
//! pose's own degrees of freedom: five for general motion (a rotation
//! increment and two tangent directions of `t`), two for planar motion (the
//! turn about z and the azimuth of `t` in the floor plane).

use nalgebra::{DMatrix, DVector, Rotation3, Unit, Vector3};

use super::{Correspondence, RelativePose};

/// Which motion the pose is refined under.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Any rotation and translation direction (5 degrees of freedom).
    General,
    /// Rotation about z, translation in the x-y plane (2 degrees of freedom).
    Planar,
}

/// The pose moved by `delta` in its tangent space.
fn step(pose: &RelativePose, delta: &[f64], motion: Motion) -> RelativePose {
    let t = pose.translation().into_inner();
    match motion {
        Motion::General => {
            let rotation =
                Rotation3::new(Vector3::new(delta[0], delta[1], delta[2])) * pose.rotation();
            let a = t
                .cross(&if t.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                })
                .normalize();
            let b = t.cross(&a);
            let moved = Unit::new_normalize(t + a * delta[3] + b * delta[4]);
            RelativePose::new(rotation, moved)
        }
        Motion::Planar => {
            let rotation =
                Rotation3::from_axis_angle(&Vector3::z_axis(), delta[0]) * pose.rotation();
            let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), delta[1]);
            RelativePose::new(
                rotation,
                Unit::new_normalize(turn * Vector3::new(t.x, t.y, 0.0)),
            )
        }
    }
}

/// The two signed epipolar sines of every correspondence.
fn residuals(pose: &RelativePose, data: &[Correspondence]) -> DVector<f64> {
    let e = pose.essential();
    DVector::from_iterator(
        2 * data.len(),
        data.iter().flat_map(|c| {
            let n2 = e * c.first;
            let n1 = e.tr_mul(&c.second);
            let a = c.second.dot(&n2);
            [a / n2.norm().max(1e-12), a / n1.norm().max(1e-12)]
        }),
    )
}

/// The pose refined on `data` (its inliers) by Levenberg-Marquardt, at most
/// `iterations` steps; the input pose when there is nothing to refine on or
/// no step lowers the cost.
pub fn refine(
    pose: &RelativePose,
    data: &[Correspondence],
    motion: Motion,
    iterations: usize,
) -> RelativePose {
    let dof = match motion {
        Motion::General => 5,
        Motion::Planar => 2,
    };
    if data.len() < dof {
        return *pose;
    }
    let mut pose = *pose;
    let mut r = residuals(&pose, data);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        // Central differences: the residuals are smooth away from epipoles.
        let h = 1e-7;
        let mut j = DMatrix::zeros(r.len(), dof);
        for k in 0..dof {
            let mut d = vec![0.0; dof];
            d[k] = h;
            let plus = residuals(&step(&pose, &d, motion), data);
            d[k] = -h;
            let minus = residuals(&step(&pose, &d, motion), data);
            j.set_column(k, &((plus - minus) / (2.0 * h)));
        }
        let jtj = j.tr_mul(&j);
        let jtr = j.tr_mul(&r);
        let mut improved = false;
        while lambda < 1e8 {
            let mut a = jtj.clone();
            for k in 0..dof {
                a[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
            }
            let Some(delta) = a.cholesky().map(|c| c.solve(&(-&jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = step(&pose, delta.as_slice(), motion);
            let rc = residuals(&candidate, data);
            let c = rc.norm_squared();
            if c.is_finite() && c < cost {
                (pose, r, cost) = (candidate, rc, c);
                lambda = (lambda * 0.1).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    pose
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::essential::rotation_error;
    use crate::essential::test_scene::{observe, pose, sphere_points};

    #[test]
    fn a_perturbed_pose_returns_to_the_truth() {
        for motion in [Motion::General, Motion::Planar] {
            let centre = Vector3::new(0.8, -0.4, if motion == Motion::Planar { 0.0 } else { 0.3 });
            let turn = match motion {
                Motion::General => Rotation3::from_euler_angles(0.1, -0.05, 1.2),
                Motion::Planar => Rotation3::from_axis_angle(&Vector3::z_axis(), 1.2),
            };
            let truth = pose(turn, &centre);
            let data = observe(&truth, &centre, &sphere_points(60));
            let off = step(
                &truth,
                &[0.02, -0.03, 0.01, 0.05, -0.04][..if motion == Motion::Planar { 2 } else { 5 }],
                motion,
            );
            assert!(rotation_error(off.rotation(), truth.rotation()) > 0.01);
            let back = refine(&off, &data, motion, 20);
            assert!(
                rotation_error(back.rotation(), truth.rotation()) < 1e-7,
                "{motion:?}"
            );
            assert!(
                (back.translation().into_inner() - truth.translation().into_inner()).norm() < 1e-6
            );
        }
    }

    #[test]
    fn too_few_points_leave_the_pose() {
        let truth = RelativePose::planar(0.3, &Vector3::x()).unwrap();
        assert_eq!(refine(&truth, &[], Motion::General, 5), truth);
    }
}
