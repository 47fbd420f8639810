use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{learn, LearnOptions};
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let n: u32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let which = std::env::args().nth(2).unwrap_or("s".into());
    let g = Grid::unit(n, n).unwrap();
    let cells = match which.as_str() { "l" => synth::l_route(&g), "s3" => synth::staircase(&g, 3), _ => synth::staircase(&g, 2) };
    let route = Route::new(&g, cells).unwrap();
    let t0 = std::time::Instant::now();
    let l = learn(&g, &route, &LearnOptions::default(), &mut |p| { if std::env::var("DBG").is_ok() { eprintln!("{:?}", p); } ControlFlow::Continue(()) }).unwrap();
    let s = &l.summary;
    println!("{:?} order {:?} lowest {:?} tried {:?} lp {} ({:.1} ms) total {:.1} ms q {:?}", t0.elapsed(), s.order, s.lowest_order, s.orders_tried, s.lp_solves, s.lp_ms, s.total_ms, s.quality);
}
