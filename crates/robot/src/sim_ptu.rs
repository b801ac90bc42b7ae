//! A simulated PTU-46 pan-tilt unit speaking the ASCII protocol: positions,
//! limits, speeds, echo and feedback modes, `A` (await), halts, reset, and the
//! `!P`/`!T` limit reports of velocity control.
//!
//! Pure: time is given by the caller; [`crate::sim_link`] puts it on a line.

use std::time::Duration;

use crate::sim_link::{Device, Outgoing};

/// How the simulated unit is set up.
#[derive(Debug, Clone)]
pub struct PtuSimConfig {
    /// Arc-seconds per position, both axes.
    pub resolution_arcsec: f64,
    /// Pan limits, positions.
    pub pan_limits: (i32, i32),
    /// Tilt limits, positions.
    pub tilt_limits: (i32, i32),
    /// Starting speed, positions per second.
    pub speed: f64,
    /// Highest speed the unit accepts, positions per second.
    pub max_speed: f64,
    /// How long `R` (reset and recalibrate) takes.
    pub reset_time: Duration,
}

impl Default for PtuSimConfig {
    fn default() -> Self {
        PtuSimConfig {
            resolution_arcsec: 185.1428,
            pan_limits: (-3090, 3090),
            tilt_limits: (-907, 604),
            speed: 1000.0,
            max_speed: 2900.0,
            reset_time: Duration::from_secs(2),
        }
    }
}

#[derive(Debug, Clone)]
struct Axis {
    name: &'static str,
    letter: char,
    pos: f64,
    target: f64,
    speed: f64,
    /// Velocity control: signed speed.
    velocity: f64,
    limits: (i32, i32),
}

impl Axis {
    fn advance(&mut self, dt: f64, velocity_mode: bool) -> bool {
        if velocity_mode {
            let next = self.pos + self.velocity * dt;
            let (lo, hi) = (f64::from(self.limits.0), f64::from(self.limits.1));
            if next <= lo || next >= hi {
                let hit = self.velocity != 0.0;
                self.pos = next.clamp(lo, hi);
                self.target = self.pos;
                self.velocity = 0.0;
                return hit;
            }
            self.pos = next;
            self.target = next;
            return false;
        }
        let step = self.speed * dt;
        if (self.target - self.pos).abs() <= step {
            self.pos = self.target;
        } else {
            self.pos += step.copysign(self.target - self.pos);
        }
        false
    }

    fn moving(&self) -> bool {
        self.pos != self.target || self.velocity != 0.0
    }
}

/// The simulated unit.
#[derive(Debug, Clone)]
pub struct PtuSim {
    cfg: PtuSimConfig,
    pan: Axis,
    tilt: Axis,
    now: Duration,
    echo: bool,
    terse: bool,
    immediate: bool,
    velocity_mode: bool,
    limits_enabled: bool,
    input: Vec<u8>,
    /// An `A` or `R` in progress: nothing else is read until it is answered.
    busy: Option<Busy>,
    commands: u64,
    errors: u64,
    /// Slaved-mode targets waiting for `A`.
    pending: (Option<f64>, Option<f64>),
}

#[derive(Debug, Clone, Copy)]
enum Busy {
    Await,
    Reset(Duration),
}

impl PtuSim {
    /// A unit at 0, 0, in verbose mode with echo on, as after power-up.
    pub fn new(cfg: PtuSimConfig) -> Self {
        let axis = |name, letter, limits| Axis {
            name,
            letter,
            pos: 0.0,
            target: 0.0,
            speed: cfg.speed,
            velocity: 0.0,
            limits,
        };
        PtuSim {
            pan: axis("Pan", 'P', cfg.pan_limits),
            tilt: axis("Tilt", 'T', cfg.tilt_limits),
            cfg,
            now: Duration::ZERO,
            echo: true,
            terse: false,
            immediate: true,
            velocity_mode: false,
            limits_enabled: true,
            input: Vec::new(),
            busy: None,
            commands: 0,
            errors: 0,
            pending: (None, None),
        }
    }

