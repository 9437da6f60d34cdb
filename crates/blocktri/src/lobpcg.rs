//! The lowest eigenpairs of a block-tridiagonal pencil `W phi = lambda M phi` without a
//! factor of the whole matrix: LOBPCG (Knyazev 2001), preconditioned by the frame-parallel
//! two-level block Gauss-Seidel sweep of the solvers ([`TwoLevel`] around a red-black
//! [`BlockGaussSeidel`] of `A = W - sigma M`).
//!
//! Each step takes the block `X` of `b` Ritz vectors, their residuals
//! `R = A X - M X diag(mu)`, the preconditioned residuals `Z = T R` and the previous
//! search directions `P`, makes `S = [X, Z, P]` `M`-orthonormal (`Z` and `P`
//! orthogonalised against what comes before them twice, then within themselves through
//! the eigendecomposition of their Gram matrix, vanished directions replaced by random
//! ones), and takes the lowest `b` Ritz pairs of `S^T A S`: the new `X`, and the new
//! `P = [Z, P] C` (the part of the new `X` outside the old one, the orthogonal basis of
//! Hetmaniuk and Lehoucq 2006). Columns a tenth below the tolerance add no more
//! directions (soft locking). Every vector is kept `M`-orthogonal to the locked
//! constant, where `W 1 = 0`. Memory is about `10 b` vectors of the pencil's size,
//! allocated once (a step allocates no block of `n` rows), and the frames' factors:
//! linear in `K V`, where a factor of the whole pencil fills faster (docs/spectrum.md). A step costs one preconditioner sweep and three products
//! with `A` of at most `b` columns each, and dense products of `n x 3b` blocks; the
//! number of steps follows the preconditioner's condition and the gaps, not the size.
//!
//! ```
//! use spacetime_blocktri::model::grid_in_time;
//! use spacetime_blocktri::{lowest_eigenpairs_preconditioned, EigenProgress, LobpcgOptions};
//! use std::ops::ControlFlow;
//! // 8 frames of a 6 x 6 grid's Laplacian, joined in time: the constant first, then
//! // the lowest temporal mode, 0.5 (2 - 2 cos(pi / 8)).
//! let w = grid_in_time(6, 8, 0.5, 0.0).unwrap();
//! let options = LobpcgOptions { count: 2, ..Default::default() };
//! let mut steps = 0;
//! let mut count_steps = |_: &EigenProgress| {
//!     steps += 1;
//!     ControlFlow::Continue(())
//! };
//! let pairs = lowest_eigenpairs_preconditioned(&w, &vec![1.0; w.dim()], &options, &mut count_steps).unwrap();
//! assert_eq!(steps, pairs.restarts);
//! assert_eq!(pairs.constant, Some(0));
//! let temporal = 0.5 * (2.0 - 2.0 * (std::f64::consts::PI / 8.0).cos());
//! assert!((pairs.values[1] - temporal).abs() < 1e-9);
//! ```

use crate::eigen::{
    heed, orthonormalise_block, orthonormalise_in_place, relative_residual, residuals_and_constant, xorshift,
    EigenMethod, EigenMonitor, EigenPairs, EigenProgress,
};
use crate::{
    memory, BlockGaussSeidel, BlockTriError, BlockTridiagonal, Preconditioner, ShapeError, SweepOrder, TwoLevel,
};
use faer::linalg::matmul::matmul;
use faer::sparse::SparseColMat;
use faer::{get_global_parallelism, Accum, Mat, MatMut, MatRef, Side};

/// What [`lowest_eigenpairs_preconditioned`] computes.
#[derive(Debug, Clone, PartialEq)]
pub struct LobpcgOptions {
    /// How many of the lowest eigenpairs.
    pub count: usize,
    /// A pair is accepted when its residual `|W phi - lambda M phi| / (|W|_1 |phi| +
    /// |lambda| |M phi|)` is at most this.
    pub tolerance: f64,
    /// Steps before giving up.
    pub max_iterations: usize,
    /// The shift of the preconditioned matrix `A = W - sigma M`; default `-1e-8` times
    /// `max_i W_ii / M_ii`, as [`crate::EigenOptions::shift`].
    pub shift: Option<f64>,
}

