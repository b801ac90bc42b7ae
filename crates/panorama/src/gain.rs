//! Gain compensation before blending (Brown & Lowe 2007, "Automatic panoramic
//! image stitching using invariant features", Section 6; what OpenCV's
//! `GainCompensator` does): a camera that changes its gain or exposure from
//! view to view makes every view a multiple of what a fixed camera would give,
//! and the feathered strip shows the views as vertical bands. One gain per
//! view is chosen so that, where two registered views overlap, their mean grey
//! levels agree:
//!
//! ```text
//! e = sum over overlapping pairs (i, j) of
//!     N_ij * ( (g_i m_ij - g_j m_ji)^2 / sigma_n^2
//!            + ((1 - g_i)^2 + (1 - g_j)^2) / (2 sigma_g^2) )
//! ```
//!
//! where `N_ij` is the number of pixels both see and `m_ij` the mean of view
//! i over them (Brown & Lowe's Eq. 29, each unordered pair once); the second
//! term keeps the gains near 1 (without it all gains would be 0). Setting the
//! derivatives to zero is a small symmetric positive definite linear system.
//! Every pair of views that overlaps on the cylinder enters, so a closed
//! 360 degree sweep includes the last-first pair.
//!
//! Untrusted views: a pixel that is clipped (0 or 255), or next to one, in
//! either view of a pair is left out of that pair's means, so a saturated or
//! black region does not bias them; a view with no usable overlap keeps the
//! gain 1; every gain is finite and clamped into `[min_gain, max_gain]`.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::cylinder::Warped;
use crate::sequence::Registration;

/// How the views' gains are compensated before blending.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainOptions {
    /// Estimate and apply one gain per view. Off, every gain is exactly 1
    /// and the strip is the plain blend of the views as they came.
    pub compensate: bool,
    /// Standard deviation of the mean grey level of an overlap, levels
    /// (`sigma_n`; Brown & Lowe take 10).
    pub sigma_noise: f64,
    /// Standard deviation of a gain about 1 (`sigma_g`). Brown & Lowe take
    /// 0.1, which weighs the prior as much as the overlaps' mismatch at a
    /// mean level of 100 and recovers only part of a gain difference; 1
    /// leaves the prior to fix the overall level, nearly alone.
    pub sigma_gain: f64,
    /// Pairs that share fewer usable pixels than this are not used.
    pub min_overlap: usize,
    /// Smallest gain applied.
    pub min_gain: f64,
    /// Largest gain applied.
    pub max_gain: f64,
}

impl Default for GainOptions {
    fn default() -> Self {
        Self {
            compensate: true,
            sigma_noise: 10.0,
            sigma_gain: 1.0,
            min_overlap: 100,
            min_gain: 0.25,
            max_gain: 4.0,
        }
    }
}

impl GainOptions {
    /// No compensation: the views blended as they came.
    pub fn off() -> Self {
        Self {
            compensate: false,
            ..Self::default()
        }
    }
}

/// What two views show of the part of the turn both see.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overlap {
    /// The first view's index.
    pub a: usize,
    /// The second view's index.
    pub b: usize,
    /// Pixels both see, neither of them clipped (`N_ab`).
    pub pixels: usize,
    /// Mean grey level of view a over them (`m_ab`).
    pub mean_a: f64,
    /// Mean grey level of view b over them (`m_ba`).
    pub mean_b: f64,
}

/// The pixels of a cylinder image that say something about the scene: seen
/// by the camera, and neither they nor their eight neighbours clipped (a
/// pixel beside a clipped one is interpolated from it).
fn usable(w: &Warped) -> Vec<bool> {
    let (width, height) = (w.image.width() as usize, w.image.height() as usize);
    let (px, mask) = (w.image.pixels(), w.mask.pixels());
    let clean: Vec<bool> = px
        .iter()
        .zip(mask)
        .map(|(&v, &m)| m != 0 && (1..=254).contains(&v))
        .collect();
    // The 3 x 3 neighbourhood: along each row, then down each column.
    let near = |i: usize, n: usize| i.saturating_sub(1)..(i + 2).min(n);
    let along: Vec<bool> = clean
        .chunks(width)
        .flat_map(|row| (0..width).map(move |u| row[near(u, width)].iter().all(|&c| c)))
        .collect();
    (0..width * height)
        .map(|i| near(i / width, height).all(|r| along[r * width + i % width]))
        .collect()
}

