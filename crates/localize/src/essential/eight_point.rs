//! The eight-point algorithm on unit bearings, the paper's estimator (Section
//! 2.3, after Longuet-Higgins and Hartley).
//!
//! Each correspondence gives one linear equation in the nine entries of `E`:
//! `f2^T E f1 = 0`, i.e. `kron(f2, f1) . vec(E) = 0` with `E` read row by row.
//! The least-squares solution over eight or more equations is the eigenvector of
//! `A^T A` of the smallest eigenvalue; it is then projected onto the essential
//! matrices (two equal singular values, one zero).
//!
//! On normalisation: Hartley's normalised eight-point algorithm translates and
//! scales pixel coordinates so that every equation row has about the same size
//! and the three homogeneous coordinates are comparable. Unit bearings already
//! are that normal form: every row `kron(f2, f1)` has norm `|f2| |f1| = 1`, and
//! the three coordinates of a bearing are of one magnitude. A centroid shift
//! would be wrong here (it is an affine map of an image plane, meaningless for
//! rays behind the camera), so the bearings enter as they are.

use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen};

use super::decompose::decompose;
use super::{Correspondence, RelativePose, DEFAULT_MIN_PARALLAX};
use crate::ransac::Estimator;

/// Eigenvalue ratio under which a second null direction of `A^T A` is taken to
/// exist: the sample does not fix `E` (for instance a pure rotation, repeated
/// points, or all points and both centres on one plane through the baseline).
const DEGENERACY: f64 = 1e-10;

/// The least-squares essential matrix of eight or more correspondences,
/// projected onto the essential matrices (`U diag(1, 1, 0) V^T`, unit Frobenius
/// norm up to a factor `sqrt 2`). `None` for fewer than eight, a degenerate set,
/// or non-finite input.
pub fn eight_point(data: &[Correspondence]) -> Option<Matrix3<f64>> {
    project(&least_squares(data)?)
}

/// The equation row `kron(f2, f1)` of a correspondence (`E` read row by row).
fn row(c: &Correspondence) -> [f64; 9] {
    let (a, b) = (c.first, c.second);
    [
        b.x * a.x,
        b.x * a.y,
        b.x * a.z,
        b.y * a.x,
        b.y * a.y,
        b.y * a.z,
        b.z * a.x,
        b.z * a.y,
        b.z * a.z,
    ]
}

/// Pivot ratio under which a minimal sample counts as degenerate (rank below
/// eight, as for a pure rotation or a planar scene).
const PIVOT_DEGENERACY: f64 = 1e-9;

/// `E` of exactly eight correspondences: the null vector of their 8 x 9
/// system by Gaussian elimination with full pivoting. For eight equations the
/// null vector is exact, so this equals the least-squares solution at a
/// fraction of the cost of an eigen decomposition; it runs once per RANSAC
/// sample. `None` for a rank below eight or non-finite input.
fn minimal(sample: &[Correspondence; 8]) -> Option<Matrix3<f64>> {
    let mut a: [[f64; 9]; 8] = std::array::from_fn(|i| row(&sample[i]));
    let mut cols: [usize; 9] = std::array::from_fn(|j| j);
    let mut first = 0.0;
    for k in 0..8 {
        let (mut pi, mut pj, mut pv) = (k, k, -1.0);
        for (i, r) in a.iter().enumerate().skip(k) {
            for (j, v) in r.iter().enumerate().skip(k) {
                if v.abs() > pv {
                    (pi, pj, pv) = (i, j, v.abs());
                }
            }
        }
        if k == 0 {
            first = pv;
        }
        // Also false for NaN: non-finite input is degenerate.
        if !(pv > PIVOT_DEGENERACY * first && first.is_finite()) {
            return None;
        }
        a.swap(k, pi);
        for r in a.iter_mut() {
            r.swap(k, pj);
        }
        cols.swap(k, pj);
        let pivot_row = a[k];
        for r in a.iter_mut().skip(k + 1) {
            let f = r[k] / pivot_row[k];
            for j in k..9 {
                r[j] -= f * pivot_row[j];
            }
        }
    }
    // The free unknown (last after pivoting) is 1; back-substitute the rest.
    let mut x = [0.0; 9];
    x[8] = 1.0;
    for k in (0..8).rev() {
        let s: f64 = (k + 1..9).map(|j| a[k][j] * x[j]).sum();
        x[k] = -s / a[k][k];
    }
    let mut e = [0.0; 9];
    for (k, &c) in cols.iter().enumerate() {
        e[c] = x[k];
    }
    Some(Matrix3::from_row_slice(&e))
}

/// The least-squares `E` before the projection (the decomposition projects
/// implicitly: it reads only the SVD's `U` and `V`).
fn least_squares(data: &[Correspondence]) -> Option<Matrix3<f64>> {
    if data.len() < 8 {
        return None;
    }
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for c in data {
        let row = SVector::<f64, 9>::from(row(c));
        ata.syger(1.0, &row, &row, 1.0);
    }
    if !ata.iter().all(|v| v.is_finite()) {
        return None;
    }
    // `syger` fills the lower triangle only; the eigen solver reads that one.
    let eig = SymmetricEigen::try_new(ata, f64::EPSILON, 500)?;
    let mut order: [usize; 9] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let largest = eig.eigenvalues[order[8]];
    // `largest` is finite here (finite input), so `<= 0.0` also covers zero data.
    if largest <= 0.0 || eig.eigenvalues[order[1]] <= DEGENERACY * largest {
        return None;
    }
    let v = eig.eigenvectors.column(order[0]);
    Some(Matrix3::from_row_slice(v.as_slice()))
}

