//! The default learner against an independent judge.
//!
//! Realisability is checked by the single LP over the coefficients and every state value
//! (`learn::value_lp`, a formulation that shares no code with the cutting-plane learner beyond
//! the basis and the LP wrapper), and for the indicator basis also by the combinatorial rule
//! (a route is realisable iff it never passes beside its own earlier cells).

use apprentice_learn::basis::{Basis, BasisKind};
use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::exact::REALISABLE;
use apprentice_learn::learn::shortcut::find_shortcut;
use apprentice_learn::learn::{LearnOptions, OrderChoice, RewardChoice, learn, value_lp};
use apprentice_learn::reward::{RewardKind, RewardSpace};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use proptest::prelude::*;
use std::ops::ControlFlow;

fn go(_: &apprentice_learn::learn::Progress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn oracle_margin(g: &Grid, r: &Route, basis: Basis, kind: RewardKind, gamma: f64) -> f64 {
    value_lp::max_margin(&RewardSpace::new(basis, kind), g, r, gamma)
        .unwrap()
        .margin
}

fn cells(v: &[(u32, u32)]) -> Vec<Cell> {
    v.iter().map(|&(c, r)| Cell::new(c, r)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, .. ProptestConfig::default() })]

    /// Every route some Legendre reward makes the unique optimum is reproduced, at the lowest
    /// order that can; the judge agrees that this order can and the one below cannot.
    #[test]
    fn realisable_routes_are_reproduced_at_the_lowest_order(seed in any::<u64>()) {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(4 + rng.below(3) as u32, 4 + rng.below(3) as u32).unwrap();
        let route = Route::new(&g, synth::random_route(&g, 4 + rng.below(12) as usize, &mut rng)).unwrap();
        let opts = LearnOptions::default();
        let l = learn(&g, &route, &opts, &mut go).unwrap();
        let s = &l.summary;
        // Without shortcuts the route is realisable in the indicator basis, hence at full
        // Legendre order: the learner must reproduce it.
        prop_assert!(oracle_margin(&g, &route, Basis::indicator(&g), RewardKind::Position, opts.gamma) > REALISABLE);
        prop_assert!(s.reproduced, "not reproduced: {:?}", route.cells());
        let lowest = s.lowest_order.unwrap();
        let at = oracle_margin(&g, &route, Basis::legendre(&g, lowest), RewardKind::Position, opts.gamma);
        prop_assert!(at > REALISABLE, "judge: order {} has margin {}", lowest, at);
        if lowest > 2 {
            let below = oracle_margin(&g, &route, Basis::legendre(&g, lowest - 1), RewardKind::Position, opts.gamma);
            prop_assert!(below <= REALISABLE, "judge: order {} already has margin {}", lowest - 1, below);
        }
        // The model's own order is the lowest unless behaviour asked for more, and drives it.
        prop_assert!(s.order.unwrap() >= lowest);
        // A Legendre reward is shaped by fits first: a shaped one counts them.
        prop_assert!(!s.shaped || s.shaping_fits > 0, "shaped without fits: {:?}", s);
        let mut p = l.model.planner().unwrap();
        let plan = p.replan(route.start(), &[]).unwrap();
        prop_assert!(plan.reached_goal && plan.path == route.cells());
    }

    /// The indicator basis reproduces exactly the routes without shortcuts.
    #[test]
    fn the_indicator_basis_reproduces_every_route_without_shortcut(seed in any::<u64>()) {
        let mut rng = SplitMix64::new(seed);
        let g = Grid::unit(3 + rng.below(4) as u32, 3 + rng.below(4) as u32).unwrap();
        let route = Route::new(&g, synth::random_route(&g, 3 + rng.below(12) as usize, &mut rng)).unwrap();
        let opts = LearnOptions { basis: BasisKind::Indicator, reward: RewardChoice::Position, ..LearnOptions::default() };
        let s = learn(&g, &route, &opts, &mut go).unwrap().summary;
        prop_assert!(s.reproduced, "{:?}", route.cells());
        prop_assert_eq!(s.order, None);
        // Fits are for dense (Legendre) coefficients only: indicators shape by LPs.
        prop_assert_eq!(s.shaping_fits, 0);
    }
}

