//! Discounted feature sums of paths: the value of a path is linear in the coefficients,
//! `V(path) = F(path)·α` with `F = Σ_k γ^k ψ(s_k, a_k)`.
//!
//! Paths here are the routes a deterministic policy drives from a cell: they end at the
//! destination (then stay forever: `+ γ^K ψ_stay(g)/(1 − γ)`) or run into a cycle that repeats
//! forever (`+ γ^K·C/(1 − γ^L)` for the cycle's own sum `C` of length `L`). Both are exact.

use crate::grid::{Move, NONE};
use crate::reward::RewardSpace;

/// A sparse vector: parallel `(index, value)` lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseVec {
    pub idx: Vec<u32>,
    pub val: Vec<f64>,
}

impl SparseVec {
    pub fn dot(&self, dense: &[f64]) -> f64 {
        self.idx
            .iter()
            .zip(&self.val)
            .map(|(i, v)| v * dense[*i as usize])
            .sum()
    }

    pub fn terms(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.idx.iter().zip(&self.val).map(|(i, v)| (*i as usize, *v))
    }
}

/// A dense accumulator that remembers which entries it touched (sparse-accumulator pattern),
/// so building a sparse vector costs its number of non-zeros, not the dimension.
#[derive(Clone, Debug)]
pub struct Accumulator {
    dense: Vec<f64>,
    touched: Vec<u32>,
    mark: Vec<bool>,
}

impl Accumulator {
    pub fn new(dim: usize) -> Accumulator {
        Accumulator {
            dense: vec![0.0; dim],
            touched: Vec::new(),
            mark: vec![false; dim],
        }
    }

    #[inline]
    pub fn add(&mut self, k: usize, v: f64) {
        if !self.mark[k] {
            self.mark[k] = true;
            self.touched.push(k as u32);
        }
        self.dense[k] += v;
    }

    /// Adds `w·x`.
    pub fn add_sparse(&mut self, x: &SparseVec, w: f64) {
        for (k, v) in x.terms() {
            self.add(k, w * v);
        }
    }

    /// Takes the accumulated vector (entries below `1e-14` in magnitude dropped) and resets.
    pub fn take(&mut self) -> SparseVec {
        self.touched.sort_unstable();
        let mut out = SparseVec::default();
        for &k in &self.touched {
            let v = self.dense[k as usize];
            if v.abs() > 1e-14 {
                out.idx.push(k);
                out.val.push(v);
            }
            self.dense[k as usize] = 0.0;
            self.mark[k as usize] = false;
        }
        self.touched.clear();
        out
    }
}

/// Walks a deterministic policy from a cell and sums features; scratch buffers are reused.
pub struct PathWalker {
    /// Step at which a cell was seen on the current walk, `u32::MAX` if not.
    seen_at: Vec<u32>,
    visited: Vec<(u32, u8)>,
    pub acc: Accumulator,
}

impl PathWalker {
    pub fn new(cells: usize, dim: usize) -> PathWalker {
        PathWalker {
            seen_at: vec![u32::MAX; cells],
            visited: Vec::new(),
            acc: Accumulator::new(dim),
        }
    }

    /// `F` of the path the policy drives from `start`. `policy[s]` is a move index (0..4) or
    /// anything else for "stay" (the destination, or a cell without a possible move).
    pub fn features(
        &mut self,
        space: &RewardSpace,
        nbr: &[[u32; 4]],
        policy: &[u8],
        start: usize,
        gamma: f64,
    ) -> SparseVec {
        self.visited.clear();
        let mut u = start;
        // Walk until a cell repeats (a cycle, possibly the destination's self-loop).
        let cycle_start = loop {
            if self.seen_at[u] != u32::MAX {
                break self.seen_at[u] as usize;
            }
            self.seen_at[u] = self.visited.len() as u32;
            let a = policy[u];
            let next = if a < 4 { nbr[u][a as usize] } else { NONE };
            self.visited.push((u as u32, a));
            if next == NONE {
                // Staying: the cell itself repeats next.
                continue;
            }
            u = next as usize;
        };
        let len = self.visited.len();
        let cycle_len = len - cycle_start;
        let cycle_disc = gamma.powi(cycle_len as i32);
        let tail = 1.0 / (1.0 - cycle_disc);
        let mut disc = 1.0;
        for (k, &(s, a)) in self.visited.iter().enumerate() {
            let w = if k >= cycle_start { disc * tail } else { disc };
            let s = s as usize;
            let acc = &mut self.acc;
            match Move::from_index(a as usize).filter(|_| nbr[s][a as usize] != NONE) {
                Some(m) => space.for_each_move(s, m, |i, v| acc.add(i, w * v)),
                None => space.for_each_stay(s, |i, v| acc.add(i, w * v)),
            }
            disc *= gamma;
        }
        for &(s, _) in &self.visited {
            self.seen_at[s as usize] = u32::MAX;
        }
        self.acc.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::Basis;
    use crate::grid::Grid;
    use crate::reward::{RewardKind, RewardTable};

    #[test]
    fn path_values_match_the_planner() {
        // For any reward, F(path of the optimal policy)·α must equal the planner's value.
        let g = Grid::unit(5, 4).unwrap();
        let space = RewardSpace::new(Basis::legendre(&g, 3), RewardKind::Directional);
        let coeffs: Vec<f64> = (0..space.dim()).map(|k| ((k * 37 % 11) as f64 - 5.0) / 5.0).collect();
        let table: RewardTable = space.table(&coeffs);
        let goal = crate::grid::Cell::new(4, 3);
        let p = crate::planner::Planner::new(g, table, 0.85, goal);
        let nbr = g.neighbour_table();
        let mut w = PathWalker::new(g.len(), space.dim());
        for s in 0..g.len() {
            let f = w.features(&space, &nbr, p.policy(), s, 0.85);
            let v = f.dot(&coeffs);
            assert!((v - p.values()[s]).abs() < 1e-9, "cell {s}: {v} vs {}", p.values()[s]);
        }
    }

    #[test]
    fn a_two_cycle_sums_in_closed_form() {
        let g = Grid::unit(2, 1).unwrap();
        let space = RewardSpace::new(Basis::indicator(&g), RewardKind::Position);
        let nbr = g.neighbour_table();
        // 0 → 1 → 0 → ...: F = (1/(1−γ²), γ/(1−γ²)).
        let policy = [Move::East as u8, Move::West as u8];
        let mut w = PathWalker::new(2, 2);
        let f = w.features(&space, &nbr, &policy, 0, 0.5);
        assert_eq!(f.idx, vec![0, 1]);
        assert!((f.val[0] - 1.0 / 0.75).abs() < 1e-12 && (f.val[1] - 0.5 / 0.75).abs() < 1e-12);
    }
}
