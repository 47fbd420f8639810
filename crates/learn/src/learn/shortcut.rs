//! Routes that no position-only reward can make optimal, found combinatorially.
//!
//! If the route visits `s_a` and later `s_b` right beside it (`b ≥ a + 3`; `b − a` is odd on a
//! grid), then for every reward that depends on the cell alone the demonstrated way from `s_a`
//! is not the unique optimum. Proof: uniqueness needs `V(s_{a+1}) > V(s_b)` (else step straight
//! to `s_b`) and, at every cell of the excursion, that stepping back and forth is worse than
//! going on: `(1 − γ²)·V(s_{j+1}) > R(s_{j−1}) + γ·R(s_j)`. Pairing the excursion's cells
//! `(a+1, a+2), (a+3, a+4), …` gives `V(s_{a+2i−1}) < V(s_{a+2i+1})` for each pair, a chain that
//! ends in `V(s_{a+1}) < V(s_b)` — a contradiction. Conversely every route without such a
//! pair is optimal for some reward on the cells (reward 0 on the route, 1 at the destination,
//! a large penalty elsewhere), so this test decides realisability for the indicator basis.

use crate::grid::{Cell, Grid, Move};
use crate::route::Route;
use serde::Serialize;

/// The first place where a route passes right beside one of its own earlier cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Shortcut {
    /// Step of the earlier cell.
    pub from_step: usize,
    pub from: Cell,
    /// Step of the later cell, adjacent to the earlier one.
    pub to_step: usize,
    pub to: Cell,
}

impl Shortcut {
    /// A sentence for the user.
    pub fn explain(&self) -> String {
        format!(
            "the route passes {} at step {} and later {} at step {}, right beside it: from {} the \
             robot could step straight to {} and skip {} cells, and no reward that depends on the \
             position alone can make the longer way strictly better (every back-and-forth step \
             along the loop would then be worth more than going on). Rewards that also depend on \
             the direction of travel can (--reward directional), or teach the route with more \
             room between its legs.",
            self.from,
            self.from_step,
            self.to,
            self.to_step,
            self.from,
            self.to,
            self.to_step - self.from_step - 1
        )
    }
}

/// The first shortcut of the route (by the later step), if any.
pub fn find_shortcut(grid: &Grid, route: &Route) -> Option<Shortcut> {
    for (b, &cell) in route.cells().iter().enumerate() {
        for m in Move::ALL {
            let Some(n) = grid.neighbour(cell, m) else {
                continue;
            };
            let Some(a) = grid.index(n).and_then(|i| route.step_of_index(i)) else {
                continue;
            };
            if a + 1 < b {
                return Some(Shortcut {
                    from_step: a,
                    from: n,
                    to_step: b,
                    to: cell,
                });
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn route(g: &Grid, v: &[(u32, u32)]) -> Route {
        Route::new(g, v.iter().map(|&(c, r)| Cell::new(c, r)).collect()).unwrap()
    }

    #[test]
    fn a_u_turn_beside_itself_is_found() {
        let g = Grid::unit(4, 4).unwrap();
        let r = route(&g, &[(0, 0), (1, 0), (1, 1), (0, 1)]);
        let s = find_shortcut(&g, &r).unwrap();
        assert_eq!((s.from_step, s.to_step), (0, 3));
        assert!(s.explain().contains("step 0"));
    }

    #[test]
    fn an_l_and_a_staircase_have_none() {
        let g = Grid::unit(5, 5).unwrap();
        let l = route(&g, &[(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]);
        assert_eq!(find_shortcut(&g, &l), None);
        let stairs = route(&g, &[(0, 0), (1, 0), (1, 1), (2, 1), (2, 2), (3, 2)]);
        assert_eq!(find_shortcut(&g, &stairs), None);
    }
}
