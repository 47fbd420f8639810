//! Re-plans with each inner route cell blocked and prints sweeps and time (for profiling).
use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{LearnOptions, learn};
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let g = Grid::unit(n, n)?;
    let r = Route::new(&g, synth::l_route(&g))?;
    let l = learn(&g, &r, &LearnOptions::default(), &mut |_| {
        ControlFlow::Continue(())
    })?;
    let mut planner = l.model.planner()?;
    for &c in &r.cells()[1..r.len() - 1] {
        let mut best = f64::MAX;
        let mut sweeps = 0;
        for _ in 0..200 {
            let t = std::time::Instant::now();
            let plan = planner.replan(r.start(), &[c])?;
            std::hint::black_box(plan.reached_goal);
            best = best.min(t.elapsed().as_secs_f64() * 1e6);
            sweeps = planner.last_sweeps();
        }
        println!("{c:?}: {sweeps} sweeps, {best:.1} us");
    }
    Ok(())
}
