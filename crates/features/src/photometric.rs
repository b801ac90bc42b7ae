//! How the grey levels of an image are mapped before detection and
//! description: as they are, logarithmically, or relative to the local mean.

use std::borrow::Cow;

use cataglyph_core::Gray;
use serde::{Deserialize, Serialize};

/// How the grey levels of an image are mapped before detection and
/// description.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Photometric {
    /// As they are: the paper's detectors on the camera's grey levels.
    #[default]
    Linear,
    /// Logarithmic: `v -> 255 ln(1 + v / c) / ln(1 + 255 / c)`, with `c` =
    /// [`Photometric::LOG_OFFSET`]. A light that multiplies the grey of a
    /// surface by a factor (dimmer, brighter, or from another side, one
    /// factor per face) becomes an offset, and an MSER region inside the
    /// surface, its stability and its gradients (the SIFT descriptor) do not
    /// change with an offset. Bright levels are compressed, so fewer regions
    /// pass MSER's stability in bright areas and more in dark ones.
    Log,
    /// Relative to the local mean (homomorphic high-pass):
    /// `v -> 128 + k (ln(v + 1) - m)`, where `m` is the mean of `ln(v + 1)`
    /// round the pixel (three box filters of half-width
    /// [`Photometric::LOCAL_WINDOW_DEG`] each way, wrapped round a full
    /// turn) and `k` = [`Photometric::LOCAL_GAIN`]. A factor on a surface
    /// cancels wherever the window lies inside it, however dark the
    /// surface: the surface's texture comes out at the same levels under
    /// any light, and so do a slow change of the light across it (a lamp's
    /// fall-off) and the camera's exposure. Within about a window of the
    /// boundary between two surfaces whose light changed by different
    /// factors the levels still change. Uniform areas (a plain wall, the
    /// ceiling) come out mid-grey, and the texture of dark surfaces is
    /// stretched to the same contrast as that of bright ones.
    Local,
}

impl Photometric {
    /// Every mapping, as named on the command line.
    pub const ALL: [Photometric; 3] = [Self::Linear, Self::Log, Self::Local];

    /// The offset `c` of [`Photometric::Log`], in grey levels: below it the
    /// map is nearly linear, so that the few levels of the darkest areas
    /// (and their noise) are not stretched without bound.
    pub const LOG_OFFSET: f64 = 16.0;

    /// The half-width of each of [`Photometric::Local`]'s three box filters,
    /// in degrees of a full-turn panorama (16 pixels of a 1440-pixel one; an
    /// image that is not a full turn takes the same share of its width).
    /// The three together weigh like a Gaussian of about this standard
    /// deviation: wider than most MSER regions and their descriptors'
    /// patches, narrower than the walls and most faces of the furniture.
    pub const LOCAL_WINDOW_DEG: f64 = 4.0;

    /// [`Photometric::Local`]'s grey levels per unit of `ln` against the
    /// local mean: the levels 0 to 255 span a ratio of about 6 either way.
    pub const LOCAL_GAIN: f64 = 70.0;

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Log => "log",
            Self::Local => "local",
        }
    }

    /// Whether it is [`Photometric::Linear`] (a stored extractor leaves it out).
    pub fn is_linear(&self) -> bool {
        *self == Self::Linear
    }

    /// The level that `v` is mapped to by a mapping of one pixel at a time;
    /// `None` for [`Photometric::Local`], which depends on the pixel's
    /// neighbours.
    pub fn level(self, v: u8) -> Option<u8> {
        match self {
            Self::Linear => Some(v),
            Self::Log => Some(log_level(v)),
            Self::Local => None,
        }
    }

    /// `img` with its levels mapped (borrowed unchanged when linear).
    /// `wraps`: the image is a full turn, its first column the neighbour of
    /// its last (a cylindrical or equirectangular panorama); otherwise its
    /// borders are mirrored.
    pub fn apply(self, img: &Gray, wraps: bool) -> Cow<'_, Gray> {
        match self {
            Self::Linear => Cow::Borrowed(img),
            Self::Log => {
                let table: [u8; 256] = std::array::from_fn(|v| log_level(v as u8));
                Cow::Owned(img.mapped(&table))
            }
            Self::Local => Cow::Owned(local_contrast(img, wraps)),
        }
    }
}

impl std::str::FromStr for Photometric {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!("unknown photometric mapping '{s}': expected linear, log or local")
            })
    }
}