    /// Pan and tilt, positions.
    pub fn position(&self) -> (f64, f64) {
        (self.pan.pos, self.tilt.pos)
    }
    /// Pan and tilt, radians (pan counter-clockwise, tilt up), where a camera
    /// on the unit points.
    pub fn pan_tilt(&self) -> (f64, f64) {
        let rad = (self.cfg.resolution_arcsec / 3600.0).to_radians();
        (self.pan.pos * rad, self.tilt.pos * rad)
    }
    /// Whether an axis is moving.
    pub fn moving(&self) -> bool {
        self.pan.moving() || self.tilt.moving()
    }
    /// Commands taken and commands answered with an error.
    pub fn commands(&self) -> (u64, u64) {
        (self.commands, self.errors)
    }

    fn advance(&mut self, now: Duration) -> String {
        let mut out = String::new();
        while self.now < now {
            let dt = (now - self.now).min(Duration::from_millis(5));
            for axis in [&mut self.pan, &mut self.tilt] {
                if axis.advance(dt.as_secs_f64(), self.velocity_mode) {
                    out.push_str(&format!("!{}\r\n", axis.letter));
                }
            }
            self.now += dt;
        }
        out
    }

    fn ok(&self, value: Option<String>, verbose: &str) -> String {
        match (value, self.terse) {
            (Some(v), true) => format!("* {v}\r\n"),
            (Some(v), false) => format!("* {verbose} {v}\r\n"),
            (None, _) => "*\r\n".into(),
        }
    }

    fn error(&mut self, message: String) -> String {
        self.errors += 1;
        format!("! {message}\r\n")
    }

    /// One command word, answered at once or (for `A` and `R`) later.
    fn command(&mut self, word: &str) -> Option<String> {
        let w = word.to_ascii_uppercase();
        self.commands += 1;
        let simple = |this: &mut Self, f: fn(&mut Self)| {
            f(this);
            Some(this.ok(None, ""))
        };
        match w.as_str() {
            "A" => {
                if let (Some(p), Some(t)) = (self.pending.0.take(), self.pending.1.take()) {
                    self.pan.target = p;
                    self.tilt.target = t;
                }
                self.busy = Some(Busy::Await);
                return None;
            }
            "R" => {
                self.busy = Some(Busy::Reset(self.now + self.cfg.reset_time));
                return None;
            }
            "I" => return simple(self, |s| s.immediate = true),
            "S" => return simple(self, |s| s.immediate = false),
            "FT" => return simple(self, |s| s.terse = true),
            "FV" => return simple(self, |s| s.terse = false),
            "EE" => return simple(self, |s| s.echo = true),
            "ED" => return simple(self, |s| s.echo = false),
            "CI" => return simple(self, |s| s.velocity_mode = false),
            "CV" => return simple(self, |s| s.velocity_mode = true),
            "LE" => return simple(self, |s| s.limits_enabled = true),
            "LD" => return simple(self, |s| s.limits_enabled = false),
            "H" => return simple(self, |s| s.halt(true, true)),
            "HP" => return simple(self, |s| s.halt(true, false)),
            "HT" => return simple(self, |s| s.halt(false, true)),
            "DS" | "DR" | "DF" => return Some(self.ok(None, "")),
            _ => {}
        }
        let mut chars = w.chars();
        let (Some(axis), Some(op)) = (chars.next(), chars.next()) else {
            return Some(self.error(format!("Illegal Command: {word}")));
        };
        let arg = chars.as_str();
        if (op == 'M' || op == 'H') && matches!(arg, "O" | "L" | "R" | "H") {
            return Some(self.ok(None, ""));
        }
        let number = if arg.is_empty() {
            None
        } else {
            match arg.parse::<i64>() {
                Ok(n) => Some(n),
                Err(_) => return Some(self.error(format!("Illegal argument: {word}"))),
            }
        };
        let is_pan = match axis {
            'P' => true,
            'T' => false,
            _ => return Some(self.error(format!("Illegal Command: {word}"))),
        };
        let res = self.cfg.resolution_arcsec;
        let max_speed = self.cfg.max_speed;
        let limits_on = self.limits_enabled;
        let velocity_mode = self.velocity_mode;
        let immediate = self.immediate;
        let a = if is_pan {
            &mut self.pan
        } else {
            &mut self.tilt
        };
        let name = a.name;
        let answer = match (op, number) {
            ('P', None) => Ok(Some((a.pos.round() as i64).to_string())),
            ('P' | 'O', Some(n)) => {
                let goal = if op == 'O' {
                    a.target + n as f64
                } else {
                    n as f64
                };
                if limits_on && goal > f64::from(a.limits.1) {
                    Err(format!(
                        "Maximum allowable {name} position is {}",
                        a.limits.1
                    ))
                } else if limits_on && goal < f64::from(a.limits.0) {
                    Err(format!(
                        "Minimum allowable {name} position is {}",
                        a.limits.0
                    ))
                } else {
                    if immediate {
                        a.target = goal;
                    } else if is_pan {
                        self.pending.0 = Some(goal);
                    } else {
                        self.pending.1 = Some(goal);
                    }
                    Ok(None)
                }
            }
            ('S', None) => Ok(Some((a.speed.round() as i64).to_string())),
            ('S', Some(n)) => {
                if velocity_mode {
                    if (n as f64).abs() > max_speed {
                        Err(format!("Maximum allowable {name} speed is {max_speed}"))
                    } else {
                        a.velocity = n as f64;
                        Ok(None)
                    }
                } else if n <= 0 || n as f64 > max_speed {
                    Err(format!("{name} speed must be in 1..{max_speed}"))
                } else {
                    a.speed = n as f64;
                    Ok(None)
                }
            }
            ('A' | 'B', Some(_)) => Ok(None),
            ('A', None) | ('B', None) => Ok(Some("2000".into())),
            ('U', None) => Ok(Some((max_speed as i64).to_string())),
            ('L', None) => Ok(Some("0".into())),
            ('R', None) => Ok(Some(format!("{res:.4}"))),
            ('N', None) => Ok(Some(a.limits.0.to_string())),
            ('X', None) => Ok(Some(a.limits.1.to_string())),
            _ => Err(format!("Illegal Command: {word}")),
        };
        Some(match answer {
            Ok(v) => self.ok(v, &format!("Current {name} value is")),
            Err(m) => self.error(m),
        })
    }

