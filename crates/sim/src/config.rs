//! The settings of the simulated robot and the faults to put on it.

use std::f64::consts::PI;

use cataglyph_robot_api::compass::CompassFaults;
use serde::{Deserialize, Serialize};

use super::sonar::SonarNoise;
use super::SimRobotError;

/// The top forward speed of the simulated Pioneer 2AT, m/s.
pub const PIONEER_MAX_SPEED: f64 = 0.5;
/// The top turn rate of the simulated Pioneer 2AT, rad/s (100 degrees per second).
pub const PIONEER_MAX_TURN_RATE: f64 = 100.0 * PI / 180.0;

/// The errors of the odometry. Each motion from rest to rest (a leg driven and
/// stopped, a turn) draws its own errors, so that one leg's error has the
/// statistics named here; a motion that never comes to rest keeps its errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryNoise {
    /// Standard deviation of the relative error of the distance driven
    /// (0.02: 2 % of the distance).
    pub distance_sigma: f64,
    /// Standard deviation of the relative error of the angle turned (0.02).
    pub turn_sigma: f64,
    /// Standard deviation of the heading drift while driving, radians per
    /// metre (0.5 degrees per metre).
    pub drift_sigma: f64,
}

impl OdometryNoise {
    /// Perfect odometry: it reports the true motion.
    pub const NONE: OdometryNoise = OdometryNoise {
        distance_sigma: 0.0,
        turn_sigma: 0.0,
        drift_sigma: 0.0,
    };
}

impl Default for OdometryNoise {
    fn default() -> Self {
        Self {
            distance_sigma: 0.02,
            turn_sigma: 0.02,
            drift_sigma: 0.5f64.to_radians(),
        }
    }
}

/// The compass: true heading plus a fixed bias plus the bias of its faults at
/// the true position plus Gaussian noise, drawn anew at every tick; no reading
/// when the faults say it is absent or dropped. North is the world's +x axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompassNoise {
    /// Bias, radians counter-clockwise (0).
    pub bias: f64,
    /// Standard deviation of the noise, radians (3 degrees).
    pub sigma: f64,
    /// Faults on top (none): a disturbance field, dropouts, no compass at all.
    #[serde(skip_serializing_if = "CompassFaults::is_empty")]
    pub faults: CompassFaults,
}

impl Default for CompassNoise {
    fn default() -> Self {
        Self {
            bias: 0.0,
            sigma: 3f64.to_radians(),
            faults: CompassFaults::none(),
        }
    }
}

/// How the simulated robot is built. Metres, seconds and radians.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimRobotConfig {
    /// Simulated time of one state update, seconds (0.1: the Pioneer's SIP rate).
    pub tick: f64,
    /// Top forward speed; commands are clamped to it ([`PIONEER_MAX_SPEED`]).
    pub max_speed: f64,
    /// Top turn rate; commands are clamped to it ([`PIONEER_MAX_TURN_RATE`]).
    pub max_turn_rate: f64,
    /// Forward acceleration, m/s^2 (0.3, the Pioneer's default).
    pub accel: f64,
    /// Forward deceleration, m/s^2 (0.3).
    pub decel: f64,
    /// Turn acceleration and deceleration, rad/s^2 (100 degrees/s^2).
    pub rot_accel: f64,
    /// Radius of the disc that stands for the robot (0.25, a Pioneer 2AT).
    pub radius: f64,
    /// Height of the robot with its camera mast (1.2): boxes whose underside
    /// is higher let it pass.
    pub height: f64,
    /// Distance between the wheels, for the wheel speeds reported (0.4).
    pub track_width: f64,
    /// Battery voltage reported (13.0).
    pub battery_volts: f64,
    /// The odometry's errors.
    pub odometry: OdometryNoise,
    /// The compass, or `None` for a robot without one.
    pub compass: Option<CompassNoise>,
    /// The Pioneer 2AT's sonar ring, firing with these errors, or `None`
    /// (the default) for a robot with its sonar off.
    pub sonar: Option<SonarNoise>,
    /// Seed of the odometry, compass and sonar errors (0).
    pub seed: u64,
}

