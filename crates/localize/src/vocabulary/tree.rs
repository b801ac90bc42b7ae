//! The vocabulary tree: hierarchical k-means over a map's descriptors, the
//! quantisation of a descriptor into a word, and the tree's byte format.

use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::matching::{squared_distance, DescriptorSet};
use crate::LocalizeError;

/// How a vocabulary tree is trained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VocabularyConfig {
    /// Children per node (the k of each k-means).
    pub branching: usize,
    /// Levels below the root; at most `branching^depth` words.
    pub depth: usize,
    /// At most this many descriptors (drawn at random) train the tree.
    pub max_training: usize,
    /// Lloyd iterations per k-means.
    pub iterations: usize,
    /// Seed of the sampling and the k-means++ starts.
    pub seed: u64,
}

impl Default for VocabularyConfig {
    fn default() -> Self {
        Self {
            branching: 10,
            depth: 4,
            max_training: 100_000,
            iterations: 8,
            seed: 0x70ca,
        }
    }
}

/// Marks a leaf in [`Vocabulary::first_child`].
const LEAF: u32 = u32::MAX;

/// A vocabulary tree: nodes in breadth-first order, node 0 the root; each inner
/// node's children are consecutive; each leaf is a word.
#[derive(Debug, Clone, PartialEq)]
pub struct Vocabulary {
    dim: usize,
    /// Centre of node `i` at `centres[i * dim..]` (the root's is unused).
    centres: Vec<f32>,
    /// First child of each node, or [`LEAF`].
    first_child: Vec<u32>,
    /// Number of children of each node (0 for a leaf).
    child_count: Vec<u32>,
    /// Word of each node (leaves only; [`LEAF`] for inner nodes).
    word: Vec<u32>,
    words: usize,
}

/// A subtree while training: a centre and its children.
struct Subtree {
    centre: Vec<f32>,
    children: Vec<Subtree>,
}

