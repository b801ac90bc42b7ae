//! Compass faults, seeded, for the simulators: a robot without a compass, a
//! constant bias, the smooth disturbance field of steel and wiring indoors,
//! and readings that go missing.
//!
//! The simulated robot of `cataglyph-sim` and the P2OS Pioneer simulator of
//! `cataglyph-robot` both read their compass through [`CompassFaults::read`],
//! so that one fault behaves the same on either.
//!
//! Convention: radians, counter-clockwise; north is the world's +x axis; a
//! reading is wrapped into `(-pi, pi]` with [`wrap_pi`]. The command line
//! writes angles in degrees (see [`CompassFaults`]'s [`FromStr`]).
//!
//! ```
//! use cataglyph_robot_api::compass::{CompassFaultState, CompassFaults};
//!
//! let faults: CompassFaults = "field:40:7,dropout:0.1".parse().unwrap();
//! let mut state = CompassFaultState::default();
//! let reading = faults.read(0.5, 2.0, 3.0, 0.0, &mut state);
//! if let Some(h) = reading {
//!     assert!((h - 0.5 - faults.bias_at(2.0, 3.0)).abs() < 1e-12);
//! }
//! assert!(faults.bias_at(2.0, 3.0).abs() <= 40f64.to_radians());
//! assert_eq!(faults.to_string(), "field:40:7:3,dropout:0.1:1");
//! ```

use std::f64::consts::{PI, TAU};
use std::fmt;
use std::str::FromStr;

use cataglyph_core::angle::wrap_pi;
use serde::{Deserialize, Serialize};

/// The wavelength of a disturbance field when none is given, metres.
pub const DEFAULT_FIELD_SCALE: f64 = 3.0;
/// The seed of a disturbance field or of dropouts when none is given.
pub const DEFAULT_SEED: u64 = 1;
/// The plane waves summed into a disturbance field.
const FIELD_WAVES: usize = 6;

fn default_scale() -> f64 {
    DEFAULT_FIELD_SCALE
}

fn default_seed() -> u64 {
    DEFAULT_SEED
}

/// One thing wrong with a compass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CompassFault {
    /// The robot has no compass: it never gives a reading.
    Absent,
    /// A constant bias, radians counter-clockwise.
    Bias(f64),
    /// An indoor disturbance field: a bias that varies smoothly with the
    /// position, over metres, never larger than `amplitude`.
    Field {
        /// The largest bias the field can give, radians (0 to pi).
        amplitude: f64,
        /// Its typical wavelength, metres ([`DEFAULT_FIELD_SCALE`]): the waves
        /// summed have wavelengths from half of it to twice it.
        #[serde(default = "default_scale")]
        scale: f64,
        /// Fixes the field's waves ([`DEFAULT_SEED`]).
        #[serde(default = "default_seed")]
        seed: u64,
    },
    /// Each reading goes missing with this probability, drawn from a stream
    /// seeded by `seed`.
    Dropout {
        /// The probability that a reading is missing, 0 to 1.
        probability: f64,
        /// Seeds the stream of draws ([`DEFAULT_SEED`]).
        #[serde(default = "default_seed")]
        seed: u64,
    },
}

/// The faults of one compass, combined: their biases add up, a reading is
/// missing when any dropout drops it, and an [`CompassFault::Absent`] anywhere
/// means no readings at all. The default is none: the compass reads the true
/// heading (plus the caller's noise).
///
/// On the command line (its [`FromStr`] and [`Display`](fmt::Display)): `none`,
/// or a comma-separated list of `absent`, `bias:DEG`,
/// `field:DEG[:SEED[:SCALE_M]]` and `dropout:P[:SEED]`, angles in degrees.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CompassFaults(pub Vec<CompassFault>);

/// Where the seeded streams of a compass's faults stand: one per compass,
/// kept by the simulator beside the faults and passed to every
/// [`CompassFaults::read`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CompassFaultState {
    readings: u64,
}

impl CompassFaultState {
    /// A fresh state: the streams at their start.
    pub fn new() -> Self {
        Self::default()
    }

    /// How many readings have been asked for so far, given or missing.
    pub fn readings(&self) -> u64 {
        self.readings
    }
}

