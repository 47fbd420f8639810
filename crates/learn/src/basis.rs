//! Basis functions of the reward surface: Legendre tensor products or one indicator per cell.
//!
//! **Cell mapping.** Column `c` of `nx` maps to `x̃ = (2c + 1)/nx − 1`, row `r` of `ny` to
//! `ỹ = (2r + 1)/ny − 1`: the arena is mapped linearly onto `[−1, 1]²` and each cell is evaluated
//! at its centre, so the surface is a function of the floor, not of the cell count.
//!
//! **Order.** Order `n` uses degrees `0..n−1` per axis, capped at the number of cells on that
//! axis (beyond it the sampled polynomials are linearly dependent): `dx = min(n, nx)`,
//! `dy = min(n, ny)`, `dx·dy` functions, `n²` on any grid with at least `n` cells per axis.
//! Coefficient `k = i·dy + j` multiplies `P_i(x̃)·P_j(ỹ)`. With `n ≥ max(nx, ny)` the basis spans
//! every function on the grid, like the indicator basis.

use crate::grid::Grid;
use serde::{Deserialize, Serialize};

/// Legendre polynomials `P_0(t) .. P_{n−1}(t)` by Bonnet's recursion
/// `(k+1)·P_{k+1} = (2k+1)·t·P_k − k·P_{k−1}`, written into `out` (`n = out.len()`).
pub fn legendre(t: f64, out: &mut [f64]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    out[0] = 1.0;
    if n == 1 {
        return;
    }
    out[1] = t;
    for k in 1..n - 1 {
        let kf = k as f64;
        out[k + 1] = ((2.0 * kf + 1.0) * t * out[k] - kf * out[k - 1]) / (kf + 1.0);
    }
}

/// The coordinate in `[−1, 1]` of cell `i` of `count` along one axis (its centre).
pub fn axis_coordinate(i: u32, count: u32) -> f64 {
    (2.0 * i as f64 + 1.0) / count as f64 - 1.0
}

/// Which family of functions the reward is built from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BasisKind {
    Legendre,
    Indicator,
}

impl BasisKind {
    pub fn name(self) -> &'static str {
        match self {
            BasisKind::Legendre => "legendre",
            BasisKind::Indicator => "indicator",
        }
    }
}

/// A basis evaluated on one grid.
#[derive(Clone, Debug)]
pub struct Basis {
    kind: BasisKind,
    order: u32,
    nx: u32,
    dx: usize,
    dy: usize,
    /// `px[c·dx + i] = P_i(x̃_c)`.
    px: Vec<f64>,
    /// The same by degree: `px_by_degree[i·nx + c] = P_i(x̃_c)` (a row of cells at a time).
    px_by_degree: Vec<f64>,
    /// `py[r·dy + j] = P_j(ỹ_r)`.
    py: Vec<f64>,
    len: usize,
}

impl Basis {
    /// Legendre tensor basis of `order ≥ 1` on `grid`.
    pub fn legendre(grid: &Grid, order: u32) -> Basis {
        let order = order.max(1);
        let dx = order.min(grid.nx()) as usize;
        let dy = order.min(grid.ny()) as usize;
        let mut px = vec![0.0; grid.nx() as usize * dx];
        for c in 0..grid.nx() {
            let s = c as usize * dx;
            legendre(axis_coordinate(c, grid.nx()), &mut px[s..s + dx]);
        }
        let nx = grid.nx() as usize;
        let mut px_by_degree = vec![0.0; nx * dx];
        for (c, p) in px.chunks_exact(dx.max(1)).enumerate() {
            for (i, &v) in p.iter().enumerate() {
                px_by_degree[i * nx + c] = v;
            }
        }
        let mut py = vec![0.0; grid.ny() as usize * dy];
        for r in 0..grid.ny() {
            let s = r as usize * dy;
            legendre(axis_coordinate(r, grid.ny()), &mut py[s..s + dy]);
        }
        Basis {
            kind: BasisKind::Legendre,
            order,
            nx: grid.nx(),
            dx,
            dy,
            px,
            px_by_degree,
            py,
            len: grid.len(),
        }
    }

    /// One function per cell: `φ_k(s) = [s = k]`.
    pub fn indicator(grid: &Grid) -> Basis {
        Basis {
            kind: BasisKind::Indicator,
            order: 0,
            nx: grid.nx(),
            dx: 0,
            dy: 0,
            px: Vec::new(),
            px_by_degree: Vec::new(),
            py: Vec::new(),
            len: grid.len(),
        }
    }

    pub fn kind(&self) -> BasisKind {
        self.kind
    }

    /// The Legendre order, `None` for the indicator basis.
    pub fn order(&self) -> Option<u32> {
        (self.kind == BasisKind::Legendre).then_some(self.order)
    }

