//! A ring of sonar transducers: where each one sits on the robot, how wide its
//! beam is and how far it hears, and what a reading says about the floor
//! around the robot.
//!
//! A sonar reports the distance of the first echo in its beam, not where in
//! the beam the echo came from: a reading `r` says that something is on the
//! arc of radius `r` across the beam, somewhere (the classic sonar model of
//! occupancy grids). [`SonarRing::echo_points`] turns readings into points
//! on those arcs, in the robot's frame, for an avoidance layer to keep clear
//! of; a reading at the maximum range is no echo and says nothing.
//!
//! Frames: the robot's, x forward, y to the left, angles counter-clockwise
//! from forward, metres and radians.

use std::time::Duration;

use cataglyph_core::Pose2;
use serde::Serialize;

/// One transducer of a ring.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transducer {
    /// Position on the robot, metres forward of its centre.
    pub x: f64,
    /// Position on the robot, metres to the left of its centre.
    pub y: f64,
    /// Where its beam points, radians counter-clockwise from forward.
    pub angle: f64,
}

/// A ring of sonars as the base reports them: transducer `n` of the list is
/// sonar number `n` of the base's readings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SonarRing {
    /// The transducers, by sonar number.
    pub transducers: Vec<Transducer>,
    /// Half the beam's opening, radians: an echo anywhere within this of the
    /// axis gives the reading.
    pub beam_half_width: f64,
    /// The farthest echo heard, metres; a reading at or beyond it is no echo.
    pub max_range: f64,
    /// Time between two readings of the same transducer (the ring fires in
    /// turn): how old a reading may be.
    pub cycle: Duration,
}

/// Points per echo arc in [`SonarRing::echo_points`]: the axis and both
/// edges of the beam, and two between.
const ARC_POINTS: usize = 5;

impl SonarRing {
    /// The Pioneer 2AT's ring: eight sonars in front (90, 50, 30, 10, -10,
    /// -30, -50, -90 degrees) and eight at the back, where ARIA's parameter
    /// file of the P2AT puts them; Polaroid transducers with a beam of about
    /// 30 degrees and echoes up to 5 m; the firmware fires them in turn,
    /// each one every 0.4 s (four readings a SIP at 10 SIPs a second).
    pub fn p2at() -> Self {
        const UNITS: [(f64, f64, f64); 16] = [
            (147.0, 136.0, 90.0),
            (193.0, 119.0, 50.0),
            (227.0, 79.0, 30.0),
            (245.0, 27.0, 10.0),
            (245.0, -27.0, -10.0),
            (227.0, -79.0, -30.0),
            (193.0, -119.0, -50.0),
            (147.0, -136.0, -90.0),
            (-144.0, -136.0, -90.0),
            (-189.0, -119.0, -130.0),
            (-223.0, -79.0, -150.0),
            (-241.0, -27.0, -170.0),
            (-241.0, 27.0, 170.0),
            (-223.0, 79.0, 150.0),
            (-189.0, 119.0, 130.0),
            (-144.0, 136.0, 90.0),
        ];
        SonarRing {
            transducers: UNITS
                .iter()
                .map(|&(x, y, a)| Transducer {
                    x: x / 1000.0,
                    y: y / 1000.0,
                    angle: a.to_radians(),
                })
                .collect(),
            beam_half_width: 15f64.to_radians(),
            max_range: 5.0,
            cycle: Duration::from_millis(400),
        }
    }

    /// Why the ring cannot work, if it cannot: no transducer, a position or
    /// angle that is not a number, a beam not between 0 and 90 degrees, a
    /// range that is not positive.
    pub fn check(&self) -> Result<(), String> {
        if self.transducers.is_empty() {
            return Err("a sonar ring needs at least one transducer".into());
        }
        if let Some((n, _)) = self
            .transducers
            .iter()
            .enumerate()
            .find(|(_, t)| ![t.x, t.y, t.angle].iter().all(|v| v.is_finite()))
        {
            return Err(format!("sonar {n}: its position or angle is not a number"));
        }
        let hw = self.beam_half_width;
        if !(hw > 0.0 && hw < std::f64::consts::FRAC_PI_2) {
            return Err(format!(
                "the beam's half width {:.1} degrees must be between 0 and 90",
                hw.to_degrees()
            ));
        }
        if !(self.max_range.is_finite() && self.max_range > 0.0) {
            return Err(format!(
                "the sonar's maximum range {} m must be positive",
                self.max_range
            ));
        }
        Ok(())
    }

    /// Whether a reading of `range` metres is an echo: positive, a number,
    /// and short of the maximum range (a sonar that hears nothing reports
    /// its maximum, or more).
    pub fn is_echo(&self, range: f64) -> bool {
        range.is_finite() && range > 0.0 && range < self.max_range * 0.999
    }

