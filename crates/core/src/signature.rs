use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Feature;

/// The identifier of a place in its map: the map's row id, written as the
/// bare number (in files, JSON and messages, where a `#` before it marks an
/// id rather than a name).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default,
)]
#[serde(transparent)]
pub struct PlaceId(pub u32);

impl fmt::Display for PlaceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl FromStr for PlaceId {
    type Err = std::num::ParseIntError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.parse().map(PlaceId)
    }
}

/// The signature of a place (Section 2.3 of the paper): the constellation of
/// invariant features seen in its panorama, each with its bearing and descriptor,
/// together with the place's identity in the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signature {
    /// The place's identifier in its map.
    pub id: PlaceId,
    /// A name people read (for a place built from an image: the file name
    /// without its extension).
    pub name: String,
    /// The features of the place's panorama, bearings in the panorama's own frame.
    pub features: Vec<Feature>,
}

impl Signature {
    /// A signature from its parts.
    pub fn new(id: PlaceId, name: impl Into<String>, features: Vec<Feature>) -> Self {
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
            PlaceId(4),
            "p_4",
            vec![described, Feature::at(Bearing::horizontal(1.0))],
        );
        assert_eq!(s.described_features(), 1);
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.starts_with(r#"{"id":4,"#), "{json}");
        assert_eq!(serde_json::from_str::<Signature>(&json).unwrap(), s);
    }

    #[test]
    fn place_ids_read_and_print_as_bare_numbers() {
        assert_eq!("17".parse::<PlaceId>(), Ok(PlaceId(17)));
        assert!("#17".parse::<PlaceId>().is_err());
        assert!("-1".parse::<PlaceId>().is_err());
        assert_eq!(format!("#{}", PlaceId(17)), "#17");
    }
}
