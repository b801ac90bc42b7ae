use serde::{Deserialize, Serialize};

use crate::Bearing;

/// A local region descriptor (SIFT: 128 values), compared by Euclidean distance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Descriptor(pub Vec<f32>);

impl Descriptor {
    /// The squared Euclidean distance to another descriptor of the same length;
    /// `None` when the lengths differ.
    pub fn distance_squared(&self, other: &Descriptor) -> Option<f32> {
        (self.0.len() == other.0.len()).then(|| {
            self.0
                .iter()
                .zip(&other.0)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        })
    }
}

/// An invariant feature of a panorama, reduced to what navigation needs: where it
/// is seen (its [`Bearing`]), how large it is, and, for localisation, what it
/// looks like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    /// Direction from the camera towards the feature.
    pub bearing: Bearing,
    /// Angular size of the region, radians (0 where unknown).
    pub scale: f64,
    /// The region's descriptor, where one was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descriptor: Option<Descriptor>,
    /// How strongly the detector saw it, where that was measured (the
    /// stability model's attributes: see `cataglyph_features::stability`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength: Option<Strength>,
}

/// What the detector saw of a feature beyond its place and size: the
/// image's contrast over the region and the detector's own response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Strength {
    /// Standard deviation of the grey values over the region's ellipse,
    /// in units of the full grey range (0 to 1; a uniform region is 0).
    pub contrast: f64,
    /// The detector's response: DoG's contrast at the extremum; 0 for MSER,
    /// whose regions OpenCV reports without a stability figure.
    pub response: f64,
}

impl Feature {
    /// A feature with a bearing only (no size, no descriptor).
    pub fn at(bearing: Bearing) -> Self {
        Self {
            bearing,
            scale: 0.0,
            descriptor: None,
            strength: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptor_distance() {
        let a = Descriptor(vec![0.0, 1.0, 2.0]);
        let b = Descriptor(vec![1.0, 1.0, 0.0]);
        assert_eq!(a.distance_squared(&b), Some(5.0));
        assert_eq!(a.distance_squared(&Descriptor(vec![0.0])), None);
    }

    #[test]
    fn feature_json_omits_missing_descriptor() {
        let f = Feature::at(Bearing::horizontal(0.5));
        let s = serde_json::to_string(&f).unwrap();
        assert!(!s.contains("descriptor"));
        assert_eq!(serde_json::from_str::<Feature>(&s).unwrap(), f);
    }
}
