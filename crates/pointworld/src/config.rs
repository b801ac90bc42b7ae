use cataglyph_homing::HomingSignal;
use serde::{Deserialize, Serialize};

/// The names of the shipped presets.
pub const PRESETS: &[&str] = &["paper"];

/// A parameter outside its range, an unknown preset or an unknown signal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// What the robot homes by in the point world: the signals of
/// [`HomingSignal`] that need nothing but bearings and landmark identities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PointSignal {
    /// The paper: the ALV home vector (Eq. 5) of everything each projection
    /// holds against everything the goal's snapshot holds.
    #[default]
    Alv,
    /// The ALV over corresponding landmarks only
    /// ([`cataglyph_homing::matched_home_vector`]): the features of the
    /// current projection and of the goal's snapshot that are the same world
    /// feature (extra random features correspond to nothing). A projection
    /// sharing no feature with the goal's snapshot counts as an empty one.
    AlvMatched,
}

impl PointSignal {
    /// Every signal, in the order of the tables.
    pub const ALL: [PointSignal; 2] = [PointSignal::Alv, PointSignal::AlvMatched];

    /// Its name on the command line and in JSON: the homing crate's name of
    /// the same signal.
    pub fn name(self) -> &'static str {
        HomingSignal::from(self).name()
    }

    /// Its name in captions.
    pub fn label(self) -> &'static str {
        match self {
            Self::Alv => "ALV",
            Self::AlvMatched => "matched ALV",
        }
    }
}

impl From<PointSignal> for HomingSignal {
    fn from(signal: PointSignal) -> Self {
        match signal {
            PointSignal::Alv => HomingSignal::Alv,
            PointSignal::AlvMatched => HomingSignal::AlvMatched,
        }
    }
}

impl std::fmt::Display for PointSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PointSignal {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Self::ALL
            .into_iter()
            .find(|signal| signal.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = Self::ALL.iter().map(|signal| signal.name()).collect();
                let known = known.join(", ");
                ConfigError(match s.parse::<HomingSignal>() {
                    Ok(_) => format!(
                        "signal '{s}' needs more than the point world's bearings (known: {known})"
                    ),
                    Err(_) => format!("unknown signal '{s}' (known: {known})"),
                })
            })
    }
}

/// Everything a point-world homing run depends on. Lengths in metres, angles in
/// radians, fractions in `0..=1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Room extent along x.
    pub width: f64,
    /// Room extent along y.
    pub length: f64,
    /// Height of the walls; features lie between the floor and this height.
    pub wall_height: f64,
    /// Number of walls carrying features, 1 to 4.
    pub walls: u8,
    /// Number of feature points in the world.
    pub features: usize,
    /// Height of the camera above the floor.
    pub camera_height: f64,
    /// Vertical field of view of the panoramic camera, centred on the horizon.
    pub vfov: f64,
    /// Standard deviation of the Gaussian noise on each feature coordinate, per projection.
    pub noise: f64,
    /// Fraction of the features removed at random before each projection.
    pub occlusion: f64,
    /// Number of extra features placed at random on the feature walls, per projection.
    pub extra: usize,
    /// Length of one homing step.
    pub step: f64,
    /// The run succeeds once the robot is this close to the goal.
    pub arrival_radius: f64,
    /// Starts and goals are drawn at least this far from the walls.
    pub margin: f64,
    /// Starts are drawn at least this far from the goal.
    pub min_distance: f64,
    /// Failure limit 1: at most this many steps.
    pub max_steps: u32,
    /// Failure limit 2: the projection may be empty at most this many times in a row.
    pub max_empty_in_row: u32,
    /// Failure limit 3: the path may be at most this many times the straight distance.
    pub max_path_ratio: f64,
    /// What the robot homes by.
    #[serde(default)]
    pub signal: PointSignal,
}

impl SimConfig {
    /// The preset `paper`: the room and robot of the Section 4.1 reproduction,
    /// homing by the paper's ALV. `docs/simulation.md` says why each value.
    pub fn paper() -> Self {
        Self {
            width: 4.0,
            length: 3.4,
            wall_height: 2.0,
            walls: 4,
            features: 100,
            camera_height: 1.0,
            vfov: 60f64.to_radians(),
            noise: 0.0,
            occlusion: 0.0,
            extra: 0,
            step: 0.02,
            arrival_radius: 0.02,
            margin: 0.3,
            min_distance: 0.5,
            max_steps: 2000,
            max_empty_in_row: 5,
            max_path_ratio: 10.0,
            signal: PointSignal::Alv,
        }
    }

