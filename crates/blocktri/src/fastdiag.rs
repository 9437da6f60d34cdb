//! The fast diagonalisation (Lynch, Rice and Thomas 1964) of a separable
//! block-tridiagonal matrix `H (x) A + P (x) B`.

use crate::matrix::to_faer_triplets;
use crate::solver::check_solve_shapes;
use crate::{BlockTriError, BlockTridiagonal, CholeskyFactor, CholeskySymbolic, Factorisation, Ordering, ShapeError};
use crate::{Preconditioner, SolveInfo, Solver};
use faer::sparse::{SparseColMat, SparseColMatRef};
use faer::{Mat, MatMut, MatRef, Side};
use rayon::prelude::*;

/// Exact solver for `H (x) A + P (x) B` (block `(k, l)` equal to `H_kl A + P_kl B`),
/// `H = diag(h) > 0`, `P` symmetric `K x K`, `A` sparse symmetric, `B = diag(b)`.
///
/// The generalised eigenproblem `P phi = mu H phi` (dense, `K x K`), normalised so that
/// `Phi^T H Phi = I` and `Phi^T P Phi = diag(mu)`, gives
/// `(H (x) A + P (x) B)^-1 = (Phi (x) I) (I (x) A + diag(mu) (x) B)^-1 (Phi^T (x) I)`:
/// K independent `n x n` systems `(A + mu_m B) y_m = c_m`, factorised and solved in
/// parallel. Built from a non-separable matrix by [`FastDiagonalisation::approximating`],
/// it is a preconditioner.
#[derive(Debug, Clone)]
pub struct FastDiagonalisation {
    block_size: usize,
    phi: Mat<f64>,
    mu: Vec<f64>,
    factors: Vec<CholeskyFactor>,
}

impl FastDiagonalisation {
    /// Sets up the solver for `H (x) A + P (x) B`.
    pub fn new(
        h: &[f64],
        p: MatRef<'_, f64>,
        a: SparseColMatRef<'_, usize, f64>,
        b: &[f64],
    ) -> Result<Self, BlockTriError> {
        let k = h.len();
        let n = a.nrows();
        if p.nrows() != k || p.ncols() != k || a.ncols() != n || b.len() != n {
            return Err(ShapeError::Separable {
                h: k,
                p_rows: p.nrows(),
                p_cols: p.ncols(),
                a_rows: a.nrows(),
                a_cols: a.ncols(),
                b: b.len(),
            }
            .into());
        }
        if let Some(i) = h.iter().position(|&x| !(x > 0.0 && x.is_finite())) {
            return Err(BlockTriError::SingularBlock { block: i, which: "H", pivot: h[i], scale: 1.0 });
        }
        // C = H^-1/2 P H^-1/2 = Q diag(mu) Q^T, Phi = H^-1/2 Q.
        let s: Vec<f64> = h.iter().map(|x| 1.0 / x.sqrt()).collect();
        let c = Mat::<f64>::from_fn(k, k, |i, j| 0.5 * (p[(i, j)] + p[(j, i)]) * s[i] * s[j]);
        let eig = c.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Kernel {
            step: "the eigen decomposition of the K x K problem",
            reason: format!("{e:?}"),
        })?;
        let mu: Vec<f64> = (0..k).map(|m| eig.S()[m]).collect();
        let phi = Mat::<f64>::from_fn(k, k, |i, m| s[i] * eig.U()[(i, m)]);
        // A + mu_m B: the pattern of A with its diagonal made explicit.
        let mut triplets: Vec<(usize, usize, f64)> = Vec::with_capacity(a.val().len() + n);
        for j in 0..n {
            for p in a.col_range(j) {
                triplets.push((a.row_idx()[p], j, a.val()[p]));
            }
            triplets.push((j, j, 0.0));
        }
        let shifted = |m: usize| -> Result<SparseColMat<usize, f64>, BlockTriError> {
            let mut t = triplets.clone();
            for (j, bj) in b.iter().enumerate() {
                t.push((j, j, mu[m] * bj));
            }
            SparseColMat::try_new_from_triplets(n, n, &to_faer_triplets(&t))
                .map_err(|e| BlockTriError::Kernel { step: "a shifted block", reason: format!("{e:?}") })
        };
        let first = shifted(0)?;
        let symbolic = CholeskySymbolic::analyse(first.symbolic(), &Ordering::NestedDissection, Factorisation::Auto)?;
        let factors = (0..k)
            .into_par_iter()
            .map(|m| {
                symbolic
                    .factorise(shifted(m)?.as_ref())
                    .map_err(|_| BlockTriError::NotPositiveDefinite { block: Some(m) })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { block_size: n, phi, mu, factors })
    }

