//! The robot's side of P2OS: server information packets (SIPs), the
//! conversion factors by subclass and the odometry that unwraps the 15-bit
//! positions.
//!
//! Pure: no I/O.

use std::f64::consts::TAU;

use cataglyph_core::{angle::wrap_pi, Pose2};

use crate::codec::{CodecError, Packet};

/// SIP ID of a robot at rest.
pub const SIP_STOPPED: u8 = 0x32;
/// SIP ID of a robot in motion.
pub const SIP_MOVING: u8 = 0x33;

/// Positions are 15-bit counters.
const POS_MODULUS: i64 = 0x8000;
/// A jump larger than this between two SIPs is a wrap of the counter.
const WRAP_JUMP: i64 = 0x1000;
/// THPOS counts a full turn in 4096 units.
const ANGLE_UNITS: f64 = 4096.0;

/// Conversion factors of one kind of robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams {
    /// Millimetres per position unit (DistConv).
    pub dist_conv_mm: f64,
    /// Millimetres per sonar range unit (RangeConv).
    pub range_conv_mm: f64,
    /// Radians per heading unit (AngleConv).
    pub angle_conv_rad: f64,
    /// Millimetres per second per velocity unit (VelConv).
    pub vel_conv: f64,
    /// Rotational velocity in rad/s per mm/s of half the wheel-speed difference (DiffConv).
    pub diff_conv: f64,
    /// Millimetres per second per VEL2 unit.
    pub vel2_divisor: f64,
    /// Top translational speed, mm/s.
    pub top_vel_mm_s: f64,
    /// Top rotational speed, degrees per second.
    pub top_rot_vel_deg_s: f64,
}

/// The subclasses whose conversion factors are known.
pub const KNOWN_SUBCLASSES: &[&str] = &["p2at", "p2at8", "p2at8+"];

impl RobotParams {
    /// The factors of a Pioneer 2AT of the given subclass (case-insensitive), or
    /// `None` for a subclass whose factors are not known: guessing them would give
    /// silently wrong odometry.
    pub fn for_subclass(subclass: &str) -> Option<RobotParams> {
        let (dist, range) = match subclass.to_ascii_lowercase().as_str() {
            "p2at" => (1.32, 0.268),
            "p2at8" => (1.32, 1.0),
            "p2at8+" => (0.465, 1.0),
            _ => return None,
        };
        Some(RobotParams {
            dist_conv_mm: dist,
            range_conv_mm: range,
            angle_conv_rad: TAU / ANGLE_UNITS,
            vel_conv: 1.0,
            diff_conv: 0.0034,
            vel2_divisor: 20.0,
            top_vel_mm_s: 1200.0,
            top_rot_vel_deg_s: 300.0,
        })
    }

    /// Wheel speeds (mm/s) of a body velocity: `v` mm/s forward, `w` rad/s counter-clockwise.
    pub fn wheels_of(&self, v_mm_s: f64, w_rad_s: f64) -> (f64, f64) {
        let half_diff = w_rad_s / self.diff_conv;
        (v_mm_s - half_diff, v_mm_s + half_diff)
    }

    /// Body velocity (mm/s, rad/s) of wheel speeds in mm/s.
    pub fn body_of(&self, left_mm_s: f64, right_mm_s: f64) -> (f64, f64) {
        (
            (left_mm_s + right_mm_s) / 2.0,
            (right_mm_s - left_mm_s) / 2.0 * self.diff_conv,
        )
    }
}

/// A server information packet as the robot sends it, in raw units.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Sip {
    /// ID 0x33 rather than 0x32.
    pub moving: bool,
    /// XPOS, the low 15 bits of a wrapping counter.
    pub x: u16,
    /// YPOS, as `x`.
    pub y: u16,
    /// THPOS, heading units.
    pub th: i16,
    /// Left wheel velocity, mm/s.
    pub left_vel: i16,
    /// Right wheel velocity, mm/s.
    pub right_vel: i16,
    /// Battery, tenths of a volt.
    pub battery: u8,
    /// Bytes 12 and 13: stall bits and bumpers.
    pub stall_bumpers: [u8; 2],
    /// Heading setpoint, heading units.
    pub control: i16,
    /// Motors, sonar arrays, e-stop.
    pub flags: u16,
    /// Compass, units of 2 degrees.
    pub compass: u8,
    /// Sonar readings: (sonar number, range units).
    pub sonar: Vec<(u8, u16)>,
    /// Firmware-dependent fields after the sonar readings.
    pub tail: Vec<u8>,
}

