//! The grey image: 8-bit pixels row by row in plain memory, what the
//! warps, the blending and the cameras of the project hand each other, and
//! the one conversion of colour frames to grey.

/// Pixels that do not make the image they claim to.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    /// A pixel count that is not `width * height`, or no pixels.
    #[error("{pixels} pixels do not make a {width} x {height} image")]
    Size {
        /// Pixels given.
        pixels: usize,
        /// Width claimed.
        width: u32,
        /// Height claimed.
        height: u32,
    },
    /// Interleaved bytes that are not `width * height * channels`, or a
    /// channel count other than 1, 3 or 4.
    #[error("{bytes} bytes are not a {width} x {height} image of {channels} channels")]
    Channels {
        /// Bytes given.
        bytes: usize,
        /// Width claimed.
        width: u32,
        /// Height claimed.
        height: u32,
        /// Channels claimed.
        channels: u8,
    },
}

/// An 8-bit grey image, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Gray {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

/// The grey level of a blue, green, red pixel: ITU-R BT.601 luma, the
/// weights of OpenCV's `BGR2GRAY`, rounded to the nearest level.
pub fn bgr_to_grey(b: u8, g: u8, r: u8) -> u8 {
    let v = 0.114 * f64::from(b) + 0.587 * f64::from(g) + 0.299 * f64::from(r);
    v.round().clamp(0.0, 255.0) as u8
}

impl Gray {
    /// Wraps row-major grey pixels; the length must be `width * height`, not 0.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self, ImageError> {
        if width == 0 || height == 0 || data.len() != width as usize * height as usize {
            return Err(ImageError::Size {
                pixels: data.len(),
                width,
                height,
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// The image with every level `v` replaced by `table[v]`.
    pub fn mapped(&self, table: &[u8; 256]) -> Self {
        Self {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(|&v| table[usize::from(v)]).collect(),
        }
    }

    /// An image of one grey level.
    pub fn filled(width: u32, height: u32, value: u8) -> Result<Self, ImageError> {
        Self::new(width, height, vec![value; width as usize * height as usize])
    }

    /// From interleaved pixels of 1 (grey), 3 (BGR) or 4 (BGRA, the alpha
    /// ignored) channels, as a camera delivers them; colour goes to grey by
    /// [`bgr_to_grey`].
    pub fn from_interleaved(
        width: u32,
        height: u32,
        channels: u8,
        data: &[u8],
    ) -> Result<Self, ImageError> {
        let c = usize::from(channels);
        if !matches!(channels, 1 | 3 | 4) || data.len() != width as usize * height as usize * c {
            return Err(ImageError::Channels {
                bytes: data.len(),
                width,
                height,
                channels,
            });
        }
        if c == 1 {
            return Self::new(width, height, data.to_vec());
        }
        let grey = data
            .chunks_exact(c)
            .map(|p| bgr_to_grey(p[0], p[1], p[2]))
            .collect();
        Self::new(width, height, grey)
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

    /// The pixels, row by row, taken out of the image.
    pub fn into_pixels(self) -> Vec<u8> {
        self.data
    }

    /// The grey level at integer coordinates, if inside.
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// Every pixel as (column, row, level), row by row.
    pub fn enumerate(&self) -> impl Iterator<Item = (u32, u32, u8)> + '_ {
        let w = self.width as usize;
        self.data
            .iter()
            .enumerate()
            .map(move |(i, &v)| ((i % w) as u32, (i / w) as u32, v))
    }

    /// The darkest and the brightest level.
    pub fn range(&self) -> (u8, u8) {
        self.data
            .iter()
            .fold((u8::MAX, u8::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)))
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
        let x0 = x.floor() as usize;
        let x1 = (x0 + 1).min(self.width as usize - 1);
        Some(self.bilinear(x0, x1, (x - x0 as f64) as f32, y))
    }

    /// [`Gray::sample`] in an image whose columns go all around (a
    /// panorama): x is taken modulo the width, the last column next to the
    /// first; `None` above or below the rows.
    pub fn sample_around(&self, x: f64, y: f64) -> Option<f32> {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        if !(x.is_finite() && y >= -0.5 && y <= h - 0.5) {
            return None;
        }
        let x = x.rem_euclid(w);
        let x0 = (x.floor() as usize).min(self.width as usize - 1);
        let x1 = (x0 + 1) % self.width as usize;
        Some(self.bilinear(x0, x1, (x - x0 as f64) as f32, y))
    }

    /// Bilinear between columns `x0` and `x1` (weight `fx` on `x1`) at row
    /// `y`, clamped to the rows.
    fn bilinear(&self, x0: usize, x1: usize, fx: f32, y: f64) -> f32 {
        let y = y.clamp(0.0, f64::from(self.height) - 1.0);
        let y0 = y.floor() as usize;
        let y1 = (y0 + 1).min(self.height as usize - 1);
        let fy = (y - y0 as f64) as f32;
        let w_ = self.width as usize;
        let p = |xx: usize, yy: usize| f32::from(self.data[yy * w_ + xx]);
        let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
        let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The image scaled down by an integer factor (area average), for the
    /// pictures in the docs.
    pub fn downscaled(&self, factor: u32) -> Result<Self, ImageError> {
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
        assert!(Gray::new(0, 2, vec![]).is_err());
        assert!(Gray::from_interleaved(2, 2, 2, &[0; 8]).is_err());
        let g = Gray::new(2, 1, vec![0, 100]).unwrap();
        assert_eq!(g.sample(0.5, 0.0), Some(50.0));
        assert_eq!(g.sample(-0.5, 0.0), Some(0.0));
        assert_eq!(g.sample(1.6, 0.0), None);
        assert_eq!(g.range(), (0, 100));
        assert_eq!(g.enumerate().collect::<Vec<_>>(), [(0, 0, 0), (1, 0, 100)]);
        let bgr = Gray::from_interleaved(1, 1, 3, &[255, 0, 0]).unwrap();
        assert_eq!(bgr.pixels(), &[29]);
    }

    #[test]
    fn colour_goes_to_grey_the_same_way_with_or_without_alpha() {
        let bgr = [10u8, 200, 30, 255, 255, 255, 0, 0, 0];
        let bgra = [10u8, 200, 30, 7, 255, 255, 255, 0, 0, 0, 0, 99];
        let a = Gray::from_interleaved(3, 1, 3, &bgr).unwrap();
        let b = Gray::from_interleaved(3, 1, 4, &bgra).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.pixels(), &[bgr_to_grey(10, 200, 30), 255, 0]);
        // OpenCV's BGR2GRAY on the same pixel: 0.114 * 10 + 0.587 * 200 + 0.299 * 30.
        assert_eq!(bgr_to_grey(10, 200, 30), 128);
    }
}
