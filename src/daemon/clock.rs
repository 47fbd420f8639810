//! The injected clock: every thread of the daemon judges time (timeouts, deadlines, the status
//! rate, sample stamps) by one [`Clock`], never by reading the system clock itself. In
//! production it is the monotonic clock; in `apprentice sim` and the end-to-end tests it is the
//! simulator's lockstep clock, so a 100 ms stream timeout is 100 ms of *simulated* time however
//! fast the simulation runs.

use std::sync::Arc;
use std::time::{Duration, Instant};

/// Time since an arbitrary origin, and how to wait for a moment in it.
pub trait Clock: Send + Sync + 'static {
    /// Now, as a `Duration` since the clock's origin. Monotonic.
    fn now(&self) -> Duration;

    /// How long to sleep in *real* time before looking at [`Clock::now`] again, when waiting
    /// for `until`. Never longer than the time left (for a real clock); for a simulated clock a
    /// short slice, since simulated time may run many times faster than real time.
    fn sleep_for(&self, until: Duration) -> Duration;

    /// Whether time has stopped for good (a finished simulation): waiting is pointless.
    fn is_stopped(&self) -> bool {
        false
    }
}

/// A shared clock.
pub type SharedClock = Arc<dyn Clock>;

/// The process's monotonic clock, origin at construction.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }

    fn sleep_for(&self, until: Duration) -> Duration {
        until.saturating_sub(self.now())
    }
}

/// The hw-mocks simulation clock (lockstep fast time or realtime).
#[derive(Debug, Clone)]
pub struct SimulatedClock {
    clock: hw_mocks::SimClock,
}

/// Real time between two looks at a fast simulated clock. One lockstep tick (20 ms simulated)
/// takes about half a millisecond of real time with a responsive host, so a millisecond slice
/// notices a deadline within a tick or two.
const SIM_SLICE: Duration = Duration::from_millis(1);

impl SimulatedClock {
    pub fn new(clock: hw_mocks::SimClock) -> Self {
        Self { clock }
    }
}

impl Clock for SimulatedClock {
    fn now(&self) -> Duration {
        self.clock.now()
    }

    fn sleep_for(&self, until: Duration) -> Duration {
        let left = until.saturating_sub(self.clock.now());
        match self.clock.mode() {
            hw_mocks::TimeMode::Realtime => left,
            hw_mocks::TimeMode::Fast => left.min(SIM_SLICE),
        }
    }

    fn is_stopped(&self) -> bool {
        self.clock.is_stopped()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_sleeps_the_time_left() {
        let c = MonotonicClock::new();
        let now = c.now();
        assert!(c.sleep_for(now + Duration::from_secs(5)) > Duration::from_secs(4));
        assert_eq!(c.sleep_for(Duration::ZERO), Duration::ZERO);
    }

    #[test]
    fn fast_simulated_time_is_looked_at_in_slices() {
        let c = SimulatedClock::new(hw_mocks::SimClock::new(hw_mocks::TimeMode::Fast));
        assert_eq!(c.now(), Duration::ZERO);
        assert_eq!(c.sleep_for(Duration::from_secs(10)), SIM_SLICE);
        assert_eq!(c.sleep_for(Duration::ZERO), Duration::ZERO);
    }
}
