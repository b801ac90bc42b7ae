//! The inverted index of a map's places over a vocabulary: tf-idf weights and
//! the shortlist of the places most like a query.

use rayon::prelude::*;

use super::Vocabulary;
use crate::matching::DescriptorSet;
use crate::LocalizeError;

/// A weighted word vector, L1-normalised: `(word, weight)` sorted by word.
type WordVector = Vec<(u32, f32)>;

/// The inverted index of a map's places over a vocabulary.
#[derive(Debug, Clone)]
pub struct InvertedIndex {
    vocabulary: Vocabulary,
    /// `ln(places / places with the word)` per word.
    idf: Vec<f32>,
    /// Per word: the places containing it and its weight in each.
    postings: Vec<Vec<(u32, f32)>>,
    places: usize,
}

impl InvertedIndex {
    /// The index of places given by their descriptor sets, in order (place `i`
    /// of the index is `places[i]`). Quantising runs in parallel.
    pub fn new(vocabulary: Vocabulary, places: &[&DescriptorSet]) -> Result<Self, LocalizeError> {
        if let Some(p) = places
            .iter()
            .find(|p| !p.is_empty() && p.dim() != vocabulary.dim())
        {
            return Err(LocalizeError::DescriptorLength {
                index: 0,
                found: p.dim(),
                expected: vocabulary.dim(),
            });
        }
        let words: Vec<Vec<u32>> = places
            .par_iter()
            .map(|p| vocabulary.quantize_set(p))
            .collect();
        let mut df = vec![0u32; vocabulary.words()];
        for w in &words {
            let mut u = w.clone();
            u.sort_unstable();
            u.dedup();
            for x in u {
                df[x as usize] += 1;
            }
        }
        let n = places.len().max(1) as f32;
        let idf: Vec<f32> = df
            .iter()
            .map(|&d| if d == 0 { 0.0 } else { (n / d as f32).ln() })
            .collect();
        let mut postings = vec![Vec::new(); vocabulary.words()];
        for (p, w) in words.iter().enumerate() {
            for (word, weight) in weigh(w, &idf) {
                postings[word as usize].push((p as u32, weight));
            }
        }
        Ok(Self {
            vocabulary,
            idf,
            postings,
            places: places.len(),
        })
    }

    /// The vocabulary of the index.
    pub fn vocabulary(&self) -> &Vocabulary {
        &self.vocabulary
    }

    /// The similarity (in [0, 1]) of the query to every indexed place, by place.
    pub fn scores(&self, query: &DescriptorSet) -> Vec<f32> {
        let mut scores = vec![0.0f32; self.places];
        if query.dim() != self.vocabulary.dim() {
            return scores;
        }
        for (word, q) in weigh(&self.vocabulary.quantize_set(query), &self.idf) {
            for &(place, d) in &self.postings[word as usize] {
                scores[place as usize] += q.min(d);
            }
        }
        scores
    }

    /// The `k` best-scoring places (indices into the indexed places), best first;
    /// ties keep the lower index first.
    pub fn shortlist(&self, query: &DescriptorSet, k: usize) -> Vec<usize> {
        let scores = self.scores(query);
        let mut order: Vec<usize> = (0..scores.len()).collect();
        let by_score = |a: &usize, b: &usize| scores[*b].total_cmp(&scores[*a]).then(a.cmp(b));
        if k < order.len() {
            order.select_nth_unstable_by(k, by_score);
            order.truncate(k);
        }
        order.sort_by(by_score);
        order
    }
}

/// The L1-normalised tf-idf vector of a list of words.
fn weigh(words: &[u32], idf: &[f32]) -> WordVector {
    let mut sorted = words.to_vec();
    sorted.sort_unstable();
    let mut v: WordVector = Vec::new();
    for w in sorted {
        match v.last_mut() {
            Some((last, c)) if *last == w => *c += 1.0,
            _ => v.push((w, 1.0)),
        }
    }
    // tf is count / total; the total cancels in the L1 normalisation.
    for (w, c) in v.iter_mut() {
        *c *= idf[*w as usize];
    }
    let sum: f32 = v.iter().map(|(_, c)| *c).sum();
    if sum > 0.0 {
        v.iter_mut().for_each(|(_, c)| *c /= sum);
    }
    v.retain(|(_, c)| *c > 0.0);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{random_set, set};
    use crate::vocabulary::VocabularyConfig;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_index_ranks_the_place_a_query_comes_from_first() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let places: Vec<Vec<Vec<f32>>> = (0..50).map(|_| random_set(&mut rng, 100, 32)).collect();
        let sets: Vec<DescriptorSet> = places.iter().map(|p| set(p)).collect();
        let all: Vec<Vec<f32>> = places.iter().flatten().cloned().collect();
        let vocabulary = Vocabulary::train(
            &set(&all),
            &VocabularyConfig {
                depth: 3,
                ..VocabularyConfig::default()
            },
        )
        .unwrap();
        let index = InvertedIndex::new(vocabulary, &sets.iter().collect::<Vec<_>>()).unwrap();
        for target in [0, 17, 49] {
            // Half the place's features, slightly perturbed, and as many strangers.
            let mut q: Vec<Vec<f32>> = places[target][..50]
                .iter()
                .map(|d| d.iter().map(|x| x + rng.gen_range(-2.0..2.0f32)).collect())
                .collect();
            q.extend(random_set(&mut rng, 50, 32));
            let top = index.shortlist(&set(&q), 5);
            assert_eq!(top.len(), 5);
            assert_eq!(top[0], target);
        }
    }
}