/// FLAGS bit: motors enabled.
pub const FLAG_MOTORS: u16 = 1;
/// FLAGS bits 1-4: sonar arrays.
pub const FLAG_SONAR_MASK: u16 = 0b1_1110;
/// FLAGS bit: emergency stop.
pub const FLAG_ESTOP: u16 = 1 << 5;

/// Data bytes of a SIP before the sonar readings.
const SIP_FIXED: usize = 19;

fn le16(d: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([d[at], d[at + 1]])
}

impl Sip {
    /// Reads a SIP; errors for a packet of another ID or one too short.
    pub fn parse(p: &Packet) -> Result<Sip, CodecError> {
        if p.id != SIP_STOPPED && p.id != SIP_MOVING {
            return Err(CodecError::UnexpectedId(p.id));
        }
        let d = &p.data;
        if d.len() < SIP_FIXED {
            return Err(CodecError::Truncated {
                what: "SIP",
                len: d.len(),
                need: SIP_FIXED,
            });
        }
        let count = usize::from(d[18]);
        let need = SIP_FIXED + 3 * count;
        if d.len() < need {
            return Err(CodecError::Truncated {
                what: "SIP sonar readings",
                len: d.len(),
                need,
            });
        }
        let sonar = d[SIP_FIXED..need]
            .chunks_exact(3)
            .map(|c| (c[0], u16::from_le_bytes([c[1], c[2]])))
            .collect();
        Ok(Sip {
            moving: p.id == SIP_MOVING,
            x: le16(d, 0) & 0x7FFF,
            y: le16(d, 2) & 0x7FFF,
            th: le16(d, 4) as i16,
            left_vel: le16(d, 6) as i16,
            right_vel: le16(d, 8) as i16,
            battery: d[10],
            stall_bumpers: [d[11], d[12]],
            control: le16(d, 13) as i16,
            flags: le16(d, 15),
            compass: d[17],
            sonar,
            tail: d[need..].to_vec(),
        })
    }

    /// The packet of this SIP.
    pub fn to_packet(&self) -> Packet {
        let mut d = Vec::with_capacity(SIP_FIXED + 3 * self.sonar.len() + self.tail.len());
        for v in [self.x & 0x7FFF, self.y & 0x7FFF, self.th as u16] {
            d.extend_from_slice(&v.to_le_bytes());
        }
        for v in [self.left_vel, self.right_vel] {
            d.extend_from_slice(&v.to_le_bytes());
        }
        d.push(self.battery);
        d.extend_from_slice(&self.stall_bumpers);
        d.extend_from_slice(&self.control.to_le_bytes());
        d.extend_from_slice(&self.flags.to_le_bytes());
        d.push(self.compass);
        d.push(self.sonar.len() as u8);
        for (n, r) in &self.sonar {
            d.push(*n);
            d.extend_from_slice(&r.to_le_bytes());
        }
        d.extend_from_slice(&self.tail);
        Packet::new(if self.moving { SIP_MOVING } else { SIP_STOPPED }, d)
    }

    /// Left wheel stalled.
    pub fn left_stalled(&self) -> bool {
        self.stall_bumpers[0] & 1 != 0
    }
    /// Right wheel stalled.
    pub fn right_stalled(&self) -> bool {
        self.stall_bumpers[1] & 1 != 0
    }
    /// Rear bumper bits (7 of them).
    pub fn rear_bumpers(&self) -> u8 {
        self.stall_bumpers[0] >> 1
    }
    /// Front bumper bits (7 of them).
    pub fn front_bumpers(&self) -> u8 {
        self.stall_bumpers[1] >> 1
    }
    /// The compass heading, degrees clockwise from north, or `None` for a value a
    /// compass cannot give (the field holds 0..180 units of 2 degrees).
    pub fn compass_deg(&self) -> Option<f64> {
        (self.compass < 180).then(|| f64::from(self.compass) * 2.0)
    }
}

