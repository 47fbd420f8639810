//! Faults on demand, and the injector that applies the byte-level ones to a device's output.
//!
//! The injector works on *units* — one Kobuki frame or one StarGazer sentence, as the device
//! writes them — so a fault's damage is exact and countable: `bitflip 3` spoils exactly the next
//! three units, `garbage 20` inserts exactly twenty bytes, and the decoders' counters show it.
//! Faults touch only the device → host direction (what the daemon receives). Unplug and replug
//! act on the pseudo-terminal and are carried out by the simulation, not here.

use crate::rng::Rng;
use crate::uart;
use core::fmt;
use std::time::Duration;

/// Which simulated device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DeviceId {
    /// The Kobuki base.
    Kobuki,
    /// The StarGazer.
    StarGazer,
}

impl DeviceId {
    /// `kobuki` or `stargazer`.
    pub fn name(self) -> &'static str {
        match self {
            DeviceId::Kobuki => "kobuki",
            DeviceId::StarGazer => "stargazer",
        }
    }
}

impl fmt::Display for DeviceId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A fault to inject into one device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// `bytes` random bytes inserted before the next unit. Unless `any`, they never contain the
    /// protocol's start byte (`AA` / `~`), so the decoder skips exactly `bytes` bytes and loses
    /// no frame; with `any` they are arbitrary (a false header may delay the next frame).
    Garbage {
        /// Bytes to insert.
        bytes: u32,
        /// Allow the start byte.
        any: bool,
    },
    /// In each of the next `frames` units, `bits` distinct random bits flipped.
    BitFlip {
        /// Units to damage.
        frames: u32,
        /// Bits per unit (at least 1).
        bits: u32,
    },
    /// From each of the next `frames` units, `bytes` consecutive bytes removed at a random
    /// offset (the whole unit when it is not longer).
    Drop {
        /// Units to damage.
        frames: u32,
        /// Bytes per unit (at least 1).
        bytes: u32,
    },
    /// Nothing is written for `duration` of simulated time; the units due meanwhile are lost.
    /// The device keeps running (the base keeps driving, commands are still received).
    Stall {
        /// How long.
        duration: Duration,
    },
    /// The next `frames` units sent at `baud` instead of the link's rate: the host receives the
    /// garbage its UART makes of them.
    WrongBaud {
        /// The sender's rate.
        baud: u32,
        /// Units affected.
        frames: u32,
    },
    /// The cable pulled: the pseudo-terminal closes (host reads fail) and its path disappears.
    /// With `duration`, plugged back in after that long.
    Unplug {
        /// Plug back in after this long.
        duration: Option<Duration>,
    },
    /// Plugged back in on the same path (a new pseudo-terminal). `power_cycle`: the device
    /// restarted meanwhile (Kobuki encoders, timestamp and gyro restart at zero; StarGazer
    /// loses unsaved parameters and starts calculating).
    Replug {
        /// The device restarted.
        power_cycle: bool,
    },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Fault::Garbage { bytes, any } => {
                write!(f, "garbage {bytes}{}", if any { " any" } else { "" })
            }
            Fault::BitFlip { frames, bits } => write!(f, "bitflip {frames} {bits}"),
            Fault::Drop { frames, bytes } => write!(f, "drop {frames} {bytes}"),
            Fault::Stall { duration } => write!(f, "stall {}s", duration.as_secs_f64()),
            Fault::WrongBaud { baud, frames } => write!(f, "baud {baud} {frames}"),
            Fault::Unplug { duration: None } => f.write_str("unplug"),
            Fault::Unplug { duration: Some(d) } => {
                write!(f, "unplug for {}s", d.as_secs_f64())
            }
            Fault::Replug { power_cycle } => {
                write!(f, "replug{}", if power_cycle { " power-cycle" } else { "" })
            }
        }
    }
}

/// What the injector did to one device's output, since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FaultStats {
    /// Garbage bytes inserted.
    pub garbage_bytes: u64,
    /// Units with flipped bits.
    pub flipped_units: u64,
    /// Bits flipped.
    pub flipped_bits: u64,
    /// Units shortened by dropped bytes (or dropped whole).
    pub dropped_units: u64,
    /// Bytes dropped.
    pub dropped_bytes: u64,
    /// Units not written because the stream was stalled.
    pub stalled_units: u64,
    /// Units sent at a wrong baud rate.
    pub wrong_baud_units: u64,
    /// Bytes those units had.
    pub wrong_baud_bytes_in: u64,
    /// Bytes the host's UART made of them.
    pub wrong_baud_bytes_out: u64,
    /// Unplug events.
    pub unplugs: u64,
    /// Replug events.
    pub replugs: u64,
}

