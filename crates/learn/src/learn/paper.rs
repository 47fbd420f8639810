//! The paper's algorithm (Srinivasan & Chakraborty, steps 1–8; Ng & Russell 2000, §5, "IRL
//! from sampled trajectories"), kept faithful — it is the baseline of the timing figure.
//!
//! 1. The basis: Legendre of a fixed order (or indicators).
//! 2. The expert's value per basis function, `V̂_i^E = Σ_t γ^t φ_i(s_t)` along the demonstrated
//!    route from its start; the destination is absorbing, so the sum includes staying there.
//! 3. A random policy `π₁` (a random possible move in every cell, from a seeded generator)
//!    starts the set; its value `V̂^{π₁}` is that of the path it drives from the same start —
//!    to the destination, or round a cycle forever (closed form): the same horizon rule as
//!    the expert's, so the values are comparable.
//! 4. and 5. The LP: maximise `Σ_j p(V̂^E·α − V̂^{π_j}·α)` with `p(x) = x` for `x ≥ 0`, `2x`
//!    otherwise, `|α_i| ≤ 1`; as an LP with `z_j ≤ Δ_j·α`, `z_j ≤ 2Δ_j·α`, maximise `Σ z_j`.
//! 6. The reward `R = Φα`.
//! 7. Its optimal policy (the planner), whose value from the start joins the set (every
//!    iteration, also when a policy comes back: a repeat weighs its comparison again, where
//!    a deduplicated set would give the same LP and stop the loop for good). When the route
//!    is optimal but only tied, the optimal policy that leaves it at its weakest cell joins
//!    instead (the planner's own would drive the route: `Δ = 0`, and the loop stalls).
//! 8. Repeat 4–7 until the reward satisfies the expert's policy, or give up after
//!    `max_iterations`. Order `auto` starts at 2 and adds 1 until it succeeds, as the paper
//!    does, with `max_iterations` per order.
//!
//! **Why strict success needs a corner of the box.** A vertex of the LP has `d` active
//! constraints besides one per `z_j`: bounds `|α_i| = 1` or kinks of `p`, `Δ_j·α = 0`. A
//! policy at a kink is worth the expert's from the start, so if the route is optimal it ties.
//! A strict success is therefore a vertex without kinks: every coefficient at ±1. A fixed
//! order converges only if one of its corners drives the route; order `auto` tries several
//! (docs/learning.md has the numbers).
//!
//! **Which objective ([`Objective`]).** Steps 4–5 compare the values of whole policies with
//! the expert's ("the weighted difference between the expert's policy value and the average
//! value from the set of policies"): Ng & Russell's §5, the default. The paper's eq. (9) quotes
//! the state-wise form (their §4): `Σ_{s∈S₀} min_{a≠a₁} p(E[V(s')|a₁] − E[V(s')|a])`. Combined
//! with the policy set, as [`Objective::StateWise`]: for every policy `π_j` of the set, every
//! route cell `s` and every other move `a` out of it, the expert's value from its successor
//! against the value of moving to `s'_a` and following `π_j` from there. Measured on the 10×10
//! staircase with a turn every 2 cells it is not better: the Legendre loop does not converge in
//! 60 iterations (22 s: the LP grows by ~45 dense rows per policy), indicators need 18 (0.5 s)
//! — so it stays selectable here, not the default.
//!
//! **Success (step 8) is strict.** "A reward function satisfying the expert's policy": the
//! route's move must beat every other at every route cell by more than `STRICT_FACTOR` times
//! the planner's tie tolerance. The LP maximises a *sum*, so many of its optima leave the
//! route tied with other paths (`R = 0` satisfies the expert's policy non-strictly — Ng &
//! Russell's degenerate solution); with indicators every cell the LP cannot tell apart sits at
//! a bound, and paths through equal-reward cells tie exactly. Accepting the planner's
//! tie-broken route there (as this loop did before) stopped the 10×10 indicator run after 7
//! iterations with a margin of 3·10⁻⁹ — decided by solver noise and the planner's fixed move
//! order — and on 15×15 the final model then did not even drive the route. The margin needed
//! is `10⁻⁶·max|R|/(1 − γ)` (`STRICT_FACTOR`): at 10× the planner's tolerance, as before,
//! routes tied at a kink passed on solver noise (margins 1.02–1.5× the threshold).
//!
//! **Tie-break of the LP.** The LP has many optimal α; which one a solver returns changes the
//! next policy. A simplex solver (the paper's MATLAB-era setting, the reference's HiGHS
//! prototype) returns a vertex, clarabel the centre of the optimal face. A 10⁻⁶ seeded
//! perturbation of the objective makes the optimum a unique vertex. Without it (the centre)
//! the Legendre loop is slower, not faster: 10×10, a turn every 5 cells, 200 iterations
//! without convergence instead of 7. Coefficients no trajectory tells apart (indicators of
//! cells no policy visits, `Δ_i = 0`) are decided by the perturbation alone — ±1 at random,
//! or 0 at the centre; either way the indicator runs did not converge at 10×10.
//!
//! Its known weaknesses stay: the LP only compares whole-path values from one start, so it
//! can cycle between policies it has seen and needs many iterations on routes with many
//! turns; an order-6 Legendre reward cannot express a staircase with a turn every 2 cells
//! beyond 10×10 at all (the exact method's lowest order is 8 at 15×15, 11 at 20×20).

