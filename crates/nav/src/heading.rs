//! Where the loop's heading comes from: the magnetic compass, the robot's own
//! images, or both, with odometry between fixes.
//!
//! The ALV needs every snapshot in one frame (the paper uses a compass);
//! indoors a magnetic compass is disturbed by steel and wiring, and many
//! robots carry none. A [`HeadingTracker`] gives the loop a heading at every
//! step, in the map's frame, from the source chosen ([`HeadingMode`]):
//!
//! - **robot**: the magnetic compass as it reads;
//! - **visual**: fixes from the images, against the place the robot homes to
//!   (or was localised at): the rotation of the verified two-view geometry
//!   plus the place's stored heading ([`VisualFix::Map`]), or, without a
//!   verified match, the image-difference compass over the panorama's strip
//!   against the place's ([`VisualFix::Strip`]);
//! - **fused**: the magnetic compass corrected by the visual fixes: each fix
//!   measures the compass's bias where the robot stands (indoors it varies
//!   from metre to metre), a fix that disagrees with the corrected compass by
//!   more than [`HeadingConfig::gate`] is an outlier (two in a row that agree
//!   with each other replace the bias), and between fixes the compass minus
//!   the latest bias is the heading.
//!
//! Whatever the mode, a step with no reading and no fix takes the last
//! heading turned by odometry, for at most [`HeadingConfig::max_odometry`]
//! metres of driving; beyond that the tracker says so and the loop stops the
//! robot rather than drive on a stale heading.

use cataglyph_core::angle::wrap_pi;
use cataglyph_core::{Pose2, Strip};
use cataglyph_homing::{strip_rotation, StripRotation};
use cataglyph_localize::Hypothesis;
use serde::Serialize;

use crate::{LostReason, NavPlace};

/// Which heading the loop steers by (`navigate --compass`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeadingMode {
    /// The magnetic compass as it reads.
    Robot,
    /// Fixes from the images only; the compass is never read.
    Visual,
    /// The magnetic compass corrected by the visual fixes.
    Fused,
}

impl HeadingMode {
    /// Every mode, in the order of the command line's help.
    pub const ALL: [HeadingMode; 3] = [HeadingMode::Robot, HeadingMode::Visual, HeadingMode::Fused];

    /// The default for a robot: fused when its compass reads, visual when it
    /// has none.
    pub fn default_for(compass_reads: bool) -> Self {
        if compass_reads {
            HeadingMode::Fused
        } else {
            HeadingMode::Visual
        }
    }

    /// The command line's name.
    pub fn name(self) -> &'static str {
        match self {
            HeadingMode::Robot => "robot",
            HeadingMode::Visual => "visual",
            HeadingMode::Fused => "fused",
        }
    }

    /// Whether the mode takes fixes from the images.
    pub fn uses_images(self) -> bool {
        self != HeadingMode::Robot
    }

    /// Whether the mode reads the magnetic compass.
    pub fn uses_compass(self) -> bool {
        self != HeadingMode::Visual
    }
}

impl std::fmt::Display for HeadingMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for HeadingMode {
    type Err = String;

    /// `robot`, `visual`, `fused`, or `none` (a robot without a compass: the
    /// same as `visual`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "robot" => Ok(HeadingMode::Robot),
            "visual" | "none" => Ok(HeadingMode::Visual),
            "fused" => Ok(HeadingMode::Fused),
            _ => Err(format!(
                "compass '{s}': expected robot, visual, fused or none (no compass: visual)"
            )),
        }
    }
}

/// A heading measured from the images, in the map's frame, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VisualFix {
    /// The rotation of the verified geometry against a place's signature,
    /// plus the place's heading.
    Map(f64),
    /// The image-difference compass against a place's strip, plus the
    /// place's heading.
    Strip(f64),
}

impl VisualFix {
    /// The heading, radians.
    pub fn heading(self) -> f64 {
        match self {
            VisualFix::Map(h) | VisualFix::Strip(h) => h,
        }
    }

    fn source(self) -> HeadingSource {
        match self {
            VisualFix::Map(_) => HeadingSource::Map,
            VisualFix::Strip(_) => HeadingSource::Strip,
        }
    }
}

/// The heading of a view from its verified geometry against `place`: the
/// rotation between the two panoramas plus the heading the place's was taken
/// at.
pub fn map_fix(place: &NavPlace, verified: &Hypothesis) -> f64 {
    // `heading` is the place's panorama's heading relative to the view's.
    wrap_pi(place.compass - verified.heading)
}

