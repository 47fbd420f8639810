//! The planner thread: owns the adopted model's planner and the blocked cells, answers the
//! control thread's plan requests in the buffer it sent (no allocation on either side), and
//! publishes every plan. Learning runs elsewhere, so a re-plan never waits behind it.
//!
//! The robot's own cell is treated as free even if `ctl block` named it (it is standing
//! there). If the learned policy does not reach the destination from the start around the
//! blocked cells but a path exists, the shortest such path is driven instead and a warning says
//! so; if no path exists, the destination is unreachable.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, SyncSender};

use super::convert;
use super::messages::{LoadedModel, PlannerMsg, ToIpc, WorkerReply};
use crate::control::mode::{ModelSource, PlanFailure};
use crate::control::{Cell, Grid};
use crate::diag::{self, EventKind};
use crate::learn::grid::Cell as LearnCell;
use crate::learn::planner::PlanError;

pub struct PlannerLinks {
    pub rx: Receiver<PlannerMsg>,
    pub control: SyncSender<WorkerReply>,
    pub ipc: SyncSender<ToIpc>,
}

struct State {
    grid: Grid,
    current: Option<Box<LoadedModel>>,
    learned: Option<Box<LoadedModel>>,
    loaded: Option<Box<LoadedModel>>,
    blocked: Vec<Cell>,
    revision: u32,
}

pub fn run(grid: Grid, links: PlannerLinks) {
    let mut s = State {
        grid,
        current: None,
        learned: None,
        loaded: None,
        blocked: Vec::new(),
        revision: 0,
    };
    while let Ok(msg) = links.rx.recv() {
        match msg {
            PlannerMsg::Model { source, model } => match source {
                ModelSource::Learned => s.learned = Some(model),
                ModelSource::Loaded => s.loaded = Some(model),
            },
            PlannerMsg::Adopt(source) => {
                let next = match source {
                    ModelSource::Learned => s.learned.take(),
                    ModelSource::Loaded => s.loaded.take(),
                };
                if next.is_some() {
                    s.current = next;
                    s.publish(&links, &[]);
                }
            }
            PlannerMsg::Block(c) => {
                if !s.blocked.contains(&c) {
                    s.blocked.push(c);
                }
                s.publish(&links, &[]);
            }
            PlannerMsg::Unblock(c) => {
                s.blocked.retain(|b| *b != c);
                s.publish(&links, &[]);
            }
            PlannerMsg::Plan {
                id,
                start,
                mut path,
            } => {
                let result = s.plan(start, &mut path, &links);
                if result.is_ok() {
                    s.publish(&links, &path);
                }
                if links
                    .control
                    .send(WorkerReply::Planned { id, path, result })
                    .is_err()
                {
                    return;
                }
            }
            PlannerMsg::Shutdown => return,
        }
    }
}

impl State {
    fn plan(
        &mut self,
        start: Cell,
        out: &mut Vec<Cell>,
        links: &PlannerLinks,
    ) -> Result<(), PlanFailure> {
        out.clear();
        let Some(m) = self.current.as_mut() else {
            return Err(PlanFailure::NoModel);
        };
        if !self.grid.contains(start) {
            return Err(PlanFailure::StartOutsideGrid);
        }
        let blocked: Vec<LearnCell> = self
            .blocked
            .iter()
            .filter(|c| **c != start)
            .map(|c| convert::cell_to_learn(*c))
            .collect();
        let plan = match m.planner.replan(convert::cell_to_learn(start), &blocked) {
            Ok(p) => p,
            Err(PlanError::StartOutside(_)) => return Err(PlanFailure::StartOutsideGrid),
            Err(_) => return Err(PlanFailure::Unreachable),
        };
        if plan.reached_goal {
            for &c in plan.path {
                out.push(convert::cell_from_learn(c).ok_or(PlanFailure::StartOutsideGrid)?);
            }
            return Ok(());
        }
        let goal = m.info.destination;
        if !shortest_path(&self.grid, start, goal, &self.blocked, out) {
            return Err(PlanFailure::Unreachable);
        }
        let _ = links.ipc.send(ToIpc::Text {
            kind: EventKind::Warning,
            text: format!(
                "the learned policy does not reach the destination {goal} from {start} around the \
                 blocked cells; driving the shortest path ({} cells) instead",
                out.len()
            ),
        });
        Ok(())
    }

