//! The pinhole camera and its cylindrical projection (Eq. 1 of the paper):
//! `theta = atan(x / f)`, `v = y / sqrt(x^2 + f^2)`, with (x, y) relative to the
//! principal point and f in pixels. A camera turning about its optical centre
//! moves the projected image by a pure translation on the cylinder, which is
//! what makes registration a translation (t_x, t_y).

use rayon::prelude::*;

use crate::{Gray, PanoramaError, Result};

/// A pinhole camera with square pixels: focal length and principal point in
/// pixels, x to the right and y down as in a photograph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length, pixels.
    pub focal: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Pinhole {
    /// A camera with the principal point at the image centre.
    pub fn new(width: u32, height: u32, focal: f64) -> Result<Self> {
        let c = |n: u32| (f64::from(n) - 1.0) / 2.0;
        Self::with_principal_point(width, height, focal, c(width), c(height))
    }

    /// A camera with its principal point at (cx, cy).
    pub fn with_principal_point(
        width: u32,
        height: u32,
        focal: f64,
        cx: f64,
        cy: f64,
    ) -> Result<Self> {
        if !(focal.is_finite() && focal > 0.0) {
            return Err(PanoramaError::BadInput(format!(
                "the focal length must be a positive number of pixels, got {focal}"
            )));
        }
        if width == 0 || height == 0 || !cx.is_finite() || !cy.is_finite() {
            return Err(PanoramaError::BadInput(format!(
                "a {width} x {height} camera with principal point ({cx}, {cy}) is not a camera"
            )));
        }
        Ok(Self {
            focal,
            cx,
            cy,
            width,
            height,
        })
    }

    /// Eq. 1: the cylinder coordinates (theta radians to the right, v down,
    /// unit radius) of pixel (x, y).
    pub fn to_cylinder(&self, x: f64, y: f64) -> (f64, f64) {
        let (x, y) = (x - self.cx, y - self.cy);
        ((x / self.focal).atan(), y / x.hypot(self.focal))
    }

    /// The inverse of Eq. 1: the pixel that projects to (theta, v); `None` for
    /// |theta| >= 90 degrees, which the camera cannot see.
    pub fn from_cylinder(&self, theta: f64, v: f64) -> Option<(f64, f64)> {
        if theta.is_nan() || theta.abs() >= std::f64::consts::FRAC_PI_2 {
            return None;
        }
        let x = self.focal * theta.tan();
        Some((self.cx + x, self.cy + v * x.hypot(self.focal)))
    }

    /// The range of theta the image's columns cover (edges of the outer pixels).
    pub fn theta_range(&self) -> (f64, f64) {
        let t = |x: f64| ((x - self.cx) / self.focal).atan();
        (t(-0.5), t(f64::from(self.width) - 0.5))
    }
}

/// An image projected onto the cylinder: column u is at
/// `theta = (u - u0) / scale`, row r at `v = (r - r0) / focal`; `mask` is 255
/// where the camera saw something.
#[derive(Debug, Clone)]
pub struct Warped {
    /// The projected grey levels.
    pub image: Gray,
    /// 255 where a source pixel lies behind, 0 outside the camera's view.
    pub mask: Gray,
    /// Column of theta = 0.
    pub u0: f64,
    /// Row of v = 0.
    pub r0: f64,
    /// Columns per radian of theta.
    pub scale: f64,
    /// Rows per unit of v (the cylinder radius, the focal length).
    pub focal: f64,
}

/// Warps `img`, seen by `cam`, onto the cylinder of radius `cam.focal` with
/// `scale` columns per radian (normally `width / 2 pi` of the panorama, which
/// is the focal length rounded to whole columns per turn).
pub fn warp(img: &Gray, cam: &Pinhole, scale: f64) -> Result<Warped> {
    check_size(img, cam)?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(PanoramaError::BadInput(format!(
            "the cylinder's scale must be positive, got {scale}"
        )));
    }
    let (t0, t1) = cam.theta_range();
    let width = ((t1 - t0) * scale).ceil().max(1.0) as u32;
    let height = cam.height;
    let u0 = -t0 * scale - 0.5;
    let r0 = cam.cy;
    // Separable inverse of Eq. 1: per column the source x and 1 / cos(theta)
    // (y - cy = (r - r0) / cos(theta)).
    let cols: Vec<(f64, f64)> = (0..width)
        .map(|u| {
            let theta = (f64::from(u) - u0) / scale;
            (cam.cx + cam.focal * theta.tan(), 1.0 / theta.cos())
        })
        .collect();
    let mut pixels = vec![0u8; width as usize * height as usize];
    let mut mask = vec![0u8; pixels.len()];
    pixels
        .par_chunks_mut(width as usize)
        .zip(mask.par_chunks_mut(width as usize))
        .enumerate()
        .for_each(|(r, (row, mrow))| {
            let dv = r as f64 - r0;
            for (u, &(x, inv_cos)) in cols.iter().enumerate() {
                if let Some(g) = img.sample(x, cam.cy + dv * inv_cos) {
                    row[u] = g.round() as u8;
                    mrow[u] = 255;
                }
            }
        });
    Ok(Warped {
        image: Gray::new(width, height, pixels)?,
        mask: Gray::new(width, height, mask)?,
        u0,
        r0,
        scale,
        focal: cam.focal,
    })
}

