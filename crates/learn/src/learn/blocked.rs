//! The blocked-step scenarios of shaping: each blocks one inner step of the route and plans
//! round it on the round's reward, to see where the plan leaves the virtual route (the way
//! round that keeps the most of the route). Every scenario is an independent re-plan of the
//! same reward, so with the [`Helper`] thread half of them run there, on a copy of the
//! planner, and the outcomes are merged in scenario order: the same outcomes, to the last
//! bit, as planning them one after the other.

use super::features::{Path, PathWalker};
use super::helper::Helper;
use crate::grid::{Grid, Move, NONE};
use crate::planner::Planner;
use crate::route::Route;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A blocked route step and the way round it that keeps the most of the route, as a virtual
/// route from the start to the destination.
#[derive(Clone, Debug)]
pub(super) struct Scenario {
    pub blocked: usize,
    /// Cell indices of the virtual route.
    pub cells: Vec<usize>,
    /// Position in `cells` of the route step where it rejoins (from there it is the route).
    pub rejoin: usize,
    /// Cells off the route before the rejoin.
    pub detour_len: usize,
    /// Route cells the way round keeps (the most any path can).
    pub keeps: usize,
    /// Route cells a blocked plan may lose beyond those and still count as going round well.
    pub may_lose: usize,
}

/// The scenarios, with what planning them needs of the problem, owned (the helper thread
/// holds them too). Dereferences to the list.
pub(super) struct Scenarios {
    list: Vec<Scenario>,
    grid: Grid,
    route: Route,
    /// Cell index of each route step.
    steps: Vec<usize>,
    nbr: Vec<[u32; 4]>,
}

impl std::ops::Deref for Scenarios {
    type Target = [Scenario];
    fn deref(&self) -> &[Scenario] {
        &self.list
    }
}

/// The next of `n` scenarios not yet taken, the last first: a scenario later on the route has
/// more cells upstream of its block to re-plan, and taking the longest first leaves short
/// ones at the end, so neither side waits long for the other.
fn take(next: &AtomicUsize, n: usize) -> Option<usize> {
    let k = next.fetch_add(1, Ordering::Relaxed);
    (k < n).then(|| n - 1 - k)
}

/// What the helper thread plans on, kept from round to round: a copy of the planner, its own
/// walker, the hints, and the outcomes it computed.
pub(super) struct Spare {
    planner: Planner,
    walker: PathWalker,
    hints: Vec<Vec<u8>>,
    done: Vec<(usize, Option<Outcome>)>,
}

/// What one scenario's plan showed.
pub(super) struct Outcome {
    /// Where the plan first leaves the virtual route (or, having followed it, turns back):
    /// the position, the move, and the path the blocked policy drives from the cell that
    /// move leads to.
    pub deviation: Option<(usize, Move, Option<Path>)>,
    pub reached: bool,
    /// The plan loses more route cells than the scenario allows.
    pub poor: bool,
}

impl Scenarios {
    pub(super) fn new(
        list: Vec<Scenario>,
        grid: Grid,
        route: Route,
        steps: Vec<usize>,
        nbr: Vec<[u32; 4]>,
    ) -> Scenarios {
        Scenarios {
            list,
            grid,
            route,
            steps,
            nbr,
        }
    }

