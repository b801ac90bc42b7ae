//! The paper's fallback where too few features match (little texture): the
//! translation that maximises the normalised correlation of the two cylinder
//! images over their overlap, found coarse to fine. An exhaustive search on a
//! small image of an image pyramid, then at each finer level a local search
//! around twice the coarser answer, and a parabola through the peak for the
//! sub-pixel part.

use crate::cylinder::Warped;
use crate::register::{Method, Translation};

/// Settings of the correlation search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrelationOptions {
    /// The coarsest level is the first no wider than this many columns.
    pub coarse_width: u32,
    /// Vertical search at the coarsest level, as a share of the image height.
    pub vertical_range: f64,
    /// A translation must overlap at least this share of the smaller image.
    pub min_overlap: f64,
    /// Below this correlation the images are not taken as registered.
    pub min_score: f64,
    /// With a starting guess, the coarse search spans this many full-resolution
    /// columns either side of it.
    pub guess_window: f64,
}

impl Default for CorrelationOptions {
    fn default() -> Self {
        Self {
            coarse_width: 96,
            vertical_range: 0.2,
            min_overlap: 0.08,
            min_score: 0.6,
            guess_window: 80.0,
        }
    }
}

/// One level of the pyramid: grey levels and where they are valid.
struct Level {
    w: i32,
    h: i32,
    px: Vec<f32>,
    valid: Vec<bool>,
}

impl Level {
    fn of(w: &Warped) -> Self {
        Self {
            w: w.image.width() as i32,
            h: w.image.height() as i32,
            px: w.image.pixels().iter().map(|&p| f32::from(p)).collect(),
            valid: w.mask.pixels().iter().map(|&m| m > 0).collect(),
        }
    }

    /// Half the size, 2 x 2 averages; a pixel is valid when all four are.
    fn down(&self) -> Self {
        let (w, h) = (self.w / 2, self.h / 2);
        let mut px = Vec::with_capacity((w * h) as usize);
        let mut valid = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let idx = |dx: i32, dy: i32| ((2 * y + dy) * self.w + 2 * x + dx) as usize;
                let ids = [idx(0, 0), idx(1, 0), idx(0, 1), idx(1, 1)];
                px.push(ids.iter().map(|&i| self.px[i]).sum::<f32>() / 4.0);
                valid.push(ids.iter().all(|&i| self.valid[i]));
            }
        }
        Self { w, h, px, valid }
    }

    /// Normalised correlation of b shifted by t over a (b's pixel (u, v) on a's
    /// (u + tx, v + ty)), with the number of overlapping pixels.
    fn ncc(a: &Level, b: &Level, tx: i32, ty: i32) -> (f64, usize) {
        let (mut n, mut sa, mut sb, mut saa, mut sbb, mut sab) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
        let v0 = 0.max(-ty);
        let v1 = b.h.min(a.h - ty);
        let u0 = 0.max(-tx);
        let u1 = b.w.min(a.w - tx);
        for v in v0..v1 {
            let rb = (v * b.w) as usize;
            let ra = ((v + ty) * a.w + tx) as isize;
            for u in u0..u1 {
                let ib = rb + u as usize;
                let ia = (ra + u as isize) as usize;
                if b.valid[ib] && a.valid[ia] {
                    let (x, y) = (f64::from(a.px[ia]), f64::from(b.px[ib]));
                    n += 1;
                    sa += x;
                    sb += y;
                    saa += x * x;
                    sbb += y * y;
                    sab += x * y;
                }
            }
        }
        if n < 16 {
            return (f64::NEG_INFINITY, n);
        }
        let nf = n as f64;
        let cov = sab - sa * sb / nf;
        let va = saa - sa * sa / nf;
        let vb = sbb - sb * sb / nf;
        if va <= 1e-6 * nf || vb <= 1e-6 * nf {
            return (f64::NEG_INFINITY, n);
        }
        (cov / (va * vb).sqrt(), n)
    }
}

