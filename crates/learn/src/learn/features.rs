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
        self.idx
            .iter()
            .zip(&self.val)
            .map(|(i, v)| (*i as usize, *v))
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
        // Sized once: grown by pushing, the two lists were a fifth of a learn's allocations.
        let n = self.touched.len();
        let mut out = SparseVec {
            idx: Vec::with_capacity(n),
            val: Vec::with_capacity(n),
        };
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

/// The path a deterministic policy drives from a cell: the moves taken, `(cell, move)` with
/// move ≥ 4 meaning "stay", up to the first repeat; `steps[cycle_start..]` then repeats
/// forever (for the destination, the single step "stay").
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Path {
    pub steps: Vec<(u32, u8)>,
    pub cycle_start: usize,
}

/// Walks deterministic policies; the scratch buffer is reused.
pub struct PathWalker {
    /// Step at which a cell was seen on the current walk, `u32::MAX` if not.
    seen_at: Vec<u32>,
}

impl PathWalker {
    pub fn new(cells: usize) -> PathWalker {
        PathWalker {
            seen_at: vec![u32::MAX; cells],
        }
    }

    /// The path the policy drives from `start`. `policy[s]` is a move index (0..4) or
    /// anything else for "stay" (the destination, or a cell without a possible move).
    pub fn walk(&mut self, nbr: &[[u32; 4]], policy: &[u8], start: usize) -> Path {
        let mut steps: Vec<(u32, u8)> = Vec::new();
        let mut u = start;
        let cycle_start = loop {
            if self.seen_at[u] != u32::MAX {
                break self.seen_at[u] as usize;
            }
            self.seen_at[u] = steps.len() as u32;
            let a = policy[u];
            let next = if a < 4 { nbr[u][a as usize] } else { NONE };
            steps.push((u as u32, a));
            if next != NONE {
                u = next as usize;
            }
            // Staying: the cell itself repeats next.
        };
        for &(s, _) in &steps {
            self.seen_at[s as usize] = u32::MAX;
        }
        Path { steps, cycle_start }
    }

    /// `F` of the path the policy drives from `start`.
    pub fn features(
        &mut self,
        space: &RewardSpace,
        nbr: &[[u32; 4]],
        policy: &[u8],
        start: usize,
        gamma: f64,
        acc: &mut Accumulator,
    ) -> SparseVec {
        let path = self.walk(nbr, policy, start);
        path_features(space, nbr, &path, gamma, acc)
    }
}

/// `F(path) = Σ_k γ^k ψ(s_k, a_k)`, the repeating part summed in closed form.
pub fn path_features(
    space: &RewardSpace,
    nbr: &[[u32; 4]],
    path: &Path,
    gamma: f64,
    acc: &mut Accumulator,
) -> SparseVec {
    let cycle_len = path.steps.len() - path.cycle_start;
    let tail = 1.0 / (1.0 - gamma.powi(cycle_len as i32));
    let mut disc = 1.0;
    for (k, &(s, a)) in path.steps.iter().enumerate() {
        let w = if k >= path.cycle_start {
            disc * tail
        } else {
            disc
        };
        let s = s as usize;
        match Move::from_index(a as usize).filter(|_| nbr[s][a as usize] != NONE) {
            Some(m) => space.for_each_move(s, m, |i, v| acc.add(i, w * v)),
            None => space.for_each_stay(s, |i, v| acc.add(i, w * v)),
        }
        disc *= gamma;
    }
    acc.take()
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
        let coeffs: Vec<f64> = (0..space.dim())
            .map(|k| ((k * 37 % 11) as f64 - 5.0) / 5.0)
            .collect();
        let table: RewardTable = space.table(&coeffs);
        let goal = crate::grid::Cell::new(4, 3);
        let p = crate::planner::Planner::new(g, table, 0.85, goal);
        let nbr = g.neighbour_table();
        let mut w = PathWalker::new(g.len());
        let mut acc = Accumulator::new(space.dim());
        for s in 0..g.len() {
            let f = w.features(&space, &nbr, p.policy(), s, 0.85, &mut acc);
            let v = f.dot(&coeffs);
            assert!(
                (v - p.values()[s]).abs() < 1e-9,
                "cell {s}: {v} vs {}",
                p.values()[s]
            );
        }
    }

    #[test]
    fn a_two_cycle_sums_in_closed_form() {
        let g = Grid::unit(2, 1).unwrap();
        let space = RewardSpace::new(Basis::indicator(&g), RewardKind::Position);
        let nbr = g.neighbour_table();
        // 0 → 1 → 0 → ...: F = (1/(1−γ²), γ/(1−γ²)).
        let policy = [Move::East as u8, Move::West as u8];
        let mut w = PathWalker::new(2);
        let f = w.features(&space, &nbr, &policy, 0, 0.5, &mut Accumulator::new(2));
        assert_eq!(f.idx, vec![0, 1]);
        assert!((f.val[0] - 1.0 / 0.75).abs() < 1e-12 && (f.val[1] - 0.5 / 0.75).abs() < 1e-12);
    }
}
