//! Optimal policy for a reward on the grid, and the route it drives from a start cell.
//!
//! The MDP: states are the cells; from a free cell the actions are the moves to the free
//! neighbours (a move off the grid or into a blocked cell is voided); the destination is
//! absorbing. Rewards and values follow [`crate::reward`]'s convention.
//!
//! **Solver.** Policy iteration with exact evaluation: a deterministic policy is a functional
//! graph (each cell has one successor), so its values are computed exactly in O(cells) — cycle
//! values in closed form, then back-substitution along the trees feeding them. Improvement
//! switches a cell's action only when it gains more than the tolerance, so it terminates. The
//! optimum of the unblocked grid is computed once; a re-plan starts from it and solves only the
//! cells whose optimal path ran through a newly blocked cell. Every other cell keeps its path,
//! so its value cannot rise (blocking only removes options) nor fall (its path is still
//! there): its value and move stay, exactly, and a re-plan typically needs a few sweeps over
//! the cells upstream of the block.
//!
//! **Tie-break.** Among the moves whose value is within `TIE·scale` of the best (`scale` =
//! largest |reward| / (1 − γ), `TIE` = 1e-10), the first in the order East, North, West, South.
//!
//! **No allocation after construction.** Every buffer is sized in [`Planner::new`]; a re-plan
//! only writes into them, so it may run on a control thread.

use crate::grid::{Cell, Grid, Move, NONE};
use crate::reward::RewardTable;
use std::fmt;

/// Relative tolerance for ties and for "improves".
pub const TIE: f64 = 1e-10;

const STAY: u8 = 4;
const NO_ACTION: u8 = 5;

/// Why a plan was not made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlanError {
    /// The start cell is not on the grid.
    StartOutside(Cell),
    /// The start cell is blocked.
    StartBlocked(Cell),
    /// A blocked cell is not on the grid.
    BlockedOutside(Cell),
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanError::StartOutside(c) => write!(f, "start cell {c} is outside the grid"),
            PlanError::StartBlocked(c) => write!(f, "start cell {c} is blocked"),
            PlanError::BlockedOutside(c) => write!(f, "blocked cell {c} is outside the grid"),
        }
    }
}

impl std::error::Error for PlanError {}

/// A plan borrowed from the planner's buffers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanRef<'a> {
    /// Cells from the start; ends at the destination when `reached_goal`, otherwise where the
    /// policy starts to repeat itself (or where it cannot move).
    pub path: &'a [Cell],
    pub reached_goal: bool,
}

/// An owned plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    pub path: Vec<Cell>,
    pub reached_goal: bool,
}

/// Optimal-policy planner for one reward, re-usable for any start and set of blocked cells.
#[derive(Debug)]
pub struct Planner {
    grid: Grid,
    nbr: Vec<[u32; 4]>,
    rewards: RewardTable,
    gamma: f64,
    goal: usize,
    tol: f64,
    base_v: Vec<f64>,
    base_pol: Vec<u8>,
    v: Vec<f64>,
    pol: Vec<u8>,
    blocked: Vec<bool>,
    /// `nbr` with every move into a blocked cell voided ([`NONE`]): the moves possible now,
    /// one load each in the solver's inner loops.
    open: Vec<[u32; 4]>,
    /// The cells `open` has voided moves into, to restore them at the next block.
    voided: Vec<u32>,
    /// Whether `v`/`pol` hold a solution with `blocked` (false: use the base solution).
    use_work: bool,
    state: Vec<u8>,
    stack: Vec<u32>,
    seen: Vec<u32>,
    seen_stamp: u32,
    path: Vec<Cell>,
    sweeps: u32,
    /// The cells being solved, by index: all of them for the unblocked grid, those whose
    /// unblocked path runs through a blocked cell for a re-plan.
    active: Vec<u32>,
    /// The tie-broken best move of each active cell in the last improvement sweep.
    tie: Vec<u8>,
    /// The unblocked policy's tree upside down: the cells whose move leads into cell `t`
    /// are `feeders[feeders_at[t]..feeders_at[t + 1]]`, in move order from `t`. Built with
    /// each base solution, so a re-plan finds the cells upstream of a block without looking
    /// at every neighbour's move.
    feeders_at: Vec<u32>,
    feeders: Vec<u32>,
}

impl Clone for Planner {
    fn clone(&self) -> Planner {
        let mut p = Planner {
            grid: self.grid,
            nbr: Vec::new(),
            rewards: RewardTable {
                moves: Vec::new(),
                stay: Vec::new(),
            },
            gamma: self.gamma,
            goal: self.goal,
            tol: self.tol,
            base_v: Vec::new(),
            base_pol: Vec::new(),
            v: Vec::new(),
            pol: Vec::new(),
            blocked: Vec::new(),
            open: Vec::new(),
            voided: Vec::new(),
            use_work: self.use_work,
            state: Vec::new(),
            stack: Vec::new(),
            seen: Vec::new(),
            seen_stamp: self.seen_stamp,
            path: Vec::new(),
            sweeps: self.sweeps,
            active: Vec::new(),
            tie: Vec::new(),
            feeders_at: Vec::new(),
            feeders: Vec::new(),
        };
        p.clone_from(self);
        p
    }

