//! Features that are one image region detected twice, and the rule that
//! keeps one of each group.

use crate::Feature;

/// Features that are one image region detected twice: MSER reports a region
/// at several thresholds of its nested family, with nearly the same centre,
/// size and descriptor. Such twins defeat Lowe's ratio test (the second
/// nearest descriptor is the twin of the nearest), so a true match is lost;
/// on the rendered robot lab, keeping one of each doubles the matches
/// between neighbouring places.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Duplicates {
    /// Bearings closer than this are one place in the image, radians.
    pub angle: f64,
    /// Angular sizes within this ratio of each other are one size.
    pub scale_ratio: f64,
}

impl Default for Duplicates {
    fn default() -> Self {
        Self {
            angle: 0.2f64.to_radians(),
            scale_ratio: 1.5,
        }
    }
}

impl Duplicates {
    /// The features with every later duplicate of an earlier one left out.
    pub fn distinct(&self, features: &[Feature]) -> Vec<Feature> {
        self.kept(features, |f| f)
            .into_iter()
            .map(|i| features[i].clone())
            .collect()
    }

    /// The indices, ascending, of the items that [`Self::distinct`] keeps:
    /// each item's feature by `feature` (for features carried with more, such
    /// as their image regions).
    pub fn kept<T>(&self, items: &[T], feature: impl Fn(&T) -> &Feature) -> Vec<usize> {
        use std::collections::HashMap;
        let cell = self.angle.max(1e-9);
        let key = |f: &Feature| {
            (
                (f.bearing.azimuth / cell).floor() as i64,
                (f.bearing.elevation / cell).floor() as i64,
            )
        };
        let columns = (std::f64::consts::TAU / cell).ceil() as i64;
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        let mut kept: Vec<usize> = Vec::with_capacity(items.len());
        for (index, item) in items.iter().enumerate() {
            let f = feature(item);
            let (ka, ke) = key(f);
            let v = f.bearing.to_unit_vector();
            let twin = (-1..=1).any(|da| {
                (-1..=1).any(|de| {
                    grid.get(&((ka + da).rem_euclid(columns), ke + de))
                        .is_some_and(|ids| {
                            ids.iter().any(|&i| {
                                let k = feature(&items[i]);
                                let (a, b) = (k.scale.max(f.scale), k.scale.min(f.scale));
                                k.bearing.to_unit_vector().angle(&v) < self.angle
                                    && a <= b * self.scale_ratio
                            })
                        })
                })
            });
            if !twin {
                grid.entry((ka.rem_euclid(columns), ke))
                    .or_default()
                    .push(index);
                kept.push(index);
            }
        }
        kept
    }
}

#[cfg(test)]
mod duplicate_tests {
    use super::*;
    use crate::Bearing;

    fn at(az_deg: f64, el_deg: f64, scale: f64) -> Feature {
        Feature {
            bearing: Bearing::new(az_deg.to_radians(), el_deg.to_radians()),
            scale,
            strength: None,
            descriptor: None,
        }
    }

    #[test]
    fn twins_go_and_distinct_features_stay() {
        let d = Duplicates::default();
        let features = [
            at(10.0, 0.0, 0.02),
            // The same region a threshold later: a twin.
            at(10.05, 0.05, 0.025),
            // Same place, clearly larger: another region of the family.
            at(10.0, 0.0, 0.05),
            // Elsewhere.
            at(10.5, 0.0, 0.02),
            // Across the seam from 359.95 degrees.
            at(359.95, 1.0, 0.02),
            at(0.05, 1.0, 0.021),
        ];
        let kept = d.distinct(&features);
        let az: Vec<f64> = kept
            .iter()
            .map(|f| (f.bearing.azimuth.to_degrees() * 100.0).round() / 100.0)
            .collect();
        assert_eq!(az, [10.0, 10.0, 10.5, 359.95]);
        assert!(d.distinct(&[]).is_empty());
    }
}
