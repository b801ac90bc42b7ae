//! The two-view model without translation: the second panorama taken at the
//! place of the first, turned. The essential matrix `[t]x R` vanishes there and
//! the eight-point system loses rank (every `t` fits), so the solvers above
//! rightly refuse such samples; a robot standing at a map place is exactly
//! this case. This model finds the rotation alone: a minimal sample of two
//! bearings, a least-squares fit (Kabsch, by SVD) of any number, and the
//! angle between `R f1` and `f2` as the residual.

use nalgebra::{Matrix3, Rotation3};

use super::Correspondence;
use crate::ransac::Estimator;

/// The rotation that best maps the first bearings onto the second in the least
/// squares sense; `None` when the bearings do not fix it (fewer than two
/// independent directions).
pub fn fit_rotation(data: &[Correspondence]) -> Option<Rotation3<f64>> {
    let h: Matrix3<f64> = data.iter().map(|c| c.second * c.first.transpose()).sum();
    let svd = h.try_svd(true, true, 1e-12, 100)?;
    // Two independent directions give two non-zero singular values.
    let s = svd.singular_values;
    let largest = s.max();
    let mut sorted = [s[0], s[1], s[2]];
    sorted.sort_by(|a, b| b.total_cmp(a));
    if largest.is_nan() || largest <= 0.0 || sorted[1] < 1e-9 * largest {
        return None;
    }
    let (u, v_t) = (svd.u?, svd.v_t?);
    let d = (u * v_t).determinant().signum();
    let r = u * Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, d)) * v_t;
    r.iter()
        .all(|x| x.is_finite())
        .then(|| Rotation3::from_matrix_unchecked(r))
}

/// The rotation-only estimator for [`crate::ransac`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RotationOnly;

impl Estimator for RotationOnly {
    type Datum = Correspondence;
    type Model = Rotation3<f64>;
    const MIN_SAMPLES: usize = 2;

    fn estimate(&self, sample: &[Correspondence]) -> Vec<Rotation3<f64>> {
        fit_rotation(sample).into_iter().collect()
    }

    fn residual(&self, model: &Rotation3<f64>, datum: &Correspondence) -> f64 {
        (model * datum.first).angle(&datum.second)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::essential::test_scene::sphere_points;
    use crate::ransac::{ransac, RansacConfig};
    use nalgebra::Vector3;
    use proptest::prelude::*;

    fn turned(r: &Rotation3<f64>, n: usize) -> Vec<Correspondence> {
        sphere_points(n)
            .iter()
            .filter_map(|p| Correspondence::from_vectors(p, &(r * p)))
            .collect()
    }

    proptest! {
        #[test]
        fn two_bearings_give_the_rotation(ax in -1.0f64..1.0, ay in -1.0f64..1.0, az in -3.0f64..3.0) {
            let r = Rotation3::from_scaled_axis(Vector3::new(ax, ay, az));
            let data = turned(&r, 2);
            let found = fit_rotation(&data).unwrap();
            // (`angle_to` takes an acos that rounding pushes past 1.)
            prop_assert!((found.matrix() - r.matrix()).norm() < 1e-9, "{found:?} {r:?}");
        }
    }

    #[test]
    fn parallel_bearings_give_nothing() {
        let c = Correspondence::from_vectors(&Vector3::x(), &Vector3::y()).unwrap();
        assert!(fit_rotation(&[c, c]).is_none());
        assert!(fit_rotation(&[]).is_none());
    }

    #[test]
    fn ransac_finds_the_turn_among_outliers() {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7);
        let mut data = turned(&r, 100);
        // Every third pair shuffled: outliers.
        let n = data.len();
        for i in (0..n).step_by(3) {
            data[i].second = data[(i + 7) % n].second;
        }
        let c = ransac(&RotationOnly, &data, &RansacConfig::default()).unwrap();
        assert!((c.model.matrix() - r.matrix()).norm() < 1e-9);
        assert!(c.inliers.len() >= 2 * n / 3 - 1);
    }
}