    /// Into the buffers already there (a planner copied round after round allocates once).
    fn clone_from(&mut self, source: &Planner) {
        // Every field by name, so that a new one cannot be forgotten here.
        let Planner {
            grid,
            nbr,
            rewards,
            gamma,
            goal,
            tol,
            base_v,
            base_pol,
            v,
            pol,
            blocked,
            open,
            voided,
            use_work,
            state,
            stack,
            seen,
            seen_stamp,
            path,
            sweeps,
            active,
            tie,
            feeders_at,
            feeders,
        } = source;
        self.grid = *grid;
        self.nbr.clone_from(nbr);
        self.rewards.moves.clone_from(&rewards.moves);
        self.rewards.stay.clone_from(&rewards.stay);
        self.gamma = *gamma;
        self.goal = *goal;
        self.tol = *tol;
        self.base_v.clone_from(base_v);
        self.base_pol.clone_from(base_pol);
        self.v.clone_from(v);
        self.pol.clone_from(pol);
        self.blocked.clone_from(blocked);
        self.open.clone_from(open);
        self.voided.clone_from(voided);
        self.use_work = *use_work;
        self.state.clone_from(state);
        self.stack.clone_from(stack);
        self.seen.clone_from(seen);
        self.seen_stamp = *seen_stamp;
        self.path.clone_from(path);
        self.sweeps = *sweeps;
        self.active.clone_from(active);
        self.tie.clone_from(tie);
        self.feeders_at.clone_from(feeders_at);
        self.feeders.clone_from(feeders);
    }
}

impl Planner {
    /// Builds the planner and solves the unblocked grid. `rewards` must have one entry per cell
    /// (four per cell for moves); `goal` is a cell of `grid`; `gamma` in `[0, 1)`.
    /// Inputs that break these are clamped rather than trusted: a planner never panics.
    pub fn new(grid: Grid, rewards: RewardTable, gamma: f64, goal: Cell) -> Planner {
        let n = grid.len();
        let gamma = if gamma.is_finite() {
            gamma.clamp(0.0, 0.999_999)
        } else {
            0.9
        };
        let goal = grid.index(goal).unwrap_or(0);
        let mut p = Planner {
            grid,
            nbr: grid.neighbour_table(),
            rewards: RewardTable {
                moves: Vec::new(),
                stay: Vec::new(),
            },
            gamma,
            goal,
            tol: 0.0,
            base_v: vec![0.0; n],
            base_pol: vec![NO_ACTION; n],
            v: vec![0.0; n],
            pol: vec![NO_ACTION; n],
            blocked: vec![false; n],
            open: grid.neighbour_table(),
            voided: Vec::with_capacity(n),
            use_work: false,
            state: vec![0; n],
            stack: Vec::with_capacity(n),
            seen: vec![0; n],
            seen_stamp: 0,
            path: Vec::with_capacity(n + 1),
            sweeps: 0,
            active: Vec::with_capacity(n),
            tie: vec![NO_ACTION; n],
            feeders_at: vec![0; n + 1],
            feeders: vec![0; n],
        };
        p.install(rewards);
        // Start from the greedy policy for the immediate reward, then iterate to the optimum.
        for s in 0..n {
            p.pol[s] = p.greedy_initial(s);
        }
        p.solve_base();
        p
    }

    /// Replaces the reward and solves the unblocked grid again, starting from the previous
    /// optimum (cheap when the reward changed little). Reuses every buffer.
    pub fn set_rewards(&mut self, rewards: RewardTable) {
        self.install(rewards);
        self.pol.copy_from_slice(&self.base_pol);
        self.solve_base();
    }

    fn install(&mut self, mut rewards: RewardTable) {
        let n = self.grid.len();
        rewards.moves.resize(4 * n, 0.0);
        rewards.stay.resize(n, 0.0);
        for r in rewards.moves.iter_mut().chain(rewards.stay.iter_mut()) {
            if !r.is_finite() {
                *r = 0.0;
            }
        }
        let scale = rewards.max_abs() / (1.0 - self.gamma);
        self.tol = TIE * scale.max(f64::MIN_POSITIVE);
        self.rewards = rewards;
    }

    fn solve_base(&mut self) {
        self.clear_blocked();
        self.use_work = false;
        self.active.clear();
        self.active.extend(0..self.grid.len() as u32);
        self.iterate();
        self.base_v.copy_from_slice(&self.v);
        self.base_pol.copy_from_slice(&self.pol);
        self.index_feeders();
    }

    /// Rebuilds `feeders` from the base policy (every cell has one move, so there are at
    /// most as many feeders as cells; the goal feeds nothing).
    fn index_feeders(&mut self) {
        let mut k = 0;
        for t in 0..self.grid.len() {
            self.feeders_at[t] = k as u32;
            for a in 0..4 {
                let s = self.nbr[t][a];
                if s == NONE || s as usize == self.goal {
                    continue;
                }
                let m = self.base_pol[s as usize];
                if m < 4 && self.nbr[s as usize][m as usize] == t as u32 && k < self.feeders.len() {
                    self.feeders[k] = s;
                    k += 1;
                }
            }
        }
        self.feeders_at[self.grid.len()] = k as u32;
    }

    /// The neighbour table (cell index → neighbour per move, [`NONE`] off the grid).
    pub fn neighbours(&self) -> &[[u32; 4]] {
        &self.nbr
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    pub fn goal(&self) -> Cell {
        // The goal index was validated (or clamped) in `new`.
        self.grid.cell(self.goal).unwrap_or(Cell::new(0, 0))
    }

    pub fn rewards(&self) -> &RewardTable {
        &self.rewards
    }

    /// Policy-improvement sweeps of the last solve (a measure of its work).
    pub fn last_sweeps(&self) -> u32 {
        self.sweeps
    }

    /// Plans from `start` with the given cells blocked (moves into them are voided), starting
    /// from the unblocked optimum. Allocates nothing.
    pub fn replan(&mut self, start: Cell, blocked: &[Cell]) -> Result<PlanRef<'_>, PlanError> {
        let s = self.start_index(start, blocked)?;
        self.set_blocked(blocked);
        Ok(self.rollout(s))
    }

