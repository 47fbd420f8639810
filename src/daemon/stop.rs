//! Stopping: SIGTERM/SIGINT set a flag, every thread looks at it. The handler only stores to an
//! atomic (async-signal-safe); the control loop then sends 0/0 to the base, the recorder
//! flushes, the threads join and the process exits 0.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the signal handler.
static SIGNALLED: AtomicBool = AtomicBool::new(false);
/// The signal number that set it (for the log line).
static SIGNAL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::Relaxed);
    SIGNALLED.store(true, Ordering::Release);
}

/// Installs handlers for SIGTERM and SIGINT that request a stop, and ignores SIGPIPE (a
/// vanished pseudo-terminal or socket must be an error return, not a dead process).
pub fn install_signal_handlers() -> std::io::Result<()> {
    // SAFETY: the handler is async-signal-safe (two atomic stores); sigaction is given a fully
    // initialised struct.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_signal as *const () as usize;
        sa.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut sa.sa_mask);
        for sig in [libc::SIGTERM, libc::SIGINT] {
            if libc::sigaction(sig, &sa, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    Ok(())
}

/// The signal that requested the stop, if one did.
pub fn received_signal() -> Option<i32> {
    SIGNALLED
        .load(Ordering::Acquire)
        .then(|| SIGNAL.load(Ordering::Relaxed))
}

/// `SIGINT`, `SIGTERM`, or `signal N` for any other number.
pub fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGINT => "SIGINT".into(),
        libc::SIGTERM => "SIGTERM".into(),
        n => format!("signal {n}"),
    }
}

/// A stop request shared by the daemon's threads: set by [`StopSignal::request`] (the
/// simulation, a test) or, when it watches them, by SIGTERM/SIGINT.
#[derive(Debug, Clone)]
pub struct StopSignal {
    flag: Arc<AtomicBool>,
    watch_process_signals: bool,
}

impl StopSignal {
    /// A stop that only [`StopSignal::request`] sets.
    pub fn new() -> Self {
        Self {
            flag: Arc::new(AtomicBool::new(false)),
            watch_process_signals: false,
        }
    }

    /// A stop that SIGTERM and SIGINT also set (after [`install_signal_handlers`]).
    pub fn with_process_signals() -> Self {
        Self {
            watch_process_signals: true,
            ..Self::new()
        }
    }

    pub fn request(&self) {
        self.flag.store(true, Ordering::Release);
    }

    pub fn is_requested(&self) -> bool {
        self.flag.load(Ordering::Acquire)
            || (self.watch_process_signals && SIGNALLED.load(Ordering::Acquire))
    }
}

impl Default for StopSignal {
    fn default() -> Self {
        Self::new()
    }
}
