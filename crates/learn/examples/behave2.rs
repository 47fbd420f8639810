use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{learn, LearnOptions, OrderChoice};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let seed: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(31);
    let mut rng = SplitMix64::new(seed);
    let g = Grid::unit(5 + rng.below(6) as u32, 5 + rng.below(6) as u32).unwrap();
    let route = Route::new(&g, synth::random_route(&g, 5 + rng.below(25) as usize, &mut rng)).unwrap();
    println!("{:?}", route.cells().iter().map(|c| (c.col, c.row)).collect::<Vec<_>>());
    for order in 4..=10 {
        let s = learn(&g, &route, &LearnOptions { order: OrderChoice::Fixed(order), ..LearnOptions::default() }, &mut |_| ControlFlow::Continue(())).unwrap().summary;
        let q = &s.quality;
        println!("order {order}: rep {} shaped {} reach {}/{} excess {} shortest {}/{} it {}", s.reproduced, s.shaped, q.reach_goal, q.cells, q.join_excess_max, q.join_shortest, q.off_route, s.iterations);
    }
}
