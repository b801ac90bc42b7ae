//! Detector repeatability by the protocol of Mikolajczyk et al. (2005), "A
//! comparison of affine region detectors": each region is an ellipse; a region of
//! the first image is mapped into the second through the local affine
//! approximation of the ground-truth homography; two regions correspond when
//! their overlap error `1 - intersection / union` is below 40 % after both are
//! scaled so that the mapped region has a radius of 30 pixels. Only regions whose
//! centres fall inside both images count; repeatability is the number of
//! one-to-one correspondences over the smaller region count.

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::Region;

/// The overlap error below which two regions correspond.
pub const MAX_OVERLAP_ERROR: f64 = 0.4;
/// The radius both ellipses are scaled to before the overlap is measured.
pub const NORMALISED_RADIUS: f64 = 30.0;

/// An ellipse `(p - c)^T m (p - c) <= 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Centre.
    pub c: Vector2<f64>,
    /// Shape matrix (symmetric positive definite).
    pub m: Matrix2<f64>,
}

impl Ellipse {
    /// The ellipse of a region (its second moments: `m = M^-1 / 4`).
    pub fn of(r: &Region) -> Option<Self> {
        let [xx, xy, yy] = r.moments;
        let cov = Matrix2::new(xx, xy, xy, yy);
        Some(Self {
            c: Vector2::new(r.x, r.y),
            m: cov.try_inverse()? / 4.0,
        })
    }

    /// sqrt(a b) of the semi-axes: the radius of the circle of the same area.
    pub fn radius(&self) -> f64 {
        (1.0 / self.m.determinant().sqrt()).sqrt()
    }

    /// Mapped through `h` (a homography), by its affine approximation at the centre.
    pub fn mapped(&self, h: &Matrix3<f64>) -> Option<Self> {
        let p = h * Vector3::new(self.c.x, self.c.y, 1.0);
        if p.z.abs() < 1e-12 {
            return None;
        }
        let c = Vector2::new(p.x / p.z, p.y / p.z);
        // Jacobian of the projective map at the centre.
        let w = p.z;
        let a = Matrix2::new(
            (h[(0, 0)] - c.x * h[(2, 0)]) / w,
            (h[(0, 1)] - c.x * h[(2, 1)]) / w,
            (h[(1, 0)] - c.y * h[(2, 0)]) / w,
            (h[(1, 1)] - c.y * h[(2, 1)]) / w,
        );
        let ai = a.try_inverse()?;
        Some(Self {
            c,
            m: ai.transpose() * self.m * ai,
        })
    }

    fn contains(&self, p: &Vector2<f64>) -> bool {
        let d = p - self.c;
        (d.transpose() * self.m * d)[(0, 0)] <= 1.0
    }

    /// Half extents of the bounding box.
    fn half_extent(&self) -> Vector2<f64> {
        let inv = self.m.try_inverse().unwrap_or_else(Matrix2::zeros);
        Vector2::new(inv[(0, 0)].max(0.0).sqrt(), inv[(1, 1)].max(0.0).sqrt())
    }
}

/// `1 - |a n b| / |a u b|` after scaling both so that `a` has radius 30, measured
/// on a grid of unit cells (an area error of about 1 % at that radius).
pub fn overlap_error(a: &Ellipse, b: &Ellipse) -> f64 {
    let s = NORMALISED_RADIUS / a.radius();
    let scale = |e: &Ellipse| Ellipse {
        c: e.c * s,
        m: e.m / (s * s),
    };
    let (a, b) = (scale(a), scale(b));
    let (ea, eb) = (a.half_extent(), b.half_extent());
    let lo = (a.c - ea).inf(&(b.c - eb));
    let hi = (a.c + ea).sup(&(b.c + eb));
    // Disjoint boxes: no overlap at all.
    if (a.c - b.c)
        .abs()
        .iter()
        .zip((ea + eb).iter())
        .any(|(d, e)| d > e)
    {
        return 1.0;
    }
    let step = 1.0;
    let (mut inter, mut union) = (0usize, 0usize);
    let mut y = lo.y + step / 2.0;
    while y < hi.y {
        let mut x = lo.x + step / 2.0;
        while x < hi.x {
            let p = Vector2::new(x, y);
            let (ia, ib) = (a.contains(&p), b.contains(&p));
            inter += usize::from(ia && ib);
            union += usize::from(ia || ib);
            x += step;
        }
        y += step;
    }
    if union == 0 {
        1.0
    } else {
        1.0 - inter as f64 / union as f64
    }
}

