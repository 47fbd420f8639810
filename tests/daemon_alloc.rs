//! The control thread allocates nothing on its hot path: a counting global allocator counts
//! the allocations made on the daemon's `apprentice-ctl` thread while the robot is taught by
//! teleop and while it drives the learned route, end to end over pseudo-terminals.

mod daemon_common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use daemon_common::*;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Inside the allocator (looking up the thread's name may allocate once).
    static BUSY: Cell<bool> = const { Cell::new(false) };
    /// 0: not known yet, 1: the control thread, 2: another thread.
    static KIND: Cell<u8> = const { Cell::new(0) };
}

fn on_control_thread() -> bool {
    if BUSY.with(Cell::get) {
        return false;
    }
    BUSY.with(|b| b.set(true));
    let kind = KIND.with(|k| {
        if k.get() == 0 {
            let me = std::thread::current();
            k.set(if me.name() == Some("apprentice-ctl") {
                1
            } else {
                2
            });
        }
        k.get()
    });
    BUSY.with(|b| b.set(false));
    kind == 1
}

fn count() {
    if COUNTING.load(Ordering::Relaxed) && on_control_thread() {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted(f: impl FnOnce()) -> usize {
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    f();
    COUNTING.store(false, Ordering::Relaxed);
    ALLOCS.load(Ordering::Relaxed)
}

#[test]
fn the_control_thread_does_not_allocate_while_teaching_or_driving() {
    // With the serial capture on: its tap is on the hot path too.
    let mut rig = Rig::with(
        "alloc",
        RigOptions {
            tweak: Box::new(|c| c.capture.enabled = true),
            ..RigOptions::default()
        },
    );
    let (x1, y1) = centre(4, 1);
    let (x2, y2) = centre(4, 4);
    rig.run("press B0\nwait-until mode teaching timeout 5s\nwait 500ms");
    let teaching = counted(|| {
        rig.run(&format!(
            "drive-to {x1} {y1} speed 0.25 tolerance 0.05\ndrive-to {x2} {y2} speed 0.25 tolerance 0.05"
        ));
    });
    rig.run(
        "wait 500ms\npress B0\nwait-until learned timeout 120s\nwait-until mode ready timeout 5s",
    );
    let (x0, y0) = centre(1, 1);
    rig.run(&format!(
        "place {x0} {y0} 0\nwait 1s\nwait-until daemon-cell 1,1 timeout 20s\nctl auto\n\
         wait-until mode driving timeout 5s\nwait 1s"
    ));
    let driving = counted(|| {
        rig.run("wait 5s\nexpect mode driving");
    });
    let frames = rig.status().serial.kobuki.frames;
    assert!(frames > 500, "the loop ran: {frames} frames");
    assert_eq!(
        teaching, 0,
        "allocations on the control thread while teaching"
    );
    assert_eq!(
        driving, 0,
        "allocations on the control thread while driving"
    );
    // The counter does see the control thread: a failed reopen formats its message there
    // (rare and off the frame path, by design).
    let reopening = counted(|| {
        rig.run("fault kobuki unplug\nwait 1s\nfault kobuki replug\nwait 1s");
    });
    assert!(
        reopening > 0,
        "the counter saw nothing on the control thread"
    );
    // The capture really ran (so its tap was on the path counted above).
    let state = rig.state.path().to_path_buf();
    rig.stop();
    let captured: u64 = apprentice::daemon::capture::capture_files(&state.join("captures"))
        .iter()
        .filter_map(|f| std::fs::metadata(f).ok())
        .map(|m| m.len())
        .sum();
    assert!(captured > 20_000, "{captured} bytes captured");
}