impl Vocabulary {
    /// Trains a tree on `descriptors` (all of one length). Fewer descriptors than
    /// a node's branching make that node a leaf, so a small map gets a small
    /// vocabulary.
    pub fn train(
        descriptors: &DescriptorSet,
        config: &VocabularyConfig,
    ) -> Result<Self, LocalizeError> {
        if config.branching < 2 || config.depth == 0 || config.iterations == 0 {
            return Err(LocalizeError::InvalidConfig(
                "a vocabulary needs a branching of 2 or more, a depth and an iteration".into(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let n = descriptors.len();
        let chosen: Vec<usize> = if n > config.max_training {
            let mut v = sample(&mut rng, n, config.max_training).into_vec();
            v.sort_unstable();
            v
        } else {
            (0..n).collect()
        };
        let points: Vec<&[f32]> = chosen.iter().map(|&i| descriptors.get(i)).collect();
        let root = grow(
            &points,
            descriptors.dim(),
            config.depth,
            config,
            config.seed,
        );
        Ok(Self::flatten(root, descriptors.dim()))
    }

    /// The breadth-first arrays of a trained tree.
    fn flatten(root: Subtree, dim: usize) -> Self {
        let mut v = Self {
            dim,
            centres: Vec::new(),
            first_child: Vec::new(),
            child_count: Vec::new(),
            word: Vec::new(),
            words: 0,
        };
        let mut queue = std::collections::VecDeque::from([root]);
        // Nodes are numbered in the order they leave the queue; a node's
        // children enter it together, so they get consecutive numbers.
        let mut next = 1u32;
        while let Some(node) = queue.pop_front() {
            v.centres.extend_from_slice(&node.centre);
            if node.children.is_empty() {
                v.first_child.push(LEAF);
                v.child_count.push(0);
                v.word.push(v.words as u32);
                v.words += 1;
            } else {
                v.first_child.push(next);
                v.child_count.push(node.children.len() as u32);
                v.word.push(LEAF);
                next += node.children.len() as u32;
                queue.extend(node.children);
            }
        }
        v
    }

    /// Number of words (leaves).
    pub fn words(&self) -> usize {
        self.words
    }

    /// Length of the descriptors the vocabulary quantises.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The word of a descriptor of length [`Vocabulary::dim`]: the leaf reached
    /// by descending to the nearest child centre at every level.
    pub fn quantize(&self, descriptor: &[f32]) -> u32 {
        let mut node = 0usize;
        while self.first_child[node] != LEAF {
            let first = self.first_child[node] as usize;
            let count = self.child_count[node] as usize;
            node = (first..first + count)
                .map(|c| (squared_distance(self.centre(c), descriptor), c))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map_or(first, |(_, c)| c);
        }
        self.word[node]
    }

    fn centre(&self, node: usize) -> &[f32] {
        &self.centres[node * self.dim..(node + 1) * self.dim]
    }

    /// The words of every descriptor of a set.
    pub fn quantize_set(&self, set: &DescriptorSet) -> Vec<u32> {
        (0..set.len()).map(|i| self.quantize(set.get(i))).collect()
    }
}

/// Grows the subtree of `points` with `levels` levels below it, k-means at each
/// node; children train in parallel, each with its own seed, so the result
/// does not depend on the thread count.
fn grow(
    points: &[&[f32]],
    dim: usize,
    levels: usize,
    config: &VocabularyConfig,
    seed: u64,
) -> Subtree {
    let centre = mean(points, dim);
    if levels == 0 || points.len() < config.branching.max(2) {
        return Subtree {
            centre,
            children: Vec::new(),
        };
    }
    let clusters = kmeans(points, dim, config.branching, config.iterations, seed);
    if clusters.len() < 2 {
        return Subtree {
            centre,
            children: Vec::new(),
        };
    }
    let children = clusters
        .into_par_iter()
        .enumerate()
        .map(|(k, members)| {
            let child_seed = seed
                .wrapping_mul(0x9e37_79b9_7f4a_7c15)
                .wrapping_add(k as u64 + 1);
            grow(&members, dim, levels - 1, config, child_seed)
        })
        .collect();
    Subtree { centre, children }
}

fn mean(points: &[&[f32]], dim: usize) -> Vec<f32> {
    let mut m = vec![0.0f64; dim];
    for p in points {
        for (a, v) in m.iter_mut().zip(p.iter()) {
            *a += f64::from(*v);
        }
    }
    let n = points.len().max(1) as f64;
    m.into_iter().map(|v| (v / n) as f32).collect()
}

/// Lloyd's k-means with a k-means++ start; the non-empty clusters, as lists of
/// their points.
fn kmeans<'a>(
    points: &[&'a [f32]],
    dim: usize,
    k: usize,
    iterations: usize,
    seed: u64,
) -> Vec<Vec<&'a [f32]>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut centres: Vec<Vec<f32>> = vec![points[rng.gen_range(0..points.len())].to_vec()];
    let mut nearest: Vec<f32> = points
        .iter()
        .map(|p| squared_distance(p, &centres[0]))
        .collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().map(|&d| f64::from(d)).sum();
        if total <= 0.0 {
            break; // every point sits on a centre already
        }
        let mut target = rng.gen_range(0.0..total);
        let pick = nearest
            .iter()
            .position(|&d| {
                target -= f64::from(d);
                target <= 0.0
            })
            .unwrap_or(points.len() - 1);
        centres.push(points[pick].to_vec());
        let c = centres.last().expect("just pushed");
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(squared_distance(p, c));
        }
    }
    let mut assignment = vec![0usize; points.len()];
    for _ in 0..iterations {
        let mut changed = false;
        for (a, p) in assignment.iter_mut().zip(points) {
            let best = (0..centres.len())
                .min_by(|&i, &j| {
                    squared_distance(p, &centres[i]).total_cmp(&squared_distance(p, &centres[j]))
                })
                .unwrap_or(0);
            changed |= best != *a;
            *a = best;
        }
        let mut sums = vec![vec![0.0f64; dim]; centres.len()];
        let mut counts = vec![0usize; centres.len()];
        for (a, p) in assignment.iter().zip(points) {
            counts[*a] += 1;
            for (s, v) in sums[*a].iter_mut().zip(p.iter()) {
                *s += f64::from(*v);
            }
        }
        for ((c, s), &n) in centres.iter_mut().zip(&sums).zip(&counts) {
            if n > 0 {
                for (cv, sv) in c.iter_mut().zip(s) {
                    *cv = (sv / n as f64) as f32;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let mut clusters = vec![Vec::new(); centres.len()];
    for (a, p) in assignment.iter().zip(points) {
        clusters[*a].push(*p);
    }
    clusters.retain(|c| !c.is_empty());
    clusters
}

/// Name and version of the vocabulary's byte format: the bytes start with it,
/// and a map stores it beside them.
pub const FORMAT: &str = "CGVOCAB1";

const MAGIC: &[u8] = FORMAT.as_bytes();

impl Vocabulary {
    /// The vocabulary as bytes (little endian): the magic `CGVOCAB1`, the
    /// descriptor length and node count as `u32`, per node its first child and
    /// child count as `u32`, then every node's centre as `f32`.
    pub fn to_bytes(&self) -> Vec<u8> {
        let nodes = self.first_child.len();
        let mut out = Vec::with_capacity(16 + nodes * (8 + 4 * self.dim));
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(self.dim as u32).to_le_bytes());
        out.extend_from_slice(&(nodes as u32).to_le_bytes());
        for (f, c) in self.first_child.iter().zip(&self.child_count) {
            out.extend_from_slice(&f.to_le_bytes());
            out.extend_from_slice(&c.to_le_bytes());
        }
        for v in &self.centres {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }

    /// A vocabulary from [`Vocabulary::to_bytes`]; an error for any bytes that
    /// are not a well-formed tree (wrong tag, lengths, links out of range or
    /// out of breadth-first order, non-finite centres).
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LocalizeError> {
        let bad = |m: &str| LocalizeError::BadVocabulary(m.to_string());
        let rest = bytes
            .strip_prefix(MAGIC)
            .ok_or_else(|| bad("not a Cataglyph vocabulary (wrong tag)"))?;
        let mut words = rest
            .chunks_exact(4)
            .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]));
        let (dim, nodes) = match (words.next(), words.next()) {
            (Some(d), Some(n)) => (d as usize, n as usize),
            _ => return Err(bad("truncated header")),
        };
        if dim == 0 || nodes == 0 {
            return Err(bad("no descriptor length or no nodes"));
        }
        let expected = nodes
            .checked_mul(dim)
            .and_then(|c| c.checked_add(nodes.checked_mul(2)?))
            .and_then(|w| w.checked_add(2))
            .and_then(|w| w.checked_mul(4))
            .ok_or_else(|| bad("sizes overflow"))?;
        if rest.len() != expected {
            return Err(bad(&format!(
                "{} bytes where the header asks for {expected}",
                rest.len()
            )));
        }
        let mut v = Self {
            dim,
            centres: Vec::with_capacity(nodes * dim),
            first_child: Vec::with_capacity(nodes),
            child_count: Vec::with_capacity(nodes),
            word: Vec::with_capacity(nodes),
            words: 0,
        };
        // Breadth-first order: inner nodes' children follow one another with no
        // gap, starting at 1. This makes every node the child of exactly one
        // earlier node, so the tree has no cycle and every node is reachable.
        let mut next = 1u64;
        for i in 0..nodes as u64 {
            if i > 0 && next <= i {
                return Err(bad("a node that no other node links to"));
            }
            let (first, count) = (words.next().unwrap_or(0), words.next().unwrap_or(0));
            if count == 0 {
                if first != LEAF {
                    return Err(bad("a leaf with a child link"));
                }
                v.word.push(v.words as u32);
                v.words += 1;
            } else {
                if u64::from(first) != next {
                    return Err(bad("child links out of breadth-first order"));
                }
                next += u64::from(count);
                v.word.push(LEAF);
            }
            v.first_child.push(first);
            v.child_count.push(count);
        }
        if next != nodes as u64 {
            return Err(bad("child links do not cover the nodes"));
        }
        for w in words {
            let c = f32::from_bits(w);
            if !c.is_finite() {
                return Err(bad("a centre is not finite"));
            }
            v.centres.push(c);
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{random_set, set};
    use proptest::prelude::{any, proptest};

    fn small_config() -> VocabularyConfig {
        VocabularyConfig {
            branching: 4,
            depth: 3,
            ..VocabularyConfig::default()
        }
    }

    #[test]
    fn trains_a_tree_and_round_trips_its_bytes() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let data = set(&random_set(&mut rng, 2000, 16));
        let v = Vocabulary::train(&data, &small_config()).unwrap();
        assert!(v.words() > 16 && v.words() <= 64, "{} words", v.words());
        let back = Vocabulary::from_bytes(&v.to_bytes()).unwrap();
        assert_eq!(back, v);
        // Same seed, same tree.
        assert_eq!(Vocabulary::train(&data, &small_config()).unwrap(), v);
        // A descriptor's word is stable under small noise most of the time.
        let stable = (0..200)
            .filter(|&i| {
                let d = data.get(i);
                let noisy: Vec<f32> = d.iter().map(|x| x + 1.0).collect();
                v.quantize(d) == v.quantize(&noisy)
            })
            .count();
        assert!(stable > 150, "{stable}");
    }

    #[test]
    fn bad_configs_and_bytes_are_errors() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let data = set(&random_set(&mut rng, 100, 8));
        assert!(Vocabulary::train(
            &data,
            &VocabularyConfig {
                branching: 1,
                ..small_config()
            }
        )
        .is_err());
        let bytes = Vocabulary::train(&data, &small_config())
            .unwrap()
            .to_bytes();
        assert!(Vocabulary::from_bytes(&bytes[..bytes.len() - 1]).is_err());
        assert!(Vocabulary::from_bytes(b"CGVOCAB2").is_err());
        let mut nan = bytes.clone();
        let end = nan.len();
        nan[end - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
        assert!(Vocabulary::from_bytes(&nan).is_err());
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..300)) {
            let mut bytes = MAGIC.to_vec();
            bytes.extend(tail.iter());
            let _ = Vocabulary::from_bytes(&bytes);
            let _ = Vocabulary::from_bytes(&tail);
        }

        #[test]
        fn flipped_bytes_never_panic(pos in 0usize..2000, val in any::<u8>()) {
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let data = set(&random_set(&mut rng, 60, 4));
            let mut bytes = Vocabulary::train(&data, &small_config()).unwrap().to_bytes();
            let p = pos % bytes.len();
            bytes[p] = val;
            if let Ok(v) = Vocabulary::from_bytes(&bytes) {
                let _ = v.quantize(&vec![1.0; v.dim()]);
            }
        }
    }
}
