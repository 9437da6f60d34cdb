//! Symmetric block-tridiagonal linear algebra (paper section 4.2), on its own: no mesh
//! in it. A [`BlockTridiagonal`] matrix has K sparse symmetric diagonal blocks of size
//! n and K-1 diagonal off-diagonal blocks, the structure of the 3D+t operator.
//!
//! | path | type | cost |
//! |---|---|---|
//! | Meurant's block LDL^T, inverse blocks `U_i V_j` (Def. 4.2, Prop. 4.3, 4.4) | [`Meurant`] | `O(K n^3)` time, `O(K n^2)` memory |
//! | sparse Cholesky, nested dissection (METIS) or AMD | [`DirectSolver`], [`CholeskyFactor`] | fill of a 3D grid |
//! | conjugate gradients, frame-parallel preconditioners | [`Pcg`] with [`BlockJacobi`], [`BlockGaussSeidel`], [`FastDiagonalisation`] | K factorisations of n x n blocks |
//! | the same, with a coarse correction on the block-wise constants | [`TwoLevel`] around any of them | one K x K tridiagonal solve more |
//!
//! | what | item |
//! |---|---|
//! | fill-reducing orderings (METIS nested dissection, postordered by its elimination tree; AMD) | [`Ordering`], [`nested_dissection`] |
//! | fixed unknowns eliminated: `A[u, u]` | [`BlockTridiagonal::principal`], [`principal_submatrix`] |
//! | which solver an application uses, and the name of what ran | [`SolverChoice`], [`SolverMethod`] |
//!
//! The lowest eigenpairs of a pencil `W phi = lambda M phi` (`M` diagonal): shift-invert
//! Lanczos with thick restarts on one sparse Cholesky factor, [`lowest_eigenpairs`].
//!
//! Every path implements [`Solver`]: set up once, then solve for any number of
//! right-hand sides (iterative ones warm-start from the given guess).
//!
//! ```
//! use faer::Mat;
//! use faer::sparse::{SparseColMat, Triplet};
//! use spacetime_blocktri::{BlockGaussSeidel, BlockTridiagonal, Pcg, PcgOptions, Solver, SweepOrder};
//! // Three blocks of the 1D Laplacian of 2 points plus 1, coupled by -1/2.
//! let block = || SparseColMat::try_new_from_triplets(2, 2, &[
//!     Triplet::new(0, 0, 3.0), Triplet::new(1, 1, 3.0), Triplet::new(0, 1, -1.0), Triplet::new(1, 0, -1.0),
//! ]).unwrap();
//! let a = BlockTridiagonal::new(vec![block(), block(), block()], vec![vec![-0.5; 2]; 2]).unwrap();
//! let pcg = Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap(), PcgOptions::default());
//! let b = Mat::from_fn(6, 1, |i, _| i as f64);
//! let (x, info) = pcg.solve_new(b.as_ref()).unwrap();
//! assert!(info.relative_residual.unwrap() < 1e-10);
//! ```

// `!(x <= tol)` is meant: NaN counts as failure. Index loops mirror the formulas.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

mod cholesky;
mod coarse;
mod eigen;
mod error;
mod fastdiag;
mod frames;
mod lanes;
mod lobpcg;
mod matrix;
pub mod memory;
mod meurant;
pub mod model;
mod ordering;
mod pcg;
mod scaling;
mod solver;
mod submatrix;
mod sums;

pub use cholesky::{CholeskyFactor, CholeskySymbolic, Factorisation};
pub use coarse::{BlockConstants, TwoLevel};
pub use eigen::{
    lowest_eigenpairs, lowest_eigenpairs_monitored, pencil_scale, EigenMethod, EigenMonitor, EigenOptions, EigenPairs,
    EigenProgress,
};
pub use error::{BlockTriError, BreakdownCause, ShapeError};
pub use fastdiag::{separable_matrix, FastDiagonalisation};
pub use frames::{BlockGaussSeidel, BlockJacobi, FrameFactors, SweepOrder};
pub use lanes::{InterleavedCholesky, Lane, Precision, LANES};
pub use lobpcg::{lowest_eigenpairs_preconditioned, LobpcgOptions};
pub use matrix::{BlockTridiagonal, SYMMETRY_TOLERANCE};
pub use meurant::Meurant;
pub use ordering::{nested_dissection, Ordering};
pub use pcg::{BlockShift, Correction, Finish, IdentityPreconditioner, Pcg, PcgOptions, Preconditioner};
pub use scaling::power_of_four_below;
pub use solver::{DirectSolver, PcgOrDirect, SolveInfo, Solver, SolverChoice, SolverMethod};
pub use submatrix::principal_submatrix;
pub use sums::dot4;

pub use faer;
