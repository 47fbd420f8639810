use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{detour, learn, LearnOptions};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(50);
    let (mut total, mut optimal, mut unreached, mut deficit) = (0, 0, 0, 0);
    for seed in 0..n {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(5 + rng.below(6) as u32, 5 + rng.below(6) as u32).unwrap();
        let route = Route::new(&g, synth::random_route(&g, 5 + rng.below(25) as usize, &mut rng)).unwrap();
        let l = learn(&g, &route, &LearnOptions::default(), &mut |_| ControlFlow::Continue(())).unwrap();
        let mut p = l.model.planner().unwrap();
        for d in detour::detours(&mut p, &g, &route) {
            if d.best == 0 { continue; }
            total += 1;
            if !d.reached_goal { unreached += 1; }
            if d.kept >= d.best { optimal += 1; } else { deficit += d.best - d.kept; if std::env::var("V").is_ok() { let plan = p.replan(route.start(), &[d.blocked]).unwrap(); println!("seed {seed} step {} kept {} best {} reached {} route {:?} path {:?}", d.step, d.kept, d.best, d.reached_goal, route.cells().iter().map(|c|(c.col,c.row)).collect::<Vec<_>>(), plan.path.iter().map(|c|(c.col,c.row)).collect::<Vec<_>>()); } }
        }
    }
    println!("{total} detours: optimal {optimal}, unreached {unreached}, total deficit {deficit}");
}
#[allow(dead_code)]
fn unused() {}
