//! The spectrum of the 3D+t Laplacian: the lowest eigenpairs of `W phi = lambda M phi`
//! for a whole sequence (`W`, `M` the operator's stiffness and mass, docs/operator.md),
//! and the heat kernel signature in spacetime built on them.
//!
//! | item | what |
//! |---|---|
//! | [`spectrum`], [`Spectrum`] | the lowest `k` eigenpairs, `M`-orthonormal, the constant one flagged ([`spacetime_blocktri::lowest_eigenpairs`]: shift-invert Lanczos on one sparse Cholesky factor) |
//! | [`spectrum_by`], [`EigenSolver`] | the same by a chosen eigensolver: one factor, or LOBPCG ([`spacetime_blocktri::lowest_eigenpairs_preconditioned`], memory linear in `K V`), or the first where it fits; an [`EigenMonitor`] hears it go and may stop it |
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
use spacetime_blocktri::{
    lowest_eigenpairs_monitored, lowest_eigenpairs_preconditioned, pencil_scale, BlockTriError, BlockTridiagonal,
    EigenOptions, EigenPairs, LobpcgOptions,
};
pub use spacetime_blocktri::{EigenMonitor, EigenProgress};
use spacetime_dec::{BlockView, DecError, SpacetimeOperator, Weighting};
use spacetime_geometry::topology::disjoint::union;
use spacetime_geometry::{Compact, Metric, Sequence};
use std::ops::ControlFlow;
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
    /// More of the lowest eigenvalues than the pencil has null vectors lie where the
    /// operator's own rounding is as large as they are (an alpha far from the natural).
    #[error(
        "{unresolved} of the {count} lowest eigenvalues lie below {}, the rounding of this pencil (1024 eps x its \
         largest W_ii / M_ii, {}; the lowest computed: {}): at alpha {} they are not its spectrum, which double \
         precision cannot resolve this far from the sequence's natural alpha; choose an alpha nearer it \
         (--alpha-relative 1 gives it)",
        Compact(*floor), Compact(*scale), Compact(*lowest), Compact(*alpha)
    )]
    Unresolved {
        /// How many of them, beyond the null vectors (one per connected component).
        unresolved: usize,
        /// How many were asked for.
        count: usize,
        /// The lowest of them as computed (rounding, not an eigenvalue).
        lowest: f64,
        /// `1024 eps scale`.
        floor: f64,
        /// `max_i W_ii / M_ii`.
        scale: f64,
        /// The absolute alpha.
        alpha: f64,
    },
    /// The eigensolver did not converge on a pencil whose alpha is far
    /// ([`Metric::is_out_of_scale`]) from the sequence's natural alpha: the cause, in those terms.
    #[error(
        "eigensolver: reached the relative residual {residual:e} in {restarts} restarts, not {tolerance:e}: alpha = \
         {} is {} times this sequence's natural alpha (--alpha-relative 1 gives {}), so its lowest eigenvalues are \
         near the operator's rounding; choose an alpha nearer {}",
        Compact(*alpha), Compact(alpha / natural), Compact(*natural), Compact(*natural)
    )]
    AlphaOutOfScale {
        /// Thick restarts performed.
        restarts: usize,
        /// The worst residual reached, relative.
        residual: f64,
        /// The residual asked for.
        tolerance: f64,
        /// The absolute alpha.
        alpha: f64,
        /// The alpha of `--alpha-relative 1`.
        natural: f64,
    },
    /// The sequence is too large for the memory available ([`BlockTriError::OutOfMemory`]).
    #[error(
        "{frames} frames of {vertices} vertices are too large for the eigensolver: {error}; take fewer frames or \
         a coarser mesh (its factor fills faster than the frames times the vertices, docs/spectrum.md)"
    )]
    TooLarge {
        /// `K`.
        frames: usize,
        /// `V`.
        vertices: usize,
        /// The solver's figures.
        error: BlockTriError,
    },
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
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SolverStats {
    /// `shift-invert-lanczos` or `lobpcg` ([`spacetime_blocktri::EigenMethod::name`]).
    pub method: &'static str,
    /// The shift.
    pub shift: f64,
    /// Thick restarts (shift-invert Lanczos) or steps (LOBPCG).
    pub restarts: usize,
    /// Operator applications (two triangular solves each), or preconditioned columns.
    pub solves: usize,
    /// Where [`EigenSolver::Auto`] took LOBPCG: why the one factor was refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub factor_refused: Option<String>,
}

