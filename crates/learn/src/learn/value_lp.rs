//! The reference formulation: one LP over the coefficients and all state values.
//!
//! Slow (the LP has a variable per cell and a row per move) but simple enough to trust, so the
//! tests use it as an independent judge of whether a route is realisable in a basis, against
//! which the cutting-plane learner ([`super::exact`]) is held.
//!
//! On a deterministic grid with an absorbing destination, a reward makes the demonstration the
//! unique optimal route from its start exactly when there are values `V` with
//!
//! * `V(s) ≥ R(s, a) + γ·V(s')` for every move `s → s'` (so `V ≥ V*`, the optimal values),
//! * equality on the demonstrated moves, ending in `V(g) = R_stay(g)/(1 − γ)` (so `V = V*`
//!   along the route: the route's own value is achievable and nothing is above it),
//! * a strict margin on every other move out of a route cell (so the route's move is the only
//!   best one, at every route cell).
//!
//! Maximising that margin `t` with `|α| ≤ 1` gives the largest margin any reward of the
//! basis achieves. The program is always feasible (`α = 0` gives `t = 0`); the route is
//! realisable iff `t* > 0`.
//!
//! Variables: `α` (d), the route values `W_t`, the off-route values `V_s`, and one reward
//! variable per off-route move so that the dense `Φα` appears once per cell, not once per move.

use crate::grid::{Grid, Move, NONE};
use crate::lp::{Lp, LpError, LpStatus};
use crate::reward::{RewardKind, RewardSpace};
use crate::route::Route;

/// The largest margin and a reward achieving it.
#[derive(Clone, Debug)]
pub struct MaxMargin {
    pub coeffs: Vec<f64>,
    pub margin: f64,
}

/// Shared structure of both stages.
struct Layout {
    d: usize,
    /// First index of the route values `W_0..W_T`.
    w0: usize,
    /// Per cell index: the LP variable of its value.
    value_var: Vec<usize>,
    /// Per cell index: first reward variable (off-route cells) — one per move for
    /// directional rewards, one per cell for position rewards.
    reward_var: Vec<usize>,
    off_route: Vec<usize>,
}

fn layout(lp: &mut Lp, space: &RewardSpace, grid: &Grid, route: &Route, nbr: &[[u32; 4]]) -> Layout {
    let d = space.dim();
    let n = grid.len();
    lp.vars(d, 0.0);
    let w0 = lp.vars(route.len(), 0.0);
    let mut value_var = vec![usize::MAX; n];
    let mut reward_var = vec![usize::MAX; n];
    let mut off_route = Vec::with_capacity(n - route.len());
    for (step, c) in route.cells().iter().enumerate() {
        if let Some(i) = grid.index(*c) {
            value_var[i] = w0 + step;
        }
    }
    for s in 0..n {
        if value_var[s] == usize::MAX {
            value_var[s] = lp.var(0.0);
            off_route.push(s);
        }
    }
    for &s in &off_route {
        reward_var[s] = match space.kind() {
            RewardKind::Position => lp.var(0.0),
            RewardKind::Directional => {
                let first = lp.num_vars();
                for a in 0..4 {
                    if nbr[s][a] != NONE {
                        lp.var(0.0);
                    }
                }
                first
            }
        };
    }
    Layout {
        d,
        w0,
        value_var,
        reward_var,
        off_route,
    }
}

/// The reward variable of the move `a` out of off-route cell `s`.
fn reward_of_move(l: &Layout, space: &RewardSpace, nbr: &[[u32; 4]], s: usize, a: usize) -> usize {
    match space.kind() {
        RewardKind::Position => l.reward_var[s],
        RewardKind::Directional => l.reward_var[s] + (0..a).filter(|&b| nbr[s][b] != NONE).count(),
    }
}

