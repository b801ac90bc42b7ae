//! A visual vocabulary to shortlist places before geometric verification.
//!
//! Matching a panorama place by place costs one descriptor product and one
//! RANSAC per place: too slow for a map of thousands. A vocabulary tree
//! (Nistér and Stewénius 2006) quantises descriptors into words by hierarchical
//! k-means over the map's own descriptors; an inverted index keeps, per word,
//! the places that contain it with their tf-idf weights. A query's word vector
//! is scored against every place through the index (only places sharing a word
//! are touched) and the best `k` go on to verification.
//!
//! Weights: `tf-idf = (count of the word in the place / words in the place) *
//! ln(places / places with the word)`, each vector L1-normalised; the score of
//! two vectors is `sum min(q_w, d_w)`, which is `1 - |q - d|_1 / 2`, in [0, 1].

//!
//! - [`tree`]: the vocabulary tree, its training and its byte format;
//! - [`index`]: the inverted index and the shortlist.

pub mod index;
pub mod tree;

pub use index::InvertedIndex;
pub use tree::{Vocabulary, VocabularyConfig, FORMAT};
