//! What the reward depends on, and the reward table the planner reads.
//!
//! **Convention.** The reward is earned in the *current* state when leaving it (Ng & Russell):
//! `V(s) = R(s, a) + γ·V(s')` for the move `a` from `s` to `s'`. The destination is absorbing:
//! its only action is to stay, worth `R_stay(g)` every step, so `V(g) = R_stay(g)/(1 − γ)`.
//!
//! * [`RewardKind::Position`] (the paper): `R(s, a) = R_stay(s) = Σ_k α_k φ_k(s)`.
//! * [`RewardKind::Directional`] (beyond the paper): a position surface plus one surface per
//!   direction of travel, `R(s, a) = Σ_k (α_k + α_{(1+a)·d + k}) φ_k(s)`, `5·d` coefficients;
//!   staying uses the position surface alone. It can express routes that pass right beside
//!   their own earlier cells, which no position-only reward can (see `learn::realisable`).

use crate::basis::Basis;
use crate::grid::Move;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    Position,
    Directional,
}

impl RewardKind {
    pub fn name(self) -> &'static str {
        match self {
            RewardKind::Position => "position",
            RewardKind::Directional => "directional",
        }
    }
}

/// A basis together with what the reward depends on: the space the coefficients live in.
#[derive(Clone, Debug)]
pub struct RewardSpace {
    basis: Basis,
    kind: RewardKind,
}

impl RewardSpace {
    pub fn new(basis: Basis, kind: RewardKind) -> RewardSpace {
        RewardSpace { basis, kind }
    }

    pub fn basis(&self) -> &Basis {
        &self.basis
    }

    pub fn kind(&self) -> RewardKind {
        self.kind
    }

    /// Number of coefficients.
    pub fn dim(&self) -> usize {
        match self.kind {
            RewardKind::Position => self.basis.dim(),
            RewardKind::Directional => 5 * self.basis.dim(),
        }
    }

    /// Calls `f(k, ψ_k(s, a))` for the features of the move `a` from cell index `s`.
    #[inline]
    pub fn for_each_move(&self, s: usize, a: Move, mut f: impl FnMut(usize, f64)) {
        match self.kind {
            RewardKind::Position => self.basis.for_each(s, f),
            RewardKind::Directional => {
                let d = self.basis.dim();
                let off = (1 + a.index()) * d;
                self.basis.for_each(s, |k, v| {
                    f(k, v);
                    f(off + k, v);
                });
            }
        }
    }

    /// Calls `f(k, ψ_k(s, stay))`.
    #[inline]
    pub fn for_each_stay(&self, s: usize, f: impl FnMut(usize, f64)) {
        self.basis.for_each(s, f)
    }

    /// The reward of every move and of staying, for the given coefficients.
    pub fn table(&self, coeffs: &[f64]) -> RewardTable {
        let n = self.basis.cells();
        let mut stay = vec![0.0; n];
        let mut moves = vec![0.0; 4 * n];
        let d = self.basis.dim();
        self.basis.eval_into(&coeffs[..d], &mut stay);
        match self.kind {
            RewardKind::Position => {
                for (m, &base) in moves.chunks_exact_mut(4).zip(&stay) {
                    m.fill(base);
                }
            }
            RewardKind::Directional => {
                let mut part = vec![0.0; n];
                for a in Move::ALL {
                    let off = (1 + a.index()) * d;
                    self.basis.eval_into(&coeffs[off..off + d], &mut part);
                    for (s, (&base, &p)) in stay.iter().zip(&part).enumerate() {
                        moves[4 * s + a.index()] = base + p;
                    }
                }
            }
        }
        RewardTable { moves, stay }
    }
}

/// Rewards per cell index: `moves[4·s + a]` for the move `a` out of `s`, `stay[s]` for staying.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardTable {
    pub moves: Vec<f64>,
    pub stay: Vec<f64>,
}

impl RewardTable {
    /// A position-only table from one reward per cell.
    pub fn from_cells(r: &[f64]) -> RewardTable {
        RewardTable {
            moves: r.iter().flat_map(|v| [*v; 4]).collect(),
            stay: r.to_vec(),
        }
    }

    /// Largest reward magnitude (the scale of values is this over `1 − γ`).
    pub fn max_abs(&self) -> f64 {
        self.moves
            .iter()
            .chain(&self.stay)
            .fold(0.0_f64, |m, v| m.max(v.abs()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;

    #[test]
    fn directional_adds_a_surface_per_direction() {
        let g = Grid::unit(3, 3).unwrap();
        let space = RewardSpace::new(Basis::indicator(&g), RewardKind::Directional);
        assert_eq!(space.dim(), 45);
        let mut c = vec![0.0; 45];
        c[4] = 1.0; // position at the centre cell
        c[9 * (1 + Move::West.index()) + 4] = -3.0; // leaving the centre westwards
        let t = space.table(&c);
        assert_eq!(t.stay[4], 1.0);
        assert_eq!(t.moves[4 * 4 + Move::East.index()], 1.0);
        assert_eq!(t.moves[4 * 4 + Move::West.index()], -2.0);
        assert_eq!(t.moves[4 * 3], 0.0);
    }

    #[test]
    fn position_table_is_the_same_for_every_move() {
        let g = Grid::unit(4, 2).unwrap();
        let space = RewardSpace::new(Basis::legendre(&g, 2), RewardKind::Position);
        let t = space.table(&[0.5, -0.25, 1.0, 0.1]);
        for s in 0..8 {
            for a in 0..4 {
                assert_eq!(t.moves[4 * s + a], t.stay[s]);
            }
        }
        assert_eq!(RewardTable::from_cells(&t.stay), t);
    }
}
