//! Who the robot is: the SYNC2 answer (name, class, subclass) and the
//! configuration packet (the answer to CONFIG). Pure: no I/O.

use crate::codec::{CodecError, Packet};

/// ID of the configuration packet (the answer to CONFIG).
pub const CONFIG_ID: u8 = 0x20;
/// ID of the SYNC2 answer.
pub const IDENTITY_ID: u8 = 0x02;

/// The robot's answer to SYNC2.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RobotIdentity {
    /// The robot's name.
    pub name: String,
    /// Its class, `Pioneer` for this family.
    pub class: String,
    /// Its subclass, which fixes the conversion factors (`p2at`, `p2at8`, ...).
    pub subclass: String,
}

/// Splits NUL-terminated strings off the front of `data`.
fn take_cstr(data: &mut &[u8], what: &'static str) -> Result<String, CodecError> {
    let end = data
        .iter()
        .position(|&b| b == 0)
        .ok_or(CodecError::Truncated {
            what,
            len: data.len(),
            need: data.len() + 1,
        })?;
    let s = String::from_utf8_lossy(&data[..end]).into_owned();
    *data = &data[end + 1..];
    Ok(s)
}

impl RobotIdentity {
    /// Reads the SYNC2 answer.
    pub fn parse(p: &Packet) -> Result<RobotIdentity, CodecError> {
        if p.id != IDENTITY_ID {
            return Err(CodecError::UnexpectedId(p.id));
        }
        let mut d = p.data.as_slice();
        let name = take_cstr(&mut d, "robot name")?;
        let class = take_cstr(&mut d, "robot class")?;
        let subclass = take_cstr(&mut d, "robot subclass")?;
        Ok(RobotIdentity {
            name,
            class,
            subclass,
        })
    }

    /// The SYNC2 answer of this identity.
    pub fn to_packet(&self) -> Packet {
        let mut d = Vec::new();
        for s in [&self.name, &self.class, &self.subclass] {
            d.extend_from_slice(s.as_bytes());
            d.push(0);
        }
        Packet::new(IDENTITY_ID, d)
    }
}

/// The configuration packet (ID 0x20, the answer to CONFIG): its leading
/// fields in the order the robot sends them, then the working settings where
/// the firmware sends them; the firmware-dependent fields after those are
/// ignored.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RobotConfig {
    /// Robot type, `Pioneer`.
    pub robot_type: String,
    /// Subtype, as the SYNC2 subclass.
    pub subtype: String,
    /// Serial number.
    pub serial: String,
    /// Four motors (a 2AT has them).
    pub four_motors: bool,
    /// Top rotational speed, deg/s.
    pub rot_vel_top: u16,
    /// Top translational speed, mm/s.
    pub trans_vel_top: u16,
    /// Top rotational acceleration, deg/s^2.
    pub rot_accel_top: u16,
    /// Top translational acceleration, mm/s^2.
    pub trans_accel_top: u16,
    /// Largest PWM value.
    pub pwm_max: u16,
    /// Robot name.
    pub name: String,
    /// SIP period, milliseconds.
    pub sip_cycle_ms: u8,
    /// Host serial rate code (0=9600 ... 4=115200).
    pub host_baud: u8,
    /// Auxiliary port rate code.
    pub aux_baud: u8,
    /// Gripper fitted.
    pub gripper: u16,
    /// Front sonar fitted.
    pub front_sonar: u16,
    /// Rear sonar fitted.
    pub rear_sonar: u8,
    /// Low-battery alarm, tenths of a volt.
    pub low_battery: u16,
    /// Encoder counts per revolution.
    pub rev_count: u16,
    /// Watchdog time, milliseconds.
    pub watchdog_ms: u16,
    /// The working settings that follow (P2OS 1.M and later, AROS, ARCOS);
    /// `None` for firmware that ends the packet before them.
    pub working: Option<WorkingConfig>,
}

