//! A two-level preconditioner: any smoother (block Gauss-Seidel over frames, say),
//! balanced by an exact solve on the block-wise constant vectors.
//!
//! A frame smoother leaves slowest the error that is nearly constant within each block
//! and smooth across blocks: the diagonal blocks of the 3D+t operator are Laplacians
//! plus a small temporal term, nearly singular on the constant vector, and the chain of
//! K blocks couples those. K unknowns capture it (docs/solvers.md, "Two-level
//! preconditioner").

use crate::matrix::{block_rows, column_slices, column_slices_mut, copy_unless_sliced, has_sliced_columns};
use crate::sums::{dots4, in_block_order};
use crate::{dot4 as dot, BlockShift, BlockTridiagonal, Preconditioner};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Mat, MatMut, MatRef};
use rayon::prelude::*;
use std::sync::Arc;

/// `sum_i a_i`, as [`dot4`] sums.
fn sum(a: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let a4 = a.chunks_exact(4);
    let tail: f64 = a4.remainder().iter().sum();
    for x in a4 {
        for l in 0..4 {
            acc[l] += x[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The coarse space of block-wise constant vectors, `Z = [z_0, ..., z_(K-1)]` with
/// `z_k` one on the rows of block `k` and zero elsewhere, and its Galerkin matrix
/// `E = Z^T A Z`: tridiagonal, `E_kk = 1^T L^(k) 1` and `E_(k,k+1) = 1^T d_k`, kept as
/// its Cholesky factor. `A Z` is kept as the block row sums `s_k = L^(k) 1` and the
/// couplings `d_k`: column `k` of `A Z` is `s_k` on block `k` and `d_(k-1)`, `d_k` on its
/// neighbours.
#[derive(Debug, Clone)]
pub struct BlockConstants {
    block_size: usize,
    /// `s_k = L^(k) 1`, per block.
    row_sums: Vec<Vec<f64>>,
    /// `d_k`, the diagonal of `D^(k)`.
    couplings: Vec<Arc<[f64]>>,
    /// `E = C C^T`, `C` lower bidiagonal: its diagonal and its subdiagonal.
    diagonal: Vec<f64>,
    subdiagonal: Vec<f64>,
}

impl BlockConstants {
    /// The coarse space of `a`, or `None` where `E` is not numerically positive
    /// definite (a pivot of its Cholesky factorisation not positive and finite), which
    /// for a positive definite `a` only rounding can cause.
    pub fn new(a: &BlockTridiagonal) -> Option<Self> {
        let (k_count, n) = (a.num_blocks(), a.block_size());
        // `L^(k)` is symmetric, so its column sums are its row sums.
        let row_sums: Vec<Vec<f64>> = (0..k_count)
            .into_par_iter()
            .map(|k| {
                let block = a.diagonal_block(k);
                (0..n).map(|j| block.val_of_col(j).iter().sum()).collect()
            })
            .collect();
        let couplings: Vec<Arc<[f64]>> = (0..k_count.saturating_sub(1)).map(|k| a.shared_off_diagonal(k)).collect();
        let e_diagonal: Vec<f64> = row_sums.iter().map(|s| s.iter().sum()).collect();
        let e_off: Vec<f64> = couplings.iter().map(|d| d.iter().sum()).collect();
        let (mut diagonal, mut subdiagonal) = (Vec::with_capacity(k_count), Vec::with_capacity(k_count));
        for k in 0..k_count {
            let below: f64 = if k == 0 { 0.0 } else { subdiagonal[k - 1] };
            let pivot = e_diagonal[k] - below * below;
            if !(pivot > 0.0 && pivot.is_finite()) {
                return None;
            }
            let c = pivot.sqrt();
            diagonal.push(c);
            if k + 1 < k_count {
                subdiagonal.push(e_off[k] / c);
            }
        }
        if subdiagonal.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Self { block_size: n, row_sums, couplings, diagonal, subdiagonal })
    }

    /// Number of blocks, the coarse dimension K.
    pub fn num_blocks(&self) -> usize {
        self.diagonal.len()
    }

    /// `y = E^-1 g` in place: a forward and a backward bidiagonal substitution.
    fn solve_coarse(&self, g: &mut [f64]) {
        let k_count = self.num_blocks();
        for k in 0..k_count {
            let carry = if k == 0 { 0.0 } else { self.subdiagonal[k - 1] * g[k - 1] };
            g[k] = (g[k] - carry) / self.diagonal[k];
        }
        for k in (0..k_count).rev() {
            let carry = if k + 1 == k_count { 0.0 } else { self.subdiagonal[k] * g[k + 1] };
            g[k] = (g[k] - carry) / self.diagonal[k];
        }
    }

    /// Per block `k` and column `c`, `g[k][c] = sum_i x[k n + i, c]`: `Z^T x`.
    fn restrict(&self, x: &[&[f64]]) -> Vec<Vec<f64>> {
        let n = self.block_size;
        (0..self.num_blocks())
            .into_par_iter()
            .map(|k| x.iter().map(|xc| sum(&xc[k * n..(k + 1) * n])).collect())
            .collect()
    }

    /// Block `j`'s parts of `(A Z)^T x` in one column: `(s_j . x_j, d_(j-1) . x_j,
    /// d_j . x_j)`, the terms that block `j` of `x` gives to itself and to its
    /// neighbours (zero where there is no neighbour), and `r_j . x_j` where `r_j` is
    /// given (else zero): one pass over the rows, each sum as [`dot4`](crate::dot4)
    /// adds it.
    fn az_parts(&self, j: usize, xj: &[f64], rj: Option<&[f64]>) -> [f64; 4] {
        let s = &self.row_sums[j][..];
        let prev = (j > 0).then(|| &self.couplings[j - 1][..]);
        let next = (j + 1 < self.num_blocks()).then(|| &self.couplings[j][..]);
        // An absent factor is stood in for by `s` (read anyway) and its sum dropped.
        let sums = dots4([s, prev.unwrap_or(s), next.unwrap_or(s), rj.unwrap_or(s)], xj);
        [sums[0], prev.map_or(0.0, |_| sums[1]), next.map_or(0.0, |_| sums[2]), rj.map_or(0.0, |_| sums[3])]
    }

    /// Per block `k` and column `c`, `((A Z)^T x)[k][c] = s_k . x_k + d_(k-1) . x_(k-1) + d_k . x_(k+1)`,
    /// from every block's [`Self::az_parts`] (`parts[j][c]`).
    fn combine_az(&self, parts: &[Vec<[f64; 3]>]) -> Vec<Vec<f64>> {
        let k_count = self.num_blocks();
        (0..k_count)
            .map(|k| {
                (0..parts[k].len())
                    .map(|c| {
                        let mut v = parts[k][c][0];
                        if k > 0 {
                            v += parts[k - 1][c][2];
                        }
                        if k + 1 < k_count {
                            v += parts[k + 1][c][1];
                        }
                        v
                    })
                    .collect()
            })
            .collect()
    }

    /// `y = E^-1 g` for every column of `g` (indexed `[k][c]`), in place.
    fn solve_columns(&self, g: &mut [Vec<f64>]) {
        let cols = g.first().map_or(0, Vec::len);
        let mut column = vec![0.0; g.len()];
        for c in 0..cols {
            for (v, gk) in column.iter_mut().zip(g.iter()) {
                *v = gk[c];
            }
            self.solve_coarse(&mut column);
            for (v, gk) in column.iter().zip(g.iter_mut()) {
                gk[c] = *v;
            }
        }
    }
}

/// The balancing two-level preconditioner (Mandel's balancing Neumann-Neumann form;
/// Tang, Nabben, Vuik and Erlangga 2009 call it BNN):
///
/// ```text
/// P = Q + (I - Q A) M^-1 (I - A Q),    Q = Z E^-1 Z^T,    E = Z^T A Z,
/// ```
///
/// with `M^-1` the smoother and `Z` the block-wise constants ([`BlockConstants`]). `P`
/// is symmetric positive definite for any symmetric positive definite `M` and `E`, and
/// `P A z = z` on the coarse space. One application costs the smoother's plus a few
/// passes over the vectors and two tridiagonal K x K solves. On the 3D+t operator it
/// takes PCG with red-black block Gauss-Seidel from 14-15 iterations to 6-8
/// (docs/solvers.md). Where `E` is not numerically positive definite the coarse level
/// is left out and `P = M^-1` ([`TwoLevel::has_coarse`]).
///
/// ```
/// use faer::Mat;
/// use faer::sparse::{SparseColMat, Triplet};
/// use spacetime_blocktri::{BlockGaussSeidel, BlockTridiagonal, Pcg, PcgOptions, Solver, SweepOrder, TwoLevel};
/// // Four frames of two unknowns, each block nearly singular on (1, 1).
/// let block = || SparseColMat::try_new_from_triplets(2, 2, &[
///     Triplet::new(0, 0, 2.001), Triplet::new(1, 1, 2.001), Triplet::new(0, 1, -1.0), Triplet::new(1, 0, -1.0),
/// ]).unwrap();
/// let a = BlockTridiagonal::new(vec![block(), block(), block(), block()], vec![vec![-0.5; 2]; 3]).unwrap();
/// let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
/// assert!(pre.has_coarse());
/// let (_x, info) = Pcg::new(a.clone(), pre, PcgOptions::default()).solve_new(Mat::ones(8, 1).as_ref()).unwrap();
/// assert!(info.relative_residual.unwrap() < 1e-10);
/// ```
#[derive(Debug, Clone)]
pub struct TwoLevel<P> {
    smoother: P,
    coarse: Option<BlockConstants>,
}

impl<P: Preconditioner> TwoLevel<P> {
    /// The two-level preconditioner of `a` around `smoother`.
    pub fn new(a: &BlockTridiagonal, smoother: P) -> Self {
        Self { smoother, coarse: BlockConstants::new(a) }
    }

    /// Whether the coarse correction is applied.
    pub fn has_coarse(&self) -> bool {
        self.coarse.is_some()
    }

    /// The smoother.
    pub fn smoother(&self) -> &P {
        &self.smoother
    }
}

impl<P: Preconditioner> Preconditioner for TwoLevel<P> {
    /// "two-level block Gauss-Seidel", "two-level block Jacobi"; "two-level" around
    /// another smoother.
    fn name(&self) -> &'static str {
        match (self.coarse.is_some(), self.smoother.name()) {
            (false, name) => name,
            (true, "block Gauss-Seidel") => "two-level block Gauss-Seidel",
            (true, "block Jacobi") => "two-level block Jacobi",
            (true, _) => "two-level",
        }
    }

    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
        self.apply_summing(r, z, false);
    }

    /// The rows of `r` and `z` of each block summed in the pass that adds the coarse
    /// correction to `z`'s.
    fn apply_and_dot(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) -> Vec<f64> {
        self.apply_summing(r, z, true)
    }

    /// `w = M^-1 (r - A Z y)` the smoother's output and `t = y - E^-1 (A Z)^T w` the
    /// coarse shift: `r^T z = sum_k (r_k^T w_k + t_k 1^T r_k)`, the first summed from each block of
    /// `w` as the smoother finishes it, the second from the restriction `Z^T r` that
    /// the coarse solve needs anyway. So `z` is never written: conjugate gradients add
    /// `t` as they form the next direction, and the pass over `z` that would add it
    /// (reading `r` for the dot product, reading and writing `z`) is gone.
    fn apply_deferring(&self, r: MatRef<'_, f64>, w: MatMut<'_, f64>) -> (Vec<f64>, Option<BlockShift>) {
        let Some(coarse) = &self.coarse else {
            return self.smoother.apply_deferring(r, w);
        };
        if !has_sliced_columns(w.rb()) {
            return (self.apply_and_dot(r, w), None);
        }
        let r_copy = copy_unless_sliced(r);
        let r = r_copy.as_ref().map_or(r, |m| m.as_ref());
        let Smoothed { shift, restricted, rw } = self.smooth(coarse, r, w, true);
        let parts: Vec<Vec<f64>> = rw
            .iter()
            .zip(&shift)
            .zip(&restricted)
            .map(|((rw, t), g)| rw.iter().zip(t).zip(g).map(|((rw, t), g)| rw + t * g).collect())
            .collect();
        (in_block_order(parts, r.ncols()), Some(BlockShift { block_size: coarse.block_size, shift }))
    }
}

/// One application's smoother part ([`TwoLevel::smooth`]).
struct Smoothed {
    /// `t = y - E^-1 (A Z)^T w`, `[block][column]`: `z = w + Z t`.
    shift: Vec<Vec<f64>>,
    /// `Z^T r`, `[block][column]`.
    restricted: Vec<Vec<f64>>,
    /// `r_k^T w_k`, `[block][column]`, where asked for (else empty).
    rw: Vec<Vec<f64>>,
}

impl<P: Preconditioner> TwoLevel<P> {
    /// The smoother's part of an application, `r` and `w` with sliced columns:
    /// `w = M^-1 (r - A Z y)` with `y = E^-1 Z^T r`, and the shift
    /// `t = y - E^-1 (A Z)^T w`, so that `z = w + Z t`. `(A Z)^T w`, and with `dots`
    /// each block's `r_k^T w_k`, are summed from each block of `w` as soon as the
    /// smoother has finished it, while its rows are in cache.
    fn smooth(&self, coarse: &BlockConstants, r: MatRef<'_, f64>, w: MatMut<'_, f64>, dots: bool) -> Smoothed {
        let (n, k_count) = (coarse.block_size, coarse.num_blocks());
        let rs = column_slices(r);
        let restricted = coarse.restrict(&rs);
        let mut y = restricted.clone();
        coarse.solve_columns(&mut y);
        // The smoother of r1 = r - (A Z) y, each block of r corrected as it is read
        // (no copy of r): block k of column c of (A Z) y is
        // s_k y_k + d_(k-1) y_(k-1) + d_k y_(k+1).
        let correction = |k: usize, c: usize, r_k: &[f64], out: &mut [f64]| {
            let s = &coarse.row_sums[k][..n];
            let (r_k, out) = (&r_k[..n], &mut out[..n]);
            let yk = y[k][c];
            let prev = (k > 0).then(|| (&coarse.couplings[k - 1][..n], y[k - 1][c]));
            let next = (k + 1 < k_count).then(|| (&coarse.couplings[k][..n], y[k + 1][c]));
            match (prev, next) {
                (Some((dp, yp)), Some((dn, yn))) => {
                    for i in 0..n {
                        out[i] = r_k[i] - s[i] * yk - dp[i] * yp - dn[i] * yn;
                    }
                }
                (Some((d, yd)), None) | (None, Some((d, yd))) => {
                    for i in 0..n {
                        out[i] = r_k[i] - s[i] * yk - d[i] * yd;
                    }
                }
                (None, None) => {
                    for i in 0..n {
                        out[i] = r_k[i] - s[i] * yk;
                    }
                }
            }
        };
        // Per column: block k's three parts of (A Z)^T w, then r_k^T w_k.
        let finish = |k: usize, wk: MatRef<'_, f64>| -> Vec<f64> {
            let copy = copy_unless_sliced(wk);
            let wk = copy.as_ref().map_or(wk, |m| m.as_ref());
            let mut out = Vec::with_capacity(4 * wk.ncols());
            for (c, xk) in column_slices(wk).into_iter().enumerate() {
                out.extend(coarse.az_parts(k, xk, dots.then(|| &rs[c][k * n..(k + 1) * n])));
            }
            out
        };
        let cols = r.ncols();
        let mut w = w;
        let mut finished = self.smoother.apply_corrected_finishing(r, n, &correction, &finish, w.rb_mut());
        if finished.len() != k_count || finished.iter().any(|f| f.len() != 4 * cols) {
            // A smoother that did not finish every block: finish them now.
            finished = crate::pcg::finish_blocks(w.rb(), n, &finish);
        }
        let az: Vec<Vec<[f64; 3]>> =
            finished.iter().map(|f| f.chunks_exact(4).map(|p| [p[0], p[1], p[2]]).collect()).collect();
        let mut y2 = coarse.combine_az(&az);
        coarse.solve_columns(&mut y2);
        let shift = y.iter().zip(&y2).map(|(y, y2)| y.iter().zip(y2).map(|(a, b)| a - b).collect()).collect();
        let rw = match dots {
            true => finished.iter().map(|f| f.chunks_exact(4).map(|p| p[3]).collect()).collect(),
            false => Vec::new(),
        };
        Smoothed { shift, restricted, rw }
    }

    /// [`Preconditioner::apply`], and with `dots` each column's `r^T z`
    /// ([`Preconditioner::apply_and_dot`]; else an empty vector).
    fn apply_summing(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>, dots: bool) -> Vec<f64> {
        let Some(coarse) = &self.coarse else {
            if dots {
                return self.smoother.apply_and_dot(r, z);
            }
            self.smoother.apply(r, z);
            return Vec::new();
        };
        let (n, k_count, cols) = (coarse.block_size, coarse.num_blocks(), r.ncols());
        let r_copy = copy_unless_sliced(r);
        let r = r_copy.as_ref().map_or(r, |m| m.as_ref());
        let rs = column_slices(r);
        let mut z_copy = (!has_sliced_columns(z.rb())).then(|| Mat::<f64>::zeros(n * k_count, cols));
        let mut w = match z_copy.as_mut() {
            Some(m) => m.as_mut(),
            None => z.rb_mut(),
        };
        let shift = self.smooth(coarse, r, w.rb_mut(), false).shift;
        let parts: Vec<Vec<f64>> = block_rows(column_slices_mut(w), n, k_count)
            .into_par_iter()
            .enumerate()
            .map(|(k, mut wk)| {
                for (c, b) in wk.iter_mut().enumerate() {
                    let shift = shift[k][c];
                    for v in b.iter_mut() {
                        *v += shift;
                    }
                }
                match dots {
                    true => rs.iter().zip(&wk).map(|(r, w)| dot(&r[k * n..(k + 1) * n], w)).collect(),
                    false => Vec::new(),
                }
            })
            .collect();
        if let Some(m) = z_copy {
            z.copy_from(&m);
        }
        in_block_order(parts, cols)
    }
}
