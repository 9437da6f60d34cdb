//! The spectrum of the 3D+t Laplacian: the lowest eigenpairs of `W phi = lambda M phi`
//! for a whole sequence (`W`, `M` the operator's stiffness and mass, docs/operator.md),
//! and the heat kernel signature in spacetime built on them.
//!
//! | item | what |
//! |---|---|
//! | [`spectrum`], [`Spectrum`] | the lowest `k` eigenpairs, `M`-orthonormal, the constant one flagged ([`spacetime_blocktri::lowest_eigenpairs`]: shift-invert Lanczos on one sparse Cholesky factor) |
//! | [`operator_eigenpairs`] | the same for an operator already built, its stiffness borrowed |
//! | [`heat_kernel_signature`] | `HKS(x, t) = sum_i exp(-lambda_i t) phi_i(x)^2` per vertex and frame |
//!
//! On a still sequence with uniform steps the spectrum is the Kronecker sum of the
//! frame's (barycentric-dual) spectrum and the path graph's: `lambda = mu + nu`, with
//! `W_s v = mu A v` and `L_path u = nu (alpha dt^2) H u`, `H` the frames' dual lengths
//! in steps (docs/operator.md, the still-sequence identity); tested.
//!
//! ```
//! use spacetime_dec::Weighting;
//! use spacetime_geometry::{fixtures, Metric};
//! use spacetime_spectrum::spectrum;
//! let seq = fixtures::wobbling_sphere(4);
//! let s = spectrum(&seq, Metric::new(1.0)?, Weighting::Dec, 5)?;
//! assert_eq!(s.values.len(), 5);
//! assert_eq!(s.constant, Some(0));
//! assert!(s.values[0].abs() < 1e-12 && s.values[1] > 0.0);
//! # Ok::<(), spacetime_spectrum::SpectrumError>(())
//! ```

use rayon::prelude::*;
use serde::Serialize;
use spacetime_blocktri::faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{lowest_eigenpairs, BlockTriError, EigenOptions, EigenPairs};
use spacetime_dec::{DecError, SpacetimeOperator, Weighting};
use spacetime_geometry::{Metric, Sequence};
use thiserror::Error;

/// Why a spectrum could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpectrumError {
    /// The operator could not be built.
    #[error(transparent)]
    Operator(#[from] DecError),
    /// Invalid geometry or metric.
    #[error(transparent)]
    Geometry(#[from] spacetime_geometry::GeometryError),
    /// The eigensolver failed.
    #[error("eigensolver: {0}")]
    Solver(#[from] BlockTriError),
    /// A count or time out of range.
    #[error("{option}: {message}")]
    Invalid {
        /// The option.
        option: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// The lowest eigenpairs of a sequence's operator.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// `lambda_1 <= ... <= lambda_k`.
    pub values: Vec<f64>,
    /// `(K V) x k`, frame-major rows, `M`-orthonormal columns.
    pub vectors: Mat<f64>,
    /// `|W phi - lambda M phi| / (|W|_1 |phi| + |lambda| |M phi|)` per pair.
    pub residuals: Vec<f64>,
    /// The index of the constant eigenvector (eigenvalue 0), if found.
    pub constant: Option<usize>,
    /// The absolute alpha.
    pub alpha: f64,
    /// `K`, `V`.
    pub dims: (usize, usize),
    /// Eigensolver statistics.
    pub stats: SolverStats,
}

/// What the eigensolver did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolverStats {
    /// The shift.
    pub shift: f64,
    /// Thick restarts.
    pub restarts: usize,
    /// Operator applications (two triangular solves each).
    pub solves: usize,
}

/// The lowest `count` eigenpairs of `W phi = lambda M phi` for `seq` under `metric`.
pub fn spectrum(seq: &Sequence, metric: Metric, weighting: Weighting, count: usize) -> Result<Spectrum, SpectrumError> {
    let n = seq.n_frames() * seq.n_vertices();
    check_count(count, n)?;
    let op = SpacetimeOperator::with_weighting(seq, metric, weighting)?;
    let pairs = operator_eigenpairs(&op, count)?;
    Ok(Spectrum {
        values: pairs.values,
        vectors: pairs.vectors,
        residuals: pairs.residuals,
        constant: pairs.constant,
        alpha: metric.alpha(),
        dims: (seq.n_frames(), seq.n_vertices()),
        stats: SolverStats { shift: pairs.shift, restarts: pairs.restarts, solves: pairs.solves },
    })
}

/// The lowest `count` eigenpairs of the pencil `(W, M)` of an operator already built
/// ([`spectrum`] builds one). `W` is borrowed, not copied: it is symmetric, so its CSR
/// arrays are its CSC arrays. A vertex of no face (zero mass) is an error naming it.
pub fn operator_eigenpairs(op: &SpacetimeOperator, count: usize) -> Result<EigenPairs, SpectrumError> {
    let w = op.stiffness();
    let (n, v) = (w.rows(), op.n_vertices().max(1));
    check_count(count, n)?;
    let mass = op.mass();
    if let Some(i) = mass.iter().position(|m| m.is_nan() || *m <= 0.0) {
        return Err(SpectrumError::Invalid {
            option: "mesh",
            message: format!("vertex {} of frame {} belongs to no face (zero mass)", i % v, i / v),
        });
    }
    let indptr = w.indptr();
    let symbolic = SymbolicSparseColMatRef::new_checked(n, n, indptr.raw_storage(), None, w.indices());
    let w = SparseColMatRef::new(symbolic, w.data());
    Ok(lowest_eigenpairs(w, mass, &EigenOptions { count, ..Default::default() })?)
}

/// `1 <= count < n`.
fn check_count(count: usize, n: usize) -> Result<(), SpectrumError> {
    if count == 0 || count >= n {
        return Err(SpectrumError::Invalid {
            option: "count",
            message: format!("must be 1 to {}, got {count}", n.saturating_sub(1)),
        });
    }
    Ok(())
}

/// `HKS(x, t) = sum_i exp(-lambda_i t) phi_i(x)^2` over the spectrum's pairs, for each
/// `t` of `times` (positive, finite, each once): one `K V` vector per time, frame-major.
pub fn heat_kernel_signature(s: &Spectrum, times: &[f64]) -> Result<Vec<Vec<f64>>, SpectrumError> {
    if let Some(t) = times.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        return Err(SpectrumError::Invalid {
            option: "hks",
            message: format!("times must be positive and finite, got {t}"),
        });
    }
    if let Some((j, i)) = (1..times.len()).find_map(|i| times[..i].iter().position(|u| *u == times[i]).map(|j| (j, i)))
    {
        // Two equal columns: likely a typo for another time.
        let message = format!("times {j} and {i} are both {}", times[i]);
        return Err(SpectrumError::Invalid { option: "hks", message });
    }
    let n = s.vectors.nrows();
    Ok(times
        .iter()
        .map(|&t| {
            let weights: Vec<f64> = s.values.iter().map(|l| (-l.max(0.0) * t).exp()).collect();
            (0..n)
                .into_par_iter()
                .map(|a| weights.iter().enumerate().map(|(i, w)| w * s.vectors[(a, i)].powi(2)).sum())
                .collect()
        })
        .collect())
}