/// Applies the byte-level faults to one device's units. Pure: time and bytes in, bytes out.
#[derive(Clone, Debug)]
pub(crate) struct Injector {
    rng: Rng,
    start_byte: u8,
    garbage: u32,
    garbage_any: bool,
    flip_units: u32,
    flip_bits: u32,
    drop_units: u32,
    drop_bytes: u32,
    stall_until: Option<Duration>,
    baud: u32,
    baud_units: u32,
    stats: FaultStats,
}

impl Injector {
    /// An injector whose garbage avoids `start_byte`.
    pub(crate) fn new(rng: Rng, start_byte: u8) -> Self {
        Injector {
            rng,
            start_byte,
            garbage: 0,
            garbage_any: false,
            flip_units: 0,
            flip_bits: 1,
            drop_units: 0,
            drop_bytes: 1,
            stall_until: None,
            baud: 0,
            baud_units: 0,
            stats: FaultStats::default(),
        }
    }

    pub(crate) fn stats(&self) -> FaultStats {
        self.stats
    }

    pub(crate) fn stats_mut(&mut self) -> &mut FaultStats {
        &mut self.stats
    }

    /// Whether output is stalled at `now`.
    pub(crate) fn stalled(&self, now: Duration) -> bool {
        self.stall_until.is_some_and(|t| now < t)
    }

    /// Arms a byte-level fault (unplug/replug are ignored here). A new fault of a kind already
    /// pending replaces the remaining count.
    pub(crate) fn add(&mut self, now: Duration, fault: Fault) {
        match fault {
            Fault::Garbage { bytes, any } => {
                self.garbage = self.garbage.saturating_add(bytes);
                self.garbage_any |= any;
            }
            Fault::BitFlip { frames, bits } => {
                self.flip_units = frames;
                self.flip_bits = bits.max(1);
            }
            Fault::Drop { frames, bytes } => {
                self.drop_units = frames;
                self.drop_bytes = bytes.max(1);
            }
            Fault::Stall { duration } => {
                let until = now + duration;
                self.stall_until = Some(self.stall_until.map_or(until, |t| t.max(until)));
            }
            Fault::WrongBaud { baud, frames } => {
                self.baud = baud;
                self.baud_units = frames;
            }
            Fault::Unplug { .. } | Fault::Replug { .. } => {}
        }
    }

    /// The bytes the host receives for `unit` written at `now`, appended to `out`, and whether
    /// the unit itself got through unharmed. `link_baud` is the rate the host's port is set to.
    pub(crate) fn unit(
        &mut self,
        now: Duration,
        unit: &[u8],
        link_baud: u32,
        out: &mut Vec<u8>,
    ) -> Delivery {
        if self.stalled(now) {
            self.stats.stalled_units += 1;
            return Delivery::Suppressed;
        }
        self.stall_until = None;
        for _ in 0..self.garbage {
            let b = loop {
                let b = self.rng.below(256) as u8;
                if self.garbage_any || b != self.start_byte {
                    break b;
                }
            };
            out.push(b);
        }
        self.stats.garbage_bytes += u64::from(self.garbage);
        self.garbage = 0;
        self.garbage_any = false;
        if unit.is_empty() {
            return Delivery::Intact;
        }
        let mut delivery = Delivery::Intact;
        let start = out.len();
        out.extend_from_slice(unit);
        if self.drop_units > 0 {
            self.drop_units -= 1;
            let n = (self.drop_bytes as usize).min(unit.len());
            let at = self.rng.below((unit.len() - n + 1) as u64) as usize;
            out.drain(start + at..start + at + n);
            self.stats.dropped_units += 1;
            self.stats.dropped_bytes += n as u64;
            delivery = Delivery::Damaged;
        }
        if self.flip_units > 0 && out.len() > start {
            self.flip_units -= 1;
            let len = out.len() - start;
            let n = (self.flip_bits as usize).min(len * 8);
            let mut flipped = [usize::MAX; 64];
            let mut done = 0;
            while done < n.min(flipped.len()) {
                let bit = self.rng.below((len * 8) as u64) as usize;
                if flipped[..done].contains(&bit) {
                    continue; // distinct bits, so two flips never cancel on one bit
                }
                flipped[done] = bit;
                done += 1;
                out[start + bit / 8] ^= 1 << (bit % 8);
            }
            self.stats.flipped_units += 1;
            self.stats.flipped_bits += done as u64;
            delivery = Delivery::Damaged;
        }
        if self.baud_units > 0 {
            self.baud_units -= 1;
            let sent: Vec<u8> = out.drain(start..).collect();
            uart::resample(&sent, self.baud, link_baud, out);
            self.stats.wrong_baud_units += 1;
            self.stats.wrong_baud_bytes_in += sent.len() as u64;
            self.stats.wrong_baud_bytes_out += (out.len() - start) as u64;
            delivery = Delivery::Damaged;
        }
        delivery
    }
}