    /// Like [`Planner::replan`], but the cells to solve start from the moves of `hint` (a
    /// policy by cell index, e.g. this block's solution under a reward close to this one)
    /// where those are still possible. The answer is the same optimum — policy iteration ends
    /// only at a policy greedy for its own exact values — reached in fewer sweeps when the hint
    /// is good. A hint of the wrong length is ignored.
    pub fn replan_hinted(
        &mut self,
        start: Cell,
        blocked: &[Cell],
        hint: &[u8],
    ) -> Result<PlanRef<'_>, PlanError> {
        let s = self.start_index(start, blocked)?;
        let hint = (hint.len() == self.grid.len()).then_some(hint);
        self.set_blocked_from(blocked, hint);
        Ok(self.rollout(s))
    }

    /// The start's cell index, if the start and the blocked cells are a plan's inputs.
    fn start_index(&self, start: Cell, blocked: &[Cell]) -> Result<usize, PlanError> {
        let s = self
            .grid
            .index(start)
            .ok_or(PlanError::StartOutside(start))?;
        if let Some(&b) = blocked.iter().find(|b| !self.grid.contains(**b)) {
            return Err(PlanError::BlockedOutside(b));
        }
        if blocked.contains(&start) {
            return Err(PlanError::StartBlocked(start));
        }
        Ok(s)
    }

    /// Like [`Planner::replan`] but copies the path into `out` (cleared first); returns whether
    /// the destination was reached. Allocates only if `out` lacks capacity.
    pub fn replan_into(
        &mut self,
        start: Cell,
        blocked: &[Cell],
        out: &mut Vec<Cell>,
    ) -> Result<bool, PlanError> {
        let plan = self.replan(start, blocked)?;
        out.clear();
        out.extend_from_slice(plan.path);
        Ok(plan.reached_goal)
    }

    /// The route from `start` under the current solution (the last `replan`'s blocked cells),
    /// without solving again.
    pub fn route_from(&mut self, start: Cell) -> Option<PlanRef<'_>> {
        let s = self.grid.index(start)?;
        if self.blocked[s] && self.use_work {
            return None;
        }
        Some(self.rollout(s))
    }

    /// The move the current solution takes from `cell` (`None` at the destination, in a
    /// blocked cell, or where no move is possible).
    pub fn next_move(&self, cell: Cell) -> Option<Move> {
        let s = self.grid.index(cell)?;
        Move::from_index(self.policy()[s] as usize)
    }

    /// The optimal value of `cell` under the current solution.
    pub fn value(&self, cell: Cell) -> Option<f64> {
        let s = self.grid.index(cell)?;
        Some(self.values()[s])
    }

    /// Values of the current solution, by cell index.
    pub fn values(&self) -> &[f64] {
        if self.use_work { &self.v } else { &self.base_v }
    }

    /// Per cell index, the move code of the current solution (0..4 = [`Move`] index,
    /// 4 = stay at the destination, 5 = none).
    pub fn policy(&self) -> &[u8] {
        if self.use_work {
            &self.pol
        } else {
            &self.base_pol
        }
    }

    /// The value of taking move `m` from `cell` under the current solution (`None` if voided).
    pub fn q_value(&self, cell: Cell, m: Move) -> Option<f64> {
        let s = self.grid.index(cell)?;
        let t = self.target(s, m.index())?;
        Some(self.rewards.moves[4 * s + m.index()] + self.gamma * self.values()[t])
    }

    /// For every cell index: whether the current policy leads from it to the destination.
    /// Writes into `out` (resized to the number of cells).
    pub fn reaches_goal(&mut self, out: &mut Vec<bool>) {
        let n = self.grid.len();
        out.clear();
        out.resize(n, false);
        // 0 unknown, 1 on the current walk, 2 resolved.
        self.state.fill(0);
        for s in 0..n {
            if self.state[s] != 0 {
                continue;
            }
            self.stack.clear();
            let mut u = s;
            let reach;
            loop {
                if self.state[u] == 2 {
                    reach = out[u];
                    break;
                }
                if self.state[u] == 1 || self.is_blocked(u) {
                    reach = false;
                    break;
                }
                if u == self.goal {
                    reach = true;
                    self.state[u] = 2;
                    out[u] = true;
                    break;
                }
                self.state[u] = 1;
                self.stack.push(u as u32);
                match self.successor_of(u) {
                    Some(w) if w != u => u = w,
                    _ => {
                        reach = false;
                        break;
                    }
                }
            }
            while let Some(w) = self.stack.pop() {
                self.state[w as usize] = 2;
                out[w as usize] = reach;
            }
        }
    }

    fn is_blocked(&self, s: usize) -> bool {
        self.use_work && self.blocked[s]
    }

    fn successor_of(&self, s: usize) -> Option<usize> {
        let a = self.policy()[s];
        if a < 4 {
            let t = self.nbr[s][a as usize];
            (t != NONE).then_some(t as usize)
        } else {
            Some(s)
        }
    }

    /// No cell blocked: `blocked` all false, `open` = `nbr`.
    fn clear_blocked(&mut self) {
        for i in 0..self.voided.len() {
            let b = self.voided[i] as usize;
            self.blocked[b] = false;
            for a in 0..4 {
                let t = self.nbr[b][a];
                if t != NONE {
                    self.open[t as usize] = self.nbr[t as usize];
                }
            }
        }
        self.voided.clear();
    }

    fn set_blocked(&mut self, blocked: &[Cell]) {
        self.set_blocked_from(blocked, None);
    }

    /// [`Planner::set_blocked`], the cells to solve starting from `hint`'s moves if given.
    fn set_blocked_from(&mut self, blocked: &[Cell], hint: Option<&[u8]>) {
        self.clear_blocked();
        for &b in blocked {
            if let Some(i) = self.grid.index(b) {
                if self.blocked[i] {
                    continue;
                }
                self.blocked[i] = true;
                self.voided.push(i as u32);
                for a in 0..4 {
                    let t = self.nbr[i][a];
                    if t != NONE {
                        for m in self.open[t as usize].iter_mut() {
                            if *m == i as u32 {
                                // The move from `t` into `i`.
                                *m = NONE;
                            }
                        }
                    }
                }
            }
        }
        if blocked.is_empty() {
            self.use_work = false;
            self.sweeps = 0;
            return;
        }
        self.use_work = true;
        self.v.copy_from_slice(&self.base_v);
        self.pol.copy_from_slice(&self.base_pol);
        self.mark_upstream();
        // Warm start on the cells to solve: keep every action that is still possible, replace
        // the others by the best available move under the unblocked values.
        for i in 0..self.active.len() {
            let s = self.active[i] as usize;
            let keep = hint.map_or(self.base_pol[s], |h| h[s]);
            if keep < 4 && self.target(s, keep as usize).is_some() {
                self.pol[s] = keep;
            } else {
                self.pol[s] = self.best_action(s).0;
            }
        }
        // `voided` lists the blocked cells: no pass over the whole grid.
        for &b in &self.voided {
            let s = b as usize;
            // A blocked cell has no move; its value is that of staying (never read by a
            // plan: every move into it is voided).
            self.pol[s] = NO_ACTION;
            self.v[s] = self.rewards.stay[s] / (1.0 - self.gamma);
        }
        self.iterate();
    }

    /// The re-plan of [`Planner::set_blocked`] solving every free cell, not only those
    /// upstream of the block: the reference it must agree with.
    #[cfg(test)]
    fn set_blocked_solving_all(&mut self, blocked: &[Cell]) {
        self.set_blocked(blocked);
        self.v.copy_from_slice(&self.base_v);
        self.active.clear();
        for s in 0..self.grid.len() {
            let keep = self.base_pol[s];
            if self.blocked[s] {
                // Not solved (as in a re-plan): no move, the value of staying.
                self.pol[s] = NO_ACTION;
                self.v[s] = self.rewards.stay[s] / (1.0 - self.gamma);
                continue;
            }
            self.pol[s] = if s == self.goal {
                STAY
            } else if keep < 4 && self.target(s, keep as usize).is_some() {
                keep
            } else {
                self.best_action(s).0
            };
            // As before the upstream restriction: every free cell evaluated and improved.
            self.active.push(s as u32);
        }
        self.iterate();
    }

    /// `active` := the free cells whose unblocked optimal path runs into a blocked cell (the
    /// only ones whose value or move can change): a breadth-first search from the blocked
    /// cells up the unblocked policy's tree, so each cell comes after the one its path
    /// continues to — the order in which improvement sees the new values soonest.
    fn mark_upstream(&mut self) {
        self.active.clear();
        // `state`: 1 seen (a blocked cell is never a feeder). `voided` lists the blocked
        // cells.
        self.state.fill(0);
        for i in 0..self.voided.len() {
            self.state[self.voided[i] as usize] = 1;
        }
        // The blocked cells seed the search, in index order; the cells found go to
        // `active`, which is also its queue. (One blocked cell, the usual re-plan: `voided`
        // is that order.)
        if let [b] = self.voided[..] {
            self.push_feeders(b as usize);
        } else {
            for s in 0..self.grid.len() {
                if self.blocked[s] {
                    self.push_feeders(s);
                }
            }
        }
        let mut head = 0;
        while head < self.active.len() {
            let t = self.active[head] as usize;
            head += 1;
            self.push_feeders(t);
        }
    }

    /// Appends to `active` the unseen free cells whose unblocked move leads into `t`.
    #[inline(always)]
    fn push_feeders(&mut self, t: usize) {
        let (from, to) = (self.feeders_at[t] as usize, self.feeders_at[t + 1] as usize);
        for &s in &self.feeders[from..to] {
            if self.state[s as usize] == 0 {
                self.state[s as usize] = 1;
                self.active.push(s);
            }
        }
    }

    /// The cell index reached by move `a` from `s`, if the move is possible.
    #[inline]
    fn target(&self, s: usize, a: usize) -> Option<usize> {
        let t = self.open[s][a];
        (t != NONE).then_some(t as usize)
    }

    fn greedy_initial(&self, s: usize) -> u8 {
        if s == self.goal {
            return STAY;
        }
        let mut best = NO_ACTION;
        let mut best_r = f64::NEG_INFINITY;
        for a in 0..4 {
            if let Some(t) = self.target(s, a) {
                let r = self.rewards.stay[t];
                if r > best_r {
                    best_r = r;
                    best = a as u8;
                }
            }
        }
        best
    }

    /// Best action at `s` under `self.v`, with the tie-break: `(action, q)`.
    #[inline]
    fn best_action(&self, s: usize) -> (u8, f64) {
        let (a, q, _) = self.best_action_and_q(s, NO_ACTION);
        (a, q)
    }

    /// [`Planner::best_action`], and the value of move `cur` (−∞ if it is not a possible
    /// move): the improvement sweep needs both, and they share every load.
    #[inline]
    fn best_action_and_q(&self, s: usize, cur: u8) -> (u8, f64, f64) {
        let nb = self.open[s];
        let (v, g) = (&self.v[..], self.gamma);
        // Fixed-size views: one bounds check for the four rewards.
        let r: [f64; 4] = match self.rewards.moves.get(4 * s..4 * s + 4) {
            Some(&[a, b, c, d]) => [a, b, c, d],
            _ => [0.0; 4],
        };
        let mut qs = [f64::NEG_INFINITY; 4];
        for a in 0..4 {
            if let Some(&vt) = v.get(nb[a] as usize) {
                // (`NONE` is past every index. Rewards are finite — `install` makes them
                // so — and so is every q.)
                qs[a] = r[a] + g * vt;
            }
        }
        // Plain comparisons, not `f64::max`: no q is NaN, so its NaN handling (three extra
        // instructions per pair) buys nothing; the largest is the same number (a signed zero
        // aside, which the floor below does not tell apart).
        let hi = |a: f64, b: f64| if a < b { b } else { a };
        let max = hi(hi(qs[0], qs[1]), hi(qs[2], qs[3]));
        let cur_q = if cur < 4 {
            qs[cur as usize]
        } else {
            f64::NEG_INFINITY
        };
        if max == f64::NEG_INFINITY {
            return (NO_ACTION, self.rewards.stay[s] + g * v[s], cur_q);
        }
        let floor = max - self.tol;
        let a = qs.iter().position(|q| *q >= floor).unwrap_or(0);
        (a as u8, qs[a], cur_q)
    }

    /// Policy iteration on `self.pol`/`self.v` over the `active` cells (the others' values
    /// are final; a blocked cell is never active) until no cell improves. The improvement
    /// sweep writes each cell's new value as it goes (Gauss–Seidel), so a cell later in the
    /// sweep — upstream, in a re-plan's order — sees the change at once: about half the
    /// sweeps. It still ends only on a sweep that changes nothing, right after an exact
    /// evaluation, so the policy is greedy for its own exact values: optimal.
    fn iterate(&mut self) {
        let n = self.grid.len();
        // Each improving sweep raises the value of at least one cell by more than the
        // tolerance; the cap only guards against floating-point pathologies.
        let cap = 4 * n as u32 + 64;
        self.sweeps = 0;
        loop {
            self.evaluate();
            self.sweeps += 1;
            let mut changed = false;
            for i in 0..self.active.len() {
                let s = self.active[i] as usize;
                debug_assert!(!self.blocked[s], "a blocked cell is never solved");
                if s == self.goal {
                    continue;
                }
                let cur = self.pol[s];
                let (a, q, cur_q) = self.best_action_and_q(s, cur);
                self.tie[s] = a;
                if a != cur && q > cur_q + self.tol {
                    self.pol[s] = a;
                    changed = true;
                    self.v[s] = q;
                } else if cur_q.is_finite() {
                    self.v[s] = cur_q;
                }
            }
            if !changed {
                // A sweep that changed nothing saw the exact values throughout (each cell's
                // own is written back unchanged), so the moves it chose are the documented
                // tie-break of the converged values. (A cell outside `active` already has
                // it: its own move's value is unchanged and its others' can only have fallen.)
                for i in 0..self.active.len() {
                    let s = self.active[i] as usize;
                    if s != self.goal {
                        self.pol[s] = self.tie[s];
                    }
                }
                return;
            }
            if self.sweeps >= cap {
                break;
            }
        }
        // Stopped by the cap: apply the tie-break to the values as they are.
        self.evaluate();
        for i in 0..self.active.len() {
            let s = self.active[i] as usize;
            if s != self.goal {
                self.pol[s] = self.best_action(s).0;
            }
        }
    }

    /// Exact values of the deterministic policy `self.pol` into `self.v` for the `active`
    /// cells (the others' values are taken as they are).
    fn evaluate(&mut self) {
        let g = self.gamma;
        // The fields apart, as plain slices: the loops below then keep them in registers
        // instead of reloading them through `self` after every store.
        let Planner {
            state,
            active,
            stack,
            pol,
            nbr,
            rewards,
            v,
            ..
        } = self;
        let step = StepOf {
            pol,
            nbr,
            moves: &rewards.moves,
            stay: &rewards.stay,
        };
        // 0 to evaluate, 1 on the current walk, 2 known.
        state.fill(2);
        for &s in active.iter() {
            state[s as usize] = 0;
        }
        for &s0 in active.iter() {
            let s0 = s0 as usize;
            if state[s0] != 0 {
                continue;
            }
            // Most cells come after the one their move leads to (a re-plan's order is up
            // the tree): their value follows at once, without a walk.
            let (r, next) = step.of(s0);
            if state[next] == 2 {
                v[s0] = r + g * v[next];
                state[s0] = 2;
                continue;
            }
            stack.clear();
            let mut u = s0;
            while state[u] == 0 {
                state[u] = 1;
                stack.push(u as u32);
                u = step.of(u).1;
            }
            if state[u] == 1 {
                // `u` closes a cycle: it is on the stack. Its value in closed form, then the
                // rest of the cycle backwards.
                let p = stack.iter().rposition(|&w| w as usize == u).unwrap_or(0);
                let len = stack.len() - p;
                let mut sum = 0.0;
                let mut disc = 1.0;
                for i in 0..len {
                    let w = stack[p + i] as usize;
                    sum += disc * step.of(w).0;
                    disc *= g;
                }
                v[u] = sum / (1.0 - disc);
                for i in (1..len).rev() {
                    let w = stack[p + i] as usize;
                    let (r, next) = step.of(w);
                    v[w] = r + g * v[next];
                    state[w] = 2;
                }
                state[u] = 2;
                stack.truncate(p);
            }
            while let Some(w) = stack.pop() {
                let w = w as usize;
                let (r, next) = step.of(w);
                v[w] = r + g * v[next];
                state[w] = 2;
            }
        }
    }

    /// Follows the current policy from cell index `s`.
    fn rollout(&mut self, s: usize) -> PlanRef<'_> {
        self.seen_stamp = self.seen_stamp.wrapping_add(1);
        if self.seen_stamp == 0 {
            self.seen.fill(0);
            self.seen_stamp = 1;
        }
        let stamp = self.seen_stamp;
        self.path.clear();
        let mut u = s;
        let mut reached = false;
        loop {
            if self.seen[u] == stamp {
                break;
            }
            self.seen[u] = stamp;
            if let Some(c) = self.grid.cell(u) {
                self.path.push(c);
            }
            if u == self.goal {
                reached = true;
                break;
            }
            match self.successor_of(u) {
                Some(w) if w != u => u = w,
                _ => break,
            }
        }
        PlanRef {
            path: &self.path,
            reached_goal: reached,
        }
    }
}