impl Default for LobpcgOptions {
    fn default() -> Self {
        Self { count: 6, tolerance: 1e-10, max_iterations: 2000, shift: None }
    }
}

/// The lowest `options.count` eigenpairs of `W phi = lambda M phi`, `w` symmetric
/// positive semidefinite block tridiagonal, `mass` the positive diagonal of `M`, by
/// preconditioned LOBPCG (module docs). The residuals are those of
/// [`crate::lowest_eigenpairs`], to `options.tolerance`; the start block is a fixed
/// pseudo-random one. The pairs' `solves` count the preconditioned columns, and
/// `restarts` the steps. The pencil is solved as it is, not scaled into range as
/// [`crate::lowest_eigenpairs`] scales it: sequences scaled by `2^±300` give the same
/// pairs, scaled (tested in `spacetime-spectrum`). `monitor` hears each step that does
/// not finish (minutes at the sizes this is for) and may stop the run
/// ([`BlockTriError::Stopped`]); `&mut |_| ControlFlow::Continue(())` runs it to the end.
pub fn lowest_eigenpairs_preconditioned(
    w: &BlockTridiagonal,
    mass: &[f64],
    options: &LobpcgOptions,
    monitor: &mut EigenMonitor<'_>,
) -> Result<EigenPairs, BlockTriError> {
    let n = w.dim();
    if mass.len() != n {
        return Err(ShapeError::Pencil { n, cols: n, masses: mass.len() }.into());
    }
    if options.count == 0 || options.count >= n {
        return Err(ShapeError::PairCount { count: options.count, n }.into());
    }
    if let Some(i) = mass.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(BlockTriError::NonFinite { row: i, col: i, value: mass[i] });
    }
    let scale = block_pencil_scale(w, mass);
    let sigma = options.shift.unwrap_or(-1e-8 * scale.max(f64::MIN_POSITIVE));
    let w_norm = one_norm_by_columns(w);
    // The constant vector, where W 1 = 0: known exactly, kept out of the search.
    let mut ones = Mat::<f64>::from_fn(n, 1, |_, _| 1.0);
    let mut w_ones = Mat::<f64>::zeros(n, 1);
    w.apply(ones.as_ref(), w_ones.as_mut());
    let constant = w_ones.col_as_slice(0).iter().all(|x| x.abs() <= 1e-12 * w_norm);
    let unit = 1.0 / mass.iter().sum::<f64>().sqrt();
    ones.col_as_slice_mut(0).iter_mut().for_each(|v| *v = unit);
    let locked: Vec<&[f64]> = if constant { vec![ones.col_as_slice(0)] } else { Vec::new() };
    let k = options.count - usize::from(constant);
    let space = n - usize::from(constant);
    // The Rayleigh-Ritz space [X, Z, P] must fit in the space left.
    let b = (k + k.clamp(4, 8)).min(space / 3);
    if b < k.max(1) {
        let most = space / 3 + usize::from(constant);
        return Err(ShapeError::LobpcgPairCount { count: options.count, n, most }.into());
    }
    memory::ensure(memory::times(n, (12 * b + 8) * size_of::<f64>()), || {
        format!("LOBPCG on {n} unknowns ({b} vectors a block, 12 blocks)")
    })?;
    let a = shifted_blocks(w, mass, sigma)?;
    let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack)?);
    let mut random = xorshift();
    let start = Mat::<f64>::from_fn(n, b, |_, _| random());
    let (_, _, x) = orthonormalise_block(Mat::<f64>::zeros(n, 0).as_ref(), &locked, mass, start, &mut random);
    // The space S = [X, Z, P] and its product A S, each in one buffer of 3 b columns,
    // and the residuals, the directions, the next X and the Gram-Schmidt scratch in
    // their own: a step allocates no block of n rows (on ws6 x 8, 327,696 rows, fresh
    // blocks each step were mapped and faulted anew: docs/spectrum.md).
    let mut space = Mat::<f64>::zeros(n, 3 * b);
    let mut products = Mat::<f64>::zeros(n, 3 * b);
    let (mut r, mut p, mut next) = (Mat::<f64>::zeros(n, b), Mat::<f64>::zeros(n, b), Mat::<f64>::zeros(n, b));
    let mut scratch = Mat::<f64>::zeros(n, b);
    space.subcols_mut(0, b).copy_from(&x);
    drop(x);
    // A X by the sparse product, cheaper than combining the products of S (a few
    // nonzeros a row of A against 3 b a row of S).
    a.apply(space.subcols(0, b), products.subcols_mut(0, b));
    let mut mu = rayleigh_ritz(space.subcols(0, b), products.subcols(0, b), &[b], next.as_mut())?.0;
    space.subcols_mut(0, b).copy_from(&next);
    a.apply(space.subcols(0, b), products.subcols_mut(0, b));
    let mut directions = false;
    let mut solves = 0;
    let mut worst = f64::INFINITY;
    for step in 0..=options.max_iterations {
        // R = A X - M X diag(mu), and each column's residual in the pencil W.
        let (x, ax) = (space.subcols(0, b), products.subcols(0, b));
        for j in 0..b {
            let (rj, xj, axj) = (r.col_as_slice_mut(j), x.col(j), ax.col(j));
            for (i, ri) in rj.iter_mut().enumerate() {
                *ri = axj[i] - mass[i] * xj[i] * mu[j];
            }
        }
        // (`A x - mu M x = W x - (mu + sigma) M x`.)
        let residual = |j: usize| {
            relative_residual(r.col_as_slice(j).iter().copied(), space.col_as_slice(j), mass, mu[j] + sigma, w_norm)
        };
        let residuals: Vec<f64> = (0..b).map(residual).collect();
        worst = residuals[..k].iter().copied().fold(0.0, f64::max);
        if worst <= options.tolerance {
            return finish(w, mass, x, k, constant.then_some(ones.as_ref()), w_norm, sigma, step, solves);
        }
        let converged = residuals[..k].iter().filter(|&&r| r <= options.tolerance).count();
        heed(monitor, &EigenProgress { method: EigenMethod::Lobpcg, step, solves, converged, wanted: k })?;
        if step == options.max_iterations {
            break;
        }
        // Soft locking: the search goes on along the columns not yet a tenth below the
        // tolerance (a locked column still turns a little in the Rayleigh-Ritz steps).
        let active: Vec<usize> = (0..b).filter(|&j| residuals[j] > 0.1 * options.tolerance).collect();
        let a_len = active.len();
        // The active columns of `m` into `target`.
        let gather = |m: &Mat<f64>, mut target: MatMut<'_, f64>| {
            for (c, &j) in active.iter().enumerate() {
                target.as_mut().col_mut(c).copy_from(m.col(j));
            }
        };
        // Z = T R (the active columns, gathered into `next`, free until the
        // Rayleigh-Ritz step), made M-orthonormal against X in its place in S.
        let rhs = if a_len == b {
            r.as_ref()
        } else {
            gather(&r, next.subcols_mut(0, a_len));
            next.subcols(0, a_len)
        };
        // Zeroed first: `Preconditioner::apply` promises only `z = T r` from zeros.
        space.subcols_mut(b, a_len).fill(0.0);
        pre.apply(rhs, space.subcols_mut(b, a_len));
        solves += a_len;
        // Columns `at..at + a_len` of S made M-orthonormal against those before them,
        // and their products with A.
        let mut extend = |space: &mut Mat<f64>, products: &mut Mat<f64>, at: usize| {
            let (done, rest) = space.as_mut().split_at_col_mut(at);
            let (block, work) = (rest.subcols_mut(0, a_len), scratch.subcols_mut(0, a_len));
            orthonormalise_in_place(done.as_ref(), &locked, mass, block, work, &mut random);
            a.apply(space.subcols(at, a_len), products.subcols_mut(at, a_len));
        };
        extend(&mut space, &mut products, b);
        let widths = if directions {
            // Q: the active directions, M-orthonormal against [X, Z].
            gather(&p, space.subcols_mut(b + a_len, a_len));
            extend(&mut space, &mut products, b + a_len);
            vec![b, a_len, a_len]
        } else {
            vec![b, a_len]
        };
        let m: usize = widths.iter().sum();
        let (next_mu, c) = rayleigh_ritz(space.subcols(0, m), products.subcols(0, m), &widths, next.as_mut())?;
        // P = [Z, Q] C: the part of the new X outside the old one.
        matmul(p.as_mut(), Accum::Replace, space.subcols(b, m - b), c.subrows(b, m - b), 1.0, get_global_parallelism());
        directions = true;
        space.subcols_mut(0, b).copy_from(&next);
        a.apply(space.subcols(0, b), products.subcols_mut(0, b));
        mu = next_mu;
    }
    Err(BlockTriError::LobpcgNotConverged {
        tolerance: options.tolerance,
        steps: options.max_iterations,
        residual: worst,
    })
}

