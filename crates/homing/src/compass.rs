//! The image-difference compass (Zeil, Hofmann and Chahl 2003; Labrosse
//! 2006): a view rotated against a reference view differs least at the
//! rotation between them, and near the reference place that minimum stays
//! where it is while the robot moves a little. Over the compact strips of two
//! panoramas ([`Strip`]) it gives the heading of the current view relative to
//! the reference, with no feature and no matching.
//!
//! Each strip is normalised first (zero mean, unit deviation over its cells),
//! so that a change of light by a gain and an offset does not move the
//! minimum; the difference at each whole-column rotation is the mean squared
//! difference over the cells both strips cover, and a parabola through the
//! minimum and its two neighbours places it between columns.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::lanes::dot;
use cataglyph_core::{Strip, StripSpec};
use thiserror::Error;

/// Share of the cells that both strips must cover at a rotation for it to
/// count.
const MIN_OVERLAP: f64 = 0.3;

/// The rotation of least difference between two views.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripRotation {
    /// Heading of the current view minus that of the reference, radians,
    /// counter-clockwise, in `(-pi, pi]`.
    pub rotation: f64,
    /// The mean squared difference there (normalised strips: 0 for the same
    /// view, about 2 for unrelated ones).
    pub difference: f64,
    /// How much deeper the minimum is than the typical rotation: one minus
    /// the difference over the median difference of all rotations. Near 0 the
    /// views are unrelated (or featureless) and the rotation means nothing.
    pub distinctness: f64,
}

/// Why two strips give no rotation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CompassError {
    /// Strips of different shapes.
    #[error(
        "the strips differ in shape ({a:?} against {b:?}): they were made by different settings"
    )]
    Shapes {
        /// The current view's.
        a: StripSpec,
        /// The reference's.
        b: StripSpec,
    },
    /// A strip without contrast: a blank view.
    #[error("a strip has no contrast (a blank or black view)")]
    NoContrast,
    /// The strips share too few cells at every rotation.
    #[error("the strips share too few cells to compare")]
    NoOverlap,
}