/// Where view `b`'s cylinder image lies relative to view `a`'s on the strip,
/// whole pixels: pixel (u, r) of a is pixel (u + dx, r + dy) of b.
fn offset(reg: &Registration, a: usize, b: usize) -> (i64, i64) {
    let w = f64::from(reg.width);
    // Column c of the strip is at theta = c / scale + pan in each view.
    let dx = ((reg.pans[b] - reg.pans[a]) * reg.scale()).rem_euclid(w);
    let dx = if dx > w / 2.0 { dx - w } else { dx };
    let dy = reg.rows[a] - reg.rows[b];
    (dx.round() as i64, dy.round() as i64)
}

/// The overlap of views `a` and `b` (their cylinder images `wa`, `wb`, and
/// which of their pixels are usable) at the offset `(dx, dy)`; `None` where
/// they share no usable pixel.
fn overlap(
    (a, wa, ua): (usize, &Warped, &[bool]),
    (b, wb, ub): (usize, &Warped, &[bool]),
    (dx, dy): (i64, i64),
) -> Option<Overlap> {
    let (wa_w, wa_h) = (i64::from(wa.image.width()), i64::from(wa.image.height()));
    let (wb_w, wb_h) = (i64::from(wb.image.width()), i64::from(wb.image.height()));
    let (u0, u1) = (0.max(-dx), wa_w.min(wb_w - dx));
    let (r0, r1) = (0.max(-dy), wa_h.min(wb_h - dy));
    if u0 >= u1 || r0 >= r1 {
        return None;
    }
    let (pa, pb) = (wa.image.pixels(), wb.image.pixels());
    let (mut n, mut sa, mut sb) = (0usize, 0u64, 0u64);
    for r in r0..r1 {
        let (row_a, row_b) = (r * wa_w, (r + dy) * wb_w + dx);
        for u in u0..u1 {
            // In both images: u0 >= -dx and r0 >= -dy.
            let (ia, ib) = ((row_a + u) as usize, (row_b + u) as usize);
            if ua[ia] && ub[ib] {
                n += 1;
                sa += u64::from(pa[ia]);
                sb += u64::from(pb[ib]);
            }
        }
    }
    (n > 0).then(|| Overlap {
        a,
        b,
        pixels: n,
        mean_a: sa as f64 / n as f64,
        mean_b: sb as f64 / n as f64,
    })
}

/// The overlaps of every pair of views placed by `reg`, `warped` being the
/// views projected onto its cylinder ([`crate::cylinder::warp`] at
/// `reg.scale()`), in order of (a, b), a < b.
pub fn overlaps(warped: &[Warped], reg: &Registration) -> Vec<Overlap> {
    let n = warped.len().min(reg.pans.len()).min(reg.rows.len());
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
        .collect();
    let usable: Vec<Vec<bool>> = warped[..n].par_iter().map(usable).collect();
    pairs
        .into_par_iter()
        .filter_map(|(a, b)| {
            overlap(
                (a, &warped[a], &usable[a]),
                (b, &warped[b], &usable[b]),
                offset(reg, a, b),
            )
        })
        .collect()
}