    fn halt(&mut self, pan: bool, tilt: bool) {
        for (on, a) in [(pan, &mut self.pan), (tilt, &mut self.tilt)] {
            if on {
                a.target = a.pos;
                a.velocity = 0.0;
            }
        }
    }

    /// Reads what input it can: words end at a space, CR or LF.
    fn process(&mut self) -> String {
        let mut out = String::new();
        while self.busy.is_none() {
            let Some(end) = self
                .input
                .iter()
                .position(|b| matches!(b, b' ' | b'\r' | b'\n'))
            else {
                break;
            };
            let word: Vec<u8> = self.input.drain(..=end).collect();
            let text = String::from_utf8_lossy(&word[..word.len() - 1])
                .trim()
                .to_string();
            if text.is_empty() {
                continue;
            }
            if let Some(r) = self.command(&text) {
                out.push_str(&r);
            }
        }
        // A line of junk without an end must not grow for ever.
        if self.input.len() > 256 {
            self.input.clear();
            out.push_str(&self.error("Illegal Command".into()));
        }
        out
    }

    fn finish_busy(&mut self) -> Option<String> {
        match self.busy? {
            Busy::Await if !self.moving() => {
                self.busy = None;
                Some(self.ok(None, ""))
            }
            Busy::Reset(at) if self.now >= at => {
                self.busy = None;
                self.pan.pos = 0.0;
                self.pan.target = 0.0;
                self.tilt.pos = 0.0;
                self.tilt.target = 0.0;
                Some("!T!T!P!P*\r\n".into())
            }
            _ => None,
        }
    }

    fn step(&mut self, now: Duration) -> String {
        let mut out = self.advance(now);
        while let Some(done) = self.finish_busy() {
            out.push_str(&done);
            out.push_str(&self.process());
        }
        out
    }

    /// When the present move or reset will be over, if any.
    fn next_event(&self) -> Option<Duration> {
        let remaining = |a: &Axis| (a.target - a.pos).abs() / a.speed.max(1.0);
        if self.velocity_mode && (self.pan.velocity != 0.0 || self.tilt.velocity != 0.0) {
            return Some(self.now + Duration::from_millis(20));
        }
        match self.busy {
            Some(Busy::Reset(at)) => Some(at),
            _ if self.moving() => {
                let t = remaining(&self.pan).max(remaining(&self.tilt));
                Some(self.now + Duration::from_secs_f64(t) + Duration::from_millis(5))
            }
            _ => None,
        }
    }
}

