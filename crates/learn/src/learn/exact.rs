//! The default learner: exact, by cutting planes.
//!
//! **What "exact" means.** A reward makes the demonstration the unique optimal route from its
//! start iff at every route cell `s_t` every other move `a` (to `s'`) is worse:
//! `R(s_t, a) + γ V*(s') < R(s_t, a_t) + γ V(s_{t+1})`, where `V(s_{t+1})` is the value of the
//! rest of the route and `V*` the optimal value. `V*(s') = max_p F(p)·α` over the paths `p`
//! from `s'` (see [`super::features`]), so each condition is a family of linear inequalities in
//! the coefficients `α`, one per path. They are homogeneous in `α`: "some reward makes the
//! route the unique optimum" is the same as "they hold with margin 1 for some `α`".
//!
//! **Phase 1, realisability.** With a Legendre basis a squared-hinge fit of the route rows at
//! margin 1 ([`super::hinge`]) comes first, cut by planning as below: when the planner shows
//! its reward to make the route the unique optimum, that reward is the proof, and no LP is
//! solved. Only when the fits give up does the LP decide, and only the LP can prove that an
//! order cannot. The LP: start with one path per condition — the quickest way from `s'`
//! back onto the route and along it (the optimal path under the reward one hopes for) — and
//! maximise the margin `t` of all rows over `|α| ≤ 1` (always feasible: `α = 0` gives `t = 0`).
//! Then plan on the reward found: wherever the optimal path from some `s'` beats the route by
//! more than the LP allowed, add that path and solve again. Each LP is a relaxation of the
//! exact conditions, so `t* ≤ REALISABLE` *proves* the order cannot reproduce the route; when
//! planning finds no better path, `t*` is the exact largest margin and the route the unique
//! optimum — checked by the planner itself. It ends because there are finitely many policies;
//! in practice after one to three LPs. Paths found at one order are kept for the next (bases of
//! higher order contain those of lower order). The single LP over `α` and all values
//! ([`super::value_lp`]) decides the same question; the tests hold the two against each other.
//!
//! **Phase 2, shaping.** Many rewards reproduce the route; the product needs one that also
//! behaves off it. Every off-route cell has a join target ([`super::target`]): a step along a
//! shortest way onto the route, joining as far along as possible. The shaping LP keeps all
//! route rows hard and adds, per off-route cell `s` and move `a` that does not bring it closer,
//! the soft row "the target beats `a` by 1, up to slack `ξ_s ≥ 0`", minimising
//! `Σ w_s ξ_s + λ‖α‖₁`. The path from `a`'s cell starts as its target path; where planning
//! shows a cell going astray its row also gets the path actually taken (a cut, now soft), and
//! cells that never reach the destination weigh more. When `Σ ξ = 0` the target policy is
//! optimal everywhere: the robot joins from anywhere by a shortest way, and the same shape (the
//! route a ridge, falling away from it) makes a detour round a blocked route cell rejoin as
//! early as it can. The route rows stay hard and the result is verified by planning.
//!
//! **How the programs are written.** With a Legendre basis (at most `DENSE_MAX`
//! coefficients) every row is written over `α` alone: the value of a target path is its dense
//! discounted feature sum `F·α`, computed once per solve along the tree (`tree_features`).
//! The interior-point factorisation then has one small dense block, the coefficients. With
//! the indicator basis (one coefficient per cell) that block would be the whole grid, so there
//! the value of a target path is an LP variable `v_s` tied to its successor,
//! `v_s = R(s, π(s)) + γ v_{π(s)}` (the target policy is a tree into the destination): a row
//! valued by target paths has three entries, and `R(s, ·) = ψ(s, ·)·α` appears once per cell.
//!
//! The coefficients are stored scaled to `|α| ≤ 1` (a positive scale changes no policy).

use super::blocked::{Scenario, Scenarios, Spare};
use super::features::{Accumulator, Path, PathWalker, SparseVec, path_features};
use super::helper::Helper;
use super::target::JoinTargets;
use super::{LearnError, Progress, Stage, Timer};
use crate::basis::BasisKind;
use crate::grid::{Grid, Move, NONE};
use crate::lp::{Lp, LpError, LpStatus};
use crate::planner::Planner;
use crate::reward::{RewardKind, RewardSpace, RewardTable};
use crate::route::Route;
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::Arc;

/// The smallest margin (in reward units, with `|α| ≤ 1`) that counts as reproducing.
pub const REALISABLE: f64 = 1e-6;

/// The relative size of [`LearnOptions::perturb`](super::LearnOptions::perturb)'s changes:
/// about what a solver's tolerance leaves.
pub const PERTURBATION: f64 = 1e-7;

/// Largest number of LPs per order (a guard; usually 1–4).
const MAX_ROUNDS: u32 = 40;

/// Shaping LPs per order at most.
const SHAPE_ROUNDS: u32 = 5;

/// Shaping LPs per order at most, counting those that only add route cuts.
const MAX_SHAPE_SOLVES: u32 = 7;

/// The same for shaping by fits: a fit costs microseconds, and since it only pays for route
/// rows it misses, it needs more rounds of route cuts than the LP.
const MAX_SHAPE_FITS: u32 = 16;

/// Off-route cells up to which all of them get shaping rows from the start; beyond, the cells
/// near the route and a sparse lattice, then the cells that misbehave.
const SHAPE_ALL_BELOW: usize = 400;

/// Weight of `‖α‖₁`: keeps the coefficients from growing without need (their scale is fixed by
/// the margin 1 on the route).
const LAMBDA: f64 = 1e-3;

/// The fraction of its margin a route row may lose to rounding before it is cut again.
const VIOLATION: f64 = 1e-3;

/// Shaping's box on `α`, in units of `1/t*` (the margin solution scaled to margin 1 fits ten
/// times over). A box much larger than needed leaves the interior-point method badly
/// conditioned.
const SHAPE_BOX: f64 = 10.0;

/// Weight of a scenario's detour slack against a cell's shaping slack.
const DETOUR_WEIGHT: f64 = 25.0;

/// Weight of a route row in the shaping fit: large against the shaping rows' (1 to a few
/// hundred), so a route row gives up little of its margin of 1; the planner checks the rest.
const HARD_WEIGHT: f64 = 1e4;

/// The part of its margin of 1 a route row must keep in a fit before it is cut again.
const FIT_KEEP: f64 = 0.5;

/// Realisability fits per order at most before the margin LP decides (cut rounds; the routes
/// of `examples/learn_set.rs` need one to three).
const REALISE_FITS: u32 = 6;

/// `λ` of a realisability fit: every route row has weight 1 and margin 1, so `λ` only keeps
/// the normal equations definite.
const REALISE_LAMBDA: f64 = 1e-9;

/// The shaping round from which the hopeless rule may give an order up. Measured on the
/// routes of `examples/learn_set.rs` unperturbed and with `NOISE=1..8`: from the second round,
/// the 30×30 L route lost order 4 in four runs of nine, the unperturbed one among them (to
/// order 5, up to 35 times slower); from the third, in none.
const HOPELESS_FROM: u32 = 3;

/// `λ` of the fit's `λ‖α‖²`: keeps the normal equations definite without pulling the
/// coefficients (of order `1/t*`) in.
const FIT_LAMBDA: f64 = 1e-6;

/// Route cells, beyond those the best way round keeps, that a plan round a blocked straight
/// step may lose and still count as going round well (round a corner: none).
pub(crate) const DETOUR_SLACK: usize = 3;

/// Scenarios checked at most (blocked steps; beyond, corners and evenly spaced steps).
const MAX_SCENARIOS: usize = 24;

/// Worst join excess (extra moves over a shortest way onto the route) beyond which an order
/// is given up (from shaping round `HOPELESS_FROM` on) when a higher one may still be tried:
/// three times what counts as joining quickly.
const HOPELESS_EXCESS: u32 = 3 * super::quality::JOIN_SLACK;

/// Worst join excess of the LP's realisability reward beyond which the lowest order that
/// reproduces is not shaped when a higher one may still be tried: twice the hopeless excess.
/// Shaping roughly halves it where measured (the L routes of `examples/learn_set.rs` at order
/// 2: 15 → 9, 35 → 19, 55 → 29 at 10×10, 20×20, 30×30), so such an order would end hopeless
/// anyway; every other route of the set starts at 5 or less. A fit's realisability reward
/// starts about where shaping takes the LP's (the 10×10 L route: 9), so for it the limit is
/// the hopeless excess itself.
const UNSHAPED_EXCESS: u32 = 2 * HOPELESS_EXCESS;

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
    goal: usize,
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
        let goal = steps[steps.len() - 1];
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
            goal,
        }
    }

    /// Whether the target policy's path from `s` runs through cell `via`.
    fn tree_passes(&self, s: usize, via: usize) -> bool {
        let mut u = s;
        for _ in 0..self.grid.len() {
            if u == via {
                return true;
            }
            match self.succ(u) {
                Some(t) if u != self.goal => u = t,
                _ => return false,
            }
        }
        false
    }

    fn succ(&self, s: usize) -> Option<usize> {
        let a = self.tree[s] as usize;
        let t = *self.nbr[s].get(a)?;
        (t != NONE).then_some(t as usize)
    }

    /// Values of the target policy under a reward, per cell index (0 where undefined).
    fn tree_values(&self, table: &RewardTable) -> Vec<f64> {
        let mut v = vec![0.0; self.grid.len()];
        for &s in &self.order {
            v[s] = match self.succ(s) {
                _ if s == self.goal => table.stay[s] / (1.0 - self.gamma),
                Some(t) => table.moves[4 * s + self.tree[s] as usize] + self.gamma * v[t],
                None => 0.0,
            };
        }
        v
    }
}