use super::exact::LpWork;
use super::features::{Accumulator, PathWalker, SparseVec};
use super::{LearnError, LearnOptions, Outcome, Progress, Stage, Timer};
use crate::grid::{Grid, Move, NONE};
use crate::lp::{Lp, LpStatus};
use crate::planner::Planner;
use crate::reward::{RewardSpace, RewardTable};
use crate::rng::SplitMix64;
use crate::route::Route;
use std::ops::ControlFlow;

const STAY: u8 = 4;

/// Size of the seeded objective tie-break, relative to the penalty objective's unit.
const TIE_BREAK: f64 = 1e-6;

/// Which objective step 5 maximises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Ng & Russell §5: `Σ_j p(V̂^E(s₀) − V̂^{π_j}(s₀))`, whole paths from the start only.
    WholePath,
    /// The paper's eq. (9) over the demonstration's states `S₀`, for every policy of the set:
    /// `Σ_j Σ_{s∈S₀} min_{a≠a₁} p(V̂^E(s'_{a₁}) − V̂^{π_j}(s'_a))`.
    StateWise,
}

/// How the paper's method runs (the choices its text leaves open).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperConfig {
    pub objective: Objective,
    /// Relative size of the seeded objective tie-break (0: none, the solver's own optimum).
    pub tie_break: f64,
    /// Success needs the route to be the unique optimum (a positive margin at every route
    /// cell), not only the planner's tie-broken choice.
    pub strict: bool,
    /// Step 7 when the route is optimal but only tied: the optimal policy that leaves the
    /// route at its weakest cell joins the set, not the planner's tie-broken one (which
    /// drives the route itself and adds `Δ = 0`: the LP cannot change and the loop stalls).
    pub rival_on_tie: bool,
}

impl Default for PaperConfig {
    fn default() -> PaperConfig {
        PaperConfig {
            objective: Objective::WholePath,
            tie_break: TIE_BREAK,
            strict: true,
            rival_on_tie: true,
        }
    }
}

/// Success needs the route's move to beat every other at every route cell by more than this
/// many times the planner's own tie tolerance (`planner::TIE · max|R|/(1 − γ)`): a margin of
/// `10⁻⁶·max|R|/(1 − γ)`, above the LP's accuracy (clarabel's tolerances are 10⁻⁸). Routes
/// the LP leaves tied come out with margins of 10⁻⁸–10⁻⁷ of that scale, decided by solver
/// noise (see the module docs); 10× the planner's tolerance, as before, accepted them.
const STRICT_FACTOR: f64 = 1e4;

