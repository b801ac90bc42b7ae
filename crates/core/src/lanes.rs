//! Sums over pairs of `f32` slices in eight independent lanes, so that the
//! compiler can vectorise them: a single running sum of floats cannot be
//! reordered, so it would stay scalar. Descriptor distances and strip
//! correlations are such sums.

/// `sum f(a[i], b[i])` over two slices of one length (the longer one's
/// excess is ignored), in eight lanes.
#[inline]
pub fn lane_sum(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(&x, &y)| f(x, y))
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            lanes[k] += f(x[k], y[k]);
        }
    }
    lanes.iter().sum::<f32>() + tail
}

/// The dot product of two slices, in eight lanes.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    lane_sum(a, b, |x, y| x * y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_sum_what_a_loop_sums() {
        let a: Vec<f32> = (0..21).map(|i| i as f32 * 0.5).collect();
        let b: Vec<f32> = (0..21).map(|i| 3.0 - i as f32).collect();
        let plain: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - plain).abs() < 1e-3);
        assert_eq!(
            lane_sum(&a[..3], &b[..3], |x, y| x + y),
            0.0 + 3.0 + 0.5 + 2.0 + 1.0 + 1.0
        );
    }
}
