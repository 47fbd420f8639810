use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{self, LearnOptions, OrderChoice};
use apprentice_learn::route::Route;
use std::ops::ControlFlow;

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
    let gamma: f64 = std::env::args().nth(3).and_then(|s| s.parse().ok()).unwrap_or(0.9);
    let g = Grid::unit(n, n).unwrap();
    let cells = if which == "l" { l_route(n) } else { stairs(n) };
    let route = Route::new(&g, cells).unwrap();
    for order in 2..=n.min(10) {
        let reward = if std::env::var("DIR").is_ok() { learn::RewardChoice::Directional } else { learn::RewardChoice::Auto }; let opts = LearnOptions { order: OrderChoice::Fixed(order), gamma, reward, ..LearnOptions::default() };
        let r = learn::learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(())).unwrap();
        let s = &r.summary; let q = &s.quality;
        println!("order {order}: rep {} margin {:?} shaped {} reach {}/{} shortest {}/{} excess {} lp {} {:.1}ms", s.reproduced, s.margin.map(|m| (m*1e4).round()/1e4), s.shaped, q.reach_goal, q.cells, q.join_shortest, q.off_route, q.join_excess_max, s.lp_solves, s.total_ms);
    }
}
