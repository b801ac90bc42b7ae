use opencv::core::{self, Mat};
use opencv::prelude::*;

use crate::FeatureError;

/// An 8-bit grey image held as an OpenCV matrix.
#[derive(Debug)]
pub struct GrayImage {
    pub(crate) mat: Mat,
}

impl GrayImage {
    /// Reads an image file as grey levels; a missing, unreadable or empty image
    /// is an error naming the file.
    pub fn load(path: &std::path::Path) -> Result<Self, FeatureError> {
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
        Ok(Self { mat })
    }

    /// Wraps row-major grey pixels (copied).
    pub fn from_raw(width: u32, height: u32, pixels: &[u8]) -> Result<Self, FeatureError> {
        if width == 0 || height == 0 || pixels.len() != width as usize * height as usize {
            return Err(FeatureError::BadImage(format!(
                "{} pixels do not make a {width} x {height} image",
                pixels.len()
            )));
        }
        let view = Mat::new_rows_cols_with_data(height as i32, width as i32, pixels)?;
        Ok(Self {
            mat: view.try_clone()?,
        })
    }

    /// The pixels, row-major (copied).
    pub fn to_raw(&self) -> Result<Vec<u8>, FeatureError> {
        let mat = if self.mat.is_continuous() {
            self.mat.clone()
        } else {
            self.mat.try_clone()?
        };
        Ok(mat.data_bytes()?.to_vec())
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.mat.cols() as u32
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.mat.rows() as u32
    }

    /// The image with `pad` columns of its other end added on each side: what a
    /// detector must see around the 360 degree seam of a panorama.
    pub(crate) fn padded_circularly(&self, pad: i32) -> Result<Mat, FeatureError> {
        let mut out = Mat::default();
        core::copy_make_border(
            &self.mat,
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_bytes_and_pads_circularly() {
        let px: Vec<u8> = (0..12).collect();
        let img = GrayImage::from_raw(4, 3, &px).unwrap();
        assert_eq!((img.width(), img.height()), (4, 3));
        let p = img.padded_circularly(2).unwrap();
        assert_eq!((p.cols(), p.rows()), (8, 3));
        let row: Vec<u8> = (0..8).map(|x| *p.at_2d::<u8>(1, x).unwrap()).collect();
        assert_eq!(row, vec![6, 7, 4, 5, 6, 7, 4, 5]);
        assert_eq!(img.to_raw().unwrap(), px);
        assert!(GrayImage::from_raw(4, 3, &px[..11]).is_err());
        assert!(GrayImage::from_raw(0, 3, &[]).is_err());
    }

    #[test]
    fn unreadable_files_are_named() {
        let e = GrayImage::load(std::path::Path::new("no/such/image.png"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no/such/image.png") && e.contains("no such file"),
            "{e}"
        );
        let junk = std::env::temp_dir().join(format!("cataglyph-junk-{}.png", std::process::id()));
        std::fs::write(&junk, b"not a png at all").unwrap();
        let e = GrayImage::load(&junk).unwrap_err().to_string();
        assert!(e.contains("cannot read"), "{e}");
        std::fs::remove_file(junk).unwrap();
    }
}
