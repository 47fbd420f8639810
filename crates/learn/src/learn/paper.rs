//! The paper's algorithm (Srinivasan & Chakraborty, steps 1–8; Ng & Russell 2000, §5, "IRL
//! from sampled trajectories"), kept faithful — it is the baseline of the timing figure.
//!
//! 1. The basis: Legendre of a fixed order (or indicators).
//! 2. The expert's value per basis function, `V̂_i^E = Σ_t γ^t φ_i(s_t)` along the demonstrated
//!    route from its start; the destination is absorbing, so the sum includes staying there.
//! 3. A random policy `π₁` (a random possible move in every cell, from a seeded generator)
//!    starts the set; its value `V̂^{π₁}` is that of the path it drives from the same start —
//!    to the destination, or round a cycle forever: the same horizon rule as the expert's.
//! 4.–5. The LP: maximise `Σ_j p(V̂^E·α − V̂^{π_j}·α)` with `p(x) = x` for `x ≥ 0`, `2x`
//!    otherwise, `|α_i| ≤ 1`; as an LP with `z_j ≤ Δ_j·α`, `z_j ≤ 2Δ_j·α`, maximise `Σ z_j`.
//! 6. The reward `R = Φα`.
//! 7. Its optimal policy (the planner), whose value from the start joins the set.
//! 8. Repeat 4–7 until the optimal policy drives the demonstrated route, or give up after
//!    `max_iterations`. Order `auto` starts at 2 and adds 1 until it succeeds, as the paper does.
//!
//! Its known weaknesses stay: the LP only compares whole-path values from one start, so it
//! can cycle between policies it has seen, needs many iterations on routes with many turns,
//! and with the indicator basis often does not converge at all.

use super::exact::LpWork;
use super::features::{Accumulator, PathWalker, SparseVec};
use super::{LearnError, LearnOptions, Outcome, Progress, Stage, Timer};
use crate::grid::{Grid, NONE};
use crate::lp::{Lp, LpStatus};
use crate::planner::Planner;
use crate::reward::{RewardSpace, RewardTable};
use crate::rng::SplitMix64;
use crate::route::Route;
use std::ops::ControlFlow;

const STAY: u8 = 4;

/// Size of the seeded objective tie-break, relative to the penalty objective's unit.
const TIE_BREAK: f64 = 1e-6;

