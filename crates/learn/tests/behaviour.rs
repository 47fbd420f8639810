//! The behaviours of the paper, from planning on the learned reward alone: from any other
//! cell the robot reaches the destination, joining the taught route quickly and then following
//! it; with a taught cell blocked it detours to the destination keeping the taught route.

use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::detour::detours;
use apprentice_learn::learn::quality::{Failures, JOIN_SLACK};
use apprentice_learn::learn::target::JoinTargets;
use apprentice_learn::learn::{LearnOptions, learn};
use apprentice_learn::model::Model;
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use proptest::prelude::*;
use std::ops::ControlFlow;

fn learned(g: &Grid, cells: Vec<Cell>) -> (Route, Model) {
    let route = Route::new(g, cells).unwrap();
    let l = learn(g, &route, &LearnOptions::default(), &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(l.summary.reproduced);
    (route, l.model)
}

/// From every cell: reaches the destination; the first taught cell comes within
/// `JOIN_SLACK` moves of a shortest way onto the route; from there it is the taught route.
fn check_joining(g: &Grid, route: &Route, model: &Model) -> Result<(), String> {
    let mut p = model.planner().unwrap();
    let dist = JoinTargets::new(g, route, &g.neighbour_table()).dist;
    for c in g.cells() {
        let plan = p.replan(c, &[]).unwrap();
        if !plan.reached_goal {
            return Err(format!(
                "from {c} the plan never reaches the destination: {:?}",
                plan.path
            ));
        }
        let (k, step) = plan
            .path
            .iter()
            .enumerate()
            .find_map(|(k, x)| {
                g.index(*x)
                    .and_then(|i| route.step_of_index(i))
                    .map(|s| (k, s))
            })
            .ok_or(format!("from {c} the plan never joins the route"))?;
        let d = dist[g.index(c).unwrap()] as usize;
        if k > d + JOIN_SLACK as usize {
            return Err(format!(
                "from {c} it joins after {k} moves, a shortest way takes {d}"
            ));
        }
        if plan.path[k..] != route.cells()[step..] {
            return Err(format!(
                "from {c} it leaves the route again after joining at step {step}"
            ));
        }
    }
    Ok(())
}

#[test]
fn paper_like_routes_are_joined_quickly_from_everywhere() {
    for n in [6, 10] {
        let g = Grid::unit(n, n).unwrap();
        for cells in [
            synth::l_route(&g),
            synth::staircase(&g, 2),
            synth::staircase(&g, 3),
        ] {
            let (route, model) = learned(&g, cells);
            check_joining(&g, &route, &model).unwrap();
        }
    }
}

#[test]
fn a_blocked_corner_costs_only_that_cell() {
    // The paper's experiment: a corner of the route cordoned off.
    let g = Grid::unit(10, 10).unwrap();
    for step in [2, 3] {
        let (route, model) = learned(&g, synth::staircase(&g, step));
        let mut p = model.planner().unwrap();
        let cells = route.cells();
        let corners: Vec<usize> = (1..cells.len() - 1)
            .filter(|&k| cells[k - 1].move_to(cells[k]) != cells[k].move_to(cells[k + 1]))
            .collect();
        assert!(corners.len() >= 4);
        for k in corners {
            let plan = p.replan(route.start(), &[cells[k]]).unwrap();
            assert!(
                plan.reached_goal,
                "corner {} blocked: {:?}",
                cells[k], plan.path
            );
            let kept = plan.path.iter().filter(|c| cells.contains(c)).count();
            assert_eq!(
                kept,
                cells.len() - 1,
                "corner {} blocked: {:?}",
                cells[k],
                plan.path
            );
        }
    }
}

#[test]
fn every_blocked_taught_cell_is_gone_round() {
    let g = Grid::unit(10, 10).unwrap();
    for cells in [
        synth::l_route(&g),
        synth::staircase(&g, 2),
        synth::staircase(&g, 3),
    ] {
        let (route, model) = learned(&g, cells);
        let mut p = model.planner().unwrap();
        for d in detours(&mut p, &g, &route) {
            assert!(
                d.reached_goal,
                "{} blocked: the plan does not reach the destination",
                d.blocked
            );
            // Keeps the route up to the block and from close after it.
            assert!(
                d.kept + 3 >= d.best,
                "{} blocked: kept {} of {} taught cells",
                d.blocked,
                d.kept,
                d.best
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn random_routes_are_joined_quickly_from_everywhere(seed in any::<u64>()) {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(5 + rng.below(4) as u32, 5 + rng.below(4) as u32).unwrap();
        let (route, model) = learned(&g, synth::random_route(&g, 4 + rng.below(16) as usize, &mut rng));
        let r = check_joining(&g, &route, &model);
        prop_assert!(r.is_ok(), "{}; route {:?}", r.unwrap_err(), route.cells());
    }
}

/// The summary's quality is measured on the search's own planner (no second solve at the
/// end): it must be exactly what a fresh planner on the saved model measures.
#[test]
fn the_reported_quality_is_that_of_the_saved_model() {
    use apprentice_learn::learn::quality::Quality;
    let mut rng = SplitMix64::new(5);
    let mut routes = Vec::new();
    for n in [6u32, 10] {
        let g = Grid::unit(n, n).unwrap();
        routes.push((g, synth::l_route(&g)));
        routes.push((g, synth::staircase(&g, 3)));
        routes.push((g, synth::random_route(&g, 12, &mut rng)));
    }
    for (g, cells) in routes {
        let route = Route::new(&g, cells).unwrap();
        let l = learn(&g, &route, &LearnOptions::default(), &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap();
        let mut planner = l.model.planner().unwrap();
        let fresh = Quality::measure(&mut planner, &g, &route);
        assert_eq!(l.summary.quality, fresh, "{:?}", route.cells());
    }
}

/// The 100×100 L route, where no order behaves: the reward kept is the one that fails least
/// over every start and every blocked taught cell (`Failures`), not the one whose worst join is
/// least. Order 3 joins 9 moves late at worst but loses 465 taught cells round the 196 blocks,
/// with 17 poor detours; the order the joins alone chose (4) lost 4642, with 41.
#[test]
fn with_no_order_behaving_the_large_l_route_keeps_its_detours() {
    let g = Grid::unit(100, 100).unwrap();
    let (route, model) = learned(&g, synth::l_route(&g));
    let mut p = model.planner().unwrap();
    let f = Failures::measure(&mut p, &g, &route);
    assert!(f.poor_detours <= 30, "{f:?}");
    assert!(f.lost <= 1000, "{f:?}");
    let ds = detours(&mut p, &g, &route);
    assert_eq!(ds.len(), 196);
    let stranded = ds.iter().filter(|d| !d.reached_goal).count();
    assert!(stranded <= 20, "{stranded} blocked plans never arrive");
}
