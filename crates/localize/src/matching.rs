//! Descriptor matching between two signatures: nearest neighbour under the
//! Euclidean distance, Lowe's ratio test and a mutual check.
//!
//! Speed comes from the layout: a set's descriptors are the columns of one
//! contiguous `f32` matrix, and all squared distances between two sets follow
//! from one matrix product, `|a - b|^2 = |a|^2 + |b|^2 - 2 a.b`, done by a
//! blocked, vectorised GEMM (nalgebra's `matrixmultiply`, which picks AVX or
//! FMA at run time). Brute force this way is exact and, for the few hundred
//! features of a panorama, faster than a search tree; large maps are first
//! narrowed down by the vocabulary ([`crate::vocabulary`]).

use cataglyph_core::Feature;
use nalgebra::DMatrix;

use crate::LocalizeError;

/// A set of descriptors of one length, stored for fast matching.
#[derive(Debug, Clone, PartialEq)]
pub struct DescriptorSet {
    /// `dim x len`, one descriptor per column (contiguous).
    columns: DMatrix<f32>,
    /// Squared norm of each descriptor.
    norms: Vec<f32>,
}

impl DescriptorSet {
    /// A set of descriptors, all of length `dim`; an error for a different
    /// length, a non-finite value or `dim == 0`.
    pub fn new<'a>(
        dim: usize,
        descriptors: impl IntoIterator<Item = &'a [f32]>,
    ) -> Result<Self, LocalizeError> {
        if dim == 0 {
            return Err(LocalizeError::EmptyDescriptor);
        }
        let mut flat = Vec::new();
        for (index, d) in descriptors.into_iter().enumerate() {
            if d.len() != dim {
                return Err(LocalizeError::DescriptorLength {
                    index,
                    found: d.len(),
                    expected: dim,
                });
            }
            if !d.iter().all(|v| v.is_finite()) {
                return Err(LocalizeError::NonFiniteDescriptor { index });
            }
            flat.extend_from_slice(d);
        }
        let columns = DMatrix::from_vec(dim, flat.len() / dim, flat);
        let norms = columns.column_iter().map(|c| c.norm_squared()).collect();
        Ok(Self { columns, norms })
    }

    /// The descriptors of `features` that have one, with the index of each
    /// one's feature; the length is the first descriptor's (`None` when no
    /// feature has a descriptor).
    pub fn from_features(
        features: &[Feature],
    ) -> Result<Option<(Self, Vec<usize>)>, LocalizeError> {
        Self::from_features_at(features, 0..features.len())
    }

    /// [`Self::from_features`] among the features at `indices` only, in
    /// that order (an index past the end is skipped); the indices returned
    /// are into `features`.
    pub fn from_features_at(
        features: &[Feature],
        indices: impl IntoIterator<Item = usize>,
    ) -> Result<Option<(Self, Vec<usize>)>, LocalizeError> {
        let described: Vec<(usize, &[f32])> = indices
            .into_iter()
            .filter_map(|i| {
                let d = features.get(i)?.descriptor.as_ref()?;
                Some((i, d.0.as_slice()))
            })
            .collect();
        let Some(&(_, first)) = described.first() else {
            return Ok(None);
        };
        let set = Self::new(first.len(), described.iter().map(|(_, d)| *d))?;
        Ok(Some((set, described.iter().map(|(i, _)| *i).collect())))
    }

    /// Number of descriptors.
    pub fn len(&self) -> usize {
        self.columns.ncols()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Length of each descriptor.
    pub fn dim(&self) -> usize {
        self.columns.nrows()
    }

    /// Descriptor `i`.
    pub fn get(&self, i: usize) -> &[f32] {
        let d = self.dim();
        &self.columns.as_slice()[i * d..(i + 1) * d]
    }
}

/// The squared Euclidean distance of two slices of one length, summed in eight
/// independent lanes so that the compiler can vectorise it (a single running
/// sum of floats cannot be reordered, so it would stay scalar).
pub fn squared_distance(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    cataglyph_core::lanes::lane_sum(a, b, |x, y| (x - y) * (x - y))
}

/// Settings of [`match_descriptors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchConfig {
    /// Lowe's ratio: a match is kept when its distance is below `ratio` times
    /// the distance to the second nearest neighbour (Lowe 2004 uses 0.8).
    pub ratio: f32,
    /// Keep a match only when each descriptor is the other's nearest neighbour.
    pub mutual: bool,
}

impl Default for MatchConfig {
    fn default() -> Self {
        Self {
            ratio: 0.8,
            mutual: true,
        }
    }
}

/// A match between descriptor `query` of the first set and `train` of the
/// second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Index in the first set.
    pub query: usize,
    /// Index in the second set.
    pub train: usize,
    /// Euclidean distance between the two descriptors.
    pub distance: f32,
}

/// Columns of the second set per GEMM block: bounds the distance block's memory
/// (`len(a) x BLOCK` floats) for large sets.
const BLOCK: usize = 1024;

