//! Which features of a panorama are stable: the paper's future work of
//! rejecting spurious features before the ALV is taken.
//!
//! A map marks each feature of a place as *stable* when it is seen again from
//! the place's neighbours (a verified match: the same descriptor at a bearing
//! that the two views' geometry explains). A live panorama cannot be matched
//! that way, so a small model predicts the mark from the feature's own
//! attributes ([`attributes`]: its angular size, elevation, contrast and the
//! detector's response): logistic regression ([`StabilityModel::fit`]),
//! stored in the map beside the marks.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::Feature;

/// The names of the model's attributes, in the order of [`attributes`].
pub const ATTRIBUTE_NAMES: [&str; ATTRIBUTES] = [
    "log_size",
    "elevation",
    "elevation_squared",
    "contrast",
    "response",
];

/// The number of attributes a feature is described by.
pub const ATTRIBUTES: usize = 5;

/// The smallest angular size the logarithm is taken of, radians (a feature
/// of unknown size, 0, counts as this small).
const MIN_SIZE: f64 = 1e-4;

/// Ridge penalty on the standardised weights (not the intercept): keeps the
/// fit finite when the marks are separable by one attribute.
const RIDGE: f64 = 1.0;

/// Newton steps of the fit at most; it stops earlier once the step is tiny.
const NEWTON_STEPS: usize = 50;

/// The attributes of `f`, in the order of [`ATTRIBUTE_NAMES`]: the natural
/// logarithm of its angular size (radians), its elevation (radians) and its
/// square (a band of elevations can be the stable one), its contrast and
/// the detector's response. `None` for a feature without a
/// [`Strength`](crate::Strength) (a map made before strengths were stored).
pub fn attributes(f: &Feature) -> Option<[f64; ATTRIBUTES]> {
    let s = f.strength?;
    let e = f.bearing.elevation;
    Some([f.scale.max(MIN_SIZE).ln(), e, e * e, s.contrast, s.response])
}

/// What stops a fit or a prediction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilityError {
    /// Nothing to learn from.
    #[error("no marked feature to learn stability from")]
    NoSamples,
    /// A feature without the attributes the model needs.
    #[error("a feature has no strength (contrast, response): the map was made before features carried one; rebuild it")]
    NoStrength,
    /// A stored model of other attributes than this build's.
    #[error("the stability model uses the attributes {found:?}, this build {expected:?}: rebuild the map")]
    OtherAttributes {
        /// The stored model's.
        found: Vec<String>,
        /// This build's.
        expected: Vec<String>,
    },
    /// A stored model with a non-finite or degenerate number.
    #[error("the stability model is invalid: {0}")]
    Invalid(String),
}

/// A logistic model of a feature's stability from its [`attributes`]:
/// `p = 1 / (1 + exp(-(bias + sum_k weights[k] * (a_k - mean[k]) / spread[k])))`;
/// stable when `p >= threshold`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityModel {
    /// The attribute names it was fitted on ([`ATTRIBUTE_NAMES`]).
    pub attributes: Vec<String>,
    /// Mean of each attribute over the training features.
    pub mean: Vec<f64>,
    /// Standard deviation of each attribute (1 where it did not vary: its
    /// weight is then 0).
    pub spread: Vec<f64>,
    /// Weight of each standardised attribute.
    pub weights: Vec<f64>,
    /// The intercept.
    pub bias: f64,
    /// The probability at and above which a feature counts as stable.
    pub threshold: f64,
    /// How the model does on the features it was fitted on.
    pub training: Confusion,
}

/// How a model's predictions compare with marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Confusion {
    /// Marked stable, predicted stable.
    pub true_stable: u64,
    /// Marked unstable, predicted stable.
    pub false_stable: u64,
    /// Marked unstable, predicted unstable.
    pub true_unstable: u64,
    /// Marked stable, predicted unstable.
    pub false_unstable: u64,
}

impl Confusion {
    /// Every feature counted.
    pub fn total(&self) -> u64 {
        self.true_stable + self.false_stable + self.true_unstable + self.false_unstable
    }

    /// The share predicted as marked (1 for no feature).
    pub fn accuracy(&self) -> f64 {
        match self.total() {
            0 => 1.0,
            n => (self.true_stable + self.true_unstable) as f64 / n as f64,
        }
    }

    /// Of the features predicted stable, the share marked stable (1 when
    /// none is predicted stable).
    pub fn precision(&self) -> f64 {
        match self.true_stable + self.false_stable {
            0 => 1.0,
            n => self.true_stable as f64 / n as f64,
        }
    }

    /// The share of the features marked stable (0 for no feature).
    pub fn marked_share(&self) -> f64 {
        match self.total() {
            0 => 0.0,
            n => (self.true_stable + self.false_unstable) as f64 / n as f64,
        }
    }
}

