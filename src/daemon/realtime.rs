//! Real-time setup when the system permits it: SCHED_FIFO for the control thread, and all
//! memory locked (no page faults on the hot path). Without the permission (no `LimitRTPRIO=`,
//! a small `RLIMIT_MEMLOCK`) the daemon runs without them and says so.

/// The control thread's SCHED_FIFO priority (the unit allows up to `LimitRTPRIO=50`).
pub const CONTROL_PRIORITY: i32 = 40;

/// Puts the calling thread under SCHED_FIFO at `priority`.
pub fn set_fifo(priority: i32) -> std::io::Result<()> {
    // SAFETY: plain syscalls on the calling thread with an initialised parameter struct.
    let rc = unsafe {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::from_raw_os_error(rc))
    }
}

/// Locks current and future memory — only when `RLIMIT_MEMLOCK` is unlimited (or at least
/// 1 GiB): with `MCL_FUTURE` under a small limit, later allocations and iceoryx2's mappings
/// would start to fail.
pub fn lock_memory() -> Result<(), String> {
    // SAFETY: getrlimit writes into an initialised struct.
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    if unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) } != 0 {
        return Err(format!(
            "cannot read RLIMIT_MEMLOCK: {}",
            std::io::Error::last_os_error()
        ));
    }
    const ENOUGH: libc::rlim_t = 1 << 30;
    if lim.rlim_cur != libc::RLIM_INFINITY && lim.rlim_cur < ENOUGH {
        return Err(format!(
            "RLIMIT_MEMLOCK is {} bytes (LimitMEMLOCK=infinity in the unit allows it)",
            lim.rlim_cur
        ));
    }
    // SAFETY: a plain syscall.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        return Err(format!("mlockall: {}", std::io::Error::last_os_error()));
    }
    Ok(())
}