pub(crate) fn learn(
    grid: &Grid,
    route: &Route,
    opts: &LearnOptions,
    orders: &[Option<u32>],
    space_for: &dyn Fn(Option<u32>) -> RewardSpace,
    timer: Timer,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Outcome, LearnError> {
    let n = grid.len();
    let nbr = grid.neighbour_table();
    let gamma = opts.gamma;
    let start = grid.index(route.start()).unwrap_or(0);
    let goal = grid.index(route.goal()).unwrap_or(0);
    // The expert's policy: the route's moves, staying at the destination.
    let mut expert = vec![STAY; n];
    for w in route.cells().windows(2) {
        if let (Some(i), Some(m)) = (grid.index(w[0]), w[0].move_to(w[1])) {
            expert[i] = m.index() as u8;
        }
    }
    let mut planner = Planner::new(
        *grid,
        RewardTable::from_cells(&vec![0.0; n]),
        gamma,
        route.goal(),
    );
    let mut work = LpWork::default();
    let mut iterations = 0;
    let mut tried = Vec::new();
    let mut last = None;
    let mut found_any = false;
    for &order in orders {
        tried.extend(order);
        let space = space_for(order);
        let d = space.dim();
        let mut walker = PathWalker::new(n);
        let mut acc = Accumulator::new(d);
        let f_expert = walker.features(&space, &nbr, &expert, start, gamma, &mut acc);
        // Step 3: the seeded random first policy.
        let mut rng = SplitMix64::new(opts.seed);
        let random: Vec<u8> = (0..n)
            .map(|s| {
                if s == goal {
                    return STAY;
                }
                let moves: Vec<u8> = (0..4u8).filter(|&a| nbr[s][a as usize] != NONE).collect();
                moves.get(rng.below(moves.len() as u64) as usize).copied().unwrap_or(STAY)
            })
            .collect();
        let first = walker.features(&space, &nbr, &random, start, gamma, &mut acc);
        let mut diffs = vec![difference(&f_expert, &first, d)];
        // The LP has many optimal α; which one a solver returns changes the next policy. A
        // simplex solver returns a vertex, an interior-point one the centre of the optimal
        // face. A tiny seeded tie-break on the objective makes the optimum a unique vertex,
        // as the paper's (and most) LP-IRL implementations get — see the module docs.
        let tie: Vec<f64> = (0..d).map(|_| TIE_BREAK * (2.0 * rng.unit() - 1.0)).collect();
        let mut alpha = vec![0.0; d];
        let mut found = false;
        for _ in 0..opts.max_iterations {
            iterations += 1;
            match progress(&Progress {
                stage: Stage::Paper,
                order,
                iteration: iterations,
            }) {
                ControlFlow::Continue(()) => {}
                ControlFlow::Break(()) => return Err(LearnError::Cancelled),
            }
            alpha = solve_penalty_lp(&diffs, d, &tie, timer, &mut work)?;
            planner.set_rewards(space.table(&alpha));
            let plan = planner.route_from(route.start());
            if plan.is_some_and(|p| p.reached_goal && p.path == route.cells()) {
                found = true;
                break;
            }
            let f = walker.features(&space, &nbr, planner.policy(), start, gamma, &mut acc);
            diffs.push(difference(&f_expert, &f, d));
        }
        last = Some((order, space, alpha));
        if found {
            found_any = true;
            break;
        }
    }
    let Some((order, space, coeffs)) = last else {
        return Err(LearnError::Options("no order to try".into()));
    };
    Ok(Outcome {
        order,
        lowest_order: if found_any { order } else { None },
        space,
        coeffs,
        iterations,
        orders_tried: tried,
        lp: work,
        shaped: false,
    })
}

/// `Δ = V̂^E − V̂^π` per basis function.
fn difference(expert: &SparseVec, other: &SparseVec, d: usize) -> SparseVec {
    let mut acc = Accumulator::new(d);
    acc.add_sparse(expert, 1.0);
    acc.add_sparse(other, -1.0);
    acc.take()
}

/// Step 5: `max Σ_j z_j`, `z_j ≤ Δ_j·α`, `z_j ≤ 2Δ_j·α`, `|α| ≤ 1`.
fn solve_penalty_lp(
    diffs: &[SparseVec],
    d: usize,
    tie: &[f64],
    timer: Timer,
    work: &mut LpWork,
) -> Result<Vec<f64>, LearnError> {
    let mut lp = Lp::new();
    lp.vars(d, 0.0);
    for (k, t) in tie.iter().enumerate() {
        lp.set_cost(k, *t);
    }
    let z0 = lp.vars(diffs.len(), -1.0);
    for (j, delta) in diffs.iter().enumerate() {
        for w in [1.0, 2.0] {
            lp.le(
                std::iter::once((z0 + j, 1.0)).chain(delta.terms().map(|(k, v)| (k, -w * v))),
                0.0,
            );
        }
    }
    for k in 0..d {
        lp.bound(k, -1.0, 1.0);
    }
    let t0 = timer.now();
    let sol = lp.solve().map_err(LearnError::Solver)?;
    work.solves += 1;
    work.iterations += sol.iterations;
    work.nanos += timer.now().saturating_sub(t0).as_nanos();
    if sol.status != LpStatus::Optimal {
        return Err(LearnError::Solver(crate::lp::LpError::Solver(format!(
            "the penalty program ended {:?}",
            sol.status
        ))));
    }
    Ok(sol.x[..d].to_vec())
}
