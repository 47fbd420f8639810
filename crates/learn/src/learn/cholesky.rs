//! The Cholesky factorisation and solve of the fits' dense normal equations (`d` up to a few
//! hundred, usually 9–25), on plain column-major slices.
//!
//! A fit factorises its `d × d` normal equations at every Newton step. nalgebra's
//! `Cholesky` on a `DMatrix` goes through views, strides and bounds checks per column
//! operation, and at `d = 9…25` that overhead is much of its cost (callgrind, 10×10 learn,
//! `d ≈ 12` on average: about 6 400 instructions per factorisation and solve, for ~500
//! multiply-adds of work; these take about 4 800). These functions do **the same
//! floating-point operations in the same order** as nalgebra 0.34's `Cholesky::new` and
//! `solve_mut` — left-looking column updates `y = (−l)·x + y`, division by the diagonal's
//! square root, forward substitution, and back substitution by its eight-accumulator dot
//! product — so a fit's result stays the same to the last bit (the tests hold them against
//! nalgebra). No fused multiply-adds: Rust never contracts `a * b + c`.

/// Factorises `a` (`d × d`, column-major; only the lower triangle is read) in place into
/// the lower-triangular `L` with `A = L·Lᵀ` (the upper triangle is left as it was). `false`
/// when `A` is not positive definite (a zero, negative or NaN pivot); `a` is then
/// partly overwritten.
#[inline(always)]
pub(crate) fn factor(a: &mut [f64], d: usize) -> bool {
    debug_assert_eq!(a.len(), d * d);
    for j in 0..d {
        // Column `j`, rows `j..`, less `L[j,k]·` column `k` for every column `k < j`, in
        // increasing `k`. Each entry's updates form one chain, so the rows are taken in
        // blocks held in registers across all `k` (one pass over the earlier columns per
        // block instead of a load and store of the column per `k`).
        let (before, rest) = a.split_at_mut(j * d);
        let col_j = &mut rest[j..d];
        let mut i = 0;
        while i + 8 <= col_j.len() {
            update_block::<8>(&mut col_j[i..i + 8], before, d, j, j + i);
            i += 8;
        }
        if i + 4 <= col_j.len() {
            update_block::<4>(&mut col_j[i..i + 4], before, d, j, j + i);
            i += 4;
        }
        while i < col_j.len() {
            update_block::<1>(&mut col_j[i..i + 1], before, d, j, j + i);
            i += 1;
        }
        let diag = col_j[0];
        // nalgebra's `try_sqrt`: `None` unless `diag ≥ 0`, and a zero pivot fails too.
        if diag == 0.0 || diag.is_nan() || diag < 0.0 {
            return false;
        }
        let denom = diag.sqrt();
        col_j[0] = denom;
        for y in &mut col_j[1..] {
            *y /= denom;
        }
    }
    true
}

/// `y[t] += (−L[j,k])·L[row + t, k]` for every column `k` of `before` in turn (nalgebra's
/// `(−l)·x + y`: IEEE addition is commutative, so the same bits).
#[inline(always)]
fn update_block<const W: usize>(y: &mut [f64], before: &[f64], d: usize, j: usize, row: usize) {
    let mut acc = [0.0; W];
    acc.copy_from_slice(y);
    for col_k in before.chunks_exact(d) {
        let f = -col_k[j];
        let x = &col_k[row..row + W];
        for t in 0..W {
            acc[t] += f * x[t];
        }
    }
    y.copy_from_slice(&acc);
}

/// Solves `L·Lᵀ x = b` in place, `l` from [`factor`].
#[inline(always)]
pub(crate) fn solve(l: &[f64], d: usize, b: &mut [f64]) {
    debug_assert_eq!(l.len(), d * d);
    debug_assert_eq!(b.len(), d);
    // `L y = b`, column by column.
    for i in 0..d {
        let col = &l[i * d..(i + 1) * d];
        let coeff = b[i] / col[i];
        b[i] = coeff;
        let minus = -coeff;
        for (y, &x) in b[i + 1..].iter_mut().zip(&col[i + 1..]) {
            *y += minus * x;
        }
    }
    // `Lᵀ x = y`, from the last row up.
    for i in (0..d).rev() {
        let col = &l[i * d..(i + 1) * d];
        let (head, tail) = b.split_at_mut(i + 1);
        let dot = dot8(&col[i + 1..], tail);
        head[i] = (head[i] - dot) / col[i];
    }
}

