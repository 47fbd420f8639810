use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{detour, learn, LearnOptions, OrderChoice};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let fixed: Option<u32> = std::env::args().nth(2).and_then(|s| s.parse().ok());
    let from: u64 = std::env::var("FROM").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    for seed in from..n {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(5 + rng.below(6) as u32, 5 + rng.below(6) as u32).unwrap();
        let route = Route::new(&g, synth::random_route(&g, 5 + rng.below(25) as usize, &mut rng)).unwrap();
        let mut opts = LearnOptions::default();
        if let Some(f) = fixed { opts.order = OrderChoice::Fixed(f); }
        let l = learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(())).unwrap();
        let mut p = l.model.planner().unwrap();
        let (mut tot, mut opt, mut unr) = (0, 0, 0);
        for d in detour::detours(&mut p, &g, &route) {
            if d.best == 0 { continue; }
            tot += 1; if !d.reached_goal { unr += 1; } if d.kept >= d.best { opt += 1; }
        }
        println!("seed {seed} {}x{} len {} order {:?}/{:?} rep {}: detours {opt}/{tot} optimal, {unr} unreached; reach {}/{} excess {}", g.nx(), g.ny(), route.len(), l.summary.order, l.summary.lowest_order, l.summary.reproduced, l.summary.quality.reach_goal, l.summary.quality.cells, l.summary.quality.join_excess_max);
    }
}