pub(crate) fn learn(
    grid: &Grid,
    route: &Route,
    opts: &LearnOptions,
    orders: &[Option<u32>],
    space_for: &dyn Fn(Option<u32>) -> RewardSpace,
    timer: Timer,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Outcome, LearnError> {
    learn_with(
        grid,
        route,
        opts,
        orders,
        space_for,
        timer,
        progress,
        PaperConfig::default(),
    )
}

/// One `z` of the LP: `z ≤ p(Δ·α)` for every `Δ` of the group (the `min` over them).
type Group = Vec<SparseVec>;

#[allow(clippy::too_many_arguments)]
pub(crate) fn learn_with(
    grid: &Grid,
    route: &Route,
    opts: &LearnOptions,
    orders: &[Option<u32>],
    space_for: &dyn Fn(Option<u32>) -> RewardSpace,
    timer: Timer,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    cfg: PaperConfig,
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
    // S₀ for eq. (9): the route's cells with their move, `(cell, expert's successor,
    // the other possible successors)`.
    let demo_states: Vec<(usize, usize, Vec<usize>)> = route
        .cells()
        .windows(2)
        .filter_map(|w| {
            let s = grid.index(w[0])?;
            let next = grid.index(w[1])?;
            let others: Vec<usize> = nbr[s]
                .iter()
                .filter(|&&t| t != NONE && t as usize != next)
                .map(|&t| t as usize)
                .collect();
            Some((s, next, others))
        })
        .filter(|(_, _, o)| !o.is_empty())
        .collect();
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
        // V̂^E at the expert's successor of every demonstrated state.
        let f_expert_next: Vec<SparseVec> = demo_states
            .iter()
            .map(|(_, next, _)| walker.features(&space, &nbr, &expert, *next, gamma, &mut acc))
            .collect();
        let mut groups: Vec<Group> = Vec::new();
        let add_policy = |policy: &[u8],
                          walker: &mut PathWalker,
                          acc: &mut Accumulator,
                          groups: &mut Vec<Group>| {
            match cfg.objective {
                Objective::WholePath => {
                    let f = walker.features(&space, &nbr, policy, start, gamma, acc);
                    groups.push(vec![difference(&f_expert, &f, d)]);
                }
                Objective::StateWise => {
                    for ((_, _, others), fe) in demo_states.iter().zip(&f_expert_next) {
                        let g: Group = others
                            .iter()
                            .map(|&t| {
                                let f = walker.features(&space, &nbr, policy, t, gamma, acc);
                                difference(fe, &f, d)
                            })
                            .collect();
                        groups.push(g);
                    }
                }
            }
        };
        // Step 3: the seeded random first policy.
        let mut rng = SplitMix64::new(opts.seed);
        let random: Vec<u8> = (0..n)
            .map(|s| {
                if s == goal {
                    return STAY;
                }
                let moves: Vec<u8> = (0..4u8).filter(|&a| nbr[s][a as usize] != NONE).collect();
                moves
                    .get(rng.below(moves.len() as u64) as usize)
                    .copied()
                    .unwrap_or(STAY)
            })
            .collect();
        add_policy(&random, &mut walker, &mut acc, &mut groups);
        // The LP has many optimal α; which one a solver returns changes the next policy. A
        // simplex solver returns a vertex, an interior-point one the centre of the optimal
        // face. A tiny seeded tie-break on the objective makes the optimum a unique vertex,
        // as the paper's (and most) LP-IRL implementations get — see the module docs.
        let tie: Vec<f64> = (0..d)
            .map(|_| cfg.tie_break * (2.0 * rng.unit() - 1.0))
            .collect();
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
            alpha = solve_penalty_lp(&groups, d, &tie, timer, &mut work)?;
            let table = space.table(&alpha);
            let tol = crate::planner::TIE * STRICT_FACTOR * table.max_abs() / (1.0 - gamma);
            planner.set_rewards(table);
            let plan = planner.route_from(route.start());
            let drives = plan.is_some_and(|p| p.reached_goal && p.path == route.cells());
            if drives && (!cfg.strict || super::quality::route_margin(&planner, route) > tol) {
                found = true;
                break;
            }
            let mut policy = planner.policy().to_vec();
            if drives && cfg.rival_on_tie {
                // The route is optimal but not by the margin: an optimal policy leaves it at
                // its weakest cell, and that one joins the set — the planner's own drives
                // the route and would add `Δ = 0`, which the LP cannot use.
                if let Some((s, m)) = weakest_move(grid, &planner, route) {
                    policy[s] = m;
                }
            }
            add_policy(&policy, &mut walker, &mut acc, &mut groups);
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
        converged: found_any,
        quality: None,
    })
}

