//! The lowest eigenpairs of a symmetric pencil `W phi = lambda M phi`, `W` symmetric
//! positive semidefinite and `M` diagonal positive: shift-invert Lanczos with thick
//! restarts and full reorthogonalisation in the `M`-inner product.
//!
//! With a shift `sigma` below the lowest eigenvalue, `A = W - sigma M` is positive
//! definite and is factorised once (sparse Cholesky, nested dissection). The operator
//! `T = A^-1 M` is self-adjoint in `<x, y>_M = x^T M y` and has the eigenvalues
//! `theta = 1 / (lambda - sigma)`, the lowest `lambda` becoming the largest, best
//! separated `theta`. Lanczos builds an `M`-orthonormal basis `V` of a Krylov space of
//! `T`, each new vector orthogonalised against all the others twice (classical
//! Gram-Schmidt, repeated), so that the projected matrix `H = V^T M T V` is accurate;
//! its eigenpairs `(theta, y)` give Ritz vectors `V y` whose residual in `T` is
//! `|beta y_m|`, and the eigenvalues are their Rayleigh quotients `phi^T W phi` in the
//! pencil itself (accurate to the square of the residual; `sigma + 1/theta` would keep
//! only round-off of the largest `theta`, the null vector's `1 / -sigma`). When the basis is full, the best Ritz vectors are kept
//! (a thick restart, Wu and Simon 2000: `H` becomes the diagonal of their `theta`
//! bordered by `beta y_m`) and the space grows again from the last residual. Every
//! operator application is two triangular solves with the one factor.
//!
//! ```
//! use faer::sparse::{SparseColMat, Triplet};
//! use spacetime_blocktri::{lowest_eigenpairs, EigenOptions};
//! // The path graph of 6 vertices: eigenvalues 2 - 2 cos(pi j / 6).
//! let mut t = Vec::new();
//! for i in 0..5 {
//!     t.extend([Triplet::new(i, i, 1.0), Triplet::new(i + 1, i + 1, 1.0)]);
//!     t.extend([Triplet::new(i, i + 1, -1.0), Triplet::new(i + 1, i, -1.0)]);
//! }
//! let w = SparseColMat::try_new_from_triplets(6, 6, &t).unwrap();
//! let pairs = lowest_eigenpairs(w.as_ref(), &[1.0; 6], &EigenOptions { count: 3, ..Default::default() }).unwrap();
//! for (j, value) in pairs.values.iter().enumerate() {
//!     let exact = 2.0 - 2.0 * (std::f64::consts::PI * j as f64 / 6.0).cos();
//!     assert!((value - exact).abs() < 1e-12);
//! }
//! assert_eq!(pairs.constant, Some(0));
//! ```

use crate::{BlockTriError, DirectSolver, Factorisation, Ordering, Solver};
use faer::sparse::{SparseColMat, SparseColMatRef, Triplet};
use faer::{Mat, Side};
use rayon::prelude::*;

/// What [`lowest_eigenpairs`] computes, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct EigenOptions {
    /// How many of the lowest eigenpairs.
    pub count: usize,
    /// The shift `sigma`, below the lowest eigenvalue; default `-1e-8` times the scale
    /// `max_i W_ii / M_ii` (a positive semidefinite `W` has 0 as its lowest).
    pub shift: Option<f64>,
    /// A Ritz pair is accepted when its residual in `T` is at most `tolerance * theta`.
    pub tolerance: f64,
    /// The Krylov basis size before a restart; default `max(2 count + 20, count + 32)`.
    pub krylov_dimension: Option<usize>,
    /// Thick restarts before giving up.
    pub max_restarts: usize,
}

impl Default for EigenOptions {
    fn default() -> Self {
        Self { count: 6, shift: None, tolerance: 1e-14, krylov_dimension: None, max_restarts: 200 }
    }
}