    /// Degrees used per axis `(dx, dy)` (Legendre only).
    pub fn degrees(&self) -> (usize, usize) {
        (self.dx, self.dy)
    }

    /// Number of functions.
    pub fn dim(&self) -> usize {
        match self.kind {
            BasisKind::Legendre => self.dx * self.dy,
            BasisKind::Indicator => self.len,
        }
    }

    /// `P_i(x̃_c)` for `i < dx` (Legendre; empty for the indicator basis).
    pub fn px(&self, col: usize) -> &[f64] {
        self.px
            .get(col * self.dx..(col + 1) * self.dx)
            .unwrap_or(&[])
    }

    /// `P_j(ỹ_r)` for `j < dy` (Legendre; empty for the indicator basis).
    pub fn py(&self, row: usize) -> &[f64] {
        self.py
            .get(row * self.dy..(row + 1) * self.dy)
            .unwrap_or(&[])
    }

    /// Columns of the grid it was built for.
    pub fn nx(&self) -> u32 {
        self.nx
    }

    /// Number of cells of the grid it was built for.
    pub fn cells(&self) -> usize {
        self.len
    }

    /// Calls `f(k, φ_k(s))` for every function that may be non-zero at cell index `s`.
    #[inline]
    pub fn for_each(&self, s: usize, mut f: impl FnMut(usize, f64)) {
        match self.kind {
            BasisKind::Indicator => f(s, 1.0),
            BasisKind::Legendre => {
                let c = s % self.nx as usize;
                let r = s / self.nx as usize;
                let px = &self.px[c * self.dx..(c + 1) * self.dx];
                let py = &self.py[r * self.dy..(r + 1) * self.dy];
                for (i, &a) in px.iter().enumerate() {
                    for (j, &b) in py.iter().enumerate() {
                        f(i * self.dy + j, a * b);
                    }
                }
            }
        }
    }

    /// `Σ_k coeffs[k]·φ_k(s)`.
    pub fn eval(&self, coeffs: &[f64], s: usize) -> f64 {
        let mut v = 0.0;
        self.for_each(s, |k, phi| v += coeffs[k] * phi);
        v
    }

    /// `out[s] = Σ_k coeffs[k]·φ_k(s)` for every cell: [`Basis::eval`] at each cell, the same
    /// sums in the same order (so the same bits), with the loops laid out for the tensor
    /// basis instead of one closure call per term: a row of cells at a time, each term added
    /// to the whole row (independent sums, which vectorise, where one cell's are a chain).
    pub fn eval_into(&self, coeffs: &[f64], out: &mut [f64]) {
        match self.kind {
            BasisKind::Indicator => {
                for (o, &c) in out.iter_mut().zip(coeffs) {
                    // As `eval`: 0 + c·1.
                    *o = 0.0 + c * 1.0;
                }
            }
            BasisKind::Legendre => {
                let (nx, dy) = (self.nx as usize, self.dy.max(1));
                let coeffs = &coeffs[..self.dx * self.dy];
                let len = self.len.min(out.len());
                for (cells, py) in out[..len].chunks_mut(nx).zip(self.py.chunks_exact(dy)) {
                    cells.fill(0.0);
                    for (pi, row) in self
                        .px_by_degree
                        .chunks_exact(nx)
                        .zip(coeffs.chunks_exact(dy))
                    {
                        for (&b, &ck) in py.iter().zip(row) {
                            for (v, &a) in cells.iter_mut().zip(pi) {
                                *v += ck * (a * b);
                            }
                        }
                    }
                }
            }
        }
    }