/// `max_i W_ii / M_ii` of a block-tridiagonal `W`.
fn block_pencil_scale(w: &BlockTridiagonal, mass: &[f64]) -> f64 {
    let n = w.block_size();
    (0..w.num_blocks())
        .flat_map(|k| {
            let block = w.diagonal_block(k);
            (0..n).map(move |i| {
                let rows = block.row_idx_of_col_raw(i);
                let values = block.val_of_col(i);
                rows.iter().position(|&r| r == i).map_or(0.0, |p| values[p].abs()) / mass[k * n + i]
            })
        })
        .fold(0.0, f64::max)
}

/// `A = W - sigma M`, block by block.
fn shifted_blocks(w: &BlockTridiagonal, mass: &[f64], sigma: f64) -> Result<BlockTridiagonal, BlockTriError> {
    let n = w.block_size();
    let diagonal = (0..w.num_blocks())
        .map(|k| {
            let block = w.diagonal_block(k);
            let mut triplets = Vec::with_capacity(block.compute_nnz() + n);
            for j in 0..n {
                for (&i, &v) in block.row_idx_of_col_raw(j).iter().zip(block.val_of_col(j)) {
                    triplets.push(faer::sparse::Triplet::new(i, j, v));
                }
                triplets.push(faer::sparse::Triplet::new(j, j, -sigma * mass[k * n + j]));
            }
            SparseColMat::try_new_from_triplets(n, n, &triplets)
                .map_err(|e| BlockTriError::Kernel { step: "the shifted block", reason: format!("{e:?}") })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let off = (0..w.num_blocks().saturating_sub(1)).map(|k| w.off_diagonal(k).to_vec()).collect();
    BlockTridiagonal::new(diagonal, off)
}

/// The lowest Ritz pairs of `A` on the `M`-orthonormal span of `s`'s columns, from
/// their products `a_s` with `A`, as many as `out` has columns: the vectors `S C` in
/// `out`; the values, and `C` (`s`'s columns by `out`'s). `widths` are the blocks of
/// `S` (`[X, Z, P]`): the Gram matrix's off-diagonal blocks are taken from above the
/// diagonal, each computed once, the diagonal ones symmetrised.
fn rayleigh_ritz(
    s: MatRef<'_, f64>,
    a_s: MatRef<'_, f64>,
    widths: &[usize],
    out: MatMut<'_, f64>,
) -> Result<(Vec<f64>, Mat<f64>), BlockTriError> {
    let starts: Vec<usize> = widths.iter().scan(0, |at, w| Some(std::mem::replace(at, *at + w))).collect();
    let m: usize = widths.iter().sum();
    let b = out.ncols();
    // G = S^T A S by blocks, those on and above the diagonal (G is symmetric).
    let mut g = Mat::<f64>::zeros(m, m);
    for (bi, (&si, &wi)) in starts.iter().zip(widths).enumerate() {
        for (&sj, &wj) in starts.iter().zip(widths).skip(bi) {
            let target = g.as_mut().submatrix_mut(si, sj, wi, wj);
            let (left, right) = (s.subcols(si, wi), a_s.subcols(sj, wj));
            matmul(target, Accum::Replace, left.transpose(), right, 1.0, get_global_parallelism());
        }
    }
    let block_of = |i: usize| starts.partition_point(|&s| s <= i) - 1;
    let g = Mat::<f64>::from_fn(m, m, |i, j| match block_of(i).cmp(&block_of(j)) {
        std::cmp::Ordering::Less => g[(i, j)],
        std::cmp::Ordering::Greater => g[(j, i)],
        std::cmp::Ordering::Equal => 0.5 * (g[(i, j)] + g[(j, i)]),
    });
    let evd = g.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Kernel {
        step: "LOBPCG's Rayleigh-Ritz eigen decomposition",
        reason: format!("{e:?}"),
    })?;
    let mu: Vec<f64> = (0..b).map(|j| evd.S().column_vector()[j]).collect();
    let c = evd.U().subcols(0, b).to_owned();
    matmul(out, Accum::Replace, s, c.as_ref(), 1.0, get_global_parallelism());
    Ok((mu, c))
}

/// The wanted pairs and the locked constant where there is one: Rayleigh-Ritz with `W`
/// itself on their span (the values Rayleigh quotients, ascending), their residuals.
#[allow(clippy::too_many_arguments)]
fn finish(
    w: &BlockTridiagonal,
    mass: &[f64],
    x: MatRef<'_, f64>,
    k: usize,
    constant: Option<MatRef<'_, f64>>,
    w_norm: f64,
    shift: f64,
    steps: usize,
    solves: usize,
) -> Result<EigenPairs, BlockTriError> {
    let n = w.dim();
    let extra = usize::from(constant.is_some());
    let mut v = Mat::<f64>::zeros(n, k + extra);
    if let Some(c) = constant {
        v.subcols_mut(0, 1).copy_from(c);
    }
    v.subcols_mut(extra, k).copy_from(x.subcols(0, k));
    let mut wv = Mat::<f64>::zeros(n, k + extra);
    w.apply(v.as_ref(), wv.as_mut());
    let mut vectors = Mat::<f64>::zeros(n, k + extra);
    let (values, _) = rayleigh_ritz(v.as_ref(), wv.as_ref(), &[k + extra], vectors.as_mut())?;
    let (residuals, constant) = residuals_and_constant(&vectors, &values, mass, w_norm, |col| {
        let mut out = Mat::<f64>::zeros(n, 1);
        w.apply(MatRef::from_column_major_slice(col, n, 1), out.as_mut());
        out.col_as_slice(0).to_vec()
    });
    Ok(EigenPairs { values, vectors, residuals, constant, shift, method: EigenMethod::Lobpcg, restarts: steps, solves })
}

/// `|W|_1`, the largest column sum of `|W_ij|`, of a block-tridiagonal `W`.
fn one_norm_by_columns(w: &BlockTridiagonal) -> f64 {
    let (n, blocks) = (w.block_size(), w.num_blocks());
    (0..blocks)
        .flat_map(|k| {
            let block = w.diagonal_block(k);
            (0..n).map(move |j| {
                let left = if k > 0 { w.off_diagonal(k - 1)[j].abs() } else { 0.0 };
                let right = if k + 1 < blocks { w.off_diagonal(k)[j].abs() } else { 0.0 };
                block.val_of_col(j).iter().map(|v| v.abs()).sum::<f64>() + left + right
            })
        })
        .fold(0.0, f64::max)
}