/// The eigenpairs found, ascending.
#[derive(Debug, Clone)]
pub struct EigenPairs {
    /// `lambda_1 <= lambda_2 <= ...`.
    pub values: Vec<f64>,
    /// `M`-orthonormal eigenvectors, one column each.
    pub vectors: Mat<f64>,
    /// Per pair, `|W phi - lambda M phi| / (|W|_1 |phi| + |lambda| |M phi|)` (Euclidean).
    pub residuals: Vec<f64>,
    /// The index of a pair whose vector is constant (eigenvalue 0 of a Laplacian), if any.
    pub constant: Option<usize>,
    /// The shift used.
    pub shift: f64,
    /// Thick restarts performed.
    pub restarts: usize,
    /// Applications of `T` (each two triangular solves).
    pub solves: usize,
}

fn dot_m(m: &[f64], a: &[f64], b: &[f64]) -> f64 {
    a.par_chunks(4096)
        .zip(b.par_chunks(4096))
        .zip(m.par_chunks(4096))
        .map(|((a, b), m)| a.iter().zip(b).zip(m).map(|((x, y), w)| x * w * y).sum::<f64>())
        .collect::<Vec<f64>>()
        .iter()
        .sum()
}

/// Classical Gram-Schmidt of `x` against every vector of `basis` in the `M`-inner
/// product: the coefficients `c_i = <v_i, x>_M`, and `x <- x - sum_i c_i v_i`. Both
/// sweeps go chunk by chunk of the rows, so each chunk of `x` is read once per sweep
/// while the basis streams past (about 2.5 times less memory traffic than a dot and an
/// axpy per vector); the chunks' partial sums are added in order, so the result does
/// not depend on the thread count.
fn project_out(basis: &[Vec<f64>], mass: &[f64], x: &mut [f64]) -> Vec<f64> {
    const CHUNK: usize = 2048;
    let nb = basis.len();
    let partial: Vec<Vec<f64>> = x
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(ci, xc)| {
            let start = ci * CHUNK;
            let mc = &mass[start..start + xc.len()];
            let mx: Vec<f64> = xc.iter().zip(mc).map(|(a, m)| a * m).collect();
            basis.iter().map(|v| v[start..start + xc.len()].iter().zip(&mx).map(|(a, b)| a * b).sum()).collect()
        })
        .collect();
    let coefficients: Vec<f64> = (0..nb).map(|i| partial.iter().map(|p| p[i]).sum()).collect();
    x.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, xc)| {
        let (start, len) = (ci * CHUNK, xc.len());
        for (v, c) in basis.iter().zip(&coefficients) {
            for (xi, vi) in xc.iter_mut().zip(&v[start..start + len]) {
                *xi -= c * vi;
            }
        }
    });
    coefficients
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_iter_mut().zip(x.par_iter()).for_each(|(yi, xi)| *yi += alpha * xi);
}

