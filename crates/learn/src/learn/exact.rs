//! The default learner: exact, by cutting planes in coefficient space.
//!
//! **What "exact" means.** A reward makes the demonstration the unique optimal route from its
//! start iff at every route cell `s_t` every other move `a` (to `s'`) is worse:
//! `ψ(s_t, a)·α + γ V*(s') < ψ(s_t, a_t)·α + γ c_{t+1}·α`, where `c_t` are the discounted
//! feature sums of the route's remainder (its value is `c_t·α` once it is optimal) and `V*` is
//! the optimal value. `V*(s') = max_p F(p)·α` over the paths `p` from `s'` (see
//! [`super::features`]), so each condition is a family of linear inequalities in `α`, one per
//! path. Since the conditions are homogeneous in `α`, "some reward makes the route the unique
//! optimum" is the same as "the inequalities hold with margin 1 for some `α`".
//!
//! **Phase 1, realisability.** Start with one path per condition — the quickest way from `s'`
//! back onto the route and along it (the optimal path under the reward one hopes for) — and
//! solve the small LP: margin ≥ 1 on every row, `|α| ≤ 1/REALISABLE`, least `‖α‖₁`. Then plan on
//! the reward found: wherever the optimal path from some `s'` beats the route by more than the
//! LP allowed, add that path and solve again. Each LP is a relaxation of the exact conditions,
//! so an infeasible one *proves* the order cannot reproduce the route (at `|α| ≤ 1`, with a
//! margin of more than [`REALISABLE`]); when planning finds no better path the route is the
//! unique optimum — checked by the planner itself. It ends because there are finitely many
//! policies; in practice after one to three LPs. The single LP over `α` and all values `V`
//! ([`super::value_lp`]) decides the same question; the tests hold the two against each other.
//!
//! **Phase 2, shaping.** Many rewards reproduce the route; the product needs one that also
//! behaves off it. Every off-route cell has a join target ([`super::target`]): a step along a
//! shortest way onto the route, joining as far along as possible. The shaping LP keeps all
//! route rows hard and adds, per off-route cell `s` and move `a` that does not bring it closer,
//! the soft row "the target beats `a` by 1, up to slack `ξ_s ≥ 0`":
//! `[ψ(s,a) − ψ(s,π)]·α + γ F(p)·α − γ M(π(s))·α ≤ −1 + ξ_s`, with `M` the feature sums of the
//! target policy's own paths and `p` a path from `a`'s cell; it minimises `Σ w_s ξ_s + λ‖α‖₁`.
//! `p` starts as the target path; where planning shows a cell going astray (or never reaching
//! the destination) its row gets the actual optimal path — again a cut, now soft — and cells
//! that never arrive weigh more. When `Σ ξ = 0` the target policy is optimal everywhere: the
//! robot joins from anywhere by a shortest way, and the same shape (the route a ridge, falling
//! away from it) makes a detour around a blocked route cell rejoin as early as it can. Shaping
//! never costs the route: its rows stay hard, and the result is verified by planning.
//!
//! The coefficients are stored scaled to `|α| ≤ 1` (a positive scale changes no policy).

use super::features::{Accumulator, PathWalker, SparseVec};
use super::target::JoinTargets;
use super::{LearnError, Progress, Stage, Timer};
use crate::grid::{Grid, Move, NONE};
use crate::lp::{Lp, LpError, LpStatus};
use crate::planner::Planner;
use crate::reward::{RewardSpace, RewardTable};
use crate::route::Route;
use std::ops::ControlFlow;

/// The smallest margin (in reward units, with `|α| ≤ 1`) that counts as reproducing.
pub const REALISABLE: f64 = 1e-6;

/// Largest number of realisability LPs per order (a guard; usually 1–3).
const MAX_ROUNDS: u32 = 40;

/// Shaping LPs per order at most.
const SHAPE_ROUNDS: u32 = 3;