/// The image-difference compass of a view's strip against `place`'s: the
/// rotation found and the view's heading it gives (the rotation plus the
/// place's heading); `None` when the place has no strip or the strips do
/// not compare.
pub fn strip_compass(place: &NavPlace, strip: &Strip) -> Option<(StripRotation, f64)> {
    let r = strip_rotation(strip, place.strip.as_ref()?).ok()?;
    Some((r, wrap_pi(place.compass + r.rotation)))
}

/// The heading of a view from [`strip_compass`] against `place`; `None` also
/// when the minimum is less distinct than `min_distinctness`.
pub fn strip_fix(place: &NavPlace, strip: &Strip, min_distinctness: f64) -> Option<f64> {
    strip_compass(place, strip)
        .filter(|(r, _)| r.distinctness >= min_distinctness)
        .map(|(_, h)| h)
}

/// The visual fix of a view against `place`: the verified geometry's when
/// there is one, else the strip's.
pub fn visual_fix(
    place: &NavPlace,
    verified: Option<&Hypothesis>,
    strip: Option<&Strip>,
    min_distinctness: f64,
) -> Option<VisualFix> {
    if let Some(h) = verified {
        return Some(VisualFix::Map(map_fix(place, h)));
    }
    strip
        .and_then(|s| strip_fix(place, s, min_distinctness))
        .map(VisualFix::Strip)
}

/// What gave a step's heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeadingSource {
    /// The magnetic compass.
    Compass,
    /// The verified geometry against a place.
    Map,
    /// The image-difference compass against a place.
    Strip,
    /// The magnetic compass less its bias measured by the latest fix.
    Fused,
    /// The last heading turned by odometry.
    Odometry,
}

/// The heading of one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Heading {
    /// Radians counter-clockwise, the map's frame.
    pub value: f64,
    /// Where it came from.
    pub source: HeadingSource,
    /// Metres driven since the last reading or fix (0 unless odometry).
    pub odometry_m: f64,
}

/// Settings of the tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingConfig {
    /// Metres the robot may drive on odometry alone before it stops (2.0).
    pub max_odometry: f64,
    /// Fused: a fix further than this from the corrected compass is an
    /// outlier, radians (15 degrees), at the spot where the bias was last
    /// measured ...
    pub gate: f64,
    /// ... plus this much per metre the robot has moved since (30 degrees
    /// a metre: indoors the bias changes over metres, so a bias measured
    /// far away says little here).
    pub gate_per_metre: f64,
    /// Fused: the share of a new fix's bias taken into the estimate (1: the
    /// latest measurement; below 1 smooths the compass's noise out of the
    /// bias, at the cost of lagging behind a field that changes as the
    /// robot moves).
    pub bias_gain: f64,
    /// The image-difference compass's fix counts when its minimum is at
    /// least this distinct ([`cataglyph_homing::StripRotation::distinctness`]).
    pub min_distinctness: f64,
}

impl Default for HeadingConfig {
    fn default() -> Self {
        Self {
            max_odometry: 2.0,
            gate: 15f64.to_radians(),
            gate_per_metre: 30f64.to_radians(),
            bias_gain: 1.0,
            min_distinctness: 0.3,
        }
    }
}

/// What the tracker noticed besides the heading, for the loop's events.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeadingNote {
    /// Nothing worth telling.
    None,
    /// No reading and no fix: the heading is odometry's from here.
    Lost,
    /// A reading or fix again after odometry.
    Regained,
    /// Fused: a visual fix disagreed with the corrected compass (radians:
    /// fix minus corrected compass) and was set aside.
    Outlier(f64),
    /// Fused: two fixes in a row disagreed the same way; the bias was reset.
    BiasReset(f64),
}

/// The heading across a run (see the module's documentation).
#[derive(Debug, Clone)]
pub struct HeadingTracker {
    mode: HeadingMode,
    config: HeadingConfig,
    /// The last heading given and the odometry pose then.
    last: Option<(f64, Pose2)>,
    /// Metres driven on odometry alone since the last reading or fix.
    odometry_m: f64,
    /// Fused: the compass's bias (reading minus true heading), and the
    /// odometry position where it was last measured.
    bias: Option<(f64, (f64, f64))>,
    /// Fused: the bias implied by the last outlier, if the last fix was one.
    outlier: Option<f64>,
}

impl HeadingTracker {
    /// A tracker for `mode`.
    pub fn new(mode: HeadingMode, config: HeadingConfig) -> Self {
        Self {
            mode,
            config,
            last: None,
            odometry_m: 0.0,
            bias: None,
            outlier: None,
        }
    }

    /// Its mode.
    pub fn mode(&self) -> HeadingMode {
        self.mode
    }

