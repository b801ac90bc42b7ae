//! Views at different gains (the paper's camera changes its gain from view to
//! view): every view of a sequence the other tests stitch is multiplied by a
//! known gain (seeded, 0.6 to 1.5, clipped at 255 like a camera), and the
//! views are stitched with gain compensation and without it, beside the
//! stitch of the views as they were. The gains must come back up to one
//! scale, and the step across every seam must be that of the unmodified
//! views with compensation, several times it without.

mod common;

use std::f64::consts::{PI, TAU};
use std::ops::Range;

use cataglyph_core::Pose2;
use cataglyph_panorama::blend::{compose, Blend};
use cataglyph_panorama::cylinder::warp;
use cataglyph_panorama::gain::estimate_gains;
use cataglyph_panorama::stitch::register_sequence;
use cataglyph_panorama::{
    stitch, GainOptions, Gray, Panorama, Pinhole, Registration, StitchOptions,
};
use cataglyph_render::{presets, Scene, Supersample, TextureSearch};
use common::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One gain per view, uniform in [0.6, 1.5), from `seed`.
fn known_gains(views: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..views).map(|_| rng.gen_range(0.6..1.5)).collect()
}

/// The views as a camera at those gains would have taken them.
fn at_gains(views: &[Gray], gains: &[f64]) -> Vec<Gray> {
    views
        .iter()
        .zip(gains)
        .map(|(v, g)| {
            let px = v
                .pixels()
                .iter()
                .map(|&p| (g * f64::from(p)).round().min(255.0) as u8)
                .collect();
            Gray::new(v.width(), v.height(), px).unwrap()
        })
        .collect()
}

/// The worst relative error of recovered gains against the gains the views
/// were taken at, up to one scale: each recovered gain times its true gain
/// should be the same number for every view.
fn gain_error(recovered: &[f64], truth: &[f64]) -> f64 {
    let c: Vec<f64> = recovered.iter().zip(truth).map(|(g, t)| g * t).collect();
    let scale = (c.iter().map(|v| v.ln()).sum::<f64>() / c.len() as f64).exp();
    c.iter()
        .map(|v| (v / scale - 1.0).abs())
        .fold(0.0, f64::max)
}

/// Mean absolute step in grey level across the seams of a hard-seam strip
/// (`Blend::Seam`: the most central view wins, so every seam lies halfway
/// between successive views, the last and the first too when the loop is
/// closed), over `rows`: the mean over seams and rows of |P(c + 1) - P(c)|,
/// the seam between columns c and c + 1.
fn seam_step(pano: &Panorama, rows: Range<u32>) -> f64 {
    let reg = &pano.registration;
    let n = reg.pans.len();
    let pairs = (0..n - 1)
        .map(|k| (k, k + 1))
        .chain(reg.closed.then_some((n - 1, 0)));
    let w = i64::from(reg.width);
    let at = |c: i64, y: u32| f64::from(pano.image.get(c.rem_euclid(w) as u32, y).unwrap());
    let (mut sum, mut count) = (0.0, 0usize);
    for (a, b) in pairs {
        // Column c looks at theta = c / scale + pan in each view: the two
        // are equally central at c = -(pan_a + pan_b) / 2 * scale.
        let half = ((reg.pans[b] - reg.pans[a] + PI).rem_euclid(TAU) - PI) / 2.0;
        let c = (-(reg.pans[a] + half) * reg.scale()).floor() as i64;
        for y in rows.clone() {
            sum += (at(c + 1, y) - at(c, y)).abs();
            count += 1;
        }
    }
    sum / count as f64
}