    /// Plans every scenario on `planner`'s reward, each starting from its `hints` entry
    /// (the last round's blocked policy), which then holds this round's. With `helper`, the
    /// helper thread plans them too, on a copy of the planner: each side takes the next
    /// scenario not yet taken (see [`take`]). `None` for a scenario that cannot be planned
    /// (its hint then stays as it was).
    pub(super) fn plan_all(
        self: &Arc<Self>,
        planner: &mut Planner,
        walker: &mut PathWalker,
        hints: &mut [Vec<u8>],
        helper: Option<(&Helper, &mut Option<Box<Spare>>)>,
    ) -> Vec<Option<Outcome>> {
        let n = self.list.len();
        let mut out: Vec<Option<Outcome>> = (0..n).map(|_| None).collect();
        let next = Arc::new(AtomicUsize::new(0));
        let (helper, mut spare) = match helper {
            Some((h, spare)) if n >= 2 => (Some(h), Some(spare)),
            _ => (None, None),
        };
        let pending = helper.map(|h| {
            let (set, next) = (Arc::clone(self), Arc::clone(&next));
            // The copy of the planner and the hints go to the helper in the buffers of the
            // last round, and come back with the outcomes.
            let mut theirs = match spare.as_mut().and_then(|s| s.take()) {
                Some(mut kept) => {
                    kept.planner.clone_from(planner);
                    kept
                }
                None => Box::new(Spare {
                    planner: planner.clone(),
                    walker: PathWalker::new(set.grid.len()),
                    hints: Vec::new(),
                    done: Vec::new(),
                }),
            };
            theirs.hints.resize_with(n, Vec::new);
            for (to, from) in theirs.hints.iter_mut().zip(hints.iter()) {
                to.clone_from(from);
            }
            h.run(move || {
                let Spare {
                    planner,
                    walker,
                    hints,
                    done,
                } = &mut *theirs;
                done.clear();
                while let Some(i) = take(&next, n) {
                    let o = set.plan(i, planner, walker, &mut hints[i]);
                    done.push((i, o));
                }
                theirs
            })
        });
        let mut mine = vec![false; n];
        while let Some(i) = take(&next, n) {
            mine[i] = true;
            out[i] = self.plan(i, planner, walker, &mut hints[i]);
        }
        // If this thread planned them all (the helper had no core to run on meanwhile), its
        // job finds nothing left: it is not waited for (its copy of the planner is dropped
        // there, and the next round makes another).
        let all_mine = mine.iter().all(|&m| m);
        if let Some(pending) = pending.filter(|_| !all_mine) {
            match pending.wait() {
                Some(mut back) => {
                    for (i, o) in back.done.drain(..) {
                        out[i] = o;
                        std::mem::swap(&mut hints[i], &mut back.hints[i]);
                    }
                    if let Some(spare) = spare {
                        *spare = Some(back);
                    }
                }
                // The helper failed: plan its scenarios here.
                None => {
                    for i in (0..n).filter(|&i| !mine[i]) {
                        out[i] = self.plan(i, planner, walker, &mut hints[i]);
                    }
                }
            }
        }
        out
    }

    /// Plans scenario `i` on `planner`'s reward from `hint`, which then holds the blocked
    /// policy. `None` (and `hint` untouched) if it cannot be planned.
    fn plan(
        &self,
        i: usize,
        planner: &mut Planner,
        walker: &mut PathWalker,
        hint: &mut Vec<u8>,
    ) -> Option<Outcome> {
        let sc = &self.list[i];
        let (grid, route, steps) = (&self.grid, &self.route, &self.steps);
        let blocked = grid.cell(sc.blocked)?;
        // The last round's solution of this scenario starts the solve: the reward moved
        // little since, so few cells change their move (same optimum, fewer sweeps).
        let plan = planner
            .replan_hinted(route.start(), &[blocked], hint)
            .ok()?;
        let after = route
            .step_of_index(sc.cells[sc.rejoin])
            .map_or(steps.len(), |j| j + 1);
        let full = sc.cells.iter().chain(&steps[after..]).copied();
        let mut deviation = None;
        for (pos, (want, got)) in full.zip(plan.path.iter()).enumerate() {
            if Some(want) != grid.index(*got) {
                // `pos ≥ 1`: both start at the route's start.
                deviation = plan.path[pos - 1].move_to(*got).map(|m| (pos - 1, m));
                break;
            }
        }
        let (reached, last) = (plan.reached_goal, plan.path.len() - 1);
        let kept = plan
            .path
            .iter()
            .filter(|c| grid.index(**c).is_some_and(|i| route.contains_index(i)))
            .count();
        let poor = sc.keeps.saturating_sub(kept) > sc.may_lose;
        let last_cell = plan.path[last];
        if deviation.is_none() && !reached {
            // It followed the virtual route and then turned back onto itself.
            deviation = planner.next_move(last_cell).map(|m| (last, m));
        }
        let deviation = deviation.map(|(pos, m)| {
            // The path the blocked policy drives from where the deviating move leads (taken
            // now, while the planner holds this scenario's solution).
            let path = sc
                .cells
                .get(pos)
                .or_else(|| steps.last())
                .map(|&x| self.nbr[x][m.index()])
                .filter(|&y| y != NONE)
                .map(|y| walker.walk(&self.nbr, planner.policy(), y as usize));
            (pos, m, path)
        });
        hint.clear();
        hint.extend_from_slice(planner.policy());
        Some(Outcome {
            deviation,
            reached,
            poor,
        })
    }
}