/// SplitMix64's output function: a well-mixed 64-bit hash of `z`.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in `[0, 1)` from 64 random bits.
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 / (1u64 << 53) as f64
}

/// SplitMix64: the small seeded generator behind the field's waves.
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        unit(mix(self.0))
    }
}

/// The `n`-th draw, uniform in `[0, 1)`, of the dropout stream seeded by `seed`.
fn dropout_draw(seed: u64, n: u64) -> f64 {
    unit(mix(mix(seed ^ 0x6a09_e667_f3bc_c908).wrapping_add(n)))
}

/// The disturbance field at `(x, y)`: a weighted sum of plane waves whose
/// weights add up to one, times `amplitude`.
fn field_at(amplitude: f64, scale: f64, seed: u64, x: f64, y: f64) -> f64 {
    let mut rng = SplitMix64::new(seed);
    let mut waves = [(0.0, 0.0, 0.0, 0.0); FIELD_WAVES];
    let mut total = 0.0;
    for wave in &mut waves {
        let direction = TAU * rng.next_unit();
        // log-uniform from scale / 2 to 2 scale
        let wavelength = scale * (2f64).powf(2.0 * rng.next_unit() - 1.0);
        let phase = TAU * rng.next_unit();
        let weight = 0.5 + rng.next_unit();
        let k = TAU / wavelength;
        *wave = (k * direction.cos(), k * direction.sin(), phase, weight);
        total += weight;
    }
    let sum: f64 = waves
        .iter()
        .map(|&(kx, ky, phase, weight)| weight * (kx * x + ky * y + phase).cos())
        .sum();
    amplitude * sum / total
}

impl CompassFault {
    /// Checks that its numbers can be simulated.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            CompassFault::Absent => Ok(()),
            CompassFault::Bias(b) if !b.is_finite() => {
                Err(format!("compass bias {b} is not a finite angle"))
            }
            CompassFault::Bias(_) => Ok(()),
            CompassFault::Field {
                amplitude, scale, ..
            } => {
                if !(amplitude.is_finite() && (0.0..=PI).contains(&amplitude)) {
                    Err(format!(
                        "compass field amplitude {amplitude} rad must be within 0..=pi"
                    ))
                } else if !(scale.is_finite() && scale > 0.0) {
                    Err(format!("compass field scale {scale} m must be positive"))
                } else {
                    Ok(())
                }
            }
            CompassFault::Dropout { probability, .. } => {
                if probability.is_finite() && (0.0..=1.0).contains(&probability) {
                    Ok(())
                } else {
                    Err(format!(
                        "compass dropout probability {probability} must be within 0..=1"
                    ))
                }
            }
        }
    }

    /// The bias it adds at `(x, y)`, radians: a [`Bias`](CompassFault::Bias)'s
    /// or a [`Field`](CompassFault::Field)'s, 0 for the others.
    pub fn bias_at(&self, x: f64, y: f64) -> f64 {
        match *self {
            CompassFault::Bias(b) => b,
            CompassFault::Field {
                amplitude,
                scale,
                seed,
            } => field_at(amplitude, scale, seed, x, y),
            CompassFault::Absent | CompassFault::Dropout { .. } => 0.0,
        }
    }
}

impl From<CompassFault> for CompassFaults {
    fn from(f: CompassFault) -> Self {
        CompassFaults(vec![f])
    }
}

impl CompassFaults {
    /// No faults.
    pub fn none() -> Self {
        Self::default()
    }

    /// These faults and `fault` too.
    pub fn and(mut self, fault: CompassFault) -> Self {
        self.0.push(fault);
        self
    }

    /// Whether there are no faults at all.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether the robot has no compass.
    pub fn is_absent(&self) -> bool {
        self.0.contains(&CompassFault::Absent)
    }

    /// The bias at `(x, y)`, radians: the sum of the constant biases and the
    /// disturbance fields.
    pub fn bias_at(&self, x: f64, y: f64) -> f64 {
        self.0.iter().map(|f| f.bias_at(x, y)).sum()
    }

    /// Checks every fault's numbers (see [`CompassFault::validate`]).
    pub fn validate(&self) -> Result<(), String> {
        self.0.iter().try_for_each(CompassFault::validate)
    }