/// The raw counter of a position in millimetres (what a robot puts in XPOS/YPOS).
pub fn position_units(mm: f64, params: &RobotParams) -> u16 {
    ((mm / params.dist_conv_mm).round() as i64).rem_euclid(POS_MODULUS) as u16
}

/// The raw THPOS of a heading in radians.
pub fn heading_units(rad: f64, params: &RobotParams) -> i16 {
    ((rad.rem_euclid(TAU) / params.angle_conv_rad).round() as i64).rem_euclid(4096) as i16
}

/// Dead reckoning from SIPs: unwraps the 15-bit counters into an unbounded pose.
#[derive(Debug, Clone)]
pub struct Odometry {
    params: RobotParams,
    last: Option<(u16, u16)>,
    x_units: i64,
    y_units: i64,
}

fn signed15(raw: u16) -> i64 {
    let v = i64::from(raw & 0x7FFF);
    if v >= POS_MODULUS / 2 {
        v - POS_MODULUS
    } else {
        v
    }
}

fn unwrap_delta(now: u16, before: u16) -> i64 {
    let mut d = i64::from(now) - i64::from(before);
    if d > WRAP_JUMP {
        d -= POS_MODULUS;
    } else if d < -WRAP_JUMP {
        d += POS_MODULUS;
    }
    d
}

impl Odometry {
    /// Odometry with the robot's factors, before any SIP.
    pub fn new(params: RobotParams) -> Self {
        Odometry {
            params,
            last: None,
            x_units: 0,
            y_units: 0,
        }
    }

    fn units_after(&self, sip: &Sip) -> (i64, i64) {
        match self.last {
            // The first SIP sets where the counters stand, read as signed 15-bit
            // values: a robot just behind its origin reads 0x7FFF, not 43 m.
            None => (signed15(sip.x), signed15(sip.y)),
            Some((lx, ly)) => (
                self.x_units + unwrap_delta(sip.x, lx),
                self.y_units + unwrap_delta(sip.y, ly),
            ),
        }
    }

    fn pose_of(&self, (xu, yu): (i64, i64), th: i16) -> Pose2 {
        let k = self.params.dist_conv_mm / 1000.0;
        Pose2::new(
            xu as f64 * k,
            yu as f64 * k,
            wrap_pi(f64::from(th) * self.params.angle_conv_rad),
        )
    }

    /// The pose this SIP would give, without taking it in.
    pub fn peek(&self, sip: &Sip) -> Pose2 {
        self.pose_of(self.units_after(sip), sip.th)
    }

    /// Takes the SIP in and returns the pose, metres and radians.
    pub fn accept(&mut self, sip: &Sip) -> Pose2 {
        let units = self.units_after(sip);
        self.x_units = units.0;
        self.y_units = units.1;
        self.last = Some((sip.x, sip.y));
        self.pose_of(units, sip.th)
    }