/// The gains of `views` views that minimise the error of the module's
/// formula over `overlaps`: finite, clamped into the options' range, 1 for
/// a view without a usable overlap (and for all of them when a sigma is not
/// positive; a range that makes no sense is the default one).
pub fn solve_gains(views: usize, overlaps: &[Overlap], opts: &GainOptions) -> Vec<f64> {
    let ones = vec![1.0; views];
    let (sn2, sg2) = (opts.sigma_noise.powi(2), opts.sigma_gain.powi(2));
    if !(sn2.is_finite() && sn2 > 0.0 && sg2.is_finite() && sg2 > 0.0) {
        return ones;
    }
    let mut a = DMatrix::<f64>::zeros(views, views);
    // One pixel's worth of prior on every view: a view without an overlap
    // keeps its gain of 1 and the system stays positive definite.
    let mut b = DVector::<f64>::from_element(views, 1.0 / sg2);
    for i in 0..views {
        a[(i, i)] = 1.0 / sg2;
    }
    for o in overlaps {
        let usable = o.a != o.b
            && o.a < views
            && o.b < views
            && o.pixels >= opts.min_overlap.max(1)
            && o.mean_a.is_finite()
            && o.mean_b.is_finite();
        if !usable {
            continue;
        }
        let n = o.pixels as f64;
        let (i, j) = (o.a, o.b);
        // d e / d g_i = 0: the terms of the pair (i, j) in row i, and in row j.
        a[(i, i)] += n * (2.0 * o.mean_a * o.mean_a / sn2 + 1.0 / sg2);
        a[(j, j)] += n * (2.0 * o.mean_b * o.mean_b / sn2 + 1.0 / sg2);
        a[(i, j)] -= n * 2.0 * o.mean_a * o.mean_b / sn2;
        a[(j, i)] -= n * 2.0 * o.mean_a * o.mean_b / sn2;
        b[i] += n / sg2;
        b[j] += n / sg2;
    }
    let Some(g) = a.cholesky().map(|c| c.solve(&b)) else {
        return ones;
    };
    let (lo, hi) =
        if opts.min_gain > 0.0 && opts.min_gain <= opts.max_gain && opts.max_gain.is_finite() {
            (opts.min_gain, opts.max_gain)
        } else {
            let d = GainOptions::default();
            (d.min_gain, d.max_gain)
        };
    g.iter()
        .map(|&v| if v.is_finite() { v.clamp(lo, hi) } else { 1.0 })
        .collect()
}