/// The nearest essential matrix (in the Frobenius norm, up to scale): the two
/// largest singular values set equal, the smallest set to zero.
pub fn project(e: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = e.try_svd(true, true, f64::EPSILON, 200)?;
    let (u, v_t) = (svd.u?, svd.v_t?);
    (svd.singular_values[0] > 0.0)
        .then(|| u * Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 0.0)) * v_t)
}

/// The eight-point estimator for [`crate::ransac`]: a sample of eight
/// correspondences gives at most one pose (the decomposition of its essential
/// matrix that the sample sees in front); a refit uses every inlier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EightPoint {
    /// Smallest parallax at which a depth's sign counts (radians).
    pub min_parallax: f64,
}

impl Default for EightPoint {
    fn default() -> Self {
        Self {
            min_parallax: DEFAULT_MIN_PARALLAX,
        }
    }
}

impl Estimator for EightPoint {
    type Datum = Correspondence;
    type Model = RelativePose;
    const MIN_SAMPLES: usize = 8;

    fn estimate(&self, sample: &[Correspondence]) -> Vec<RelativePose> {
        let e = match <&[Correspondence; 8]>::try_from(sample) {
            Ok(eight) => minimal(eight),
            Err(_) => least_squares(sample),
        };
        e.and_then(|e| decompose(&e, sample, self.min_parallax))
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
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn exact_data_gives_the_exact_matrix() {
        let centre = Vector3::new(0.4, -0.7, 0.2);
        let truth = pose(Rotation3::from_euler_angles(0.1, -0.2, 2.5), &centre);
        let data = observe(&truth, &centre, &sphere_points(30));
        let e = eight_point(&data[..8]).unwrap();
        let t = truth.essential();
        // Same matrix up to scale and sign.
        let (en, tn) = (e / e.norm(), t / t.norm());
        assert!((en - tn).norm().min((en + tn).norm()) < 1e-8);
        for c in &data {
            assert!(c.second.dot(&(e * c.first)).abs() < 1e-9);
        }
        let est = EightPoint::default().estimate(&data[..8]);
        assert_eq!(est.len(), 1);
        assert!(rotation_error(est[0].rotation(), truth.rotation()) < 1e-8);
    }

    #[test]
    fn degenerate_samples_give_no_model() {
        let rotation = Rotation3::from_euler_angles(0.0, 0.0, 0.7);
        let points = sphere_points(30);
        // Pure rotation: every E = [t]x R fits, the translation is undefined.
        let turned: Vec<_> = points
            .iter()
            .map(|x| Correspondence::from_vectors(x, &(rotation * x)).unwrap())
            .collect();
        assert!(eight_point(&turned[..8]).is_none());
        assert!(EightPoint::default().estimate(&turned[..8]).is_empty());
        // Eight points on one plane (a wall) fit a family of matrices.
        let centre = Vector3::new(0.5, 0.2, 0.0);
        let moved = pose(rotation, &centre);
        let wall: Vec<_> = (0..8)
            .map(|i| Vector3::new(4.0, i as f64 * 0.7 - 2.0, (i * i % 5) as f64 - 2.0))
            .collect();
        assert!(eight_point(&observe(&moved, &centre, &wall)).is_none());
        // The same correspondence eight times.
        assert!(eight_point(&[turned[3]; 8]).is_none());
        // Too few.
        assert!(eight_point(&turned[..7]).is_none());
        let bad = Correspondence {
            first: Vector3::new(f64::NAN, 0.0, 1.0),
            second: Vector3::x(),
        };
        assert!(eight_point(&[bad; 8]).is_none());
    }

    #[test]
    fn elimination_and_least_squares_agree_on_eight_points() {
        let centre = Vector3::new(-0.3, 0.9, 0.4);
        let truth = pose(Rotation3::from_euler_angles(-0.4, 0.2, -2.0), &centre);
        let data = observe(&truth, &centre, &sphere_points(24));
        for chunk in data.chunks_exact(8) {
            let eight: &[Correspondence; 8] = chunk.try_into().unwrap();
            let (a, b) = (minimal(eight).unwrap(), least_squares(chunk).unwrap());
            let (a, b) = (a / a.norm(), b / b.norm());
            assert!((a - b).norm().min((a + b).norm()) < 1e-9);
        }
        let rotation = Rotation3::from_euler_angles(0.0, 0.0, 0.7);
        let turned: Vec<_> = sphere_points(8)
            .iter()
            .map(|x| Correspondence::from_vectors(x, &(rotation * x)).unwrap())
            .collect();
        assert!(minimal(turned[..8].try_into().unwrap()).is_none());
    }

    #[test]
    fn projection_gives_two_equal_singular_values() {
        let m = Matrix3::new(1.0, 2.0, 0.5, -0.3, 0.8, 1.1, 0.2, -0.9, 0.4);
        let p = project(&m).unwrap();
        let s = p.svd(false, false).singular_values;
        assert!((s[0] - 1.0).abs() < 1e-12 && (s[1] - 1.0).abs() < 1e-12 && s[2].abs() < 1e-12);
    }
}