impl Default for SimRobotConfig {
    fn default() -> Self {
        Self {
            tick: 0.1,
            max_speed: PIONEER_MAX_SPEED,
            max_turn_rate: PIONEER_MAX_TURN_RATE,
            accel: 0.3,
            decel: 0.3,
            rot_accel: 100f64.to_radians(),
            radius: 0.25,
            height: 1.2,
            track_width: 0.4,
            battery_volts: 13.0,
            odometry: OdometryNoise::default(),
            compass: Some(CompassNoise::default()),
            sonar: None,
            seed: 0,
        }
    }
}

impl SimRobotConfig {
    /// Checks that every number can be simulated.
    pub fn validate(&self) -> Result<(), SimRobotError> {
        let positive = [
            ("tick", self.tick),
            ("top speed", self.max_speed),
            ("top turn rate", self.max_turn_rate),
            ("acceleration", self.accel),
            ("deceleration", self.decel),
            ("turn acceleration", self.rot_accel),
            ("radius", self.radius),
            ("height", self.height),
            ("track width", self.track_width),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimRobotError::Config(format!(
                    "{name} {v} must be positive"
                )));
            }
        }
        if self.tick > 10.0 {
            return Err(SimRobotError::Config(format!(
                "tick {} s is longer than 10 s",
                self.tick
            )));
        }
        let o = &self.odometry;
        let mut sigmas = vec![
            ("odometry distance sigma", o.distance_sigma, 0.1),
            ("odometry turn sigma", o.turn_sigma, 0.1),
            ("odometry drift sigma", o.drift_sigma, 1.0),
            ("battery voltage", self.battery_volts, f64::MAX),
        ];
        if let Some(c) = &self.compass {
            sigmas.push(("compass sigma", c.sigma, PI));
            if !c.bias.is_finite() {
                return Err(SimRobotError::Config("compass bias is not a number".into()));
            }
            c.faults.validate().map_err(SimRobotError::Config)?;
        }
        if let Some(s) = &self.sonar {
            s.validate()?;
        }
        for (name, v, max) in sigmas {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(SimRobotError::Config(format!(
                    "{name} {v} must be within 0..{max}"
                )));
            }
        }
        Ok(())
    }
}

/// Faults to put on the simulated robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SimFaults {
    /// The base takes commands and does not move (the wheels turn freely in
    /// the air, say): no motion, no stall, odometry still.
    pub stuck: bool,
    /// The link is lost: states report
    /// [`LinkState::Lost`](cataglyph_robot_api::LinkState::Lost), every command
    /// and `next_state` fail with
    /// [`DeviceError::LinkLost`](cataglyph_robot_api::DeviceError::LinkLost), and the simulated clock
    /// stands. Losing the link drops the velocity command, as the robot's
    /// watchdog would.
    pub link_lost: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use cataglyph_robot_api::compass::CompassFault;

    #[test]
    fn bad_settings_name_themselves() {
        type Change = fn(&mut SimRobotConfig);
        let cases: [(Change, &str); 7] = [
            (|c| c.tick = 0.0, "tick"),
            (|c| c.tick = 60.0, "tick"),
            (|c| c.accel = f64::NAN, "acceleration"),
            (|c| c.odometry.distance_sigma = 0.5, "distance sigma"),
            (
                |c| {
                    c.compass = Some(CompassNoise {
                        bias: 0.0,
                        sigma: -1.0,
                        ..CompassNoise::default()
                    })
                },
                "compass sigma",
            ),
            (
                |c| {
                    c.compass = Some(CompassNoise {
                        faults: CompassFault::Field {
                            amplitude: 4.0,
                            scale: 3.0,
                            seed: 1,
                        }
                        .into(),
                        ..CompassNoise::default()
                    })
                },
                "compass field amplitude",
            ),
            (
                |c| {
                    c.compass = Some(CompassNoise {
                        faults: CompassFault::Dropout {
                            probability: -0.5,
                            seed: 1,
                        }
                        .into(),
                        ..CompassNoise::default()
                    })
                },
                "compass dropout probability",
            ),
        ];
        for (change, word) in cases {
            let mut cfg = SimRobotConfig::default();
            change(&mut cfg);
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.contains(word), "{e} should name {word}");
        }
        assert!(SimRobotConfig::default().validate().is_ok());
    }
}
