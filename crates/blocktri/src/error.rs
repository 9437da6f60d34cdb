use thiserror::Error;

/// Why a block-tridiagonal computation could not be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BlockTriError {
    /// The blocks do not fit together (sizes, counts, right-hand side shapes).
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A nonzero lies outside the block-tridiagonal structure, or an off-diagonal
    /// block is not diagonal.
    #[error("entry ({row}, {col}) breaks the block-tridiagonal structure with blocks of size {block_size}: {reason}")]
    Structure {
        /// Row of the offending entry.
        row: usize,
        /// Column of the offending entry.
        col: usize,
        /// The block size that was assumed.
        block_size: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The matrix is not symmetric.
    #[error("the matrix is not symmetric: entry ({row}, {col}) is {value:e} but ({col}, {row}) is {transposed:e}")]
    NotSymmetric {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// Its value.
        value: f64,
        /// The value of the transposed entry.
        transposed: f64,
    },
    /// A value is NaN or infinite.
    #[error("entry ({row}, {col}) is not finite ({value})")]
    NonFinite {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// Its value.
        value: f64,
    },
    /// A pivot block (Meurant's `Lambda^(k)` or `Sigma^(k)`, or a diagonal block of a
    /// preconditioner) is singular or not numerically positive definite.
    #[error("the matrix is singular: pivot block {block} ({which}) is not numerically positive definite (pivot {pivot:e} against a scale of {scale:e})")]
    SingularBlock {
        /// 0-based index of the block.
        block: usize,
        /// Which recursion or factorisation it came from.
        which: &'static str,
        /// The offending pivot (square of the Cholesky diagonal), when known.
        pivot: f64,
        /// The scale it was compared with.
        scale: f64,
    },
    /// A sparse Cholesky factorisation met a non-positive pivot.
    #[error("the matrix is singular or not positive definite: sparse Cholesky failed{}", block.map(|b| format!(" on diagonal block {b}")).unwrap_or_default())]
    NotPositiveDefinite {
        /// The diagonal block, where the factorisation was of one block.
        block: Option<usize>,
    },
    /// An off-diagonal block has a zero on its diagonal, where Meurant's inverse
    /// formulas (Eq. 15, 16) divide by it.
    #[error("off-diagonal block {block} has a zero at position {index}: Meurant's U/V formulas need non-singular off-diagonal blocks")]
    SingularOffDiagonal {
        /// 0-based index of the off-diagonal block (between blocks `block` and `block + 1`).
        block: usize,
        /// The zero's position on its diagonal.
        index: usize,
    },
    /// An iterative solve stopped before reaching the tolerance.
    #[error("conjugate gradients with the {preconditioner} preconditioner did not reach the relative residual {tolerance:e} in {iterations} iterations (reached {residual:e})")]
    NotConverged {
        /// The preconditioner's name.
        preconditioner: &'static str,
        /// Iterations performed.
        iterations: usize,
        /// The worst relative residual over the right-hand sides.
        residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// Conjugate gradients cannot go on: the preconditioner gave a non-finite or
    /// non-positive `r^T M^-1 r`, or the matrix a non-positive `p^T A p` (neither is
    /// symmetric positive definite on this right-hand side). `x` holds the last finite
    /// iterate.
    #[error("conjugate gradients broke down at iteration {iteration} with the {preconditioner} preconditioner: {cause} (reached the relative residual {residual:e}, asked for {tolerance:e})")]
    Breakdown {
        /// The preconditioner's name.
        preconditioner: &'static str,
        /// The iteration at which it happened.
        iteration: usize,
        /// What broke down.
        cause: BreakdownCause,
        /// The worst relative residual reached (of the last finite iterate).
        residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// The eigensolver stopped before every wanted pair converged.
    #[error("the eigensolver did not reach the relative residual {tolerance:e} in {restarts} restarts (reached {residual:e}); ask for fewer pairs or a larger Krylov basis")]
    EigenNotConverged {
        /// Thick restarts performed.
        restarts: usize,
        /// The worst residual in `T`, relative to its `theta`.
        residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// The fill-reducing ordering failed.
    #[error("ordering failed: {0}")]
    Ordering(String),
}

/// What stopped conjugate gradients in [`BlockTriError::Breakdown`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BreakdownCause {
    /// `r^T M^-1 r` was not finite: the preconditioner returned an infinity or a NaN.
    PreconditionerNotFinite,
    /// `r^T M^-1 r <= 0` for `r != 0`: the preconditioner is not positive definite.
    PreconditionerIndefinite,
    /// `p^T A p` was not positive and finite: the matrix is not positive definite.
    MatrixIndefinite,
}

impl std::fmt::Display for BreakdownCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::PreconditionerNotFinite => "the preconditioned residual is not finite",
            Self::PreconditionerIndefinite => "the preconditioner is not positive definite here (r^T M^-1 r <= 0)",
            Self::MatrixIndefinite => "the matrix is not positive definite here (p^T A p <= 0)",
        })
    }
}