impl std::fmt::Display for Photometric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The level [`Photometric::Log`] maps `v` to.
fn log_level(v: u8) -> u8 {
    let c = Photometric::LOG_OFFSET;
    let y = 255.0 * (f64::from(v) / c).ln_1p() / (255.0 / c).ln_1p();
    y.round().clamp(0.0, 255.0) as u8
}

/// [`Photometric::Local`] of `img`.
fn local_contrast(img: &Gray, wraps: bool) -> Gray {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let radius = ((w as f64 * Photometric::LOCAL_WINDOW_DEG / 360.0).round() as usize).max(1);
    let table: [f32; 256] = std::array::from_fn(|v| (v as f32 + 1.0).ln());
    let logs: Vec<f32> = img
        .pixels()
        .iter()
        .map(|&v| table[usize::from(v)])
        .collect();
    let mut mean = logs.clone();
    let mut other = vec![0.0; mean.len()];
    let mut padded = Vec::new();
    for _ in 0..3 {
        for row in mean.chunks_exact_mut(w) {
            box_filter(row, radius, wraps, &mut padded);
        }
        box_filter_columns(&mean, &mut other, w, h, radius);
        std::mem::swap(&mut mean, &mut other);
    }
    let gain = Photometric::LOCAL_GAIN as f32;
    let data = logs
        .iter()
        .zip(&mean)
        .map(|(v, m)| (128.0 + gain * (v - m)).round().clamp(0.0, 255.0) as u8)
        .collect();
    Gray::new(img.width(), img.height(), data).expect("the image's own size")
}

/// The index of sample `i` of a line of `n` samples continued past its
/// ends: wrapped round (`wraps`) or mirrored (…, 1, 0, 0, 1, …, repeated for
/// a window longer than the line).
fn continued(i: isize, n: usize, wraps: bool) -> usize {
    let n = n as isize;
    let i = if wraps {
        i.rem_euclid(n)
    } else {
        let m = i.rem_euclid(2 * n);
        if m < n {
            m
        } else {
            2 * n - 1 - m
        }
    };
    i as usize
}

/// Replaces each sample of `line` by the mean of the `2 radius + 1` samples
/// round it, the line continued past its ends as [`continued`] says;
/// `padded` is scratch space.
fn box_filter(line: &mut [f32], radius: usize, wraps: bool, padded: &mut Vec<f32>) {
    let n = line.len();
    let r = radius as isize;
    padded.clear();
    padded.extend((-r..0).map(|i| line[continued(i, n, wraps)]));
    padded.extend_from_slice(line);
    padded.extend((0..=r).map(|k| line[continued(n as isize + k, n, wraps)]));
    let width = (2 * radius + 1) as f64;
    let mut sum: f64 = padded[..2 * radius + 1].iter().map(|&v| f64::from(v)).sum();
    for (i, o) in line.iter_mut().enumerate() {
        *o = (sum / width) as f32;
        sum += f64::from(padded[i + 2 * radius + 1]) - f64::from(padded[i]);
    }
}