    /// One reading of a compass at `(x, y)` whose true heading is
    /// `true_heading`: `true_heading + bias_at(x, y) + noise`, wrapped, where
    /// `noise` is the caller's noise already drawn and scaled; `None` when
    /// the compass is absent or the reading dropped. Every call moves the
    /// dropout streams in `state` on by one, whatever it returns, so that the
    /// readings after a drop do not depend on it.
    pub fn read(
        &self,
        true_heading: f64,
        x: f64,
        y: f64,
        noise: f64,
        state: &mut CompassFaultState,
    ) -> Option<f64> {
        let n = state.readings;
        state.readings = state.readings.wrapping_add(1);
        if self.is_absent() {
            return None;
        }
        let dropped = self.0.iter().any(|f| match *f {
            CompassFault::Dropout { probability, seed } => dropout_draw(seed, n) < probability,
            _ => false,
        });
        if dropped {
            return None;
        }
        Some(wrap_pi(true_heading + self.bias_at(x, y) + noise))
    }
}

/// What each command-line token looks like, for the error messages.
const SYNTAX: &str =
    "none, or a comma-separated list of absent, bias:DEG, field:DEG[:SEED[:SCALE_M]], dropout:P[:SEED]";

/// Parses one number of a token, naming the token and what was expected.
fn number<T: FromStr>(token: &str, field: &str, text: &str, expected: &str) -> Result<T, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("compass fault '{token}': {field} '{text}' is not {expected}"))
}

fn parse_fault(token: &str) -> Result<CompassFault, String> {
    let parts: Vec<&str> = token.split(':').collect();
    let kind = parts[0].trim().to_ascii_lowercase();
    let args = &parts[1..];
    let arity = |min: usize, max: usize, form: &str| {
        if (min..=max).contains(&args.len()) {
            Ok(())
        } else {
            Err(format!(
                "compass fault '{token}': expected {form} ({} given)",
                match args.len() {
                    1 => "1 value".to_string(),
                    n => format!("{n} values"),
                }
            ))
        }
    };
    let fault = match kind.as_str() {
        "absent" => {
            arity(0, 0, "absent, without values")?;
            CompassFault::Absent
        }
        "bias" => {
            arity(1, 1, "bias:DEG")?;
            let deg: f64 = number(token, "the bias", args[0], "a number of degrees")?;
            if !deg.is_finite() {
                return Err(format!(
                    "compass fault '{token}': the bias must be a finite number of degrees"
                ));
            }
            CompassFault::Bias(deg.to_radians())
        }
        "field" => {
            arity(1, 3, "field:DEG[:SEED[:SCALE_M]]")?;
            let deg: f64 = number(token, "the amplitude", args[0], "a number of degrees")?;
            if !(deg.is_finite() && (0.0..=180.0).contains(&deg)) {
                return Err(format!(
                    "compass fault '{token}': the amplitude must be within 0 to 180 degrees"
                ));
            }
            let seed = match args.get(1) {
                Some(s) => number(token, "the seed", s, "a whole number from 0")?,
                None => DEFAULT_SEED,
            };
            let scale = match args.get(2) {
                Some(s) => number(token, "the scale", s, "a number of metres")?,
                None => DEFAULT_FIELD_SCALE,
            };
            if !(scale.is_finite() && scale > 0.0) {
                return Err(format!(
                    "compass fault '{token}': the scale must be a positive number of metres"
                ));
            }
            CompassFault::Field {
                // 180 degrees is pi, not the bit above it
                amplitude: deg.to_radians().min(PI),
                scale,
                seed,
            }
        }
        "dropout" => {
            arity(1, 2, "dropout:P[:SEED]")?;
            let probability: f64 =
                number(token, "the probability", args[0], "a number from 0 to 1")?;
            if !(probability.is_finite() && (0.0..=1.0).contains(&probability)) {
                return Err(format!(
                    "compass fault '{token}': the probability must be within 0 to 1"
                ));
            }
            let seed = match args.get(1) {
                Some(s) => number(token, "the seed", s, "a whole number from 0")?,
                None => DEFAULT_SEED,
            };
            CompassFault::Dropout { probability, seed }
        }
        "none" => {
            return Err(format!(
                "compass fault '{token}': none stands alone, not in a list; expected {SYNTAX}"
            ))
        }
        _ => {
            return Err(format!(
                "unknown compass fault '{token}': expected {SYNTAX}"
            ))
        }
    };
    // The checks above cover these; this keeps the parser and validate() in step.
    fault
        .validate()
        .map_err(|e| format!("compass fault '{token}': {e}"))?;
    Ok(fault)
}

