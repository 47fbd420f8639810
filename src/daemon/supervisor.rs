//! The supervisor thread: systemd readiness and watchdog.
//!
//! - `READY=1` once both ports are open, the control loop has handled a Kobuki frame and the
//!   services are up — or, if a device is missing, after [`READY_GRACE`] anyway (the daemon is
//!   correctly waiting for it, and systemd must not kill it for that), with `STATUS=` saying
//!   what is missing.
//! - `WATCHDOG=1` every half watchdog interval, but only while the control loop and the ipc
//!   thread have turned recently: a hung loop stops the pings and systemd restarts the daemon.
//!
//! `sd_notify` is a no-op without `NOTIFY_SOCKET`, so this runs harmlessly outside systemd.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use sd_notify::NotifyState;

use super::health::Health;
use super::stop::StopSignal;

/// Ready anyway after this long, even with a device missing.
pub const READY_GRACE: Duration = Duration::from_secs(10);
/// A loop that has not turned for this long is hung (it turns at least every 20 ms).
pub const HUNG_AFTER: Duration = Duration::from_millis(500);

/// What the supervisor decides in one look.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    pub alive: bool,
    pub ready: bool,
}

pub fn judge(h: &Health, since_start: Duration) -> Verdict {
    let fresh = |age: Option<Duration>| age.is_some_and(|a| a < HUNG_AFTER);
    let alive = fresh(h.control.age()) && fresh(h.ipc.age());
    let ready = alive && (h.fully_up() || since_start >= READY_GRACE);
    Verdict { alive, ready }
}

fn missing(h: &Health) -> String {
    let mut m = Vec::new();
    if !h.kobuki_open.load(Ordering::Acquire) {
        m.push("Kobuki port");
    } else if !h.ticked.load(Ordering::Acquire) {
        m.push("Kobuki feedback");
    }
    if !h.stargazer_open.load(Ordering::Acquire) {
        m.push("StarGazer port");
    }
    if m.is_empty() {
        "running".to_owned()
    } else {
        format!("running; waiting for: {}", m.join(", "))
    }
}

pub fn run(health: Arc<Health>, stop: StopSignal) {
    let started = Instant::now();
    let watchdog = sd_notify::watchdog_enabled();
    let period = watchdog.map_or(Duration::from_millis(250), |w| {
        (w / 2).min(Duration::from_millis(250))
    });
    let mut ready_sent = false;
    let mut last_status = String::new();
    let mut hung_reported = false;
    while !stop.is_requested() {
        let v = judge(&health, started.elapsed());
        if v.ready && !ready_sent {
            ready_sent = true;
            let _ = sd_notify::notify(&[NotifyState::Ready]);
            tracing::info!(waited_ms = started.elapsed().as_millis() as u64, "ready");
        }
        let status = missing(&health);
        if status != last_status {
            let _ = sd_notify::notify(&[NotifyState::Status(&status)]);
            last_status = status;
        }
        if v.alive {
            hung_reported = false;
            if watchdog.is_some() {
                let _ = sd_notify::notify(&[NotifyState::Watchdog]);
            }
        } else if ready_sent && !hung_reported {
            hung_reported = true;
            tracing::error!(
                control_age_ms = health.control.age().map(|a| a.as_millis() as u64),
                ipc_age_ms = health.ipc.age().map(|a| a.as_millis() as u64),
                "a daemon thread stopped turning; the watchdog is no longer fed"
            );
        }
        std::thread::sleep(period);
    }
    let _ = sd_notify::notify(&[NotifyState::Stopping]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ready_needs_the_ports_and_a_tick_or_the_grace_period() {
        let h = Health::default();
        assert_eq!(
            judge(&h, Duration::ZERO),
            Verdict {
                alive: false,
                ready: false
            }
        );
        h.control.beat();
        h.ipc.beat();
        assert!(judge(&h, Duration::ZERO).alive);
        assert!(!judge(&h, Duration::ZERO).ready);
        assert!(
            judge(&h, READY_GRACE).ready,
            "a missing device does not block readiness"
        );
        h.kobuki_open.store(true, Ordering::Release);
        h.stargazer_open.store(true, Ordering::Release);
        h.ipc_up.store(true, Ordering::Release);
        h.ticked.store(true, Ordering::Release);
        assert!(judge(&h, Duration::ZERO).ready);
    }

    #[test]
    fn a_loop_that_stops_turning_is_not_alive() {
        let h = Health::default();
        h.control.beat();
        h.ipc.beat();
        std::thread::sleep(HUNG_AFTER + Duration::from_millis(50));
        h.ipc.beat();
        assert!(!judge(&h, Duration::ZERO).alive);
    }
}