    /// A separable approximation of `a`, exact where `a` is separable:
    /// `B = mean_k(-D^(k))`, `p_k` the least-squares fit `D^(k) ~ -p_k B`, `P` the path
    /// Laplacian with weights `p_k`, `S_k = L^(k) - P_kk B` (its diagonal kept at least
    /// the off-diagonal row mass), `h_k` proportional to `tr S_k` and `A = mean_k S_k / h_k`.
    /// Used as a preconditioner where the blocks vary slowly (time-averaged `W_s`, `D_A`).
    pub fn approximating(a: &BlockTridiagonal) -> Result<Self, BlockTriError> {
        let k_count = a.num_blocks();
        let n = a.block_size();
        let mut b = vec![0.0; n];
        for k in 0..k_count - 1 {
            for (bi, di) in b.iter_mut().zip(a.off_diagonal(k)) {
                *bi -= di / (k_count - 1) as f64;
            }
        }
        let bb: f64 = b.iter().map(|x| x * x).sum();
        let weights: Vec<f64> =
            (0..k_count - 1)
                .map(|k| {
                    if bb > 0.0 {
                        -a.off_diagonal(k).iter().zip(&b).map(|(d, b)| d * b).sum::<f64>() / bb
                    } else {
                        0.0
                    }
                })
                .collect();
        let mut p = Mat::<f64>::zeros(k_count, k_count);
        for (k, &w) in weights.iter().enumerate() {
            p[(k, k)] += w;
            p[(k + 1, k + 1)] += w;
            p[(k, k + 1)] -= w;
            p[(k + 1, k)] -= w;
        }
        // S_k = L^(k) - P_kk B, its diagonal kept at least the row's off-diagonal mass
        // (plus a 1e-10 relative margin) so that S_k stays positive semidefinite where
        // the fit is rough (diagonally dominant blocks, such as Laplacians).
        let s_blocks: Vec<Vec<(usize, usize, f64)>> = (0..k_count)
            .map(|k| {
                let block = a.diagonal_block(k);
                let mut diag = vec![0.0; n];
                let mut mass = vec![0.0; n];
                let mut t = Vec::with_capacity(block.val().len());
                for j in 0..n {
                    for q in block.col_range(j) {
                        let (i, v) = (block.row_idx()[q], block.val()[q]);
                        if i == j {
                            diag[j] += v;
                        } else {
                            mass[i] += v.abs();
                            t.push((i, j, v));
                        }
                    }
                }
                for j in 0..n {
                    let fitted = diag[j] - p[(k, k)] * b[j];
                    t.push((j, j, fitted.max(mass[j] + 1e-10 * diag[j].abs())));
                }
                t
            })
            .collect();
        // h_k from the trace of S_k, which is h_k tr(A) when separable.
        let mut h: Vec<f64> =
            s_blocks.iter().map(|t| t.iter().filter(|e| e.0 == e.1).map(|e| e.2).sum::<f64>()).collect();
        let mean_h = h.iter().sum::<f64>() / k_count as f64;
        if h.iter().all(|&x| x > 0.0) {
            h.iter_mut().for_each(|x| *x /= mean_h);
        } else {
            h.fill(1.0);
        }
        let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
        for (k, t) in s_blocks.iter().enumerate() {
            let scale = 1.0 / (h[k] * k_count as f64);
            triplets.extend(t.iter().map(|&(i, j, v)| (i, j, v * scale)));
        }
        let a_mean = SparseColMat::try_new_from_triplets(n, n, &to_faer_triplets(&triplets))
            .map_err(|e| BlockTriError::Kernel { step: "a shifted block", reason: format!("{e:?}") })?;
        Self::new(&h, p.as_ref(), a_mean.as_ref(), &b)
    }