/// [`box_filter`] down every column of the `w` x `h` image `src` (mirrored
/// at the top and the bottom), into `out`: a running sum per column, row by
/// row, so that the image is read in its own order.
fn box_filter_columns(src: &[f32], out: &mut [f32], w: usize, h: usize, radius: usize) {
    let row = |y: isize| {
        let y = continued(y, h, false);
        &src[y * w..(y + 1) * w]
    };
    let r = radius as isize;
    let mut sums = vec![0f64; w];
    for y in -r..=r {
        for (s, &v) in sums.iter_mut().zip(row(y)) {
            *s += f64::from(v);
        }
    }
    let width = (2 * radius + 1) as f64;
    for (y, out_row) in (0..).zip(out.chunks_exact_mut(w)) {
        for (o, s) in out_row.iter_mut().zip(&sums) {
            *o = (s / width) as f32;
        }
        for ((s, &add), &sub) in sums.iter_mut().zip(row(y + r + 1)).zip(row(y - r)) {
            *s += f64::from(add) - f64::from(sub);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> Gray {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y));
        Gray::new(w, h, data.collect()).unwrap()
    }

    /// A texture of some contrast everywhere.
    fn texture(x: u32, y: u32) -> f64 {
        let (x, y) = (f64::from(x), f64::from(y));
        120.0 + 60.0 * (x * 0.37).sin() * (y * 0.23).cos() + 30.0 * ((x + 2.0 * y) * 0.11).sin()
    }

    #[test]
    fn the_box_filter_is_a_mean_wrapped_or_mirrored() {
        let close = |a: &[f32], b: &[f32]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        let line = [1.0, 2.0, 3.0, 4.0, 5.0];
        let mut scratch = Vec::new();
        let filtered = |n: usize, radius: usize, wraps: bool, scratch: &mut Vec<f32>| {
            let mut out = line[..n].to_vec();
            box_filter(&mut out, radius, wraps, scratch);
            out
        };
        let out = filtered(5, 1, true, &mut scratch);
        assert!(
            close(&out, &[8.0 / 3.0, 2.0, 3.0, 4.0, 10.0 / 3.0]),
            "{out:?}"
        );
        let out = filtered(5, 1, false, &mut scratch);
        assert!(
            close(&out, &[4.0 / 3.0, 2.0, 3.0, 4.0, 14.0 / 3.0]),
            "{out:?}"
        );
        // A window longer than the line: mirrored again and again
        // (2 2 1 [1 2] 2 1 1).
        let out = filtered(2, 3, false, &mut scratch);
        assert!(close(&out, &[11.0 / 7.0, 10.0 / 7.0]), "{out:?}");
        // Down the columns: the same mean, mirrored, for each column.
        let (w, h) = (2, 5);
        let src: Vec<f32> = (0..h).flat_map(|y| [line[y], 10.0 * line[y]]).collect();
        let mut out = vec![0.0; w * h];
        box_filter_columns(&src, &mut out, w, h, 1);
        let rows = [4.0 / 3.0, 2.0, 3.0, 4.0, 14.0 / 3.0];
        let expected: Vec<f32> = rows.iter().flat_map(|&m| [m, 10.0 * m]).collect();
        assert!(
            out.iter().zip(&expected).all(|(a, b)| (a - b).abs() < 1e-5),
            "{out:?}"
        );
    }

    #[test]
    fn a_uniform_image_is_mid_grey() {
        for v in [0, 40, 255] {
            let img = Gray::filled(90, 20, v).unwrap();
            let out = Photometric::Local.apply(&img, true);
            assert!(out.pixels().iter().all(|&p| p == 128), "{v}");
        }
    }

    #[test]
    fn the_levels_and_names() {
        let log = Photometric::Log;
        assert_eq!(log.level(0), Some(0));
        assert_eq!(log.level(255), Some(255));
        assert_eq!(Photometric::Local.level(9), None);
        for p in Photometric::ALL {
            assert_eq!(p.to_string().parse::<Photometric>(), Ok(p));
        }
        let e = "gamma".parse::<Photometric>().unwrap_err();
        assert!(e.contains("linear, log or local"), "{e}");
    }

    proptest! {
        /// A light that multiplies the whole image, or one half of it, by a
        /// factor leaves the levels where the window lies inside one half.
        #[test]
        fn a_factor_on_a_surface_cancels_inside_it(
            g in 0.3f64..1.0,
            shift in 0u32..360,
        ) {
            let (w, h) = (360, 60);
            let base = image(w, h, |x, y| texture(x, y).round() as u8);
            // The factor on columns 90..270, the other half as it was.
            let lit = image(w, h, |x, y| {
                let f = if (90..270).contains(&x) { g } else { 1.0 };
                (texture(x, y) * f).round() as u8
            });
            let (a, b) = (
                Photometric::Local.apply(&base, true),
                Photometric::Local.apply(&lit, true),
            );
            // The window's half-width is 4 pixels, three of them 12: inside a
            // half, 12 columns from its boundaries, the levels agree within
            // the rounding of the darker image (one level of 70 g in ln).
            let tol = (1.5 * Photometric::LOCAL_GAIN / (g * 60.0)).ceil() as i32 + 1;
            for y in 0..h {
                for x in (102..258).chain(0..78).chain(282..360) {
                    let (p, q) = (a.get(x, y).unwrap(), b.get(x, y).unwrap());
                    prop_assert!((i32::from(p) - i32::from(q)).abs() <= tol, "({x}, {y}): {p} {q}");
                }
            }
            // A panorama turned (its columns shifted round) maps to the
            // mapping turned: the seam is no boundary.
            let turned = image(w, h, |x, y| base.get((x + shift) % w, y).unwrap());
            let c = Photometric::Local.apply(&turned, true);
            for y in 0..h {
                for x in 0..w {
                    let (p, q) = (c.get(x, y).unwrap(), a.get((x + shift) % w, y).unwrap());
                    prop_assert!((i32::from(p) - i32::from(q)).abs() <= 1, "({x}, {y}): {p} {q}");
                }
            }
        }
    }
}