impl FromStr for CompassFaults {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("none") {
            return Ok(CompassFaults::none());
        }
        if s.is_empty() {
            return Err(format!("no compass faults given: expected {SYNTAX}"));
        }
        s.split(',')
            .map(|token| {
                let token = token.trim();
                if token.is_empty() {
                    Err(format!(
                        "an empty compass fault in '{s}': expected {SYNTAX}"
                    ))
                } else {
                    parse_fault(token)
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(CompassFaults)
    }
}

/// Degrees for the command line: radians turned back into degrees, rounded to
/// a billionth of a degree so that `bias:20` is written back as `bias:20`, not
/// as the last bits of the conversion.
fn degrees(rad: f64) -> f64 {
    let deg = rad.to_degrees();
    let rounded = (deg * 1e9).round() / 1e9;
    if rounded.is_finite() && (rounded - deg).abs() <= 1e-9 {
        rounded
    } else {
        deg
    }
}

impl fmt::Display for CompassFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            CompassFault::Absent => write!(f, "absent"),
            CompassFault::Bias(b) => write!(f, "bias:{}", degrees(b)),
            CompassFault::Field {
                amplitude,
                scale,
                seed,
            } => write!(f, "field:{}:{seed}:{scale}", degrees(amplitude)),
            CompassFault::Dropout { probability, seed } => {
                write!(f, "dropout:{probability}:{seed}")
            }
        }
    }
}

