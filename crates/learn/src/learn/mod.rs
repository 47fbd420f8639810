//! Learning a reward from one demonstrated route: one call, [`learn`].
//!
//! Two methods:
//! * [`Method::Exact`] (default): reproduces every route that some reward in the basis can make
//!   the unique optimum, at the lowest order that can ([`exact`]); then shapes the reward so
//!   the robot also joins the route quickly from anywhere and detours close to it.
//! * [`Method::Paper`]: the paper's iterative algorithm, steps 1–8 ([`paper`]), kept as the
//!   baseline of its timing figure, weaknesses included.
//!
//! [`learn`] takes its clock as an input (for the timings it reports only), never panics,
//! can run on any thread, and reports progress through a callback that may cancel. The only
//! state it shares is the process's one helper thread (see [`LearnOptions::helper_thread`]),
//! held by one learn at a time; learns running side by side give the same results as alone.

mod blocked;
mod cholesky;
pub mod detour;
pub mod exact;
pub mod features;
mod helper;
pub mod hinge;
pub mod paper;
pub mod quality;
pub mod shortcut;
pub mod target;
pub mod value_lp;

use crate::basis::{Basis, BasisKind};
use crate::grid::{Cell, Grid};
use crate::lp::LpError;
use crate::model::{LearnInfo, Model};
use crate::planner::Planner;
use crate::reward::{RewardKind, RewardSpace};
use crate::route::Route;
use quality::{Failures, Quality, Rank};
use serde::Serialize;
use std::fmt;
use std::ops::ControlFlow;
use std::time::Duration;

/// A monotonic clock: time since an arbitrary origin.
pub type Clock = fn() -> Duration;

/// The process's monotonic clock (the default [`Clock`]).
pub fn monotonic() -> Duration {
    static ORIGIN: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    ORIGIN.get_or_init(std::time::Instant::now).elapsed()
}

#[derive(Clone, Copy)]
pub(crate) struct Timer {
    clock: Clock,
}

impl Timer {
    pub(crate) fn now(&self) -> Duration {
        (self.clock)()
    }
}

/// Which algorithm learns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Exact,
    Paper,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Paper => "paper",
        }
    }

    pub fn parse(s: &str) -> Option<Method> {
        match s {
            "exact" => Some(Method::Exact),
            "paper" => Some(Method::Paper),
            _ => None,
        }
    }
}

/// The Legendre order: fixed, or the lowest that reproduces, from 2 up to a maximum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderChoice {
    /// `max: None` means up to `max(nx, ny)`, where the basis spans every grid function.
    Auto {
        max: Option<u32>,
    },
    Fixed(u32),
}

/// What the reward may depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RewardChoice {
    /// Position only, unless the route passes right beside itself — then also the direction
    /// of travel (no position-only reward can reproduce such a route).
    Auto,
    Position,
    Directional,
}

/// Options of [`learn`].
#[derive(Clone, Copy, Debug)]
pub struct LearnOptions {
    pub basis: BasisKind,
    pub order: OrderChoice,
    pub method: Method,
    pub reward: RewardChoice,
    /// Discount, in `[0, 1)`.
    pub gamma: f64,
    /// The paper's method: iterations per order before giving up.
    pub max_iterations: u32,
    /// The paper's method: seed of the random first policy.
    pub seed: u64,
    /// Exact method, order `auto`: how many orders above the lowest that reproduces the route
    /// may be tried when its reward leaves cells that never reach the destination or join the
    /// route slowly (0: always the lowest).
    pub extra_orders: u32,
    /// Robustness studies only (`examples/learn_set.rs`, `NOISE=`): every LP and fit
    /// solution of the exact method is multiplied, coefficient by coefficient, by
    /// `1 + 1e-7·u` with `u` uniform in `[−1, 1]` drawn from this seed — about what a
    /// solver's tolerance leaves. The shaping's discrete choices react to changes this
    /// small, so a route's learn time and behaviour are judged over several seeds. Every
    /// result is still verified by planning. `None` everywhere else.
    pub perturb: Option<u64>,
    /// Exact method: whether half of each shaping round's blocked-step scenarios may be
    /// planned on a second thread (`helper`), when the machine has a second core and no other
    /// learn of the process holds it. The result is the same either way, to the last bit.
    pub helper_thread: bool,
    /// Used only to report how long learning took.
    pub clock: Clock,
}