/// One gain per view of `reg` (all exactly 1 when `opts.compensate` is
/// off), from the overlaps of the views' cylinder images `warped`.
pub fn estimate_gains(warped: &[Warped], reg: &Registration, opts: &GainOptions) -> Vec<f64> {
    let views = reg.pans.len();
    if !opts.compensate {
        return vec![1.0; views];
    }
    solve_gains(views, &overlaps(warped, reg), opts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cylinder::warp;
    use crate::{Gray, Pinhole};
    use proptest::prelude::*;

    /// Five views round a ring of 600 columns, one every 120 columns (each
    /// 172 wide on the cylinder), the scene a smooth wave along the turn,
    /// each view multiplied by its gain.
    fn ring(gains: [f64; 5]) -> (Vec<Warped>, Registration) {
        let (w, n) = (600.0, gains.len());
        let scale = w / std::f64::consts::TAU;
        let cam = Pinhole::new(240, 40, scale).unwrap();
        let reg = Registration {
            camera: cam,
            width: w as u32,
            pans: (0..n).map(|k| k as f64 * 120.0 / scale).collect(),
            rows: vec![0.0; n],
            links: vec![],
            closed: true,
            loop_error: Some(0.0),
            gains: vec![1.0; n],
        };
        let warped = gains
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let px = (0..40 * 240)
                    .map(|i| {
                        // Strip column of this pixel: views run clockwise.
                        let theta = ((f64::from(i % 240) - cam.cx) / cam.fx).atan();
                        let c = theta * scale - 120.0 * k as f64;
                        let scene = 120.0 + 60.0 * (c * std::f64::consts::TAU / w).sin();
                        (g * scene).round().clamp(0.0, 255.0) as u8
                    })
                    .collect();
                warp(&Gray::new(240, 40, px).unwrap(), &cam, scale).unwrap()
            })
            .collect();
        (warped, reg)
    }

    #[test]
    fn known_gains_come_back_up_to_one_scale() {
        let truth = [0.7, 1.0, 1.4, 0.9, 1.2];
        let (warped, reg) = ring(truth);
        let ov = overlaps(&warped, &reg);
        // Each view with its neighbours, the last with the first across
        // column 0 too.
        let pairs: Vec<(usize, usize)> = ov.iter().map(|o| (o.a, o.b)).collect();
        assert_eq!(pairs, vec![(0, 1), (0, 4), (1, 2), (2, 3), (3, 4)]);
        let g = estimate_gains(&warped, &reg, &GainOptions::default());
        let c: Vec<f64> = g.iter().zip(truth).map(|(g, t)| g * t).collect();
        for v in &c {
            assert!((v / c[0] - 1.0).abs() < 0.01, "{g:?} -> {c:?}");
        }
        assert_eq!(
            estimate_gains(&warped, &reg, &GainOptions::off()),
            vec![1.0; 5]
        );
    }

    #[test]
    fn brown_and_lowe_prior_recovers_only_part_of_the_gains() {
        let truth = [0.7, 1.0, 1.4, 0.9, 1.2];
        let (warped, reg) = ring(truth);
        let strong = GainOptions {
            sigma_gain: 0.1,
            ..GainOptions::default()
        };
        let g = estimate_gains(&warped, &reg, &strong);
        let ratio = (g[0] * truth[0]) / (g[2] * truth[2]);
        assert!(ratio < 0.9, "{g:?}");
    }

    #[test]
    fn untrusted_views_give_sane_gains() {
        // A black view and a saturated one: no usable pixel, gain 1; their
        // neighbours still agree with each other.
        let truth = [0.0, 10.0, 1.4, 0.9, 1.2];
        let (warped, reg) = ring(truth);
        let g = estimate_gains(&warped, &reg, &GainOptions::default());
        assert_eq!(&g[..2], &[1.0, 1.0]);
        assert!((g[2] * 1.4 / (g[3] * 0.9) - 1.0).abs() < 0.01, "{g:?}");
        // No overlap at all: two views 191 columns apart, 172 wide.
        let mut far = reg.clone();
        far.pans = vec![0.0, 2.0];
        let few = overlaps(&warped[2..4], &far);
        assert!(few.is_empty(), "{few:?}");
        assert_eq!(solve_gains(2, &few, &GainOptions::default()), vec![1.0; 2]);
        // Nonsense options and statistics.
        let bad = GainOptions {
            sigma_noise: f64::NAN,
            ..GainOptions::default()
        };
        assert_eq!(estimate_gains(&warped, &reg, &bad), vec![1.0; 5]);
        let wild = [Overlap {
            a: 0,
            b: 1,
            pixels: 1000,
            mean_a: 250.0,
            mean_b: 1.0,
        }];
        let g = solve_gains(2, &wild, &GainOptions::default());
        assert!(g.iter().all(|v| (0.25..=4.0).contains(v)), "{g:?}");
    }

    proptest! {
        #[test]
        fn any_statistics_give_finite_clamped_gains(
            stats in prop::collection::vec((0usize..6, 0usize..6, 0usize..100_000, -1e3f64..1e3, -1e3f64..1e3), 0..20),
            sigma_noise in -5.0f64..50.0, sigma_gain in -1.0f64..5.0,
        ) {
            let ov: Vec<Overlap> = stats
                .iter()
                .map(|&(a, b, pixels, mean_a, mean_b)| Overlap { a, b, pixels, mean_a, mean_b })
                .collect();
            let opts = GainOptions { sigma_noise, sigma_gain, ..GainOptions::default() };
            let g = solve_gains(5, &ov, &opts);
            prop_assert_eq!(g.len(), 5);
            prop_assert!(g.iter().all(|v| (0.25..=4.0).contains(v)), "{:?}", g);
        }
    }
}
