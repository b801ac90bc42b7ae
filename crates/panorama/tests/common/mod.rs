//! Shared by the integration tests: real panoramas from the data folder, a
//! simulated rotating camera that crops pinhole views out of them at known
//! pans, and somewhere to put pictures to look at.

#![allow(dead_code)]

use std::path::PathBuf;

use cataglyph_core::geometry::{Columns, ImageGeometry};
use cataglyph_core::Bearing;
use cataglyph_panorama::{Gray, GrayFiles, Pinhole};

/// A full-turn panorama with its geometry.
pub struct Source {
    pub image: Gray,
    pub geometry: ImageGeometry,
}

/// A real data file by its path in the test-data layout (see `cataglyph_testdata`).
pub fn data(name: &str) -> PathBuf {
    cataglyph_testdata::path(name)
}

/// grossmugl: 2048 x 512, equirectangular, +11.25 (top) to -90 degrees.
pub fn grossmugl() -> Source {
    let image = Gray::load(&data("panoramas/grossmugl/grossmugl.png")).unwrap();
    Source {
        geometry: ImageGeometry::Equirectangular {
            width: image.width(),
            rows: image.height(),
            top_elevation_deg: 11.25,
            bottom_elevation_deg: -90.0,
            columns: Columns::Clockwise,
        },
        image,
    }
}

/// garching: four 1024 x 512 tiles side by side, a cylinder of one turn.
pub fn garching() -> Source {
    let tiles: Vec<Gray> = (1..=4)
        .map(|i| Gray::load(&data(&format!("panoramas/garching/garching-gl{i}.png"))).unwrap())
        .collect();
    let (tw, h) = (tiles[0].width(), tiles[0].height());
    let w = tw * 4;
    let mut px = vec![0u8; (w * h) as usize];
    for (i, t) in tiles.iter().enumerate() {
        for y in 0..h {
            let src = &t.pixels()[(y * tw) as usize..((y + 1) * tw) as usize];
            let start = (y * w + i as u32 * tw) as usize;
            px[start..start + tw as usize].copy_from_slice(src);
        }
    }
    Source {
        image: Gray::new(w, h, px).unwrap(),
        geometry: ImageGeometry::Cylindrical {
            width: w,
            rows: h,
            focal: f64::from(w) / std::f64::consts::TAU,
            horizon_row: (f64::from(h) - 1.0) / 2.0,
            columns: Columns::Clockwise,
        },
    }
}

/// A smooth, nearly textureless panorama (low frequencies only).
pub fn low_texture() -> Source {
    let (w, h) = (2048u32, 512u32);
    let geometry = ImageGeometry::Equirectangular {
        width: w,
        rows: h,
        top_elevation_deg: 45.0,
        bottom_elevation_deg: -45.0,
        columns: Columns::Clockwise,
    };
    let mut px = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let b = geometry
                .pixel_to_bearing(f64::from(x), f64::from(y))
                .unwrap();
            let (a, e) = (b.azimuth, b.elevation);
            let v = 128.0
                + 45.0 * (3.0 * a).sin() * (2.0 * e).cos()
                + 30.0 * (5.0 * a + 1.0).cos() * (3.0 * e + 0.5).sin()
                + 20.0 * (7.0 * a + 2.0).sin();
            px.push(v.round() as u8);
        }
    }
    Source {
        image: Gray::new(w, h, px).unwrap(),
        geometry,
    }
}

impl Source {
    /// The grey level the panorama shows towards `b` (bilinear, wrapping the seam).
    fn look(&self, b: &Bearing) -> f32 {
        let Some((x, y)) = self.geometry.bearing_to_pixel(b) else {
            return 0.0;
        };
        let w = f64::from(self.image.width());
        let x0 = x.floor();
        let fx = (x - x0) as f32;
        let col = |c: f64| c.rem_euclid(w);
        let y = y.clamp(0.0, f64::from(self.image.height()) - 1.0);
        let a = self.image.sample(col(x0), y).unwrap_or(0.0);
        let b2 = self.image.sample(col(x0 + 1.0), y).unwrap_or(0.0);
        a * (1.0 - fx) + b2 * fx
    }

    /// What a pinhole camera turned by `pan` (radians, counter-clockwise) sees:
    /// 2 x 2 samples per pixel.
    pub fn view(&self, cam: &Pinhole, pan: f64) -> Gray {
        let (sp, cp) = pan.sin_cos();
        let mut px = Vec::with_capacity((cam.width * cam.height) as usize);
        for y in 0..cam.height {
            for x in 0..cam.width {
                let mut acc = 0.0;
                for (dx, dy) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                    let (u, v) = (f64::from(x) + dx - cam.cx, f64::from(y) + dy - cam.cy);
                    // forward (cos, sin, 0) * f + right (sin, -cos, 0) * u + down * v
                    let d = ray_bearing(cam.fx * cp + u * sp, cam.fx * sp - u * cp, -v);
                    acc += self.look(&d);
                }
                px.push((acc / 4.0).round() as u8);
            }
        }
        Gray::new(cam.width, cam.height, px).unwrap()
    }
}

fn ray_bearing(x: f64, y: f64, z: f64) -> Bearing {
    Bearing::new(y.atan2(x), z.atan2(x.hypot(y)))
}

/// Pan angles (degrees) from `from` in steps of `step`, `n` of them.
pub fn pans_deg(from: f64, step: f64, n: usize) -> Vec<f64> {
    (0..n).map(|i| from + step * i as f64).collect()
}

/// The error between a recovered and a true pan (degrees), relative to the first.
pub fn pan_error_deg(recovered: f64, truth: f64) -> f64 {
    cataglyph_core::angle::angular_difference_deg(recovered, truth)
}

/// A folder under the target directory for pictures to look at.
pub fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("panorama")
        .join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a picture to look at under `out_dir(folder)`, and beside it a copy
/// at most 800 columns wide (`NAME-small.png`) small enough for the docs.
pub fn save(img: &Gray, folder: &str, name: &str) {
    let dir = out_dir(folder);
    img.save_png(&dir.join(format!("{name}.png"))).unwrap();
    let factor = img.width().div_ceil(800).max(1);
    img.downscaled(factor)
        .unwrap()
        .save_png(&dir.join(format!("{name}-small.png")))
        .unwrap();
}
