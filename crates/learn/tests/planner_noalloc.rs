//! A re-plan allocates nothing: it may run on the control thread.

use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{learn, LearnOptions};
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as StdCell;
use std::ops::ControlFlow;

struct Counting;

thread_local! {
    static ALLOCS: StdCell<usize> = const { StdCell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.with(|a| a.set(a.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = ALLOCS.with(|a| a.get());
    let r = f();
    (r, ALLOCS.with(|a| a.get()) - before)
}

#[test]
fn replanning_allocates_nothing() {
    let g = Grid::unit(12, 12).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 3)).unwrap();
    let model = learn(&g, &route, &LearnOptions::default(), &mut |_| ControlFlow::Continue(()))
        .unwrap()
        .model;
    let mut planner = model.planner().unwrap();
    let mut out = Vec::with_capacity(g.len() + 1);
    for (i, &b) in route.cells()[1..route.len() - 1].iter().enumerate() {
        let blocked = [b, Cell::new(11, (i as u32 % 10) + 1)];
        let ((), n) = allocations(|| {
            let plan = planner.replan(route.start(), &blocked).unwrap();
            assert!(!plan.path.is_empty());
            planner.replan_into(Cell::new(0, 11), &blocked, &mut out).unwrap();
            let _ = planner.next_move(Cell::new(3, 3));
            let _ = planner.replan(Cell::new(99, 0), &blocked);
        });
        assert_eq!(n, 0, "re-plan around {b} allocated {n} times");
    }
}
