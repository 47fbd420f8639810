//! Shaping as a squared-hinge fit, solved by finite Newton steps (the L2-SVM primal method of
//! Keerthi & DeCoste, 2005).
//!
//! Every shaping condition is a row `g·α ≤ −1` over the reward's coefficients: "this move
//! beats that one by 1". The shaping LP pays `w·ξ` for a row that misses by `ξ`; this fit pays
//! `w·max(0, 1 + g·α)²` and `λ‖α‖²`. The objective is convex, piecewise quadratic and
//! differentiable, so Newton's method with the active rows held fixed, then an exact line
//! search, ends in a few to a few dozen steps — each one dense `d × d` normal equations over
//! the rows that miss (rows × d² multiply-adds at dense speed, tens of microseconds for a
//! 16-coefficient basis), where one interior-point iteration on the same rows costs about as
//! many multiply-adds at sparse-factorisation speed and a solve takes 20 of them. The fit has
//! no hard rows: the route's rows get a weight large enough
//! that they keep most of their margin of 1, and the learner verifies the route by planning
//! on the reward it returns. The same fit of the route rows alone shows that an order can
//! reproduce a route when the planner confirms its reward; the proof that an order cannot
//! stays with the LP.

use nalgebra::DVector;

/// Newton steps at most (each changes which rows miss; a few usually suffice).
const MAX_STEPS: usize = 60;

/// The ridge added for definiteness, relative to the largest diagonal entry of the normal
/// equations.
const RIDGE: f64 = 1e-12;

/// A Newton step that lowers the objective by less than this fraction of it ends the fit.
const STALL: f64 = 1e-9;

/// Coefficients beyond which a basis counts as large (order 6 has 36).
const LARGE_BASIS: usize = 36;

/// Newton steps at most for a large basis.
const MAX_STEPS_LARGE: usize = 15;

/// Newton steps after which the rows' values `b + Gα` are computed afresh instead of
/// carried.
const RECOMPUTE: usize = 16;

/// The rows of a fit: `b_r + g_r·α ≤ 0` with weight `w_r`, `d` coefficients. The `g` are
/// kept column by column (column `k` holds `g_rk` of every row, `stride` apart): the products
/// `G·x` of every Newton step are then `d` sweeps down contiguous columns (independent
/// multiply-adds, which vectorise) instead of `m` short dot products, each a chain of
/// dependent additions; and rows appended later (a shaping round's cuts) go into the room
/// left at the foot of each column, so a set of rows kept across fits is never transposed
/// again.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    d: usize,
    m: usize,
    /// Room for this many rows per column.
    stride: usize,
    cols: Vec<f64>,
    w: Vec<f64>,
    /// `b_r` of the row `b_r + g_r·α ≤ 0` (1 for a condition "beats by 1").
    b: Vec<f64>,
}

impl Rows {
    pub fn new(d: usize) -> Rows {
        Rows::with_capacity(d, 0)
    }

    /// Room for `rows` rows without growing.
    pub fn with_capacity(d: usize, rows: usize) -> Rows {
        Rows {
            d,
            m: 0,
            stride: rows,
            cols: vec![0.0; rows * d],
            w: Vec::with_capacity(rows),
            b: Vec::with_capacity(rows),
        }
    }

    /// Adds the row `g·α ≤ −1` with weight `w > 0`.
    pub fn push(&mut self, g: &[f64], w: f64) {
        self.push_offset(1.0, g, w);
    }

    /// Adds the row `b + g·α ≤ 0` with weight `w > 0`.
    pub fn push_offset(&mut self, b: f64, g: &[f64], w: f64) {
        debug_assert_eq!(g.len(), self.d);
        if self.m == self.stride {
            self.grow();
        }
        for (k, &gk) in g.iter().enumerate() {
            self.cols[k * self.stride + self.m] = gk;
        }
        self.m += 1;
        self.w.push(w);
        self.b.push(b);
    }

    /// More room per column (the columns moved apart).
    fn grow(&mut self) {
        self.reserve(self.stride + 64);
    }

    /// Room for at least `rows` rows per column; when it has to grow, for a quarter more
    /// (the cuts of the next rounds).
    pub fn reserve(&mut self, rows: usize) {
        if rows <= self.stride {
            return;
        }
        // Never a multiple of 512 rows: columns 4 KiB apart would all fall into the same
        // cache sets.
        let stride = (rows + rows / 4) | 8;
        let mut cols = vec![0.0; stride * self.d];
        if self.stride > 0 {
            for (to, from) in cols
                .chunks_exact_mut(stride)
                .zip(self.cols.chunks_exact(self.stride))
            {
                to[..self.m].copy_from_slice(&from[..self.m]);
            }
        }
        self.cols = cols;
        self.stride = stride;
        self.w.reserve(rows.saturating_sub(self.w.len()));
        self.b.reserve(rows.saturating_sub(self.b.len()));
    }

