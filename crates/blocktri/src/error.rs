use crate::memory::{Bytes, MemorySource};
use thiserror::Error;

/// Why a block-tridiagonal computation could not be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BlockTriError {
    /// The blocks do not fit together (sizes, counts, right-hand side shapes).
    #[error("dimension mismatch: {0}")]
    Shape(#[from] ShapeError),
    /// A dense or sparse kernel (faer) reported a failure of its own.
    #[error("{step} failed: {reason}")]
    Kernel {
        /// What was being computed.
        step: &'static str,
        /// faer's report.
        reason: String,
    },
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
    /// LOBPCG stopped before every wanted pair converged.
    #[error("LOBPCG did not reach the relative residual {tolerance:e} in {steps} steps (reached {residual:e})")]
    LobpcgNotConverged {
        /// Steps performed.
        steps: usize,
        /// The worst residual of a wanted pair, relative.
        residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// The caller's monitor ([`crate::EigenMonitor`]) stopped the eigensolver.
    #[error("{} was stopped by its caller after {step} of its steps", method.name())]
    Stopped {
        /// The method stopped.
        method: crate::EigenMethod,
        /// Its restarts (shift-invert Lanczos) or steps (LOBPCG) completed.
        step: usize,
    },
    /// The fill-reducing ordering failed.
    #[error("ordering failed: {0}")]
    Ordering(String),
    /// A solve would need more memory than it may take ([`crate::memory`]).
    #[error(
        "{what} would take {} of memory, more than the {} available ({limited_by})",
        Bytes(*needed), Bytes(*available)
    )]
    OutOfMemory {
        /// What needs it, in words ("the sparse Cholesky factor of 1966176 unknowns").
        what: String,
        /// Its estimate, in bytes.
        needed: u64,
        /// The bytes available.
        available: u64,
        /// Where that figure came from.
        limited_by: MemorySource,
    },
    /// [`crate::memory::LIMIT_VARIABLE`] is set to something that is not a size.
    #[error("SPACETIME_MEMORY_LIMIT is '{0}', not a size: bytes, or a number with a unit (500M, 8G, 8GB)")]
    MemoryLimit(String),
}

/// Sizes that do not fit together, in [`BlockTriError::Shape`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ShapeError {
    /// A block-tridiagonal matrix needs at least one diagonal block.
    #[error("no diagonal blocks")]
    NoBlocks,
    /// `K` diagonal blocks need `K - 1` off-diagonal ones.
    #[error("{diagonal} diagonal blocks need {} off-diagonal blocks, got {got}", diagonal - 1)]
    OffDiagonalCount {
        /// Diagonal blocks.
        diagonal: usize,
        /// Off-diagonal blocks given.
        got: usize,
    },
    /// A diagonal block of another size than the first.
    #[error("diagonal block {block} is {rows} x {cols}, expected {expected} x {expected}")]
    DiagonalBlock {
        /// The block.
        block: usize,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// The first block's size.
        expected: usize,
    },
    /// An off-diagonal block's diagonal of another length than the block size.
    #[error("off-diagonal block {block} has {len} entries, expected {expected}")]
    OffDiagonalBlock {
        /// The block.
        block: usize,
        /// Its length.
        len: usize,
        /// The block size.
        expected: usize,
    },
    /// A matrix that should be square is not.
    #[error("the matrix is {rows} x {cols}, not square")]
    NotSquare {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A numeric factorisation was given a matrix whose pattern is not the analysed one.
    #[error("a {rows} x {cols} matrix with {entries} stored entries does not have the analysed pattern ({dim} x {dim}, {analysed} stored entries): analyse its own pattern first")]
    PatternMismatch {
        /// Rows of the matrix given.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// Its stored entries.
        entries: usize,
        /// The analysed dimension.
        dim: usize,
        /// The analysed pattern's stored entries.
        analysed: usize,
    },
    /// The dimension is not a multiple of the block size (or the block size is 0).
    #[error("dimension {dim} is not a multiple of block size {block_size}")]
    BlockSize {
        /// The matrix dimension.
        dim: usize,
        /// The block size asked for.
        block_size: usize,
    },
    /// A block index beyond the matrix.
    #[error("block ({row}, {col}) of a matrix with {blocks} x {blocks} blocks")]
    NoSuchBlock {
        /// Block row.
        row: usize,
        /// Block column.
        col: usize,
        /// Blocks per side.
        blocks: usize,
    },
    /// An empty range of blocks, or one beyond the matrix.
    #[error("blocks {start}..{end} of {blocks}")]
    BlockRange {
        /// First block.
        start: usize,
        /// One past the last.
        end: usize,
        /// Blocks in the matrix.
        blocks: usize,
    },
    /// The kept unknowns of a principal submatrix are not sorted, distinct and in range.
    #[error("kept unknowns must be sorted, distinct and below {block_size}")]
    KeptUnknowns {
        /// The block size they index.
        block_size: usize,
    },
    /// An unknown of a principal submatrix beyond the matrix, or given twice.
    #[error("unknown {index} is beyond the matrix of dimension {dim} or given twice")]
    Unknown {
        /// The unknown.
        index: usize,
        /// The matrix dimension.
        dim: usize,
    },
    /// A right-hand side or solution of another shape than the matrix.
    #[error(
        "right-hand side {rhs_rows} x {rhs_cols} and solution {x_rows} x {x_cols} for a matrix of dimension {dim}"
    )]
    RightHandSide {
        /// Rows of `B`.
        rhs_rows: usize,
        /// Columns of `B`.
        rhs_cols: usize,
        /// Rows of `X`.
        x_rows: usize,
        /// Columns of `X`.
        x_cols: usize,
        /// The matrix dimension.
        dim: usize,
    },
    /// The separable factors of a fast diagonalisation do not fit together.
    #[error("H has {h} entries, P is {p_rows} x {p_cols}, A is {a_rows} x {a_cols}, B has {b} entries")]
    Separable {
        /// Entries of `H`.
        h: usize,
        /// Rows of `P`.
        p_rows: usize,
        /// Columns of `P`.
        p_cols: usize,
        /// Rows of `A`.
        a_rows: usize,
        /// Columns of `A`.
        a_cols: usize,
        /// Entries of `B`.
        b: usize,
    },
    /// A pencil whose matrix and masses disagree in size.
    #[error("a {n} x {cols} matrix with {masses} masses")]
    Pencil {
        /// Rows of the matrix.
        n: usize,
        /// Its columns.
        cols: usize,
        /// Masses given.
        masses: usize,
    },
    /// More eigenpairs than the pencil has below its top (or none).
    #[error("{count} eigenpairs of a {n} x {n} pencil (1 to {})", n.saturating_sub(1))]
    PairCount {
        /// Pairs asked for.
        count: usize,
        /// The pencil's dimension.
        n: usize,
    },
    /// More eigenpairs than LOBPCG's search space (three blocks) leaves room for.
    #[error(
        "{count} eigenpairs of a {n} x {n} pencil: LOBPCG finds 1 to {most} (its search space is three blocks of them)"
    )]
    LobpcgPairCount {
        /// Pairs asked for.
        count: usize,
        /// The pencil's dimension.
        n: usize,
        /// The most it finds.
        most: usize,
    },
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
