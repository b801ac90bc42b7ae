//! Grey-level textures with a mipmap pyramid, sampled trilinearly so that a
//! distant wall is as blurred as the camera's pixel would see it (band-limited:
//! features stay stable from one place to the next).

use std::path::Path;

/// A tiling grey texture, values 0..1, with its mip levels.
#[derive(Debug, Clone)]
pub struct Texture {
    levels: Vec<Level>,
}

/// Texels are stored as bytes (the photographs are 8-bit): a quarter of the
/// memory of floats, so more of a texture stays in cache while a panorama sweeps it.
#[derive(Debug, Clone)]
struct Level {
    width: usize,
    height: usize,
    texels: Vec<u8>,
}

impl Level {
    #[inline]
    fn at(&self, x: i64, y: i64) -> f32 {
        let xi = x.rem_euclid(self.width as i64) as usize;
        let yi = y.rem_euclid(self.height as i64) as usize;
        f32::from(self.texels[yi * self.width + xi])
    }

    /// Bilinear sample at continuous texel coordinates of this level (texel
    /// centres at integer + 0.5), tiling. Two wraps per axis, not one per texel,
    /// and 32-bit integer maths: this is the renderer's inner loop.
    #[inline]
    fn bilinear(&self, x: f64, y: f64) -> f32 {
        let (x0, ax) = split(x - 0.5);
        let (y0, ay) = split(y - 0.5);
        let (w, h) = (self.width as i32, self.height as i32);
        let x0 = x0.rem_euclid(w) as usize;
        let y0 = y0.rem_euclid(h) as usize;
        let x1 = if x0 + 1 == self.width { 0 } else { x0 + 1 };
        let y1 = if y0 + 1 == self.height { 0 } else { y0 + 1 };
        let (r0, r1) = (y0 * self.width, y1 * self.width);
        let t = |i: usize| f32::from(self.texels[i]);
        let top = t(r0 + x0) * (1.0 - ax) + t(r0 + x1) * ax;
        let bottom = t(r1 + x0) * (1.0 - ax) + t(r1 + x1) * ax;
        (top * (1.0 - ay) + bottom * ay) * (1.0 / 255.0)
    }

    /// The next level: 2 x 2 box filter (an odd last row or column is folded in).
    fn halve(&self) -> Level {
        let (w, h) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut texels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (x0, y0) = (2 * x as i64, 2 * y as i64);
                let s = self.at(x0, y0)
                    + self.at(x0 + 1, y0)
                    + self.at(x0, y0 + 1)
                    + self.at(x0 + 1, y0 + 1);
                texels.push((s / 4.0).round() as u8);
            }
        }
        Level {
            width: w,
            height: h,
            texels,
        }
    }
}

impl Texture {
    /// A texture from grey values (row-major, 0 black to 255 white).
    pub fn from_grey(width: usize, height: usize, texels: Vec<u8>) -> Self {
        assert_eq!(
            texels.len(),
            width * height,
            "texel count must match the size"
        );
        assert!(width > 0 && height > 0, "a texture has at least one texel");
        let mut levels = vec![Level {
            width,
            height,
            texels,
        }];
        while levels.last().is_some_and(|l| l.width > 1 || l.height > 1) {
            let next = levels.last().expect("non-empty").halve();
            levels.push(next);
        }
        Self { levels }
    }

    /// Loads an image file (PNG or JPEG) as grey levels.
    pub fn load(path: &Path) -> Result<Self, image::ImageError> {
        let img = image::open(path)?.into_luma8();
        let (w, h) = img.dimensions();
        Ok(Self::from_grey(w as usize, h as usize, img.into_raw()))
    }

    /// Width and height of the full-resolution level, texels.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// Samples (0..1) at (u, v) in units of full-resolution texels (tiling), blurred to
    /// a footprint of `footprint` texels: trilinear between the two mip levels
    /// around `log2(footprint)`.
    pub fn sample(&self, u: f64, v: f64, footprint: f64) -> f32 {
        let lod = fast_log2(footprint.max(1.0) as f32).min((self.levels.len() - 1) as f32);
        let l0 = lod as usize;
        let t = lod - l0 as f32;
        let at = |l: usize| {
            let scale = (1u64 << l) as f64;
            let level = &self.levels[l];
            // Each level's texel is `scale` full-resolution texels (the box filter
            // of an odd size loses a fraction of a texel; negligible here).
            level.bilinear(u / scale, v / scale)
        };
        let a = at(l0);
        if t == 0.0 || l0 + 1 >= self.levels.len() {
            a
        } else {
            a * (1.0 - t) + at(l0 + 1) * t
        }
    }
}

/// The integer part (towards minus infinity, clamped to the i32 range) and the
/// fraction of `v`: a floor that compiles inline on every x86-64, unlike
/// `f64::floor` without SSE 4.1.
#[inline]
fn split(v: f64) -> (i32, f32) {
    let v = v.clamp(-1.0e9, 1.0e9);
    let t = v as i32; // truncates towards zero
    let i = if f64::from(t) > v { t - 1 } else { t };
    (i, (v - f64::from(i)) as f32)
}

/// log2 for x >= 1, exact at powers of two and linear in between (the mip
/// level's blend weight needs no more): the exponent plus the mantissa's fraction.
#[inline]
fn fast_log2(x: f32) -> f32 {
    let bits = x.to_bits();
    let exponent = ((bits >> 23) & 0xff) as i32 - 127;
    let mantissa = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000); // in [1, 2)
    exponent as f32 + (mantissa - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_and_log2_helpers() {
        for v in [-3.5, -3.0, -0.25, 0.0, 0.75, 2.0, 1e7 + 0.5] {
            let (i, f) = split(v);
            assert_eq!(f64::from(i), v.floor(), "{v}");
            assert!((0.0..1.0).contains(&f));
        }
        for x in [1.0f32, 2.0, 3.0, 4.0, 1000.0] {
            assert!((fast_log2(x) - x.log2()).abs() < 0.09, "{x}");
        }
        assert_eq!(fast_log2(8.0), 3.0);
        assert!(fast_log2(5.0) < fast_log2(5.1));
    }

    #[test]
    fn pyramid_averages_and_tiles() {
        // a 4 x 2 checker of 0 and 1
        let t = Texture::from_grey(4, 2, vec![0, 255, 0, 255, 255, 0, 255, 0]);
        assert_eq!(t.levels.len(), 3);
        assert!(t.levels[1].texels.iter().all(|&v| v == 128));
        // texel centres sample exactly, and the texture tiles
        assert_eq!(t.sample(1.5, 0.5, 1.0), 1.0);
        assert_eq!(t.sample(1.5 + 4.0, 0.5 - 2.0, 1.0), 1.0);
        // a large footprint sees the mean
        assert!((t.sample(0.3, 0.7, 64.0) - 128.0 / 255.0).abs() < 1e-6);
        // half-way between two texels: the mean of the two
        assert!((t.sample(1.0, 0.5, 1.0) - 0.5).abs() < 1e-6);
    }
}
