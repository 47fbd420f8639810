//! How a learned reward behaves, measured by planning on it.

use crate::grid::{Grid, Move, NONE};
use crate::planner::Planner;
use crate::route::Route;
use serde::Serialize;

/// Extra moves over a shortest way onto the route that still count as joining it quickly.
pub const JOIN_SLACK: u32 = 2;

/// Behaviour of the optimal policy of a reward, on the unblocked grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Quality {
    /// The policy drives the route from its start.
    pub reproduced: bool,
    /// Smallest gap between the route's move and any other move at a route cell.
    pub margin: f64,
    /// Cells of the grid.
    pub cells: usize,
    /// Cells from which the policy reaches the destination.
    pub reach_goal: usize,
    /// Off-route cells that join the route by a shortest way.
    pub join_shortest: usize,
    /// Off-route cells.
    pub off_route: usize,
    /// Largest number of extra moves, over a shortest way, before joining the route
    /// (among the cells that do join).
    pub join_excess_max: u32,
}

impl Quality {
    /// Measures the planner's unblocked solution.
    pub fn measure(planner: &mut Planner, grid: &Grid, route: &Route) -> Quality {
        let n = grid.len();
        let nbr = grid.neighbour_table();
        let reproduced = match planner.replan(route.start(), &[]) {
            Ok(plan) => plan.reached_goal && plan.path == route.cells(),
            Err(_) => false,
        };
        let margin = route_margin(planner, route);
        let mut reach = Vec::new();
        planner.reaches_goal(&mut reach);
        let dist = super::target::JoinTargets::new(grid, route, &nbr).dist;
        let steps = join_steps(planner.policy(), &nbr, route);
        let mut join_shortest = 0;
        let mut join_excess_max = 0;
        let mut off_route = 0;
        for s in 0..n {
            if route.contains_index(s) {
                continue;
            }
            off_route += 1;
            if let Some(k) = steps[s] {
                let excess = k.saturating_sub(dist[s]);
                if excess == 0 {
                    join_shortest += 1;
                }
                join_excess_max = join_excess_max.max(excess);
            }
        }
        Quality {
            reproduced,
            margin,
            cells: n,
            reach_goal: reach.iter().filter(|r| **r).count(),
            join_shortest,
            off_route,
            join_excess_max,
        }
    }

    /// Every cell reaches the destination.
    pub fn all_reach_goal(&self) -> bool {
        self.reach_goal == self.cells
    }

    /// The route is reproduced, every cell reaches the destination and no off-route cell
    /// needs more than [`JOIN_SLACK`] extra moves to join the route.
    pub fn behaves(&self) -> bool {
        self.reproduced && self.all_reach_goal() && self.join_excess_max <= JOIN_SLACK
    }

    /// Ordering for choosing between rewards: reproduced first, then fewer cells that never
    /// arrive, then a smaller worst join excess, then more cells joining by a shortest way.
    pub fn better_than(&self, other: &Quality) -> bool {
        let key = |q: &Quality| {
            (
                !q.reproduced,
                q.cells - q.reach_goal,
                q.join_excess_max,
                q.off_route - q.join_shortest,
            )
        };
        key(self) < key(other)
    }
}

/// Smallest gap, over route cells and their other moves, between the route's move and the
/// other (`−∞` if a route move is impossible; `+∞` if there is no other move anywhere).
pub fn route_margin(planner: &Planner, route: &Route) -> f64 {
    let mut min = f64::INFINITY;
    for w in route.cells().windows(2) {
        let Some(mv) = w[0].move_to(w[1]) else {
            return f64::NEG_INFINITY;
        };
        let Some(best) = planner.q_value(w[0], mv) else {
            return f64::NEG_INFINITY;
        };
        for m in Move::ALL {
            if m == mv {
                continue;
            }
            if let Some(q) = planner.q_value(w[0], m) {
                min = min.min(best - q);
            }
        }
    }
    min
}

/// Per cell index: moves under `policy` until the first route cell (`None`: never).
pub(crate) fn join_steps(policy: &[u8], nbr: &[[u32; 4]], route: &Route) -> Vec<Option<u32>> {
    let n = policy.len();
    // 0 unknown, 1 on the current walk, 2 resolved.
    let mut state = vec![0u8; n];
    let mut out: Vec<Option<u32>> = vec![None; n];
    let mut stack = Vec::new();
    for s0 in 0..n {
        if state[s0] != 0 {
            continue;
        }
        stack.clear();
        let mut u = s0;
        let mut base: Option<u32> = None;
        loop {
            if state[u] == 2 {
                base = out[u];
                break;
            }
            if state[u] == 1 {
                break;
            }
            if route.contains_index(u) {
                state[u] = 2;
                out[u] = Some(0);
                base = Some(0);
                break;
            }
            state[u] = 1;
            stack.push(u);
            let a = policy[u] as usize;
            match nbr[u].get(a).copied() {
                Some(t) if t != NONE => u = t as usize,
                _ => break,
            }
        }
        let mut k = base;
        while let Some(w) = stack.pop() {
            k = k.map(|k| k + 1);
            out[w] = k;
            state[w] = 2;
        }
    }
    out
}
