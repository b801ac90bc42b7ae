//! The homing signals: what gives a homing step its direction.

use serde::{Deserialize, Serialize};

/// What directs a homing step. The names are those of the command line
/// (`navigate --homing`, `eval homing --signal`) and of every JSON record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HomingSignal {
    /// The paper: the ALV home vector (Eq. 5) of the band's features,
    /// compass-aligned, no matching.
    Alv,
    /// The paper's future work: the ALV of the stable features only, no
    /// matching for the direction. A map marks each place's features stable
    /// when its neighbours see them again, and fits a model that predicts
    /// the mark from a feature's own attributes
    /// ([`cataglyph_core::stability`]); both snapshots (the place's and the
    /// live one) hold the features the model calls stable. Arrival by the
    /// verified geometry against the place's signature.
    AlvStable,
    /// The ALV over corresponding landmarks only
    /// ([`matched_home_vector`](crate::matched_home_vector)): the features of
    /// the current view that match (ratio test, mutual) the home view's, and
    /// the features they match, compass-aligned.
    AlvMatched,
    /// Homing in scale space ([`scale_home_vector`](crate::scale_home_vector)):
    /// matched features that grew push away, those that shrank pull; no
    /// compass for the direction.
    Scale,
    /// The direction towards home from the essential matrix of the current
    /// view against the home view's signature (what localisation computes
    /// anyway).
    #[default]
    Essential,
}

impl HomingSignal {
    /// Every signal, in the order of the documentation.
    pub const ALL: [HomingSignal; 5] = [
        Self::Alv,
        Self::AlvStable,
        Self::AlvMatched,
        Self::Scale,
        Self::Essential,
    ];

    /// The signal's name on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Alv => "alv",
            Self::AlvStable => "alv-stable",
            Self::AlvMatched => "alv-matched",
            Self::Scale => "scale",
            Self::Essential => "essential",
        }
    }

    /// Whether the signal matches descriptors (the views need them; the
    /// stable ALV for its arrival).
    pub fn needs_descriptors(self) -> bool {
        !matches!(self, Self::Alv)
    }

    /// A comma-separated list of names (`all`: every signal), in the order
    /// given, each once.
    pub fn parse_list(list: &str) -> Result<Vec<HomingSignal>, String> {
        if list.trim() == "all" {
            return Ok(Self::ALL.to_vec());
        }
        let mut out = Vec::new();
        for name in list.split(',') {
            let s: HomingSignal = name.trim().parse()?;
            if !out.contains(&s) {
                out.push(s);
            }
        }
        Ok(out)
    }
}

impl std::fmt::Display for HomingSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for HomingSignal {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|k| k.name()).collect();
                format!("homing signal '{s}': expected one of {}", names.join(", "))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_text_and_json() {
        for s in HomingSignal::ALL {
            assert_eq!(s.name().parse(), Ok(s));
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.name())
            );
        }
        let e = "compass".parse::<HomingSignal>().unwrap_err();
        assert!(e.contains("alv-matched") && e.contains("'compass'"), "{e}");
    }

    #[test]
    fn lists_parse_in_order_once() {
        assert_eq!(
            HomingSignal::parse_list("scale, alv,scale"),
            Ok(vec![HomingSignal::Scale, HomingSignal::Alv])
        );
        assert_eq!(HomingSignal::parse_list("all").unwrap().len(), 5);
        assert!(HomingSignal::parse_list("alv,,scale").is_err());
    }
}
