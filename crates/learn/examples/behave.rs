use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{learn, LearnOptions};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(50);
    let (mut bad, mut improper, mut worst) = (0, 0, 0);
    let mut raised = 0;
    for seed in 0..n {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(5 + rng.below(6) as u32, 5 + rng.below(6) as u32).unwrap();
        let route = Route::new(&g, synth::random_route(&g, 5 + rng.below(25) as usize, &mut rng)).unwrap();
        let s = learn(&g, &route, &LearnOptions::default(), &mut |_| ControlFlow::Continue(())).unwrap().summary;
        let q = &s.quality;
        if s.order != s.lowest_order { raised += 1; }
        if !q.behaves() { bad += 1; println!("seed {seed}: {}x{} len {} order {:?} lowest {:?} reach {}/{} excess {} shortest {}/{}", g.nx(), g.ny(), route.len(), s.order, s.lowest_order, q.reach_goal, q.cells, q.join_excess_max, q.join_shortest, q.off_route); }
        if q.reach_goal < q.cells { improper += 1; }
        worst = worst.max(q.join_excess_max);
    }
    println!("{n} routes: not behaving {bad}, improper {improper}, worst excess {worst}, raised {raised}");
}
