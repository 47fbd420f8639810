//! What the supervisor watches: heartbeats of the control loop and the ipc thread (real time,
//! since a hung loop is a real-time matter even in a simulation), and the readiness facts.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn origin() -> Instant {
    static ORIGIN: OnceLock<Instant> = OnceLock::new();
    *ORIGIN.get_or_init(Instant::now)
}

fn now_ns() -> u64 {
    u64::try_from(origin().elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// A heartbeat: an atomic time stamp, written with one store.
#[derive(Debug, Default)]
pub struct Beat(AtomicU64);

impl Beat {
    pub fn beat(&self) {
        self.0.store(now_ns().max(1), Ordering::Release);
    }

    /// Real time since the last beat; `None` before the first.
    pub fn age(&self) -> Option<Duration> {
        match self.0.load(Ordering::Acquire) {
            0 => None,
            t => Some(Duration::from_nanos(now_ns().saturating_sub(t))),
        }
    }
}

/// Shared by the control loop, the ipc thread and the supervisor.
#[derive(Debug, Default)]
pub struct Health {
    /// Every control-loop iteration (frames and timer wake-ups alike).
    pub control: Beat,
    /// Every ipc-thread iteration.
    pub ipc: Beat,
    pub kobuki_open: AtomicBool,
    pub stargazer_open: AtomicBool,
    /// At least one Kobuki feedback frame was handled.
    pub ticked: AtomicBool,
    /// The iceoryx2 services are up.
    pub ipc_up: AtomicBool,
}

impl Health {
    /// Ports open and the loop turning on the base's frames.
    pub fn fully_up(&self) -> bool {
        self.kobuki_open.load(Ordering::Acquire)
            && self.stargazer_open.load(Ordering::Acquire)
            && self.ticked.load(Ordering::Acquire)
            && self.ipc_up.load(Ordering::Acquire)
    }
}
