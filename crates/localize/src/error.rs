use cataglyph_core::PlaceId;
use thiserror::Error;

/// What can go wrong when localising: data that does not fit together (a map's
/// descriptors of different lengths, a query without descriptors) or a stored
/// vocabulary that does not decode.
#[derive(Debug, Error, PartialEq)]
pub enum LocalizeError {
    /// A descriptor's length differs from the others'.
    #[error("descriptor {index} has {found} values where the others have {expected}")]
    DescriptorLength {
        /// Position of the descriptor in its set.
        index: usize,
        /// Its length.
        found: usize,
        /// The length of the set.
        expected: usize,
    },
    /// A descriptor holds a NaN or an infinity.
    #[error("descriptor {index} has a value that is not a finite number")]
    NonFiniteDescriptor {
        /// Position of the descriptor in its set.
        index: usize,
    },
    /// A descriptor of length zero.
    #[error("descriptors of length zero cannot be matched")]
    EmptyDescriptor,
    /// The place recognizer was given no place.
    #[error("the map has no place to localise against")]
    NoPlaces,
    /// Two places share an id.
    #[error("two places have the id {0}")]
    DuplicatePlace(PlaceId),
    /// A setting out of its range.
    #[error("invalid setting: {0}")]
    InvalidConfig(String),
    /// Vocabulary bytes that are not a vocabulary this version can read.
    #[error("the vocabulary does not decode: {0}")]
    BadVocabulary(String),
}
