//! The pinhole camera: the one model of the renderer's perspective views, the
//! simulated pan-tilt camera and the stitcher (Eq. 1 of the paper projects it
//! onto the cylinder).
//!
//! Pixel coordinates follow OpenCV: the centre of pixel (column i, row j) is at
//! (i, j); x to the right, y down.

use serde::{Deserialize, Serialize};

/// A camera that is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A focal length that is not a positive number of pixels.
    #[error("the focal length must be a positive number of pixels, got {0}")]
    Focal(f64),
    /// No pixels, or a principal point that is not a number.
    #[error("a {width} x {height} camera with principal point ({cx}, {cy}) is not a camera")]
    Image {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Principal point, column.
        cx: f64,
        /// Principal point, row.
        cy: f64,
    },
    /// Pixels that are not square, where one focal length is needed.
    #[error(
        "the camera's pixels are not square (fx {fx}, fy {fy}): the cylindrical projection needs one focal length"
    )]
    NotSquare {
        /// Focal length along x, pixels.
        fx: f64,
        /// Focal length along y, pixels.
        fy: f64,
    },
}

/// A pinhole camera: focal lengths and principal point in pixels, and the
/// image size. The optical axis looks along +z of the camera frame, x to the
/// image's right, y down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pinhole {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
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
    /// Square pixels of focal length `focal`, the principal point at the
    /// image centre.
    pub fn new(width: u32, height: u32, focal: f64) -> Result<Self, CameraError> {
        let c = |n: u32| (f64::from(n) - 1.0) / 2.0;
        Self::with_principal_point(width, height, focal, c(width), c(height))
    }

    /// Square pixels of focal length `focal`, the principal point at (cx, cy).
    pub fn with_principal_point(
        width: u32,
        height: u32,
        focal: f64,
        cx: f64,
        cy: f64,
    ) -> Result<Self, CameraError> {
        let cam = Self {
            fx: focal,
            fy: focal,
            cx,
            cy,
            width,
            height,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// Square pixels, the principal point at the centre, `hfov` radians across
    /// the image's width. Not checked: [`Pinhole::validate`] says whether the
    /// field of view made a camera.
    pub fn from_hfov(width: u32, height: u32, hfov: f64) -> Self {
        let f = f64::from(width) / 2.0 / (hfov / 2.0).tan();
        Self {
            fx: f,
            fy: f,
            cx: (f64::from(width) - 1.0) / 2.0,
            cy: (f64::from(height) - 1.0) / 2.0,
            width,
            height,
        }
    }

    /// Positive finite focal lengths, a finite principal point, pixels.
    pub fn validate(&self) -> Result<(), CameraError> {
        for f in [self.fx, self.fy] {
            if !(f.is_finite() && f > 0.0) {
                return Err(CameraError::Focal(f));
            }
        }
        if self.width == 0 || self.height == 0 || !self.cx.is_finite() || !self.cy.is_finite() {
            return Err(CameraError::Image {
                width: self.width,
                height: self.height,
                cx: self.cx,
                cy: self.cy,
            });
        }
        Ok(())
    }

    /// The one focal length of square pixels (what the cylindrical projection
    /// uses); an error when `fx` and `fy` differ.
    pub fn focal(&self) -> Result<f64, CameraError> {
        if self.fx == self.fy {
            Ok(self.fx)
        } else {
            Err(CameraError::NotSquare {
                fx: self.fx,
                fy: self.fy,
            })
        }
    }

    /// The 3 x 3 camera matrix, row-major.
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Eq. 1: the cylinder coordinates (theta radians to the right, v down,
    /// unit radius) of pixel (x, y). With square pixels, `theta = atan(x / f)`
    /// and `v = y / sqrt(x^2 + f^2)` for (x, y) relative to the principal
    /// point; other pixels are first made square by scaling the rows.
    pub fn to_cylinder(&self, x: f64, y: f64) -> (f64, f64) {
        let (x, y) = (x - self.cx, (y - self.cy) * (self.fx / self.fy));
        ((x / self.fx).atan(), y / x.hypot(self.fx))
    }

    /// The inverse of Eq. 1: the pixel that projects to (theta, v); `None` for
    /// |theta| >= 90 degrees, which the camera cannot see.
    pub fn from_cylinder(&self, theta: f64, v: f64) -> Option<(f64, f64)> {
        if theta.is_nan() || theta.abs() >= std::f64::consts::FRAC_PI_2 {
            return None;
        }
        let x = self.fx * theta.tan();
        Some((
            self.cx + x,
            self.cy + v * x.hypot(self.fx) * (self.fy / self.fx),
        ))
    }

    /// The range of theta the image's columns cover (edges of the outer pixels).
    pub fn theta_range(&self) -> (f64, f64) {
        let t = |x: f64| ((x - self.cx) / self.fx).atan();
        (t(-0.5), t(f64::from(self.width) - 0.5))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn bad_cameras_are_errors() {
        assert_eq!(Pinhole::new(640, 480, 0.0), Err(CameraError::Focal(0.0)));
        assert!(Pinhole::new(640, 480, f64::NAN).is_err());
        assert!(matches!(
            Pinhole::new(0, 480, 500.0),
            Err(CameraError::Image { width: 0, .. })
        ));
        assert!(Pinhole::with_principal_point(640, 480, 500.0, f64::INFINITY, 0.0).is_err());
        assert!(Pinhole::from_hfov(640, 480, 0.0).validate().is_err());
        let k = Pinhole::from_hfov(640, 480, 60f64.to_radians());
        assert!(k.validate().is_ok());
        assert_eq!(k.focal(), Ok(k.fx));
        let tall = Pinhole {
            fy: k.fx * 1.1,
            ..k
        };
        assert!(tall.focal().unwrap_err().to_string().contains("not square"));
        assert_eq!(k.matrix()[0], [k.fx, 0.0, k.cx]);
    }

    proptest! {
        #[test]
        fn the_cylinder_projection_inverts(
            x in -0.5f64..639.5, y in -0.5f64..479.5,
            f in 200.0f64..2000.0, aspect in 0.8f64..1.25,
        ) {
            let cam = Pinhole { fy: f * aspect, ..Pinhole::new(640, 480, f).unwrap() };
            let (t, v) = cam.to_cylinder(x, y);
            let (bx, by) = cam.from_cylinder(t, v).unwrap();
            prop_assert!((bx - x).abs() < 1e-6 && (by - y).abs() < 1e-6);
        }
    }
}