/// `x·y` summed as nalgebra's `dot` on a dynamically sized vector sums it: eight running
/// sums over blocks of eight, combined in pairs (0+4, 1+5, 2+6, 3+7), then the rest one by one.
#[inline(always)]
fn dot8(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0_f64; 8];
    let mut xs = x.chunks_exact(8);
    let mut ys = y.chunks_exact(8);
    for (xb, yb) in (&mut xs).zip(&mut ys) {
        for k in 0..8 {
            acc[k] += xb[k] * yb[k];
        }
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for (&a, &b) in xs.remainder().iter().zip(ys.remainder()) {
        res += a * b;
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use nalgebra::{Cholesky, DMatrix, DVector};

    /// A symmetric positive definite `d × d` matrix `Bᵀ B + ε I`, column-major, with some
    /// exact zeros (as normal equations of sparse rows have), and a right-hand side.
    fn spd(rng: &mut SplitMix64, d: usize, rows: usize) -> (Vec<f64>, Vec<f64>) {
        let b: Vec<f64> = (0..rows * d)
            .map(|_| {
                let u = rng.unit();
                if u < 0.2 { 0.0 } else { 2.0 * u - 1.0 }
            })
            .collect();
        let mut a = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                a[j * d + i] = (0..rows).map(|r| b[r * d + i] * b[r * d + j]).sum::<f64>();
            }
            a[i * d + i] += 1e-9;
        }
        let rhs = (0..d).map(|_| 4.0 * rng.unit() - 2.0).collect();
        (a, rhs)
    }

    /// Factor and solve equal nalgebra's to the bit, at every size the fits use and the
    /// sizes around the eight-wide blocks of its dot product, and a large one.
    #[test]
    fn factor_and_solve_are_nalgebras_to_the_bit() {
        let mut rng = SplitMix64::new(7);
        for d in (1..=40).chain([49, 64, 100]) {
            for rows in [d, 2 * d + 3] {
                let (a, rhs) = spd(&mut rng, d, rows);
                let theirs =
                    Cholesky::new(DMatrix::from_column_slice(d, d, &a)).expect("positive definite");
                let mut x_theirs = DVector::from_column_slice(&rhs);
                theirs.solve_mut(&mut x_theirs);
                let l_theirs = theirs.unpack_dirty();

                let mut l = a.clone();
                assert!(factor(&mut l, d), "d {d}: not factorised");
                for j in 0..d {
                    for i in j..d {
                        assert_eq!(
                            l[j * d + i].to_bits(),
                            l_theirs[(i, j)].to_bits(),
                            "d {d}, L[{i},{j}]"
                        );
                    }
                }
                let mut x = rhs.clone();
                solve(&l, d, &mut x);
                for (i, (a, b)) in x.iter().zip(x_theirs.iter()).enumerate() {
                    assert_eq!(a.to_bits(), b.to_bits(), "d {d}, x[{i}]");
                }
            }
        }
    }

    /// A matrix that is not positive definite fails, as nalgebra's does: a zero, negative
    /// or NaN pivot, first or later.
    #[test]
    fn a_matrix_that_is_not_positive_definite_is_refused() {
        let cases: [(usize, Vec<f64>); 5] = [
            (1, vec![0.0]),
            (1, vec![-1.0]),
            (2, vec![1.0, 2.0, 2.0, 1.0]),
            (2, vec![1.0, 1.0, 1.0, 1.0]),
            (2, vec![f64::NAN, 0.0, 0.0, 1.0]),
        ];
        for (d, a) in cases {
            assert!(
                Cholesky::new(DMatrix::from_column_slice(d, d, &a)).is_none(),
                "nalgebra factorised {a:?}"
            );
            let mut l = a.clone();
            assert!(!factor(&mut l, d), "factorised {a:?}");
        }
        let mut ok = vec![4.0, 2.0, 2.0, 5.0];
        assert!(factor(&mut ok, 2));
        assert_eq!(ok[0], 2.0);
        assert_eq!(ok[1], 1.0);
        assert_eq!(ok[3], 2.0);
    }
}