/// Off-route cells up to which all of them get shaping rows from the start; beyond, the cells
/// near the route and a sparse lattice, then the cells that misbehave.
const SHAPE_ALL_BELOW: usize = 400;

/// Weight of `‖α‖₁`: keeps the coefficients from growing without need (their scale is fixed by
/// the margin 1 on the route).
const LAMBDA: f64 = 1e-3;

/// How much more than the LP allowed a route row may lose before it is cut again.
const VIOLATION: f64 = 1e-3;

/// Extra weight on the shaping rows of a cell that never reaches the destination.
const IMPROPER_WEIGHT: f64 = 10.0;

const STAY: u8 = 4;

/// The demonstration, prepared once for all orders.
pub struct Problem<'a> {
    pub grid: &'a Grid,
    pub route: &'a Route,
    pub gamma: f64,
    pub nbr: Vec<[u32; 4]>,
    pub targets: JoinTargets,
    /// The target policy: the route's moves on the route, stay at the destination, the join
    /// target off the route.
    pub tree: Vec<u8>,
    /// Cell index of each route step.
    pub steps: Vec<usize>,
    /// The move taken at each route step (one fewer than steps).
    pub moves: Vec<Move>,
    /// Cell indices ordered so that every cell comes after its target-policy successor.
    order: Vec<usize>,
}

impl<'a> Problem<'a> {
    pub fn new(grid: &'a Grid, route: &'a Route, gamma: f64) -> Problem<'a> {
        let nbr = grid.neighbour_table();
        let targets = JoinTargets::new(grid, route, &nbr);
        let steps: Vec<usize> = route
            .cells()
            .iter()
            .map(|c| grid.index(*c).unwrap_or(0))
            .collect();
        let moves: Vec<Move> = route
            .cells()
            .windows(2)
            .map(|w| w[0].move_to(w[1]).unwrap_or(Move::East))
            .collect();
        let mut tree = targets.target.clone();
        for (t, &s) in steps.iter().enumerate() {
            tree[s] = moves.get(t).map_or(STAY, |m| m.index() as u8);
        }
        let mut order: Vec<usize> = steps.iter().rev().copied().collect();
        let mut off: Vec<usize> = (0..grid.len())
            .filter(|&s| targets.dist[s] > 0 && targets.dist[s] != u32::MAX)
            .collect();
        off.sort_by_key(|&s| targets.dist[s]);
        order.extend(off);
        Problem {
            grid,
            route,
            gamma,
            nbr,
            targets,
            tree,
            steps,
            moves,
            order,
        }
    }

    fn last(&self) -> usize {
        self.steps.len() - 1
    }

    /// `M(s)`: feature sums of the target policy's path from every reachable cell.
    fn tree_features(&self, space: &RewardSpace) -> Vec<SparseVec> {
        let mut m = vec![SparseVec::default(); self.grid.len()];
        let mut acc = Accumulator::new(space.dim());
        let goal = self.steps[self.last()];
        for &s in &self.order {
            if s == goal {
                let f = 1.0 / (1.0 - self.gamma);
                space.for_each_stay(s, |k, v| acc.add(k, v * f));
            } else {
                let a = self.tree[s] as usize;
                let (Some(mv), next) = (Move::from_index(a), self.nbr[s].get(a).copied()) else {
                    continue;
                };
                let Some(next) = next.filter(|n| *n != NONE) else {
                    continue;
                };
                space.for_each_move(s, mv, |k, v| acc.add(k, v));
                let succ = std::mem::take(&mut m[next as usize]);
                acc.add_sparse(&succ, self.gamma);
                m[next as usize] = succ;
            }
            m[s] = acc.take();
        }
        m
    }
}

/// A condition "one move beats another", as a base row; a cut adds `γ F(p)` for a path `p`
/// from `target`.
struct Condition {
    /// The off-route cell it is about (shaping), or `usize::MAX` (route).
    cell: usize,
    target: usize,
    base: SparseVec,
}