    /// Forgets the counters: the next SIP starts afresh (after SETO).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// HOSTBAUD codes and their rates.
pub const BAUD_CODES: [(u8, u32); 5] = [(0, 9600), (1, 19200), (2, 38400), (3, 57600), (4, 115200)];

/// The rate of a HOSTBAUD code.
pub fn baud_of_code(code: u8) -> Option<u32> {
    BAUD_CODES.iter().find(|(c, _)| *c == code).map(|(_, b)| *b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p2at() -> RobotParams {
        RobotParams::for_subclass("p2at").unwrap()
    }

    #[test]
    fn factors_follow_the_subclass() {
        assert_eq!(p2at().dist_conv_mm, 1.32);
        assert_eq!(p2at().range_conv_mm, 0.268);
        let plus = RobotParams::for_subclass("P2AT8+").unwrap();
        assert_eq!(plus.dist_conv_mm, 0.465);
        assert!((plus.angle_conv_rad - 0.001534).abs() < 1e-6);
        assert!(RobotParams::for_subclass("p3dx").is_none());
    }

    #[test]
    fn wheels_and_body_velocities_invert() {
        let p = p2at();
        let (l, r) = p.wheels_of(300.0, 0.5);
        let (v, w) = p.body_of(l, r);
        assert!((v - 300.0).abs() < 1e-9 && (w - 0.5).abs() < 1e-9);
    }

    #[test]
    fn sip_round_trips_with_sonar_and_tail() {
        let sip = Sip {
            moving: true,
            x: 0x7FF0,
            y: 12,
            th: 1024,
            left_vel: -120,
            right_vel: 130,
            battery: 131,
            stall_bumpers: [0b0000_0011, 0b1000_0000],
            control: 1000,
            flags: FLAG_MOTORS | FLAG_ESTOP,
            compass: 45,
            sonar: vec![(0, 500), (15, 65535)],
            tail: vec![1, 2, 3],
        };
        let back = Sip::parse(&Sip::parse(&sip.to_packet()).unwrap().to_packet()).unwrap();
        assert_eq!(back, sip);
        assert!(back.left_stalled() && !back.right_stalled());
        assert_eq!(back.rear_bumpers(), 1);
        assert_eq!(back.front_bumpers(), 0x40);
        assert_eq!(back.compass_deg(), Some(90.0));
    }

    #[test]
    fn short_sips_are_errors() {
        let mut p = Sip::default().to_packet();
        p.data[18] = 3; // three sonar readings announced, none there
        assert!(matches!(Sip::parse(&p), Err(CodecError::Truncated { .. })));
        p.data.truncate(10);
        assert!(Sip::parse(&p).is_err());
        assert!(Sip::parse(&Packet::new(0x20, vec![0; 30])).is_err());
    }

    #[test]
    fn odometry_unwraps_the_15_bit_counter() {
        let p = p2at();
        let mut odo = Odometry::new(p);
        let mut sip = Sip {
            x: 0x7FFE,
            ..Sip::default()
        };
        let start = odo.accept(&sip);
        assert!(
            (start.x + 2.0 * 1.32e-3).abs() < 1e-12,
            "just behind the origin"
        );
        sip.x = 0x0002; // 4 units further, through the wrap
        let pose = odo.accept(&sip);
        assert!((pose.x - start.x - 4.0 * 1.32e-3).abs() < 1e-12);
        sip.x = 0x7FFC; // and 6 back again
        let pose = odo.accept(&sip);
        assert!((pose.x - start.x + 2.0 * 1.32e-3).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn any_packet_parses_or_errors(id in prop_oneof![Just(0x32u8), Just(0x33), Just(0x02), Just(0x20)],
                                       data in proptest::collection::vec(any::<u8>(), 0..120)) {
            let p = Packet::new(id, data);
            let _ = Sip::parse(&p);
            let _ = crate::identity::RobotIdentity::parse(&p);
            let _ = crate::identity::RobotConfig::parse(&p);
        }

        #[test]
        fn odometry_follows_any_path_through_wraps(steps in proptest::collection::vec(-3000i64..3000, 1..200),
                                                   start in 0i64..0x8000) {
            let p = p2at();
            let mut odo = Odometry::new(p);
            let mut truth = start;
            let first = odo.accept(&Sip { x: truth as u16, ..Sip::default() });
            for s in steps {
                truth += s;
                let pose = odo.accept(&Sip { x: truth.rem_euclid(0x8000) as u16, ..Sip::default() });
                let expect = (truth - start) as f64 * p.dist_conv_mm / 1000.0;
                prop_assert!((pose.x - first.x - expect).abs() < 1e-9);
            }
        }

        #[test]
        fn heading_units_round_trip(h in -10.0f64..10.0) {
            let p = p2at();
            let sip = Sip { th: heading_units(h, &p), ..Sip::default() };
            let pose = Odometry::new(p).accept(&sip);
            prop_assert!(cataglyph_core::angle::angular_difference(pose.heading, h) <= p.angle_conv_rad);
        }
    }
}
