//! Files of grey images: the core's [`Gray`] read and written through OpenCV,
//! so that this crate and the features crate accept and refuse the same files.

use cataglyph_core::Gray;
use opencv::core::Vector;
use opencv::prelude::*;

use crate::Result;

/// Reading and writing a [`Gray`] image (PNG out, what OpenCV decodes in).
pub trait GrayFiles: Sized {
    /// Reads an image file as grey levels (through the features crate's
    /// reader).
    fn load(path: &std::path::Path) -> Result<Self>;
    /// The image as PNG bytes.
    fn encode_png(&self) -> Result<Vec<u8>>;
    /// Writes the image as PNG through a temporary name and a rename.
    fn save_png(&self, path: &std::path::Path) -> Result<()>;
}

impl GrayFiles for Gray {
    fn load(path: &std::path::Path) -> Result<Self> {
        Ok(cataglyph_features::load_gray(path)?)
    }

    fn encode_png(&self) -> Result<Vec<u8>> {
        let mut buf = Vector::<u8>::new();
        opencv::imgcodecs::imencode(
            ".png",
            &cataglyph_features::gray_to_mat(self)?,
            &mut buf,
            &Vector::new(),
        )?;
        Ok(buf.to_vec())
    }

    fn save_png(&self, path: &std::path::Path) -> Result<()> {
        crate::write_atomically(path, &self.encode_png()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip() {
        let g = Gray::new(3, 2, vec![1, 2, 3, 4, 5, 250]).unwrap();
        let dir = std::env::temp_dir().join(format!("pano-img-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("g.png");
        g.save_png(&p).unwrap();
        assert_eq!(Gray::load(&p).unwrap(), g);
        assert!(Gray::load(&dir.join("missing.png")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