/// The block of the configuration packet after the watchdog: the robot's
/// settings as they are now (FLASH defaults, or what SETV, SETA, SETRA and
/// the like made them), in the order the robot sends them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct WorkingConfig {
    /// Whether the alternative motor packet is on.
    pub normal_mpacs: u8,
    /// Largest PWM before a stall.
    pub stall_val: u16,
    /// Time after a stall before the motors drive again, milliseconds.
    pub stall_count: u16,
    /// Joystick translational speed, mm/s.
    pub joy_vel: u16,
    /// Joystick rotational speed, deg/s.
    pub joy_rot_vel: u16,
    /// Largest rotational speed now, deg/s.
    pub rot_vel_max: u16,
    /// Largest translational speed now, mm/s.
    pub trans_vel_max: u16,
    /// Rotational acceleration, deg/s^2.
    pub rot_accel: u16,
    /// Rotational deceleration, deg/s^2.
    pub rot_decel: u16,
    /// Rotation's proportional gain.
    pub rot_kp: u16,
    /// Rotation's derivative gain.
    pub rot_kv: u16,
    /// Rotation's integral gain.
    pub rot_ki: u16,
    /// Translational acceleration, mm/s^2.
    pub trans_accel: u16,
    /// Translational deceleration, mm/s^2.
    pub trans_decel: u16,
    /// Translation's proportional gain.
    pub trans_kp: u16,
    /// Translation's derivative gain.
    pub trans_kv: u16,
    /// Translation's integral gain.
    pub trans_ki: u16,
}

impl WorkingConfig {
    /// Bytes of the block on the wire: one byte, then sixteen 16-bit values.
    const LEN: usize = 1 + 16 * 2;

    fn words(&self) -> [u16; 16] {
        [
            self.stall_val,
            self.stall_count,
            self.joy_vel,
            self.joy_rot_vel,
            self.rot_vel_max,
            self.trans_vel_max,
            self.rot_accel,
            self.rot_decel,
            self.rot_kp,
            self.rot_kv,
            self.rot_ki,
            self.trans_accel,
            self.trans_decel,
            self.trans_kp,
            self.trans_kv,
            self.trans_ki,
        ]
    }

    fn read(r: &mut Reader<'_>) -> Result<WorkingConfig, CodecError> {
        Ok(WorkingConfig {
            normal_mpacs: r.u8()?,
            stall_val: r.u16()?,
            stall_count: r.u16()?,
            joy_vel: r.u16()?,
            joy_rot_vel: r.u16()?,
            rot_vel_max: r.u16()?,
            trans_vel_max: r.u16()?,
            rot_accel: r.u16()?,
            rot_decel: r.u16()?,
            rot_kp: r.u16()?,
            rot_kv: r.u16()?,
            rot_ki: r.u16()?,
            trans_accel: r.u16()?,
            trans_decel: r.u16()?,
            trans_kp: r.u16()?,
            trans_kv: r.u16()?,
            trans_ki: r.u16()?,
        })
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn u8(&mut self) -> Result<u8, CodecError> {
        let (&b, rest) = self.0.split_first().ok_or(CodecError::Truncated {
            what: "configuration packet",
            len: 0,
            need: 1,
        })?;
        self.0 = rest;
        Ok(b)
    }
    fn u16(&mut self) -> Result<u16, CodecError> {
        Ok(u16::from_le_bytes([self.u8()?, self.u8()?]))
    }
    fn str(&mut self, what: &'static str) -> Result<String, CodecError> {
        take_cstr(&mut self.0, what)
    }
}

impl RobotConfig {
    /// Reads a configuration packet.
    pub fn parse(p: &Packet) -> Result<RobotConfig, CodecError> {
        if p.id != CONFIG_ID {
            return Err(CodecError::UnexpectedId(p.id));
        }
        let mut r = Reader(&p.data);
        Ok(RobotConfig {
            robot_type: r.str("robot type")?,
            subtype: r.str("robot subtype")?,
            serial: r.str("serial number")?,
            four_motors: r.u8()? != 0,
            rot_vel_top: r.u16()?,
            trans_vel_top: r.u16()?,
            rot_accel_top: r.u16()?,
            trans_accel_top: r.u16()?,
            pwm_max: r.u16()?,
            name: r.str("robot name")?,
            sip_cycle_ms: r.u8()?,
            host_baud: r.u8()?,
            aux_baud: r.u8()?,
            gripper: r.u16()?,
            front_sonar: r.u16()?,
            rear_sonar: r.u8()?,
            low_battery: r.u16()?,
            rev_count: r.u16()?,
            watchdog_ms: r.u16()?,
            working: if r.0.len() >= WorkingConfig::LEN {
                Some(WorkingConfig::read(&mut r)?)
            } else {
                None
            },
        })
    }

