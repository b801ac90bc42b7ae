//! Grey images and OpenCV: the core's [`Gray`] read from files (what OpenCV
//! decodes, with an error naming the file), and seen by the detectors as a
//! matrix.

use cataglyph_core::Gray;
use opencv::core::{self, Mat};
use opencv::prelude::*;

use crate::FeatureError;

/// Reads an image file as grey levels; a missing, unreadable or empty image
/// is an error naming the file.
pub fn load_gray(path: &std::path::Path) -> Result<Gray, FeatureError> {
    let unreadable = |detail: String| FeatureError::Unreadable {
        path: path.display().to_string(),
        detail,
    };
    if !path.is_file() {
        return Err(unreadable(": no such file".into()));
    }
    let mat = opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_GRAYSCALE)
        .map_err(|e| unreadable(format!(": {}", e.message)))?;
    if mat.empty() {
        return Err(unreadable(": not an image OpenCV can decode".into()));
    }
    let mat = if mat.is_continuous() {
        mat
    } else {
        mat.try_clone()?
    };
    Ok(Gray::new(
        mat.cols() as u32,
        mat.rows() as u32,
        mat.data_bytes()?.to_vec(),
    )?)
}

/// The image as an OpenCV matrix (a copy: OpenCV's matrices own their rows).
pub fn gray_to_mat(img: &Gray) -> Result<Mat, FeatureError> {
    let view = Mat::new_rows_cols_with_data(img.height() as i32, img.width() as i32, img.pixels())?;
    Ok(view.try_clone()?)
}

/// The image with `pad` columns of its other end added on each side: what a
/// detector must see around the 360 degree seam of a panorama.
pub(crate) fn padded_circularly(img: &Gray, pad: i32) -> Result<Mat, FeatureError> {
    let mut out = Mat::default();
    core::copy_make_border(
        &gray_to_mat(img)?,
        &mut out,
        0,
        0,
        pad,
        pad,
        core::BORDER_WRAP,
        core::Scalar::default(),
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pads_circularly() {
        let px: Vec<u8> = (0..12).collect();
        let img = Gray::new(4, 3, px.clone()).unwrap();
        let p = padded_circularly(&img, 2).unwrap();
        assert_eq!((p.cols(), p.rows()), (8, 3));
        let row: Vec<u8> = (0..8).map(|x| *p.at_2d::<u8>(1, x).unwrap()).collect();
        assert_eq!(row, vec![6, 7, 4, 5, 6, 7, 4, 5]);
        assert_eq!(gray_to_mat(&img).unwrap().data_bytes().unwrap(), &px[..]);
    }

    #[test]
    fn unreadable_files_are_named() {
        let e = load_gray(std::path::Path::new("no/such/image.png"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no/such/image.png") && e.contains("no such file"),
            "{e}"
        );
        let junk = std::env::temp_dir().join(format!("cataglyph-junk-{}.png", std::process::id()));
        std::fs::write(&junk, b"not a png at all").unwrap();
        let e = load_gray(&junk).unwrap_err().to_string();
        assert!(e.contains("cannot read"), "{e}");
        std::fs::remove_file(junk).unwrap();
    }
}
