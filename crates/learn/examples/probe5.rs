use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{self, LearnOptions, OrderChoice};
use apprentice_learn::route::Route;
use std::ops::ControlFlow;
use std::time::Instant;
fn main() {
    let n = 10;
    let g = Grid::unit(n, n).unwrap();
    let mut v = vec![];
    for c in 0..n { v.push(Cell::new(c, 1)); }
    for r in 2..n { v.push(Cell::new(n - 1, r)); }
    let route = Route::new(&g, v).unwrap();
    let opts = LearnOptions { order: OrderChoice::Fixed(2), ..LearnOptions::default() };
    let mut best = f64::MAX; let mut lpbest = f64::MAX; let mut solves = 0;
    for _ in 0..200 {
        let t0 = Instant::now();
        let r = learn::learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(())).unwrap();
        best = best.min(t0.elapsed().as_secs_f64() * 1e3);
        lpbest = lpbest.min(r.summary.lp_ms); solves = r.summary.lp_solves;
    }
    println!("best total {best:.3} ms, best lp {lpbest:.3} ms, solves {solves}");
}
