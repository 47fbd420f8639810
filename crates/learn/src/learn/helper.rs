//! A second thread for the learner's work that splits in two: the blocked-step scenarios of a
//! shaping round, each an independent re-plan of the round's reward (a quarter to a third of
//! a small learn).
//!
//! One helper thread per process, started by the first learn that asks for it on a machine
//! with a second core, and held by one learn at a time (another learn meanwhile does all its
//! work itself). A shaping round at 10×10 takes a few hundred microseconds and its scenarios
//! tens, so waking a sleeping thread for them (tens of microseconds on a virtual machine)
//! would eat the gain: after each job the helper keeps polling for the next for
//! [`SPIN`] before it sleeps. The work handed over is the same either way, each result is
//! computed by the same code from the same inputs, so a learn's outcome does not depend on
//! whether it had the helper.

use std::panic::AssertUnwindSafe;
use std::sync::mpsc::{self, Receiver, Sender, TryRecvError};
use std::sync::{Mutex, MutexGuard, OnceLock, TryLockError};
use std::time::{Duration, Instant};

/// How long the helper polls for its next job, and a learn for the helper's result, before
/// sleeping on it: longer than a small learn's shaping round.
const SPIN: Duration = Duration::from_micros(500);

type Job = Box<dyn FnOnce() + Send + 'static>;

/// The helper's job queue; `None` on a single-core machine, or if the thread could not start.
static HELPER: OnceLock<Option<Mutex<Sender<Job>>>> = OnceLock::new();

/// The helper thread, held by one learn.
pub(crate) struct Helper {
    jobs: MutexGuard<'static, Sender<Job>>,
}

impl Helper {
    /// The helper for this learn, if the machine has a second core and no other learn holds
    /// it now.
    pub(crate) fn claim() -> Option<Helper> {
        let slot = HELPER.get_or_init(start).as_ref()?;
        let jobs = match slot.try_lock() {
            Ok(jobs) => jobs,
            // A learn that panicked while holding it left the queue as it was.
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => return None,
        };
        Some(Helper { jobs })
    }

    /// Starts `f` on the helper thread.
    pub(crate) fn run<R: Send + 'static>(
        &self,
        f: impl FnOnce() -> R + Send + 'static,
    ) -> Pending<R> {
        let (tx, rx) = mpsc::sync_channel(1);
        let job: Job = Box::new(move || {
            let _ = tx.send(f());
        });
        // If the thread is gone the job is dropped with its sender: `wait` then says so.
        let _ = self.jobs.send(job);
        Pending { rx }
    }
}

/// A result the helper is computing.
pub(crate) struct Pending<R> {
    rx: Receiver<R>,
}

impl<R> Pending<R> {
    /// The result; `None` if the job failed (it panicked, or the thread is gone), and the
    /// caller must do the work itself.
    pub(crate) fn wait(self) -> Option<R> {
        let since = Instant::now();
        loop {
            match self.rx.try_recv() {
                Ok(r) => return Some(r),
                Err(TryRecvError::Disconnected) => return None,
                Err(TryRecvError::Empty) if since.elapsed() < SPIN => std::hint::spin_loop(),
                Err(TryRecvError::Empty) => return self.rx.recv().ok(),
            }
        }
    }
}

fn start() -> Option<Mutex<Sender<Job>>> {
    if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
        return None;
    }
    let (tx, rx) = mpsc::channel::<Job>();
    std::thread::Builder::new()
        .name("learn-helper".into())
        .spawn(move || serve(&rx))
        .ok()?;
    Some(Mutex::new(tx))
}

fn serve(jobs: &Receiver<Job>) {
    let mut idle_since = Instant::now();
    loop {
        let job = match jobs.try_recv() {
            Ok(job) => job,
            Err(TryRecvError::Disconnected) => return,
            Err(TryRecvError::Empty) if idle_since.elapsed() < SPIN => {
                std::hint::spin_loop();
                continue;
            }
            Err(TryRecvError::Empty) => match jobs.recv() {
                Ok(job) => job,
                Err(_) => return,
            },
        };
        // A job that panics loses only its own result: its sender is dropped unsent, which
        // its `wait` reports.
        let _ = std::panic::catch_unwind(AssertUnwindSafe(job));
        idle_since = Instant::now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Claims the helper, waiting while another test's learn holds it; `None` on a machine
    /// without one.
    fn claim_waiting() -> Option<Helper> {
        let since = Instant::now();
        loop {
            if let Some(h) = Helper::claim() {
                return Some(h);
            }
            if HELPER.get().is_some_and(Option::is_none) {
                return None;
            }
            assert!(
                since.elapsed() < Duration::from_secs(60),
                "the helper is never free"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// A job's result comes back; a job that panics is reported as failed, and the helper
    /// goes on serving.
    #[test]
    fn results_come_back_and_a_panic_costs_only_its_job() {
        let Some(helper) = claim_waiting() else {
            return;
        };
        assert_eq!(helper.run(|| 6 * 7).wait(), Some(42));
        let failed: Option<u32> = helper.run(|| panic!("a failing job (on purpose)")).wait();
        assert_eq!(failed, None);
        let v: Vec<u64> = (0..100).collect();
        assert_eq!(helper.run(move || v.iter().sum::<u64>()).wait(), Some(4950));
    }

    /// One learn at a time holds the helper, and gives it back when done.
    #[test]
    fn the_helper_is_held_by_one_learn_at_a_time() {
        let Some(first) = claim_waiting() else {
            assert_eq!(
                std::thread::available_parallelism().map_or(1, |n| n.get()),
                1,
                "no helper on a machine with a second core"
            );
            return;
        };
        assert!(Helper::claim().is_none());
        drop(first);
        assert!(claim_waiting().is_some());
    }
}
