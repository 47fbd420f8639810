//! Linear programs, solved by clarabel's interior-point method.
//!
//! A small builder: variables with costs (minimised), rows `a·x = b` and `a·x ≤ b` given as
//! sparse terms. `solve` assembles clarabel's standard form `min qᵀx s.t. Ax + s = b,
//! s ∈ {0}ᵐ¹ × ℝ₊ᵐ²` directly in compressed-column form (duplicate terms are summed), runs the
//! solver with output off, and reports optimal / infeasible / unbounded. A panic inside the
//! solver is caught and reported as an error: nothing here panics on any input.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use std::fmt;

/// Settings profiles tried in turn.
const PROFILES: usize = 3;

fn profile(attempt: usize) -> Result<clarabel::solver::DefaultSettings<f64>, LpError> {
    let mut b = DefaultSettingsBuilder::default();
    // 1e-7 rather than clarabel's 1e-8: the learner verifies every answer by planning and
    // works with margins of order 1, and the last digit costs two or three iterations.
    b.verbose(false)
        .max_iter(400)
        .tol_gap_abs(1e-7)
        .tol_gap_rel(1e-7)
        .tol_feas(1e-7);
    match attempt {
        0 => {
            // Iterative refinement of every KKT solve costs about 40 % of the time on the
            // learner's programs and buys digits it does not need (it verifies every answer
            // by planning). If the solver stalls without it, the profiles below have it.
            b.iterative_refinement_enable(false);
        }
        1 => {
            b.max_step_fraction(0.9)
                .static_regularization_constant(1e-7)
                .tol_ktratio(1e-5);
        }
        _ => {
            b.equilibrate_enable(false).max_step_fraction(0.85);
        }
    }
    b.build()
        .map_err(|e| LpError::Solver(format!("settings: {e:?}")))
}

/// Sparse rows, stored back to back.
#[derive(Clone, Debug, Default)]
struct Rows {
    start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
    rhs: Vec<f64>,
}

impl Rows {
    fn len(&self) -> usize {
        self.rhs.len()
    }

    fn push(&mut self, terms: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        self.start.push(self.cols.len());
        for (c, v) in terms {
            self.cols.push(c);
            self.vals.push(v);
        }
        self.rhs.push(rhs);
    }

    fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let a = self.start[i];
        let b = self.start.get(i + 1).copied().unwrap_or(self.cols.len());
        (&self.cols[a..b], &self.vals[a..b])
    }
}

/// A linear program under construction: minimise `cᵀx`.
#[derive(Clone, Debug, Default)]
pub struct Lp {
    cost: Vec<f64>,
    /// Upper-triangle entries `(i, j, v)`, `i ≤ j`, of `P` in `½xᵀPx` (a QP when non-empty).
    quad: Vec<(usize, usize, f64)>,
    eq: Rows,
    le: Rows,
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LpStatus {
    Optimal,
    Infeasible,
    Unbounded,
}

/// The solver's answer.
#[derive(Clone, Debug)]
pub struct LpSolution {
    pub status: LpStatus,
    /// The primal point (meaningful when `Optimal`).
    pub x: Vec<f64>,
    /// `cᵀx` at that point.
    pub objective: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// The solver could not decide.
#[derive(Clone, Debug, PartialEq)]
pub enum LpError {
    /// A coefficient or right-hand side is not finite, or a term names no variable.
    BadData(String),
    /// Clarabel stopped without an answer (iteration limit, numerical trouble, ...).
    Solver(String),
}

impl fmt::Display for LpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LpError::BadData(m) => write!(f, "linear program is malformed: {m}"),
            LpError::Solver(m) => write!(f, "the LP solver failed: {m}"),
        }
    }
}

impl std::error::Error for LpError {}

impl Lp {
    pub fn new() -> Lp {
        Lp::default()
    }

    /// Adds a variable with objective coefficient `cost`; returns its index.
    pub fn var(&mut self, cost: f64) -> usize {
        self.cost.push(cost);
        self.cost.len() - 1
    }

    /// Adds `count` variables with the same cost; returns the first index.
    pub fn vars(&mut self, count: usize, cost: f64) -> usize {
        let first = self.cost.len();
        self.cost.resize(first + count, cost);
        first
    }

    pub fn num_vars(&self) -> usize {
        self.cost.len()
    }

    pub fn num_rows(&self) -> usize {
        self.eq.len() + self.le.len()
    }

    /// Adds `v` to `P[i][j]` (and, by symmetry, `P[j][i]`) of the objective's `½xᵀPx`.
    /// `P` must be positive semidefinite.
    pub fn quad(&mut self, i: usize, j: usize, v: f64) {
        self.quad.push((i.min(j), i.max(j), v));
    }

    pub fn set_cost(&mut self, var: usize, cost: f64) {
        if let Some(c) = self.cost.get_mut(var) {
            *c = cost;
        }
    }

    /// `Σ terms = rhs`.
    pub fn eq(&mut self, terms: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        self.eq.push(terms, rhs);
    }

