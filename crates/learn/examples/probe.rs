use apprentice_learn::basis::Basis;
use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{self, value_lp, LearnOptions};
use apprentice_learn::reward::{RewardKind, RewardSpace};
use apprentice_learn::route::Route;
use std::ops::ControlFlow;
use std::time::Instant;

fn l_route(n: u32) -> Vec<Cell> {
    let mut v = vec![];
    for c in 0..n { v.push(Cell::new(c, 1)); }
    for r in 2..n { v.push(Cell::new(n - 1, r)); }
    v
}
fn stairs(n: u32) -> Vec<Cell> {
    let mut v = vec![Cell::new(0,0)];
    let (mut c, mut r) = (0, 0);
    while c + 1 < n && r + 1 < n { c += 1; v.push(Cell::new(c, r)); c += 1; if c >= n {break;} v.push(Cell::new(c, r)); r += 1; v.push(Cell::new(c, r)); r+=1; if r>=n {break;} v.push(Cell::new(c,r)); }
    v
}

fn main() {
    let n: u32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let which = std::env::args().nth(2).unwrap_or("l".into());
    let g = Grid::unit(n, n).unwrap();
    let cells = if which == "l" { l_route(n) } else { stairs(n) };
    let route = Route::new(&g, cells).unwrap();
    let opts = LearnOptions::default();
    for _ in 0..3 {
        let t0 = Instant::now();
        let r = learn::learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(())).unwrap();
        let s = &r.summary;
        println!("{:?}: reproduced {} order {:?} tried {:?} it {} lp_solves {} lp_ms {:.2} total {:.2} margin {:?} shaped {} q {:?}", t0.elapsed(), s.reproduced, s.order, s.orders_tried, s.iterations, s.lp_solves, s.lp_ms, s.total_ms, s.margin, s.shaped, s.quality);
    }
    if n <= 12 {
        for order in 2..=6 {
            let space = RewardSpace::new(Basis::legendre(&g, order), RewardKind::Position);
            let m = value_lp::max_margin(&space, &g, &route, 0.9).unwrap();
            println!("oracle order {order}: {:.3e}", m.margin);
        }
    }
}
