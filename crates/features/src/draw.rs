//! Drawing regions on their image, to look at what a detector found.

use opencv::core::{Mat, Point, Scalar, Size};
use opencv::imgproc;

use crate::repeatability::Ellipse;
use cataglyph_core::Gray;

use crate::image::gray_to_mat;
use crate::{FeatureError, Region};

/// Writes `img` in colour with each region's ellipse drawn (MSER in green, a
/// region with an orientation, DoG, in orange with its direction) to `path`
/// (the format follows the extension).
pub fn draw_regions(
    img: &Gray,
    regions: &[Region],
    path: &std::path::Path,
) -> Result<(), FeatureError> {
    let mut colour = Mat::default();
    imgproc::cvt_color_def(&gray_to_mat(img)?, &mut colour, imgproc::COLOR_GRAY2BGR)?;
    for r in regions {
        let Some(e) = Ellipse::of(r) else { continue };
        // Semi-axes and orientation from the shape matrix's eigen decomposition.
        let eig = e.m.symmetric_eigen();
        let (a, b) = (
            1.0 / eig.eigenvalues[0].sqrt(),
            1.0 / eig.eigenvalues[1].sqrt(),
        );
        let v = eig.eigenvectors.column(0);
        let angle = v[1].atan2(v[0]).to_degrees();
        let centre = Point::new(r.x.round() as i32, r.y.round() as i32);
        let axes = Size::new(a.round().max(1.0) as i32, b.round().max(1.0) as i32);
        let c = if r.angle.is_some() {
            Scalar::new(0.0, 140.0, 255.0, 0.0)
        } else {
            Scalar::new(60.0, 220.0, 60.0, 0.0)
        };
        imgproc::ellipse(
            &mut colour,
            centre,
            axes,
            angle,
            0.0,
            360.0,
            c,
            1,
            imgproc::LINE_AA,
            0,
        )?;
        if let Some(o) = r.angle {
            // OpenCV's keypoint angles are clockwise in image coordinates.
            let (s, cs) = o.to_radians().sin_cos();
            let tip = Point::new(
                (r.x + cs * r.size / 2.0).round() as i32,
                (r.y + s * r.size / 2.0).round() as i32,
            );
            imgproc::line(&mut colour, centre, tip, c, 1, imgproc::LINE_AA, 0)?;
        }
    }
    let unwritable = |detail: String| FeatureError::Unwritable {
        path: path.display().to_string(),
        detail,
    };
    let written =
        opencv::imgcodecs::imwrite_def(path, &colour).map_err(|e| unwritable(e.message))?;
    if !written {
        return Err(unwritable("could not be written".into()));
    }
    Ok(())
}
