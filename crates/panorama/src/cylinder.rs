//! Warping onto the cylinder by the pinhole camera's projection (Eq. 1 of the
//! paper, [`Pinhole::to_cylinder`]): `theta = atan(x / f)`, `v = y / sqrt(x^2
//! + f^2)`, with (x, y) relative to the principal point and f in pixels. A
//! camera turning about its optical centre moves the projected image by a
//! pure translation on the cylinder, which is what makes registration a
//! translation (t_x, t_y). The stitcher needs square pixels (one f):
//! [`check_size`] checks it with the image size, and what follows it reads
//! the focal length as `fx`.

use cataglyph_core::Pinhole;
use rayon::prelude::*;

use crate::{Gray, PanoramaError, Result};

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

/// Warps `img`, seen by `cam`, onto the cylinder of radius `cam.fx` with
/// `scale` columns per radian (normally `width / 2 pi` of the panorama, which
/// is the focal length rounded to whole columns per turn).
pub fn warp(img: &Gray, cam: &Pinhole, scale: f64) -> Result<Warped> {
    check_size(img, cam)?;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(PanoramaError::Scale(scale));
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
            (cam.cx + cam.fx * theta.tan(), 1.0 / theta.cos())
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
        focal: cam.fx,
    })
}

/// One clear error when the camera is not one with square pixels, or an
/// image is not its size.
pub fn check_size(img: &Gray, cam: &Pinhole) -> Result<()> {
    cam.validate()?;
    cam.focal()?;
    if (img.width(), img.height()) != (cam.width, cam.height) {
        return Err(PanoramaError::ImageSize {
            width: img.width(),
            height: img.height(),
            camera_width: cam.width,
            camera_height: cam.height,
        });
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
        let x = cam.cx + cam.fx * ((f64::from(u) - w.u0) / w.scale).tan();
        for r in [0u32, 10, 47] {
            let expect = img.sample(x, f64::from(r)).unwrap();
            assert!((f32::from(w.image.get(u, r).unwrap()) - expect).abs() <= 0.5);
        }
        // The corners of the cylinder image lie outside the camera's view.
        assert_eq!(w.mask.get(0, 0), Some(0));
        assert_eq!(w.mask.get(u, 0), Some(255));
        let other = Gray::filled(10, 10, 0).unwrap();
        assert!(warp(&other, &cam, 40.0).is_err());
        let tall = Pinhole { fy: 44.0, ..cam };
        assert!(matches!(
            warp(&img, &tall, 40.0),
            Err(PanoramaError::Camera(_))
        ));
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