/// What a sequence at known gains gives.
struct Measured {
    /// Gains recovered from the views as they were (should be near 1).
    unmodified_gains: Vec<f64>,
    /// Worst error of the recovered gains, up to one scale.
    error: f64,
    /// The same with Brown & Lowe's prior (sigma_g = 0.1).
    error_strong_prior: f64,
    /// Seam steps over each region of rows: unmodified, at gains without
    /// compensation, at gains with it.
    steps: Vec<(&'static str, [f64; 3])>,
    /// Feathered strips: unmodified, without, with compensation.
    feathered: [Gray; 3],
}

/// Stitches `views`, and the views at gains from `seed`, with and without
/// compensation; seam steps over every region, given as the share of the
/// strip's rows from the top where it starts and ends.
fn measure(
    views: &[Gray],
    cam: &Pinhole,
    seed: u64,
    regions: &[(&'static str, Range<f64>)],
    name: &str,
) -> Measured {
    let truth = known_gains(views.len(), seed);
    let gained = at_gains(views, &truth);
    let on = StitchOptions::default();
    let off = StitchOptions {
        gain: GainOptions::off(),
        ..on
    };
    let plain = register_sequence(views, cam, None, &off).unwrap();
    let unmodified_gains = register_sequence(views, cam, None, &on).unwrap().gains;
    let with = register_sequence(&gained, cam, None, &on).unwrap();
    let without = register_sequence(&gained, cam, None, &off).unwrap();
    assert!(plain.closed && with.closed, "{name}: the loop should close");
    // The switch touches the gains and nothing else.
    assert_eq!(with.pans, without.pans);
    assert_eq!(without.gains, vec![1.0; views.len()]);
    let strong = GainOptions {
        sigma_gain: 0.1,
        ..GainOptions::default()
    };
    let strong_gains = register_sequence(&gained, cam, None, &StitchOptions { gain: strong, ..on })
        .unwrap()
        .gains;
    let runs = [(views, &plain), (&gained, &without), (&gained, &with)];
    let strip = |blend| runs.map(|(v, r)| compose(v, r.clone(), blend).unwrap());
    let seams = strip(Blend::Seam);
    let rows = f64::from(seams[0].image.height());
    let steps = regions
        .iter()
        .map(|(what, share)| {
            let rows = (share.start * rows).round() as u32..(share.end * rows).round() as u32;
            (*what, [0, 1, 2].map(|i| seam_step(&seams[i], rows.clone())))
        })
        .collect();
    let m = Measured {
        error: gain_error(&with.gains, &truth),
        error_strong_prior: gain_error(&strong_gains, &truth),
        unmodified_gains,
        steps,
        feathered: strip(Blend::Feather).map(|p| p.image),
    };
    eprintln!(
        "{name}: {} views at gains {:.2}..{:.2}; recovered up to one scale within {:.2} % \
         (with Brown & Lowe's sigma_g = 0.1: {:.1} %); the unmodified views' gains {:.4}..{:.4}",
        views.len(),
        truth.iter().copied().fold(f64::INFINITY, f64::min),
        truth.iter().copied().fold(0.0, f64::max),
        100.0 * m.error,
        100.0 * m.error_strong_prior,
        m.unmodified_gains
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
        m.unmodified_gains.iter().copied().fold(0.0, f64::max),
    );
    for (what, [plain, without, with]) in &m.steps {
        eprintln!(
            "{name}: seam step over {what}: unmodified views {plain:.2}, at gains without \
             compensation {without:.2}, with {with:.2} grey levels"
        );
    }
    m
}

/// The checks of the module's header.
fn check(m: &Measured, name: &str) {
    assert!(m.error < 0.03, "{name}: gains off by {}", m.error);
    assert!(
        m.unmodified_gains.iter().all(|g| (g - 1.0).abs() < 0.02),
        "{name}: {:?}",
        m.unmodified_gains
    );
    for &(what, [plain, without, with]) in &m.steps {
        assert!(
            with < 1.2 * plain + 0.5,
            "{name}, {what}: with compensation {with}, unmodified {plain}"
        );
        assert!(
            without > 3.0 * with,
            "{name}, {what}: without compensation {without}, with {with}"
        );
    }
}

/// The three feathered strips one above the other (unmodified, without
/// compensation, with it), 8 white rows between them.
fn stacked(strips: &[Gray; 3]) -> Gray {
    let w = strips[0].width();
    let mut px = Vec::new();
    for (i, s) in strips.iter().enumerate() {
        if i > 0 {
            px.resize(px.len() + 8 * w as usize, 255u8);
        }
        px.extend_from_slice(s.pixels());
    }
    let h = (px.len() / w as usize) as u32;
    Gray::new(w, h, px).unwrap()
}

#[test]
fn rendered_views_at_known_gains() {
    // The views of `rendered.rs`: robot-lab at (7.5, 4), 18 views of 640 x
    // 480, 60 degrees, 20 degree steps; the sky is the top of the strip.
    let scene = Scene::new(
        &presets::load("robot-lab").unwrap(),
        &TextureSearch::standard(None),
    )
    .unwrap();
    let pose = Pose2::new(7.5, 4.0, 0.0);
    let k = Pinhole::from_hfov(640, 480, 60f64.to_radians());
    let views: Vec<Gray> = pans_deg(0.0, 20.0, 18)
        .iter()
        .map(|p| {
            scene
                .render_pinhole(&pose, 1.0, p.to_radians(), 0.0, &k, Supersample::DEFAULT)
                .unwrap()
        })
        .collect();
    let cam = Pinhole::with_principal_point(640, 480, k.fx, k.cx, k.cy).unwrap();
    let regions = [("the sky (top tenth)", 0.0..0.1), ("all rows", 0.0..1.0)];
    let m = measure(&views, &cam, 16, &regions, "robot-lab");
    save(&stacked(&m.feathered), "gain", "robot-lab-gains");
    check(&m, "robot-lab");
}

/// The views of `real.rs`: grossmugl, 18 views of 320 x 240, f = 300,
/// principal point 20 rows from the top, 20 degree steps.
fn grossmugl_views() -> (Vec<Gray>, Pinhole) {
    let src = grossmugl();
    let cam = Pinhole::with_principal_point(320, 240, 300.0, 159.5, 20.0).unwrap();
    let views = pans_deg(0.0, 20.0, 18)
        .iter()
        .map(|p| src.view(&cam, p.to_radians()))
        .collect();
    (views, cam)
}

#[test]
fn real_views_at_known_gains() {
    // grossmugl's sky is black (the landscape's transparent sky), the same
    // at any gain: all rows count.
    let (views, cam) = grossmugl_views();
    let m = measure(&views, &cam, 16, &[("all rows", 0.0..1.0)], "grossmugl");
    save(&stacked(&m.feathered), "gain", "grossmugl-gains");
    check(&m, "grossmugl");
}

#[test]
fn untrusted_views_give_sane_gains() {
    // grossmugl's views placed as they register, then one of them black,
    // one saturated (eight times as bright, clipped nearly everywhere) and
    // one partly saturated (2.5 times as bright, its bright half clipped).
    let (mut views, cam) = grossmugl_views();
    let reg = register_sequence(&views, &cam, None, &StitchOptions::default()).unwrap();
    views[3] = Gray::filled(320, 240, 0).unwrap();
    views[9] = at_gains(&views[9..10], &[8.0]).remove(0);
    views[13] = at_gains(&views[13..14], &[2.5]).remove(0);
    let warped: Vec<_> = views
        .iter()
        .map(|v| warp(v, &cam, reg.scale()).unwrap())
        .collect();
    let opts = GainOptions::default();
    let gains = estimate_gains(&warped, &reg, &opts);
    eprintln!("black view 3, saturated view 9, view 13 at 2.5: gains {gains:.3?}");
    assert!(gains
        .iter()
        .all(|g| g.is_finite() && (opts.min_gain..=opts.max_gain).contains(g)));
    // Nothing usable in the black view nor in the saturated one: they keep
    // 1. The others agree with each other, and the unclipped part of the
    // partly saturated one gives its gain relative to them.
    assert_eq!(gains[3], 1.0);
    assert_eq!(gains[9], 1.0);
    let others: Vec<f64> = (0..18)
        .filter(|i| ![3, 9, 13].contains(i))
        .map(|i| gains[i])
        .collect();
    let level = others.iter().sum::<f64>() / others.len() as f64;
    assert!(
        others.iter().all(|g| (g / level - 1.0).abs() < 0.01),
        "{others:?}"
    );
    let partly = gains[13] * 2.5 / level - 1.0;
    eprintln!(
        "the view at 2.5: gain off by {:.2} % relative to the others",
        100.0 * partly
    );
    assert!(partly.abs() < 0.03, "{gains:?}");
    let pano = compose(&views, Registration { gains, ..reg }, Blend::Feather).unwrap();
    assert_eq!(pano.image.width(), pano.registration.width);
    // A sequence with a black view does not register: one error, no panic.
    let e = stitch(&views, &cam, None, &StitchOptions::default()).unwrap_err();
    assert!(e.to_string().contains("do not overlap"), "{e}");
}