    /// A shipped preset by name.
    pub fn preset(name: &str) -> Result<Self, ConfigError> {
        match name {
            "paper" => Ok(Self::paper()),
            other => Err(ConfigError(format!(
                "unknown preset '{other}' (known: {})",
                PRESETS.join(", ")
            ))),
        }
    }

    /// Checks every parameter; the first one out of range is the error.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("width", self.width),
            ("length", self.length),
            ("wall height", self.wall_height),
            ("step", self.step),
            ("arrival radius", self.arrival_radius),
            ("max path ratio", self.max_path_ratio),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
        let non_negative = [
            ("camera height", self.camera_height),
            ("noise", self.noise),
            ("margin", self.margin),
            ("min distance", self.min_distance),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError(format!("{name} must be zero or more, got {v}")));
            }
        }
        if !(1..=4).contains(&self.walls) {
            return Err(ConfigError(format!(
                "walls must be 1 to 4, got {}",
                self.walls
            )));
        }
        if self.features == 0 {
            return Err(ConfigError("features must be at least 1".into()));
        }
        if !(0.0..=1.0).contains(&self.occlusion) {
            return Err(ConfigError(format!(
                "occlusion must be a fraction from 0 to 1, got {}",
                self.occlusion
            )));
        }
        if !(self.vfov > 0.0 && self.vfov <= std::f64::consts::PI) {
            return Err(ConfigError(format!(
                "vertical field of view must be above 0 and at most 180 degrees, got {:.3}",
                self.vfov.to_degrees()
            )));
        }
        if self.camera_height > self.wall_height {
            return Err(ConfigError(format!(
                "camera height {} is above the walls ({})",
                self.camera_height, self.wall_height
            )));
        }
        if self.max_steps == 0 {
            return Err(ConfigError("max steps must be at least 1".into()));
        }
        let inner_w = self.width - 2.0 * self.margin;
        let inner_l = self.length - 2.0 * self.margin;
        if inner_w <= 0.0 || inner_l <= 0.0 {
            return Err(ConfigError(format!(
                "margin {} leaves no room inside a {} x {} m room",
                self.margin, self.width, self.length
            )));
        }
        if self.min_distance >= inner_w.hypot(inner_l) {
            return Err(ConfigError(format!(
                "min distance {} cannot be met inside the room",
                self.min_distance
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        for name in PRESETS {
            SimConfig::preset(name).unwrap().validate().unwrap();
        }
        assert!(SimConfig::preset("kitchen")
            .unwrap_err()
            .0
            .contains("unknown preset"));
    }

    #[test]
    fn signals_parse_by_name() {
        for signal in PointSignal::ALL {
            assert_eq!(signal.name().parse(), Ok(signal));
            assert_eq!(signal.to_string(), signal.name());
            assert_eq!(HomingSignal::from(signal).name(), signal.name());
        }
        let e = "matched".parse::<PointSignal>().unwrap_err();
        assert_eq!(e.0, "unknown signal 'matched' (known: alv, alv-matched)");
        let e = "scale".parse::<PointSignal>().unwrap_err();
        assert_eq!(
            e.0,
            "signal 'scale' needs more than the point world's bearings (known: alv, alv-matched)"
        );
        assert_eq!(SimConfig::paper().signal, PointSignal::Alv);
    }

    #[test]
    fn bad_values_are_named() {
        let p = SimConfig::paper();
        let cases = [
            (
                SimConfig {
                    walls: 0,
                    ..p.clone()
                },
                "walls",
            ),
            (
                SimConfig {
                    walls: 5,
                    ..p.clone()
                },
                "walls",
            ),
            (
                SimConfig {
                    features: 0,
                    ..p.clone()
                },
                "features",
            ),
            (
                SimConfig {
                    occlusion: 1.5,
                    ..p.clone()
                },
                "occlusion",
            ),
            (
                SimConfig {
                    occlusion: -0.1,
                    ..p.clone()
                },
                "occlusion",
            ),
            (
                SimConfig {
                    noise: -1.0,
                    ..p.clone()
                },
                "noise",
            ),
            (
                SimConfig {
                    noise: f64::NAN,
                    ..p.clone()
                },
                "noise",
            ),
            (
                SimConfig {
                    step: 0.0,
                    ..p.clone()
                },
                "step",
            ),
            (
                SimConfig {
                    margin: 3.0,
                    ..p.clone()
                },
                "margin",
            ),
            (
                SimConfig {
                    camera_height: 5.0,
                    ..p.clone()
                },
                "camera height",
            ),
            (
                SimConfig {
                    max_steps: 0,
                    ..p.clone()
                },
                "max steps",
            ),
        ];
        for (cfg, word) in cases {
            let e = cfg.validate().unwrap_err();
            assert!(e.0.contains(word), "{e} should name {word}");
        }
    }
}
