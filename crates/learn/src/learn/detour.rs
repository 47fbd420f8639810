//! Detours: how much of the taught route the plan keeps when a taught cell is blocked.

use crate::grid::{Cell, Grid, Move};
use crate::planner::Planner;
use crate::route::Route;
use serde::Serialize;
use std::collections::VecDeque;

/// The plan around one blocked taught cell.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Detour {
    /// The blocked cell and its step on the route.
    pub blocked: Cell,
    pub step: usize,
    pub reached_goal: bool,
    /// Taught cells on the planned path.
    pub kept: usize,
    /// The most taught cells a path can keep: leave the route as late and rejoin it as early
    /// as a way round over untaught cells allows (0 if the destination is cut off).
    pub best: usize,
}

/// For every taught cell strictly between start and destination: block it, plan from the
/// start, and compare the taught cells kept with the best single detour.
pub fn detours(planner: &mut Planner, grid: &Grid, route: &Route) -> Vec<Detour> {
    let cells = route.cells();
    let mut out = Vec::new();
    let inner = cells.len().saturating_sub(1);
    for (k, &b) in cells.iter().enumerate().take(inner).skip(1) {
        let best = best_single_detour(grid, route, k);
        let Ok(plan) = planner.replan(route.start(), &[b]) else {
            continue;
        };
        let kept = plan
            .path
            .iter()
            .filter(|c| grid.index(**c).is_some_and(|i| route.contains_index(i)))
            .count();
        out.push(Detour {
            blocked: b,
            step: k,
            reached_goal: plan.reached_goal,
            kept,
            best,
        });
    }
    // Leave the planner unblocked.
    let _ = planner.replan(route.start(), &[]);
    out
}

/// With route step `k` blocked: the most route cells a path from the start to the destination
/// keeps when it follows the route to some `s_i` (`i < k`), goes round over cells off the
/// route, and rejoins at some `s_j` (`j > k`) to follow it to the end: `(i + 1) + (T − j + 1)`.
pub fn best_single_detour(grid: &Grid, route: &Route, k: usize) -> usize {
    detour_path(grid, route, k).map_or(0, |d| (d.leave + 1) + (route.len() - d.rejoin))
}

/// A way round a blocked route step.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DetourPath {
    /// The route step left from.
    pub leave: usize,
    /// The cells off the route, in order.
    pub cells: Vec<Cell>,
    /// The route step rejoined at.
    pub rejoin: usize,
}

/// The detour round route step `k` that keeps the most route cells: leave as late as
/// possible, rejoin as early as possible from there, by a shortest way over off-route cells.
pub fn detour_path(grid: &Grid, route: &Route, k: usize) -> Option<DetourPath> {
    search_detour(grid, route, k, true)
}

/// [`detour_path`], with `prune` false trying every leave step (the tests' reference).
fn search_detour(grid: &Grid, route: &Route, k: usize, prune: bool) -> Option<DetourPath> {
    let cells = route.cells();
    let n = grid.len();
    let blocked = grid.index(*cells.get(k)?)?;
    let mut best: Option<(usize, DetourPath)> = None;
    let mut prev = vec![usize::MAX; n];
    let mut depth = vec![0u32; n];
    let mut queue = VecDeque::new();
    for i in (0..k).rev() {
        // Leaving at step `i` keeps at most `(i + 1) + (T − k − 1)` cells (rejoining right
        // after the block); once a way round kept that many, no earlier leave can keep more
        // (and an equal one would not replace it).
        if prune
            && best
                .as_ref()
                .is_some_and(|(b, _)| *b >= (i + 1) + (cells.len() - (k + 1)))
        {
            break;
        }
        prev.fill(usize::MAX);
        queue.clear();
        let si = grid.index(cells[i])?;
        prev[si] = si;
        queue.push_back(si);
        // Breadth-first over off-route cells; the first rejoin found is a shortest way, and
        // among equally short ones the earliest step is kept.
        let mut rejoin: Option<(usize, usize, u32)> = None; // (step, from cell, depth)
        depth[si] = 0;
        while let Some(u) = queue.pop_front() {
            if rejoin.is_some_and(|(_, _, d)| depth[u] >= d) {
                break;
            }
            let Some(cu) = grid.cell(u) else { continue };
            for m in Move::ALL {
                let Some(ni) = grid.neighbour(cu, m).and_then(|c| grid.index(c)) else {
                    continue;
                };
                if ni == blocked || prev[ni] != usize::MAX {
                    continue;
                }
                if let Some(j) = route.step_of_index(ni) {
                    if j > k && u != si && rejoin.is_none_or(|(rj, _, _)| j < rj) {
                        rejoin = Some((j, u, depth[u] + 1));
                    }
                    continue;
                }
                prev[ni] = u;
                depth[ni] = depth[u] + 1;
                queue.push_back(ni);
            }
        }
        let Some((j, from, _)) = rejoin else {
            continue;
        };
        let mut path = Vec::new();
        let mut u = from;
        while u != si {
            path.push(grid.cell(u)?);
            u = prev[u];
        }
        path.reverse();
        let kept = (i + 1) + (cells.len() - j);
        if best.as_ref().is_none_or(|(b, _)| kept > *b) {
            best = Some((
                kept,
                DetourPath {
                    leave: i,
                    cells: path,
                    rejoin: j,
                },
            ));
        }
    }
    best.map(|b| b.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::synth;

    /// Stopping at the first leave step that cannot be beaten gives the way round that trying
    /// every leave step gives, on random routes and every blocked step.
    #[test]
    fn pruned_search_finds_the_same_way_round() {
        let mut rng = SplitMix64::new(11);
        for _ in 0..60 {
            let g = Grid::unit(4 + rng.below(7) as u32, 4 + rng.below(7) as u32).unwrap();
            let route = Route::new(&g, synth::random_route(&g, 25, &mut rng)).unwrap();
            for k in 1..route.len().saturating_sub(1) {
                assert_eq!(
                    search_detour(&g, &route, k, true),
                    search_detour(&g, &route, k, false),
                    "step {k} of {:?}",
                    route.cells()
                );
            }
        }
    }
}