/// The lowest `options.count` eigenpairs of `W phi = lambda M phi`: `w` symmetric (both
/// triangles stored), `mass` the positive diagonal of `M`. See the module docs for the
/// method; the start vector is a fixed pseudo-random one, so results repeat bit for bit.
pub fn lowest_eigenpairs(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    options: &EigenOptions,
) -> Result<EigenPairs, BlockTriError> {
    let n = w.nrows();
    let k = options.count;
    if w.ncols() != n || mass.len() != n {
        return Err(BlockTriError::Dimension(format!("a {n} x {} matrix with {} masses", w.ncols(), mass.len())));
    }
    if k == 0 || k >= n {
        return Err(BlockTriError::Dimension(format!("{k} eigenpairs of a {n} x {n} pencil (1 to {})", n - 1)));
    }
    if let Some(i) = mass.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(BlockTriError::NonFinite { row: i, col: i, value: mass[i] });
    }
    let (col_ptr, row_idx, val) = (w.col_ptr(), w.row_idx(), w.val());
    let diag = |j: usize| (col_ptr[j]..col_ptr[j + 1]).find(|&p| row_idx[p] == j).map_or(0.0, |p| val[p]);
    let scale = (0..n).map(|j| diag(j).abs() / mass[j]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    let sigma = options.shift.unwrap_or(-1e-8 * scale);
    let mut t = Vec::with_capacity(val.len() + n);
    for j in 0..n {
        for p in col_ptr[j]..col_ptr[j + 1] {
            t.push(Triplet::new(row_idx[p], j, val[p]));
        }
        t.push(Triplet::new(j, j, -sigma * mass[j]));
    }
    let a = SparseColMat::try_new_from_triplets(n, n, &t)
        .map_err(|e| BlockTriError::Dimension(format!("shifted matrix: {e:?}")))?;
    let factor = DirectSolver::new(&a, &Ordering::NestedDissection, Factorisation::Supernodal)?;
    let mut solves = 0;
    let mut apply = |x: &[f64]| -> Result<Vec<f64>, BlockTriError> {
        let b = Mat::<f64>::from_fn(n, 1, |i, _| mass[i] * x[i]);
        let (y, _) = factor.solve_new(b.as_ref())?;
        solves += 1;
        Ok((0..n).map(|i| y[(i, 0)]).collect())
    };
    // W 1 = 0 (a Laplacian): the constant vector is the eigenvector of 0, known
    // exactly. It is locked (every Krylov vector kept M-orthogonal to it) so that its
    // theta = 1 / -sigma, by far the largest, does not set the round-off of the others.
    let ones = vec![1.0; n];
    let w_norm = one_norm(w);
    let null_constant = product(w, &ones).iter().all(|x| x.abs() <= 1e-12 * w_norm);
    let locked: Vec<Vec<f64>> = if null_constant {
        let c = 1.0 / mass.iter().sum::<f64>().sqrt();
        vec![vec![c; n]]
    } else {
        Vec::new()
    };
    let k = k - locked.len();
    if k == 0 {
        return polish(w, mass, &factor, locked, options.count, sigma, 0, 0);
    }
    let lock = |x: &mut Vec<f64>| {
        project_out(&locked, mass, x);
    };
    let m = options.krylov_dimension.unwrap_or((2 * k + 20).max(k + 32)).max(k + 2).min(n - locked.len());
    let keep = ((k + m) / 2).min(m - 1);
    // A fixed pseudo-random start (xorshift), M-normalised.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut random = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    let mut v0: Vec<f64> = (0..n).map(|_| random()).collect();
    lock(&mut v0);
    let norm0 = dot_m(mass, &v0, &v0).sqrt();
    v0.iter_mut().for_each(|x| *x /= norm0);
    basis.push(v0);
    let mut h = vec![vec![0.0; m]; m];
    let mut start = 0;
    for restart in 0..=options.max_restarts {
        let mut beta = 0.0;
        let mut residual = Vec::new();
        for j in start..m {
            let mut x = apply(&basis[j])?;
            for pass in 0..2 {
                lock(&mut x);
                // Classical Gram-Schmidt against every basis vector, twice.
                let coefficients = project_out(&basis, mass, &mut x);
                for (i, c) in coefficients.iter().enumerate() {
                    if i < m {
                        h[i][j] = if pass == 0 { *c } else { h[i][j] + c };
                    }
                }
            }
            let b = dot_m(mass, &x, &x).sqrt();
            if j + 1 < m {
                if !(b > 1e-14 * h[j][j].abs().max(f64::MIN_POSITIVE)) {
                    // An invariant subspace: continue from a fresh direction.
                    let mut r: Vec<f64> = (0..n).map(|_| random()).collect();
                    for _ in 0..2 {
                        lock(&mut r);
                        project_out(&basis, mass, &mut r);
                    }
                    let nr = dot_m(mass, &r, &r).sqrt();
                    r.iter_mut().for_each(|x| *x /= nr);
                    basis.push(r);
                    h[j + 1][j] = 0.0;
                } else {
                    x.iter_mut().for_each(|v| *v /= b);
                    basis.push(x);
                    h[j + 1][j] = b;
                }
            } else {
                beta = b;
                residual = x;
            }
        }
        // Rayleigh-Ritz on the symmetrised projection.
        let hs = Mat::<f64>::from_fn(m, m, |i, j| 0.5 * (h[i][j] + h[j][i]));
        let evd = hs.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Dimension(format!("{e:?}")))?;
        let (theta, y) = (evd.S().column_vector(), evd.U());
        // Largest theta first: the lowest lambda.
        let order: Vec<usize> = (0..m).rev().collect();
        // The residuals in T cannot go below round-off of its norm, theta_max (the
        // null vector's theta is 1 / -sigma): accepted there too, the eigenvalues
        // then refined by Rayleigh quotients in the pencil itself.
        let floor = 4.0 * f64::EPSILON * (0..m).map(|c| theta[c].abs()).fold(0.0, f64::max);
        let accepted = |c: usize| (beta * y[(m - 1, c)]).abs() <= (options.tolerance * theta[c].abs()).max(floor);
        let converged = order[..k].iter().all(|&c| accepted(c));
        if converged || restart == options.max_restarts {
            if !converged {
                let worst =
                    order[..k].iter().map(|&c| (beta * y[(m - 1, c)]).abs() / theta[c].abs()).fold(0.0, f64::max);
                return Err(BlockTriError::EigenNotConverged {
                    tolerance: options.tolerance,
                    restarts: restart,
                    residual: worst,
                });
            }
            // Polished on a wider span than asked for, so that the highest wanted pair
            // gains from the step too (its contamination shrinks by theta_(k+p+1) / theta_k).
            let wider = (k + (m - k).min(k).min(16)).min(m);
            let mut ritz = locked;
            ritz.extend(ritz_vectors(&basis, &order[..wider], y, mass));
            let polished = ritz.len();
            return polish(w, mass, &factor, ritz, options.count, sigma, restart, solves + 2 * polished);
        }
        // Thick restart: the best `keep` Ritz vectors, then the residual direction.
        let kept = ritz_vectors(&basis, &order[..keep], y, mass);
        h = vec![vec![0.0; m]; m];
        for (i, &c) in order[..keep].iter().enumerate() {
            h[i][i] = theta[c];
            h[keep][i] = beta * y[(m - 1, c)];
            h[i][keep] = h[keep][i];
        }
        basis = kept;
        residual.iter_mut().for_each(|x| *x /= beta);
        basis.push(residual);
        start = keep;
    }
    unreachable!("the loop returns at its last restart")
}