/// The translation from a to b (see [`crate::register`]) that maximises the
/// normalised correlation; `None` when no translation overlaps enough or the
/// best correlation is under `min_score`. `guess`, if given, centres the
/// coarse search.
pub fn correlation_translation(
    a: &Warped,
    b: &Warped,
    guess: Option<(f64, f64)>,
    opts: &CorrelationOptions,
) -> Option<Translation> {
    let mut pa = vec![Level::of(a)];
    let mut pb = vec![Level::of(b)];
    while pa.last().map_or(0, |l| l.w) > opts.coarse_width as i32
        && pa.last().map_or(0, |l| l.h) >= 16
        && pb.last().map_or(0, |l| l.w) >= 16
    {
        let na = pa.last()?.down();
        let nb = pb.last()?.down();
        pa.push(na);
        pb.push(nb);
    }
    let top = pa.len() - 1;
    let k = f64::from(1u32 << top);
    let (ca, cb) = (&pa[top], &pb[top]);
    let min_px = |la: &Level, lb: &Level| {
        let area = (la.w * la.h).min(lb.w * lb.h) as f64;
        (opts.min_overlap * area).max(16.0) as usize
    };
    // Exhaustive coarse search.
    let ry = (opts.vertical_range * f64::from(ca.h)).ceil() as i32;
    let (tx_range, ty_range) = match guess {
        Some((gx, gy)) => {
            let r = (opts.guess_window / k).ceil() as i32;
            let (cx, cy) = ((gx / k).round() as i32, (gy / k).round() as i32);
            ((cx - r)..=(cx + r), (cy - ry)..=(cy + ry))
        }
        None => ((-(cb.w - 1))..=(ca.w - 1), (-ry)..=ry),
    };
    let need = min_px(ca, cb);
    let mut best: Option<(f64, i32, i32)> = None;
    for ty in ty_range {
        for tx in tx_range.clone() {
            let (s, n) = Level::ncc(ca, cb, tx, ty);
            if n >= need && best.is_none_or(|b| s > b.0) {
                best = Some((s, tx, ty));
            }
        }
    }
    let (mut score, mut tx, mut ty) = best?;
    // Finer levels: local search around twice the coarser answer.
    for lvl in (0..top).rev() {
        let (la, lb) = (&pa[lvl], &pb[lvl]);
        let need = min_px(la, lb);
        let (cx, cy) = (2 * tx, 2 * ty);
        let mut local: Option<(f64, i32, i32)> = None;
        for dy in -2..=2 {
            for dx in -2..=2 {
                let (s, n) = Level::ncc(la, lb, cx + dx, cy + dy);
                if n >= need && local.is_none_or(|b| s > b.0) {
                    local = Some((s, cx + dx, cy + dy));
                }
            }
        }
        (score, tx, ty) = local?;
    }
    if score < opts.min_score {
        return None;
    }
    // Sub-pixel: a parabola through the peak and its neighbours on each axis.
    let (la, lb) = (&pa[0], &pb[0]);
    let at = |x: i32, y: i32| Level::ncc(la, lb, x, y).0;
    let vertex = |m: f64, c: f64, p: f64| {
        let d = m - 2.0 * c + p;
        if d < 0.0 && m.is_finite() && p.is_finite() {
            (0.5 * (m - p) / d).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let fx = vertex(at(tx - 1, ty), score, at(tx + 1, ty));
    let fy = vertex(at(tx, ty - 1), score, at(tx, ty + 1));
    Some(Translation {
        tx: f64::from(tx) + fx,
        ty: f64::from(ty) + fy,
        method: Method::Correlation,
        support: score,
    })
}

/// The normalised correlation of the overlap of a and b with b placed at
/// (tx, ty) rounded to whole pixels: how well a registration lines the two up
/// (a tear or a ghost shows as a low value). `None` without enough overlap.
pub fn overlap_correlation(a: &Warped, b: &Warped, tx: f64, ty: f64) -> Option<f64> {
    let (la, lb) = (Level::of(a), Level::of(b));
    let (s, n) = Level::ncc(&la, &lb, tx.round() as i32, ty.round() as i32);
    (n >= 16 && s.is_finite()).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Gray;

    fn smooth(w: u32, h: u32, x0: f64, y0: f64) -> Warped {
        let px = (0..h)
            .flat_map(|y| {
                (0..w).map(move |x| {
                    let (x, y) = (f64::from(x) + x0, f64::from(y) + y0);
                    (128.0 + 60.0 * (x / 23.0).sin() * (y / 31.0).cos() + 30.0 * (x / 57.0).cos())
                        as u8
                })
            })
            .collect();
        Warped {
            image: Gray::new(w, h, px).unwrap(),
            mask: Gray::filled(w, h, 255).unwrap(),
            u0: 0.0,
            r0: 0.0,
            scale: 100.0,
            focal: 100.0,
        }
    }

    #[test]
    fn finds_a_known_shift_of_a_smooth_image() {
        // b shows the scene 70 columns right and 3 rows down of a: b's pixel
        // (u, v) is a's (u + 70, v + 3).
        let a = smooth(200, 120, 0.0, 0.0);
        let b = smooth(200, 120, 70.0, 3.0);
        let t = correlation_translation(&a, &b, None, &CorrelationOptions::default()).unwrap();
        assert!(
            (t.tx - 70.0).abs() < 0.3 && (t.ty - 3.0).abs() < 0.3,
            "{t:?}"
        );
        assert!(t.support > 0.95);
        let g = correlation_translation(&a, &b, Some((60.0, 0.0)), &CorrelationOptions::default());
        assert!((g.unwrap().tx - 70.0).abs() < 0.3);
    }

    #[test]
    fn flat_images_do_not_register() {
        let flat = Warped {
            image: Gray::filled(100, 60, 90).unwrap(),
            mask: Gray::filled(100, 60, 255).unwrap(),
            u0: 0.0,
            r0: 0.0,
            scale: 1.0,
            focal: 1.0,
        };
        assert!(
            correlation_translation(&flat, &flat, None, &CorrelationOptions::default()).is_none()
        );
    }
}
