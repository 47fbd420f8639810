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
}

/// [`Failures::rank`]'s key.
pub type Rank = (bool, usize, bool, usize, usize, u32, usize);

/// What a user would see go wrong with a reward, counted over every start and every blocked
/// taught cell: how rewards none of which behaves fully are told apart
/// ([`Failures::rank`]). Measuring it plans once per inner route cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Failures {
    /// Off-route cells that join the route more than [`JOIN_SLACK`] moves later than a
    /// shortest way, or never.
    pub slow_joins: usize,
    /// Inner route cells which, blocked, leave a plan that never arrives or that loses more
    /// taught cells than the best way round by more than 3 (the learner's `DETOUR_SLACK`;
    /// round a corner: by any).
    pub poor_detours: usize,
    /// Taught cells lost beyond the best way round, summed over the blocks.
    pub lost: usize,
}

impl Failures {
    /// Measures the planner's solution; the planner is left unblocked.
    pub fn measure(planner: &mut Planner, grid: &Grid, route: &Route) -> Failures {
        let slow_joins = Failures::slow_joins(planner, grid, route);
        Failures::with_detours(planner, grid, route, slow_joins)
    }

    /// The slow joins of the planner's solution (the field `slow_joins`; no planning: its
    /// policy is read).
    pub fn slow_joins(planner: &Planner, grid: &Grid, route: &Route) -> usize {
        let nbr = grid.neighbour_table();
        let dist = super::target::JoinTargets::new(grid, route, &nbr).dist;
        let steps = join_steps(planner.policy(), &nbr, route);
        (0..grid.len())
            .filter(|&s| !route.contains_index(s))
            .filter(|&s| steps[s].is_none_or(|k| k > dist[s] + JOIN_SLACK))
            .count()
    }

    /// The rest of [`Failures::measure`], the slow joins counted already.
    pub fn with_detours(
        planner: &mut Planner,
        grid: &Grid,
        route: &Route,
        slow_joins: usize,
    ) -> Failures {
        let cells = route.cells();
        let corner = |k: usize| cells[k - 1].move_to(cells[k]) != cells[k].move_to(cells[k + 1]);
        let (mut poor_detours, mut lost) = (0, 0);
        for d in super::detour::detours(planner, grid, route) {
            let extra = d.best.saturating_sub(d.kept);
            let may_lose = if corner(d.step) {
                0
            } else {
                super::exact::DETOUR_SLACK
            };
            lost += extra;
            poor_detours += usize::from(!d.reached_goal || extra > may_lose);
        }
        Failures {
            slow_joins,
            poor_detours,
            lost,
        }
    }

