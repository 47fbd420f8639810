//! The meeting point of the world thread and a scenario runner on another thread.
//!
//! The runner asks to be woken at a simulated time; the world pauses at the first tick at or
//! after it and waits until the runner lets it go on. While the world is paused the runner acts
//! (buttons, faults, the operator's teleop), so scripted actions land on exact ticks whatever the
//! machine's speed, and a run repeats tick for tick.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

#[derive(Debug, Default)]
struct State {
    /// The time the world is paused at.
    paused_at: Option<Duration>,
}

#[derive(Debug)]
pub(crate) struct Gate {
    /// Wake-up time in ns; `u64::MAX` = nobody waiting. Read by the world every tick without
    /// locking.
    wake_ns: AtomicU64,
    state: Mutex<State>,
    changed: Condvar,
    /// The world thread has exited (or is exiting).
    pub(crate) closed: AtomicBool,
}

fn ns(t: Duration) -> u64 {
    u64::try_from(t.as_nanos()).unwrap_or(u64::MAX - 1)
}

impl Gate {
    pub(crate) fn new() -> Self {
        Gate {
            wake_ns: AtomicU64::new(u64::MAX),
            state: Mutex::new(State::default()),
            changed: Condvar::new(),
            closed: AtomicBool::new(false),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // Invariant: the state is two plain fields; a panicking holder cannot break it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// World side, at the start of the tick for `now`: pauses while a runner acts.
    pub(crate) fn check(&self, now: Duration) {
        if ns(now) < self.wake_ns.load(Ordering::Acquire) {
            return;
        }
        let mut s = self.lock();
        if ns(now) < self.wake_ns.load(Ordering::Acquire) {
            return;
        }
        s.paused_at = Some(now);
        self.changed.notify_all();
        while s.paused_at.is_some() && !self.closed.load(Ordering::Acquire) {
            s = match self.changed.wait_timeout(s, Duration::from_millis(50)) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
    }

    /// Runner side: lets the world go on (if paused) and waits until it pauses at or after `t`.
    /// Returns the time it paused at, or `None` when the world has stopped.
    pub(crate) fn hold_at(&self, t: Duration) -> Option<Duration> {
        let mut s = self.lock();
        if let Some(p) = s.paused_at
            && p >= t
        {
            return Some(p);
        }
        self.wake_ns.store(ns(t), Ordering::Release);
        s.paused_at = None;
        self.changed.notify_all();
        loop {
            if let Some(p) = s.paused_at {
                return Some(p);
            }
            if self.closed.load(Ordering::Acquire) {
                return None;
            }
            s = match self.changed.wait_timeout(s, Duration::from_millis(50)) {
                Ok((g, _)) => g,
                Err(p) => p.into_inner().0,
            };
        }
    }

    /// Runner side: asks the world to pause at the first tick at or after `t`, without waiting
    /// (so a world about to start cannot run past `t` before the runner waits).
    pub(crate) fn arm(&self, t: Duration) {
        let s = self.lock();
        let paused_before = s.paused_at.is_some_and(|p| p >= t);
        if !paused_before {
            self.wake_ns.fetch_min(ns(t), Ordering::AcqRel);
        }
    }

    /// Runner side: lets the world run freely.
    pub(crate) fn release(&self) {
        let mut s = self.lock();
        self.wake_ns.store(u64::MAX, Ordering::Release);
        s.paused_at = None;
        self.changed.notify_all();
    }

    /// World side: the world thread is gone; wakes any runner.
    pub(crate) fn close(&self) {
        self.closed.store(true, Ordering::Release);
        let _s = self.lock();
        self.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn world_pauses_at_the_first_tick_at_or_after_the_wake_time() {
        let gate = Arc::new(Gate::new());
        let g = gate.clone();
        let world = std::thread::spawn(move || {
            // Start ticking once the runner is waiting, as a world would be held by it.
            while g.wake_ns.load(Ordering::Acquire) == u64::MAX {
                std::thread::yield_now();
            }
            let mut seen = Vec::new();
            for k in 1..=10u64 {
                g.check(Duration::from_millis(20 * k));
                seen.push(k);
            }
            g.close();
            seen
        });
        assert_eq!(
            gate.hold_at(Duration::from_millis(50)),
            Some(Duration::from_millis(60))
        );
        // Holding at an earlier time while paused returns at once.
        assert_eq!(
            gate.hold_at(Duration::from_millis(40)),
            Some(Duration::from_millis(60))
        );
        assert_eq!(
            gate.hold_at(Duration::from_millis(100)),
            Some(Duration::from_millis(100))
        );
        gate.release();
        assert_eq!(world.join().unwrap().len(), 10);
        assert_eq!(gate.hold_at(Duration::from_secs(9)), None);
    }
}
