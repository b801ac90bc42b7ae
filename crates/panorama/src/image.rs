//! A plain 8-bit grey image: what the warps and the blending read and write.
//! OpenCV decodes and encodes files and runs the detectors; the per-pixel work
//! of this crate is separable and simpler in plain memory.

use opencv::core::{Mat, Vector};
use opencv::prelude::*;

use crate::{PanoramaError, Result};

/// An 8-bit grey image, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Gray {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Gray {
    /// Wraps row-major grey pixels; the length must be `width * height`.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        if width == 0 || height == 0 || data.len() != width as usize * height as usize {
            return Err(PanoramaError::BadInput(format!(
                "{} pixels do not make a {width} x {height} image",
                data.len()
            )));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// An image of one grey level.
    pub fn filled(width: u32, height: u32, value: u8) -> Result<Self> {
        Self::new(width, height, vec![value; width as usize * height as usize])
    }

    /// From interleaved pixels of 1 (grey), 3 (BGR) or 4 (BGRA) channels, as a
    /// camera delivers them (for instance the robot's sweep frames).
    pub fn from_interleaved(width: u32, height: u32, channels: u8, data: &[u8]) -> Result<Self> {
        let c = usize::from(channels);
        if !matches!(channels, 1 | 3 | 4) || data.len() != width as usize * height as usize * c {
            return Err(PanoramaError::BadInput(format!(
                "{} bytes are not a {width} x {height} image of {channels} channels",
                data.len()
            )));
        }
        if c == 1 {
            return Self::new(width, height, data.to_vec());
        }
        // ITU-R BT.601 luma, the weights OpenCV's BGR2GRAY uses.
        let grey = data
            .chunks_exact(c)
            .map(|p| {
                let v = 0.114 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.299 * f64::from(p[2]);
                v.round().clamp(0.0, 255.0) as u8
            })
            .collect();
        Self::new(width, height, grey)
    }

    /// Reads an image file as grey levels (through the features crate's reader,
    /// so that both crates accept and refuse the same files).
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let img = cataglyph_features::GrayImage::load(path)?;
        Self::new(img.width(), img.height(), img.to_raw()?)
    }

    pub(crate) fn to_mat(&self) -> Result<Mat> {
        let view = Mat::new_rows_cols_with_data(self.height as i32, self.width as i32, &self.data)?;
        Ok(view.try_clone()?)
    }

    /// The image as PNG bytes.
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        let mut buf = Vector::<u8>::new();
        opencv::imgcodecs::imencode(".png", &self.to_mat()?, &mut buf, &Vector::new())?;
        Ok(buf.to_vec())
    }

    /// Writes the image as PNG through a temporary name and a rename.
    pub fn save_png(&self, path: &std::path::Path) -> Result<()> {
        crate::write_atomically(path, &self.encode_png()?)
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row by row.
    pub fn pixels(&self) -> &[u8] {
        &self.data
    }

    /// The grey level at integer coordinates, if inside.
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// Bilinear interpolation at (x, y), pixel centres at integers; `None`
    /// outside `[-0.5, width - 0.5] x [-0.5, height - 0.5]` (edge pixels are
    /// extended by half a pixel).
    pub fn sample(&self, x: f64, y: f64) -> Option<f32> {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        if !(x >= -0.5 && x <= w - 0.5 && y >= -0.5 && y <= h - 0.5) {
            return None;
        }
        let x = x.clamp(0.0, w - 1.0);
        let y = y.clamp(0.0, h - 1.0);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let x1 = (x0 + 1).min(self.width as usize - 1);
        let y1 = (y0 + 1).min(self.height as usize - 1);
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let w_ = self.width as usize;
        let p = |xx: usize, yy: usize| f32::from(self.data[yy * w_ + xx]);
        let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
        let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }

    /// The image scaled down by an integer factor (area average), for the
    /// pictures in the docs.
    pub fn downscaled(&self, factor: u32) -> Result<Self> {
        let f = factor.max(1);
        let (w, h) = ((self.width / f).max(1), (self.height / f).max(1));
        let mut out = Vec::with_capacity(w as usize * h as usize);
        for y in 0..h {
            for x in 0..w {
                let mut sum = 0u32;
                let mut n = 0u32;
                for yy in y * f..((y + 1) * f).min(self.height) {
                    for xx in x * f..((x + 1) * f).min(self.width) {
                        sum += u32::from(self.data[(yy * self.width + xx) as usize]);
                        n += 1;
                    }
                }
                out.push((sum / n.max(1)) as u8);
            }
        }
        Self::new(w, h, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_wrong_sizes_and_samples_bilinearly() {
        assert!(Gray::new(3, 2, vec![0; 5]).is_err());
        assert!(Gray::from_interleaved(2, 2, 2, &[0; 8]).is_err());
        let g = Gray::new(2, 1, vec![0, 100]).unwrap();
        assert_eq!(g.sample(0.5, 0.0), Some(50.0));
        assert_eq!(g.sample(-0.5, 0.0), Some(0.0));
        assert_eq!(g.sample(1.6, 0.0), None);
        let bgr = Gray::from_interleaved(1, 1, 3, &[255, 0, 0]).unwrap();
        assert_eq!(bgr.pixels(), &[29]);
    }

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
