//! Simulated time, shared between the world thread and the host under test.
//!
//! In fast (lockstep) mode the world thread advances the clock by one 20 ms tick at a time, as
//! fast as the host keeps up; in realtime mode the clock is the wall time since the start. Either
//! way `now()` is a monotonic [`Duration`] since the simulation's origin, which is what the
//! daemon's injected clock returns, so its timeouts (stream lost, deadman, session timeouts) are
//! judged in simulated time.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How simulated time relates to wall time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TimeMode {
    /// Lockstep: each tick the world waits (bounded) for the host to read and answer, then
    /// advances 20 ms. Runs many times faster than real time; the same seed gives the same run.
    #[default]
    Fast,
    /// The world ticks at 50 Hz of wall time; `now()` is the wall time since the start.
    Realtime,
}

#[derive(Debug)]
struct Inner {
    mode: TimeMode,
    origin: Instant,
    /// Fast mode: the current tick's time in ns. Realtime mode: unused by `now()`.
    ns: AtomicU64,
    stopped: AtomicBool,
    /// Woken on every tick in fast mode, and on stop, so waiters need not spin.
    tick: Mutex<u64>,
    changed: Condvar,
}

/// The simulation's clock. Cheap to clone; every clone reads the same time.
#[derive(Clone, Debug)]
pub struct SimClock {
    inner: Arc<Inner>,
}

impl SimClock {
    /// A clock at t = 0 in the given mode.
    pub fn new(mode: TimeMode) -> Self {
        SimClock {
            inner: Arc::new(Inner {
                mode,
                origin: Instant::now(),
                ns: AtomicU64::new(0),
                stopped: AtomicBool::new(false),
                tick: Mutex::new(0),
                changed: Condvar::new(),
            }),
        }
    }

    /// The mode.
    pub fn mode(&self) -> TimeMode {
        self.inner.mode
    }

    /// Simulated time since the origin.
    pub fn now(&self) -> Duration {
        match self.inner.mode {
            TimeMode::Fast => Duration::from_nanos(self.inner.ns.load(Ordering::Acquire)),
            TimeMode::Realtime => self.inner.origin.elapsed(),
        }
    }

    /// Whether the simulation has shut down (time will not advance any more).
    pub fn is_stopped(&self) -> bool {
        self.inner.stopped.load(Ordering::Acquire)
    }

    /// Blocks until simulated time reaches `t`, the simulation stops, or `max_wall` of real time
    /// passed; returns the time then. A host's clock wraps this to wait for its next deadline
    /// (poll again after it returns: time may not have reached `t`).
    pub fn wait_until(&self, t: Duration, max_wall: Duration) -> Duration {
        let deadline = Instant::now() + max_wall;
        match self.inner.mode {
            TimeMode::Realtime => {
                let now = self.now();
                if t > now {
                    std::thread::sleep((t - now).min(max_wall));
                }
                self.now()
            }
            TimeMode::Fast => {
                // Invariant: the mutex only guards a counter; a poisoned lock still holds it.
                let mut guard = self.inner.tick.lock().unwrap_or_else(|p| p.into_inner());
                loop {
                    let now = self.now();
                    let left = deadline.saturating_duration_since(Instant::now());
                    if now >= t || self.is_stopped() || left.is_zero() {
                        return now;
                    }
                    guard = match self.inner.changed.wait_timeout(guard, left) {
                        Ok((g, _)) => g,
                        Err(p) => p.into_inner().0,
                    };
                }
            }
        }
    }

    /// Fast mode: sets the time (the world thread only; never backwards).
    pub(crate) fn set(&self, t: Duration) {
        let ns = u64::try_from(t.as_nanos()).unwrap_or(u64::MAX);
        self.inner.ns.fetch_max(ns, Ordering::AcqRel);
        let mut guard = self.inner.tick.lock().unwrap_or_else(|p| p.into_inner());
        *guard += 1;
        drop(guard);
        self.inner.changed.notify_all();
    }

    /// Marks the clock stopped and wakes every waiter.
    pub(crate) fn stop(&self) {
        self.inner.stopped.store(true, Ordering::Release);
        let guard = self.inner.tick.lock().unwrap_or_else(|p| p.into_inner());
        drop(guard);
        self.inner.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_clock_moves_only_when_set() {
        let c = SimClock::new(TimeMode::Fast);
        assert_eq!(c.now(), Duration::ZERO);
        c.set(Duration::from_millis(20));
        assert_eq!(c.now(), Duration::from_millis(20));
        c.set(Duration::from_millis(10)); // never backwards
        assert_eq!(c.now(), Duration::from_millis(20));
        let c2 = c.clone();
        let waiter = std::thread::spawn(move || {
            c2.wait_until(Duration::from_millis(40), Duration::from_secs(5))
        });
        std::thread::sleep(Duration::from_millis(5));
        c.set(Duration::from_millis(40));
        assert_eq!(waiter.join().unwrap(), Duration::from_millis(40));
        // Bounded by wall time when nothing happens.
        assert_eq!(
            c.wait_until(Duration::from_secs(1), Duration::from_millis(2)),
            Duration::from_millis(40)
        );
        c.stop();
        assert!(c.is_stopped());
        assert_eq!(
            c.wait_until(Duration::from_secs(1), Duration::from_secs(5)),
            Duration::from_millis(40)
        );
    }
}