/// One clear error when an image is not the camera's size.
pub fn check_size(img: &Gray, cam: &Pinhole) -> Result<()> {
    if (img.width(), img.height()) != (cam.width, cam.height) {
        return Err(PanoramaError::BadInput(format!(
            "the images differ in size: {} x {} where the camera is {} x {}",
            img.width(),
            img.height(),
            cam.width,
            cam.height
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn eq1_at_known_points() {
        let cam = Pinhole::with_principal_point(640, 480, 500.0, 320.0, 200.0).unwrap();
        let (t, v) = cam.to_cylinder(820.0, 200.0);
        assert!((t - std::f64::consts::FRAC_PI_4).abs() < 1e-12 && v.abs() < 1e-12);
        let (t, v) = cam.to_cylinder(320.0, 700.0);
        assert!(t.abs() < 1e-12 && (v - 1.0).abs() < 1e-12);
        assert!(cam.from_cylinder(1.6, 0.0).is_none());
        assert!(Pinhole::new(10, 10, 0.0).is_err());
        assert!(Pinhole::new(10, 10, f64::NAN).is_err());
        assert!(Pinhole::new(10, 10, -3.0).is_err());
    }

    #[test]
    fn warp_keeps_the_centre_column_and_masks_the_corners() {
        let data: Vec<u8> = (0..64 * 48).map(|i| (i % 251) as u8).collect();
        let img = Gray::new(64, 48, data).unwrap();
        let cam = Pinhole::new(64, 48, 40.0).unwrap();
        let w = warp(&img, &cam, 40.0).unwrap();
        assert!(w.image.width() < 64, "a cylinder compresses the edges");
        // theta = 0 is the principal point's column: the same pixels there.
        let u = w.u0.round() as u32;
        let x = cam.cx + cam.focal * ((f64::from(u) - w.u0) / w.scale).tan();
        for r in [0u32, 10, 47] {
            let expect = img.sample(x, f64::from(r)).unwrap();
            assert!((f32::from(w.image.get(u, r).unwrap()) - expect).abs() <= 0.5);
        }
        // The corners of the cylinder image lie outside the camera's view.
        assert_eq!(w.mask.get(0, 0), Some(0));
        assert_eq!(w.mask.get(u, 0), Some(255));
        let other = Gray::filled(10, 10, 0).unwrap();
        assert!(warp(&other, &cam, 40.0).is_err());
    }

    proptest! {
        #[test]
        fn cylinder_round_trip(x in -2000.0f64..2000.0, y in -2000.0f64..2000.0,
                               f in 50.0f64..3000.0, cx in 0.0f64..800.0, cy in 0.0f64..600.0) {
            let cam = Pinhole::with_principal_point(800, 600, f, cx, cy).unwrap();
            let (t, v) = cam.to_cylinder(x, y);
            let (x2, y2) = cam.from_cylinder(t, v).unwrap();
            prop_assert!((x - x2).abs() < 1e-6 * (1.0 + x.abs()));
            prop_assert!((y - y2).abs() < 1e-6 * (1.0 + y.abs()));
        }

        #[test]
        fn inverse_round_trip(t in -1.5f64..1.5, v in -3.0f64..3.0, f in 50.0f64..3000.0) {
            let cam = Pinhole::new(640, 480, f).unwrap();
            let (x, y) = cam.from_cylinder(t, v).unwrap();
            let (t2, v2) = cam.to_cylinder(x, y);
            prop_assert!((t - t2).abs() < 1e-9 && (v - v2).abs() < 1e-9);
        }
    }
}