    fn publish(&mut self, links: &PlannerLinks, path: &[Cell]) {
        self.revision = self.revision.wrapping_add(1);
        let (destination, taught) = match &self.current {
            Some(m) => (
                Some(convert::cell_to_diag(m.info.destination)),
                m.model
                    .demo_cells
                    .iter()
                    .filter_map(|c| convert::cell_from_learn(*c))
                    .map(convert::cell_to_diag)
                    .collect(),
            ),
            None => (None, Vec::new()),
        };
        let plan = diag::Plan {
            grid: Some(convert::grid_size(&self.grid)),
            revision: self.revision,
            path: path.iter().map(|c| convert::cell_to_diag(*c)).collect(),
            blocked: self
                .blocked
                .iter()
                .map(|c| convert::cell_to_diag(*c))
                .collect(),
            destination,
            taught,
        };
        let _ = links.ipc.send(ToIpc::Plan(plan));
    }
}

/// Breadth-first shortest 4-connected path from `start` to `goal` avoiding `blocked` (the start
/// itself is free); written into `out`. False when there is none.
pub fn shortest_path(
    grid: &Grid,
    start: Cell,
    goal: Cell,
    blocked: &[Cell],
    out: &mut Vec<Cell>,
) -> bool {
    out.clear();
    let (Some(s), Some(g)) = (grid.index(start), grid.index(goal)) else {
        return false;
    };
    let nx = usize::from(grid.nx());
    let mut prev = vec![usize::MAX; grid.len()];
    let mut free = vec![true; grid.len()];
    for b in blocked {
        if let Some(i) = grid.index(*b) {
            free[i] = false;
        }
    }
    free[s] = true;
    if !free[g] {
        return false;
    }
    prev[s] = s;
    let mut queue = VecDeque::from([s]);
    while let Some(i) = queue.pop_front() {
        if i == g {
            break;
        }
        let (col, row) = (i % nx, i / nx);
        let mut next = [None; 4];
        if col + 1 < nx {
            next[0] = Some(i + 1);
        }
        if col > 0 {
            next[1] = Some(i - 1);
        }
        if row + 1 < usize::from(grid.ny()) {
            next[2] = Some(i + nx);
        }
        if row > 0 {
            next[3] = Some(i - nx);
        }
        for j in next.into_iter().flatten() {
            if free[j] && prev[j] == usize::MAX {
                prev[j] = i;
                queue.push_back(j);
            }
        }
    }
    if prev[g] == usize::MAX {
        return false;
    }
    let mut i = g;
    loop {
        // In range: indices come from the grid.
        out.push(Cell::new((i % nx) as u16, (i / nx) as u16));
        if i == s {
            break;
        }
        i = prev[i];
    }
    out.reverse();
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortest_path_goes_around_blocks_and_knows_when_there_is_none() {
        let g = Grid::new(0.0, 0.0, 3.0, 3.0, 3, 3).unwrap();
        let mut out = Vec::new();
        assert!(shortest_path(
            &g,
            Cell::new(0, 0),
            Cell::new(2, 0),
            &[Cell::new(1, 0)],
            &mut out
        ));
        assert_eq!(out.len(), 5);
        assert!(out.windows(2).all(|w| w[0].is_neighbour(w[1])));
        assert!(!out.contains(&Cell::new(1, 0)));
        let wall = [Cell::new(1, 0), Cell::new(1, 1), Cell::new(1, 2)];
        assert!(!shortest_path(
            &g,
            Cell::new(0, 0),
            Cell::new(2, 0),
            &wall,
            &mut out
        ));
    }
}