    /// Whether it has given a heading yet (odometry can carry one).
    pub fn has_heading(&self) -> bool {
        self.last.is_some()
    }

    /// The last heading given, carried by odometry to the `odometry` pose
    /// (`None` before the first).
    pub fn carried(&self, odometry: Pose2) -> Option<f64> {
        self.last
            .map(|(h, at)| wrap_pi(h + odometry.heading - at.heading))
    }

    /// The fused mode's present bias estimate, radians.
    pub fn bias(&self) -> Option<f64> {
        self.bias.map(|(b, _)| b)
    }

    /// The heading now, from the odometry pose, the compass reading (ignored
    /// unless the mode reads it) and the visual fix (ignored unless the mode
    /// takes them); with what the tracker noticed. An error when there is no
    /// heading at all (no reading or fix yet) or odometry has carried it too
    /// far.
    pub fn update(
        &mut self,
        odometry: Pose2,
        compass: Option<f64>,
        fix: Option<VisualFix>,
    ) -> Result<(Heading, HeadingNote), LostReason> {
        let compass = compass
            .filter(|c| c.is_finite())
            .filter(|_| self.mode.uses_compass());
        let fix = fix
            .filter(|f| f.heading().is_finite())
            .filter(|_| self.mode.uses_images());
        let mut note = HeadingNote::None;
        let measured = match self.mode {
            HeadingMode::Robot => compass.map(|c| (wrap_pi(c), HeadingSource::Compass)),
            HeadingMode::Visual => fix.map(|f| (wrap_pi(f.heading()), f.source())),
            HeadingMode::Fused => self.fuse((odometry.x, odometry.y), compass, fix, &mut note),
        };
        let heading = match measured {
            Some((value, source)) => {
                if self.odometry_m > 0.0 {
                    note = HeadingNote::Regained;
                }
                self.odometry_m = 0.0;
                Heading {
                    value,
                    source,
                    odometry_m: 0.0,
                }
            }
            None => {
                let (h, at) = self.last.ok_or(LostReason::NoHeading {
                    mode: self.mode.name(),
                })?;
                if self.odometry_m == 0.0 {
                    note = HeadingNote::Lost;
                }
                self.odometry_m += (odometry.x - at.x).hypot(odometry.y - at.y);
                if self.odometry_m > self.config.max_odometry {
                    return Err(LostReason::StaleHeading {
                        mode: self.mode.name(),
                        driven_m: self.odometry_m,
                        limit_m: self.config.max_odometry,
                    });
                }
                Heading {
                    value: wrap_pi(h + (odometry.heading - at.heading)),
                    source: HeadingSource::Odometry,
                    odometry_m: self.odometry_m,
                }
            }
        };
        self.last = Some((heading.value, odometry));
        Ok((heading, note))
    }