impl StabilityModel {
    /// Fits the model to `samples` (a feature and its mark) by Newton's
    /// method on the ridge-penalised log-likelihood, the attributes
    /// standardised first. Marks of one class only give a model that
    /// predicts that class for every feature. An error for no sample or a
    /// feature without a strength.
    pub fn fit<'a>(
        samples: impl IntoIterator<Item = (&'a Feature, bool)>,
    ) -> Result<Self, StabilityError> {
        let mut rows: Vec<[f64; ATTRIBUTES]> = Vec::new();
        let mut marks: Vec<bool> = Vec::new();
        for (f, stable) in samples {
            rows.push(attributes(f).ok_or(StabilityError::NoStrength)?);
            marks.push(stable);
        }
        let n = rows.len();
        if n == 0 {
            return Err(StabilityError::NoSamples);
        }
        let mut mean = vec![0.0; ATTRIBUTES];
        for r in &rows {
            for k in 0..ATTRIBUTES {
                mean[k] += r[k] / n as f64;
            }
        }
        let mut spread = vec![0.0; ATTRIBUTES];
        for r in &rows {
            for k in 0..ATTRIBUTES {
                spread[k] += (r[k] - mean[k]).powi(2) / n as f64;
            }
        }
        // An attribute that does not vary (MSER's response) gets weight 0.
        let varies: Vec<bool> = spread.iter().map(|&v| v > 1e-18).collect();
        for (s, &v) in spread.iter_mut().zip(&varies) {
            *s = if v { s.sqrt() } else { 1.0 };
        }
        let dims = 1 + ATTRIBUTES;
        let x = DMatrix::from_fn(n, dims, |i, k| match k {
            0 => 1.0,
            k if varies[k - 1] => (rows[i][k - 1] - mean[k - 1]) / spread[k - 1],
            _ => 0.0,
        });
        let y = DVector::from_fn(n, |i, _| if marks[i] { 1.0 } else { 0.0 });
        let stable = marks.iter().filter(|&&m| m).count() as f64;
        // Start at the marks' base rate (the exact fit of one class, smoothed).
        let mut w = DVector::zeros(dims);
        w[0] = ((stable + 0.5) / (n as f64 - stable + 0.5)).ln();
        if stable > 0.0 && stable < n as f64 {
            let penalty =
                DMatrix::from_fn(dims, dims, |a, b| if a == b && a > 0 { RIDGE } else { 0.0 });
            for _ in 0..NEWTON_STEPS {
                let p = (&x * &w).map(sigmoid);
                let mut gradient = x.transpose() * (&p - &y);
                let mut penalised = w.clone();
                penalised[0] = 0.0;
                gradient += RIDGE * penalised;
                let weights = p.map(|v| (v * (1.0 - v)).max(1e-12));
                let mut hessian = penalty.clone();
                for i in 0..n {
                    let row = x.row(i);
                    hessian += weights[i] * row.transpose() * row;
                }
                let Some(step) = hessian.cholesky().map(|c| c.solve(&gradient)) else {
                    break;
                };
                w -= &step;
                if step.amax() < 1e-9 {
                    break;
                }
            }
        }
        let mut model = Self {
            attributes: ATTRIBUTE_NAMES.iter().map(|s| s.to_string()).collect(),
            mean,
            spread,
            weights: w.iter().skip(1).copied().collect(),
            bias: w[0],
            threshold: 0.5,
            training: Confusion::default(),
        };
        model.training = model.confusion_of(&rows, &marks);
        Ok(model)
    }

    /// Checks a stored model: this build's attributes, finite numbers,
    /// positive spreads, a threshold in (0, 1).
    pub fn validate(&self) -> Result<(), StabilityError> {
        if self.attributes != ATTRIBUTE_NAMES {
            return Err(StabilityError::OtherAttributes {
                found: self.attributes.clone(),
                expected: ATTRIBUTE_NAMES.iter().map(|s| s.to_string()).collect(),
            });
        }
        let lengths = [self.mean.len(), self.spread.len(), self.weights.len()];
        if lengths != [ATTRIBUTES; 3] {
            return Err(StabilityError::Invalid(format!(
                "{lengths:?} values where {ATTRIBUTES} are needed"
            )));
        }
        let numbers = self.mean.iter().chain(&self.weights).chain([&self.bias]);
        if !numbers.into_iter().all(|v| v.is_finite()) {
            return Err(StabilityError::Invalid("a number is not finite".into()));
        }
        if !self.spread.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(StabilityError::Invalid(
                "a spread is not a positive number".into(),
            ));
        }
        if !(self.threshold > 0.0 && self.threshold < 1.0) {
            return Err(StabilityError::Invalid(format!(
                "threshold {} is not in (0, 1)",
                self.threshold
            )));
        }
        Ok(())
    }

    /// The probability that `f` is stable; `None` without a strength.
    pub fn probability(&self, f: &Feature) -> Option<f64> {
        attributes(f).map(|a| self.probability_of(&a))
    }

    /// Whether the model calls `f` stable; `None` without a strength.
    pub fn is_stable(&self, f: &Feature) -> Option<bool> {
        self.probability(f).map(|p| p >= self.threshold)
    }

    /// The features of `features` the model calls stable, in their order;
    /// an error when one has no strength.
    pub fn stable<'a>(&self, features: &'a [Feature]) -> Result<Vec<&'a Feature>, StabilityError> {
        let mut out = Vec::with_capacity(features.len());
        for f in features {
            if self.is_stable(f).ok_or(StabilityError::NoStrength)? {
                out.push(f);
            }
        }
        Ok(out)
    }

    /// How the model's predictions compare with `samples`' marks.
    pub fn confusion<'a>(
        &self,
        samples: impl IntoIterator<Item = (&'a Feature, bool)>,
    ) -> Result<Confusion, StabilityError> {
        let mut rows = Vec::new();
        let mut marks = Vec::new();
        for (f, m) in samples {
            rows.push(attributes(f).ok_or(StabilityError::NoStrength)?);
            marks.push(m);
        }
        Ok(self.confusion_of(&rows, &marks))
    }

    fn confusion_of(&self, rows: &[[f64; ATTRIBUTES]], marks: &[bool]) -> Confusion {
        let mut c = Confusion::default();
        for (r, &m) in rows.iter().zip(marks) {
            let predicted = self.probability_of(r) >= self.threshold;
            match (m, predicted) {
                (true, true) => c.true_stable += 1,
                (false, true) => c.false_stable += 1,
                (false, false) => c.true_unstable += 1,
                (true, false) => c.false_unstable += 1,
            }
        }
        c
    }

    fn probability_of(&self, a: &[f64; ATTRIBUTES]) -> f64 {
        let z = self.bias
            + (0..ATTRIBUTES)
                .map(|k| self.weights[k] * (a[k] - self.mean[k]) / self.spread[k])
                .sum::<f64>();
        sigmoid(z)
    }
}

fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Bearing, Strength};

    fn feature(contrast: f64, elevation: f64, scale: f64) -> Feature {
        Feature {
            bearing: Bearing::new(0.3, elevation),
            scale,
            descriptor: None,
            strength: Some(Strength {
                contrast,
                response: 0.0,
            }),
        }
    }

    /// A deterministic spread of values in [0, 1).
    fn halton(i: usize, base: usize) -> f64 {
        let (mut f, mut r, mut i) = (1.0, 0.0, i + 1);
        while i > 0 {
            f /= base as f64;
            r += f * (i % base) as f64;
            i /= base;
        }
        r
    }

    #[test]
    fn learns_that_contrast_makes_a_feature_stable() {
        // Stable when contrast > 0.15, whatever the elevation and size.
        let features: Vec<Feature> = (0..400)
            .map(|i| {
                feature(
                    0.3 * halton(i, 2),
                    -0.5 + halton(i, 3),
                    0.01 + 0.05 * halton(i, 5),
                )
            })
            .collect();
        let marks: Vec<bool> = features
            .iter()
            .map(|f| f.strength.unwrap().contrast > 0.15)
            .collect();
        let model = StabilityModel::fit(features.iter().zip(marks.iter().copied())).unwrap();
        model.validate().unwrap();
        assert!(model.training.accuracy() > 0.95, "{:?}", model.training);
        // The response never varied: no weight.
        assert_eq!(model.weights[4], 0.0);
        assert!(model.weights[3] > 1.0, "{:?}", model.weights);
        assert_eq!(model.is_stable(&feature(0.28, 0.0, 0.03)), Some(true));
        assert_eq!(model.is_stable(&feature(0.02, 0.0, 0.03)), Some(false));
        // A JSON round trip keeps it.
        let text = serde_json::to_string(&model).unwrap();
        let back: StabilityModel = serde_json::from_str(&text).unwrap();
        assert_eq!(back, model);
    }

    #[test]
    fn one_class_predicts_that_class_and_bad_input_is_refused() {
        let fs: Vec<Feature> = (0..10)
            .map(|i| feature(0.1 * i as f64, 0.0, 0.02))
            .collect();
        let all = StabilityModel::fit(fs.iter().map(|f| (f, true))).unwrap();
        assert!(fs.iter().all(|f| all.is_stable(f) == Some(true)));
        let none = StabilityModel::fit(fs.iter().map(|f| (f, false))).unwrap();
        assert!(fs.iter().all(|f| none.is_stable(f) == Some(false)));
        assert_eq!(
            StabilityModel::fit(std::iter::empty()),
            Err(StabilityError::NoSamples)
        );
        let bare = Feature::at(Bearing::new(0.0, 0.0));
        assert_eq!(
            StabilityModel::fit([(&bare, true)]),
            Err(StabilityError::NoStrength)
        );
        assert_eq!(all.probability(&bare), None);
        assert!(all.stable(std::slice::from_ref(&bare)).is_err());
        let mut other = all.clone();
        other.attributes[0] = "size".into();
        assert!(matches!(
            other.validate(),
            Err(StabilityError::OtherAttributes { .. })
        ));
        let mut nan = all.clone();
        nan.bias = f64::NAN;
        assert!(nan.validate().is_err());
        let mut short = all;
        short.weights.pop();
        assert!(short.validate().is_err());
    }
}