    /// Where the echoes of `readings` (sonar number, metres) may lie, in the
    /// robot's frame: points across each echo's arc. Readings of numbers the
    /// ring does not have, and readings that are no echo, give none.
    pub fn echo_points(&self, readings: &[(u8, f64)]) -> Vec<[f64; 2]> {
        let mut points = Vec::with_capacity(readings.len() * ARC_POINTS);
        for &(n, r) in readings {
            let Some(t) = self.transducers.get(n as usize) else {
                continue;
            };
            if !self.is_echo(r) {
                continue;
            }
            for k in 0..ARC_POINTS {
                let f = k as f64 / (ARC_POINTS - 1) as f64 * 2.0 - 1.0;
                let a = t.angle + f * self.beam_half_width;
                points.push([t.x + r * a.cos(), t.y + r * a.sin()]);
            }
        }
        points
    }

    /// Where transducer `t` sits and points in the world when the robot is
    /// at `pose`: its position and its beam's axis.
    pub fn in_world(t: &Transducer, pose: Pose2) -> Pose2 {
        let (s, c) = pose.heading.sin_cos();
        Pose2::new(
            pose.x + c * t.x - s * t.y,
            pose.y + s * t.x + c * t.y,
            pose.heading + t.angle,
        )
    }
}

/// What a simulated sonar hears: the range (metres) each transducer of a
/// ring reads with the robot truly at a pose, or `None` without an echo. The
/// simulated robot and the Pioneer simulator take their readings from one.
pub trait SonarRanger: Send {
    /// The ring it simulates.
    fn ring(&self) -> &SonarRing;
    /// The reading of sonar `n` with the robot at `truth`.
    fn range(&mut self, truth: Pose2, n: u8) -> Option<f64>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_p2at_ring_is_symmetric_and_valid() {
        let ring = SonarRing::p2at();
        ring.check().unwrap();
        assert_eq!(ring.transducers.len(), 16);
        // Left and right mirror each other: sonar n and 7 - n in front.
        for n in 0..8 {
            let (a, b) = (ring.transducers[n], ring.transducers[7 - n]);
            assert_eq!(a.x, b.x);
            assert_eq!(a.y, -b.y);
            assert!((a.angle + b.angle).abs() < 1e-12);
        }
        // Sonar 3 looks 10 degrees left of forward from the front.
        let t = ring.transducers[3];
        assert!(t.x > 0.2 && (t.angle.to_degrees() - 10.0).abs() < 1e-9);
    }

    #[test]
    fn echoes_become_points_on_their_arc() {
        let ring = SonarRing::p2at();
        // Sonar 3 reads 1 m; sonar 4 hears nothing; sonar 40 does not exist.
        let pts = ring.echo_points(&[(3, 1.0), (4, 5.0), (40, 1.0), (5, f64::NAN)]);
        assert_eq!(pts.len(), ARC_POINTS);
        let t = ring.transducers[3];
        for p in &pts {
            let d = (p[0] - t.x).hypot(p[1] - t.y);
            assert!((d - 1.0).abs() < 1e-12);
            let a = (p[1] - t.y).atan2(p[0] - t.x);
            assert!((a - t.angle).abs() <= ring.beam_half_width + 1e-12);
        }
        // Both edges of the beam are there.
        let angles: Vec<f64> = pts
            .iter()
            .map(|p| (p[1] - t.y).atan2(p[0] - t.x) - t.angle)
            .collect();
        assert!(angles
            .iter()
            .any(|a| (a - ring.beam_half_width).abs() < 1e-9));
        assert!(angles
            .iter()
            .any(|a| (a + ring.beam_half_width).abs() < 1e-9));
    }

    #[test]
    fn a_transducer_in_the_world() {
        let t = Transducer {
            x: 0.2,
            y: 0.1,
            angle: 0.5,
        };
        let w = SonarRing::in_world(&t, Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2));
        assert!((w.x - 0.9).abs() < 1e-12 && (w.y - 2.2).abs() < 1e-12);
        assert!((w.heading - (0.5 + std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
    }

    #[test]
    fn rings_that_cannot_work_are_refused() {
        let mut ring = SonarRing::p2at();
        ring.beam_half_width = 0.0;
        assert!(ring.check().is_err());
        let mut ring = SonarRing::p2at();
        ring.transducers[2].angle = f64::NAN;
        assert!(ring.check().unwrap_err().contains("sonar 2"));
        let mut ring = SonarRing::p2at();
        ring.max_range = -1.0;
        assert!(ring.check().is_err());
        ring.transducers.clear();
        assert!(ring.check().is_err());
    }
}
