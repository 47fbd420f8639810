//! What a UART receives when the two ends disagree on the baud rate.
//!
//! The sender's bytes become an 8N1 line signal (start bit 0, eight data bits LSB first, stop bit
//! 1, idle high); the receiver finds each falling edge with 16× oversampling, samples the middle of
//! its own bit cells and delivers whatever byte it read, framing error or not (a Linux tty in raw
//! mode without `INPCK`/`PARMRK` does exactly that). Time runs in integer units of
//! `1 / (16 · tx · rx)` s, so the result is exact and deterministic.

/// Appends to `out` the bytes a receiver at `rx_baud` decodes from `bytes` sent at `tx_baud`,
/// with the line idle before and after. Equal rates give the bytes unchanged; a zero rate is
/// taken as equal.
pub fn resample(bytes: &[u8], tx_baud: u32, rx_baud: u32, out: &mut Vec<u8>) {
    if tx_baud == rx_baud || tx_baud == 0 || rx_baud == 0 {
        out.extend_from_slice(bytes);
        return;
    }
    let line = Line {
        bytes,
        tx_bit: 16 * u64::from(rx_baud),
    };
    let rx_bit = 16 * u64::from(tx_baud);
    let sample = u64::from(tx_baud); // one oversampling period = rx_bit / 16
    let end = line.end() + 10 * rx_bit;
    let mut t = 0u64;
    while let Some(edge) = line.next_low(t) {
        // The receiver notices the edge at its next oversampling instant.
        let t0 = edge.div_ceil(sample) * sample;
        if t0 > end {
            break;
        }
        if line.level(t0 + rx_bit / 2) {
            t = t0 + rx_bit / 2; // glitch, not a start bit
            continue;
        }
        let mut byte = 0u8;
        for k in 0..8 {
            if line.level(t0 + rx_bit / 2 + (k + 1) * rx_bit) {
                byte |= 1 << k;
            }
        }
        out.push(byte);
        let stop_at = t0 + rx_bit / 2 + 9 * rx_bit;
        t = if line.level(stop_at) {
            stop_at
        } else {
            // Framing error: wait for the line to go idle before hunting the next start bit.
            match line.next_high(stop_at) {
                Some(h) => h,
                None => break,
            }
        };
    }
}

struct Line<'a> {
    bytes: &'a [u8],
    /// Duration of one sender bit in time units.
    tx_bit: u64,
}

impl Line<'_> {
    fn end(&self) -> u64 {
        self.bytes.len() as u64 * 10 * self.tx_bit
    }

    fn bit(&self, index: u64) -> bool {
        let (byte, pos) = ((index / 10) as usize, index % 10);
        match (self.bytes.get(byte), pos) {
            (None, _) => true,
            (Some(_), 0) => false,
            (Some(_), 9) => true,
            (Some(b), k) => b >> (k - 1) & 1 == 1,
        }
    }

    fn level(&self, t: u64) -> bool {
        self.bit(t / self.tx_bit)
    }

    /// The first time ≥ `t` at which the line is low.
    fn next_low(&self, t: u64) -> Option<u64> {
        let last = self.bytes.len() as u64 * 10;
        (t / self.tx_bit..last)
            .find(|&i| !self.bit(i))
            .map(|i| (i * self.tx_bit).max(t))
    }

    /// The first time ≥ `t` at which the line is high.
    fn next_high(&self, t: u64) -> Option<u64> {
        let first = t / self.tx_bit;
        (first..=self.bytes.len() as u64 * 10)
            .find(|&i| self.bit(i))
            .map(|i| (i * self.tx_bit).max(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rx(bytes: &[u8], tx: u32, rx: u32) -> Vec<u8> {
        let mut out = Vec::new();
        resample(bytes, tx, rx, &mut out);
        out
    }

    #[test]
    fn equal_rates_pass_bytes_through() {
        let data = [0xAA, 0x55, 0x00, 0xFF, 0x4D];
        assert_eq!(rx(&data, 115_200, 115_200), data);
    }

    #[test]
    fn same_rate_through_the_sampler_is_identity() {
        // Rates that differ by far less than a bit over a frame decode correctly.
        let data: Vec<u8> = (0..=255).collect();
        assert_eq!(rx(&data, 115_200, 115_000), data);
    }

    #[test]
    fn slow_sender_gives_more_garbage_fast_sender_less() {
        let data = b"~^I534|+175.16|-3.66|-33.58|200.33`";
        let slow = rx(data, 57_600, 115_200);
        let fast = rx(data, 230_400, 115_200);
        assert_ne!(slow.as_slice(), &data[..]);
        assert_ne!(fast.as_slice(), &data[..]);
        assert!(slow.len() > data.len(), "{} bytes", slow.len());
        assert!(fast.len() < data.len(), "{} bytes", fast.len());
        // A 9600 baud sender's long bits read as runs of zeros at 115200.
        let very_slow = rx(&[0x00], 9_600, 115_200);
        assert!(!very_slow.is_empty() && very_slow.iter().all(|&b| b == 0));
    }

    #[test]
    fn idle_line_gives_nothing() {
        assert!(rx(&[], 57_600, 115_200).is_empty());
        // 0xFF sent slowly: only the start bit is low, read as one byte with high bits set.
        let got = rx(&[0xFF], 57_600, 115_200);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0] & 0xFE, 0xFE);
    }

    proptest::proptest! {
        /// Any bytes at any pair of rates: no panic, equal rates are the identity, and the
        /// receiver never finds more bytes than its line has room for.
        #[test]
        fn resampling_is_bounded(
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..60),
            tx in 1_200u32..1_000_000,
            rx in 1_200u32..1_000_000,
        ) {
            let mut out = Vec::new();
            resample(&bytes, tx, rx, &mut out);
            let room = (bytes.len() as f64 * 10.0 * f64::from(rx) / f64::from(tx) / 9.5).ceil() as usize + 1;
            proptest::prop_assert!(out.len() <= room, "{} > {}", out.len(), room);
            let mut same = Vec::new();
            resample(&bytes, tx, tx, &mut same);
            proptest::prop_assert_eq!(same, bytes);
        }
    }
}
