use std::fmt;
use std::str::FromStr;

use cataglyph_core::Bearing;
use serde::{Deserialize, Serialize};

/// Which features take part in homing, by their elevation.
///
/// The paper found that the lower half of the panorama homes better in the lab
/// (the ceiling and upper walls are far and alike from everywhere), and that a
/// band about the horizon works best on Vardy's mirror images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "band", content = "half_width")]
pub enum ElevationBand {
    /// Every feature.
    #[default]
    All,
    /// Features on or above the horizon (elevation >= 0).
    Upper,
    /// Features below the horizon (elevation < 0). Upper and lower split the
    /// features in two with none counted twice.
    Lower,
    /// Features within this many radians above or below the horizon (inclusive).
    AboutHorizon(f64),
}

impl ElevationBand {
    /// Whether a bearing falls inside the band.
    pub fn contains(&self, b: &Bearing) -> bool {
        match *self {
            ElevationBand::All => true,
            ElevationBand::Upper => b.elevation >= 0.0,
            ElevationBand::Lower => b.elevation < 0.0,
            ElevationBand::AboutHorizon(w) => b.elevation.abs() <= w,
        }
    }

    /// The items whose bearing falls inside the band.
    pub fn select<'a, T>(
        self,
        items: &'a [T],
        bearing: impl Fn(&T) -> &Bearing + 'a,
    ) -> impl Iterator<Item = &'a T> + 'a {
        items.iter().filter(move |t| self.contains(bearing(t)))
    }
}

/// A band name that is not `all`, `upper`, `lower` or `deg:N` with `0 < N <= 90`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown elevation band '{0}': expected all, upper, lower or deg:N with 0 < N <= 90")]
pub struct ParseBandError(pub String);

impl FromStr for ElevationBand {
    type Err = ParseBandError;

    /// Parses `all`, `upper`, `lower` or `deg:N` (N degrees either side of the
    /// horizon).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ParseBandError(s.to_string());
        match s.trim() {
            "all" => Ok(Self::All),
            "upper" => Ok(Self::Upper),
            "lower" => Ok(Self::Lower),
            other => {
                let deg: f64 = other
                    .strip_prefix("deg:")
                    .ok_or_else(err)?
                    .trim()
                    .parse()
                    .map_err(|_| err())?;
                if deg > 0.0 && deg <= 90.0 {
                    Ok(Self::AboutHorizon(deg.to_radians()))
                } else {
                    Err(err())
                }
            }
        }
    }
}

impl fmt::Display for ElevationBand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::All => f.write_str("all"),
            Self::Upper => f.write_str("upper"),
            Self::Lower => f.write_str("lower"),
            Self::AboutHorizon(w) => write!(f, "deg:{}", round_deg(w.to_degrees())),
        }
    }
}

/// Degrees printed without the noise of the radian round trip (20 not 20.000000000000004).
fn round_deg(d: f64) -> f64 {
    (d * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(deg: f64) -> Bearing {
        Bearing::new(0.0, deg.to_radians())
    }

    #[test]
    fn halves_partition_the_features() {
        for e in [-80.0, -10.0, -0.001, 0.0, 0.001, 10.0, 80.0] {
            let b = at(e);
            assert!(ElevationBand::All.contains(&b));
            assert_ne!(
                ElevationBand::Upper.contains(&b),
                ElevationBand::Lower.contains(&b)
            );
        }
        assert!(ElevationBand::Upper.contains(&at(5.0)));
        assert!(ElevationBand::Lower.contains(&at(-5.0)));
    }

    #[test]
    fn band_about_horizon() {
        let band: ElevationBand = "deg:20".parse().unwrap();
        assert!(band.contains(&at(19.9)));
        assert!(band.contains(&at(-20.0)));
        assert!(!band.contains(&at(20.5)));
        assert!(!band.contains(&at(-45.0)));
        let features = [at(-30.0), at(-10.0), at(0.0), at(15.0), at(25.0)];
        assert_eq!(band.select(&features, |b| b).count(), 3);
        assert_eq!(ElevationBand::Lower.select(&features, |b| b).count(), 2);
    }

    #[test]
    fn parse_and_display_round_trip() {
        for s in ["all", "upper", "lower", "deg:20", "deg:7.5", "deg:90"] {
            let band: ElevationBand = s.parse().unwrap();
            assert_eq!(band.to_string(), s);
        }
        for bad in [
            "", "middle", "deg:", "deg:0", "deg:-5", "deg:91", "deg:x", "20",
        ] {
            assert!(bad.parse::<ElevationBand>().is_err(), "{bad}");
        }
    }
}