/// What one order gave.
#[derive(Clone, Debug)]
pub struct OrderResult {
    /// The order reproduces the route (`coeffs` drive it).
    pub reproduces: bool,
    /// Scaled to `|α| ≤ 1`.
    pub coeffs: Vec<f64>,
    /// The reward is shaped for off-route behaviour.
    pub shaped: bool,
    /// LPs solved at this order.
    pub rounds: u32,
}

/// LP work, summed over a learn.
#[derive(Clone, Copy, Debug, Default)]
pub struct LpWork {
    pub solves: u32,
    pub iterations: u32,
    pub nanos: u128,
}

/// Off-route behaviour of a solution, to pick the best shaping round.
#[derive(Clone, Debug)]
struct Behaviour {
    /// Off-route cells that never reach the destination.
    improper: Vec<usize>,
    /// Off-route cells whose move does not bring them closer to the route, with that move.
    astray: Vec<(usize, Move)>,
}

impl Behaviour {
    fn key(&self) -> (usize, usize) {
        (self.improper.len(), self.astray.len())
    }
}

pub(crate) struct Learner<'p, 'a> {
    pub problem: &'p Problem<'a>,
    pub planner: Planner,
    pub work: LpWork,
    pub timer: Timer,
    walker_dim: usize,
    walker: PathWalker,
}

impl<'p, 'a> Learner<'p, 'a> {
    pub fn new(problem: &'p Problem<'a>, timer: Timer) -> Learner<'p, 'a> {
        let n = problem.grid.len();
        let table = RewardTable::from_cells(&vec![0.0; n]);
        let planner = Planner::new(*problem.grid, table, problem.gamma, problem.route.goal());
        Learner {
            problem,
            planner,
            work: LpWork::default(),
            timer,
            walker_dim: 0,
            walker: PathWalker::new(n, 0),
        }
    }

