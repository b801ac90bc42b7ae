//! Fault injection for the simulators' links: corrupted bytes, junk, split and
//! merged writes, dropped SIPs and a cut cable. Seeded, so a test's faults are
//! the same on every run.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Which faults a simulator's link injects.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultConfig {
    /// Probability that a byte sent is corrupted.
    pub corrupt_tx: f64,
    /// Probability that a byte received is corrupted.
    pub corrupt_rx: f64,
    /// Probability that junk bytes go out before a write.
    pub junk: f64,
    /// Each write goes out in random pieces.
    pub split: bool,
    /// Writes are held and sent this many at a time (0 or 1: at once).
    pub merge: usize,
    /// Probability that a SIP is not sent.
    pub drop_sip: f64,
    /// The cable is cut: nothing goes in or out.
    pub cut: bool,
}

/// What the faults did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FaultStats {
    /// Bytes corrupted on the way out.
    pub corrupted_tx: u64,
    /// Bytes corrupted on the way in.
    pub corrupted_rx: u64,
    /// Writes that had at least one corrupted byte.
    pub corrupted_writes: u64,
    /// Junk bytes sent.
    pub junk_bytes: u64,
    /// SIPs not sent.
    pub dropped_sips: u64,
    /// Bytes lost to the cut cable, both ways.
    pub cut_bytes: u64,
    /// Writes split into pieces.
    pub split_writes: u64,
    /// Writes sent together with others.
    pub merged_writes: u64,
}

/// Applies a [`FaultConfig`] to a link's traffic.
#[derive(Debug)]
pub struct FaultInjector {
    cfg: FaultConfig,
    rng: ChaCha8Rng,
    stats: FaultStats,
    held: Vec<u8>,
    held_writes: usize,
}