#[test]
fn a_route_beside_itself_is_explained_and_learned_with_directions() {
    let g = Grid::unit(5, 5).unwrap();
    // A U-turn: (1,1) passes right beside the start (0,1).
    let route = Route::new(&g, cells(&[(0, 1), (0, 2), (1, 2), (1, 1), (1, 0), (2, 0)])).unwrap();
    assert!(find_shortcut(&g, &route).is_some());
    // The judge agrees that no position reward on the cells can, even with one per cell.
    let m = oracle_margin(&g, &route, Basis::indicator(&g), RewardKind::Position, 0.9);
    assert!(m <= REALISABLE, "indicator margin {m}");
    let position = LearnOptions {
        reward: RewardChoice::Position,
        ..LearnOptions::default()
    };
    let s = learn(&g, &route, &position, &mut go).unwrap().summary;
    assert!(!s.reproduced);
    assert!(!s.position_only.possible);
    let why = s.position_only.reason.unwrap();
    assert!(
        why.contains("(0,1)") && why.contains("(1,1)") && why.contains("direction"),
        "{why}"
    );
    // Rewards that also depend on the direction of travel can, and `auto` uses them.
    let s = learn(&g, &route, &LearnOptions::default(), &mut go)
        .unwrap()
        .summary;
    assert!(s.reproduced);
    assert_eq!(s.reward, "directional");
    let dm = oracle_margin(
        &g,
        &route,
        Basis::legendre(&g, s.lowest_order.unwrap()),
        RewardKind::Directional,
        0.9,
    );
    assert!(dm > REALISABLE);
}

#[test]
fn a_fixed_order_that_cannot_is_reported_not_reproduced() {
    let g = Grid::unit(8, 8).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 2)).unwrap();
    let opts = LearnOptions {
        order: OrderChoice::Fixed(2),
        ..LearnOptions::default()
    };
    let s = learn(&g, &route, &opts, &mut go).unwrap().summary;
    assert!(!s.reproduced);
    assert_eq!(s.order, Some(2));
    assert!(
        oracle_margin(
            &g,
            &route,
            Basis::legendre(&g, 2),
            RewardKind::Position,
            0.9
        ) <= REALISABLE
    );
}

#[test]
fn progress_is_reported_and_can_cancel() {
    let g = Grid::unit(6, 6).unwrap();
    let route = Route::new(&g, synth::l_route(&g)).unwrap();
    let mut seen = Vec::new();
    learn(&g, &route, &LearnOptions::default(), &mut |p| {
        seen.push(*p);
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(seen.iter().any(|p| p.order == Some(2) && p.iteration == 1));
    let e = learn(&g, &route, &LearnOptions::default(), &mut |_| {
        ControlFlow::Break(())
    })
    .unwrap_err();
    assert_eq!(e, apprentice_learn::learn::LearnError::Cancelled);
}

#[test]
fn bad_options_are_refused_not_panicked_on() {
    let g = Grid::unit(4, 4).unwrap();
    let route = Route::new(&g, synth::l_route(&g)).unwrap();
    for gamma in [1.0, -0.1, f64::NAN] {
        let e = learn(
            &g,
            &route,
            &LearnOptions {
                gamma,
                ..LearnOptions::default()
            },
            &mut go,
        )
        .unwrap_err();
        assert!(e.to_string().contains("gamma"), "{e}");
    }
    let e = learn(
        &g,
        &route,
        &LearnOptions {
            order: OrderChoice::Fixed(0),
            ..LearnOptions::default()
        },
        &mut go,
    )
    .unwrap_err();
    assert!(e.to_string().contains("order 0"));
    // A route of another, larger grid.
    let big = Grid::unit(9, 9).unwrap();
    let other = Route::new(&big, synth::l_route(&big)).unwrap();
    assert!(learn(&g, &other, &LearnOptions::default(), &mut go).is_err());
}

/// `perturb` moves the digits of every solution, never the route: each seed still reproduces
/// it, the same seed gives the same model, another seed other coefficients.
#[test]
fn perturbed_learns_still_reproduce_and_repeat() {
    let g = Grid::unit(10, 10).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 3)).unwrap();
    let run = |perturb| {
        let opts = LearnOptions {
            perturb,
            ..LearnOptions::default()
        };
        learn(&g, &route, &opts, &mut go).unwrap().summary
    };
    let plain = run(None);
    let a = run(Some(1));
    assert!(plain.reproduced && a.reproduced);
    assert_eq!(a.coefficients, run(Some(1)).coefficients);
    assert_ne!(a.coefficients, plain.coefficients);
    assert_ne!(a.coefficients, run(Some(2)).coefficients);
}

/// The 30×30 L route of the benchmarks keeps order 4 (about 15 ms): an order is given up as
/// hopeless only from its third shaping round (`HOPELESS_FROM`); from the second, this route
/// lost order 4, unperturbed and under some perturbations, and took 30 times as long.
#[test]
fn the_30_by_30_l_route_is_learned_at_order_4_under_perturbations() {
    let g = Grid::unit(30, 30).unwrap();
    let route = Route::new(&g, synth::l_route(&g)).unwrap();
    for perturb in [None, Some(1), Some(2), Some(3)] {
        let opts = LearnOptions {
            perturb,
            ..LearnOptions::default()
        };
        let s = learn(&g, &route, &opts, &mut go).unwrap().summary;
        assert!(s.quality.behaves(), "{perturb:?}: {:?}", s.quality);
        assert_eq!(s.order, Some(4), "{perturb:?}");
    }
}