impl fmt::Display for CompassFaults {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return write!(f, "none");
        }
        for (k, fault) in self.0.iter().enumerate() {
            if k > 0 {
                write!(f, ",")?;
            }
            write!(f, "{fault}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(deg: f64, seed: u64) -> CompassFaults {
        CompassFault::Field {
            amplitude: deg.to_radians(),
            scale: DEFAULT_FIELD_SCALE,
            seed,
        }
        .into()
    }

    /// The field on a 10 m x 10 m grid, every 10 cm.
    fn grid(f: &CompassFaults) -> Vec<f64> {
        (0..=100)
            .flat_map(|i| (0..=100).map(move |j| (f64::from(i) * 0.1, f64::from(j) * 0.1)))
            .map(|(x, y)| f.bias_at(x, y))
            .collect()
    }

    #[test]
    fn the_field_is_bounded_by_its_amplitude_and_reaches_a_good_share_of_it() {
        let amplitude = 40f64.to_radians();
        for seed in [0, 1, 2, 3, 7, 42, 1234, u64::MAX] {
            let values = grid(&field(40.0, seed));
            let max = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                max <= amplitude + 1e-12,
                "seed {seed}: {max} above the amplitude"
            );
            assert!(
                max >= 0.5 * amplitude,
                "seed {seed}: at most {} of the amplitude",
                max / amplitude
            );
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            assert!(mean.abs() < 0.5 * amplitude, "seed {seed}: mean {mean}");
        }
    }

    #[test]
    fn the_field_is_smooth() {
        let amplitude = 40f64.to_radians();
        for seed in [1, 2, 3, 99] {
            let f = field(40.0, seed);
            let mut worst = 0.0f64;
            for i in 0..60 {
                for j in 0..60 {
                    let (x, y) = (f64::from(i) * 0.17, f64::from(j) * 0.17);
                    for dir in 0..8 {
                        let a = f64::from(dir) * TAU / 8.0;
                        let (dx, dy) = (0.05 * a.cos(), 0.05 * a.sin());
                        worst = worst.max((f.bias_at(x + dx, y + dy) - f.bias_at(x, y)).abs());
                    }
                }
            }
            assert!(
                worst < 0.1 * amplitude,
                "seed {seed}: a 5 cm move changes the bias by {} of the amplitude",
                worst / amplitude
            );
            assert!(worst > 0.0);
        }
        // and it varies over metres: the values 2 m apart are not all alike
        let f = field(40.0, 5);
        let far = (0..50)
            .map(|k| {
                let x = f64::from(k) * 0.2;
                (f.bias_at(x, 1.0) - f.bias_at(x + 2.0, 1.0)).abs()
            })
            .fold(0.0f64, f64::max);
        assert!(far > 0.1 * amplitude, "{far}");
    }

    #[test]
    fn the_field_is_reproducible_from_its_seed_and_seeds_differ() {
        let (a, b, c) = (field(30.0, 11), field(30.0, 11), field(30.0, 12));
        let (ga, gb, gc) = (grid(&a), grid(&b), grid(&c));
        assert_eq!(ga, gb);
        let differ = ga
            .iter()
            .zip(&gc)
            .filter(|(p, q)| (*p - *q).abs() > 1e-3)
            .count();
        assert!(differ > ga.len() / 2, "{differ} of {} differ", ga.len());
        // the scale stretches the field
        let stretched = CompassFaults::from(CompassFault::Field {
            amplitude: 30f64.to_radians(),
            scale: 6.0,
            seed: 11,
        });
        assert!((stretched.bias_at(2.0, 4.0) - a.bias_at(1.0, 2.0)).abs() < 1e-12);
    }

    #[test]
    fn biases_add_up_and_readings_are_wrapped() {
        let f = CompassFaults::from(CompassFault::Bias(0.2)).and(CompassFault::Field {
            amplitude: 0.3,
            scale: 2.0,
            seed: 4,
        });
        let field = CompassFaults::from(f.0[1]).bias_at(1.0, 2.0);
        assert!((f.bias_at(1.0, 2.0) - 0.2 - field).abs() < 1e-15);
        let mut state = CompassFaultState::new();
        let r = f.read(PI - 0.01, 1.0, 2.0, 0.05, &mut state).unwrap();
        assert!((r - wrap_pi(PI - 0.01 + 0.2 + field + 0.05)).abs() < 1e-12);
        assert!(r > -PI && r <= PI);
        assert_eq!(state.readings(), 1);
        // none reads the heading plus the noise, bit for bit
        let none = CompassFaults::none();
        let r = none.read(0.3, 5.0, 5.0, 0.01, &mut state);
        assert_eq!(r, Some(wrap_pi(0.3 + 0.01)));
    }

    #[test]
    fn an_absent_compass_never_reads() {
        let f = CompassFaults::from(CompassFault::Absent).and(CompassFault::Bias(0.1));
        assert!(f.is_absent());
        assert!(!CompassFaults::none().is_absent());
        let mut state = CompassFaultState::new();
        for k in 0..1000 {
            let x = f64::from(k) * 0.01;
            assert_eq!(f.read(x, x, -x, 0.0, &mut state), None);
        }
    }

    #[test]
    fn dropouts_come_at_their_rate_from_a_seeded_stream() {
        for (p, seed) in [(0.1, 1), (0.3, 2), (0.5, 77), (0.9, 3)] {
            let f = CompassFaults::from(CompassFault::Dropout {
                probability: p,
                seed,
            });
            let mut state = CompassFaultState::new();
            let pattern: Vec<bool> = (0..10_000)
                .map(|_| f.read(0.0, 0.0, 0.0, 0.0, &mut state).is_none())
                .collect();
            let rate = pattern.iter().filter(|&&d| d).count() as f64 / 10_000.0;
            assert!((rate - p).abs() < 0.03, "p {p}: rate {rate}");
            let mut again = CompassFaultState::new();
            let same: Vec<bool> = (0..10_000)
                .map(|_| f.read(0.0, 0.0, 0.0, 0.0, &mut again).is_none())
                .collect();
            assert_eq!(pattern, same, "reproducible");
            let other = CompassFaults::from(CompassFault::Dropout {
                probability: p,
                seed: seed + 100,
            });
            let mut s = CompassFaultState::new();
            let different: Vec<bool> = (0..10_000)
                .map(|_| other.read(0.0, 0.0, 0.0, 0.0, &mut s).is_none())
                .collect();
            assert_ne!(pattern, different, "another seed, another pattern");
        }
        // the extremes
        let mut s = CompassFaultState::new();
        let never = CompassFaults::from(CompassFault::Dropout {
            probability: 0.0,
            seed: 1,
        });
        let always = CompassFaults::from(CompassFault::Dropout {
            probability: 1.0,
            seed: 1,
        });
        for _ in 0..1000 {
            assert!(never.read(0.0, 0.0, 0.0, 0.0, &mut s).is_some());
            assert!(always.read(0.0, 0.0, 0.0, 0.0, &mut s).is_none());
        }
    }

    #[test]
    fn validate_names_the_bad_number() {
        let bad = [
            (CompassFault::Bias(f64::NAN), "bias"),
            (CompassFault::Bias(f64::INFINITY), "bias"),
            (
                CompassFault::Field {
                    amplitude: 4.0,
                    scale: 3.0,
                    seed: 1,
                },
                "amplitude",
            ),
            (
                CompassFault::Field {
                    amplitude: -0.1,
                    scale: 3.0,
                    seed: 1,
                },
                "amplitude",
            ),
            (
                CompassFault::Field {
                    amplitude: 0.1,
                    scale: 0.0,
                    seed: 1,
                },
                "scale",
            ),
            (
                CompassFault::Field {
                    amplitude: 0.1,
                    scale: f64::NAN,
                    seed: 1,
                },
                "scale",
            ),
            (
                CompassFault::Dropout {
                    probability: 1.5,
                    seed: 1,
                },
                "probability",
            ),
            (
                CompassFault::Dropout {
                    probability: f64::NAN,
                    seed: 1,
                },
                "probability",
            ),
        ];
        for (fault, word) in bad {
            let e = CompassFaults::from(CompassFault::Absent)
                .and(fault)
                .validate()
                .unwrap_err();
            assert!(e.contains(word), "{e} should name {word}");
        }
        let good: CompassFaults = "absent,bias:-370,field:180:0:0.5,dropout:1:9"
            .parse()
            .unwrap();
        assert!(good.validate().is_ok());
        assert!(CompassFaults::none().validate().is_ok());
    }

    #[test]
    fn the_command_line_parses_with_its_defaults() {
        assert_eq!(
            "none".parse::<CompassFaults>().unwrap(),
            CompassFaults::none()
        );
        assert_eq!(
            " None ".parse::<CompassFaults>().unwrap(),
            CompassFaults::none()
        );
        let f: CompassFaults = "field:40, dropout:0.2".parse().unwrap();
        assert_eq!(
            f.0,
            vec![
                CompassFault::Field {
                    amplitude: 40f64.to_radians(),
                    scale: 3.0,
                    seed: 1
                },
                CompassFault::Dropout {
                    probability: 0.2,
                    seed: 1
                },
            ]
        );
        let f: CompassFaults = "bias:20,field:10:5:2.5,dropout:0.5:8,absent"
            .parse()
            .unwrap();
        assert_eq!(
            f.0,
            vec![
                CompassFault::Bias(20f64.to_radians()),
                CompassFault::Field {
                    amplitude: 10f64.to_radians(),
                    scale: 2.5,
                    seed: 5
                },
                CompassFault::Dropout {
                    probability: 0.5,
                    seed: 8
                },
                CompassFault::Absent,
            ]
        );
    }

    #[test]
    fn bad_command_lines_name_the_bad_token() {
        let cases = [
            ("", "expected"),
            ("nonsense", "'nonsense'"),
            ("bias", "bias:DEG"),
            ("bias:", "'bias:'"),
            ("bias:x", "'x'"),
            ("bias:1:2", "bias:DEG"),
            ("bias:inf", "finite"),
            ("bias:NaN", "finite"),
            ("field", "field:DEG[:SEED[:SCALE_M]]"),
            ("field:200", "0 to 180"),
            ("field:-1", "0 to 180"),
            ("field:10:-1", "seed"),
            ("field:10:1.5", "seed"),
            ("field:10:1:0", "scale"),
            ("field:10:1:-3", "scale"),
            ("field:10:1:abc", "scale"),
            ("field:10:1:3:4", "field:DEG[:SEED[:SCALE_M]]"),
            ("dropout", "dropout:P[:SEED]"),
            ("dropout:2", "0 to 1"),
            ("dropout:0.1:x", "seed"),
            ("dropout:0.1:1:2", "dropout:P[:SEED]"),
            ("absent:1", "absent"),
            ("absent,,bias:1", "empty"),
            ("absent,", "empty"),
            ("none,absent", "none"),
            ("bias:1,wobble:2", "'wobble:2'"),
            ("field:10:99999999999999999999999", "seed"),
        ];
        for (input, word) in cases {
            let e = input.parse::<CompassFaults>().unwrap_err();
            assert!(e.contains(word), "'{input}': {e} should contain {word}");
            assert!(
                e.contains("expected") || e.contains("must") || e.contains("is not"),
                "{e}"
            );
        }
    }

    /// Random strings over the parser's alphabet (and some strangers): it never
    /// panics, and what it takes it writes back and takes again.
    #[test]
    fn the_parser_survives_random_strings_and_round_trips() {
        const ALPHABET: &[&str] = &[
            "absent",
            "bias",
            "field",
            "dropout",
            "none",
            ":",
            ":",
            ",",
            ",",
            "0",
            "1",
            "2",
            "9",
            ".",
            "-",
            "+",
            "e",
            "inf",
            "NaN",
            " ",
            "40",
            "0.5",
            "180",
            "x",
            "é",
            "∞",
            "\0",
            "18446744073709551616",
        ];
        let mut rng = SplitMix64::new(2024);
        let mut accepted = 0;
        for _ in 0..20_000 {
            let len = (rng.next_unit() * 12.0) as usize;
            let s: String = (0..len)
                .map(|_| ALPHABET[(rng.next_unit() * ALPHABET.len() as f64) as usize])
                .collect();
            match s.parse::<CompassFaults>() {
                Ok(f) => {
                    accepted += 1;
                    assert!(f.validate().is_ok(), "'{s}' gave invalid {f:?}");
                    round_trips(&f);
                }
                Err(e) => assert!(!e.is_empty()),
            }
        }
        assert!(accepted > 100, "only {accepted} random strings parsed");
    }

    fn round_trips(f: &CompassFaults) {
        let text = f.to_string();
        let back: CompassFaults = text
            .parse()
            .unwrap_or_else(|e| panic!("{f:?} wrote '{text}', which does not parse: {e}"));
        assert_eq!(back.0.len(), f.0.len(), "{text}");
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * (1.0 + a.abs());
        for (a, b) in f.0.iter().zip(&back.0) {
            let same = match (*a, *b) {
                (CompassFault::Absent, CompassFault::Absent) => true,
                (CompassFault::Bias(p), CompassFault::Bias(q)) => close(p, q),
                (
                    CompassFault::Field {
                        amplitude: a1,
                        scale: s1,
                        seed: k1,
                    },
                    CompassFault::Field {
                        amplitude: a2,
                        scale: s2,
                        seed: k2,
                    },
                ) => close(a1, a2) && s1 == s2 && k1 == k2,
                (
                    CompassFault::Dropout {
                        probability: p1,
                        seed: k1,
                    },
                    CompassFault::Dropout {
                        probability: p2,
                        seed: k2,
                    },
                ) => p1 == p2 && k1 == k2,
                _ => false,
            };
            assert!(same, "{a:?} came back as {b:?} through '{text}'");
        }
    }

    #[test]
    fn display_writes_the_command_line_back() {
        for s in [
            "none",
            "absent",
            "bias:20",
            "bias:-7.5",
            "field:40:1:3",
            "field:12.5:99:0.75",
            "dropout:0.25:1",
            "field:40:3:3,dropout:0.1:5,bias:2",
        ] {
            let f: CompassFaults = s.parse().unwrap();
            round_trips(&f);
            assert_eq!(f.to_string(), s, "written back as it was given");
        }
        assert_eq!(
            "field:40".parse::<CompassFaults>().unwrap().to_string(),
            "field:40:1:3"
        );
        assert_eq!(CompassFaults::none().to_string(), "none");
    }
}