    /// Learns at one order (one reward space).
    pub fn run(
        &mut self,
        space: &RewardSpace,
        order: Option<u32>,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<OrderResult, LearnError> {
        let p = self.problem;
        let d = space.dim();
        if self.walker_dim != d {
            self.walker = PathWalker::new(p.grid.len(), d);
            self.walker_dim = d;
        }
        let tree = p.tree_features(space);
        let route_conds = route_conditions(p, space, &tree);
        let mut hard: Vec<SparseVec> = route_conds
            .iter()
            .map(|c| with_path(&c.base, &tree[c.target], p.gamma))
            .collect();
        let mut rounds = 0;
        let mut lin = vec![0.0; d];
        if std::env::var("LIN").is_ok() {
            let mut all = Vec::new();
            for s in initial_shape_cells(p) { for c in soft_conditions(p, space, &tree, s, None) { all.push(with_path(&c.base, &tree[c.target], p.gamma)); } }
            for r in &all { for (k, v) in r.terms() { lin[k] += v; } }
            let top = lin.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if top > 0.0 { for v in lin.iter_mut() { *v *= 0.5 * LAMBDA / top; } }
        }

        // Phase 1: realisability.
        let alpha = loop {
            rounds += 1;
            report(progress, Stage::Margin, order, rounds)?;
            let Some(alpha) = self.solve(d, &hard, &[], &[], &lin)? else {
                return Ok(OrderResult {
                    reproduces: false,
                    coeffs: vec![0.0; d],
                    shaped: false,
                    rounds,
                });
            };
            self.planner.set_rewards(space.table(&alpha));
            if self.cut_route(space, &route_conds, &mut hard, &alpha) == 0 {
                break alpha;
            }
            if rounds >= MAX_ROUNDS {
                return Ok(OrderResult {
                    reproduces: false,
                    coeffs: scaled(&alpha),
                    shaped: false,
                    rounds,
                });
            }
        };
        if !self.reproduces() {
            // The LP and the planner disagree only through rounding; do not hand out a
            // reward that does not drive the route.
            return Ok(OrderResult {
                reproduces: false,
                coeffs: scaled(&alpha),
                shaped: false,
                rounds,
            });
        }

        // Phase 2: shaping.
        let mut best = (alpha.clone(), self.behaviour());
        let mut cells = initial_shape_cells(p);
        let mut shaped_cell = vec![false; p.grid.len()];
        let mut soft: Vec<Condition> = Vec::new();
        let mut soft_rows: Vec<(usize, SparseVec)> = Vec::new();
        let mut weight = vec![1.0; p.grid.len()];
        let mut shaped = false;
        for &s in &cells {
            shaped_cell[s] = true;
            for c in soft_conditions(p, space, &tree, s, None) {
                soft_rows.push((s, with_path(&c.base, &tree[c.target], p.gamma)));
                soft.push(c);
            }
        }
        let mut shape_rounds = 0;
        while std::env::var("NOSHAPE").is_err() && shape_rounds < SHAPE_ROUNDS && best.1.key() != (0, 0) && rounds < MAX_ROUNDS {
            shape_rounds += 1;
            rounds += 1;
            report(progress, Stage::Shaping, order, rounds)?;
            let Some(alpha) = self.solve(d, &hard, &soft_rows, &weight, &[])? else {
                break;
            };
            self.planner.set_rewards(space.table(&alpha));
            if self.cut_route(space, &route_conds, &mut hard, &alpha) > 0 {
                // Shaping found a way round a route row: cut it and shape again.
                continue;
            }
            if !self.reproduces() {
                break;
            }
            let behaviour = self.behaviour();
            if std::env::var("DBG").is_ok() { eprintln!("  behaviour {:?} best {:?}", behaviour.key(), best.1.key()); }
            if behaviour.key() < best.1.key() {
                best = (alpha.clone(), behaviour.clone());
                shaped = true;
            } else if shape_rounds > 1 {
                break;
            }
            // Where a cell goes astray, the soft row of that move gets the path it actually
            // takes; cells that never arrive weigh more; unshaped cells join in.
            for &s in &behaviour.improper {
                weight[s] *= IMPROPER_WEIGHT;
            }
            for &(s, m) in &behaviour.astray {
                if !shaped_cell[s] {
                    shaped_cell[s] = true;
                    cells.push(s);
                }
                for c in soft_conditions(p, space, &tree, s, Some(m)) {
                    let f = self.walker.features(
                        space,
                        &p.nbr,
                        self.planner.policy(),
                        c.target,
                        p.gamma,
                    );
                    soft_rows.push((c.cell, with_path(&c.base, &f, p.gamma)));
                    soft.push(c);
                }
            }
        }
        report(progress, Stage::Verifying, order, rounds)?;
        let coeffs = scaled(&best.0);
        self.planner.set_rewards(space.table(&coeffs));
        let reproduces = self.reproduces();
        Ok(OrderResult {
            reproduces,
            coeffs,
            shaped,
            rounds,
        })
    }

    /// The LP: `hard` rows `≤ −1`; `soft` rows `≤ −1 + ξ_cell` with cost `weight[cell]·ξ`;
    /// `|α| ≤ 1/REALISABLE`; minimise the slack plus `λ‖α‖₁`. `None` when infeasible.
    fn solve(
        &mut self,
        d: usize,
        hard: &[SparseVec],
        soft: &[(usize, SparseVec)],
        weight: &[f64],
        lin: &[f64],
    ) -> Result<Option<Vec<f64>>, LearnError> {
        let mut lp = Lp::new();
        lp.vars(d, 0.0);
        for (k, c) in lin.iter().enumerate() {
            lp.set_cost(k, *c);
        }
        let u0 = lp.vars(d, LAMBDA);
        for k in 0..d {
            lp.bound(k, -1.0 / REALISABLE, 1.0 / REALISABLE);
            lp.le([(k, 1.0), (u0 + k, -1.0)], 0.0);
            lp.le([(k, -1.0), (u0 + k, -1.0)], 0.0);
        }
        for row in hard {
            lp.le(row.terms(), -1.0);
        }
        let mut xi_of = std::collections::HashMap::new();
        for (s, row) in soft {
            let xi = *xi_of.entry(*s).or_insert_with(|| {
                let v = lp.var(weight[*s]);
                lp.bound(v, 0.0, f64::INFINITY);
                v
            });
            lp.le(row.terms().chain([(xi, -1.0)]), -1.0);
        }
        let t0 = self.timer.now();
        let sol = lp.solve().map_err(LearnError::Solver)?;
        if std::env::var("DBG").is_ok() { eprintln!("  lp vars {} rows {} soft {} hard {} it {} {:?} {:?}", lp.num_vars(), lp.num_rows(), soft.len(), hard.len(), sol.iterations, sol.status, self.timer.now().saturating_sub(t0)); }
        self.work.solves += 1;
        self.work.iterations += sol.iterations;
        self.work.nanos += self.timer.now().saturating_sub(t0).as_nanos();
        match sol.status {
            LpStatus::Optimal => Ok(Some(sol.x[..d].to_vec())),
            LpStatus::Infeasible => Ok(None),
            LpStatus::Unbounded => Err(LearnError::Solver(LpError::Solver(
                "the learning program is unbounded".into(),
            ))),
        }
    }

    /// Adds a cut for every route condition the planner shows violated under `alpha` (the
    /// optimal path from the alternative beats the route by more than the LP allowed);
    /// returns how many.
    fn cut_route(
        &mut self,
        space: &RewardSpace,
        conds: &[Condition],
        hard: &mut Vec<SparseVec>,
        alpha: &[f64],
    ) -> usize {
        let p = self.problem;
        let mut added = 0;
        for c in conds {
            let lhs = c.base.dot(alpha) + p.gamma * self.planner.values()[c.target];
            if lhs > -1.0 + VIOLATION {
                let f = self.walker.features(
                    space,
                    &p.nbr,
                    self.planner.policy(),
                    c.target,
                    p.gamma,
                );
                hard.push(with_path(&c.base, &f, p.gamma));
                added += 1;
            }
        }
        added
    }

    /// Whether the planner's current solution drives the route with a strict margin.
    fn reproduces(&mut self) -> bool {
        let p = self.problem;
        let ok = match self.planner.route_from(p.route.start()) {
            Some(plan) => plan.reached_goal && plan.path == p.route.cells(),
            None => false,
        };
        ok && super::quality::route_margin(&self.planner, p.route) > 0.0
    }

    /// Off-route behaviour of the planner's current solution.
    fn behaviour(&mut self) -> Behaviour {
        let p = self.problem;
        let mut reach = Vec::new();
        self.planner.reaches_goal(&mut reach);
        let pol = self.planner.policy();
        let mut b = Behaviour {
            improper: Vec::new(),
            astray: Vec::new(),
        };
        for s in 0..p.grid.len() {
            let d = p.targets.dist[s];
            if d == 0 || d == u32::MAX {
                continue;
            }
            if !reach[s] {
                b.improper.push(s);
            }
            if let Some(m) = Move::from_index(pol[s] as usize) {
                let t = p.nbr[s][m.index()];
                if t == NONE || p.targets.dist[t as usize] >= d {
                    b.astray.push((s, m));
                }
            }
        }
        b
    }
}

/// Scales to `max |α| = 1`.
fn scaled(alpha: &[f64]) -> Vec<f64> {
    let top = alpha.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    if top > 0.0 {
        alpha.iter().map(|a| a / top).collect()
    } else {
        alpha.to_vec()
    }
}

fn report(
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    stage: Stage,
    order: Option<u32>,
    iteration: u32,
) -> Result<(), LearnError> {
    match progress(&Progress {
        stage,
        order,
        iteration,
    }) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(LearnError::Cancelled),
    }
}