    /// `Σ terms ≤ rhs`.
    pub fn le(&mut self, terms: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        self.le.push(terms, rhs);
    }

    /// `Σ terms ≥ rhs`.
    pub fn ge(&mut self, terms: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        self.le.push(terms.into_iter().map(|(c, v)| (c, -v)), -rhs);
    }

    /// `lo ≤ x_var ≤ hi` (either side may be infinite, meaning no bound).
    pub fn bound(&mut self, var: usize, lo: f64, hi: f64) {
        if hi.is_finite() {
            self.le([(var, 1.0)], hi);
        }
        if lo.is_finite() {
            self.le([(var, -1.0)], -lo);
        }
    }

    /// Evaluates `Σ terms` of row `i` of the `≤` rows at `x` minus its right-hand side
    /// (positive = violated). For tests and checks.
    pub fn le_residual(&self, i: usize, x: &[f64]) -> f64 {
        let (cols, vals) = self.le.row(i);
        cols.iter().zip(vals).map(|(c, v)| v * x[*c]).sum::<f64>() - self.le.rhs[i]
    }

    fn csc(&self) -> Result<CscMatrix<f64>, LpError> {
        let n = self.cost.len();
        let m = self.num_rows();
        let mut count = vec![0usize; n + 1];
        for rows in [&self.eq, &self.le] {
            for (&c, &v) in rows.cols.iter().zip(&rows.vals) {
                if c >= n {
                    return Err(LpError::BadData(format!("term names variable {c} of {n}")));
                }
                if !v.is_finite() {
                    return Err(LpError::BadData(format!("coefficient {v}")));
                }
                count[c + 1] += 1;
            }
            if let Some(b) = rows.rhs.iter().find(|b| !b.is_finite()) {
                return Err(LpError::BadData(format!("right-hand side {b}")));
            }
        }
        if let Some(c) = self.cost.iter().find(|c| !c.is_finite()) {
            return Err(LpError::BadData(format!("cost {c}")));
        }
        for j in 0..n {
            count[j + 1] += count[j];
        }
        let nnz = count[n];
        let mut rowval = vec![0usize; nnz];
        let mut nzval = vec![0.0; nnz];
        let mut next = count.clone();
        // Rows are visited in increasing order, so each column's entries come out sorted;
        // a repeated (row, column) pair is adjacent and summed below.
        let mut r = 0;
        for rows in [&self.eq, &self.le] {
            for i in 0..rows.len() {
                let (cols, vals) = rows.row(i);
                for (&c, &v) in cols.iter().zip(vals) {
                    let p = next[c];
                    rowval[p] = r;
                    nzval[p] = v;
                    next[c] += 1;
                }
                r += 1;
            }
        }
        // Merge duplicates column by column.
        let mut colptr = vec![0usize; n + 1];
        let mut w = 0;
        for j in 0..n {
            let (a, b) = (count[j], count[j + 1]);
            let col_start = w;
            for p in a..b {
                if w > col_start && rowval[w - 1] == rowval[p] {
                    nzval[w - 1] += nzval[p];
                } else {
                    rowval[w] = rowval[p];
                    nzval[w] = nzval[p];
                    w += 1;
                }
            }
            colptr[j + 1] = w;
        }
        rowval.truncate(w);
        nzval.truncate(w);
        Ok(CscMatrix::new(m, n, colptr, rowval, nzval))
    }