impl Device for PtuSim {
    fn receive(&mut self, bytes: &[u8], now: Duration) -> Vec<Outgoing> {
        let mut out = self.step(now);
        if self.echo {
            out.insert_str(0, &String::from_utf8_lossy(bytes));
        }
        self.input.extend_from_slice(bytes);
        out.push_str(&self.process());
        out.push_str(&self.step(now));
        if out.is_empty() {
            Vec::new()
        } else {
            vec![Outgoing::reply(out.into_bytes())]
        }
    }

    fn poll(&mut self, now: Duration) -> (Vec<Outgoing>, Option<Duration>) {
        let out = self.step(now);
        let next = self.next_event();
        let out = if out.is_empty() {
            Vec::new()
        } else {
            vec![Outgoing::reply(out.into_bytes())]
        };
        (out, next)
    }

    fn baud(&self) -> Option<u32> {
        Some(9600)
    }

    fn take_exit(&mut self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn say(p: &mut PtuSim, s: &str, at: Duration) -> String {
        let out = p.receive(s.as_bytes(), at);
        out.into_iter()
            .map(|o| String::from_utf8(o.bytes).unwrap())
            .collect()
    }

    #[test]
    fn terse_answers_queries_and_moves() {
        let mut p = PtuSim::new(PtuSimConfig::default());
        let t = Duration::ZERO;
        assert_eq!(
            say(&mut p, "ED ", t),
            "ED *\r\n",
            "echoed before echo goes off"
        );
        assert_eq!(say(&mut p, "FT ", t), "*\r\n");
        assert_eq!(say(&mut p, "PR ", t), "* 185.1428\r\n");
        assert_eq!(say(&mut p, "PX TN ", t), "* 3090\r\n* -907\r\n");
        assert_eq!(say(&mut p, "PP1000 A ", t), "*\r\n", "A waits");
        let (out, next) = p.poll(Duration::from_millis(500));
        assert!(out.is_empty());
        assert!(next.unwrap() > Duration::from_millis(999));
        let (out, _) = p.poll(Duration::from_millis(1010));
        assert_eq!(String::from_utf8(out[0].bytes.clone()).unwrap(), "*\r\n");
        assert_eq!(
            say(&mut p, "PP ", Duration::from_millis(1100)),
            "* 1000\r\n"
        );
    }

    #[test]
    fn limits_and_bad_commands_are_errors() {
        let mut p = PtuSim::new(PtuSimConfig::default());
        let t = Duration::ZERO;
        say(&mut p, "ED FT ", t);
        assert_eq!(
            say(&mut p, "PP4000 ", t),
            "! Maximum allowable Pan position is 3090\r\n"
        );
        assert_eq!(
            say(&mut p, "TP-999 ", t),
            "! Minimum allowable Tilt position is -907\r\n"
        );
        assert!(say(&mut p, "XYZ ", t).starts_with("! Illegal"));
        assert!(say(&mut p, "PPabc ", t).starts_with("! Illegal"));
        assert!(say(&mut p, "PS0 ", t).starts_with('!'));
        say(&mut p, "LD ", t);
        assert_eq!(say(&mut p, "PP4000 ", t), "*\r\n", "limits off");
        assert_eq!(p.commands().1, 5);
    }

    #[test]
    fn velocity_control_reports_the_limit() {
        let mut p = PtuSim::new(PtuSimConfig::default());
        say(&mut p, "ED FT CV PS2000 ", Duration::ZERO);
        let (out, _) = p.poll(Duration::from_secs(2));
        assert_eq!(String::from_utf8(out[0].bytes.clone()).unwrap(), "!P\r\n");
        assert_eq!(p.position().0, 3090.0);
    }

    #[test]
    fn reset_takes_its_time_and_reports_the_axes() {
        let mut p = PtuSim::new(PtuSimConfig::default());
        say(&mut p, "ED FT PP500 ", Duration::ZERO);
        assert_eq!(say(&mut p, "R PP ", Duration::from_millis(100)), "");
        let (out, _) = p.poll(Duration::from_secs(3));
        assert_eq!(
            String::from_utf8(out[0].bytes.clone()).unwrap(),
            "!T!T!P!P*\r\n* 0\r\n"
        );
    }

    #[test]
    fn junk_input_never_grows_without_end() {
        let mut p = PtuSim::new(PtuSimConfig::default());
        say(&mut p, "ED ", Duration::ZERO);
        let out = say(&mut p, &"x".repeat(300), Duration::ZERO);
        assert!(out.starts_with('!'));
        assert!(p.input.is_empty());
    }
}