/// `base + γ·f` (both sorted by index).
fn with_path(base: &SparseVec, f: &SparseVec, gamma: f64) -> SparseVec {
    let mut out = SparseVec::default();
    let (mut i, mut j) = (0, 0);
    while i < base.idx.len() || j < f.idx.len() {
        let bi = base.idx.get(i).copied().unwrap_or(u32::MAX);
        let fj = f.idx.get(j).copied().unwrap_or(u32::MAX);
        let (k, v) = if bi < fj {
            i += 1;
            (bi, base.val[i - 1])
        } else if fj < bi {
            j += 1;
            (fj, gamma * f.val[j - 1])
        } else {
            i += 1;
            j += 1;
            (bi, base.val[i - 1] + gamma * f.val[j - 1])
        };
        if v.abs() > 1e-14 {
            out.idx.push(k);
            out.val.push(v);
        }
    }
    out
}

/// The route conditions: at each route step, every other possible move.
fn route_conditions(p: &Problem, space: &RewardSpace, tree: &[SparseVec]) -> Vec<Condition> {
    let mut out = Vec::new();
    let mut acc = Accumulator::new(space.dim());
    for t in 0..p.last() {
        let s = p.steps[t];
        let a_t = p.moves[t];
        for m in Move::ALL {
            let target = p.nbr[s][m.index()];
            if m == a_t || target == NONE {
                continue;
            }
            // [ψ(s_t, a) − ψ(s_t, a_t)] − γ c_{t+1}
            space.for_each_move(s, m, |k, v| acc.add(k, v));
            space.for_each_move(s, a_t, |k, v| acc.add(k, -v));
            acc.add_sparse(&tree[p.steps[t + 1]], -p.gamma);
            out.push(Condition {
                cell: usize::MAX,
                target: target as usize,
                base: acc.take(),
            });
        }
    }
    out
}