/// The current move's reward and the cell it leads to (staying where the move is not
/// possible; one load of the move for both), read from borrowed fields of a planner.
struct StepOf<'a> {
    pol: &'a [u8],
    nbr: &'a [[u32; 4]],
    moves: &'a [f64],
    stay: &'a [f64],
}

impl StepOf<'_> {
    #[inline]
    fn of(&self, s: usize) -> (f64, usize) {
        let a = self.pol[s];
        if a < 4 {
            let t = self.nbr[s][a as usize];
            if t != NONE {
                return (self.moves[4 * s + a as usize], t as usize);
            }
        }
        (self.stay[s], s)
    }
}

/// Convenience: one plan, owned. Builds a planner (solving the unblocked grid) and re-plans.
pub fn plan(
    grid: Grid,
    rewards: RewardTable,
    gamma: f64,
    goal: Cell,
    start: Cell,
    blocked: &[Cell],
) -> Result<Plan, PlanError> {
    let mut p = Planner::new(grid, rewards, gamma, goal);
    let r = p.replan(start, blocked)?;
    Ok(Plan {
        path: r.path.to_vec(),
        reached_goal: r.reached_goal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force value iteration, the oracle for the policy-iteration solver.
    // The textbook loop over moves, written plainly: it is the oracle.
    #[allow(clippy::needless_range_loop)]
    fn value_iteration(
        grid: &Grid,
        r: &RewardTable,
        gamma: f64,
        goal: usize,
        blocked: &[bool],
    ) -> Vec<f64> {
        let nbr = grid.neighbour_table();
        let n = grid.len();
        let mut v = vec![0.0; n];
        for _ in 0..5000 {
            let mut next = v.clone();
            for s in 0..n {
                if blocked[s] {
                    continue;
                }
                if s == goal {
                    next[s] = r.stay[s] + gamma * v[s];
                    continue;
                }
                let mut best = f64::NEG_INFINITY;
                for a in 0..4 {
                    let t = nbr[s][a];
                    if t != NONE && !blocked[t as usize] {
                        best = best.max(r.moves[4 * s + a] + gamma * v[t as usize]);
                    }
                }
                next[s] = if best.is_finite() {
                    best
                } else {
                    r.stay[s] + gamma * v[s]
                };
            }
            v = next;
        }
        v
    }

    fn lcg_rewards(n: usize, seed: u64) -> Vec<f64> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn policy_iteration_matches_value_iteration() {
        let g = Grid::unit(6, 5).unwrap();
        for seed in 1..20 {
            let r = RewardTable::from_cells(&lcg_rewards(g.len(), seed));
            let goal = Cell::new(seed as u32 % 6, 4);
            let mut p = Planner::new(g, r.clone(), 0.9, goal);
            let oracle = value_iteration(&g, &r, 0.9, g.index(goal).unwrap(), &[false; 30]);
            for (a, b) in p.values().iter().zip(&oracle) {
                assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            }
            let blocked = [Cell::new(2, 2), Cell::new(3, 1)];
            p.replan(Cell::new(0, 0), &blocked).unwrap();
            let mut mask = vec![false; 30];
            for b in blocked {
                mask[g.index(b).unwrap()] = true;
            }
            let oracle = value_iteration(&g, &r, 0.9, g.index(goal).unwrap(), &mask);
            for s in 0..30 {
                if !mask[s] {
                    assert!((p.values()[s] - oracle[s]).abs() < 1e-9);
                }
            }
        }
    }

    /// A re-plan solves only the cells upstream of the block; solving every cell must give
    /// the same moves and values, and the values those of brute-force value iteration
    /// (random rewards, random blocked sets).
    #[test]
    fn replan_upstream_only_matches_solving_every_cell() {
        let g = Grid::unit(9, 7).unwrap();
        let n = g.len();
        for seed in 1..60u64 {
            let r = RewardTable::from_cells(&lcg_rewards(n, seed));
            let goal = Cell::new((seed % 9) as u32, (seed % 7) as u32);
            let mut fast = Planner::new(g, r.clone(), 0.9, goal);
            let mut full = fast.clone();
            let mut x = seed;
            let mut blocked = Vec::new();
            for _ in 0..(1 + seed % 4) {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                let c = g.cell(((x >> 33) as usize) % n).unwrap();
                if c != goal && c != Cell::new(0, 0) {
                    blocked.push(c);
                }
            }
            let a = fast
                .replan(Cell::new(0, 0), &blocked)
                .unwrap()
                .path
                .to_vec();
            full.set_blocked_solving_all(&blocked);
            let b = full.rollout(0).path.to_vec();
            assert_eq!(a, b, "seed {seed}, blocked {blocked:?}");
            assert_eq!(fast.policy(), full.policy(), "seed {seed}");
            let mut mask = vec![false; n];
            for b in &blocked {
                mask[g.index(*b).unwrap()] = true;
            }
            let oracle = value_iteration(&g, &r, 0.9, g.index(goal).unwrap(), &mask);
            for (s, (u, w)) in fast.values().iter().zip(full.values()).enumerate() {
                assert!(
                    (u - w).abs() <= 1e-9 * (1.0 + w.abs()),
                    "seed {seed} cell {s}"
                );
                if !mask[s] {
                    assert!((u - oracle[s]).abs() < 1e-9, "seed {seed} cell {s}: oracle");
                }
            }
        }
    }

    /// A re-plan started from a hint — a good one, a random one, one of the wrong length —
    /// ends at the very optimum of an unhinted one: the same path, moves and values.
    #[test]
    fn a_hinted_replan_answers_as_an_unhinted_one() {
        let g = Grid::unit(9, 7).unwrap();
        let n = g.len();
        let goal = Cell::new(8, 6);
        let start = Cell::new(0, 0);
        let mut x = 3_u64;
        let mut next = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            x >> 33
        };
        let mut hinted = 0;
        for step in 0..60u64 {
            let table = RewardTable::from_cells(&lcg_rewards(n, step));
            let mut p = Planner::new(g, table.clone(), 0.9, goal);
            let mut fresh = Planner::new(g, table, 0.9, goal);
            let blocked: Vec<Cell> = (0..1 + step % 3)
                .filter_map(|_| g.cell(next() as usize % n))
                .filter(|c| *c != goal && *c != start)
                .collect();
            // Hints: another block's solution under another reward (what the learner hands
            // over), random moves (some impossible), and one of the wrong length.
            let hint: Vec<u8> = match step % 3 {
                0 => {
                    let mut other = Planner::new(
                        g,
                        RewardTable::from_cells(&lcg_rewards(n, step + 99)),
                        0.9,
                        goal,
                    );
                    let c = g.cell(next() as usize % n).unwrap();
                    let _ = other.replan(start, &[c]);
                    other.policy().to_vec()
                }
                1 => (0..n).map(|_| (next() % 6) as u8).collect(),
                _ => vec![0; n - 1],
            };
            let Ok(a) = p.replan_hinted(start, &blocked, &hint) else {
                continue;
            };
            let a = a.path.to_vec();
            let b = fresh.replan(start, &blocked).unwrap().path.to_vec();
            hinted += 1;
            assert_eq!(a, b, "step {step}, blocked {blocked:?}");
            assert_eq!(p.policy(), fresh.policy(), "step {step}");
            for (u, w) in p.values().iter().zip(fresh.values()) {
                assert!((u - w).abs() <= 1e-9 * (1.0 + w.abs()), "step {step}");
            }
        }
        assert!(hinted > 40, "{hinted}");
    }

    /// One planner re-planned again and again — blocks that overlap, touch, repeat a cell,
    /// clear, and a new reward in between — answers each time exactly as a fresh planner:
    /// the moves voided for one block are all restored for the next.
    #[test]
    fn a_reused_planner_answers_as_a_fresh_one() {
        let g = Grid::unit(8, 6).unwrap();
        let n = g.len();
        let goal = Cell::new(7, 5);
        let start = Cell::new(0, 0);
        let mut reused = Planner::new(g, RewardTable::from_cells(&lcg_rewards(n, 5)), 0.9, goal);
        let mut x = 11_u64;
        for step in 0..80u64 {
            if step % 20 == 19 {
                reused.set_rewards(RewardTable::from_cells(&lcg_rewards(n, step)));
            }
            let mut blocked = Vec::new();
            for _ in 0..(step % 5) {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                let c = g.cell(((x >> 33) as usize) % n).unwrap();
                if c != goal && c != start {
                    // Now and then the same cell twice, or its neighbour.
                    blocked.push(c);
                    if x.is_multiple_of(3) {
                        blocked.push(c);
                    }
                    if x.is_multiple_of(5) && c.col + 1 < 8 && Cell::new(c.col + 1, c.row) != goal {
                        blocked.push(Cell::new(c.col + 1, c.row));
                    }
                }
            }
            let rewards = reused.rewards().clone();
            let mut fresh = Planner::new(g, rewards, 0.9, goal);
            let a = reused.replan(start, &blocked).unwrap().path.to_vec();
            let b = fresh.replan(start, &blocked).unwrap().path.to_vec();
            assert_eq!(a, b, "step {step}, blocked {blocked:?}");
            assert_eq!(reused.policy(), fresh.policy(), "step {step}");
            for (u, w) in reused.values().iter().zip(fresh.values()) {
                assert!((u - w).abs() <= 1e-9 * (1.0 + w.abs()), "step {step}");
            }
        }
    }

    /// A planner copied into another (of another grid, with its own history) answers every
    /// re-plan as the original does, to the last bit: the learner's helper thread plans on
    /// such a copy.
    #[test]
    fn a_copied_planner_answers_as_the_original() {
        let g = Grid::unit(8, 6).unwrap();
        let n = g.len();
        let goal = Cell::new(7, 5);
        let start = Cell::new(0, 0);
        let mut original = Planner::new(g, RewardTable::from_cells(&lcg_rewards(n, 3)), 0.9, goal);
        let _ = original.replan(start, &[Cell::new(3, 0)]);
        let small = Grid::unit(3, 3).unwrap();
        let mut copy = Planner::new(
            small,
            RewardTable::from_cells(&lcg_rewards(9, 4)),
            0.5,
            Cell::new(2, 2),
        );
        let _ = copy.replan(Cell::new(0, 0), &[Cell::new(1, 1)]);
        copy.clone_from(&original);
        let fresh = original.clone();
        let hint: Vec<u8> = original.policy().to_vec();
        for blocked in [Cell::new(2, 0), Cell::new(5, 3), Cell::new(7, 4)] {
            for p in [&mut copy, &mut fresh.clone()] {
                let want = original
                    .replan_hinted(start, &[blocked], &hint)
                    .unwrap()
                    .path
                    .to_vec();
                let got = p
                    .replan_hinted(start, &[blocked], &hint)
                    .unwrap()
                    .path
                    .to_vec();
                assert_eq!(got, want, "{blocked:?}");
                assert_eq!(p.policy(), original.policy(), "{blocked:?}");
                assert_eq!(p.values(), original.values(), "{blocked:?}");
            }
        }
    }

    #[test]
    fn follows_the_rewarded_corridor() {
        // Reward 0 along row 0 and column 4, −1 elsewhere; goal at (4,3).
        let g = Grid::unit(5, 4).unwrap();
        let mut r = vec![-1.0; 20];
        r[..5].fill(0.0);
        for row in 0..4 {
            r[row * 5 + 4] = 0.0;
        }
        r[19] = 1.0;
        let mut p = Planner::new(g, RewardTable::from_cells(&r), 0.9, Cell::new(4, 3));
        let plan = p.replan(Cell::new(0, 0), &[]).unwrap();
        assert!(plan.reached_goal);
        let cells: Vec<(u32, u32)> = plan.path.iter().map(|c| (c.col, c.row)).collect();
        assert_eq!(
            cells,
            vec![
                (0, 0),
                (1, 0),
                (2, 0),
                (3, 0),
                (4, 0),
                (4, 1),
                (4, 2),
                (4, 3)
            ]
        );
        // Blocking (4,1) forces a detour through (3,1), (3,2).
        let plan = p.replan(Cell::new(0, 0), &[Cell::new(4, 1)]).unwrap();
        assert!(plan.reached_goal);
        assert!(!plan.path.contains(&Cell::new(4, 1)));
        assert_eq!(plan.path.last(), Some(&Cell::new(4, 3)));
        // Unblocking restores the route.
        let again = p.replan(Cell::new(0, 0), &[]).unwrap().path.len();
        assert_eq!(again, 8);
    }

    #[test]
    fn ties_go_east_then_north() {
        let g = Grid::unit(3, 3).unwrap();
        let mut p = Planner::new(g, RewardTable::from_cells(&[0.0; 9]), 0.5, Cell::new(2, 2));
        // All rewards equal: every move ties, so the first in order (east) wins, then north at
        // the east edge.
        let plan = p.replan(Cell::new(0, 0), &[]).unwrap();
        let expect = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)].map(|(c, r)| Cell::new(c, r));
        assert_eq!(plan.path, &expect[..]);
    }

    #[test]
    fn unreachable_goal_and_errors() {
        let g = Grid::unit(3, 3).unwrap();
        let mut p = Planner::new(g, RewardTable::from_cells(&[0.0; 9]), 0.9, Cell::new(2, 2));
        let wall = [Cell::new(1, 0), Cell::new(1, 1), Cell::new(1, 2)];
        let plan = p.replan(Cell::new(0, 0), &wall).unwrap();
        assert!(!plan.reached_goal);
        assert_eq!(plan.path[0], Cell::new(0, 0));
        assert_eq!(
            p.replan(Cell::new(3, 0), &[]).unwrap_err(),
            PlanError::StartOutside(Cell::new(3, 0))
        );
        assert_eq!(
            p.replan(Cell::new(1, 1), &wall).unwrap_err(),
            PlanError::StartBlocked(Cell::new(1, 1))
        );
        assert_eq!(
            p.replan(Cell::new(0, 0), &[Cell::new(0, 9)]).unwrap_err(),
            PlanError::BlockedOutside(Cell::new(0, 9))
        );
        let mut reach = Vec::new();
        p.replan(Cell::new(0, 0), &wall).unwrap();
        p.reaches_goal(&mut reach);
        assert!(!reach[0] && reach[8] && reach[2]);
    }

    #[test]
    fn garbage_inputs_do_not_panic() {
        let g = Grid::unit(2, 2).unwrap();
        let r = RewardTable {
            moves: vec![f64::NAN; 3],
            stay: vec![f64::INFINITY],
        };
        let mut p = Planner::new(g, r, f64::NAN, Cell::new(7, 7));
        let plan = p.replan(Cell::new(1, 1), &[]).unwrap();
        assert!(!plan.path.is_empty());
    }
}
