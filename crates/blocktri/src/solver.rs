//! The `Solver` trait every path of this crate implements, and the direct solvers.

use crate::{
    BlockTriError, BlockTridiagonal, CholeskyFactor, CholeskySymbolic, Factorisation, Meurant, Ordering, Pcg,
    Preconditioner, ShapeError,
};
use faer::reborrow::ReborrowMut;
use faer::sparse::SparseColMat;
use faer::{Mat, MatMut, MatRef};
use std::sync::OnceLock;

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveInfo {
    /// Iterations performed (0 for a direct solver).
    pub iterations: usize,
    /// The largest relative residual `|b - A x| / |b|` over the columns, where the
    /// solver computed it (iterative solvers do).
    pub relative_residual: Option<f64>,
    /// Whether an iterative solve that could not finish was done again by sparse
    /// Cholesky ([`PcgOrDirect`]); `iterations` are then the abandoned attempt's.
    pub direct_fallback: bool,
}

/// Which solver an application should use for a symmetric positive definite system:
/// `auto`, `pcg` or `direct` in edit files and on the command line. Serde and clap
/// derives behind the `serde` and `clap` features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SolverChoice {
    /// PCG with block Gauss-Seidel where the matrix is block tridiagonal, else direct.
    #[default]
    Auto,
    /// Frame-parallel PCG (block-tridiagonal matrices only).
    Pcg,
    /// Sparse Cholesky, nested dissection.
    Direct,
}

impl SolverChoice {
    /// The method this choice gives for a matrix that is, or is not, block tridiagonal;
    /// `None` for [`SolverChoice::Pcg`] on a matrix that is not.
    pub fn method(self, block_tridiagonal: bool) -> Option<SolverMethod> {
        match self {
            SolverChoice::Auto | SolverChoice::Pcg if block_tridiagonal => Some(SolverMethod::PcgBlockGaussSeidel),
            SolverChoice::Pcg => None,
            SolverChoice::Auto | SolverChoice::Direct => Some(SolverMethod::CholeskyNestedDissection),
        }
    }
}

/// The solve paths that applications choose between, by the names their reports give
/// (`pcg-block-gauss-seidel`, `cholesky-nested-dissection`, `cholesky-per-frame`).
/// Serde derives behind the `serde` feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "kebab-case"))]
pub enum SolverMethod {
    /// [`crate::Pcg`] preconditioned by red-black [`crate::BlockGaussSeidel`] over frames,
    /// with the coarse correction of [`crate::TwoLevel`] in the applications.
    PcgBlockGaussSeidel,
    /// One sparse Cholesky factorisation in a METIS nested-dissection order ([`DirectSolver`]).
    CholeskyNestedDissection,
    /// A sparse Cholesky factorisation of each frame's own system, frames uncoupled.
    CholeskyPerFrame,
}

impl SolverMethod {
    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            SolverMethod::PcgBlockGaussSeidel => "pcg-block-gauss-seidel",
            SolverMethod::CholeskyNestedDissection => "cholesky-nested-dissection",
            SolverMethod::CholeskyPerFrame => "cholesky-per-frame",
        }
    }
}

impl std::fmt::Display for SolverMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A linear solver for a fixed symmetric positive definite matrix `A`, set up once and
/// applied to any number of right-hand sides.
pub trait Solver: Send + Sync {
    /// Dimension of `A`.
    fn dim(&self) -> usize;

    /// Solves `A X = B` column by column. On entry `x` holds an initial guess, which
    /// iterative solvers start from (warm start) and direct solvers ignore.
    fn solve(&self, b: MatRef<'_, f64>, x: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError>;

    /// Solves with a zero initial guess and returns the solution.
    fn solve_new(&self, b: MatRef<'_, f64>) -> Result<(Mat<f64>, SolveInfo), BlockTriError> {
        let mut x = Mat::zeros(b.nrows(), b.ncols());
        let info = self.solve(b, x.as_mut())?;
        Ok((x, info))
    }
}

pub(crate) fn check_solve_shapes(dim: usize, b: MatRef<'_, f64>, x: &MatMut<'_, f64>) -> Result<(), BlockTriError> {
    if b.nrows() != dim || x.nrows() != dim || b.ncols() != x.ncols() {
        return Err(ShapeError::RightHandSide {
            rhs_rows: b.nrows(),
            rhs_cols: b.ncols(),
            x_rows: x.nrows(),
            x_cols: x.ncols(),
            dim,
        }
        .into());
    }
    Ok(())
}

/// The sparse direct solver: faer's Cholesky of the whole matrix with a fill-reducing
/// ordering (nested dissection by default), analysed once and refactorised numerically
/// when only the values change.
#[derive(Debug, Clone)]
pub struct DirectSolver {
    factor: CholeskyFactor,
}

impl DirectSolver {
    /// Analyses and factorises `a`.
    pub fn new(
        a: &SparseColMat<usize, f64>,
        ordering: &Ordering,
        method: Factorisation,
    ) -> Result<Self, BlockTriError> {
        let symbolic = CholeskySymbolic::analyse(a.symbolic(), ordering, method)?;
        Ok(Self { factor: symbolic.factorise(a.as_ref())? })
    }