/// The shaping conditions of off-route cell `s`: its target beats each move that does not
/// bring it closer (`only`: just that move).
fn soft_conditions(
    p: &Problem,
    space: &RewardSpace,
    tree: &[SparseVec],
    s: usize,
    only: Option<Move>,
) -> Vec<Condition> {
    let mut out = Vec::new();
    let pi = p.tree[s] as usize;
    let Some(pim) = Move::from_index(pi) else {
        return out;
    };
    let next = p.nbr[s][pi];
    if next == NONE {
        return out;
    }
    let mut acc = Accumulator::new(space.dim());
    for m in Move::ALL {
        let t = p.nbr[s][m.index()];
        if m == pim || t == NONE || p.targets.dist[t as usize] < p.targets.dist[s] {
            continue;
        }
        if only.is_some_and(|o| o != m) {
            continue;
        }
        // [ψ(s,a) − ψ(s,π)] − γ M(π(s))
        space.for_each_move(s, m, |k, v| acc.add(k, v));
        space.for_each_move(s, pim, |k, v| acc.add(k, -v));
        acc.add_sparse(&tree[next as usize], -p.gamma);
        out.push(Condition {
            cell: s,
            target: t as usize,
            base: acc.take(),
        });
    }
    out
}

fn initial_shape_cells(p: &Problem) -> Vec<usize> {
    let off = p.order.len() - p.steps.len();
    p.order
        .iter()
        .copied()
        .filter(|&s| p.targets.dist[s] > 0)
        .filter(|&s| {
            if off <= SHAPE_ALL_BELOW {
                return true;
            }
            let c = p.grid.cell(s).unwrap_or(crate::grid::Cell::new(0, 0));
            p.targets.dist[s] <= 2 || (c.col % 4 == 0 && c.row % 4 == 0)
        })
        .collect()
}
