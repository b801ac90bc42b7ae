//! Which of the detected features a panorama keeps: one of each group of
//! duplicates, and at most so many, the most salient. A map's signatures are
//! made with a selection and record it; a robot's live panoramas for that
//! map go through the same one, so that the two sides of a comparison (the
//! ALV's above all) are the same kind of feature set.

use cataglyph_core::{Duplicates, Feature};

use crate::{DetectorKind, Region};

/// The rule that shapes a panorama's feature set. The default keeps every
/// feature (the paper).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Selection {
    /// Keep one feature of each group of duplicates; `None` keeps them all.
    pub duplicates: Option<Duplicates>,
    /// At most this many features, the most salient (DoG: strongest
    /// response; MSER: largest region); `None` for no limit.
    pub max_features: Option<u32>,
}

impl Selection {
    /// The features that the rule keeps, in their detection order: first
    /// the duplicates go (each later twin of an earlier feature), then all but
    /// the `max_features` most salient (ties keep the detection order).
    pub fn apply(
        &self,
        located: Vec<(Region, Feature)>,
        kind: DetectorKind,
    ) -> Vec<(Region, Feature)> {
        let located = match self.duplicates {
            Some(d) => {
                let kept = d.kept(&located, |(_, f)| f);
                let mut slots: Vec<_> = located.into_iter().map(Some).collect();
                kept.into_iter().filter_map(|i| slots[i].take()).collect()
            }
            None => located,
        };
        let Some(max) = self
            .max_features
            .map(|m| m as usize)
            .filter(|&m| m < located.len())
        else {
            return located;
        };
        let salience = |r: &Region| match kind {
            DetectorKind::Dog => r.response,
            DetectorKind::Mser => r.area,
        };
        let mut order: Vec<usize> = (0..located.len()).collect();
        // Stable: equal salience keeps the detection order.
        order.sort_by(|&a, &b| salience(&located[b].0).total_cmp(&salience(&located[a].0)));
        let mut keep = vec![false; located.len()];
        for &i in &order[..max] {
            keep[i] = true;
        }
        located
            .into_iter()
            .zip(keep)
            .filter_map(|(item, k)| k.then_some(item))
            .collect()
    }
}