/// "At cell `s`, move `best` (to `via`) beats move `alt` (to `target`) by 1":
/// `R(s, alt) − R(s, best) + γ·X − γ·v(via) ≤ −1`, with `X` the value of a path from `target`:
/// its target path `v(target)`, or a stored path's `F(p)·α`.
#[derive(Clone, Copy, Debug)]
struct Condition {
    s: usize,
    best: Move,
    via: usize,
    alt: Move,
    target: usize,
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
    /// The chosen reward behaves well (`Behaviour::good`): every cell arrives and joins quickly, every
    /// blocked step checked is gone round keeping (nearly) the most of the route.
    pub detours_keep_route: bool,
    /// LPs solved at this order.
    pub rounds: u32,
}

/// LP work, summed over a learn.
#[derive(Clone, Copy, Debug, Default)]
pub struct LpWork {
    pub solves: u32,
    /// Shaping fits ([`super::hinge`]) in place of LPs.
    pub fits: u32,
    pub iterations: u32,
    pub nanos: u128,
}

impl LpWork {
    pub fn add(&mut self, other: &LpWork) {
        self.solves += other.solves;
        self.fits += other.fits;
        self.iterations += other.iterations;
        self.nanos += other.nanos;
    }
}

/// Off-route behaviour of a solution, to pick the best shaping round.
#[derive(Clone, Debug)]
struct Behaviour {
    /// Off-route cells that never reach the destination.
    improper: Vec<usize>,
    /// Off-route cells whose move does not bring them closer to the route, with that move.
    astray: Vec<(usize, Move)>,
    /// Off-route cells that join the route more than `JOIN_SLACK` moves later than a shortest
    /// way would (or never): what [`Quality::behaves`](super::quality::Quality::behaves)
    /// forbids, so it ranks right after cells that never arrive.
    slow: usize,
    /// The largest number of extra moves, over a shortest way, before joining the route.
    excess_max: u32,
    /// Scenarios whose blocked plan leaves the virtual route: `(scenario, position, move,
    /// the path the blocked policy drives from the cell that move leads to)`, and how many
    /// of those never reach the destination.
    deviations: Vec<(usize, usize, Move, Option<Path>)>,
    stuck: usize,
    /// Scenarios whose plan loses more than it may.
    detours_poor: usize,
}

impl Behaviour {
    fn key(&self) -> (usize, usize, usize, usize) {
        (
            self.improper.len(),
            self.slow,
            self.stuck,
            self.astray.len() + self.deviations.len(),
        )
    }

    fn ideal(&self) -> bool {
        self.key() == (0, 0, 0, 0)
    }

    /// Every cell arrives and joins quickly, and every blocked step is gone round losing at
    /// most `DETOUR_SLACK` route cells more than the best way round (none round a corner);
    /// some off-route moves may still not be the shortest way.
    fn good(&self) -> bool {
        self.improper.is_empty() && self.slow == 0 && self.stuck == 0 && self.detours_poor == 0
    }
}

/// Which program to build.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    /// Maximise the margin `t` of the route rows, `|α| ≤ 1`. Always feasible (`α = 0, t = 0`),
    /// bounded by the box: the solver never has to prove infeasibility, and the route is
    /// realisable iff `t* > REALISABLE`.
    Margin,
    /// Route rows at margin 1 (feasible once a margin program found `t* > 0`: scale its `α`
    /// by `1/t*`), soft rows with slack, least slack plus `λ‖α‖₁` over `|α| ≤ limit`.
    Shape(f64),
}

/// What a solve gave.
enum Solved {
    Point {
        alpha: Vec<f64>,
        margin: f64,
    },
    /// The solver gave up (shaping only).
    Failed,
}

/// A row of a program: a condition and the path its alternative is valued by (`None`: the
/// target path), soft for an off-route cell.
struct Row {
    cond: Condition,
    path: Option<SparseVec>,
    kind: RowKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RowKind {
    /// A route condition.
    Hard,
    /// A shaping condition of an off-route cell (slack per cell).
    Soft,
    /// A detour condition of scenario `scn`, the "best" move leading to position `pos` of its
    /// virtual route (slack per scenario).
    Detour { scn: usize, pos: usize },
    /// Scenario `scn` at position `pos`: going back to position `pos − 1` (valued by the
    /// virtual route from there, so the step back and forth) loses to going on.
    DetourBack { scn: usize, pos: usize },
}

pub(crate) struct Learner<'p, 'a> {
    pub problem: &'p Problem<'a>,
    pub planner: Planner,
    pub work: LpWork,
    pub timer: Timer,
    walker: PathWalker,
    /// Paths found to beat the route, per route condition, kept across orders.
    route_paths: Vec<Vec<Path>>,
    /// The same for shaping conditions, by `(cell, move)`.
    soft_paths: HashMap<(usize, Move), Vec<Path>>,
    /// The largest margin of the last order that reproduced (at `|α| ≤ 1`).
    last_margin: f64,
    /// Blocked-step scenarios checked for detours.
    scenarios: Arc<Scenarios>,
    /// The helper thread, if this learn holds it: half of each round's scenarios run there,
    /// on the spare planner. Claimed at the first round that plans scenarios (a learn that
    /// never shapes never starts it), unless `helper_wanted` is off.
    helper: Option<Helper>,
    helper_wanted: bool,
    spare: Option<Box<Spare>>,
    /// Paths found to beat a virtual route: `(scenario, position of the cell, move, path)`.
    detour_paths: Vec<(usize, usize, Move, Path)>,
    /// Each scenario's blocked policy from the last round that planned it, where the next
    /// round's re-plan starts ([`Planner::replan_hinted`]).
    scenario_hints: Vec<Vec<u8>>,
    /// The last order's chosen coefficients at margin 1, with that basis's degrees: where the
    /// next (containing) order starts shaping.
    carry: Option<Carry>,
    /// [`tree_features`] of the space being learned, keyed by its degrees and dimension.
    tree_cache: std::cell::RefCell<TreeCache>,
    /// The dense rows (`g`, `d` entries each) of the order being learned, in the order of
    /// its row list: rows are only ever appended within an order, and a row's `g` depends
    /// only on the row and the space, so each shaping round writes out only the new ones.
    /// Kept as the fits take them (column by column, see [`super::hinge::Rows`]), each
    /// fit setting the weights afresh.
    row_cache: std::cell::RefCell<super::hinge::Rows>,
    /// The fits' working buffers, kept across fits and orders.
    fit_scratch: super::hinge::Scratch,
    /// See [`Learner::perturb`].
    jitter: Option<crate::rng::SplitMix64>,
}

/// What the rows of a space are summed from, computed once per space: the target paths'
/// features ([`tree_features`]) and, as rows first need them, each scenario's virtual route's
/// ([`scenario_features`]).
#[derive(Default)]
struct TreeCache {
    /// The space's Legendre degrees and dimension.
    key: ((usize, usize), usize),
    tree: Vec<f64>,
    scenarios: Vec<Option<Vec<f64>>>,
}

/// Coefficients of a Legendre reward space, to embed into a larger one.
#[derive(Clone, Debug)]
struct Carry {
    degrees: (usize, usize),
    alpha: Vec<f64>,
}

impl Carry {
    /// The same reward in `space` (whose basis contains this one's): coefficient
    /// `i·dy + j` of `P_i(x)P_j(y)`, per block of a directional reward. `None` if it does not
    /// fit.
    fn embed(&self, space: &RewardSpace) -> Option<Vec<f64>> {
        let (dx, dy) = space.basis().degrees();
        let (ox, oy) = self.degrees;
        if ox > dx || oy > dy || ox * oy == 0 || !self.alpha.len().is_multiple_of(ox * oy) {
            return None;
        }
        let blocks = self.alpha.len() / (ox * oy);
        if blocks * dx * dy != space.dim() {
            return None;
        }
        let mut out = vec![0.0; space.dim()];
        for b in 0..blocks {
            for i in 0..ox {
                for j in 0..oy {
                    out[b * dx * dy + i * dy + j] = self.alpha[b * ox * oy + i * oy + j];
                }
            }
        }
        Some(out)
    }
}

impl<'p, 'a> Learner<'p, 'a> {
    pub fn new(problem: &'p Problem<'a>, timer: Timer, perturb: Option<u64>) -> Learner<'p, 'a> {
        let n = problem.grid.len();
        let table = RewardTable::from_cells(&vec![0.0; n]);
        let planner = Planner::new(*problem.grid, table, problem.gamma, problem.route.goal());
        let scenarios = Arc::new(Scenarios::new(
            scenarios(problem),
            *problem.grid,
            problem.route.clone(),
            problem.steps.clone(),
            problem.nbr.clone(),
        ));
        Learner {
            problem,
            planner,
            work: LpWork::default(),
            timer,
            walker: PathWalker::new(n),
            route_paths: Vec::new(),
            soft_paths: HashMap::new(),
            last_margin: REALISABLE,
            scenario_hints: vec![Vec::new(); scenarios.len()],
            scenarios,
            helper: None,
            helper_wanted: true,
            spare: None,
            detour_paths: Vec::new(),
            carry: None,
            tree_cache: Default::default(),
            row_cache: Default::default(),
            fit_scratch: Default::default(),
            jitter: perturb.map(crate::rng::SplitMix64::new),
        }
    }

