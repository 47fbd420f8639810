//! The hot-path steps allocate nothing: a counting global allocator around the mode machine,
//! executor and teleop steps of a whole drive.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use apprentice::control::executor::{Executor, Params, PoseEstimate};
use apprentice::control::inputs::{Button, ButtonEdges, ModeSwitch};
use apprentice::control::mode::{Command, Device, Event, Hazard, ModeMachine};
use apprentice::control::teleop::{self, TeleopRelay};
use apprentice::control::{Cell, Grid};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    let r = f();
    COUNTING.store(false, Ordering::Relaxed);
    (r, ALLOCS.load(Ordering::Relaxed))
}

// One test function: the counter is global, and parallel tests would count each other.
#[test]
fn hot_path_steps_do_not_allocate() {
    let grid = Grid::new(0.0, 0.0, 5.0, 5.0, 10, 10).unwrap();
    let mut machine = ModeMachine::new(10, 10, Duration::ZERO);
    let mut exec = Executor::new(Params::default(), grid);
    let mut relay = TeleopRelay::new(teleop::Params::default());
    let mut buttons = ButtonEdges::new();
    let mut switch = ModeSwitch::new(1, true, Duration::from_millis(60));
    let path: Vec<Cell> = (1..9)
        .map(|c| Cell::new(c, 1))
        .chain((2..9).map(|r| Cell::new(8, r)))
        .collect();

    let ((), n) = counted(|| {
        let mut t = Duration::ZERO;
        let frame = Duration::from_millis(20);
        for h in [
            Hazard::KobukiStreamLost,
            Hazard::SerialLost(Device::Kobuki),
            Hazard::SerialLost(Device::StarGazer),
            Hazard::LocalisationLost,
        ] {
            machine.step(
                Event::Hazard {
                    hazard: h,
                    active: false,
                },
                t,
            );
        }
        // Teach by teleop for a while, stop, learn, drive, bump, re-plan, arrive.
        for b in buttons.update(0) {
            machine.step(Event::Button(b), t);
        }
        for b in buttons.update(Button::B0.mask()) {
            machine.step(Event::Button(b), t);
        }
        for _ in 0..100 {
            t += frame;
            relay.command(0.2, 0.1, t).unwrap();
            relay.step(t);
            let _ = switch.update(0b10, t);
            machine.step(Event::Command(Command::Block(Cell::new(0, 9))), t);
        }
        machine.step(Event::Command(Command::Stop), t);
        machine.step(Event::LearningFinished(Ok(())), t);
        machine.step(Event::Command(Command::Auto), t);
        exec.set_path(&path).unwrap();
        let (mut x, mut y, mut th, mut odo) = (0.75, 0.75, 0.0f64, 0.0);
        for k in 0..3000 {
            t += frame;
            let pose = PoseEstimate {
                x,
                y,
                theta: th,
                quality: 1.0,
                odometer: odo,
            };
            if k == 300 {
                machine.step(
                    Event::Hazard {
                        hazard: Hazard::Bumper,
                        active: true,
                    },
                    t,
                );
                exec.bump(&pose, t);
            }
            let out = exec.step(&pose, t);
            if let Some(apprentice::control::executor::ExecEvent::BumpBlocked { cell }) = out.event
            {
                machine.step(
                    Event::Hazard {
                        hazard: Hazard::Bumper,
                        active: false,
                    },
                    t,
                );
                machine.step(Event::BumpBlocked { cell }, t);
                exec.set_path(&path[3..]).unwrap_or(());
            }
            x += out.cmd.v * th.cos() * 0.02;
            y += out.cmd.v * th.sin() * 0.02;
            th += out.cmd.omega * 0.02;
            odo += out.cmd.v * 0.02;
        }
        machine.step(Event::GoalReached, t);
    });
    assert_eq!(n, 0, "{n} allocations on the hot path");
    // The counter does count: building a machine allocates its blocked-cell set.
    let (_m, n) = counted(|| ModeMachine::new(10, 10, Duration::ZERO));
    assert!(n > 0);
}