/// `|W|_1`, the largest column sum of `|W_ij|`: the scale of the residuals.
fn one_norm(w: SparseColMatRef<'_, usize, f64>) -> f64 {
    let (col_ptr, val) = (w.col_ptr(), w.val());
    (0..w.ncols()).map(|j| val[col_ptr[j]..col_ptr[j + 1]].iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// `W v` for a symmetric `W` stored by columns: `(W v)_i = sum over column i of W_ji v_j`.
fn product(w: SparseColMatRef<'_, usize, f64>, v: &[f64]) -> Vec<f64> {
    let (col_ptr, row_idx, val) = (w.col_ptr(), w.row_idx(), w.val());
    (0..w.nrows()).into_par_iter().map(|i| (col_ptr[i]..col_ptr[i + 1]).map(|p| val[p] * v[row_idx[p]]).sum()).collect()
}

/// The Ritz vectors `V y_c` of the columns `picked`, M-normalised.
fn ritz_vectors(basis: &[Vec<f64>], picked: &[usize], y: faer::MatRef<'_, f64>, mass: &[f64]) -> Vec<Vec<f64>> {
    let n = basis[0].len();
    let m = y.nrows();
    picked
        .par_iter()
        .map(|&c| {
            let mut v = vec![0.0; n];
            for (i, b) in basis.iter().take(m).enumerate() {
                axpy(y[(i, c)], b, &mut v);
            }
            let norm = dot_m(mass, &v, &v).sqrt();
            v.iter_mut().for_each(|x| *x /= norm);
            v
        })
        .collect()
}

/// Two steps of subspace iteration on the Ritz vectors `x` (`X <- T X`, M-orthonormalised,
/// then Rayleigh-Ritz with `W` on their span): each removes from every pair the
/// components of the unwanted eigenvectors by `theta_next / theta_i`, and the Lanczos
/// vectors' round-off relative to the largest `theta`. Then the pairs, ascending, with
/// their residuals and the constant one flagged.
#[allow(clippy::too_many_arguments)]
fn polish(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    factor: &DirectSolver,
    mut x: Vec<Vec<f64>>,
    count: usize,
    sigma: f64,
    restarts: usize,
    solves: usize,
) -> Result<EigenPairs, BlockTriError> {
    let n = w.nrows();
    let k = x.len();
    let mut values = vec![0.0; k];
    for _ in 0..2 {
        let b = Mat::<f64>::from_fn(n, k, |i, j| mass[i] * x[j][i]);
        let (t, _) = factor.solve_new(b.as_ref())?;
        let mut y: Vec<Vec<f64>> = (0..k).map(|j| (0..n).map(|i| t[(i, j)]).collect()).collect();
        for j in 0..k {
            for _ in 0..2 {
                for i in 0..j {
                    let c = dot_m(mass, &y[i], &y[j]);
                    let (head, tail) = y.split_at_mut(j);
                    axpy(-c, &head[i], &mut tail[0]);
                }
            }
            let norm = dot_m(mass, &y[j], &y[j]).sqrt();
            y[j].iter_mut().for_each(|v| *v /= norm);
        }
        let wy: Vec<Vec<f64>> = y.par_iter().map(|v| product(w, v)).collect();
        let g = Mat::<f64>::from_fn(k, k, |i, j| {
            0.5 * (y[i].iter().zip(&wy[j]).map(|(a, b)| a * b).sum::<f64>()
                + y[j].iter().zip(&wy[i]).map(|(a, b)| a * b).sum::<f64>())
        });
        let evd = g.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Dimension(format!("{e:?}")))?;
        let (s, u) = (evd.S().column_vector(), evd.U());
        x = (0..k)
            .into_par_iter()
            .map(|c| {
                let mut v = vec![0.0; n];
                for (i, yi) in y.iter().enumerate() {
                    axpy(u[(i, c)], yi, &mut v);
                }
                v
            })
            .collect();
        values = (0..k).map(|c| s[c]).collect();
    }
    // The lowest `count` (Rayleigh-Ritz gives them ascending).
    x.truncate(count);
    values.truncate(count);
    let w_norm = one_norm(w);
    let residuals: Vec<f64> = x
        .par_iter()
        .zip(values.par_iter())
        .map(|(v, lambda)| {
            let wv = product(w, v);
            let (mut r2, mut x2, mut b2) = (0.0, 0.0, 0.0);
            for i in 0..n {
                let mv = mass[i] * v[i];
                r2 += (wv[i] - lambda * mv).powi(2);
                x2 += v[i] * v[i];
                b2 += mv * mv;
            }
            r2.sqrt() / (w_norm * x2.sqrt() + lambda.abs() * b2.sqrt()).max(f64::MIN_POSITIVE)
        })
        .collect();
    let total_mass: f64 = mass.iter().sum();
    let constant = x.iter().position(|v| {
        let along: f64 = v.iter().zip(mass).map(|(a, m)| a * m).sum();
        (along.abs() / total_mass.sqrt() - 1.0).abs() < 1e-8
    });
    let vectors = Mat::<f64>::from_fn(n, count, |i, j| x[j][i]);
    Ok(EigenPairs { values, vectors, residuals, constant, shift: sigma, restarts, solves })
}