impl Default for LearnOptions {
    fn default() -> LearnOptions {
        LearnOptions {
            basis: BasisKind::Legendre,
            order: OrderChoice::Auto { max: None },
            method: Method::Exact,
            reward: RewardChoice::Auto,
            gamma: 0.9,
            max_iterations: 200,
            seed: 1,
            extra_orders: 4,
            perturb: None,
            helper_thread: true,
            clock: monotonic,
        }
    }
}

/// Where learning is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// Exact method: realisability, by fits or the margin LP (iteration = cutting-plane round).
    Margin,
    /// Exact method: the shaping LP.
    Shaping,
    /// Checking the learned reward by planning.
    Verifying,
    /// The paper's method (iteration = its step-4–7 loop).
    Paper,
}

/// A progress report.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Progress {
    pub stage: Stage,
    /// The order being tried (`None` for the indicator basis).
    pub order: Option<u32>,
    pub iteration: u32,
}

/// Why learning did not produce a model.
#[derive(Clone, Debug, PartialEq)]
pub enum LearnError {
    /// An option is out of range; the message names it.
    Options(String),
    /// The progress callback asked to stop.
    Cancelled,
    /// The LP solver failed.
    Solver(LpError),
}

impl fmt::Display for LearnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LearnError::Options(m) => write!(f, "{m}"),
            LearnError::Cancelled => write!(f, "learning was cancelled"),
            LearnError::Solver(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LearnError {}

/// What the `learn` command prints (and what a caller shows).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The learned policy drives the demonstrated route from its start.
    pub reproduced: bool,
    pub method: &'static str,
    pub basis: &'static str,
    /// `null` for the indicator basis. The order used: one above the grid's larger side
    /// gives that side's basis and is reported as it (`orders_tried` lists what was asked).
    pub order: Option<u32>,
    pub reward: &'static str,
    pub gamma: f64,
    pub coefficients: Vec<f64>,
    /// Exact: LP rounds over all orders tried. Paper: iterations of its loop over all orders.
    pub iterations: u32,
    pub total_ms: f64,
    /// Time in the LP solver and in the shaping fits.
    pub lp_ms: f64,
    /// Interior-point LP solves (clarabel).
    pub lp_solves: u32,
    /// Shaping fits solved in place of LPs ([`hinge`]; exact method, Legendre basis).
    pub shaping_fits: u32,
    /// Orders tried, in order.
    pub orders_tried: Vec<u32>,
    /// The lowest order that reproduces the route (`order` is higher only when that one's
    /// reward did not behave off the route; `null` if none did or for the indicator basis).
    pub lowest_order: Option<u32>,
    /// Smallest gap between the route's move and any other at a route cell (> 0: unique;
    /// `null` when no route cell has another move).
    pub margin: Option<f64>,
    /// The reward was shaped for off-route behaviour (exact method).
    pub shaped: bool,
    /// The method ended by finding its reward, not by running out of iterations: the paper's
    /// method met its success test (step 8) at some order; the exact method found an order
    /// that reproduces the route. (`reproduced` can hold without it: the paper's method may
    /// end at its limit with a reward whose tie-broken policy happens to drive the route.)
    pub converged: bool,
    /// Whether a position-only reward can reproduce the route at all, and if not, why.
    pub position_only: PositionOnly,
    /// How the reward behaves off the route.
    pub quality: Quality,
    /// The cleaned path, `[[col,row],…]`.
    pub demo_cells: Vec<Cell>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PositionOnly {
    pub possible: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The learned model and the summary.
#[derive(Clone, Debug)]
pub struct Learned {
    pub model: Model,
    pub summary: Summary,
}

/// The orders `auto` tries: 2 up to `max`, and never above the grid's larger side, since above
/// it every order is that side's basis again (an axis of n cells has n degrees) and trying one
/// would solve the same problem once more.
fn auto_orders(grid: &Grid, max: Option<u32>) -> Vec<Option<u32>> {
    let side = grid.nx().max(grid.ny());
    let top = max.unwrap_or(side).min(side).clamp(2, MAX_ORDER);
    (2..=top).map(Some).collect()
}

/// Learns a reward for `route` on `grid`.
pub fn learn(
    grid: &Grid,
    route: &Route,
    opts: &LearnOptions,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Learned, LearnError> {
    let timer = Timer { clock: opts.clock };
    let t0 = timer.now();
    validate(grid, route, opts)?;
    let shortcut = shortcut::find_shortcut(grid, route);
    let position_only = PositionOnly {
        possible: shortcut.is_none(),
        reason: shortcut.map(|s| s.explain()),
    };
    let kind = match (opts.reward, shortcut) {
        (RewardChoice::Directional, _) | (RewardChoice::Auto, Some(_)) => RewardKind::Directional,
        _ => RewardKind::Position,
    };
    let orders: Vec<Option<u32>> = match (opts.basis, opts.order) {
        (BasisKind::Indicator, _) => vec![None],
        (BasisKind::Legendre, OrderChoice::Fixed(n)) => vec![Some(n)],
        (BasisKind::Legendre, OrderChoice::Auto { max }) => auto_orders(grid, max),
    };
    let space_for = |order: Option<u32>| {
        let basis = match order {
            Some(n) => Basis::legendre(grid, n),
            None => Basis::indicator(grid),
        };
        RewardSpace::new(basis, kind)
    };

    let outcome = match opts.method {
        Method::Exact => {
            let problem = exact::Problem::new(grid, route, opts.gamma);
            // A route that passes beside itself has no position-only reward (proved in
            // `shortcut`): no LP can help, so only the cheapest order is solved, for a model.
            let orders = if kind == RewardKind::Position && shortcut.is_some() {
                &orders[..1]
            } else {
                &orders[..]
            };
            // With a Legendre basis the rewards are shaped by squared-hinge fits first
            // ([`hinge`]); only if the reward found so does not behave — a cell never arrives
            // or joins slowly, or a blocked step is gone round poorly — the search runs again
            // shaping by LPs (on grids of up to `LP_SHAPING_MAX_CELLS`), and its reward is
            // taken unless it behaves no better.
            let mut work = exact::LpWork::default();
            let mut rounds = 0;
            let mut found = None;
            for fit in [true, false] {
                if fit && opts.basis != BasisKind::Legendre {
                    continue;
                }
                if !fit && found.is_some() && grid.len() > LP_SHAPING_MAX_CELLS {
                    break;
                }
                let mut s =
                    search_orders(&problem, orders, opts, &space_for, timer, fit, progress)?;
                work.add(&s.work);
                rounds += s.rounds;
                let done = s.behaves;
                // The LPs' search ran because the fits' reward does not behave: its reward is
                // taken unless it does not behave either and the fits' fails less.
                let keep_fitted = found.as_mut().is_some_and(|f: &mut Searched| {
                    !s.behaves
                        && match (f.quality.is_some(), s.quality.is_some()) {
                            (true, true) => f.rank(&problem) < s.rank(&problem),
                            (true, false) => true,
                            _ => false,
                        }
                });
                if !keep_fitted {
                    found = Some(s);
                }
                if done {
                    break;
                }
            }
            let Some(s) = found else {
                return Err(LearnError::Options("no order to try".into()));
            };
            let (order, space, r) = s.chosen;
            Outcome {
                order,
                lowest_order: s.lowest_order,
                space,
                coeffs: r.coeffs,
                iterations: rounds,
                orders_tried: s.tried,
                lp: work,
                shaped: r.shaped,
                converged: r.reproduces,
                quality: s.quality,
            }
        }
        Method::Paper => paper::learn(grid, route, opts, &orders, &space_for, timer, progress)?,
    };

    // The exact method measured its chosen reward already, on a planner holding just this
    // table; the paper's method (or a search where no order reproduced) is measured here.
    let quality = match outcome.quality {
        Some(q) => q,
        None => {
            let mut planner = crate::planner::Planner::new(
                *grid,
                outcome.space.table(&outcome.coeffs),
                opts.gamma,
                route.goal(),
            );
            Quality::measure(&mut planner, grid, route)
        }
    };
    let total_ms = ms(timer.now().saturating_sub(t0).as_nanos());
    let lp_ms = ms(outcome.lp.nanos);
    // Above the grid's larger side the Legendre degrees per axis are capped (`basis.rs`): an
    // order above it is that order's basis, and the model and summary say the order used.
    let side = grid.nx().max(grid.ny());
    let used = |order: Option<u32>| order.map(|n| n.min(side));
    let order = used(outcome.order);
    let summary = Summary {
        reproduced: quality.reproduced,
        method: opts.method.name(),
        basis: opts.basis.name(),
        order,
        reward: kind.name(),
        gamma: opts.gamma,
        coefficients: outcome.coeffs.clone(),
        iterations: outcome.iterations,
        total_ms,
        lp_ms,
        lp_solves: outcome.lp.solves,
        shaping_fits: outcome.lp.fits,
        orders_tried: outcome.orders_tried.clone(),
        lowest_order: used(outcome.lowest_order),
        margin: Some(quality.margin).filter(|m| m.is_finite()),
        shaped: outcome.shaped,
        converged: outcome.converged,
        position_only: position_only.clone(),
        quality: quality.clone(),
        demo_cells: route.cells().to_vec(),
    };
    let model = Model::new(
        grid,
        opts.basis,
        order,
        kind,
        opts.gamma,
        outcome.coeffs,
        route,
        LearnInfo {
            method: opts.method.name().to_string(),
            reproduced: quality.reproduced,
            margin: Some(quality.margin),
            iterations: outcome.iterations,
            orders_tried: outcome.orders_tried,
            shaped: outcome.shaped,
            position_only_reason: position_only.reason,
            total_ms,
            lp_ms,
        },
    );
    Ok(Learned { model, summary })
}

/// What a method hands back to [`learn`].
pub(crate) struct Outcome {
    pub order: Option<u32>,
    /// The lowest order that reproduced the route (Legendre), if any did.
    pub lowest_order: Option<u32>,
    pub space: RewardSpace,
    pub coeffs: Vec<f64>,
    pub iterations: u32,
    pub orders_tried: Vec<u32>,
    pub lp: exact::LpWork,
    pub shaped: bool,
    /// See [`Summary::converged`].
    pub converged: bool,
    /// How the chosen reward behaves, if the method measured it (on a planner holding
    /// exactly `space.table(&coeffs)`).
    pub quality: Option<Quality>,
}

/// Cells up to which a search shaping by LPs follows one by fits whose reward does not
/// behave. Beyond, the LPs' shaping costs seconds (every interior-point iteration is
/// rows × d² on rows dense in the coefficients) and, measured on L routes of 30×30 to 100×100,
/// ends no better behaved than the fits (100×100: worst join 14 moves late against the fits' 4).
pub const LP_SHAPING_MAX_CELLS: usize = 2_500;

/// What one search over the orders found.
struct Searched {
    chosen: (Option<u32>, RewardSpace, exact::OrderResult),
    lowest_order: Option<u32>,
    tried: Vec<u32>,
    rounds: u32,
    work: exact::LpWork,
    /// The chosen reward behaves ([`Quality::behaves`]) and, shaping by fits, goes round
    /// the blocked steps checked keeping the route ([`exact::OrderResult::detours_keep_route`]).
    behaves: bool,
    /// How the chosen reward behaves (`None`: no order reproduces the route).
    quality: Option<Quality>,
    /// Where the chosen reward fails, once measured (only when no order behaves).
    failures: Option<Failures>,
}

/// The order search: the lowest order that reproduces the route is found exactly; if the
/// reward it allows does not behave, up to `extra_orders` higher orders are tried for one that
/// does; if none does, the one that fails least is kept ([`least_failing`]).
fn search_orders(
    problem: &exact::Problem,
    orders: &[Option<u32>],
    opts: &LearnOptions,
    space_for: &dyn Fn(Option<u32>) -> RewardSpace,
    timer: Timer,
    fit: bool,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Searched, LearnError> {
    let (grid, route) = (problem.grid, problem.route);
    let mut learner = exact::Learner::new(problem, timer, opts.perturb);
    if !opts.helper_thread {
        learner.release_helper();
    }
    let mut tried = Vec::new();
    let mut rounds = 0;
    let mut last: Option<(Option<u32>, RewardSpace, exact::OrderResult)> = None;
    let mut lowest: Option<Option<u32>> = None;
    // Every order that reproduces the route, in the order tried.
    let mut found: Vec<(Option<u32>, RewardSpace, exact::OrderResult, Quality)> = Vec::new();
    let mut extra = 0;
    let ok = |r: &exact::OrderResult, q: &Quality| q.behaves() && (!fit || r.detours_keep_route);
    for (i, &order) in orders.iter().enumerate() {
        if lowest.is_some() {
            if extra >= opts.extra_orders {
                break;
            }
            extra += 1;
        }
        let space = space_for(order);
        tried.extend(order);
        let known = lowest.is_some() && opts.basis == BasisKind::Legendre;
        // Another order may still be tried after this one if it does not behave.
        let more = i + 1 < orders.len() && extra < opts.extra_orders;
        let r = learner.run(&space, order, known, more, fit, progress)?;
        rounds += r.rounds;
        if !r.reproduces {
            if lowest.is_none() {
                last = Some((order, space, r));
            }
            continue;
        }
        let q = Quality::measure(&mut learner.planner, grid, route);
        let behaves = ok(&r, &q);
        lowest.get_or_insert(order);
        found.push((order, space, r, q));
        if behaves {
            break;
        }
    }
    // The search stops at the first order that behaves: that one. Otherwise the one that
    // fails least, judged by planning on each from every start and round every blocked
    // taught cell (`Failures`).
    let behaves = found.last().is_some_and(|c| ok(&c.2, &c.3));
    let mut failures = None;
    let mut pick = found.len().checked_sub(1);
    if !behaves
        && found.len() > 1
        && let Some((i, f)) = least_failing(problem, &found)
    {
        pick = Some(i);
        failures = Some(f);
    }
    let chosen = pick.map(|i| found.swap_remove(i));
    let quality = chosen.as_ref().map(|c| c.3.clone());
    let chosen = match chosen {
        Some((o, sp, r, _)) => (o, sp, r),
        // `orders` is never empty (validated), so one of the two is set.
        None => match last {
            Some(l) => l,
            None => return Err(LearnError::Options("no order to try".into())),
        },
    };
    Ok(Searched {
        chosen,
        lowest_order: lowest.flatten(),
        tried,
        rounds,
        work: learner.work,
        behaves,
        quality,
        failures,
    })
}

/// Of rewards none of which behaves, the index of the one that fails least
/// ([`Failures::rank`]; the lowest order on a tie) and where it fails. The detours, a plan per
/// inner route cell, are measured only where they can decide: a reward's slow joins alone may
/// rank it below the best so far, so the rewards are taken in the order of their slow joins.
fn least_failing(
    problem: &exact::Problem,
    found: &[(Option<u32>, RewardSpace, exact::OrderResult, Quality)],
) -> Option<(usize, Failures)> {
    let (grid, route) = (problem.grid, problem.route);
    let planner_of = |i: usize| planner_for(problem, &found[i].1, &found[i].2.coeffs);
    // The first four keys: those the detours can only add to.
    let head = |r: &Rank| (r.0, r.1, r.2, r.3);
    let mut todo: Vec<(Rank, usize, usize)> = (0..found.len())
        .map(|i| {
            let slow = Failures::slow_joins(&planner_of(i), grid, route);
            let no_detours = Failures {
                slow_joins: slow,
                poor_detours: 0,
                lost: 0,
            };
            (Failures::rank(&found[i].3, &no_detours), i, slow)
        })
        .collect();
    todo.sort_by_key(|t| (head(&t.0), t.1));
    let mut best: Option<(Rank, usize, Failures)> = None;
    for (floor, i, slow) in todo {
        if best.as_ref().is_some_and(|b| head(&floor) > head(&b.0)) {
            continue;
        }
        // Planned afresh rather than kept from above: one planner at a time, whatever the
        // number of orders.
        let f = Failures::with_detours(&mut planner_of(i), grid, route, slow);
        let rank = Failures::rank(&found[i].3, &f);
        if best.as_ref().is_none_or(|b| (rank, i) < (b.0, b.1)) {
            best = Some((rank, i, f));
        }
    }
    best.map(|(_, i, f)| (i, f))
}

/// A planner holding the reward `coeffs` of `space`.
fn planner_for(problem: &exact::Problem, space: &RewardSpace, coeffs: &[f64]) -> Planner {
    Planner::new(
        *problem.grid,
        space.table(coeffs),
        problem.gamma,
        problem.route.goal(),
    )
}

impl Searched {
    /// The chosen reward's [`Failures::rank`] (its failures measured now if the search did
    /// not); `None` when no order reproduces the route.
    fn rank(&mut self, problem: &exact::Problem) -> Option<Rank> {
        let q = self.quality.as_ref()?;
        let f = match self.failures {
            Some(f) => f,
            None => {
                let (_, space, r) = &self.chosen;
                let mut planner = planner_for(problem, space, &r.coeffs);
                Failures::measure(&mut planner, problem.grid, problem.route)
            }
        };
        self.failures = Some(f);
        Some(Failures::rank(q, &f))
    }
}

fn ms(nanos: u128) -> f64 {
    nanos as f64 / 1e6
}

/// Largest number of indicator functions accepted (the LP has one variable each).
pub const MAX_INDICATOR_CELLS: usize = 40_000;

/// Largest Legendre order accepted.
pub const MAX_ORDER: u32 = 64;

fn validate(grid: &Grid, route: &Route, opts: &LearnOptions) -> Result<(), LearnError> {
    if !(opts.gamma.is_finite() && (0.0..1.0).contains(&opts.gamma)) {
        return Err(LearnError::Options(format!(
            "gamma {} is not usable: it must be at least 0 and less than 1",
            opts.gamma
        )));
    }
    // The route must belong to this grid (its cells were validated against some grid).
    if let Some(c) = route.cells().iter().find(|c| !grid.contains(**c)) {
        return Err(LearnError::Options(format!(
            "route cell {c} is outside the {}x{} grid",
            grid.nx(),
            grid.ny()
        )));
    }
    match opts.order {
        OrderChoice::Fixed(n) if n == 0 || n > MAX_ORDER => {
            return Err(LearnError::Options(format!(
                "order {n} is not usable: it must be between 1 and {MAX_ORDER}"
            )));
        }
        OrderChoice::Auto { max: Some(m) } if !(2..=MAX_ORDER).contains(&m) => {
            return Err(LearnError::Options(format!(
                "maximum order {m} is not usable: it must be between 2 and {MAX_ORDER}"
            )));
        }
        _ => {}
    }
    if opts.basis == BasisKind::Indicator && grid.len() > MAX_INDICATOR_CELLS {
        return Err(LearnError::Options(format!(
            "the indicator basis needs one coefficient per cell; {} cells is more than the {} \
             accepted — use the Legendre basis",
            grid.len(),
            MAX_INDICATOR_CELLS
        )));
    }
    if opts.method == Method::Paper && opts.max_iterations == 0 {
        return Err(LearnError::Options(
            "max iterations must be at least 1".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tops(nx: u32, ny: u32, max: Option<u32>) -> Vec<u32> {
        auto_orders(&Grid::unit(nx, ny).unwrap(), max)
            .into_iter()
            .flatten()
            .collect()
    }

    #[test]
    fn auto_tries_orders_from_two_up_to_the_larger_side() {
        assert_eq!(tops(10, 10, None), (2..=10).collect::<Vec<_>>());
        assert_eq!(tops(10, 10, Some(5)), [2, 3, 4, 5]);
        // Above the larger side an order is that side's basis again: not tried twice.
        assert_eq!(tops(3, 3, Some(8)), [2, 3]);
        assert_eq!(tops(3, 6, Some(20)), [2, 3, 4, 5, 6]);
        assert_eq!(tops(2, 2, None), [2]);
        // The lowest `auto` ever tries is 2, whatever the limit.
        assert_eq!(tops(8, 8, Some(1)), [2]);
    }
}