/// Which eigensolver computes a spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EigenSolver {
    /// Shift-invert Lanczos on one sparse factor where the factor and its basis fit in
    /// the memory available (the faster where it fits), else LOBPCG.
    #[default]
    Auto,
    /// Shift-invert Lanczos on one sparse factor ([`spacetime_blocktri::lowest_eigenpairs`]),
    /// refused where it does not fit.
    ShiftInvert,
    /// LOBPCG preconditioned by the frames' sweep
    /// ([`spacetime_blocktri::lowest_eigenpairs_preconditioned`]): memory linear in `K V`.
    Lobpcg,
}

/// The lowest `count` eigenpairs of `W phi = lambda M phi` for `seq` under `metric`.
pub fn spectrum(seq: &Sequence, metric: Metric, weighting: Weighting, count: usize) -> Result<Spectrum, SpectrumError> {
    spectrum_by(seq, metric, weighting, count, EigenSolver::Auto, &mut |_| ControlFlow::Continue(()))
}

/// [`spectrum`] by the eigensolver `solver`, `monitor` told where it stands as it goes
/// ([`EigenProgress`]: after each block of solves, or each step) and stopping it where
/// it breaks ([`BlockTriError::Stopped`]).
pub fn spectrum_by(
    seq: &Sequence,
    metric: Metric,
    weighting: Weighting,
    count: usize,
    solver: EigenSolver,
    monitor: &mut EigenMonitor<'_>,
) -> Result<Spectrum, SpectrumError> {
    let n = seq.n_frames() * seq.n_vertices();
    check_count(count, n)?;
    let op = SpacetimeOperator::with_weighting(seq, metric, weighting)?;
    let (pairs, factor_refused) =
        solve(&op, count, solver, monitor).map_err(|e| explain_not_converged(e, seq, metric))?;
    Ok(Spectrum {
        values: pairs.values,
        vectors: pairs.vectors,
        residuals: pairs.residuals,
        constant: pairs.constant,
        alpha: metric.alpha(),
        dims: (seq.n_frames(), seq.n_vertices()),
        stats: SolverStats {
            method: pairs.method.name(),
            shift: pairs.shift,
            restarts: pairs.restarts,
            solves: pairs.solves,
            factor_refused: factor_refused.map(|e| e.to_string()),
        },
    })
}

/// The lowest `count` eigenpairs of the pencil `(W, M)` of an operator already built
/// ([`spectrum`] builds one). `W` is borrowed, not copied: it is symmetric, so its CSR
/// arrays are its CSC arrays. A vertex of no face (zero mass) is an error naming it.
pub fn operator_eigenpairs(op: &SpacetimeOperator, count: usize) -> Result<EigenPairs, SpectrumError> {
    operator_eigenpairs_by(op, count, EigenSolver::Auto, &mut |_| ControlFlow::Continue(()))
}

/// [`operator_eigenpairs`] by the eigensolver `solver`, heard by `monitor` as
/// [`spectrum_by`] has it.
pub fn operator_eigenpairs_by(
    op: &SpacetimeOperator,
    count: usize,
    solver: EigenSolver,
    monitor: &mut EigenMonitor<'_>,
) -> Result<EigenPairs, SpectrumError> {
    solve(op, count, solver, monitor).map(|(pairs, _)| pairs)
}

