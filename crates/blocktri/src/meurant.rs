//! Meurant's block LDL^T factorisations and inverse blocks (paper Def. 4.2, Prop. 4.3
//! and 4.4; Meurant 1992), with dense blocks.

use crate::{BlockTriError, BlockTridiagonal, ShapeError};
use faer::linalg::solvers::{DenseSolveCore, Llt, Solve};
use faer::{Mat, MatMut, MatRef, Side};

/// Both block LDL^T factorisations of a symmetric positive definite block-tridiagonal
/// matrix `A` (blocks `L^(k)`, `D^(k)`, 0-based here), with dense `n x n` pivot blocks:
///
/// ```text
/// Lambda^(0) = L^(0),      Lambda^(k) = L^(k) - D^(k-1) (Lambda^(k-1))^-1 D^(k-1)
/// Sigma^(K-1) = L^(K-1),   Sigma^(k)  = L^(k) - D^(k) (Sigma^(k+1))^-1 D^(k)
/// A = (Lambda + A_o) Lambda^-1 (Lambda + A_o^T) = (Sigma + A_o^T) Sigma^-1 (Sigma + A_o)   (Eq. 13)
/// ```
///
/// with `A_o` the block lower part of `A`. Any block of `A^-1` is then `U_i V_j`
/// (`j >= i`, Eq. 14-16) without forming the inverse.
///
/// Cost: `O(K n^3)` time (two dense inverses and Cholesky factorisations per block) and
/// `O(K n^2)` memory. It pays off where single blocks of the inverse are wanted, or for
/// small `n`; beyond a few hundred unknowns per block a sparse Cholesky of the whole
/// matrix is faster for solves (docs/solvers.md gives the measured crossover).
///
/// ```
/// use faer::{mat, Mat};
/// use spacetime_blocktri::{BlockTridiagonal, Meurant};
/// // A 2 x 2 block matrix with 1 x 1 blocks: [[2, -1], [-1, 2]], inverse [[2, 1], [1, 2]] / 3.
/// let one = |v: f64| faer::sparse::SparseColMat::try_new_from_triplets(1, 1, &[faer::sparse::Triplet::new(0, 0, v)]).unwrap();
/// let a = BlockTridiagonal::new(vec![one(2.0), one(2.0)], vec![vec![-1.0]]).unwrap();
/// let m = Meurant::new(&a).unwrap();
/// assert!((m.inverse_block(0, 1).unwrap()[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
/// ```
#[derive(Debug)]
pub struct Meurant {
    n: usize,
    off_diagonal: Vec<Vec<f64>>,
    lambda: Vec<Mat<f64>>,
    sigma: Vec<Mat<f64>>,
    lambda_llt: Vec<Llt<f64>>,
    sigma_llt: Vec<Llt<f64>>,
}

impl Meurant {
    /// Runs both recursions. A pivot block that is singular or not numerically
    /// positive definite is an error naming it.
    pub fn new(a: &BlockTridiagonal) -> Result<Self, BlockTriError> {
        let k_count = a.num_blocks();
        let n = a.block_size();
        let off: Vec<Vec<f64>> = (0..k_count - 1).map(|k| a.off_diagonal(k).to_vec()).collect();
        let mut lambda = Vec::with_capacity(k_count);
        let mut lambda_llt: Vec<Llt<f64>> = Vec::with_capacity(k_count);
        for k in 0..k_count {
            let mut block = a.dense_diagonal_block(k);
            if k > 0 {
                subtract_schur(&mut block, &lambda_llt[k - 1], &off[k - 1]);
            }
            lambda_llt.push(factor(&block, k, "Lambda")?);
            lambda.push(block);
        }
        let mut sigma: Vec<Mat<f64>> = Vec::with_capacity(k_count);
        let mut sigma_llt: Vec<Llt<f64>> = Vec::with_capacity(k_count);
        for k in (0..k_count).rev() {
            let mut block = a.dense_diagonal_block(k);
            // Sigma_{k+1} is the last factor pushed (none for the last block).
            if let Some(next) = sigma_llt.last() {
                subtract_schur(&mut block, next, &off[k]);
            }
            sigma_llt.push(factor(&block, k, "Sigma")?);
            sigma.push(block);
        }
        sigma.reverse();
        sigma_llt.reverse();
        Ok(Self { n, off_diagonal: off, lambda, sigma, lambda_llt, sigma_llt })
    }

    /// Number of blocks, K.
    pub fn num_blocks(&self) -> usize {
        self.lambda.len()
    }