/// The strip's cells normalised to zero mean and unit deviation, NaN kept.
fn normalised(strip: &Strip) -> Result<Vec<f32>, CompassError> {
    let valid: Vec<f64> = strip
        .cells()
        .iter()
        .filter(|v| !v.is_nan())
        .map(|&v| f64::from(v))
        .collect();
    if valid.len() < 2 {
        return Err(CompassError::NoContrast);
    }
    let n = valid.len() as f64;
    let mean = valid.iter().sum::<f64>() / n;
    let sd = (valid.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    // Less than a grey level of deviation is no picture.
    if sd < 1.0 {
        return Err(CompassError::NoContrast);
    }
    Ok(strip
        .cells()
        .iter()
        .map(|&v| ((f64::from(v) - mean) / sd) as f32)
        .collect())
}

/// One normalised strip as the correlation wants it: values (0 where there
/// is none), their squares, and the mask of cells with a value; each row of
/// the reference twice over, so that a rotation is a contiguous slice.
struct Prepared {
    value: Vec<f32>,
    square: Vec<f32>,
    mask: Vec<f32>,
    /// Every cell has a value.
    full: bool,
}

impl Prepared {
    fn new(cells: &[f32], columns: usize, rows: usize, doubled: bool) -> Self {
        let repeat = if doubled { 2 } else { 1 };
        let mut p = Prepared {
            value: Vec::with_capacity(cells.len() * repeat),
            square: Vec::with_capacity(cells.len() * repeat),
            mask: Vec::with_capacity(cells.len() * repeat),
            full: cells.iter().all(|v| !v.is_nan()),
        };
        for r in 0..rows {
            let row = &cells[r * columns..(r + 1) * columns];
            for _ in 0..repeat {
                for &v in row {
                    let (value, mask) = if v.is_nan() { (0.0, 0.0) } else { (v, 1.0) };
                    p.value.push(value);
                    p.square.push(value * value);
                    p.mask.push(mask);
                }
            }
        }
        p
    }
}

/// The mean squared difference of `a` against `b` rotated by every whole
/// column: `d[s]` compares column `c` of `a` with column `c + s` of `b`,
/// over the cells both cover: `(sum a^2 + sum b^2 - 2 sum a b) / n`, each
/// sum a correlation. `None` where the strips share fewer than
/// [`MIN_OVERLAP`] of the cells.
fn differences(a: &[f32], b: &[f32], columns: usize, rows: usize) -> Vec<Option<f64>> {
    let min = (MIN_OVERLAP * (columns * rows) as f64).ceil().max(1.0);
    let pa = Prepared::new(a, columns, rows, false);
    let pb = Prepared::new(b, columns, rows, true);
    let full = pa.full && pb.full;
    let (total_a, total_b): (f32, f32) =
        (pa.square.iter().sum(), pb.square.iter().sum::<f32>() / 2.0);
    (0..columns)
        .map(|s| {
            let (mut n, mut sa, mut sb, mut x) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
            for r in 0..rows {
                let ra = r * columns..(r + 1) * columns;
                let rb = 2 * r * columns + s..2 * r * columns + s + columns;
                x += dot(&pa.value[ra.clone()], &pb.value[rb.clone()]);
                if !full {
                    n += dot(&pa.mask[ra.clone()], &pb.mask[rb.clone()]);
                    sa += dot(&pa.square[ra.clone()], &pb.mask[rb.clone()]);
                    sb += dot(&pa.mask[ra], &pb.square[rb]);
                }
            }
            if full {
                n = (columns * rows) as f32;
                sa = total_a;
                sb = total_b;
            }
            let n = f64::from(n.round());
            (n >= min).then(|| (f64::from(sa) + f64::from(sb) - 2.0 * f64::from(x)).max(0.0) / n)
        })
        .collect()
}

/// The heading of the view `current` relative to the view `reference`: the
/// rotation of least image difference (see the module's documentation).
pub fn strip_rotation(current: &Strip, reference: &Strip) -> Result<StripRotation, CompassError> {
    if current.spec() != reference.spec() {
        return Err(CompassError::Shapes {
            a: current.spec(),
            b: reference.spec(),
        });
    }
    let spec = current.spec();
    let (columns, rows) = (spec.columns as usize, spec.rows as usize);
    let a = normalised(current)?;
    let b = normalised(reference)?;
    let d = differences(&a, &b, columns, rows);
    let (best, &low) = d
        .iter()
        .enumerate()
        .filter_map(|(s, v)| v.as_ref().map(|v| (s, v)))
        .min_by(|x, y| x.1.total_cmp(y.1))
        .ok_or(CompassError::NoOverlap)?;
    let mut all: Vec<f64> = d.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    let median = all[all.len() / 2];
    // The parabola through the minimum and its neighbours.
    let left = d[(best + columns - 1) % columns];
    let right = d[(best + 1) % columns];
    let offset = match (left, right) {
        (Some(l), Some(r)) => {
            let curvature = l - 2.0 * low + r;
            if curvature > 0.0 {
                (0.5 * (l - r) / curvature).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    Ok(StripRotation {
        rotation: wrap_pi((best as f64 + offset) * spec.column_step()),
        difference: low,
        distinctness: if median > 0.0 {
            1.0 - low / median
        } else {
            0.0
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::TAU;

    /// A strip of a smooth random-looking scene seen at `heading`: the
    /// scene's value at world azimuth phi is a sum of sines.
    fn view(spec: StripSpec, heading: f64, gain: f32, offset: f32) -> Strip {
        let step = spec.column_step();
        let cells = (0..spec.rows)
            .flat_map(|r| {
                (0..spec.columns).map(move |c| {
                    let phi = heading + f64::from(c) * step;
                    let v = 100.0
                        + 40.0 * (3.0 * phi).sin()
                        + 25.0 * (7.0 * phi + 1.0 + f64::from(r) * 0.2).cos()
                        + 15.0 * (13.0 * phi + 2.0).sin();
                    v as f32 * gain + offset
                })
            })
            .collect();
        Strip::from_cells(spec, cells).unwrap()
    }

    proptest! {
        #[test]
        fn the_rotation_of_least_difference_is_the_heading_difference(
            here in 0.0..TAU,
            there in 0.0..TAU,
            gain in 0.5f32..1.5,
            offset in -30f32..30.0,
        ) {
            let spec = StripSpec::default();
            let r = strip_rotation(&view(spec, here, gain, offset), &view(spec, there, 1.0, 0.0))
                .unwrap();
            let error = wrap_pi(r.rotation - (here - there)).abs();
            // Sub-column interpolation: well under a column (one degree).
            prop_assert!(error < 0.25f64.to_radians(), "error {} deg", error.to_degrees());
            prop_assert!(r.distinctness > 0.9);
        }
    }

    #[test]
    fn cells_without_value_are_left_out() {
        // A mirror's strip: the top rows and scattered cells empty.
        let spec = StripSpec::default();
        let with_holes = |s: Strip| {
            let cells = s
                .cells()
                .iter()
                .enumerate()
                .map(|(i, &v)| if i < 720 || i % 7 == 0 { f32::NAN } else { v })
                .collect();
            Strip::from_cells(spec, cells).unwrap()
        };
        let here = with_holes(view(spec, 1.0, 0.8, 10.0));
        let there = with_holes(view(spec, -0.3, 1.0, 0.0));
        let r = strip_rotation(&here, &there).unwrap();
        assert!(
            wrap_pi(r.rotation - 1.3).abs() < 0.25f64.to_radians(),
            "{}",
            r.rotation.to_degrees()
        );
    }

    #[test]
    fn blank_and_mismatched_strips_are_errors() {
        let spec = StripSpec::default();
        let blank = Strip::from_cells(spec, vec![50.0; 360 * 12]).unwrap();
        let good = view(spec, 0.0, 1.0, 0.0);
        assert_eq!(
            strip_rotation(&blank, &good).unwrap_err(),
            CompassError::NoContrast
        );
        let other = StripSpec {
            columns: 180,
            ..spec
        };
        assert!(matches!(
            strip_rotation(&view(other, 0.0, 1.0, 0.0), &good),
            Err(CompassError::Shapes { .. })
        ));
        let mut holes = vec![f32::NAN; 360 * 12];
        holes[..100].copy_from_slice(&good.cells()[..100]);
        let sparse = Strip::from_cells(spec, holes).unwrap();
        assert_eq!(
            strip_rotation(&sparse, &good).unwrap_err(),
            CompassError::NoOverlap
        );
    }
}
