use serde::{Deserialize, Serialize};

use crate::Feature;

/// The signature of a place (Section 2.3 of the paper): the constellation of
/// invariant features seen in its panorama, each with its bearing and descriptor,
/// together with the place's identity in the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signature {
    /// The place's identifier in its map.
    pub id: u32,
    /// A name people read (for a place built from an image: the file name
    /// without its extension).
    pub name: String,
    /// The features of the place's panorama, bearings in the panorama's own frame.
    pub features: Vec<Feature>,
}

impl Signature {
    /// A signature from its parts.
    pub fn new(id: u32, name: impl Into<String>, features: Vec<Feature>) -> Self {
        Self {
            id,
            name: name.into(),
            features,
        }
    }

    /// How many of the features carry a descriptor (only those can be matched).
    pub fn described_features(&self) -> usize {
        self.features
            .iter()
            .filter(|f| f.descriptor.is_some())
            .count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Bearing, Descriptor};

    #[test]
    fn counts_described_features_and_round_trips() {
        let mut described = Feature::at(Bearing::new(0.5, 0.1));
        described.descriptor = Some(Descriptor(vec![1.0, 2.0]));
        let s = Signature::new(
            4,
            "p_4",
            vec![described, Feature::at(Bearing::horizontal(1.0))],
        );
        assert_eq!(s.described_features(), 1);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<Signature>(&json).unwrap(), s);
    }
}