    /// The coefficients of the basis the rows are over.
    pub fn dim(&self) -> usize {
        self.d
    }

    pub fn len(&self) -> usize {
        self.m
    }

    pub fn is_empty(&self) -> bool {
        self.m == 0
    }

    /// The weights, in row order (to weigh rows kept across fits afresh).
    pub fn weights_mut(&mut self) -> &mut [f64] {
        &mut self.w
    }

    /// Row `r`'s `g` into `out` (`d` entries).
    pub fn row_into(&self, r: usize, out: &mut [f64]) {
        for (k, o) in out.iter_mut().enumerate().take(self.d) {
            *o = self.cols[k * self.stride + r];
        }
    }

    /// The largest miss `b_r + g_r·α` of any row (negative: every row holds with room).
    pub fn worst(&self, alpha: &[f64]) -> f64 {
        let mut g = vec![0.0; self.d];
        (0..self.len())
            .map(|r| {
                self.row_into(r, &mut g);
                self.b[r] + dot(&g, alpha)
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// `Σ_r w_r max(0, 1 + g_r·α)² + λ‖α‖²`.
    pub fn objective(&self, alpha: &[f64], lambda: f64) -> f64 {
        let mut g = vec![0.0; self.d];
        let miss: f64 = (0..self.len())
            .map(|r| {
                self.row_into(r, &mut g);
                let z = self.b[r] + dot(&g, alpha);
                if z > 0.0 { self.w[r] * z * z } else { 0.0 }
            })
            .sum();
        miss + lambda * dot(alpha, alpha)
    }

    /// `out += G·x` (`out`: one entry per row).
    #[inline(always)]
    fn add_product(&self, x: &[f64], out: &mut [f64]) {
        add_product(&self.cols, self.stride, self.m, x, out);
    }

    /// `out = G·x` (`out`: one entry per row).
    #[inline(always)]
    fn set_product(&self, x: &[f64], out: &mut [f64]) {
        set_product(&self.cols, self.stride, self.m, x, out);
    }
}

/// What a fit gave.
#[derive(Clone, Debug)]
pub struct Fit {
    pub alpha: Vec<f64>,
    /// Newton steps taken.
    pub steps: usize,
}

/// The working buffers of [`fit_with`], kept from one fit to the next: a learn solves dozens
/// of fits over row sets of about the same size, and then only the first allocates (and
/// zeroes) anything of the rows' size. Every buffer is written before it is read, so what a
/// fit leaves in them never reaches the next.
#[derive(Debug, Default)]
pub struct Scratch {
    /// One row's `g`, gathered from the columns for the normal equations.
    g: Vec<f64>,
    /// `z_r = b_r + g_r·α` per row.
    z: Vec<f64>,
    /// `g_r·δ` per row, `δ` the Newton step.
    slope: Vec<f64>,
    /// Which rows miss at `α` (`z_r > 0`), and which the normal equations hold: bit `r % 64`
    /// of word `r / 64`. As bits, a step finds the rows that changed side a word at a time.
    on: Vec<u64>,
    active: Vec<u64>,
    /// The rows that miss at the end of the step (`z_r + s_r > 0`).
    on_after: Vec<u64>,
    /// The normal equations of the active rows, `H = Σ w g gᵀ` (row-major; only the upper
    /// triangle is read), kept from step to step: a Newton step changes which rows miss for a
    /// few rows only, so only those are added or taken out.
    hess: Vec<f64>,
    /// The matrix factorised at each step (`H` with the ridge), column-major, refilled each
    /// step.
    factor: Vec<f64>,
    /// Rows whose side of the hinge changes within the step, for the line search.
    switching: Vec<usize>,
    /// Rows active throughout the step.
    on_rows: Vec<usize>,
    breaks: Vec<(f64, usize)>,
    /// Rows whose side of the hinge changed since the normal equations were summed.
    flips: Vec<usize>,
}

impl Scratch {
    /// Sizes the buffers for `m` rows over `d` coefficients.
    fn size_for(&mut self, d: usize, m: usize) {
        let words = m.div_ceil(64);
        self.g.resize(d, 0.0);
        self.z.resize(m, 0.0);
        self.slope.resize(m, 0.0);
        self.on.resize(words, 0);
        self.on_after.resize(words, 0);
        // The one buffer read before a step writes it (which rows changed side at the first
        // step; that step rebuilds the normal equations whatever it says).
        self.active.clear();
        self.active.resize(words, 0);
        self.hess.resize(d * d, 0.0);
        self.factor.resize(d * d, 0.0);
        self.switching.resize(m, 0);
        self.on_rows.resize(m, 0);
        self.flips.resize(m, 0);
        self.breaks.clear();
        self.breaks.reserve(m);
    }
}

/// Minimises `Σ_r w_r max(0, 1 + g_r·α)² + λ‖α‖²` from `start` (`λ > 0`). `None` when the
/// normal equations cannot be factorised (rows with non-finite entries).
pub fn fit(rows: &Rows, start: &[f64], lambda: f64) -> Option<Fit> {
    fit_with(rows, start, lambda, &mut Scratch::default())
}

/// [`fit`] in the buffers of `scratch` (the same result, to the last bit).
pub fn fit_with(rows: &Rows, start: &[f64], lambda: f64, scratch: &mut Scratch) -> Option<Fit> {
    scratch.size_for(rows.d, rows.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { fit_avx2(rows, start, lambda, scratch) };
    }
    fit_any(rows, start, lambda, scratch)
}

/// [`fit`] compiled for AVX2: the row loops run four entries at a time instead of two. The
/// same operations in the same order (no fused multiply-adds), so the same result to the
/// last bit as on any other CPU.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fit_avx2(rows: &Rows, start: &[f64], lambda: f64, scratch: &mut Scratch) -> Option<Fit> {
    fit_any(rows, start, lambda, scratch)
}

/// The fit, in `scratch` sized by [`Scratch::size_for`].
#[inline(always)]
fn fit_any(rows: &Rows, start: &[f64], lambda: f64, scratch: &mut Scratch) -> Option<Fit> {
    let d = rows.d;
    let m = rows.len();
    let mut alpha = DVector::from_column_slice(start);
    let Scratch {
        g,
        z,
        slope,
        on,
        active,
        on_after,
        hess,
        factor,
        switching,
        on_rows,
        breaks,
        flips,
    } = scratch;
    let (g, z, slope) = (&mut g[..d], &mut z[..m], &mut slope[..m]);
    let (on, active, on_after) = (&mut on[..], &mut active[..], &mut on_after[..]);
    let (hess, factor) = (&mut hess[..d * d], &mut factor[..d * d]);
    let (switching, on_rows, flips) = (&mut switching[..m], &mut on_rows[..m], &mut flips[..m]);
    // `b = −Σ w b_r g` of the normal equations.
    let mut b = DVector::<f64>::zeros(d);
    // The gradient, then (solved in place) the Newton step.
    let mut delta = DVector::<f64>::zeros(d);
    let mut built = false;
    let mut steps = 0;
    let mut full = false;
    // Large bases (high orders, where the shaping rarely settles anyway and the LPs take
    // over) get fewer steps: each costs rows × d².
    let max_steps = if d > LARGE_BASIS {
        MAX_STEPS_LARGE
    } else {
        MAX_STEPS
    };
    while steps < max_steps {
        steps += 1;
        // `z = b + Gα`, carried from step to step as `z + τ·Gδ` (the line search has `Gδ`),
        // and recomputed now and then so that rounding cannot build up.
        if steps % RECOMPUTE == 1 {
            z.copy_from_slice(&rows.b);
            rows.add_product(alpha.as_slice(), z);
        }
        // The rows that miss at `α`, and those whose side changed, in row order.
        positive_bits(m, |r| z[r], on);
        let mut changed = 0;
        let mut on_count = 0;
        for (k, (&now, &held)) in on.iter().zip(active.iter()).enumerate() {
            on_count += now.count_ones() as usize;
            push_bits(now ^ held, 64 * k, flips, &mut changed);
        }
        let flips = &flips[..changed];
        if changed == 0 && full {
            // The last step was a full one onto the minimiser of this very active set.
            break;
        }
        // `(H + λI) β = b` is the minimiser with the active set fixed. Rebuilt from scratch
        // when more than half the rows that miss are new (then it costs no more), updated
        // otherwise: the rows that start to miss are added, those that stop taken out.
        let rebuild = !built || 2 * changed > on_count;
        if rebuild {
            hess.fill(0.0);
            b.fill(0.0);
            active.copy_from_slice(on);
            for (k, &held) in active.iter().enumerate() {
                let mut bits = held;
                while bits != 0 {
                    let r = 64 * k + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    accumulate(hess, b.as_mut_slice(), rows, r, 1.0, g);
                }
            }
        } else {
            for &r in flips {
                let (k, bit) = (r / 64, 1_u64 << (r % 64));
                let sign = if active[k] & bit != 0 { -1.0 } else { 1.0 };
                active[k] ^= bit;
                accumulate(hess, b.as_mut_slice(), rows, r, sign, g);
            }
        }
        built = true;
        // Row-major upper triangle = column-major lower triangle, all the factorisation reads.
        // The Newton step `δ = −(H + λI)⁻¹∇` with `∇ = (H + λI)α − b` (`hess` read column
        // by column holds `H` in its lower triangle). Where the factorisation fails (the
        // active rows leave directions flat and λ is tiny), a ridge `μ` far below the rows'
        // scale is added: the step stays a descent direction, and the line search is on the
        // true objective.
        let top = (0..d).map(|i| hess[i * d + i]).fold(0.0_f64, f64::max);
        let grad = &mut delta;
        for ((gi, &bi), &ai) in grad.iter_mut().zip(b.iter()).zip(alpha.iter()) {
            *gi = -bi + lambda * ai;
        }
        // Row `j` of the triangle: its diagonal term, then each `h_ji` both to `∇_i` and
        // (summed in a register, in the same order) to `∇_j`.
        for j in 0..d {
            let aj = alpha[j];
            let mut gj = grad[j] + hess[j * d + j] * aj;
            for i in j + 1..d {
                let hij = hess[j * d + i];
                grad[i] += hij * aj;
                gj += hij * alpha[i];
            }
            grad[j] = gj;
        }
        let mut mu = 0.0;
        loop {
            factor.copy_from_slice(hess);
            for i in 0..d {
                factor[i * d + i] += lambda + mu;
            }
            if super::cholesky::factor(factor, d) {
                break;
            }
            if mu == 0.0 {
                mu = (RIDGE * top).max(f64::MIN_POSITIVE);
            } else if mu < top {
                mu *= 100.0;
            } else {
                return None;
            }
        }
        super::cholesky::solve(factor, d, delta.as_mut_slice());
        delta.neg_mut();
        if !delta.iter().all(|x| x.is_finite()) {
            return None;
        }
        // Along `α + τδ`, `τ ∈ [0, 1]`, a row is active throughout (its terms are summed
        // once), never, or it switches: only those are looked at again by the search.
        let ad = alpha.dot(&delta);
        let dd = delta.dot(&delta);
        let (mut c1, mut c2) = (lambda * ad, lambda * dd);
        let (mut f_const, mut f_lin, mut f_quad) = (0.0, 0.0, 0.0);
        rows.set_product(delta.as_slice(), slope);
        // Two lists, each in row order: the rows active throughout the step, and those
        // that switch side within it. The sums then run over the first.
        positive_bits(m, |r| z[r] + slope[r], on_after);
        let (mut n_on, mut n_sw) = (0, 0);
        for (k, (&at0, &at1)) in on.iter().zip(on_after.iter()).enumerate() {
            push_bits(at0 & at1, 64 * k, on_rows, &mut n_on);
            push_bits(at0 ^ at1, 64 * k, switching, &mut n_sw);
        }
        for &r in &on_rows[..n_on] {
            let (zr, sl, w) = (z[r], slope[r], rows.w[r]);
            c1 += w * zr * sl;
            c2 += w * sl * sl;
            f_const += w * zr * zr;
            f_lin += 2.0 * w * zr * sl;
            f_quad += w * sl * sl;
        }
        let switching = &switching[..n_sw];
        let tau = line_search(z, slope, &rows.w, switching, (c1, c2), breaks);
        // The objective before and after the step.
        let objective_at = |t: f64| -> f64 {
            let mut f = f_const + t * f_lin + t * t * f_quad;
            for &r in switching {
                let zr = z[r] + t * slope[r];
                if zr > 0.0 {
                    f += rows.w[r] * zr * zr;
                }
            }
            f + lambda * (alpha.dot(&alpha) + 2.0 * t * ad + t * t * dd)
        };
        let (f0, f1) = (objective_at(0.0), objective_at(tau));
        for (a, &dl) in alpha.iter_mut().zip(delta.iter()) {
            *a += tau * dl;
        }
        for (zr, sl) in z.iter_mut().zip(slope.iter()) {
            *zr += tau * sl;
        }
        full = tau >= 1.0 - 1e-9;
        if f0 - f1 <= STALL * f0 {
            // Far below what changes any decision: flat directions only.
            break;
        }
        if tau * delta.norm() <= 1e-12 * (1.0 + alpha.norm()) {
            break;
        }
    }
    Some(Fit {
        alpha: alpha.as_slice().to_vec(),
        steps,
    })
}

/// The exact line search: the least `τ ∈ [0, 1]` where `φ'(τ) = 0` (1 if `φ'(1) ≤ 0`), `φ` the
/// objective along the step. `φ'(τ)/2 = c1 + τ·c2 + Σ_r w_r (z_r + τ s_r) s_r` over the
/// `switching` rows active at `τ` (each on one side of its breakpoint `−z_r/s_r`): convex, so
/// `φ'` is nondecreasing and linear between breakpoints. A full step is decided by `φ'(1)`
/// alone. Otherwise the breakpoints are taken in increasing order from a heap (the root
/// usually lies among the first few, so they are not all sorted), carrying the piece's slope
/// and intercept; on the piece that holds the root both are summed afresh, so that no
/// rounding from rows added and taken out along the sweep reaches it.
#[inline(always)]
fn line_search(
    z: &[f64],
    slope: &[f64],
    w: &[f64],
    switching: &[usize],
    (c1, c2): (f64, f64),
    breaks: &mut Vec<(f64, usize)>,
) -> f64 {
    let term = |r: usize| (w[r] * z[r] * slope[r], w[r] * slope[r] * slope[r]);
    // The pieces at 0 and at 1: the rows active at either end.
    let (mut a, mut b) = (c1, c2);
    let (mut a1, mut b1) = (c1, c2);
    for &r in switching {
        let (ta, tb) = term(r);
        if z[r] > 0.0 {
            a += ta;
            b += tb;
        } else {
            a1 += ta;
            b1 += tb;
        }
    }
    if a1 + b1 <= 0.0 {
        return 1.0;
    }
    breaks.clear();
    breaks.extend(switching.iter().map(|&r| (-z[r] / slope[r], r)));
    for i in (0..breaks.len() / 2).rev() {
        sift_down(breaks, i);
    }
    let mut lo = 0.0;
    let mut hi = 1.0;
    while let Some(&(t, r)) = breaks.first() {
        let t = t.clamp(lo, 1.0);
        if a + t * b >= 0.0 {
            hi = t;
            break;
        }
        // Past the breakpoint `r` leaves (it was active) or joins.
        let (ta, tb) = term(r);
        if z[r] > 0.0 {
            a -= ta;
            b -= tb;
        } else {
            a += ta;
            b += tb;
        }
        lo = t;
        let last = breaks.len() - 1;
        breaks.swap(0, last);
        breaks.pop();
        sift_down(breaks, 0);
    }
    // The root's piece, summed afresh: the rows active inside it.
    let mid = 0.5 * (lo + hi);
    let (mut a, mut b) = (c1, c2);
    for &r in switching {
        if z[r] + mid * slope[r] > 0.0 {
            let (ta, tb) = term(r);
            a += ta;
            b += tb;
        }
    }
    if b > 0.0 { (-a / b).clamp(lo, hi) } else { lo }
}

/// Word `k` of `out` := which of the rows `64k…64k+63` (of `m`) have `value(r) > 0`, as bit
/// `r % 64` (a NaN is not positive; bits past `m` are 0).
#[inline(always)]
fn positive_bits(m: usize, value: impl Fn(usize) -> f64, out: &mut [u64]) {
    for (k, word) in out.iter_mut().enumerate() {
        let (from, to) = (64 * k, (64 * k + 64).min(m));
        let mut bits = 0_u64;
        for r in from..to {
            bits |= u64::from(value(r) > 0.0) << (r - from);
        }
        *word = bits;
    }
}

/// Appends `base + i` to `list[*n..]` for each set bit `i` of `bits`, lowest first.
#[inline(always)]
fn push_bits(mut bits: u64, base: usize, list: &mut [usize], n: &mut usize) {
    while bits != 0 {
        list[*n] = base + bits.trailing_zeros() as usize;
        *n += 1;
        bits &= bits - 1;
    }
}

/// Restores the min-heap order (by breakpoint) of `h` below position `i`.
fn sift_down(h: &mut [(f64, usize)], mut i: usize) {
    loop {
        let l = 2 * i + 1;
        if l >= h.len() {
            return;
        }
        let c = if l + 1 < h.len() && h[l + 1].0 < h[l].0 {
            l + 1
        } else {
            l
        };
        if h[c].0 < h[i].0 {
            h.swap(c, i);
            i = c;
        } else {
            return;
        }
    }
}

/// Adds `sign ×` row `r`'s terms to the normal equations: `w g gᵀ` to `hess` (row-major,
/// `d × d`; only its upper triangle is ever read) and `−w b_r g` to `b`. Each row of `hess` is
/// summed whole, below the diagonal too: loops of one fixed length, which vectorise without
/// a remainder, where the triangle's rows shrink by one each.
#[inline(always)]
fn accumulate(hess: &mut [f64], b: &mut [f64], rows: &Rows, r: usize, sign: f64, g: &mut [f64]) {
    let d = rows.d;
    rows.row_into(r, g);
    let w = sign * rows.w[r];
    for (i, row) in hess.chunks_exact_mut(d).enumerate().take(d) {
        let wi = w * g[i];
        if wi == 0.0 {
            continue;
        }
        b[i] -= wi * rows.b[r];
        for (h, gj) in row.iter_mut().zip(g.iter()) {
            *h += wi * gj;
        }
    }
}

/// `out = G·x`, summed exactly as `out = 0` and then [`add_product`] would (`0 + x_k g_k` on
/// the first column is not folded to `x_k g_k`: the bits stay the same, down to the sign of a
/// zero), without the pass that zeroes `out` first.
#[inline(always)]
fn set_product(cols: &[f64], stride: usize, m: usize, x: &[f64], out: &mut [f64]) {
    let stride = stride.max(1);
    let Some(k0) = x.iter().position(|&xk| xk != 0.0) else {
        out.fill(0.0);
        return;
    };
    let (x0, first) = (x[k0], &cols[k0 * stride..k0 * stride + m]);
    for (o, c) in out.iter_mut().zip(first) {
        *o = 0.0 + x0 * c;
    }
    add_product(&cols[(k0 + 1) * stride..], stride, m, &x[k0 + 1..], out);
}

/// `out += G·x` for `G` (`m` rows) stored column by column, `stride` apart.
#[inline(always)]
fn add_product(cols: &[f64], stride: usize, m: usize, x: &[f64], out: &mut [f64]) {
    for (col, &xk) in cols.chunks_exact(stride.max(1)).zip(x) {
        if xk == 0.0 {
            continue;
        }
        for (o, c) in out.iter_mut().zip(&col[..m]) {
            *o += xk * c;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One coefficient, one row `−α ≤ −1` (weight 1): `(1 − α)² + λα²` for `α < 1` is least
    /// at `α = 1/(1 + λ)`.
    #[test]
    fn one_row_meets_its_closed_form() {
        let mut rows = Rows::new(1);
        rows.push(&[-1.0], 1.0);
        for lambda in [1e-6, 0.5, 3.0] {
            let f = fit(&rows, &[0.0], lambda).unwrap();
            assert!(
                (f.alpha[0] - 1.0 / (1.0 + lambda)).abs() < 1e-9,
                "{lambda}: {f:?}"
            );
        }
    }

    /// Two rows that pull against each other, `−α ≤ −1` (weight 1) and `α ≤ −1` (weight 3):
    /// the minimiser of `(1 − α)² + 3(1 + α)²` is `α = −1/2`.
    #[test]
    fn opposing_rows_balance_by_weight() {
        let mut rows = Rows::new(1);
        rows.push(&[-1.0], 1.0);
        rows.push(&[1.0], 3.0);
        let f = fit(&rows, &[5.0], 1e-12).unwrap();
        assert!((f.alpha[0] + 0.5).abs() < 1e-9, "{f:?}");
    }

    /// Rows with an offset: `5 − α ≤ 0` (weight 1) pulls up, `−1 + α/2 ≤ 0` (weight 4, a
    /// box `α ≤ 2`) holds down; on `2 < α < 5` the objective `(5 − α)² + 4(α/2 − 1)²` is least
    /// at `α = 3.5`.
    #[test]
    fn offset_rows_meet_their_closed_form() {
        let mut rows = Rows::new(1);
        rows.push_offset(5.0, &[-1.0], 1.0);
        rows.push_offset(-1.0, &[0.5], 4.0);
        let f = fit(&rows, &[0.0], 1e-12).unwrap();
        assert!((f.alpha[0] - 3.5).abs() < 1e-9, "{f:?}");
    }

    /// Rows already met by the start cost nothing; the fit then only shrinks `α` as far as
    /// the rows allow: with `g = (−1, 0)` the second coefficient goes to 0 and the first to
    /// the edge of the row, `α₁ = 1/(1 + λ)`.
    #[test]
    fn satisfied_rows_leave_only_the_regulariser() {
        let mut rows = Rows::new(2);
        rows.push(&[-1.0, 0.0], 1.0);
        let f = fit(&rows, &[4.0, 7.0], 1e-3).unwrap();
        assert!((f.alpha[0] - 1.0 / 1.001).abs() < 1e-9, "{f:?}");
        assert!(f.alpha[1].abs() < 1e-9, "{f:?}");
    }

    /// The line search lands on the first root of `φ'` (or at 1 when `φ'` stays negative),
    /// held against `φ'` summed directly at the answer and just before it, on random steps
    /// with many rows switching side (some with weights 10⁴ times the others, as route rows).
    #[test]
    fn the_line_search_finds_the_first_root_of_the_slope() {
        let mut rng = crate::rng::SplitMix64::new(11);
        let mut breaks = Vec::new();
        let mut at_one = 0;
        for case in 0..400 {
            let k = 1 + rng.below(60) as usize;
            let mut z = Vec::new();
            let mut slope = Vec::new();
            let mut w = Vec::new();
            for _ in 0..k {
                // A row on one side at 0 and on the other at 1.
                let z0 = rng.unit() * 4.0 - 2.0;
                let z1 = if z0 > 0.0 {
                    -rng.unit() * 2.0
                } else {
                    rng.unit() * 2.0 + 1e-3
                };
                z.push(z0);
                slope.push(z1 - z0);
                w.push(if rng.unit() < 0.1 {
                    1e4
                } else {
                    0.1 + rng.unit()
                });
            }
            let switching: Vec<usize> = (0..k).collect();
            // φ'(0)/2 < 0: a descent direction.
            let c2 = rng.unit() * 3.0;
            let at0: f64 = (0..k)
                .filter(|&r| z[r] > 0.0)
                .map(|r| w[r] * z[r] * slope[r])
                .sum();
            let c1 = -at0.abs() - 1.0 - rng.unit() * 50.0 * (case % 3) as f64;
            let dphi = |t: f64| -> f64 {
                let mut d = c1 + t * c2;
                for r in 0..k {
                    let zr = z[r] + t * slope[r];
                    if zr > 0.0 {
                        d += w[r] * zr * slope[r];
                    }
                }
                d
            };
            let tau = line_search(&z, &slope, &w, &switching, (c1, c2), &mut breaks);
            assert!((0.0..=1.0).contains(&tau), "case {case}: {tau}");
            let scale = 1.0 + c1.abs() + w.iter().sum::<f64>() * 4.0;
            if tau == 1.0 && dphi(1.0) <= 0.0 {
                at_one += 1;
                continue;
            }
            assert!(
                dphi(tau).abs() <= 1e-9 * scale,
                "case {case}: φ'({tau}) = {}",
                dphi(tau)
            );
            assert!(
                dphi(tau - 1e-6) < 1e-9 * scale,
                "case {case}: not the first root"
            );
        }
        // Both outcomes were exercised.
        assert!(at_one > 0 && at_one < 400, "{at_one}");
    }

    /// Rows pushed past the room of their columns (which then move apart, twice) read back
    /// as they went in, and fit as the same rows given room for all of them at once.
    #[test]
    fn rows_survive_the_columns_growing() {
        let mut rng = crate::rng::SplitMix64::new(3);
        let d = 5;
        let mut grown = Rows::new(d);
        let mut roomy = Rows::with_capacity(d, 300);
        let mut pushed = Vec::new();
        for _ in 0..300 {
            let g: Vec<f64> = (0..d).map(|_| rng.unit() * 2.0 - 1.0).collect();
            let w = 0.5 + rng.unit();
            grown.push(&g, w);
            roomy.push(&g, w);
            pushed.push(g);
        }
        assert!(
            grown.stride > 2 * 72,
            "the columns grew twice: {}",
            grown.stride
        );
        let mut back = vec![0.0; d];
        for (r, g) in pushed.iter().enumerate() {
            grown.row_into(r, &mut back);
            assert_eq!(&back, g, "row {r}");
        }
        let a = fit(&grown, &vec![0.0; d], 1e-2).unwrap();
        let b = fit(&roomy, &vec![0.0; d], 1e-2).unwrap();
        assert_eq!(a.alpha, b.alpha);
        assert_eq!(a.steps, b.steps);
    }

    /// The fit built for AVX2 gives the plain build's result to the last bit (the 10×10
    /// learn's outcome hangs on rounding: a CPU must not change it), and so does a fit in
    /// buffers a fit of other rows (more, fewer, another dimension) left behind.
    #[test]
    fn the_avx2_build_and_reused_buffers_give_the_same_bits() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut shared = Scratch::default();
        for case in 0..20 {
            let d = 1 + rng.below(20) as usize;
            let mut rows = Rows::new(d);
            for _ in 0..(10 + rng.below(200)) {
                let g: Vec<f64> = (0..d).map(|_| rng.unit() * 2.0 - 1.0).collect();
                rows.push_offset(rng.unit() * 2.0 - 0.5, &g, 0.1 + rng.unit() * 1e3);
            }
            let start: Vec<f64> = (0..d).map(|_| rng.unit() - 0.5).collect();
            let mut fresh = Scratch::default();
            fresh.size_for(d, rows.len());
            let plain = fit_any(&rows, &start, 1e-6, &mut fresh).unwrap();
            let dispatched = fit(&rows, &start, 1e-6).unwrap();
            assert_eq!(plain.alpha, dispatched.alpha, "case {case}");
            assert_eq!(plain.steps, dispatched.steps, "case {case}");
            let reused = fit_with(&rows, &start, 1e-6, &mut shared).unwrap();
            assert_eq!(
                reused.alpha, dispatched.alpha,
                "case {case}, reused buffers"
            );
            assert_eq!(
                reused.steps, dispatched.steps,
                "case {case}, reused buffers"
            );
        }
    }

    /// `set_product` gives what zeroing and `add_product` give, to the bit (the sign of a
    /// zero too), with leading zero coefficients, all of them zero, and negative zeros in `G`.
    #[test]
    fn set_product_is_zeroing_then_adding_to_the_bit() {
        let mut rng = crate::rng::SplitMix64::new(11);
        for case in 0..40 {
            let d = 1 + rng.below(12) as usize;
            let mut rows = Rows::new(d);
            for _ in 0..(1 + rng.below(70)) {
                let g: Vec<f64> = (0..d)
                    .map(|_| match rng.below(5) {
                        0 => -0.0,
                        1 => 0.0,
                        _ => rng.unit() * 2.0 - 1.0,
                    })
                    .collect();
                rows.push(&g, 1.0);
            }
            let lead = rng.below(d as u64 + 1) as usize;
            let x: Vec<f64> = (0..d)
                .map(|k| if k < lead { 0.0 } else { rng.unit() - 0.5 })
                .collect();
            let mut added = vec![0.0; rows.len()];
            rows.add_product(&x, &mut added);
            let mut set = vec![f64::NAN; rows.len()];
            rows.set_product(&x, &mut set);
            let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&set),
                bits(&added),
                "case {case}, {lead} leading zeros"
            );
        }
    }

    /// The row lists the fit keeps as bits come back as the rows, in order, whose value is
    /// positive (not zero of either sign, not NaN), across word boundaries and a last word
    /// that is partly used.
    #[test]
    fn rows_as_bits_list_the_positive_ones_in_order() {
        let mut rng = crate::rng::SplitMix64::new(13);
        for m in [0_usize, 1, 2, 63, 64, 65, 127, 128, 130, 300] {
            let values: Vec<f64> = (0..m)
                .map(|_| match rng.below(6) {
                    0 => -0.0,
                    1 => 0.0,
                    2 => f64::NAN,
                    3 => f64::MIN_POSITIVE,
                    _ => rng.unit() * 2.0 - 1.0,
                })
                .collect();
            let mut words = vec![u64::MAX; m.div_ceil(64)];
            positive_bits(m, |r| values[r], &mut words);
            let mut list = vec![usize::MAX; m];
            let mut n = 0;
            for (k, &w) in words.iter().enumerate() {
                push_bits(w, 64 * k, &mut list, &mut n);
            }
            let want: Vec<usize> = (0..m).filter(|&r| values[r] > 0.0).collect();
            assert_eq!(&list[..n], &want[..], "{m} rows");
        }
    }

    /// A random over-determined set: the fit is a minimum — no coordinate nudge lowers the
    /// objective — and it does not depend on where it starts.
    #[test]
    fn random_rows_end_at_the_same_minimum_from_anywhere() {
        let mut rng = crate::rng::SplitMix64::new(7);
        let d = 6;
        let mut rows = Rows::new(d);
        for _ in 0..40 {
            let g: Vec<f64> = (0..d).map(|_| rng.unit() * 2.0 - 1.0).collect();
            rows.push(&g, 0.5 + rng.unit());
        }
        let lambda = 1e-2;
        let a = fit(&rows, &vec![0.0; d], lambda).unwrap();
        let b = fit(&rows, &vec![3.0; d], lambda).unwrap();
        let fa = rows.objective(&a.alpha, lambda);
        for k in 0..d {
            for h in [1e-5, -1e-5] {
                let mut x = a.alpha.clone();
                x[k] += h;
                assert!(rows.objective(&x, lambda) >= fa - 1e-12, "coefficient {k}");
            }
            assert!((a.alpha[k] - b.alpha[k]).abs() < 1e-7, "{a:?} {b:?}");
        }
        assert!(a.steps < MAX_STEPS, "{a:?}");
    }
}