    /// The order in which rewards that do not behave fully are preferred (smaller first):
    /// reproduced; then fewer cells that never arrive; then behaving (every cell arrives and
    /// joins quickly); then fewer starts that go wrong, slow joins and poor detours counted
    /// alike; then fewer taught cells lost round blocks; then the worst join, then more cells
    /// joining by a shortest way. Before the detours came in, the worst join came right after
    /// the cells that never arrive: at 100×100 that chose rewards losing ten times the taught
    /// cells round blocks of one whose worst join was two moves later (docs/learning.md).
    pub fn rank(q: &Quality, f: &Failures) -> Rank {
        (
            !q.reproduced,
            q.cells - q.reach_goal,
            !q.behaves(),
            f.slow_joins + f.poor_detours,
            f.lost,
            q.join_excess_max,
            q.off_route - q.join_shortest,
        )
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Cell;
    use crate::reward::RewardTable;

    /// A 4×2 grid whose route runs along row 0 to (3,0).
    fn corridor() -> (Grid, Route) {
        let g = Grid::unit(4, 2).unwrap();
        let cells = (0..4).map(|c| Cell::new(c, 0)).collect();
        let r = Route::new(&g, cells).unwrap();
        (g, r)
    }

    fn planner(g: &Grid, per_cell: &[f64]) -> Planner {
        Planner::new(*g, RewardTable::from_cells(per_cell), 0.9, Cell::new(3, 0))
    }

    /// Row 0 rewarded, row 1 not: every cell of row 1 steps down onto the route, and a block
    /// at either inner cell is gone round over row 1 back onto the next route cell, which
    /// keeps as much of the route as a way round can (3 of 4 cells).
    #[test]
    fn a_corridor_reward_fails_nowhere() {
        let (g, route) = corridor();
        let mut p = planner(&g, &[0.0, 0.0, 0.0, 1.0, -1.0, -1.0, -1.0, -1.0]);
        let f = Failures::measure(&mut p, &g, &route);
        assert_eq!(
            f,
            Failures {
                slow_joins: 0,
                poor_detours: 0,
                lost: 0
            }
        );
    }

    /// Two cells of row 1 worth more, round and round, than the destination: no cell of row
    /// 1 ever joins the route, and with either inner cell blocked the plan from the start goes
    /// up into them and never arrives.
    #[test]
    fn a_reward_that_holds_the_robot_off_the_route_fails_everywhere() {
        let (g, route) = corridor();
        let mut p = planner(&g, &[0.0, 0.0, 0.0, 1.0, 5.0, 5.0, 0.0, 0.0]);
        let f = Failures::measure(&mut p, &g, &route);
        assert_eq!(f.slow_joins, 4, "{f:?}");
        assert_eq!(f.poor_detours, 2, "{f:?}");
        assert!(f.lost > 0, "{f:?}");
    }

    /// Round a corner a plan may lose no taught cell beyond the best way round; round a
    /// straight step up to `DETOUR_SLACK`. Route (0,0)→(2,0)→(2,2) on 3×3, the cells (1,1) and
    /// (1,2) worth more than the corner's (2,1): blocked at the corner (2,0), the plan goes
    /// up through (1,1), (1,2) and skips (2,1) as well (1 cell lost: poor); blocked at (1,0),
    /// it goes round by (0,1), (1,1), (1,2) and skips (2,0) and (2,1), one more than the best
    /// way round (straight: not poor); blocked at (2,1), it keeps what the best way keeps.
    #[test]
    fn a_detour_round_a_corner_may_lose_nothing() {
        let g = Grid::unit(3, 3).unwrap();
        let cells = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)].map(|(c, r)| Cell::new(c, r));
        let route = Route::new(&g, cells.to_vec()).unwrap();
        let r = [0.0, 0.0, 0.0, -5.0, 0.5, -2.0, -5.0, 0.5, 1.0];
        let mut p = Planner::new(g, RewardTable::from_cells(&r), 0.9, Cell::new(2, 2));
        let f = Failures::measure(&mut p, &g, &route);
        assert_eq!(
            f,
            Failures {
                slow_joins: 0,
                poor_detours: 1,
                lost: 2
            }
        );
    }

    fn quality(excess: u32, reach_goal: usize) -> Quality {
        Quality {
            reproduced: true,
            margin: 1.0,
            cells: 100,
            reach_goal,
            join_shortest: 80,
            off_route: 82,
            join_excess_max: excess,
        }
    }

    /// Cells that never arrive come first, then whether every cell joins quickly, then the
    /// starts that go wrong, and only after them the worst join.
    #[test]
    fn rewards_rank_by_what_goes_wrong_before_the_worst_join() {
        let few = Failures {
            slow_joins: 1,
            poor_detours: 2,
            lost: 9,
        };
        let many = Failures {
            slow_joins: 0,
            poor_detours: 30,
            lost: 400,
        };
        let rank = Failures::rank;
        // Fewer failures win over a smaller worst join.
        assert!(rank(&quality(9, 100), &few) < rank(&quality(3, 100), &many));
        // A reward that behaves wins over one with fewer failures.
        assert!(rank(&quality(2, 100), &many) < rank(&quality(3, 100), &few));
        // A cell that never arrives loses to anything that arrives everywhere.
        assert!(rank(&quality(9, 100), &many) < rank(&quality(0, 99), &few));
        // Equal counts: fewer taught cells lost round blocks.
        let same_count = Failures {
            slow_joins: 3,
            poor_detours: 0,
            lost: 1,
        };
        assert!(rank(&quality(9, 100), &same_count) < rank(&quality(4, 100), &few));
    }
}
