//! The route set of `learn_set` and `learn_spread`: L routes, staircases, the 3-turn
//! staircases of `apprentice bench`, seeded random routes; `big` adds the L routes of 50×50 and
//! 100×100, `more` routes outside the set the learner was tuned on (L routes of other sizes,
//! random routes from another seed on grids up to 20×20); and how a learned model goes round
//! blocked route cells.
use apprentice_learn::grid::{Cell, Grid, GridError};
use apprentice_learn::learn::detour::detours;
use apprentice_learn::model::Model;
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;

pub fn routes(big: bool, more: bool) -> Result<Vec<(String, Grid, Vec<Cell>)>, GridError> {
    let mut routes = Vec::new();
    let sizes: &[u32] = if big {
        &[10, 20, 30, 50, 100]
    } else {
        &[10, 20, 30]
    };
    for &n in sizes {
        let g = Grid::unit(n, n)?;
        routes.push((format!("L{n}"), g, synth::l_route(&g)));
    }
    for st in [2u32, 3] {
        let g = Grid::unit(10, 10)?;
        routes.push((format!("stair{st}"), g, synth::staircase(&g, st)));
    }
    for n in [20u32, 30] {
        let g = Grid::unit(n, n)?;
        routes.push((format!("turns3_{n}"), g, synth::staircase_turns(&g, 3)));
    }
    if more {
        for n in [15u32, 25, 40] {
            let g = Grid::unit(n, n)?;
            routes.push((format!("L{n}"), g, synth::l_route(&g)));
        }
        let mut rng = SplitMix64::new(7);
        for i in 0..10 {
            let g = Grid::unit(8 + rng.below(13) as u32, 8 + rng.below(13) as u32)?;
            let cells = synth::random_route(&g, 6 + rng.below(30) as usize, &mut rng);
            routes.push((format!("more{i}"), g, cells));
        }
    }
    let mut rng = SplitMix64::new(99);
    for i in 0..8 {
        let g = Grid::unit(5 + rng.below(6) as u32, 5 + rng.below(6) as u32)?;
        let cells = synth::random_route(&g, 4 + rng.below(16) as usize, &mut rng);
        routes.push((format!("rand{i}"), g, cells));
    }
    Ok(routes)
}

/// How `model` goes round each blocked inner cell of `route`: the taught cells lost beyond the
/// best way round, summed, and the blocks after which its plan never reaches the destination.
pub fn detour_loss(
    model: &Model,
    grid: &Grid,
    route: &Route,
) -> Result<(usize, usize), Box<dyn std::error::Error>> {
    let mut planner = model.planner()?;
    let (mut lost, mut unreached) = (0, 0);
    for d in detours(&mut planner, grid, route) {
        lost += d.best.saturating_sub(d.kept);
        unreached += usize::from(!d.reached_goal);
    }
    Ok((lost, unreached))
}