    /// Learns at one order (one reward space). `known` says a basis contained in this one
    /// already reproduced the route, so realisability needs no proof; `more` that a larger
    /// basis will be tried if this one's reward does not behave.
    pub fn run(
        &mut self,
        space: &RewardSpace,
        order: Option<u32>,
        known: bool,
        more: bool,
        fit: bool,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<OrderResult, LearnError> {
        let p = self.problem;
        let d = space.dim();
        *self.row_cache.borrow_mut() = super::hinge::Rows::new(d);
        let mut acc = Accumulator::new(d);
        let conds = route_conditions(p);
        if self.route_paths.len() != conds.len() {
            self.route_paths = vec![Vec::new(); conds.len()];
        }
        let mut rows: Vec<Row> = Vec::new();
        for (c, paths) in conds.iter().zip(&self.route_paths) {
            rows.push(Row {
                cond: *c,
                path: None,
                kind: RowKind::Hard,
            });
            for path in paths {
                rows.push(Row {
                    cond: *c,
                    path: Some(path_features(space, &p.nbr, path, p.gamma, &mut acc)),
                    kind: RowKind::Hard,
                });
            }
        }
        let mut rounds = 0;
        let fail = |rounds, coeffs: Vec<f64>| OrderResult {
            reproduces: false,
            coeffs,
            shaped: false,
            detours_keep_route: false,
            rounds,
        };

        // Phase 1: realisability (skipped when a contained basis already reproduced).
        let mut best: Option<(Vec<f64>, Behaviour)> = None;
        let by_fit = if !known && fit && dense_suits(space) {
            self.realise_by_fit(
                space,
                &conds,
                &mut rows,
                &mut acc,
                &mut rounds,
                order,
                progress,
            )?
        } else {
            None
        };
        // How late the realisability reward may join and still be shaped when a higher order
        // may be tried (see `UNSHAPED_EXCESS`).
        let unshaped_excess = if by_fit.is_some() {
            HOPELESS_EXCESS
        } else {
            UNSHAPED_EXCESS
        };
        let far_too_late = |b: &Behaviour| b.improper.is_empty() && b.excess_max > unshaped_excess;
        if let Some((alpha, margin)) = by_fit {
            // The blocked-step scenarios only matter if this order is shaped.
            let mut b = self.behaviour_unblocked();
            if !(more && far_too_late(&b)) {
                self.behaviour_blocked(&mut b);
            }
            best = Some((alpha, b));
            self.last_margin = margin;
        } else if !known {
            loop {
                rounds += 1;
                report(progress, Stage::Margin, order, rounds)?;
                let Solved::Point { alpha, margin } =
                    self.solve(space, &rows, &[], Mode::Margin)?
                else {
                    return Ok(fail(rounds, vec![0.0; d]));
                };
                if margin <= REALISABLE {
                    // The relaxation already allows no margin: no reward of this basis makes
                    // the route the unique optimum.
                    return Ok(fail(rounds, scaled(&alpha)));
                }
                let table = space.table(&alpha);
                let tree_v = p.tree_values(&table);
                self.planner.set_rewards(table);
                if self.cut_route(space, &conds, &tree_v, margin, &mut rows, &mut acc) == 0 {
                    if !self.reproduces() {
                        // LP and planner disagree only through rounding: do not hand out a
                        // reward that does not drive the route.
                        return Ok(fail(rounds, scaled(&alpha)));
                    }
                    // The blocked-step scenarios only matter if this order is shaped.
                    let mut b = self.behaviour_unblocked();
                    if !(more && far_too_late(&b)) {
                        self.behaviour_blocked(&mut b);
                    }
                    best = Some((alpha, b));
                    self.last_margin = margin;
                    break;
                }
                if rounds >= MAX_ROUNDS {
                    return Ok(fail(rounds, scaled(&alpha)));
                }
            }
        }

        // Phase 2: shaping. The box leaves room for the margin solution scaled to margin 1
        // and more; a tight box keeps the program well conditioned.
        let limit = SHAPE_BOX / self.last_margin.max(REALISABLE);
        let mut weight = vec![1.0; p.grid.len()];
        for s in initial_shape_cells(p) {
            for c in soft_conditions(p, s, None) {
                rows.push(Row {
                    cond: c,
                    path: None,
                    kind: RowKind::Soft,
                });
                for path in self.soft_paths.get(&(s, c.alt)).into_iter().flatten() {
                    rows.push(Row {
                        cond: c,
                        path: Some(path_features(space, &p.nbr, path, p.gamma, &mut acc)),
                        kind: RowKind::Soft,
                    });
                }
            }
        }
        for scn in 0..self.scenarios.len() {
            rows.extend(self.scenario_rows(scn));
        }
        let pooled: Vec<(usize, usize, Move, Path)> = self.detour_paths.clone();
        for (scn, pos, m, path) in &pooled {
            let row = self.detour_row(space, *scn, *pos, *m, path, &mut acc);
            rows.extend(row);
        }
        // Where shaping starts: the margin solution at margin 1, or (a contained basis
        // already reproduced) the reward that order chose — in this basis too, and close to
        // what shaping here ends at, so the fit needs few steps.
        let mut start: Vec<f64> = match (&best, known.then_some(self.carry.as_ref()).flatten()) {
            (Some((alpha, _)), _) => alpha.iter().map(|a| a / self.last_margin).collect(),
            (None, Some(carry)) => carry.embed(space).unwrap_or_else(|| vec![0.0; d]),
            (None, None) => vec![0.0; d],
        };
        // Whether `best.0` is at margin 1 (shaped) or at `|α| ≤ 1` (the margin solution).
        let mut best_at_margin_one = false;
        let mut shaped = false;
        let fit = fit && dense_suits(space);
        let mut shape_rounds = 0;
        let mut stale = 0;
        let mut shape_solves = 0;
        let max_solves = if fit {
            MAX_SHAPE_FITS
        } else {
            MAX_SHAPE_SOLVES
        };
        // The lowest order whose realisability reward joins far too late is left as it is
        // when a higher order may be tried (see `UNSHAPED_EXCESS`): the next order starts
        // from that reward, with the paths found so far.
        let unshaped = more && !known && best.as_ref().is_some_and(|b| far_too_late(&b.1));
        while !unshaped
            && shape_rounds < SHAPE_ROUNDS
            && shape_solves < max_solves
            && rounds < MAX_ROUNDS
            && best.as_ref().is_none_or(|b| !b.1.ideal())
        {
            rounds += 1;
            shape_solves += 1;
            report(progress, Stage::Shaping, order, rounds)?;
            let Solved::Point { alpha, .. } =
                self.shape(space, &rows, &weight, limit, &start, fit)?
            else {
                break;
            };
            start.clone_from(&alpha);
            let table = space.table(&alpha);
            let tree_v = p.tree_values(&table);
            self.planner.set_rewards(table);
            // A fit pays for a route row's miss rather than forbidding it: a row counts as
            // holding while it keeps a good part of its margin (the route is checked by
            // planning below either way).
            let keep = if fit { FIT_KEEP } else { 1.0 };
            let cuts = self.cut_route(space, &conds, &tree_v, keep, &mut rows, &mut acc);
            if cuts > 0 {
                // Shaping found a way round a route row: cut it and shape again.
                continue;
            }
            if !self.reproduces() {
                break;
            }

            shape_rounds += 1;
            let mut behaviour = self.behaviour_unblocked();
            // The blocked-step scenarios (most of a round's planning) are only needed while
            // the order may still be kept: not when this round gives it up anyway (see the
            // hopeless rule below) whatever they show.
            let may_give_up = more && shape_rounds >= HOPELESS_FROM;
            if !(may_give_up && gives_up(&behaviour, best.as_ref().map(|b| &b.1))) {
                self.behaviour_blocked(&mut behaviour);
            }
            let improved = best.as_ref().is_none_or(|b| behaviour.key() < b.1.key());
            if improved {
                best = Some((alpha, behaviour.clone()));
                best_at_margin_one = true;
                shaped = true;
                stale = 0;
            } else {
                stale += 1;
            }
            if behaviour.ideal() || stale >= 2 {
                break;
            }
            // A basis whose best reward so far has every cell arriving but some joining far
            // later than a shortest way does not get there by further rounds (they refine
            // detours and single cells, not the reward's shape): leave it to the next order.
            if may_give_up
                && best
                    .as_ref()
                    .is_some_and(|b| b.1.improper.is_empty() && b.1.excess_max > HOPELESS_EXCESS)
            {
                break;
            }
            // Where a cell goes astray, its soft row for that move also gets the path the cell
            // actually takes; cells that never arrive weigh more.
            for &s in &behaviour.improper {
                weight[s] *= IMPROPER_WEIGHT;
            }
            for &(s, m) in &behaviour.astray {
                let Some(c) = soft_conditions(p, s, Some(m)).next() else {
                    continue;
                };
                let path = self.walker.walk(&p.nbr, self.planner.policy(), c.target);
                let f = path_features(space, &p.nbr, &path, p.gamma, &mut acc);
                let pool = self.soft_paths.entry((s, m)).or_default();
                if !pool.contains(&path) {
                    pool.push(path);
                }
                if !rows
                    .iter()
                    .any(|r| r.kind == RowKind::Soft && r.cond.s == s)
                {
                    // A cell outside the initial set (large grids): its target row too.
                    rows.push(Row {
                        cond: c,
                        path: None,
                        kind: RowKind::Soft,
                    });
                }
                rows.push(Row {
                    cond: c,
                    path: Some(f),
                    kind: RowKind::Soft,
                });
            }
            // Where a blocked plan leaves its virtual route, the move it takes must lose to
            // the virtual route, valued by the path it actually drives round the block.
            for (scn, pos, m, path) in behaviour.deviations {
                let Some(path) = path else {
                    continue;
                };
                let row = self.detour_row(space, scn, pos, m, &path, &mut acc);
                self.detour_paths.push((scn, pos, m, path));
                rows.extend(row);
            }
        }
        report(progress, Stage::Verifying, order, rounds)?;
        let Some((alpha, behaviour)) = best else {
            return Ok(fail(rounds, vec![0.0; d]));
        };
        if space.basis().kind() == BasisKind::Legendre {
            let at_one = if best_at_margin_one {
                alpha.clone()
            } else {
                alpha.iter().map(|a| a / self.last_margin).collect()
            };
            self.carry = Some(Carry {
                degrees: space.basis().degrees(),
                alpha: at_one,
            });
        }
        let coeffs = scaled(&alpha);
        self.planner.set_rewards(space.table(&coeffs));
        let reproduces = self.reproduces();
        Ok(OrderResult {
            reproduces,
            coeffs,
            shaped,
            detours_keep_route: behaviour.good(),
            rounds,
        })
    }

    /// Phase 1 by fits: squared-hinge fits of the route rows at margin 1, each cut by
    /// planning as the margin LP is. `Some((α scaled to |α| ≤ 1, its exact margin))` when the
    /// planner shows the fit's reward to make the route the unique optimum (the planner then
    /// holds it); `None` when the fits give up — a route row they cannot hold, a cut that
    /// finds no new path, or `REALISE_FITS` rounds — and the LP must decide. The rows cut here
    /// stay: they are conditions of the route either way.
    #[allow(clippy::too_many_arguments)]
    fn realise_by_fit(
        &mut self,
        space: &RewardSpace,
        conds: &[Condition],
        rows: &mut Vec<Row>,
        acc: &mut Accumulator,
        rounds: &mut u32,
        order: Option<u32>,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<Option<(Vec<f64>, f64)>, LearnError> {
        let p = self.problem;
        let mut start = vec![0.0; space.dim()];
        for _ in 0..REALISE_FITS {
            *rounds += 1;
            report(progress, Stage::Margin, order, *rounds)?;
            let mut fit_rows = super::hinge::Rows::with_capacity(space.dim(), rows.len());
            self.dense_rows(space, rows, Mode::Margin, &mut |_, g| fit_rows.push(g, 1.0));
            let t0 = self.timer.now();
            let fit =
                super::hinge::fit_with(&fit_rows, &start, REALISE_LAMBDA, &mut self.fit_scratch);
            self.work.fits += 1;
            self.work.nanos += self.timer.now().saturating_sub(t0).as_nanos();
            let Some(mut fit) = fit else { return Ok(None) };
            self.work.iterations += fit.steps as u32;
            self.perturb(&mut fit.alpha);
            if fit_rows.worst(&fit.alpha) > FIT_KEEP {
                // A route row the fit cannot hold: most likely no reward can (the LP decides).
                return Ok(None);
            }
            let table = space.table(&fit.alpha);
            let tree_v = p.tree_values(&table);
            self.planner.set_rewards(table);
            let known_paths: usize = self.route_paths.iter().map(Vec::len).sum();
            if self.cut_route(space, conds, &tree_v, FIT_KEEP, rows, acc) == 0 {
                let top = fit.alpha.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
                if top == 0.0 || !self.reproduces() {
                    return Ok(None);
                }
                let margin = super::quality::route_margin(&self.planner, p.route) / top;
                return Ok((margin > REALISABLE).then(|| (scaled(&fit.alpha), margin)));
            }
            if self.route_paths.iter().map(Vec::len).sum::<usize>() == known_paths {
                // Only paths the rows already hold beat the route: more fits cannot help.
                return Ok(None);
            }
            start = fit.alpha;
        }
        Ok(None)
    }

    /// Gives the helper thread back (to other learns), and plans every scenario here from
    /// now on.
    pub fn release_helper(&mut self) {
        self.helper_wanted = false;
        self.helper = None;
        self.spare = None;
    }

    /// Multiplies every coefficient by `1 + 1e-7·u`, `u` uniform in `[−1, 1]`, when
    /// [`LearnOptions::perturb`](super::LearnOptions::perturb) asks for it (robustness studies).
    fn perturb(&mut self, alpha: &mut [f64]) {
        if let Some(rng) = self.jitter.as_mut() {
            for a in alpha.iter_mut() {
                *a *= 1.0 + PERTURBATION * (2.0 * rng.unit() - 1.0);
            }
        }
    }

    /// A shaping solution: with a Legendre basis the squared-hinge fit of every row
    /// ([`super::hinge`]) from `start`, with the indicator basis (or if the fit fails) the
    /// shaping LP.
    fn shape(
        &mut self,
        space: &RewardSpace,
        rows: &[Row],
        weight: &[f64],
        limit: f64,
        start: &[f64],
        fit: bool,
    ) -> Result<Solved, LearnError> {
        if fit && dense_suits(space) {
            // The LP pays one slack per cell (per scenario), the largest of its rows'; the fit
            // pays every row, so a cell's (scenario's) weight is shared among its rows.
            let mut per_cell = vec![0_u32; weight.len()];
            let mut per_scn = vec![0_u32; self.scenarios.len()];
            for row in rows {
                match row.kind {
                    RowKind::Hard => {}
                    RowKind::Soft => per_cell[row.cond.s] += 1,
                    RowKind::Detour { scn, .. } | RowKind::DetourBack { scn, .. } => {
                        per_scn[scn] += 1
                    }
                }
            }
            self.cache_rows(space, rows);
            let mut fit_rows = self.row_cache.borrow_mut();
            for (w, row) in fit_rows.weights_mut().iter_mut().zip(rows) {
                *w = match row.kind {
                    RowKind::Hard => HARD_WEIGHT,
                    RowKind::Soft => weight[row.cond.s] / f64::from(per_cell[row.cond.s]),
                    RowKind::Detour { scn, .. } | RowKind::DetourBack { scn, .. } => {
                        DETOUR_WEIGHT / f64::from(per_scn[scn])
                    }
                };
            }
            let t0 = self.timer.now();
            // `λ` in the units of the margin-1 coefficients (of order `1/t*`).
            let lambda = FIT_LAMBDA * self.last_margin * self.last_margin;
            let fit = super::hinge::fit_with(&fit_rows, start, lambda, &mut self.fit_scratch);
            drop(fit_rows);
            self.work.fits += 1;
            self.work.nanos += self.timer.now().saturating_sub(t0).as_nanos();
            if let Some(mut fit) = fit {
                self.work.iterations += fit.steps as u32;
                self.perturb(&mut fit.alpha);
                return Ok(Solved::Point {
                    alpha: fit.alpha,
                    margin: 1.0,
                });
            }
        }
        self.solve(space, rows, weight, Mode::Shape(limit))
    }

    /// The LP: hard rows `≤ −1`; soft rows `≤ −1 + ξ_s` with cost `weight[s]·ξ_s`;
    /// `|α| ≤ 1/REALISABLE`; minimise the slack plus `λ‖α‖₁`. `None` when infeasible.
    fn solve(
        &mut self,
        space: &RewardSpace,
        rows: &[Row],
        weight: &[f64],
        mode: Mode,
    ) -> Result<Solved, LearnError> {
        if dense_suits(space) {
            return self.solve_dense(space, rows, weight, mode);
        }
        let p = self.problem;
        let mut b = Builder::new(p, space, mode);
        let mut xi_of: HashMap<usize, usize> = HashMap::new();
        let mut terms: Vec<(usize, f64)> = Vec::new();
        let mut xi_scn: HashMap<usize, usize> = HashMap::new();
        for row in rows {
            if row.kind != RowKind::Hard && mode == Mode::Margin {
                continue;
            }
            let c = &row.cond;
            terms.clear();
            if space.kind() == RewardKind::Directional {
                b.reward_terms(c.s, Some(c.alt), 1.0, &mut terms);
                b.reward_terms(c.s, Some(c.best), -1.0, &mut terms);
            }
            match (&row.path, row.kind) {
                (_, RowKind::DetourBack { scn, pos }) => {
                    let v = b.scenario_value(&self.scenarios, scn, pos - 1);
                    terms.push((v, p.gamma));
                }
                (None, _) => {
                    let v = b.value(c.target);
                    terms.push((v, p.gamma));
                }
                (Some(f), _) => terms.extend(f.terms().map(|(k, v)| (k, p.gamma * v))),
            }
            let via = match row.kind {
                RowKind::Detour { scn, pos } => b.scenario_value(&self.scenarios, scn, pos),
                RowKind::DetourBack { scn, pos } => b.scenario_value(&self.scenarios, scn, pos + 1),
                _ => b.value(c.via),
            };
            terms.push((via, -p.gamma));
            let xi = match row.kind {
                RowKind::Hard => None,
                RowKind::Soft => Some(*xi_of.entry(c.s).or_insert_with(|| {
                    let v = b.lp.var(weight[c.s]);
                    b.lp.bound(v, 0.0, f64::INFINITY);
                    v
                })),
                RowKind::Detour { scn, .. } | RowKind::DetourBack { scn, .. } => {
                    Some(*xi_scn.entry(scn).or_insert_with(|| {
                        let v = b.lp.var(DETOUR_WEIGHT);
                        b.lp.bound(v, 0.0, f64::INFINITY);
                        v
                    }))
                }
            };
            if let Some(xi) = xi {
                terms.push((xi, -1.0));
            }
            match b.margin {
                Some(t) => {
                    terms.push((t, 1.0));
                    b.lp.le(terms.iter().copied(), 0.0);
                }
                None => b.lp.le(terms.iter().copied(), -1.0),
            }
        }
        let margin_var = b.margin;
        self.finish(b.lp, space.dim(), margin_var, mode)
    }

    /// The same program with every row written out over the coefficients alone: the values
    /// of target paths and virtual routes are dense feature sums `F·α`, computed once per
    /// solve. For a basis of a few dozen functions this is far cheaper for the interior-point
    /// method than value variables: its factorisation has one small dense block (the
    /// coefficients) instead of fill spreading through value chains across the grid.
    fn solve_dense(
        &mut self,
        space: &RewardSpace,
        rows: &[Row],
        weight: &[f64],
        mode: Mode,
    ) -> Result<Solved, LearnError> {
        let d = space.dim();
        let (mut lp, margin_var) = base_program(self.problem, d, mode);
        let mut terms: Vec<(usize, f64)> = Vec::with_capacity(d + 2);
        let mut xi_of: HashMap<usize, usize> = HashMap::new();
        let mut xi_scn: HashMap<usize, usize> = HashMap::new();
        self.dense_rows(space, rows, mode, &mut |row, g| {
            terms.clear();
            terms.extend(
                g.iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(k, v)| (k, *v)),
            );
            let xi = match row.kind {
                RowKind::Hard => None,
                RowKind::Soft => Some(*xi_of.entry(row.cond.s).or_insert_with(|| {
                    let v = lp.var(weight[row.cond.s]);
                    lp.bound(v, 0.0, f64::INFINITY);
                    v
                })),
                RowKind::Detour { scn, .. } | RowKind::DetourBack { scn, .. } => {
                    Some(*xi_scn.entry(scn).or_insert_with(|| {
                        let v = lp.var(DETOUR_WEIGHT);
                        lp.bound(v, 0.0, f64::INFINITY);
                        v
                    }))
                }
            };
            if let Some(xi) = xi {
                terms.push((xi, -1.0));
            }
            match margin_var {
                Some(t) => {
                    terms.push((t, 1.0));
                    lp.le(terms.iter().copied(), 0.0);
                }
                None => lp.le(terms.iter().copied(), -1.0),
            }
        });
        self.finish(lp, d, margin_var, mode)
    }

    /// Every row of a program (only the hard ones for the margin program) written out over
    /// the coefficients alone, `g·α ≤ −1`: the values of target paths and virtual routes are
    /// dense feature sums `F·α`, computed once per call. Shaping programs take every row, in
    /// list order: the cached ones are handed out as they are (the margin program skips
    /// rows, and is solved once per cut round).
    fn dense_rows(
        &self,
        space: &RewardSpace,
        rows: &[Row],
        mode: Mode,
        out: &mut dyn FnMut(&Row, &[f64]),
    ) {
        let margin = mode == Mode::Margin;
        if !margin {
            let cache = self.row_cache.borrow();
            let mut g = vec![0.0; space.dim()];
            for (r, row) in rows.iter().enumerate().take(cache.len()) {
                cache.row_into(r, &mut g);
                out(row, &g);
            }
        }
        self.write_rows(space, rows, margin, out);
    }

    /// Makes the row cache hold every row of the shaping program `rows`.
    fn cache_rows(&self, space: &RewardSpace, rows: &[Row]) {
        self.write_rows(space, rows, false, &mut |_, _| {});
    }

    /// Writes out the rows of `rows` not in the row cache (every hard one for the margin
    /// program, which is not cached), handing each to `out`.
    fn write_rows(
        &self,
        space: &RewardSpace,
        rows: &[Row],
        margin: bool,
        out: &mut dyn FnMut(&Row, &[f64]),
    ) {
        let p = self.problem;
        let d = space.dim();
        // The target paths' and virtual routes' features depend only on the space: computed
        // once per order.
        let mut cache = self.tree_cache.borrow_mut();
        let key = (space.basis().degrees(), space.dim());
        if cache.key != key || cache.tree.is_empty() {
            *cache = TreeCache {
                key,
                tree: tree_features(p, space),
                scenarios: vec![None; self.scenarios.len()],
            };
        }
        let TreeCache {
            tree,
            scenarios: scn,
            ..
        } = &mut *cache;
        let tree: &[f64] = tree;
        let mut rows_cache = self.row_cache.borrow_mut();
        if rows_cache.dim() != d {
            *rows_cache = super::hinge::Rows::new(d);
        }
        let cached = if margin {
            0
        } else {
            rows_cache.reserve(rows.len());
            rows_cache.len().min(rows.len())
        };
        let mut g = vec![0.0; d];
        let gamma = p.gamma;
        for row in &rows[cached..] {
            if row.kind != RowKind::Hard && margin {
                continue;
            }
            let c = &row.cond;
            g.iter_mut().for_each(|x| *x = 0.0);
            if space.kind() == RewardKind::Directional {
                space.for_each_move(c.s, c.alt, |k, v| g[k] += v);
                space.for_each_move(c.s, c.best, |k, v| g[k] -= v);
            }
            match (&row.path, row.kind) {
                (_, RowKind::DetourBack { scn: i, pos }) => {
                    let f = scenario_features(p, space, &self.scenarios, scn, tree, i, pos - 1);
                    axpy(&mut g, gamma, f);
                }
                (None, _) => axpy(&mut g, gamma, &tree[c.target * d..(c.target + 1) * d]),
                (Some(f), _) => f.terms().for_each(|(k, v)| g[k] += gamma * v),
            }
            let via = match row.kind {
                RowKind::Detour { scn: i, pos } => {
                    scenario_features(p, space, &self.scenarios, scn, tree, i, pos)
                }
                RowKind::DetourBack { scn: i, pos } => {
                    scenario_features(p, space, &self.scenarios, scn, tree, i, pos + 1)
                }
                _ => &tree[c.via * d..(c.via + 1) * d],
            };
            axpy(&mut g, -gamma, via);
            out(row, &g);
            if !margin {
                // The weight is set by each fit.
                rows_cache.push(&g, 0.0);
            }
        }
    }

    /// Solves a built program and reads the coefficients (and the margin) off it.
    fn finish(
        &mut self,
        lp: Lp,
        d: usize,
        margin_var: Option<usize>,
        mode: Mode,
    ) -> Result<Solved, LearnError> {
        let t0 = self.timer.now();
        let sol = lp.solve();
        self.work.solves += 1;
        self.work.nanos += self.timer.now().saturating_sub(t0).as_nanos();
        let sol = match sol {
            Ok(sol) => sol,
            // Shaping is an improvement on a reward already found: a solver that gives up
            // there costs only the improvement.
            Err(_) if matches!(mode, Mode::Shape(_)) => return Ok(Solved::Failed),
            Err(e) => return Err(LearnError::Solver(e)),
        };
        self.work.iterations += sol.iterations;
        match sol.status {
            LpStatus::Optimal => {
                let mut alpha = sol.x[..d].to_vec();
                self.perturb(&mut alpha);
                Ok(Solved::Point {
                    alpha,
                    margin: margin_var.map_or(1.0, |t| sol.x[t]),
                })
            }
            // Neither program can be infeasible or unbounded (see `Mode`); if the solver says
            // so anyway, treat it as a failed solve.
            LpStatus::Infeasible | LpStatus::Unbounded if matches!(mode, Mode::Shape(_)) => {
                Ok(Solved::Failed)
            }
            other => Err(LearnError::Solver(LpError::Solver(format!(
                "the margin program ended {other:?}"
            )))),
        }
    }

    /// Adds a row for every route condition the planner shows violated (the optimal path
    /// from the alternative beats the route by more than the LP allowed), and keeps its path;
    /// returns how many.
    fn cut_route(
        &mut self,
        space: &RewardSpace,
        conds: &[Condition],
        tree_v: &[f64],
        margin: f64,
        rows: &mut Vec<Row>,
        acc: &mut Accumulator,
    ) -> usize {
        let p = self.problem;
        let table = self.planner.rewards();
        let values = self.planner.values();
        let mut violated = Vec::new();
        for (i, c) in conds.iter().enumerate() {
            let lhs = table.moves[4 * c.s + c.alt.index()] - table.moves[4 * c.s + c.best.index()]
                + p.gamma * values[c.target]
                - p.gamma * tree_v[c.via];
            if lhs > -margin * (1.0 - VIOLATION) {
                violated.push(i);
            }
        }
        for &i in &violated {
            let c = conds[i];
            let path = self.walker.walk(&p.nbr, self.planner.policy(), c.target);
            rows.push(Row {
                cond: c,
                path: Some(path_features(space, &p.nbr, &path, p.gamma, acc)),
                kind: RowKind::Hard,
            });
            if !self.route_paths[i].contains(&path) {
                self.route_paths[i].push(path);
            }
        }
        violated.len()
    }

    /// The rows that keep scenario `scn`'s robot going round the block: at the cells from just
    /// before it leaves the route to where it rejoins, going on beats stepping back (and
    /// forth) and beats the other moves, those valued by their target paths where these do
    /// not run into the blocked cell.
    fn scenario_rows(&self, scn: usize) -> Vec<Row> {
        let p = self.problem;
        let sc = &self.scenarios[scn];
        let mut out = Vec::new();
        let leave = sc.rejoin.saturating_sub(1 + sc.detour_len);
        for pos in leave.saturating_sub(1).max(1)..sc.rejoin {
            let (x, next, back) = (sc.cells[pos], sc.cells[pos + 1], sc.cells[pos - 1]);
            let (Some(cx), Some(cn)) = (p.grid.cell(x), p.grid.cell(next)) else {
                continue;
            };
            let Some(best) = cx.move_to(cn) else { continue };
            for m in Move::ALL {
                let t = p.nbr[x][m.index()];
                if m == best || t == NONE || t as usize == sc.blocked {
                    continue;
                }
                let t = t as usize;
                let cond = Condition {
                    s: x,
                    best,
                    via: next,
                    alt: m,
                    target: t,
                };
                if t == back {
                    out.push(Row {
                        cond,
                        path: None,
                        kind: RowKind::DetourBack { scn, pos },
                    });
                } else if !p.tree_passes(t, sc.blocked) {
                    out.push(Row {
                        cond,
                        path: None,
                        kind: RowKind::Detour { scn, pos: pos + 1 },
                    });
                }
            }
        }
        out
    }

    /// The soft row "at position `pos` of scenario `scn`, the virtual route beats move `m`
    /// followed by `path`".
    fn detour_row(
        &self,
        space: &RewardSpace,
        scn: usize,
        pos: usize,
        m: Move,
        path: &Path,
        acc: &mut Accumulator,
    ) -> Option<Row> {
        let p = self.problem;
        let sc = &self.scenarios[scn];
        if pos + 1 >= sc.cells.len() {
            return None;
        }
        let (x, next) = (sc.cells[pos], sc.cells[pos + 1]);
        let best = p.grid.cell(x)?.move_to(p.grid.cell(next)?)?;
        let target = p.nbr[x][m.index()];
        if target == NONE || m == best {
            return None;
        }
        Some(Row {
            cond: Condition {
                s: x,
                best,
                via: next,
                alt: m,
                target: target as usize,
            },
            path: Some(path_features(space, &p.nbr, path, p.gamma, acc)),
            kind: RowKind::Detour { scn, pos: pos + 1 },
        })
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

    /// Off-route behaviour of the planner's current solution, nothing blocked.
    fn behaviour_unblocked(&mut self) -> Behaviour {
        let p = self.problem;
        let mut reach = Vec::new();
        self.planner.reaches_goal(&mut reach);
        let pol = self.planner.policy();
        let joins = super::quality::join_steps(pol, &p.nbr, p.route);
        let mut b = Behaviour {
            improper: Vec::new(),
            astray: Vec::new(),
            slow: 0,
            excess_max: 0,
            deviations: Vec::new(),
            stuck: 0,
            detours_poor: 0,
        };
        for s in 0..p.grid.len() {
            let d = p.targets.dist[s];
            if d == 0 || d == u32::MAX {
                continue;
            }
            if !reach[s] {
                b.improper.push(s);
            }
            if joins[s].is_none_or(|k| k > d + super::quality::JOIN_SLACK) {
                b.slow += 1;
            }
            if let Some(k) = joins[s] {
                b.excess_max = b.excess_max.max(k.saturating_sub(d));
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

    /// Adds the blocked-step scenarios to `b`: blocks each step in turn and sees where the
    /// plan leaves the virtual route.
    fn behaviour_blocked(&mut self, b: &mut Behaviour) {
        if self.helper.is_none() && self.helper_wanted {
            // (Held by another learn: this one tries again next round.)
            self.helper = Helper::claim();
        }
        let outcomes = self.scenarios.plan_all(
            &mut self.planner,
            &mut self.walker,
            &mut self.scenario_hints,
            self.helper.as_ref().map(|h| (h, &mut self.spare)),
        );
        for (i, o) in outcomes.into_iter().enumerate() {
            let Some(o) = o else { continue };
            if o.poor {
                b.detours_poor += 1;
            }
            if let Some((pos, m, path)) = o.deviation {
                b.deviations.push((i, pos, m, path));
            }
            if !o.reached {
                b.stuck += 1;
            }
        }
        let _ = self.planner.replan(self.problem.route.start(), &[]);
    }
}

/// Whether a shaping round whose unblocked behaviour is `now` ends its order by the hopeless
/// rule whatever its blocked-step scenarios show (`best`: the best round before it). Rounds
/// are ranked by key, and the scenarios come in only after the number of cells that never
/// arrive and that join slowly: the rule holds when `now` becomes the best on those alone,
/// or when the best stays one it already holds for.
fn gives_up(now: &Behaviour, best: Option<&Behaviour>) -> bool {
    let hopeless = |b: &Behaviour| b.improper.is_empty() && b.excess_max > HOPELESS_EXCESS;
    let head = |b: &Behaviour| (b.improper.len(), b.slow);
    hopeless(now)
        && best.is_none_or(|b| head(now) < head(b) || (hopeless(b) && head(now) != head(b)))
}

/// Builds one program, creating value and reward variables as rows need them.
struct Builder<'b, 'a> {
    lp: Lp,
    /// The margin variable (margin program).
    margin: Option<usize>,
    p: &'b Problem<'a>,
    space: &'b RewardSpace,
    /// Value variable per cell index (`usize::MAX`: none yet).
    value: Vec<usize>,
    /// Virtual-route values per `(scenario, position)`.
    scn_value: HashMap<(usize, usize), usize>,
    /// Factored Legendre rewards `U_{block,i,row}`.
    u: HashMap<(usize, usize, usize), usize>,
    chain: Vec<usize>,
}

/// Largest number of coefficients written out densely in every row (see
/// [`Learner::solve_dense`]); beyond, value variables keep the program sparse.
const DENSE_MAX: usize = 400;

fn dense_suits(space: &RewardSpace) -> bool {
    space.basis().kind() == BasisKind::Legendre && space.dim() <= DENSE_MAX
}

fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// The coefficients (and the margin or `‖α‖₁` variables) of a program, without its rows.
fn base_program(p: &Problem, d: usize, mode: Mode) -> (Lp, Option<usize>) {
    let mut lp = Lp::new();
    lp.vars(d, 0.0);
    let margin = match mode {
        Mode::Margin => {
            for k in 0..d {
                lp.bound(k, -1.0, 1.0);
            }
            let t = lp.var(-1.0);
            // Bounded anyway by the box; the cap only keeps a route without any alternative
            // move (a corridor) from making the program unbounded.
            lp.le([(t, 1.0)], 1.0 / (1.0 - p.gamma));
            Some(t)
        }
        Mode::Shape(limit) => {
            let a0 = lp.vars(d, LAMBDA);
            for k in 0..d {
                lp.bound(k, -limit, limit);
                lp.le([(k, 1.0), (a0 + k, -1.0)], 0.0);
                lp.le([(k, -1.0), (a0 + k, -1.0)], 0.0);
            }
            None
        }
    };
    (lp, margin)
}

/// Per cell index, `d` entries: the discounted feature sum of the target path from it
/// (zero where the cell has none), so its value is `F·α`.
fn tree_features(p: &Problem, space: &RewardSpace) -> Vec<f64> {
    let d = space.dim();
    let mut f = vec![0.0; p.grid.len() * d];
    for &s in &p.order {
        let (head, rest) = f.split_at_mut(s * d);
        let fs = &mut rest[..d];
        if s == p.goal {
            let w = 1.0 / (1.0 - p.gamma);
            space.for_each_stay(s, |k, v| fs[k] += w * v);
            continue;
        }
        let (Some(t), Some(m)) = (p.succ(s), Move::from_index(p.tree[s] as usize)) else {
            continue;
        };
        space.for_each_move(s, m, |k, v| fs[k] += v);
        // `order` puts every cell after its successor, which is therefore final; it is a
        // different cell (a move changes the cell), before or after `s` in memory.
        let ft = if t < s {
            &head[t * d..(t + 1) * d]
        } else {
            let off = (t - s) * d;
            let (fs, tail) = rest.split_at_mut(off);
            axpy(&mut fs[..d], p.gamma, &tail[..d]);
            continue;
        };
        axpy(fs, p.gamma, ft);
    }
    f
}

/// The feature sum of scenario `i`'s virtual route from position `pos` (the target path of
/// the cell from the rejoin on), computed for the whole scenario on first use.
fn scenario_features<'f>(
    p: &Problem,
    space: &RewardSpace,
    scenarios: &[Scenario],
    cache: &'f mut [Option<Vec<f64>>],
    tree: &'f [f64],
    i: usize,
    pos: usize,
) -> &'f [f64] {
    let d = space.dim();
    let sc = &scenarios[i];
    if pos >= sc.rejoin {
        let c = sc.cells[pos.min(sc.cells.len() - 1)];
        return &tree[c * d..(c + 1) * d];
    }
    let f = cache[i].get_or_insert_with(|| {
        let mut f = vec![0.0; sc.rejoin * d];
        let r = sc.cells[sc.rejoin];
        let mut next: Vec<f64> = tree[r * d..(r + 1) * d].to_vec();
        for q in (0..sc.rejoin).rev() {
            let (x, y) = (sc.cells[q], sc.cells[q + 1]);
            let fq = &mut f[q * d..(q + 1) * d];
            if let Some(m) = p
                .grid
                .cell(x)
                .zip(p.grid.cell(y))
                .and_then(|(a, b)| a.move_to(b))
            {
                space.for_each_move(x, m, |k, v| fq[k] += v);
            }
            axpy(fq, p.gamma, &next);
            next.copy_from_slice(fq);
        }
        f
    });
    &f[pos * d..(pos + 1) * d]
}

impl<'b, 'a> Builder<'b, 'a> {
    fn new(p: &'b Problem<'a>, space: &'b RewardSpace, mode: Mode) -> Builder<'b, 'a> {
        let d = space.dim();
        let (lp, margin) = base_program(p, d, mode);
        Builder {
            lp,
            margin,
            p,
            space,
            value: vec![usize::MAX; p.grid.len()],
            scn_value: HashMap::new(),
            u: HashMap::new(),
            chain: Vec::new(),
        }
    }

    /// The variable `v_s` of the target path's value from cell `s`, with the rows that tie it
    /// to its successors (created on first use).
    fn value(&mut self, s: usize) -> usize {
        if self.value[s] != usize::MAX {
            return self.value[s];
        }
        // Follow the tree to a cell that has a variable (or the destination), then create
        // the chain backwards.
        self.chain.clear();
        let mut u = s;
        loop {
            self.chain.push(u);
            if u == self.p.goal {
                break;
            }
            match self.p.succ(u) {
                Some(t) if self.value[t] == usize::MAX => u = t,
                _ => break,
            }
        }
        let mut terms = Vec::new();
        let chain = std::mem::take(&mut self.chain);
        for &c in chain.iter().rev() {
            let v = self.lp.var(0.0);
            self.value[c] = v;
            terms.clear();
            terms.push((v, 1.0));
            if c == self.p.goal {
                self.reward_terms(c, None, -1.0 / (1.0 - self.p.gamma), &mut terms);
            } else if let Some(t) = self.p.succ(c) {
                let m = Move::from_index(self.p.tree[c] as usize);
                self.reward_terms(c, m, -1.0, &mut terms);
                terms.push((self.value[t], -self.p.gamma));
            }
            self.lp.eq(terms.iter().copied(), 0.0);
        }
        self.chain = chain;
        self.value[s]
    }

    /// The value of scenario `scn`'s virtual route from position `pos`: chain variables
    /// `V(pos) = R(x_pos, move) + γ V(pos + 1)` up to the rejoin, where it is the route's
    /// own value.
    fn scenario_value(&mut self, scenarios: &[Scenario], scn: usize, pos: usize) -> usize {
        let sc = &scenarios[scn];
        if pos >= sc.rejoin {
            return self.value(sc.cells[pos.min(sc.cells.len() - 1)]);
        }
        if let Some(&v) = self.scn_value.get(&(scn, pos)) {
            return v;
        }
        // Create from the rejoin backwards to `pos`.
        let mut next = self.value(sc.cells[sc.rejoin]);
        let mut terms = Vec::new();
        for q in (pos..sc.rejoin).rev() {
            if let Some(&v) = self.scn_value.get(&(scn, q)) {
                next = v;
                continue;
            }
            let (x, y) = (sc.cells[q], sc.cells[q + 1]);
            let m = self
                .p
                .grid
                .cell(x)
                .zip(self.p.grid.cell(y))
                .and_then(|(a, b)| a.move_to(b));
            let v = self.lp.var(0.0);
            terms.clear();
            terms.push((v, 1.0));
            self.reward_terms(x, m, -1.0, &mut terms);
            terms.push((next, -self.p.gamma));
            self.lp.eq(terms.iter().copied(), 0.0);
            self.scn_value.insert((scn, q), v);
            next = v;
        }
        next
    }

    /// Appends `w·R(s, a)` (`a = None`: staying) as terms.
    fn reward_terms(&mut self, s: usize, a: Option<Move>, w: f64, out: &mut Vec<(usize, f64)>) {
        let basis = self.space.basis();
        let d0 = basis.dim();
        let blocks: [Option<usize>; 2] = match (self.space.kind(), a) {
            (RewardKind::Directional, Some(m)) => [Some(0), Some(1 + m.index())],
            _ => [Some(0), None],
        };
        let (dx, dy) = basis.degrees();
        let nx = basis.nx() as usize;
        for b in blocks.into_iter().flatten() {
            match basis.kind() {
                BasisKind::Indicator => out.push((b * d0 + s, w)),
                // Few rows of the degree in y: the dense form is as small as the factored one.
                BasisKind::Legendre if dy <= 2 || dx <= 2 => {
                    basis.for_each(s, |k, v| out.push((b * d0 + k, w * v)))
                }
                BasisKind::Legendre => {
                    // Σ_i P_i(x̃)·U_{b,i,row}: dx terms instead of dx·dy.
                    let (col, row) = (s % nx, s / nx);
                    for i in 0..dx {
                        let pi = basis.px(col)[i];
                        let u = self.u_var(b, i, row);
                        out.push((u, w * pi));
                    }
                }
            }
        }
    }

    /// `U_{b,i,row} = Σ_j α_{b·d0 + i·dy + j}·P_j(ỹ_row)`, created on first use.
    fn u_var(&mut self, b: usize, i: usize, row: usize) -> usize {
        if let Some(&v) = self.u.get(&(b, i, row)) {
            return v;
        }
        let basis = self.space.basis();
        let (d0, dy) = (basis.dim(), basis.degrees().1);
        let v = self.lp.var(0.0);
        let py = basis.py(row).to_vec();
        self.lp.eq(
            std::iter::once((v, 1.0)).chain(
                py.iter()
                    .enumerate()
                    .map(|(j, pj)| (b * d0 + i * dy + j, -pj)),
            ),
            0.0,
        );
        self.u.insert((b, i, row), v);
        v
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

/// The route conditions: at each route step, every other possible move.
fn route_conditions(p: &Problem) -> Vec<Condition> {
    let mut out = Vec::new();
    for t in 0..p.steps.len() - 1 {
        let s = p.steps[t];
        for m in Move::ALL {
            let target = p.nbr[s][m.index()];
            if m != p.moves[t] && target != NONE {
                out.push(Condition {
                    s,
                    best: p.moves[t],
                    via: p.steps[t + 1],
                    alt: m,
                    target: target as usize,
                });
            }
        }
    }
    out
}

/// The shaping conditions of off-route cell `s`: its target beats each move that does not
/// bring it closer (`only`: just that move). An iterator, not a list: it is asked for every
/// off-route cell in every order, and a list each time was a fifth of a learn's allocations.
fn soft_conditions<'p>(
    p: &'p Problem<'_>,
    s: usize,
    only: Option<Move>,
) -> impl Iterator<Item = Condition> + 'p {
    let tree = Move::from_index(p.tree[s] as usize).zip(p.succ(s));
    Move::ALL.into_iter().filter_map(move |m| {
        let (best, via) = tree?;
        let t = p.nbr[s][m.index()];
        if m == best
            || t == NONE
            || p.targets.dist[t as usize] < p.targets.dist[s]
            || only.is_some_and(|o| o != m)
        {
            return None;
        }
        Some(Condition {
            s,
            best,
            via,
            alt: m,
            target: t as usize,
        })
    })
}

/// The blocked-step scenarios: every step strictly between start and destination that can be
/// gone round (on long routes the corners and evenly spaced steps, at most `MAX_SCENARIOS`).
fn scenarios(p: &Problem) -> Vec<Scenario> {
    let last = p.steps.len() - 1;
    let mut ks: Vec<usize> = (1..last).collect();
    if ks.len() > MAX_SCENARIOS {
        let corners: Vec<usize> = (1..last)
            .filter(|&k| p.moves[k - 1] != p.moves[k])
            .collect();
        let stride = ks.len().div_ceil(MAX_SCENARIOS / 2);
        ks = corners
            .into_iter()
            .take(MAX_SCENARIOS / 2)
            .chain((1..last).step_by(stride))
            .collect();
        ks.sort_unstable();
        ks.dedup();
    }
    let mut out = Vec::new();
    for k in ks {
        let Some(d) = super::detour::detour_path(p.grid, p.route, k) else {
            continue;
        };
        let mut cells: Vec<usize> = p.steps[..=d.leave].to_vec();
        cells.extend(d.cells.iter().filter_map(|c| p.grid.index(*c)));
        let rejoin = cells.len();
        cells.push(p.steps[d.rejoin]);
        out.push(Scenario {
            blocked: p.steps[k],
            cells,
            rejoin,
            detour_len: d.cells.len(),
            keeps: (d.leave + 1) + (p.steps.len() - d.rejoin),
            // Round a corner the way round is the one cell across it: nothing else need go.
            may_lose: if p.moves[k - 1] != p.moves[k] {
                0
            } else {
                DETOUR_SLACK
            },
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
            p.targets.dist[s] <= 2 || (c.col.is_multiple_of(4) && c.row.is_multiple_of(4))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::grid::Grid;
    use crate::learn::{LearnOptions, learn};
    use crate::rng::SplitMix64;
    use crate::route::Route;
    use crate::synth;
    use std::ops::ControlFlow;

    /// Routes of the behaviour property test's generator on which intermediate versions of
    /// the shaping loop kept a reward that joins the route slowly (it preferred fewer astray
    /// moves to joining within `JOIN_SLACK`, or gave up an order too early).
    #[test]
    fn routes_that_once_joined_slowly_behave() {
        for seed in [
            15_105_173_091_006_044_992_u64,
            1_456_069_854_528_987_324,
            16_033_484_981_478_022_694,
        ] {
            let mut rng = SplitMix64::new(seed);
            let g = Grid::unit(5 + rng.below(4) as u32, 5 + rng.below(4) as u32).unwrap();
            let cells = synth::random_route(&g, 4 + rng.below(16) as usize, &mut rng);
            let route = Route::new(&g, cells).unwrap();
            let l = learn(&g, &route, &LearnOptions::default(), &mut |_| {
                ControlFlow::Continue(())
            })
            .unwrap();
            let q = &l.summary.quality;
            assert!(q.behaves(), "seed {seed}: {q:?}, route {:?}", route.cells());
        }
    }

    /// A reward of a lower order embedded into a higher one is the same reward, cell by cell
    /// and move by move (position and directional), on a grid that is not square.
    #[test]
    fn a_lower_order_reward_embeds_into_a_higher_one_unchanged() {
        use super::Carry;
        use crate::basis::Basis;
        use crate::reward::{RewardKind, RewardSpace};
        let g = Grid::unit(7, 4).unwrap();
        let mut rng = SplitMix64::new(3);
        for kind in [RewardKind::Position, RewardKind::Directional] {
            for (low, high) in [(2, 3), (3, 6), (2, 5)] {
                let small = RewardSpace::new(Basis::legendre(&g, low), kind);
                let large = RewardSpace::new(Basis::legendre(&g, high), kind);
                let alpha: Vec<f64> = (0..small.dim()).map(|_| rng.unit() - 0.5).collect();
                let carry = Carry {
                    degrees: small.basis().degrees(),
                    alpha: alpha.clone(),
                };
                let embedded = carry.embed(&large).unwrap();
                let (a, b) = (small.table(&alpha), large.table(&embedded));
                for (x, y) in a
                    .moves
                    .iter()
                    .zip(&b.moves)
                    .chain(a.stay.iter().zip(&b.stay))
                {
                    assert!((x - y).abs() < 1e-12, "{kind:?} {low}->{high}: {x} vs {y}");
                }
                // Not into a smaller basis.
                let back = Carry {
                    degrees: large.basis().degrees(),
                    alpha: embedded,
                };
                assert!(back.embed(&small).is_none());
            }
        }
    }

    /// A shaping round hands out the rows cached by earlier rounds of the same order and
    /// writes out only the new ones: the same rows, entry for entry, as writing all of them
    /// afresh (position and directional rewards; target, detour and step-back rows).
    #[test]
    fn cached_dense_rows_equal_rows_written_afresh() {
        use super::{Learner, Mode, Problem, Row, RowKind, route_conditions, soft_conditions};
        use crate::basis::Basis;
        use crate::learn::{Timer, monotonic};
        use crate::reward::{RewardKind, RewardSpace};
        let g = Grid::unit(8, 6).unwrap();
        let route = Route::new(&g, synth::l_route(&g)).unwrap();
        let problem = Problem::new(&g, &route, 0.9);
        let timer = Timer { clock: monotonic };
        for kind in [RewardKind::Position, RewardKind::Directional] {
            let space = RewardSpace::new(Basis::legendre(&g, 4), kind);
            let fresh = Learner::new(&problem, timer, None);
            let mut rows: Vec<Row> = route_conditions(&problem)
                .into_iter()
                .map(|cond| Row {
                    cond,
                    path: None,
                    kind: RowKind::Hard,
                })
                .collect();
            for s in 0..g.len() {
                rows.extend(soft_conditions(&problem, s, None).map(|cond| Row {
                    cond,
                    path: None,
                    kind: RowKind::Soft,
                }));
            }
            for scn in 0..fresh.scenarios.len() {
                rows.extend(fresh.scenario_rows(scn));
            }
            assert!(
                rows.iter()
                    .any(|r| matches!(r.kind, RowKind::DetourBack { .. })),
                "no step-back rows to check"
            );
            let collect = |l: &Learner, rows: &[Row]| {
                let mut out = Vec::new();
                l.dense_rows(&space, rows, Mode::Shape(1.0), &mut |_, g| {
                    out.extend_from_slice(g)
                });
                out
            };
            let want = collect(&fresh, &rows);
            let cached = Learner::new(&problem, timer, None);
            for cut in [rows.len() / 3, rows.len() / 2, rows.len()] {
                let got = collect(&cached, &rows[..cut]);
                assert_eq!(got, want[..cut * space.dim()], "{kind:?}, {cut} rows");
            }
            assert_eq!(cached.row_cache.borrow().len() * space.dim(), want.len());
        }
    }

    /// With fits, realisability needs no LP where a fit's reward drives the route (the
    /// planner's check is the proof), and the LP still proves it where no reward can: the
    /// 10×10 L route at order 2, and the 3-step staircase at order 2 (its lowest is 4).
    #[test]
    fn realisability_is_shown_by_a_fit_and_refuted_by_the_lp() {
        use super::super::{Timer, monotonic};
        use super::{Learner, Problem};
        use crate::basis::Basis;
        use crate::reward::{RewardKind, RewardSpace};
        let g = Grid::unit(10, 10).unwrap();
        let space = RewardSpace::new(Basis::legendre(&g, 2), RewardKind::Position);
        for (name, cells, can) in [
            ("L", synth::l_route(&g), true),
            ("stair3", synth::staircase(&g, 3), false),
        ] {
            let route = Route::new(&g, cells).unwrap();
            let problem = Problem::new(&g, &route, 0.9);
            // `(reproduces, LP solves, fits)` at order 2, realisability only wanted.
            let run = |fit: bool| {
                let mut learner = Learner::new(&problem, Timer { clock: monotonic }, None);
                let r = learner
                    .run(&space, Some(2), false, true, fit, &mut |_| {
                        ControlFlow::Continue(())
                    })
                    .unwrap();
                (r.reproduces, learner.work.solves, learner.work.fits)
            };
            let (reproduces, solves, fits) = run(true);
            assert_eq!(reproduces, can, "{name}");
            assert!(fits > 0, "{name}");
            if can {
                assert_eq!(solves, 0, "{name}: an LP was solved");
            } else {
                assert!(solves > 0, "{name}: refuted without the LP");
            }
            // Without fits the LP decides alone, the same way.
            let (reproduces, solves, fits) = run(false);
            assert_eq!(reproduces, can, "{name}, LP only");
            assert!(solves > 0 && fits == 0, "{name}");
        }
    }

    /// The lowest order that reproduces is shaped unless its realisability reward joins far
    /// too late and a higher order may still be tried: the 10×10 L route at order 2 (its
    /// realisability fit's reward joins 9 moves late, more than `HOPELESS_EXCESS`; the LP's
    /// 15, more than `UNSHAPED_EXCESS`) is left as it is when order 3 may follow and shaped
    /// when it is the last; a staircase at its lowest order (4, whose realisability reward
    /// joins at most 4 moves late where it arrives) is shaped either way, by fits or LPs.
    #[test]
    fn the_lowest_order_is_shaped_unless_its_reward_joins_far_too_late() {
        use super::super::{Stage, Timer, monotonic};
        use super::{Learner, Problem};
        use crate::basis::Basis;
        use crate::reward::{RewardKind, RewardSpace};
        let g = Grid::unit(10, 10).unwrap();
        let routes = [
            ("L", synth::l_route(&g), 2, true),
            ("stair3", synth::staircase(&g, 3), 4, false),
        ];
        for (name, cells, order, far) in routes {
            let route = Route::new(&g, cells).unwrap();
            let problem = Problem::new(&g, &route, 0.9);
            let space = RewardSpace::new(Basis::legendre(&g, order), RewardKind::Position);
            for (more, fit) in [(true, true), (false, true), (true, false), (false, false)] {
                let mut learner = Learner::new(&problem, Timer { clock: monotonic }, None);
                let mut shaping = 0;
                let r = learner
                    .run(&space, Some(order), false, more, fit, &mut |p| {
                        shaping += usize::from(p.stage == Stage::Shaping);
                        ControlFlow::Continue(())
                    })
                    .unwrap();
                assert!(r.reproduces, "{name} more {more} fit {fit}");
                if far && more {
                    assert_eq!(
                        (shaping, r.shaped),
                        (0, false),
                        "{name} more {more} fit {fit}"
                    );
                } else {
                    assert!(shaping > 0, "{name} more {more} fit {fit}");
                }
            }
        }
    }

    /// The blocked-step scenarios are skipped only when the round gives its order up
    /// whatever they show.
    #[test]
    fn scenarios_are_skipped_only_when_the_order_is_given_up_regardless() {
        use super::{Behaviour, HOPELESS_EXCESS, gives_up};
        let b = |improper: usize, slow: usize, excess_max: u32| Behaviour {
            improper: vec![0; improper],
            astray: Vec::new(),
            slow,
            excess_max,
            deviations: Vec::new(),
            stuck: 0,
            detours_poor: 0,
        };
        let far = HOPELESS_EXCESS + 1;
        // Hopeless, and the first round or better than the best on the head of the key.
        assert!(gives_up(&b(0, 9, far), None));
        assert!(gives_up(&b(0, 9, far), Some(&b(2, 0, 0))));
        assert!(gives_up(&b(0, 9, far), Some(&b(0, 12, 4))));
        // Not hopeless: cells that never arrive, or no cell far too late.
        assert!(!gives_up(&b(1, 9, far), None));
        assert!(!gives_up(&b(0, 3, HOPELESS_EXCESS), None));
        // A best that is not hopeless and not beaten on the head stays, and keeps the order.
        assert!(!gives_up(&b(0, 9, far), Some(&b(0, 2, 3))));
        // A hopeless best: the rule holds whichever wins, unless the head ties (then the
        // scenarios decide which round is kept).
        assert!(gives_up(&b(0, 9, far), Some(&b(0, 5, far))));
        assert!(!gives_up(&b(0, 9, far), Some(&b(0, 9, far))));
    }
}
