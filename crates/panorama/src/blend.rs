//! Composing the registered images into the strip: every panorama pixel is
//! mapped straight back into each source image through the inverse of Eq. 1
//! (one interpolation, no intermediate warp), and where images overlap they are
//! blended by feathering: each weighted by its distance to its own border, so
//! that a seam fades over the whole overlap instead of cutting. Each image's
//! grey levels are multiplied by its gain ([`Registration::gains`]) first.

use std::f64::consts::{PI, TAU};

use cataglyph_core::geometry::{Columns, ImageGeometry};
use rayon::prelude::*;

use crate::sequence::{Panorama, Registration};
use crate::{Gray, PanoramaError, Result};

/// How overlapping images are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Blend {
    /// Weighted by the distance to each image's border (feathering).
    #[default]
    Feather,
    /// The image whose border is farthest wins: a hard seam, for comparison.
    Seam,
}

/// One source image's share of a panorama column.
#[derive(Clone, Copy)]
struct ColumnMap {
    /// Source x.
    x: f64,
    /// 1 / cos(theta): source rows spread away from the principal point.
    inv_cos: f64,
    /// Distance of x to the image's left or right border, pixels.
    edge: f64,
}

/// Composes a registered sequence into a cropped panorama strip.
pub fn compose(images: &[Gray], reg: Registration, blend: Blend) -> Result<Panorama> {
    let cam = reg.camera;
    let w = reg.width as usize;
    let scale = reg.scale();
    let (t0, t1) = cam.theta_range();
    let (wf, hf) = (f64::from(cam.width), f64::from(cam.height));
    // Per image, per panorama column it covers: where that column is in it.
    let columns: Vec<Vec<Option<ColumnMap>>> = reg
        .pans
        .iter()
        .map(|&pan| {
            (0..w)
                .map(|c| {
                    // Clockwise columns: theta (to the right) grows with the
                    // column, 0 where the image's principal point looks.
                    let theta = (c as f64 / scale + pan + PI).rem_euclid(TAU) - PI;
                    if !(t0..=t1).contains(&theta) {
                        return None;
                    }
                    let x = cam.cx + cam.fx * theta.tan();
                    Some(ColumnMap {
                        x,
                        inv_cos: 1.0 / theta.cos(),
                        edge: (x + 0.5).min(wf - 0.5 - x),
                    })
                })
                .collect()
        })
        .collect();
    let covered: Vec<bool> = (0..w)
        .map(|c| columns.iter().any(|m| m[c].is_some()))
        .collect();
    // Strip rows R: image i's row y lands on R = rows_i + cy + (y - cy) cos(theta).
    // Crop to the rows every covered column has from some image.
    let (mut top, mut bottom) = (f64::NEG_INFINITY, f64::INFINITY);
    for c in (0..w).filter(|&c| covered[c]) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, m) in columns.iter().enumerate() {
            if let Some(m) = m[c] {
                let base = reg.rows[i] + cam.cy;
                lo = lo.min(base + (-0.5 - cam.cy) / m.inv_cos);
                hi = hi.max(base + (hf - 0.5 - cam.cy) / m.inv_cos);
            }
        }
        top = top.max(lo);
        bottom = bottom.min(hi);
    }
    let first = top.ceil();
    let last = bottom.floor();
    if last.is_nan() || first.is_nan() || last < first {
        return Err(PanoramaError::NoCommonRows);
    }
    let rows = (last - first) as usize + 1;
    let mut pixels = vec![0u8; w * rows];
    pixels.par_chunks_mut(w).enumerate().for_each(|(j, out)| {
        let strip_row = first + j as f64;
        let mut acc = vec![(0.0f64, 0.0f64); w];
        for (i, cols) in columns.iter().enumerate() {
            let dy = strip_row - reg.rows[i] - cam.cy;
            let img = &images[i];
            let gain = reg.gain(i);
            for (c, m) in cols.iter().enumerate() {
                let Some(m) = m else { continue };
                let y = cam.cy + dy * m.inv_cos;
                let Some(g) = img.sample(m.x, y) else {
                    continue;
                };
                // A gain of 1 leaves the level exactly as it is.
                let g = gain * f64::from(g);
                let weight = m.edge.min(y + 0.5).min(hf - 0.5 - y).max(1e-3);
                let a = &mut acc[c];
                match blend {
                    Blend::Feather => {
                        a.0 += weight * g;
                        a.1 += weight;
                    }
                    Blend::Seam => {
                        if weight > a.1 {
                            *a = (weight * g, weight);
                        }
                    }
                }
            }
        }
        for (o, a) in out.iter_mut().zip(acc) {
            if a.1 > 0.0 {
                *o = (a.0 / a.1).round().clamp(0.0, 255.0) as u8;
            }
        }
    });
    let geometry = ImageGeometry::Cylindrical {
        width: reg.width,
        rows: rows as u32,
        focal: cam.fx,
        // Image 0's principal point row, v = 0, is the horizon.
        horizon_row: cam.cy - first,
        columns: Columns::Clockwise,
    };
    geometry.validate()?;
    Ok(Panorama {
        image: Gray::new(reg.width, rows as u32, pixels)?,
        geometry,
        registration: reg,
        covered,
    })
}
