use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{learn, LearnOptions};
use apprentice_learn::route::Route;
use apprentice_learn::svg;
use apprentice_learn::synth;
use std::ops::ControlFlow;
fn main() {
    let g = Grid::unit(10, 10).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 3)).unwrap();
    let l = learn(&g, &route, &LearnOptions::default(), &mut |_| ControlFlow::Continue(())).unwrap();
    std::fs::create_dir_all("/tmp/plots").unwrap();
    std::fs::write("/tmp/plots/reward.svg", svg::reward_surface(&l.model).unwrap()).unwrap();
    let b = route.cells()[3];
    std::fs::write("/tmp/plots/policy.svg", svg::policy_arrows(&l.model, &[b]).unwrap()).unwrap();
    let plan = l.model.plan(None, &[b]).unwrap();
    let other = l.model.plan(Some(Cell::new(9, 0)), &[]).unwrap();
    let t = [
        svg::Trace { label: "taught", cells: route.cells(), colour: svg::TAUGHT, dashed: false },
        svg::Trace { label: "detour", cells: &plan.path, colour: svg::DETOUR, dashed: true },
        svg::Trace { label: "from (9,0)", cells: &other.path, colour: svg::OTHER, dashed: false },
    ];
    std::fs::write("/tmp/plots/routes.svg", svg::routes(&g, "Taught and planned routes", &t, &[b], route.goal())).unwrap();
    println!("order {:?}", l.summary.order);
}