/// The pairs, and where [`EigenSolver::Auto`] fell back on LOBPCG, the refusal of the factor.
fn solve(
    op: &SpacetimeOperator,
    count: usize,
    solver: EigenSolver,
    monitor: &mut EigenMonitor<'_>,
) -> Result<(EigenPairs, Option<BlockTriError>), SpectrumError> {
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
    let too_large = |e: BlockTriError| match e {
        error @ BlockTriError::OutOfMemory { .. } => {
            SpectrumError::TooLarge { frames: op.n_frames(), vertices: op.n_vertices(), error }
        }
        other => other.into(),
    };
    let lobpcg = |monitor: &mut EigenMonitor<'_>| -> Result<EigenPairs, SpectrumError> {
        let view = BlockView::new(op.stiffness(), op.pattern()).ok_or(SpectrumError::Invalid {
            option: "eigensolver",
            message: "LOBPCG needs a block-tridiagonal W".into(),
        })?;
        let (diagonal, off) = view.to_blocks();
        let blocks = BlockTridiagonal::from_symmetric_blocks(diagonal, off)?;
        lowest_eigenpairs_preconditioned(&blocks, mass, &LobpcgOptions { count, ..Default::default() }, monitor)
            .map_err(too_large)
    };
    let options = EigenOptions { count, ..Default::default() };
    let (pairs, refused) = match solver {
        EigenSolver::Lobpcg => (lobpcg(monitor)?, None),
        EigenSolver::ShiftInvert => (lowest_eigenpairs_monitored(w, mass, &options, monitor).map_err(too_large)?, None),
        EigenSolver::Auto => match lowest_eigenpairs_monitored(w, mass, &options, monitor) {
            Err(refused @ BlockTriError::OutOfMemory { .. }) => (lobpcg(monitor)?, Some(refused)),
            other => (other.map_err(too_large)?, None),
        },
    };
    check_resolved(&pairs, w, mass, op.alpha())?;
    Ok((pairs, refused))
}

/// A solver that did not converge at an alpha far from the natural one
/// ([`Metric::is_out_of_scale`]) becomes [`SpectrumError::AlphaOutOfScale`]: there its
/// advice, fewer pairs or a larger Krylov basis, is not the cause (the bar at 1e-13
/// times its natural alpha, 6 pairs).
fn explain_not_converged(e: SpectrumError, seq: &Sequence, metric: Metric) -> SpectrumError {
    let SpectrumError::Solver(BlockTriError::EigenNotConverged { restarts, residual, tolerance }) = e else {
        return e;
    };
    match Metric::relative(1.0, seq).map(|m| m.alpha()) {
        Ok(natural) if Metric::is_out_of_scale(metric.alpha(), natural) => {
            SpectrumError::AlphaOutOfScale { restarts, residual, tolerance, alpha: metric.alpha(), natural }
        }
        _ => e,
    }
}

/// The resolution of an eigenvalue, relative to the pencil's scale `max_i W_ii / M_ii`:
/// `W`'s entries and products carry rounding of `eps |W|`, so an eigenvalue below a few
/// hundred `eps` times the scale is rounding, whatever the solver (1024 `eps`, 2.3e-13:
/// a 40,962-vertex frame's lowest nonzero eigenvalue is 1e-4 of its scale).
const RESOLUTION: f64 = 1024.0 * f64::EPSILON;

/// Refuses `pairs` where more of them lie below [`RESOLUTION`] times the pencil's
/// scale than it has null vectors: one per connected component of `W`'s graph, less the
/// constant the solver locks. Far from its natural alpha the spectrum of a sequence
/// leaves double precision: at alpha 1e-16 of the bar's natural one the temporal
/// weights (1e16 times the spatial ones) absorb the spatial ones in every diagonal
/// entry, and the solver returned 1.24 .. 2.98 for eigenvalues 0 .. 1.67 (at 1e-20,
/// -3.58 .. -0.004), reported as converged; at 1e16 times, the temporal eigenvalues
/// (3.5e-16) came out as 6.5e-16 and 9.1e-16, below the scale's rounding (6.6e-15).
fn check_resolved(
    pairs: &EigenPairs,
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    alpha: f64,
) -> Result<(), SpectrumError> {
    let scale = pencil_scale(w, mass);
    let floor = RESOLUTION * scale;
    let below: Vec<f64> = (0..pairs.values.len())
        .filter(|&i| Some(i) != pairs.constant)
        .map(|i| pairs.values[i])
        .filter(|l| *l < floor)
        .collect();
    let nulls = components(w) - usize::from(pairs.constant.is_some());
    if below.len() > nulls {
        return Err(SpectrumError::Unresolved {
            unresolved: below.len() - nulls,
            count: pairs.values.len(),
            lowest: below.iter().copied().fold(f64::INFINITY, f64::min),
            floor,
            scale,
            alpha,
        });
    }
    Ok(())
}

/// The connected components of the graph of `w`'s stored entries.
fn components(w: SparseColMatRef<'_, usize, f64>) -> usize {
    let n = w.ncols();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut count = n;
    for j in 0..n {
        for &i in &w.row_idx()[w.col_ptr()[j]..w.col_ptr()[j + 1]] {
            if union(&mut parent, i, j) {
                count -= 1;
            }
        }
    }
    count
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