/// The result of a repeatability measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repeatability {
    /// Regions of the first image in the common part.
    pub n_a: usize,
    /// Regions of the second image in the common part.
    pub n_b: usize,
    /// One-to-one correspondences with overlap error below 40 %.
    pub correspondences: usize,
    /// `correspondences / min(n_a, n_b)`.
    pub repeatability: f64,
}

/// Repeatability of regions `a` (image of size `size_a`) against regions `b`
/// (size `size_b`) under the homography `h` from the first image to the second.
pub fn repeatability(
    a: &[Region],
    size_a: (u32, u32),
    b: &[Region],
    size_b: (u32, u32),
    h: &Matrix3<f64>,
) -> Option<Repeatability> {
    let hi = h.try_inverse()?;
    let inside = |c: &Vector2<f64>, (w, hh): (u32, u32)| {
        c.x >= 0.0 && c.y >= 0.0 && c.x <= f64::from(w) - 1.0 && c.y <= f64::from(hh) - 1.0
    };
    // Regions of a, mapped into b, whose centres land inside b.
    let ma: Vec<Ellipse> = a
        .iter()
        .filter_map(Ellipse::of)
        .filter_map(|e| e.mapped(h))
        .filter(|e| inside(&e.c, size_b))
        .collect();
    // Regions of b whose centres map back inside a.
    let eb: Vec<Ellipse> = b
        .iter()
        .filter_map(Ellipse::of)
        .filter(|e| e.mapped(&hi).is_some_and(|back| inside(&back.c, size_a)))
        .collect();
    let (n_a, n_b) = (ma.len(), eb.len());
    let mut pairs = Vec::new();
    let radii: Vec<f64> = eb.iter().map(Ellipse::radius).collect();
    for (i, ea) in ma.iter().enumerate() {
        let ra = ea.radius();
        for (j, e) in eb.iter().enumerate() {
            // An overlap error below 40 % needs areas within a factor 0.6 of each
            // other (radii within 0.77) and centres closer than the larger
            // radius: cheap tests before the costly one.
            let rb = radii[j];
            if rb < 0.77 * ra || ra < 0.77 * rb || (e.c - ea.c).norm() > ra.max(rb) {
                continue;
            }
            let err = overlap_error(ea, e);
            if err < MAX_OVERLAP_ERROR {
                pairs.push((err, i, j));
            }
        }
    }
    // Greedy one-to-one, best overlap first.
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut used_a, mut used_b) = (vec![false; n_a], vec![false; n_b]);
    let mut correspondences = 0;
    for (_, i, j) in pairs {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            correspondences += 1;
        }
    }
    let n = n_a.min(n_b);
    Some(Repeatability {
        n_a,
        n_b,
        correspondences,
        repeatability: if n == 0 {
            0.0
        } else {
            correspondences as f64 / n as f64
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(x: f64, y: f64, r: f64) -> Ellipse {
        Ellipse {
            c: Vector2::new(x, y),
            m: Matrix2::identity() / (r * r),
        }
    }

    #[test]
    fn overlap_of_circles_by_hand() {
        assert!(overlap_error(&circle(0.0, 0.0, 5.0), &circle(0.0, 0.0, 5.0)) < 0.01);
        // concentric radii 30 and 15 (after scaling): 1 - 1/4
        let e = overlap_error(&circle(0.0, 0.0, 10.0), &circle(0.0, 0.0, 5.0));
        assert!((e - 0.75).abs() < 0.01, "{e}");
        assert_eq!(
            overlap_error(&circle(0.0, 0.0, 1.0), &circle(10.0, 0.0, 1.0)),
            1.0
        );
    }

    #[test]
    fn ellipse_maps_with_the_homography() {
        // a pure scaling by 2 doubles the radius and the centre
        let h = Matrix3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1.0);
        let e = circle(3.0, 4.0, 5.0).mapped(&h).unwrap();
        assert!((e.radius() - 10.0).abs() < 1e-9 && (e.c - Vector2::new(6.0, 8.0)).norm() < 1e-12);
        let r = Region {
            x: 1.0,
            y: 2.0,
            area: 0.0,
            moments: [4.0, 0.0, 4.0],
            size: 0.0,
            angle: None,
            response: 0.0,
        };
        // second moment 4 on each axis: a disc of radius 4
        assert!((Ellipse::of(&r).unwrap().radius() - 4.0).abs() < 1e-12);
    }
}