    /// The fused heading at odometry position `here` from a compass reading
    /// and a fix, either missing.
    fn fuse(
        &mut self,
        here: (f64, f64),
        compass: Option<f64>,
        fix: Option<VisualFix>,
        note: &mut HeadingNote,
    ) -> Option<(f64, HeadingSource)> {
        match (compass, fix) {
            (None, None) => None,
            (None, Some(f)) => Some((wrap_pi(f.heading()), f.source())),
            (Some(c), None) => Some(match self.bias {
                Some((b, _)) => (wrap_pi(c - b), HeadingSource::Fused),
                None => (wrap_pi(c), HeadingSource::Compass),
            }),
            (Some(c), Some(f)) => {
                let implied = wrap_pi(c - f.heading());
                let Some((b, at)) = self.bias else {
                    self.bias = Some((implied, here));
                    return Some((wrap_pi(f.heading()), f.source()));
                };
                let moved = (here.0 - at.0).hypot(here.1 - at.1);
                let gate = self.config.gate + self.config.gate_per_metre * moved;
                let off = wrap_pi(implied - b);
                if off.abs() <= gate {
                    self.outlier = None;
                    self.bias = Some((wrap_pi(b + self.config.bias_gain * off), here));
                    return Some((wrap_pi(f.heading()), f.source()));
                }
                // The fix disagrees. Twice in a row the same way: the bias
                // has changed (the robot moved into another part of the
                // field, or the first bias was measured on a wrong fix).
                match self.outlier.take() {
                    Some(prev) if wrap_pi(prev - implied).abs() <= self.config.gate => {
                        self.bias = Some((implied, here));
                        *note = HeadingNote::BiasReset(implied);
                        Some((wrap_pi(f.heading()), f.source()))
                    }
                    _ => {
                        self.outlier = Some(implied);
                        *note = HeadingNote::Outlier(wrap_pi(f.heading() - (c - b)));
                        Some((wrap_pi(c - b), HeadingSource::Fused))
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, heading: f64) -> Pose2 {
        Pose2::new(x, 0.0, heading)
    }

    #[test]
    fn modes_parse_and_print() {
        for m in HeadingMode::ALL {
            assert_eq!(m.name().parse::<HeadingMode>().unwrap(), m);
        }
        assert_eq!("none".parse::<HeadingMode>().unwrap(), HeadingMode::Visual);
        assert!("north"
            .parse::<HeadingMode>()
            .unwrap_err()
            .contains("north"));
        assert_eq!(HeadingMode::default_for(true), HeadingMode::Fused);
        assert_eq!(HeadingMode::default_for(false), HeadingMode::Visual);
    }

    #[test]
    fn odometry_carries_the_heading_for_a_set_distance_then_stops() {
        let mut t = HeadingTracker::new(HeadingMode::Visual, HeadingConfig::default());
        // No fix ever: no heading.
        assert!(matches!(
            t.update(at(0.0, 0.0), Some(1.0), None),
            Err(LostReason::NoHeading { .. })
        ));
        let (h, _) = t
            .update(at(0.0, 0.3), None, Some(VisualFix::Map(1.0)))
            .unwrap();
        assert_eq!((h.value, h.source), (1.0, HeadingSource::Map));
        // The robot turns by 0.2 on odometry and drives 1.5 m.
        let (h, note) = t.update(at(1.5, 0.5), None, None).unwrap();
        assert!((h.value - 1.2).abs() < 1e-12 && h.source == HeadingSource::Odometry);
        assert_eq!(note, HeadingNote::Lost);
        // 1.0 m more is beyond 2 m: stop.
        let e = t.update(at(2.5, 0.5), None, None).unwrap_err();
        assert!(matches!(e, LostReason::StaleHeading { .. }));
        assert!(e.to_string().contains("2.5"), "{e}");
    }

    #[test]
    fn a_fix_ends_the_odometry_run() {
        let mut t = HeadingTracker::new(HeadingMode::Robot, HeadingConfig::default());
        t.update(at(0.0, 0.0), Some(0.1), None).unwrap();
        t.update(at(1.0, 0.0), None, None).unwrap();
        let (h, note) = t.update(at(2.0, 0.0), Some(0.2), None).unwrap();
        assert_eq!(
            (h.source, note),
            (HeadingSource::Compass, HeadingNote::Regained)
        );
        // The fix is not the robot mode's: ignored.
        let (h, _) = t
            .update(at(3.0, 0.0), Some(0.3), Some(VisualFix::Map(2.0)))
            .unwrap();
        assert_eq!(h.value, 0.3);
    }

    #[test]
    fn fused_removes_a_bias_that_varies_and_sets_outliers_aside() {
        let mut t = HeadingTracker::new(HeadingMode::Fused, HeadingConfig::default());
        let bias = |x: f64| 0.6 * (x / 3.0).sin(); // up to 34 degrees
        let truth = 0.4;
        for i in 0..20 {
            let x = f64::from(i) * 0.25;
            let c = truth + bias(x);
            // Fixes on even steps only.
            let fix = (i % 2 == 0).then_some(VisualFix::Map(truth));
            let (h, _) = t.update(at(x, 0.0), Some(c), fix).unwrap();
            // Between fixes, off by the bias's change over one step at most
            // (0.2 rad/m here: 2.9 degrees in 0.25 m).
            assert!((h.value - truth).abs() < 3f64.to_radians(), "{i}: {h:?}");
        }
        // One wrong fix: set aside, the corrected compass holds.
        let x = 5.0;
        let (h, note) = t
            .update(
                at(x, 0.0),
                Some(truth + bias(x)),
                Some(VisualFix::Strip(truth + 1.0)),
            )
            .unwrap();
        assert!(matches!(note, HeadingNote::Outlier(_)), "{note:?}");
        assert!((h.value - truth).abs() < 3f64.to_radians());
        // The compass jumps by 40 degrees for good (a new part of the
        // building): two fixes in a row agree, the bias resets.
        let jump = 40f64.to_radians();
        let c = truth + bias(x) + jump;
        t.update(at(x, 0.0), Some(c), Some(VisualFix::Map(truth)))
            .unwrap();
        let (_, note) = t
            .update(at(x, 0.0), Some(c), Some(VisualFix::Map(truth)))
            .unwrap();
        assert!(matches!(note, HeadingNote::BiasReset(_)), "{note:?}");
        let (h, _) = t.update(at(x, 0.0), Some(c), None).unwrap();
        assert!((h.value - truth).abs() < 1e-9, "{h:?}");
    }
}