/// The matches from `a` to `b` that pass the ratio test (and the mutual check
/// when asked), in the order of `a`. Sets of different descriptor lengths, or
/// an empty set, have no matches.
pub fn match_descriptors(a: &DescriptorSet, b: &DescriptorSet, config: &MatchConfig) -> Vec<Match> {
    let (n, m) = (a.len(), b.len());
    if n == 0 || m == 0 || a.dim() != b.dim() {
        return Vec::new();
    }
    let rows = a.columns.transpose();
    // For each descriptor of a: the nearest and second nearest squared distance
    // in b, and the nearest's index; for each descriptor of b: its nearest in a.
    let mut best_a = vec![(f32::INFINITY, f32::INFINITY, 0usize); n];
    let mut best_b = vec![(f32::INFINITY, 0usize); m];
    let mut block = DMatrix::<f32>::zeros(n, BLOCK.min(m));
    for j0 in (0..m).step_by(BLOCK) {
        let width = BLOCK.min(m - j0);
        if block.ncols() != width {
            block = DMatrix::zeros(n, width);
        }
        block.gemm(1.0, &rows, &b.columns.columns(j0, width), 0.0);
        for (k, col) in block.column_iter().enumerate() {
            let j = j0 + k;
            let nb = b.norms[j];
            let mut nearest = (f32::INFINITY, 0usize);
            for (i, &dot) in col.iter().enumerate() {
                // Rounding can make the expanded form slightly negative.
                let d2 = (a.norms[i] + nb - 2.0 * dot).max(0.0);
                if d2 < nearest.0 {
                    nearest = (d2, i);
                }
                let e = &mut best_a[i];
                if d2 < e.0 {
                    *e = (d2, e.0, j);
                } else if d2 < e.1 {
                    e.1 = d2;
                }
            }
            best_b[j] = nearest;
        }
    }
    let ratio2 = config.ratio * config.ratio;
    best_a
        .iter()
        .enumerate()
        .filter(|(_, (d1, d2, _))| *d1 < ratio2 * *d2 || d2.is_infinite())
        .filter(|(i, (_, _, j))| !config.mutual || best_b[*j].1 == *i)
        .map(|(i, (d1, _, j))| Match {
            query: i,
            train: *j,
            distance: d1.sqrt(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{random_set, set};
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The matches by the definition: distances one by one.
    fn brute_force(a: &[Vec<f32>], b: &[Vec<f32>], config: &MatchConfig) -> Vec<(usize, usize)> {
        let dist = squared_distance;
        let nearest = |x: &[f32], set: &[Vec<f32>]| {
            let mut d: Vec<(f32, usize)> = set
                .iter()
                .enumerate()
                .map(|(j, y)| (dist(x, y), j))
                .collect();
            d.sort_by(|p, q| p.0.total_cmp(&q.0));
            d
        };
        a.iter()
            .enumerate()
            .filter_map(|(i, x)| {
                let d = nearest(x, b);
                let pass = d.len() < 2 || d[0].0 < config.ratio * config.ratio * d[1].0;
                let mutual = !config.mutual || nearest(&b[d[0].1], a)[0].1 == i;
                (pass && mutual).then_some((i, d[0].1))
            })
            .collect()
    }

    #[test]
    fn noisy_copies_match_their_originals() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let a = random_set(&mut rng, 300, 128);
        // b: a shuffled noisy copy of the first 200, plus 100 others.
        let mut b: Vec<Vec<f32>> = a[..200]
            .iter()
            .map(|d| d.iter().map(|v| v + rng.gen_range(-8.0..8.0f32)).collect())
            .collect();
        b.extend(random_set(&mut rng, 100, 128));
        b.reverse();
        let matches = match_descriptors(&set(&a), &set(&b), &MatchConfig::default());
        assert_eq!(matches.len(), 200);
        assert!(matches.iter().all(|m| m.train == 299 - m.query));
    }

    #[test]
    fn blocks_agree_with_the_definition() {
        // More than one GEMM block in b.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let a = random_set(&mut rng, 40, 16);
        let b = random_set(&mut rng, BLOCK + 300, 16);
        for config in [
            MatchConfig::default(),
            MatchConfig {
                ratio: 0.95,
                mutual: false,
            },
        ] {
            let got: Vec<_> = match_descriptors(&set(&a), &set(&b), &config)
                .iter()
                .map(|m| (m.query, m.train))
                .collect();
            assert_eq!(got, brute_force(&a, &b, &config));
        }
    }

    #[test]
    fn bad_sets_are_errors_and_mismatched_sets_do_not_match() {
        let ok = [1.0f32, 2.0];
        assert_eq!(
            DescriptorSet::new(2, [&ok[..], &[1.0][..]]),
            Err(LocalizeError::DescriptorLength {
                index: 1,
                found: 1,
                expected: 2
            })
        );
        assert_eq!(
            DescriptorSet::new(2, [&[f32::NAN, 0.0][..]]),
            Err(LocalizeError::NonFiniteDescriptor { index: 0 })
        );
        assert_eq!(
            DescriptorSet::new(0, []),
            Err(LocalizeError::EmptyDescriptor)
        );
        let two = DescriptorSet::new(2, [&ok[..]]).unwrap();
        let three = DescriptorSet::new(3, [&[1.0, 2.0, 3.0][..]]).unwrap();
        assert!(match_descriptors(&two, &three, &MatchConfig::default()).is_empty());
        let empty = DescriptorSet::new(2, []).unwrap();
        assert!(match_descriptors(&two, &empty, &MatchConfig::default()).is_empty());
    }

    proptest! {
        #[test]
        fn lane_sum_is_the_squared_distance(a in proptest::collection::vec(-100.0f32..100.0, 0..40), shift in -5.0f32..5.0) {
            let b: Vec<f32> = a.iter().map(|v| v + shift * (v.abs() + 1.0).ln()).collect();
            let plain: f32 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
            prop_assert!((squared_distance(&a, &b) - plain).abs() <= 1e-3 * (1.0 + plain));
        }

        #[test]
        fn matches_equal_the_definition(seed in 0u64..500, n in 1usize..30, m in 1usize..30) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = random_set(&mut rng, n, 8);
            let b = random_set(&mut rng, m, 8);
            let config = MatchConfig::default();
            let got: Vec<_> = match_descriptors(&set(&a), &set(&b), &config).iter().map(|m| (m.query, m.train)).collect();
            prop_assert_eq!(got, brute_force(&a, &b, &config));
        }
    }
}