    /// The configuration packet of these fields.
    pub fn to_packet(&self) -> Packet {
        let mut d = Vec::new();
        let cstr = |d: &mut Vec<u8>, s: &str| {
            d.extend_from_slice(s.as_bytes());
            d.push(0);
        };
        cstr(&mut d, &self.robot_type);
        cstr(&mut d, &self.subtype);
        cstr(&mut d, &self.serial);
        d.push(u8::from(self.four_motors));
        for v in [
            self.rot_vel_top,
            self.trans_vel_top,
            self.rot_accel_top,
            self.trans_accel_top,
            self.pwm_max,
        ] {
            d.extend_from_slice(&v.to_le_bytes());
        }
        cstr(&mut d, &self.name);
        d.extend_from_slice(&[self.sip_cycle_ms, self.host_baud, self.aux_baud]);
        d.extend_from_slice(&self.gripper.to_le_bytes());
        d.extend_from_slice(&self.front_sonar.to_le_bytes());
        d.push(self.rear_sonar);
        for v in [self.low_battery, self.rev_count, self.watchdog_ms] {
            d.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(w) = &self.working {
            d.push(w.normal_mpacs);
            for v in w.words() {
                d.extend_from_slice(&v.to_le_bytes());
            }
        }
        Packet::new(CONFIG_ID, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_and_config_round_trip() {
        let id = RobotIdentity {
            name: "Sim".into(),
            class: "Pioneer".into(),
            subclass: "p2at".into(),
        };
        let wire = id.to_packet();
        assert_eq!(wire.data, b"Sim\0Pioneer\0p2at\0");
        assert_eq!(RobotIdentity::parse(&wire).unwrap(), id);
        assert!(RobotIdentity::parse(&Packet::new(2, b"Sim\0Pio".to_vec())).is_err());
        let cfg = RobotConfig {
            robot_type: "Pioneer".into(),
            subtype: "p2at".into(),
            serial: "SIM0001".into(),
            four_motors: true,
            rot_vel_top: 300,
            trans_vel_top: 1200,
            rot_accel_top: 300,
            trans_accel_top: 1000,
            pwm_max: 1000,
            name: "Sim".into(),
            sip_cycle_ms: 100,
            host_baud: 0,
            aux_baud: 0,
            gripper: 0,
            front_sonar: 1,
            rear_sonar: 1,
            low_battery: 110,
            rev_count: 16570,
            watchdog_ms: 2000,
            working: None,
        };
        let p = cfg.to_packet();
        assert_eq!(RobotConfig::parse(&p).unwrap(), cfg);
        let mut short = p.clone();
        short.data.truncate(short.data.len() - 1);
        assert!(RobotConfig::parse(&short).is_err());
        // The working settings, where the firmware sends them; what follows
        // them (later firmware) is ignored.
        let working = WorkingConfig {
            normal_mpacs: 0,
            stall_val: 200,
            stall_count: 100,
            joy_vel: 300,
            joy_rot_vel: 50,
            rot_vel_max: 100,
            trans_vel_max: 750,
            rot_accel: 100,
            rot_decel: 90,
            rot_kp: 40,
            rot_kv: 20,
            rot_ki: 0,
            trans_accel: 300,
            trans_decel: 600,
            trans_kp: 40,
            trans_kv: 30,
            trans_ki: 0,
        };
        let cfg = RobotConfig {
            working: Some(working),
            ..cfg
        };
        let mut p = cfg.to_packet();
        assert_eq!(RobotConfig::parse(&p).unwrap(), cfg);
        p.data.extend_from_slice(&[4, 0, 1, 2]);
        assert_eq!(RobotConfig::parse(&p).unwrap().working, Some(working));
        // A block cut short is no block.
        p.data.truncate(p.data.len() - 4 - 1);
        assert_eq!(RobotConfig::parse(&p).unwrap().working, None);
    }
}
