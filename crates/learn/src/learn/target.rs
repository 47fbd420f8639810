//! The behaviour wanted off the route: join it as quickly as possible.
//!
//! A breadth-first search from all route cells gives every other cell its distance to the
//! route. The target move of an off-route cell steps to a neighbour one closer; among those,
//! to the one whose quickest way joins the route furthest along (so less of the route is left
//! to drive), then by the move order East, North, West, South. The learner asks the reward to
//! make these moves optimal as far as the basis allows.

use crate::grid::{Grid, NONE};
use crate::route::Route;
use std::collections::VecDeque;

/// Distance to the route and target move for every cell index (`u8::MAX` move on the route).
#[derive(Clone, Debug)]
pub struct JoinTargets {
    pub dist: Vec<u32>,
    pub target: Vec<u8>,
    /// The route step the target path joins at.
    pub joins_at: Vec<u32>,
}

impl JoinTargets {
    pub fn new(grid: &Grid, route: &Route, nbr: &[[u32; 4]]) -> JoinTargets {
        let n = grid.len();
        let mut dist = vec![u32::MAX; n];
        let mut joins_at = vec![0u32; n];
        let mut target = vec![u8::MAX; n];
        let mut queue = VecDeque::with_capacity(n);
        for (step, c) in route.cells().iter().enumerate() {
            if let Some(i) = grid.index(*c) {
                dist[i] = 0;
                joins_at[i] = step as u32;
                queue.push_back(i);
            }
        }
        while let Some(u) = queue.pop_front() {
            for &t in &nbr[u] {
                if t != NONE && dist[t as usize] == u32::MAX {
                    dist[t as usize] = dist[u] + 1;
                    queue.push_back(t as usize);
                }
            }
            if dist[u] > 0 {
                // All neighbours one closer are final (BFS order): pick the best of them.
                let mut best: Option<(u32, u8)> = None;
                for (a, &t) in nbr[u].iter().enumerate() {
                    if t != NONE && dist[t as usize] + 1 == dist[u] {
                        let j = joins_at[t as usize];
                        if best.is_none_or(|(bj, _)| j > bj) {
                            best = Some((j, a as u8));
                        }
                    }
                }
                if let Some((j, a)) = best {
                    joins_at[u] = j;
                    target[u] = a;
                }
            }
        }
        JoinTargets {
            dist,
            target,
            joins_at,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Cell, Move};

    #[test]
    fn targets_step_towards_the_route_and_prefer_later_joins() {
        let g = Grid::unit(4, 3).unwrap();
        let route = Route::new(
            &g,
            [(0, 0), (1, 0), (2, 0), (3, 0)]
                .map(|(c, r)| Cell::new(c, r))
                .to_vec(),
        )
        .unwrap();
        let t = JoinTargets::new(&g, &route, &g.neighbour_table());
        let i = |c, r| g.index(Cell::new(c, r)).unwrap();
        assert_eq!(t.dist[i(1, 2)], 2);
        assert_eq!(t.target[i(1, 1)], Move::South as u8);
        assert_eq!(t.joins_at[i(1, 1)], 1);
        // (1,2): both (1,1) and ... only (1,1) is one closer; it joins at step 1.
        assert_eq!(t.target[i(1, 2)], Move::South as u8);
        assert_eq!(t.target[i(0, 0)], u8::MAX);
    }
}