    /// The surface at any point of the arena given in `[−1, 1]²` coordinates (Legendre only;
    /// for the indicator basis the caller evaluates cells). Used to draw smooth contours.
    pub fn eval_continuous(&self, coeffs: &[f64], xt: f64, yt: f64) -> Option<f64> {
        if self.kind != BasisKind::Legendre {
            return None;
        }
        let mut px = vec![0.0; self.dx];
        let mut py = vec![0.0; self.dy];
        legendre(xt, &mut px);
        legendre(yt, &mut py);
        let mut v = 0.0;
        for (i, a) in px.iter().enumerate() {
            for (j, b) in py.iter().enumerate() {
                v += coeffs[i * self.dy + j] * a * b;
            }
        }
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The surface at every cell at once is each cell's [`Basis::eval`], to the last bit.
    #[test]
    fn eval_into_is_eval_at_every_cell() {
        let mut rng = crate::rng::SplitMix64::new(9);
        let g = Grid::unit(7, 5).unwrap();
        for basis in [
            Basis::legendre(&g, 4),
            Basis::legendre(&g, 6),
            Basis::indicator(&g),
        ] {
            let coeffs: Vec<f64> = (0..basis.dim()).map(|_| rng.unit() * 2.0 - 1.0).collect();
            let mut all = vec![f64::NAN; g.len()];
            basis.eval_into(&coeffs, &mut all);
            for (s, v) in all.iter().enumerate() {
                assert_eq!(v.to_bits(), basis.eval(&coeffs, s).to_bits(), "cell {s}");
            }
        }
    }

    /// Closed forms of the first Legendre polynomials.
    fn closed(k: usize, t: f64) -> f64 {
        match k {
            0 => 1.0,
            1 => t,
            2 => (3.0 * t * t - 1.0) / 2.0,
            3 => (5.0 * t.powi(3) - 3.0 * t) / 2.0,
            4 => (35.0 * t.powi(4) - 30.0 * t * t + 3.0) / 8.0,
            5 => (63.0 * t.powi(5) - 70.0 * t.powi(3) + 15.0 * t) / 8.0,
            6 => (231.0 * t.powi(6) - 315.0 * t.powi(4) + 105.0 * t * t - 5.0) / 16.0,
            _ => unreachable!(),
        }
    }

    #[test]
    fn bonnet_matches_closed_forms() {
        let mut out = [0.0; 7];
        for step in 0..=40 {
            let t = -1.0 + step as f64 * 0.05;
            legendre(t, &mut out);
            for (k, v) in out.iter().enumerate() {
                assert!((v - closed(k, t)).abs() < 1e-12, "P_{k}({t}) = {v}");
            }
        }
    }

    #[test]
    fn legendre_is_bounded_and_one_at_one() {
        let mut out = [0.0; 20];
        legendre(1.0, &mut out);
        assert!(out.iter().all(|v| (v - 1.0).abs() < 1e-12));
        legendre(-1.0, &mut out);
        for (k, v) in out.iter().enumerate() {
            assert!((v - if k % 2 == 0 { 1.0 } else { -1.0 }).abs() < 1e-12);
        }
        for step in 0..100 {
            legendre(-0.99 + step as f64 * 0.02, &mut out);
            assert!(out.iter().all(|v| v.abs() <= 1.0 + 1e-12));
        }
    }

    #[test]
    fn cells_map_to_centres_in_the_unit_square() {
        assert_eq!(axis_coordinate(0, 1), 0.0);
        assert_eq!(axis_coordinate(0, 4), -0.75);
        assert_eq!(axis_coordinate(3, 4), 0.75);
        assert!((axis_coordinate(2, 5)).abs() < 1e-15);
    }

    #[test]
    fn tensor_features_are_products() {
        let g = Grid::unit(5, 3).unwrap();
        let b = Basis::legendre(&g, 4);
        assert_eq!(b.degrees(), (4, 3));
        assert_eq!(b.dim(), 12);
        let s = g.index(crate::grid::Cell::new(1, 2)).unwrap();
        let (xt, yt) = (axis_coordinate(1, 5), axis_coordinate(2, 3));
        let mut seen = 0;
        b.for_each(s, |k, v| {
            let (i, j) = (k / 3, k % 3);
            assert!((v - closed(i, xt) * closed(j, yt)).abs() < 1e-12);
            seen += 1;
        });
        assert_eq!(seen, 12);
        let coeffs: Vec<f64> = (0..12).map(|k| k as f64 * 0.1 - 0.5).collect();
        let direct = b.eval(&coeffs, s);
        assert!((b.eval_continuous(&coeffs, xt, yt).unwrap() - direct).abs() < 1e-12);
    }

    #[test]
    // Gaussian elimination reads best with row and column indices.
    #[allow(clippy::needless_range_loop)]
    fn full_order_spans_every_grid_function() {
        // With n = nx = ny the n² sampled functions are a basis of R^(nx·ny): the Gram matrix
        // is non-singular. Checked by Gaussian elimination on a 4×4 grid.
        let g = Grid::unit(4, 4).unwrap();
        let b = Basis::legendre(&g, 4);
        let n = g.len();
        let mut m = vec![vec![0.0; n]; n];
        for (s, row) in m.iter_mut().enumerate() {
            b.for_each(s, |k, v| row[k] = v);
        }
        let mut rank = 0;
        for col in 0..n {
            let Some(p) = (rank..n).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            else {
                continue;
            };
            if m[p][col].abs() < 1e-9 {
                continue;
            }
            m.swap(rank, p);
            for r in 0..n {
                if r != rank {
                    let f = m[r][col] / m[rank][col];
                    for c in 0..n {
                        m[r][c] -= f * m[rank][c];
                    }
                }
            }
            rank += 1;
        }
        assert_eq!(rank, n);
    }

    #[test]
    fn indicator_is_one_per_cell() {
        let g = Grid::unit(3, 3).unwrap();
        let b = Basis::indicator(&g);
        assert_eq!(b.dim(), 9);
        assert_eq!(b.order(), None);
        let mut hits = vec![];
        b.for_each(4, |k, v| hits.push((k, v)));
        assert_eq!(hits, vec![(4, 1.0)]);
    }
}
