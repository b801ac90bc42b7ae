//! Which features of a map's places are stable: seen again from the places
//! around them. The marks that the stability model
//! ([`cataglyph_core::stability`]) learns from.

use cataglyph_core::{Feature, PlaceId};
use rayon::prelude::*;

use crate::{LocalizeError, PlaceRecognizer};

/// For each of `places` (its id in `recognizer` and its features), whether
/// each feature is stable: the verified geometry of the place's features
/// against at least `min_seen` of its neighbours by `edges` (pairs of
/// places, either way round) explains it ([`PlaceRecognizer::reseen`]: the
/// same descriptor, at a bearing the two views agree on). A place without
/// neighbours has no stable feature.
pub fn stability_marks(
    recognizer: &PlaceRecognizer,
    places: &[(PlaceId, &[Feature])],
    edges: &[(PlaceId, PlaceId)],
    min_seen: usize,
) -> Result<Vec<Vec<bool>>, LocalizeError> {
    places
        .par_iter()
        .map(|&(id, features)| {
            let mut seen = vec![0usize; features.len()];
            let neighbours = edges.iter().filter_map(|&(a, b)| match (a == id, b == id) {
                (true, false) => Some(b),
                (false, true) => Some(a),
                _ => None,
            });
            for n in neighbours {
                for i in recognizer.reseen(features, n)? {
                    seen[i] += 1;
                }
            }
            Ok(seen.into_iter().map(|s| s >= min_seen.max(1)).collect())
        })
        .collect()
}