    /// Forward pivot block `Lambda^(k)` (0-based).
    pub fn lambda(&self, k: usize) -> MatRef<'_, f64> {
        self.lambda[k].as_ref()
    }

    /// Backward pivot block `Sigma^(k)` (0-based).
    pub fn sigma(&self, k: usize) -> MatRef<'_, f64> {
        self.sigma[k].as_ref()
    }

    /// `U_i` of Eq. (14, 15), 0-based: `U_0 = I`, `U_i = -(D^(i-1))^-1 Lambda^(i-1) U_(i-1)`.
    pub fn u(&self, i: usize) -> Result<Mat<f64>, BlockTriError> {
        let mut u = Mat::<f64>::identity(self.n, self.n);
        for k in 0..i {
            let d = &self.off_diagonal[k];
            if let Some(z) = d.iter().position(|&x| x == 0.0) {
                return Err(BlockTriError::SingularOffDiagonal { block: k, index: z });
            }
            let mut next = &self.lambda[k] * &u;
            for r in 0..self.n {
                let s = -1.0 / d[r];
                for c in 0..self.n {
                    next[(r, c)] *= s;
                }
            }
            u = next;
        }
        Ok(u)
    }

    /// `V_j` of Eq. (14, 16), 0-based: `V_0 = (Sigma^(0))^-1`,
    /// `V_j = -V_(j-1) D^(j-1) (Sigma^(j))^-1`.
    pub fn v(&self, j: usize) -> Mat<f64> {
        let mut v = self.sigma_llt[0].inverse();
        for k in 1..=j {
            let d = &self.off_diagonal[k - 1];
            for c in 0..self.n {
                for r in 0..self.n {
                    v[(r, c)] *= -d[c];
                }
            }
            // v <- v Sigma^-1, i.e. Sigma^-1 v^T transposed (Sigma symmetric).
            let mut vt = v.transpose().to_owned();
            self.sigma_llt[k].solve_in_place(vt.as_mut());
            v = vt.transpose().to_owned();
        }
        v
    }

    /// Block `(i, j)` of `A^-1` (0-based) as `U_i V_j` for `j >= i` and `(U_j V_i)^T`
    /// otherwise (Prop. 4.4), in `O((i + j) n^3)`.
    pub fn inverse_block(&self, i: usize, j: usize) -> Result<Mat<f64>, BlockTriError> {
        let k = self.num_blocks();
        if i >= k || j >= k {
            return Err(ShapeError::NoSuchBlock { row: i, col: j, blocks: k }.into());
        }
        let (lo, hi) = (i.min(j), i.max(j));
        let block = &self.u(lo)? * &self.v(hi);
        if let Some((r, c)) = first_non_finite(block.as_ref()) {
            return Err(BlockTriError::NonFinite { row: lo * self.n + r, col: hi * self.n + c, value: block[(r, c)] });
        }
        Ok(if i <= j { block } else { block.transpose().to_owned() })
    }

    /// Solves `A X = B` in place for many right-hand sides by block forward and back
    /// substitution on the first factorisation of Eq. (13):
    /// `Lambda^(k) u_k = b_k - D^(k-1) u_(k-1)`, then
    /// `x_(K-1) = u_(K-1)`, `x_k = u_k - (Lambda^(k))^-1 D^(k) x_(k+1)`.
    pub fn solve_in_place(&self, mut b: MatMut<'_, f64>) {
        let n = self.n;
        let k_count = self.num_blocks();
        assert_eq!(b.nrows(), n * k_count);
        let cols = b.ncols();
        for k in 0..k_count {
            if k > 0 {
                let d = &self.off_diagonal[k - 1];
                for c in 0..cols {
                    for i in 0..n {
                        let prev = b[((k - 1) * n + i, c)];
                        b[(k * n + i, c)] -= d[i] * prev;
                    }
                }
            }
            self.lambda_llt[k].solve_in_place(b.rb_mut().subrows_mut(k * n, n));
        }
        for k in (0..k_count - 1).rev() {
            let d = &self.off_diagonal[k];
            let mut t = Mat::<f64>::zeros(n, cols);
            for c in 0..cols {
                for i in 0..n {
                    t[(i, c)] = d[i] * b[((k + 1) * n + i, c)];
                }
            }
            self.lambda_llt[k].solve_in_place(t.as_mut());
            for c in 0..cols {
                for i in 0..n {
                    b[(k * n + i, c)] -= t[(i, c)];
                }
            }
        }
    }
}

use faer::reborrow::ReborrowMut;

/// `block -= D P^-1 D` with `D = diag(d)` and `P` given by its Cholesky factor.
fn subtract_schur(block: &mut Mat<f64>, pivot: &Llt<f64>, d: &[f64]) {
    let inv = pivot.inverse();
    let n = d.len();
    for c in 0..n {
        for r in 0..n {
            block[(r, c)] -= d[r] * inv[(r, c)] * d[c];
        }
    }
    // Keep the pivot exactly symmetric.
    for c in 0..n {
        for r in c + 1..n {
            let m = 0.5 * (block[(r, c)] + block[(c, r)]);
            block[(r, c)] = m;
            block[(c, r)] = m;
        }
    }
}

/// Relative pivot threshold below which a block counts as numerically singular.
fn pivot_threshold(n: usize) -> f64 {
    64.0 * n as f64 * f64::EPSILON
}

/// Dense Cholesky of a pivot block, refusing singular or indefinite ones.
fn factor(block: &Mat<f64>, k: usize, which: &'static str) -> Result<Llt<f64>, BlockTriError> {
    let n = block.nrows();
    let scale = (0..n).map(|i| block[(i, i)].abs()).fold(0.0, f64::max);
    if let Some((r, c)) = first_non_finite(block.as_ref()) {
        return Err(BlockTriError::NonFinite { row: k * n + r, col: k * n + c, value: block[(r, c)] });
    }
    let llt =
        block.llt(Side::Lower).map_err(|_| BlockTriError::SingularBlock { block: k, which, pivot: f64::NAN, scale })?;
    let l = llt.L();
    let (mut pivot, _) =
        (0..n).map(|i| (l[(i, i)] * l[(i, i)], i)).fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
    if n == 0 {
        pivot = 0.0;
    }
    if !(pivot > pivot_threshold(n) * scale) {
        return Err(BlockTriError::SingularBlock { block: k, which, pivot, scale });
    }
    Ok(llt)
}

fn first_non_finite(m: MatRef<'_, f64>) -> Option<(usize, usize)> {
    (0..m.ncols()).find_map(|c| (0..m.nrows()).find(|&r| !m[(r, c)].is_finite()).map(|r| (r, c)))
}