    /// Analyses and factorises a block-tridiagonal matrix.
    pub fn from_block_tridiagonal(a: &BlockTridiagonal, ordering: &Ordering) -> Result<Self, BlockTriError> {
        Self::new(&a.to_sparse(), ordering, Factorisation::default())
    }

    /// Numeric refactorisation for new values on the same pattern.
    pub fn refactorise(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), BlockTriError> {
        self.factor.refactorise(a.as_ref())
    }

    /// The factor.
    pub fn factor(&self) -> &CholeskyFactor {
        &self.factor
    }
}

impl From<CholeskyFactor> for DirectSolver {
    /// The solver on a factor already made (its analysis checked first, for instance).
    fn from(factor: CholeskyFactor) -> Self {
        Self { factor }
    }
}

impl Solver for DirectSolver {
    fn dim(&self) -> usize {
        self.factor.symbolic().dim()
    }

    fn solve(&self, b: MatRef<'_, f64>, mut x: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        check_solve_shapes(self.dim(), b, &x)?;
        x.copy_from(b);
        self.factor.solve_in_place(x);
        Ok(SolveInfo { iterations: 0, relative_residual: None, direct_fallback: false })
    }
}

impl Solver for Meurant {
    fn dim(&self) -> usize {
        self.num_blocks() * self.lambda(0).nrows()
    }

    fn solve(&self, b: MatRef<'_, f64>, mut x: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        check_solve_shapes(self.dim(), b, &x)?;
        x.copy_from(b);
        self.solve_in_place(x);
        Ok(SolveInfo { iterations: 0, relative_residual: None, direct_fallback: false })
    }
}

/// [`Pcg`] with sparse Cholesky behind it: a solve that PCG cannot finish (it breaks
/// down at its rounding floor, or runs out of iterations) is done again directly, with
/// nested dissection on the whole matrix, factorised on first need and kept. A badly
/// conditioned system then still gets its solution, not an error, at the direct
/// solver's cost (its memory only when it is needed); the result says so
/// ([`SolveInfo::direct_fallback`]). Any other error of PCG (a shape, a non-finite
/// value) is returned as it is.
pub struct PcgOrDirect<P> {
    pcg: Pcg<P>,
    direct: OnceLock<Result<DirectSolver, BlockTriError>>,
}

impl<P: Preconditioner> PcgOrDirect<P> {
    /// `pcg`, with the direct solver behind it.
    pub fn new(pcg: Pcg<P>) -> Self {
        Self { pcg, direct: OnceLock::new() }
    }

    /// The conjugate-gradient solver.
    pub fn pcg(&self) -> &Pcg<P> {
        &self.pcg
    }
}

impl<P: Preconditioner> Solver for PcgOrDirect<P> {
    fn dim(&self) -> usize {
        self.pcg.dim()
    }

    fn solve(&self, b: MatRef<'_, f64>, mut x: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        match self.pcg.solve(b, x.rb_mut()) {
            Err(
                stopped @ (BlockTriError::Breakdown { iteration: iterations, .. }
                | BlockTriError::NotConverged { iterations, .. }),
            ) => {
                let direct = self.direct.get_or_init(|| {
                    DirectSolver::new(
                        &self.pcg.matrix().to_sparse(),
                        &Ordering::NestedDissection,
                        Factorisation::Supernodal,
                    )
                    .map_err(|e| match e {
                        // Both causes: the direct solve was the way out of PCG's failure.
                        BlockTriError::OutOfMemory { what, needed, available, limited_by } => {
                            BlockTriError::OutOfMemory {
                                what: format!("{stopped}; the direct solve instead, {what},"),
                                needed,
                                available,
                                limited_by,
                            }
                        }
                        other => other,
                    })
                });
                let info = direct.as_ref().map_err(Clone::clone)?.solve(b, x)?;
                Ok(SolveInfo { iterations, direct_fallback: true, ..info })
            }
            other => other,
        }
    }
}
