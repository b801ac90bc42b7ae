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
    /// `(width + 1) x (height + 1)` texels: the level's texels with its first
    /// column repeated after the last and its first row after the last, so the
    /// four texels of a bilinear sample are always at `i`, `i + 1`,
    /// `i + stride` and `i + stride + 1`.
    texels: Vec<u8>,
    /// `1 / width` and `1 / height`, for the tiling wrap without a division.
    inv_width: f64,
    inv_height: f64,
}

impl Level {
    /// A level from its `width x height` texels, row-major.
    fn new(width: usize, height: usize, texels: &[u8]) -> Self {
        let mut padded = Vec::with_capacity((width + 1) * (height + 1));
        for row in texels
            .chunks_exact(width)
            .chain(texels.chunks_exact(width).take(1))
        {
            padded.extend_from_slice(row);
            padded.push(row[0]);
        }
        Self {
            width,
            height,
            texels: padded,
            inv_width: 1.0 / width as f64,
            inv_height: 1.0 / height as f64,
        }
    }

    /// Texels per row of `texels`.
    #[inline]
    fn stride(&self) -> usize {
        self.width + 1
    }

    #[inline]
    fn at(&self, x: i64, y: i64) -> f32 {
        let xi = x.rem_euclid(self.width as i64) as usize;
        let yi = y.rem_euclid(self.height as i64) as usize;
        f32::from(self.texels[yi * self.stride() + xi])
    }

    /// Bilinear sample at continuous texel coordinates of this level (texel
    /// centres at integer + 0.5), tiling. One wrap per axis, not one per texel,
    /// no integer division and one bounds check: this is the renderer's inner
    /// loop.
    #[inline]
    fn bilinear(&self, x: f64, y: f64) -> f32 {
        let (x0, ax) = split(x - 0.5);
        let (y0, ay) = split(y - 0.5);
        let x0 = wrap(x0, self.width as i32, self.inv_width);
        let y0 = wrap(y0, self.height as i32, self.inv_height);
        let stride = self.stride();
        let i = y0 * stride + x0;
        let quad = &self.texels[i..i + stride + 2];
        let t = |k: usize| GREY[usize::from(quad[k])];
        let top = t(0) * (1.0 - ax) + t(1) * ax;
        let bottom = t(stride) * (1.0 - ax) + t(stride + 1) * ax;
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
        Level::new(w, h, &texels)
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
        let mut levels = vec![Level::new(width, height, &texels)];
        while levels.last().is_some_and(|l| l.width > 1 || l.height > 1) {
            let next = levels.last().expect("non-empty").halve();
            levels.push(next);
        }
        Self { levels }
    }

    /// Loads an image file (PNG or JPEG) as grey levels.
    pub fn load(path: &Path) -> Result<Self, image::ImageError> {
        Ok(Self::from_image(image::open(path)?))
    }

    /// Decodes an image held in memory (PNG or JPEG, told by its first bytes) as
    /// grey levels.
    pub fn decode(bytes: &[u8]) -> Result<Self, image::ImageError> {
        Ok(Self::from_image(image::load_from_memory(bytes)?))
    }

    fn from_image(img: image::DynamicImage) -> Self {
        let img = img.into_luma8();
        let (w, h) = img.dimensions();
        Self::from_grey(w as usize, h as usize, img.into_raw())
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
            // Each level's texel is 2^l full-resolution texels (the box filter of
            // an odd size loses a fraction of a texel; negligible here). Scaling
            // by a power of two is exact, so the product equals the quotient.
            let inv_scale = 1.0 / (1u64 << l) as f64;
            self.levels[l].bilinear(u * inv_scale, v * inv_scale)
        };
        let a = at(l0);
        if t == 0.0 || l0 + 1 >= self.levels.len() {
            a
        } else {
            a * (1.0 - t) + at(l0 + 1) * t
        }
    }
}

/// Each byte as a float: a load where a conversion takes more.
static GREY: [f32; 256] = {
    let mut t = [0.0f32; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = i as f32;
        i += 1;
    }
    t
};

/// Adding this to a double of magnitude below 2^51 rounds it to an integer,
/// which then stands in the low bits of the sum's mantissa.
const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52

/// `v` rounded to the nearest integer, as an `i32` and as an `f64` (exact for
/// |v| < 2^31; any other value, NaN included, gives some integer and no panic).
/// Two instructions, where a saturating `as` cast takes five.
#[inline]
fn round(v: f64) -> (i32, f64) {
    let r = v + ROUND;
    (r.to_bits() as i32, r - ROUND)
}

/// The integer part (towards minus infinity) and the fraction of `v`, exact for
/// |v| < 2^31 (a texture coordinate is far smaller).
#[inline]
fn split(v: f64) -> (i32, f32) {
    let (i, f) = round(v);
    let below = f > v;
    let (i, f) = (
        i.wrapping_sub(i32::from(below)),
        f - f64::from(u8::from(below)),
    );
    (i, (v - f) as f32)
}

/// `i.rem_euclid(n)` for `n > 0` without an integer division, which costs more
/// than the rest of a texel fetch: the quotient rounded from the reciprocal
/// `inv_n`, then the remainder, off by at most `n`, brought into `0..n`.
#[inline]
fn wrap(i: i32, n: i32, inv_n: f64) -> usize {
    let (q, _) = round(f64::from(i) * inv_n);
    let r = i.wrapping_sub(q.wrapping_mul(n));
    let r = r.wrapping_add(n & (r >> 31));
    if (0..n).contains(&r) {
        r as usize
    } else {
        i.rem_euclid(n) as usize // not reached for |i| < 2^30
    }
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
        for v in [
            -3.5,
            -3.0,
            -2.5,
            -0.25,
            -0.0,
            0.0,
            0.5,
            0.75,
            1.5,
            2.0,
            1e7 + 0.5,
            -1e9 - 0.5,
        ] {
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
    fn wrap_is_the_euclidean_remainder() {
        for n in [1, 2, 3, 7, 640, 1000, 4093] {
            let inv = 1.0 / f64::from(n);
            let mut cases: Vec<i32> = (-3 * n - 2..3 * n + 2).collect();
            for k in [-1_000_000_000 / n, -77_777, 77_777, 1_000_000_000 / n] {
                cases.extend([k * n - 1, k * n, k * n + 1]);
            }
            cases.extend([-1_000_000_000, 1_000_000_000, i32::MIN + 1, i32::MAX]);
            for i in cases {
                assert_eq!(wrap(i, n, inv), i.rem_euclid(n) as usize, "{i} mod {n}");
            }
        }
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