/// All rows; `margin` is the margin variable of the route rows.
fn common_rows(
    lp: &mut Lp,
    l: &Layout,
    space: &RewardSpace,
    grid: &Grid,
    route: &Route,
    nbr: &[[u32; 4]],
    gamma: f64,
    margin: usize,
) {
    let cells = route.cells();
    let last = cells.len() - 1;
    let mut terms: Vec<(usize, f64)> = Vec::with_capacity(2 * l.d + 4);
    let idx = |c| grid.index(c).unwrap_or(0);

    // Route values: W_t = R(s_t, a_t) + γ W_{t+1}; W_T = R_stay(g)/(1 − γ).
    for t in 0..=last {
        terms.clear();
        terms.push((l.w0 + t, 1.0));
        let s = idx(cells[t]);
        if t < last {
            terms.push((l.w0 + t + 1, -gamma));
            let a = cells[t].move_to(cells[t + 1]).unwrap_or(Move::East);
            space.for_each_move(s, a, |k, v| terms.push((k, -v)));
        } else {
            let f = 1.0 / (1.0 - gamma);
            space.for_each_stay(s, |k, v| terms.push((k, -v * f)));
        }
        lp.eq(terms.iter().copied(), 0.0);
    }

    // Off-route rewards: r_{s,a} = ψ(s, a)·α.
    for &s in &l.off_route {
        let moves: &[Move] = match space.kind() {
            RewardKind::Position => &Move::ALL[..1],
            RewardKind::Directional => &Move::ALL,
        };
        for &m in moves {
            if space.kind() == RewardKind::Directional && nbr[s][m.index()] == NONE {
                continue;
            }
            terms.clear();
            terms.push((reward_of_move(l, space, nbr, s, m.index()), 1.0));
            space.for_each_move(s, m, |k, v| terms.push((k, -v)));
            lp.eq(terms.iter().copied(), 0.0);
        }
    }

    // Bellman inequalities off the route: r_{s,a} + γ V(s') − V(s) ≤ 0.
    for &s in &l.off_route {
        for a in 0..4 {
            let t = nbr[s][a];
            if t == NONE {
                continue;
            }
            lp.le(
                [
                    (reward_of_move(l, space, nbr, s, a), 1.0),
                    (l.value_var[t as usize], gamma),
                    (l.value_var[s], -1.0),
                ],
                0.0,
            );
        }
    }

    // Margins on the route: Q(s_t, a) ≤ Q(s_t, a_t) − margin for every other move a.
    // Q(s_t, a) − Q(s_t, a_t) = [ψ(s_t, a) − ψ(s_t, a_t)]·α + γ V(s') − γ W_{t+1}.
    for t in 0..last {
        let s = idx(cells[t]);
        let a_t = cells[t].move_to(cells[t + 1]).unwrap_or(Move::East);
        for m in Move::ALL {
            let nb = nbr[s][m.index()];
            if m == a_t || nb == NONE {
                continue;
            }
            terms.clear();
            if space.kind() == RewardKind::Directional {
                space.for_each_move(s, m, |k, v| terms.push((k, v)));
                space.for_each_move(s, a_t, |k, v| terms.push((k, -v)));
            }
            terms.push((l.value_var[nb as usize], gamma));
            terms.push((l.w0 + t + 1, -gamma));
            terms.push((margin, 1.0));
            lp.le(terms.iter().copied(), 0.0);
        }
    }

    for k in 0..l.d {
        lp.bound(k, -1.0, 1.0);
    }
}

/// The program: `(lp, number of coefficients, margin variable)`.
pub fn margin_program(space: &RewardSpace, grid: &Grid, route: &Route, gamma: f64) -> (Lp, usize, usize) {
    let nbr = grid.neighbour_table();
    let mut lp = Lp::new();
    let l = layout(&mut lp, space, grid, route, &nbr);
    let t = lp.var(-1.0);
    // The margin cannot exceed the value scale; the cap keeps the program bounded even if the
    // route has no alternative move at all (a 1-wide corridor).
    lp.le([(t, 1.0)], 1.0 / (1.0 - gamma));
    common_rows(&mut lp, &l, space, grid, route, &nbr, gamma, t);
    (lp, l.d, t)
}

/// The largest margin by which the route can be the unique optimum.
pub fn max_margin(
    space: &RewardSpace,
    grid: &Grid,
    route: &Route,
    gamma: f64,
) -> Result<MaxMargin, LpError> {
    let (lp, d, t) = margin_program(space, grid, route, gamma);
    let sol = lp.solve()?;
    if sol.status != LpStatus::Optimal {
        return Err(LpError::Solver(format!("margin program ended {:?}", sol.status)));
    }
    Ok(MaxMargin {
        coeffs: sol.x[..d].to_vec(),
        margin: sol.x[t],
    })
}