/// What became of one unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Delivery {
    /// Delivered as produced (garbage may precede it).
    Intact,
    /// Delivered damaged (flipped, shortened, wrong baud): the host will not decode it.
    Damaged,
    /// Not delivered (stalled stream).
    Suppressed,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn injector() -> Injector {
        Injector::new(Rng::new(1), 0xAA)
    }

    #[test]
    fn garbage_avoids_the_start_byte_and_is_counted() {
        let mut inj = injector();
        inj.add(
            Duration::ZERO,
            Fault::Garbage {
                bytes: 5000,
                any: false,
            },
        );
        let mut out = Vec::new();
        inj.unit(Duration::ZERO, &[1, 2, 3], 115_200, &mut out);
        assert_eq!(out.len(), 5003);
        assert!(!out[..5000].contains(&0xAA));
        assert_eq!(&out[5000..], &[1, 2, 3]);
        assert_eq!(inj.stats().garbage_bytes, 5000);
        out.clear();
        inj.unit(Duration::ZERO, &[1, 2, 3], 115_200, &mut out);
        assert_eq!(out, [1, 2, 3], "garbage is inserted once");
    }

    #[test]
    fn flips_and_drops_touch_exactly_the_asked_units() {
        let mut inj = injector();
        inj.add(Duration::ZERO, Fault::BitFlip { frames: 2, bits: 3 });
        let unit = [0u8; 20];
        let mut seen = Vec::new();
        for _ in 0..4 {
            let mut out = Vec::new();
            inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
            seen.push(out.iter().map(|b| b.count_ones()).sum::<u32>());
        }
        assert_eq!(seen, [3, 3, 0, 0]);
        assert_eq!(inj.stats().flipped_bits, 6);
        inj.add(
            Duration::ZERO,
            Fault::Drop {
                frames: 1,
                bytes: 4,
            },
        );
        let mut out = Vec::new();
        inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
        assert_eq!(out.len(), 16);
        assert_eq!(inj.stats().dropped_bytes, 4);
    }

    #[test]
    fn stall_suppresses_until_its_end() {
        let mut inj = injector();
        inj.add(
            Duration::from_secs(1),
            Fault::Stall {
                duration: Duration::from_millis(100),
            },
        );
        let mut out = Vec::new();
        inj.unit(Duration::from_millis(1050), &[1], 115_200, &mut out);
        assert!(out.is_empty());
        inj.unit(Duration::from_millis(1100), &[1], 115_200, &mut out);
        assert_eq!(out, [1]);
        assert_eq!(inj.stats().stalled_units, 1);
    }

    #[test]
    fn wrong_baud_changes_the_bytes() {
        let mut inj = injector();
        inj.add(
            Duration::ZERO,
            Fault::WrongBaud {
                baud: 57_600,
                frames: 1,
            },
        );
        let unit = [0xAA, 0x55, 0x06, 0x01, 0x04, 0, 0, 0, 0, 0x03];
        let mut out = Vec::new();
        inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
        assert_ne!(out.as_slice(), &unit[..]);
        assert_eq!(inj.stats().wrong_baud_units, 1);
        out.clear();
        inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
        assert_eq!(out.as_slice(), &unit[..]);
    }

    proptest::proptest! {
        /// Each fault does exactly what it says to the bytes, whatever the unit.
        #[test]
        fn damage_is_exact(
            unit in proptest::collection::vec(proptest::prelude::any::<u8>(), 1..120),
            garbage in 0u32..300,
            bits in 1u32..20,
            bytes in 1u32..200,
            seed in proptest::prelude::any::<u64>(),
        ) {
            let mut inj = Injector::new(Rng::new(seed), 0xAA);
            inj.add(Duration::ZERO, Fault::Garbage { bytes: garbage, any: false });
            let mut out = Vec::new();
            proptest::prop_assert_eq!(inj.unit(Duration::ZERO, &unit, 115_200, &mut out), Delivery::Intact);
            proptest::prop_assert_eq!(out.len(), unit.len() + garbage as usize);
            proptest::prop_assert!(!out[..garbage as usize].contains(&0xAA));
            proptest::prop_assert_eq!(&out[garbage as usize..], &unit[..]);

            inj.add(Duration::ZERO, Fault::BitFlip { frames: 1, bits });
            out.clear();
            inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
            let flipped: u32 = out.iter().zip(&unit).map(|(a, b)| (a ^ b).count_ones()).sum();
            proptest::prop_assert_eq!(flipped as usize, (bits as usize).min(unit.len() * 8).min(64));

            inj.add(Duration::ZERO, Fault::Drop { frames: 1, bytes });
            out.clear();
            inj.unit(Duration::ZERO, &unit, 115_200, &mut out);
            proptest::prop_assert_eq!(out.len(), unit.len() - (bytes as usize).min(unit.len()));
        }
    }
}
