//! Fixed-size latency histograms for the control loop: recording is an array increment, no
//! allocation, so the loop can time itself every frame; percentiles are computed off the hot
//! path's critical section (at the status rate).

use std::time::Duration;

use crate::diag::Percentiles;

/// Sub-buckets per power of two: 8 gives a relative error below 12.5 %.
const SUB: usize = 8;
/// Powers of two covered: up to 2^26 µs (67 s); larger values land in the last bucket.
const OCTAVES: usize = 26;
const BUCKETS: usize = SUB * OCTAVES;

/// A log-linear histogram of durations in microseconds.
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: [u32; BUCKETS],
    total: u64,
    max_us: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

fn bucket_of(us: u64) -> usize {
    if us < SUB as u64 {
        return us as usize;
    }
    let octave = 63 - us.leading_zeros() as usize; // ≥ 3
    let shift = octave - 3;
    let sub = ((us >> shift) as usize) & (SUB - 1);
    ((octave - 2) * SUB + sub).min(BUCKETS - 1)
}

/// The upper end (µs) of a bucket's range.
fn bucket_top(b: usize) -> u64 {
    if b < SUB {
        return b as u64;
    }
    let octave = b / SUB + 2;
    let sub = (b % SUB) as u64;
    let shift = octave - 3;
    (((SUB as u64) | sub) << shift) + (1u64 << shift) - 1
}

impl Histogram {
    pub const fn new() -> Self {
        Self {
            counts: [0; BUCKETS],
            total: 0,
            max_us: 0,
        }
    }

    pub fn record(&mut self, d: Duration) {
        let us = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        if let Some(c) = self.counts.get_mut(bucket_of(us)) {
            *c = c.saturating_add(1);
        }
        self.total += 1;
        self.max_us = self.max_us.max(us);
    }

    pub fn count(&self) -> u64 {
        self.total
    }

    pub fn max(&self) -> Duration {
        Duration::from_micros(self.max_us)
    }

    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// Adds another histogram's counts.
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.counts.iter_mut().zip(other.counts.iter()) {
            *a = a.saturating_add(*b);
        }
        self.total += other.total;
        self.max_us = self.max_us.max(other.max_us);
    }

    /// The value at or below which a share `q` (0..=1) of the samples lie (the bucket's upper
    /// end, capped at the maximum seen); zero when empty.
    pub fn quantile(&self, q: f64) -> Duration {
        if self.total == 0 {
            return Duration::ZERO;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += u64::from(c);
            if seen >= rank {
                return Duration::from_micros(bucket_top(b).min(self.max_us));
            }
        }
        self.max()
    }

    pub fn percentiles(&self) -> Percentiles {
        let us = |d: Duration| u32::try_from(d.as_micros()).unwrap_or(u32::MAX);
        Percentiles {
            p50: us(self.quantile(0.50)),
            p99: us(self.quantile(0.99)),
            max: us(self.max()),
        }
    }
}

/// The recent window: the current histogram and the one before, rotated every `period`.
#[derive(Clone, Debug)]
pub struct Window {
    current: Histogram,
    previous: Histogram,
    started: Option<Duration>,
    period: Duration,
}

impl Window {
    pub fn new(period: Duration) -> Self {
        Self {
            current: Histogram::new(),
            previous: Histogram::new(),
            started: None,
            period,
        }
    }

    pub fn record(&mut self, d: Duration, now: Duration) {
        let started = *self.started.get_or_insert(now);
        if now.saturating_sub(started) >= self.period {
            std::mem::swap(&mut self.current, &mut self.previous);
            self.current.clear();
            self.started = Some(now);
        }
        self.current.record(d);
    }

    /// Percentiles over the last one to two periods.
    pub fn percentiles(&self) -> Percentiles {
        let mut h = self.previous.clone();
        h.merge(&self.current);
        h.percentiles()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_values_in_order_within_an_eighth() {
        let mut last = 0;
        for us in [0u64, 1, 7, 8, 9, 15, 16, 100, 999, 1000, 20_000, 1 << 30] {
            let b = bucket_of(us);
            assert!(b >= last, "{us}");
            last = b;
            let top = bucket_top(b);
            if us < 1 << 25 {
                assert!(
                    top >= us && (top - us) as f64 <= us as f64 / 8.0 + 1.0,
                    "{us} {top}"
                );
            }
        }
    }

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for i in 1..=1000u64 {
            h.record(Duration::from_micros(i));
        }
        let p50 = h.quantile(0.5).as_micros() as f64;
        let p99 = h.quantile(0.99).as_micros() as f64;
        assert!((500.0..=570.0).contains(&p50), "{p50}");
        assert!((990.0..=1000.0).contains(&p99), "{p99}");
        assert_eq!(h.max(), Duration::from_micros(1000));
        assert_eq!(Histogram::new().quantile(0.99), Duration::ZERO);
    }

    #[test]
    fn the_window_forgets_old_periods() {
        let mut w = Window::new(Duration::from_secs(10));
        w.record(Duration::from_millis(50), Duration::ZERO);
        w.record(Duration::from_micros(10), Duration::from_secs(11));
        assert_eq!(
            w.percentiles().max,
            50_000,
            "the previous period still counts"
        );
        w.record(Duration::from_micros(10), Duration::from_secs(22));
        assert_eq!(w.percentiles().max, 10);
    }
}