impl FaultInjector {
    /// No faults yet; `seed` fixes the random choices.
    pub fn new(seed: u64) -> Self {
        FaultInjector {
            cfg: FaultConfig::default(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            stats: FaultStats::default(),
            held: Vec::new(),
            held_writes: 0,
        }
    }

    /// The faults from now on.
    pub fn set(&mut self, cfg: FaultConfig) {
        self.cfg = cfg;
    }

    /// The faults in force.
    pub fn config(&self) -> &FaultConfig {
        &self.cfg
    }

    /// What the faults did so far.
    pub fn stats(&self) -> FaultStats {
        self.stats
    }

    /// Corrupts bytes in place. A corrupted byte gets a random non-zero value
    /// added (mod 256): the change to the checksum then depends on the random
    /// draw only, not on the byte, which keeps a seeded test repeatable.
    fn corrupt(&mut self, bytes: &mut [u8], p: f64) -> u64 {
        if p <= 0.0 {
            return 0;
        }
        let mut n = 0;
        for b in bytes.iter_mut() {
            if self.rng.gen_bool(p.min(1.0)) {
                *b = b.wrapping_add(self.rng.gen_range(1..=255));
                n += 1;
            }
        }
        n
    }

    /// Bytes that arrived: corrupted, or gone when the cable is cut.
    pub fn incoming(&mut self, bytes: &mut Vec<u8>) {
        if self.cfg.cut {
            self.stats.cut_bytes += bytes.len() as u64;
            bytes.clear();
            return;
        }
        let p = self.cfg.corrupt_rx;
        self.stats.corrupted_rx += self.corrupt(bytes, p);
    }

    /// Whether to leave out this SIP.
    pub fn drop_sip(&mut self) -> bool {
        let d = self.cfg.drop_sip > 0.0 && self.rng.gen_bool(self.cfg.drop_sip.min(1.0));
        self.stats.dropped_sips += u64::from(d);
        d
    }

    /// The writes to make now for one write of `bytes` (none while writes are
    /// held for merging, or the cable is cut).
    pub fn outgoing(&mut self, bytes: &[u8]) -> Vec<Vec<u8>> {
        if self.cfg.cut {
            self.stats.cut_bytes += bytes.len() as u64;
            return Vec::new();
        }
        let mut data = Vec::with_capacity(bytes.len() + 8);
        if self.cfg.junk > 0.0 && self.rng.gen_bool(self.cfg.junk.min(1.0)) {
            let n = self.rng.gen_range(1..=12);
            data.extend((0..n).map(|_| self.rng.gen::<u8>()));
            self.stats.junk_bytes += n;
        }
        let start = data.len();
        data.extend_from_slice(bytes);
        let p = self.cfg.corrupt_tx;
        let hit = self.corrupt(&mut data[start..], p);
        self.stats.corrupted_tx += hit;
        self.stats.corrupted_writes += u64::from(hit > 0);
        if self.cfg.merge > 1 {
            self.held.extend_from_slice(&data);
            self.held_writes += 1;
            self.stats.merged_writes += 1;
            if self.held_writes < self.cfg.merge {
                return Vec::new();
            }
            self.held_writes = 0;
            data = std::mem::take(&mut self.held);
        }
        self.pieces(data)
    }

    /// Releases writes held for merging.
    pub fn flush(&mut self) -> Vec<Vec<u8>> {
        self.held_writes = 0;
        let data = std::mem::take(&mut self.held);
        if data.is_empty() {
            Vec::new()
        } else {
            self.pieces(data)
        }
    }

    fn pieces(&mut self, data: Vec<u8>) -> Vec<Vec<u8>> {
        if !self.cfg.split || data.len() < 2 {
            return vec![data];
        }
        self.stats.split_writes += 1;
        let mut out = Vec::new();
        let mut rest = data.as_slice();
        while !rest.is_empty() {
            let n = self.rng.gen_range(1..=rest.len().min(7));
            out.push(rest[..n].to_vec());
            rest = &rest[n..];
        }
        out
    }

    /// Random bytes, what a line at the wrong rate delivers.
    pub fn garble(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.rng.gen::<u8>()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_faults_pass_bytes_through() {
        let mut f = FaultInjector::new(1);
        assert_eq!(f.outgoing(b"abc"), vec![b"abc".to_vec()]);
        let mut v = b"xyz".to_vec();
        f.incoming(&mut v);
        assert_eq!(v, b"xyz");
        assert_eq!(f.stats(), FaultStats::default());
    }

    #[test]
    fn faults_are_counted_and_repeatable() {
        let run = || {
            let mut f = FaultInjector::new(7);
            f.set(FaultConfig {
                corrupt_tx: 0.05,
                junk: 0.5,
                split: true,
                ..FaultConfig::default()
            });
            let mut sent = Vec::new();
            for _ in 0..200 {
                for piece in f.outgoing(&[0u8; 25]) {
                    sent.extend(piece);
                }
            }
            (sent, f.stats())
        };
        let (a, sa) = run();
        let (b, sb) = run();
        assert_eq!(a, b);
        assert_eq!(sa, sb);
        // About 5 % of 5000 bytes.
        assert!((150..350).contains(&sa.corrupted_tx), "{sa:?}");
        assert!(sa.junk_bytes > 0 && sa.split_writes == 200);
        assert_eq!(a.len() as u64, 5000 + sa.junk_bytes);
    }

    #[test]
    fn merging_holds_writes_and_cutting_drops_them() {
        let mut f = FaultInjector::new(3);
        f.set(FaultConfig {
            merge: 3,
            ..FaultConfig::default()
        });
        assert!(f.outgoing(b"a").is_empty());
        assert!(f.outgoing(b"b").is_empty());
        assert_eq!(f.outgoing(b"c"), vec![b"abc".to_vec()]);
        assert!(f.outgoing(b"d").is_empty());
        assert_eq!(f.flush(), vec![b"d".to_vec()]);
        f.set(FaultConfig {
            cut: true,
            ..FaultConfig::default()
        });
        assert!(f.outgoing(b"lost").is_empty());
        let mut v = b"in".to_vec();
        f.incoming(&mut v);
        assert!(v.is_empty());
        assert_eq!(f.stats().cut_bytes, 6);
    }
}