    /// The eigenvalues `mu_m` of `P phi = mu H phi`, ascending.
    pub fn eigenvalues(&self) -> &[f64] {
        &self.mu
    }

    fn apply_inverse(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>) {
        let n = self.block_size;
        let k = self.mu.len();
        let cols = r.ncols();
        // Column c of r, frame-major, is the n x K matrix R_c (column k = frame k):
        // C_c = R_c Phi, then y_m = (A + mu_m B)^-1 c_m for all columns c at once,
        // in parallel over m, and X_c = Y_c Phi^T.
        let r = r.to_owned();
        let transformed: Vec<Mat<f64>> = (0..cols).map(|c| frames_of(&r, c, n, k) * &self.phi).collect();
        let ys: Vec<Mat<f64>> = (0..k)
            .into_par_iter()
            .map(|m| {
                let mut y = Mat::<f64>::from_fn(n, cols, |i, c| transformed[c][(i, m)]);
                self.factors[m].solve_in_place(y.as_mut());
                y
            })
            .collect();
        let phi_t = self.phi.transpose();
        for c in 0..cols {
            let y_c = Mat::<f64>::from_fn(n, k, |i, m| ys[m][(i, c)]);
            let x_c = &y_c * phi_t;
            for kk in 0..k {
                z.rb_mut().col_mut(c).subrows_mut(kk * n, n).copy_from(x_c.col(kk));
            }
        }
    }
}

/// Column `c` of a frame-major block vector as the `n x K` matrix of its frames.
fn frames_of(r: &Mat<f64>, c: usize, n: usize, k: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(r.col_as_slice(c), n, k)
}

use faer::reborrow::ReborrowMut;

impl Preconditioner for FastDiagonalisation {
    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
        self.apply_inverse(r, z);
    }

    fn name(&self) -> &'static str {
        "fast diagonalisation"
    }
}

impl Solver for FastDiagonalisation {
    fn dim(&self) -> usize {
        self.block_size * self.mu.len()
    }

    fn solve(&self, b: MatRef<'_, f64>, x: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        check_solve_shapes(self.dim(), b, &x)?;
        self.apply_inverse(b, x);
        Ok(SolveInfo { iterations: 0, relative_residual: None, direct_fallback: false })
    }
}

/// Builds `H (x) A + P (x) B` as a block-tridiagonal matrix (block by block): the matrix
/// the fast diagonalisation inverts exactly, for tests and for callers comparing it with
/// the matrix they solve.
pub fn separable_matrix(
    h: &[f64],
    p: MatRef<'_, f64>,
    a: SparseColMatRef<'_, usize, f64>,
    b: &[f64],
) -> Result<BlockTridiagonal, BlockTriError> {
    let k = h.len();
    let n = a.nrows();
    let diagonal = (0..k)
        .map(|kk| {
            let mut t = Vec::new();
            for j in 0..n {
                for q in a.col_range(j) {
                    t.push((a.row_idx()[q], j, h[kk] * a.val()[q]));
                }
                t.push((j, j, p[(kk, kk)] * b[j]));
            }
            SparseColMat::try_new_from_triplets(n, n, &to_faer_triplets(&t))
                .map_err(|e| BlockTriError::Kernel { step: "a shifted block", reason: format!("{e:?}") })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let off = (0..k.saturating_sub(1)).map(|kk| b.iter().map(|bj| p[(kk, kk + 1)] * bj).collect()).collect();
    BlockTridiagonal::new(diagonal, off)
}