    /// Solves the program.
    pub fn solve(&self) -> Result<LpSolution, LpError> {
        let a = self.csc()?;
        let n = self.cost.len();
        if let Some(&(i, j, v)) = self
            .quad
            .iter()
            .find(|(i, j, v)| *j >= n || !v.is_finite() || *i > *j)
        {
            return Err(LpError::BadData(format!("quadratic term ({i}, {j}) = {v}")));
        }
        let p = if self.quad.is_empty() {
            CscMatrix::<f64>::zeros((n, n))
        } else {
            CscMatrix::new_from_triplets(
                n,
                n,
                self.quad.iter().map(|q| q.0).collect(),
                self.quad.iter().map(|q| q.1).collect(),
                self.quad.iter().map(|q| q.2).collect(),
            )
        };
        let mut b = Vec::with_capacity(self.num_rows());
        b.extend_from_slice(&self.eq.rhs);
        b.extend_from_slice(&self.le.rhs);
        let mut cones = Vec::new();
        if self.eq.len() > 0 {
            cones.push(ZeroConeT(self.eq.len()));
        }
        if self.le.len() > 0 {
            cones.push(NonnegativeConeT(self.le.len()));
        }
        // Clarabel's defaults first; if it stalls or hits numerical trouble (it happens on
        // badly scaled learning programs), again with more conservative steps and stronger
        // regularisation, then without equilibration.
        let mut last_err = None;
        for attempt in 0..PROFILES {
            let settings = profile(attempt)?;
            let cost = self.cost.clone();
            let (p, a, b, cones) = (&p, &a, &b, &cones);
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let mut solver = DefaultSolver::new(p, &cost, a, b, cones, settings)
                    .map_err(|e| LpError::Solver(e.to_string()))?;
                solver.solve();
                Ok::<_, LpError>(solver)
            }));
            let solver = match result {
                Ok(r) => r?,
                Err(_) => return Err(LpError::Solver("the solver panicked".into())),
            };
            match self.answer(&solver.solution) {
                Ok(s) => return Ok(s),
                Err(e) => last_err = Some(e),
            }
        }
        Err(last_err.unwrap_or_else(|| LpError::Solver("no attempt".into())))
    }

    fn answer(&self, sol: &clarabel::solver::DefaultSolution<f64>) -> Result<LpSolution, LpError> {
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => LpStatus::Optimal,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                LpStatus::Infeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                LpStatus::Unbounded
            }
            other => return Err(LpError::Solver(format!("stopped: {other:?}"))),
        };
        Ok(LpSolution {
            status,
            objective: self
                .cost
                .iter()
                .zip(&sol.x)
                .map(|(c, x)| c * x)
                .sum::<f64>()
                + self
                    .quad
                    .iter()
                    .map(|&(i, j, v)| {
                        if i == j {
                            0.5 * v * sol.x[i] * sol.x[i]
                        } else {
                            v * sol.x[i] * sol.x[j]
                        }
                    })
                    .sum::<f64>(),
            x: sol.x.clone(),
            iterations: sol.iterations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn textbook_maximisation() {
        // max 3x + 5y s.t. x ≤ 4, 2y ≤ 12, 3x + 2y ≤ 18, x, y ≥ 0 → (2, 6), 36.
        let mut lp = Lp::new();
        let x = lp.var(-3.0);
        let y = lp.var(-5.0);
        lp.le([(x, 1.0)], 4.0);
        lp.le([(y, 2.0)], 12.0);
        lp.le([(x, 3.0), (y, 2.0)], 18.0);
        lp.bound(x, 0.0, f64::INFINITY);
        lp.bound(y, 0.0, f64::INFINITY);
        let s = lp.solve().unwrap();
        assert_eq!(s.status, LpStatus::Optimal);
        assert!(close(s.x[x], 2.0) && close(s.x[y], 6.0), "{:?}", s.x);
        assert!(close(s.objective, -36.0));
    }

    #[test]
    fn equalities_and_duplicate_terms() {
        // min x + y s.t. x + x + y = 4 (written with a repeated term), x ≥ 1, y ≥ 0
        // → x = 2, y = 0, objective 2.
        let mut lp = Lp::new();
        let x = lp.var(1.0);
        let y = lp.var(1.0);
        lp.eq([(x, 1.0), (x, 1.0), (y, 1.0)], 4.0);
        lp.ge([(x, 1.0)], 1.0);
        lp.bound(y, 0.0, f64::INFINITY);
        let s = lp.solve().unwrap();
        assert_eq!(s.status, LpStatus::Optimal);
        assert!(close(s.x[x], 2.0) && close(s.x[y], 0.0), "{:?}", s.x);
    }

    #[test]
    fn infeasible_and_unbounded_are_told_apart() {
        let mut lp = Lp::new();
        let x = lp.var(1.0);
        lp.le([(x, 1.0)], 1.0);
        lp.ge([(x, 1.0)], 2.0);
        assert_eq!(lp.solve().unwrap().status, LpStatus::Infeasible);

        let mut lp = Lp::new();
        let x = lp.var(-1.0);
        lp.ge([(x, 1.0)], 0.0);
        assert_eq!(lp.solve().unwrap().status, LpStatus::Unbounded);
    }

    #[test]
    fn the_papers_penalty_lp_by_hand() {
        // One difference vector Δ = (1, −2): max p(Δ·α), |α| ≤ 1, p(x) = x (x ≥ 0), 2x else.
        // Best: α = (1, −1), Δ·α = 3.
        let mut lp = Lp::new();
        let a0 = lp.var(0.0);
        let a1 = lp.var(0.0);
        let z = lp.var(-1.0);
        lp.le([(z, 1.0), (a0, -1.0), (a1, 2.0)], 0.0);
        lp.le([(z, 1.0), (a0, -2.0), (a1, 4.0)], 0.0);
        for a in [a0, a1] {
            lp.bound(a, -1.0, 1.0);
        }
        let s = lp.solve().unwrap();
        assert!(close(s.x[z], 3.0) && close(s.x[a0], 1.0) && close(s.x[a1], -1.0));
    }

    #[test]
    fn bad_data_is_an_error_not_a_panic() {
        let mut lp = Lp::new();
        let x = lp.var(1.0);
        lp.le([(x, f64::NAN)], 1.0);
        assert!(matches!(lp.solve(), Err(LpError::BadData(_))));
        let mut lp = Lp::new();
        lp.var(1.0);
        lp.le([(5, 1.0)], 1.0);
        assert!(matches!(lp.solve(), Err(LpError::BadData(_))));
    }
}