/// The route cell and other move closest in value to the route's move there:
/// `(cell index, move index)`; `None` if no route cell has another move.
fn weakest_move(grid: &Grid, planner: &Planner, route: &Route) -> Option<(usize, u8)> {
    let mut best: Option<(f64, usize, u8)> = None;
    for w in route.cells().windows(2) {
        let (Some(s), Some(mv)) = (grid.index(w[0]), w[0].move_to(w[1])) else {
            continue;
        };
        let Some(q_route) = planner.q_value(w[0], mv) else {
            continue;
        };
        for m in Move::ALL.into_iter().filter(|&m| m != mv) {
            if let Some(q) = planner.q_value(w[0], m) {
                let gap = q_route - q;
                if best.is_none_or(|(g, _, _)| gap < g) {
                    best = Some((gap, s, m.index() as u8));
                }
            }
        }
    }
    best.map(|(_, s, m)| (s, m))
}

/// `Δ = V̂^E − V̂^π` per basis function.
fn difference(expert: &SparseVec, other: &SparseVec, d: usize) -> SparseVec {
    let mut acc = Accumulator::new(d);
    acc.add_sparse(expert, 1.0);
    acc.add_sparse(other, -1.0);
    acc.take()
}

/// Step 5: `max Σ_g z_g`, `z_g ≤ Δ·α` and `z_g ≤ 2Δ·α` for every `Δ` of group `g`,
/// `|α| ≤ 1`.
fn solve_penalty_lp(
    groups: &[Group],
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
    let z0 = lp.vars(groups.len(), -1.0);
    for (j, group) in groups.iter().enumerate() {
        for delta in group {
            for w in [1.0, 2.0] {
                lp.le(
                    std::iter::once((z0 + j, 1.0)).chain(delta.terms().map(|(k, v)| (k, -w * v))),
                    0.0,
                );
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::{Basis, BasisKind};
    use crate::learn::{OrderChoice, RewardChoice};
    use crate::reward::RewardKind;
    use crate::synth;

    fn timer() -> Timer {
        Timer {
            clock: crate::learn::monotonic,
        }
    }

    fn sparse(v: &[f64]) -> SparseVec {
        let mut out = SparseVec::default();
        for (k, x) in v.iter().enumerate() {
            if *x != 0.0 {
                out.idx.push(k as u32);
                out.val.push(*x);
            }
        }
        out
    }

    fn solve(groups: &[Group], d: usize) -> Vec<f64> {
        solve_penalty_lp(groups, d, &vec![0.0; d], timer(), &mut LpWork::default()).unwrap()
    }

    #[test]
    fn the_lp_maximises_the_penalised_difference_at_a_box_corner() {
        // max p(α₀ − 2α₁) over |α| ≤ 1: α = (1, −1), worth 3.
        let a = solve(&[vec![sparse(&[1.0, -2.0])]], 2);
        assert!(
            (a[0] - 1.0).abs() < 1e-6 && (a[1] + 1.0).abs() < 1e-6,
            "{a:?}"
        );
    }

    #[test]
    fn the_penalty_makes_opposite_comparisons_cancel_at_zero() {
        // p(α) + p(−α): −α for α ≥ 0, α for α < 0; without the penalty every α would be
        // optimal, with it only α = 0.
        let a = solve(&[vec![sparse(&[1.0])], vec![sparse(&[-1.0])]], 1);
        assert!(a[0].abs() < 1e-6, "{a:?}");
    }

    #[test]
    fn a_group_takes_the_minimum_of_its_comparisons() {
        // max min(p(α₀), p(α₁ − α₀)): α₁ = 1, α₀ = ½, worth ½ (a sum would put α₀ anywhere).
        let a = solve(&[vec![sparse(&[1.0, 0.0]), sparse(&[-1.0, 1.0])]], 2);
        assert!(
            (a[0] - 0.5).abs() < 1e-6 && (a[1] - 1.0).abs() < 1e-6,
            "{a:?}"
        );
    }

    fn run(
        n: u32,
        step: u32,
        basis: BasisKind,
        cfg: PaperConfig,
        max_iterations: u32,
    ) -> (Outcome, Grid, Route) {
        let grid = Grid::unit(n, n).unwrap();
        run_on(
            grid,
            synth::staircase(&grid, step),
            basis,
            cfg,
            max_iterations,
        )
    }

    fn run_on(
        grid: Grid,
        cells: Vec<crate::grid::Cell>,
        basis: BasisKind,
        cfg: PaperConfig,
        max_iterations: u32,
    ) -> (Outcome, Grid, Route) {
        let n = grid.nx();
        let route = Route::new(&grid, cells).unwrap();
        let opts = LearnOptions {
            method: super::super::Method::Paper,
            basis,
            order: OrderChoice::Fixed(n.min(6)),
            reward: RewardChoice::Position,
            max_iterations,
            ..LearnOptions::default()
        };
        let order = match basis {
            BasisKind::Legendre => Some(n.min(6)),
            BasisKind::Indicator => None,
        };
        let space_for = |o: Option<u32>| {
            let b = match o {
                Some(k) => Basis::legendre(&grid, k),
                None => Basis::indicator(&grid),
            };
            RewardSpace::new(b, RewardKind::Position)
        };
        let out = learn_with(
            &grid,
            &route,
            &opts,
            &[order],
            &space_for,
            timer(),
            &mut |_| ControlFlow::Continue(()),
            cfg,
        )
        .unwrap();
        (out, grid, route)
    }

    fn margin(out: &Outcome, grid: &Grid, route: &Route) -> f64 {
        let mut p = Planner::new(*grid, out.space.table(&out.coeffs), 0.9, route.goal());
        super::super::quality::route_margin(&p, route).min(
            // And a fresh planner drives it.
            if p.replan(route.start(), &[])
                .is_ok_and(|r| r.reached_goal && r.path == route.cells())
            {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            },
        )
    }

    #[test]
    fn both_objectives_learn_a_small_staircase_strictly() {
        for objective in [Objective::WholePath, Objective::StateWise] {
            let cfg = PaperConfig {
                objective,
                ..PaperConfig::default()
            };
            let (out, grid, route) = run(5, 3, BasisKind::Legendre, cfg, 50);
            assert_eq!(out.lowest_order, Some(5), "{objective:?}");
            assert!(out.iterations < 50, "{objective:?}: {}", out.iterations);
            assert!(margin(&out, &grid, &route) > 1e-3, "{objective:?}");
        }
    }

    /// `converged` says whether the loop ended by its success test, not by its limit: the
    /// 5×5 staircase with indicators needs more than one iteration and fewer than 200.
    #[test]
    fn converged_tells_success_from_the_iteration_limit() {
        let cfg = PaperConfig::default();
        let (cut, _, _) = run(5, 3, BasisKind::Indicator, cfg, 1);
        assert_eq!((cut.iterations, cut.converged), (1, false));
        let (done, grid, route) = run(5, 3, BasisKind::Indicator, cfg, 200);
        assert!(
            done.converged && done.iterations < 200,
            "{}",
            done.iterations
        );
        assert!(margin(&done, &grid, &route) > 0.0);
    }

    #[test]
    fn a_tied_route_is_not_taken_for_success() {
        // Indicators on the 5×5 staircase of two-cell steps: the first LP already makes the
        // planner's tie-broken route the demonstration, with a margin of ~1e-8. The loop must
        // go on: it stops only on a route the reward prefers beyond the planner's tolerance.
        let (out, grid, route) = run(5, 2, BasisKind::Indicator, PaperConfig::default(), 40);
        let m = margin(&out, &grid, &route);
        let scale = out.space.table(&out.coeffs).max_abs() / (1.0 - 0.9);
        assert!(
            out.iterations == 40 || m > crate::planner::TIE * STRICT_FACTOR * scale,
            "stopped after {} iterations with margin {m}",
            out.iterations
        );
        assert!(out.iterations > 1);
        // Not strict: the tie is accepted at once.
        let loose = PaperConfig {
            strict: false,
            ..PaperConfig::default()
        };
        let (out, _, _) = run(5, 2, BasisKind::Indicator, loose, 40);
        assert_eq!(out.iterations, 1);
    }

    #[test]
    fn the_weakest_move_is_the_closest_other_move_on_the_route() {
        // 3×2, route (0,0) → (1,0) → (2,0), reward 1 at the destination, 0 on the route,
        // −1 on the top row, γ = 0.9. V(2,0) = 10, V(1,0) = 9, V(0,0) = 8.1, V(1,1) = 7.1,
        // V(0,1) = 6.29. At (0,0) north is worth 5.66 against 8.1 (gap 2.44); at (1,0) north
        // 6.39 and west back to (0,0) 7.29 against 9 (gaps 2.61, 1.71): west is the weakest.
        let g = Grid::unit(3, 2).unwrap();
        let route = Route::new(
            &g,
            vec![
                crate::grid::Cell::new(0, 0),
                crate::grid::Cell::new(1, 0),
                crate::grid::Cell::new(2, 0),
            ],
        )
        .unwrap();
        let p = Planner::new(
            g,
            RewardTable::from_cells(&[0.0, 0.0, 1.0, -1.0, -1.0, -1.0]),
            0.9,
            route.goal(),
        );
        let (s, m) = weakest_move(&g, &p, &route).unwrap();
        assert_eq!(g.cell(s), Some(crate::grid::Cell::new(1, 0)));
        assert_eq!(m as usize, Move::West.index());
    }

    #[test]
    fn a_tied_route_brings_in_a_rival_policy() {
        // Indicators on the 5×5 staircase with 3 turns: the LP's vertices tie the route with
        // policies of the set. With the planner's tie-broken policy (the route itself, Δ = 0)
        // the loop stalls to the limit; with the optimal rival leaving the route at its
        // weakest cell it finds a reward that prefers the route beyond the tolerance.
        let grid = Grid::unit(5, 5).unwrap();
        let cells = synth::staircase_turns(&grid, 3);
        let (out, g, route) = run_on(
            grid,
            cells.clone(),
            BasisKind::Indicator,
            PaperConfig::default(),
            200,
        );
        assert!(out.iterations < 200, "{}", out.iterations);
        let scale = out.space.table(&out.coeffs).max_abs() / (1.0 - 0.9);
        assert!(margin(&out, &g, &route) > crate::planner::TIE * STRICT_FACTOR * scale);
        let stalled = PaperConfig {
            rival_on_tie: false,
            ..PaperConfig::default()
        };
        let (out, _, _) = run_on(grid, cells, BasisKind::Indicator, stalled, 200);
        assert_eq!(out.iterations, 200);
    }
}
