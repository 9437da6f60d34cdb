//! The lowest eigenpairs of a symmetric pencil `W phi = lambda M phi`, `W` symmetric
//! positive semidefinite and `M` diagonal positive: shift-invert block Lanczos with
//! thick restarts and full reorthogonalisation in the `M`-inner product.
//!
//! With a shift `sigma` below the lowest eigenvalue, `A = W - sigma M` is positive
//! definite and is factorised once (sparse Cholesky, nested dissection). The operator
//! `T = A^-1 M` is self-adjoint in `<x, y>_M = x^T M y` and has the eigenvalues
//! `theta = 1 / (lambda - sigma)`, the lowest `lambda` becoming the largest, best
//! separated `theta`. Block Lanczos builds an `M`-orthonormal basis `V` of a Krylov
//! space of `T`, [`BLOCK`] vectors at a time: each new block `T V_j` is orthogonalised
//! against all the others twice (block classical Gram-Schmidt: matrix products) and
//! then within itself, `T V_j = V C + V_(j+1) R`, so that the projected matrix
//! `H = V^T M T V` is accurate; its eigenpairs `(theta, y)` give Ritz vectors `V y`
//! whose residual in `T` is `|R E^T y|` (`E^T y` the last block's rows), and the
//! eigenvalues are their Rayleigh quotients `phi^T W phi` in the pencil itself (accurate
//! to the square of the residual; `sigma + 1/theta` would keep only round-off of the
//! largest `theta`, the null vector's `1 / -sigma`). When the basis is full, the best
//! Ritz vectors are kept (a thick restart, Wu and Simon 2000: `H` becomes the diagonal
//! of their `theta` bordered by `R E^T y`) and the space grows again from the last
//! residual block. Every operator application is two triangular solves with the one
//! factor, a block's columns in two halves side by side.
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

use crate::matrix::without_slack;
use crate::scaling::{exponent, largest_magnitude, power_of_four_below, scale_by_power_of_two, scaled_by_power_of_two};
use crate::{memory, BlockTriError, CholeskySymbolic, DirectSolver, Factorisation, Ordering, ShapeError};
use faer::linalg::matmul::matmul;
use faer::sparse::{SparseColMat, SparseColMatRef, Triplet};
use faer::{get_global_parallelism, Accum, Mat, MatMut, MatRef, Side};
use rayon::prelude::*;
use std::ops::ControlFlow;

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
    /// The Krylov basis size before a restart; default `max(2 count + 20, count + 60)`
    /// (`count` without the locked constant vector; the wider floor saves restarts for
    /// few pairs: horse-gallop's 20 pairs took 15% less time at 79 than at 58).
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
    /// Which method computed them.
    pub method: EigenMethod,
    /// Thick restarts of shift-invert Lanczos, or steps of LOBPCG.
    pub restarts: usize,
    /// Applications of `T` (each two triangular solves).
    pub solves: usize,
}

/// The eigensolvers of this crate, by the names reports give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EigenMethod {
    /// [`lowest_eigenpairs`]: shift-invert block Lanczos on one sparse factor.
    ShiftInvertLanczos,
    /// [`crate::lowest_eigenpairs_preconditioned`]: LOBPCG with the frames' sweep.
    Lobpcg,
}

impl EigenMethod {
    /// `shift-invert-lanczos` or `lobpcg`.
    pub fn name(self) -> &'static str {
        match self {
            EigenMethod::ShiftInvertLanczos => "shift-invert-lanczos",
            EigenMethod::Lobpcg => "lobpcg",
        }
    }
}

/// Where an eigensolver stands, as its monitor ([`EigenMonitor`]) sees it: after each
/// block of solves of shift-invert Lanczos, after each step of LOBPCG.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EigenProgress {
    /// The method running.
    pub method: EigenMethod,
    /// Thick restarts (shift-invert Lanczos) or steps (LOBPCG) completed.
    pub step: usize,
    /// Solves so far: applications of `T`, or preconditioned columns.
    pub solves: usize,
    /// Wanted pairs accepted at the last check (none before the first); the locked
    /// constant is not counted.
    pub converged: usize,
    /// Wanted pairs, the locked constant not counted.
    pub wanted: usize,
}

impl std::fmt::Display for EigenProgress {
    /// `lobpcg step 57: 3 of 8 pairs converged` (`restart` for shift-invert Lanczos).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let step = match self.method {
            EigenMethod::ShiftInvertLanczos => "restart",
            EigenMethod::Lobpcg => "step",
        };
        let (name, at, converged, wanted) = (self.method.name(), self.step, self.converged, self.wanted);
        write!(f, "{name} {step} {at}: {converged} of {wanted} pairs converged")
    }
}

/// Called by the eigensolvers as they go ([`EigenProgress`]): `Continue` goes on,
/// `Break` stops with [`BlockTriError::Stopped`] (a progress display, Python's Ctrl-C).
/// A monitor that always continues changes nothing in the results.
pub type EigenMonitor<'a> = dyn FnMut(&EigenProgress) -> ControlFlow<()> + 'a;

/// Asks `monitor` whether to go on from `progress`.
pub(crate) fn heed(monitor: &mut EigenMonitor<'_>, progress: &EigenProgress) -> Result<(), BlockTriError> {
    match monitor(progress) {
        ControlFlow::Continue(()) => Ok(()),
        ControlFlow::Break(()) => Err(BlockTriError::Stopped { method: progress.method, step: progress.step }),
    }
}

/// Classical Gram-Schmidt of `x` against every vector of `basis` in the `M`-inner
/// product: the coefficients `c_i = <v_i, x>_M`, and `x <- x - sum_i c_i v_i`. Both
/// sweeps go chunk by chunk of the rows, so each chunk of `x` is read once per sweep
/// while the basis streams past (about 2.5 times less memory traffic than a dot and an
/// axpy per vector); the chunks' partial sums are added in order, so the result does
/// not depend on the thread count.
fn project_out(basis: &[&[f64]], mass: &[f64], x: &mut [f64]) -> Vec<f64> {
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

/// The lowest `options.count` eigenpairs of `W phi = lambda M phi`: `w` symmetric (both
/// triangles stored), `mass` the positive diagonal of `M`. See the module docs for the
/// method; the start vector is a fixed pseudo-random one, so results repeat bit for bit.
/// A pencil whose largest entry of `W` or of `M` lies beyond `2^±100` is solved with
/// each multiplied by the power of four that brings it into `[1, 4)`
/// ([`power_of_four_below`](crate::power_of_four_below)), which is exact, and the
/// results scaled back.
pub fn lowest_eigenpairs(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    options: &EigenOptions,
) -> Result<EigenPairs, BlockTriError> {
    lowest_eigenpairs_monitored(w, mass, options, &mut |_| ControlFlow::Continue(()))
}

/// [`lowest_eigenpairs`], telling `monitor` after each block of solves where it stands
/// and stopping where it says so ([`BlockTriError::Stopped`]). The analysis and the
/// factorisation come before its first call.
pub fn lowest_eigenpairs_monitored(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    options: &EigenOptions,
    monitor: &mut EigenMonitor<'_>,
) -> Result<EigenPairs, BlockTriError> {
    // Every pass below reads column `j` as `col_ptr[j]..col_ptr[j + 1]`.
    let compact = w.symbolic().col_nnz().map(|_| without_slack(w));
    let w = compact.as_ref().map_or(w, |c| c.as_ref());
    check_pencil(w, mass, options.count)?;
    let (largest_w, largest_m) = (largest_magnitude(w.val()), largest_magnitude(mass));
    let safe = |v: f64| v == 0.0 || exponent(v).abs() <= SAFE_EXPONENT;
    if safe(largest_w) && safe(largest_m) {
        return lowest_of_pencil(w, mass, options, monitor);
    }
    // W' = c_w W, M' = c_m M: lambda' = (c_w / c_m) lambda, phi' = phi / sqrt(c_m).
    let (e_w, e_m) = (exponent(power_of_four_below(largest_w)), exponent(power_of_four_below(largest_m)));
    let mut w_scaled = without_slack(w); // a copy
    scale_by_power_of_two(w_scaled.val_mut(), e_w);
    let mut m_scaled = mass.to_vec();
    scale_by_power_of_two(&mut m_scaled, e_m);
    let shift = options.shift.map(|s| scaled_by_power_of_two(s, e_w - e_m));
    let mut pairs =
        lowest_of_pencil(w_scaled.as_ref(), &m_scaled, &EigenOptions { shift, ..options.clone() }, monitor)?;
    scale_by_power_of_two(&mut pairs.values, e_m - e_w);
    pairs.shift = scaled_by_power_of_two(pairs.shift, e_m - e_w);
    for j in 0..pairs.vectors.ncols() {
        scale_by_power_of_two(pairs.vectors.col_as_slice_mut(j), e_m / 2);
    }
    Ok(pairs)
}

/// The pencils whose largest entries, of `W` and of `M`, lie within `2^±SAFE_EXPONENT`
/// need no scaling: their squares and products stay well inside `f64`'s range.
const SAFE_EXPONENT: i32 = 100;

/// [`lowest_eigenpairs`] of a checked pencil, without slack, as it is.
fn lowest_of_pencil(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    options: &EigenOptions,
    monitor: &mut EigenMonitor<'_>,
) -> Result<EigenPairs, BlockTriError> {
    let n = w.nrows();
    let sigma = options.shift.unwrap_or(-1e-8 * pencil_scale(w, mass).max(f64::MIN_POSITIVE));
    let locked = locked_constant(w, mass);
    let k = options.count - usize::from(!locked.is_empty());
    let space = n - usize::from(!locked.is_empty());
    let m = options.krylov_dimension.unwrap_or((2 * k + 20).max(k + 60)).max(k + 2).min(space);
    // Every residual block must fit in the space left (m + p <= space); where it would
    // not (a small pencil), one vector at a time, the last residual then ~0 with m = space.
    let p = if m + BLOCK.min(m - k) <= space { BLOCK.min(m - k) } else { 1 };
    let a = shifted(w, mass, sigma)?;
    let symbolic = CholeskySymbolic::analyse(a.symbolic(), &Ordering::NestedDissection, Factorisation::Supernodal)?;
    // Checked for the factor and the basis together, before the factorisation's time.
    let vectors = if k == 0 { 3 } else { krylov_vectors(k, m, p) };
    let needed = symbolic.factorisation_bytes().saturating_add(memory::times(n, vectors * size_of::<f64>()));
    memory::ensure(needed, || {
        format!(
            "shift-invert Lanczos on {n} unknowns (a sparse Cholesky factor of {} entries, and {vectors} vectors \
             for the Krylov basis and its work)",
            symbolic.factor_len()
        )
    })?;
    let factor = DirectSolver::from(symbolic.factorise(a.as_ref())?);
    drop(a);
    if k == 0 {
        // Only the constant pair was asked for (the count was 1 and it is locked).
        return polish(w, mass, &factor, Mat::from_fn(n, 1, |i, _| locked[i]), options.count, sigma, 0, 0);
    }
    let keep = ((k + m) / 2).min(m - p);
    let mut lanczos = Lanczos::new(&factor, mass, &locked, m, p);
    let mut restart = 0;
    let mut progress =
        EigenProgress { method: EigenMethod::ShiftInvertLanczos, step: 0, solves: 0, converged: 0, wanted: k };
    loop {
        let residual_coupling = lanczos.fill(&mut |solves| {
            progress.solves = solves;
            heed(monitor, &progress)
        })?;
        let ritz = lanczos.rayleigh_ritz(&residual_coupling)?;
        // The residuals in T cannot go below round-off of its norm, theta_max (the
        // null vector's theta is 1 / -sigma): accepted there too, the eigenvalues
        // then refined by Rayleigh quotients in the pencil itself.
        let floor = 4.0 * f64::EPSILON * ritz.theta.iter().map(|t| t.abs()).fold(0.0, f64::max);
        let accepted = |c: usize| ritz.residual(c) <= (options.tolerance * ritz.theta[c].abs()).max(floor);
        progress.converged = ritz.order[..k].iter().filter(|&&c| accepted(c)).count();
        let converged = progress.converged == k;
        if !converged && restart == options.max_restarts {
            let worst = ritz.order[..k].iter().map(|&c| ritz.residual(c) / ritz.theta[c].abs()).fold(0.0, f64::max);
            return Err(BlockTriError::EigenNotConverged {
                tolerance: options.tolerance,
                restarts: restart,
                residual: worst,
            });
        }
        if converged {
            // Polished on a wider span than asked for, so that the highest wanted pair
            // gains from the step too (its contamination shrinks by theta_(k+p+1) / theta_k).
            let len = lanczos.len;
            let wider = (k + (len - k).min(k).min(16)).min(len);
            let (vectors, solves) = lanczos.into_ritz_vectors(&ritz, wider);
            return polish(w, mass, &factor, vectors, options.count, sigma, restart, solves);
        }
        lanczos.thick_restart(&ritz, keep);
        restart += 1;
        progress.step = restart;
    }
}

/// The most vectors of length `n` that the eigensolver holds at once for `k` pairs, a
/// basis of `m` and blocks of `p`: the basis and its residual block, with a Lanczos
/// step's block and its Gram-Schmidt copies beside it, or the polish's span (at most
/// `k + 16` wide, two blocks of it beside the basis it came from, three once it is
/// dropped).
fn krylov_vectors(k: usize, m: usize, p: usize) -> usize {
    let wider = k + k.min(16) + 1;
    (m + 4 * p).max(m + p + 2 * wider).max(3 * wider)
}

/// The pencil's scale, `max_j |W_jj| / M_jj` (for a positive semidefinite `W`, the
/// largest Rayleigh quotient of a unit vector, so at most the largest eigenvalue): what
/// the default shift and the resolution of the eigenvalues (`eps` times it) are
/// measured against. `w` without slack.
pub fn pencil_scale(w: SparseColMatRef<'_, usize, f64>, mass: &[f64]) -> f64 {
    let (col_ptr, row_idx, val) = (w.col_ptr(), w.row_idx(), w.val());
    let diag = |j: usize| (col_ptr[j]..col_ptr[j + 1]).find(|&p| row_idx[p] == j).map_or(0.0, |p| val[p]);
    (0..w.ncols()).map(|j| diag(j).abs() / mass[j]).fold(0.0, f64::max)
}

/// Refuses a pencil whose matrix and masses disagree in size, a pair count outside
/// `1..n`, and a mass that is not positive and finite.
fn check_pencil(w: SparseColMatRef<'_, usize, f64>, mass: &[f64], count: usize) -> Result<(), BlockTriError> {
    let n = w.nrows();
    if w.ncols() != n || mass.len() != n {
        return Err(ShapeError::Pencil { n, cols: w.ncols(), masses: mass.len() }.into());
    }
    if count == 0 || count >= n {
        return Err(ShapeError::PairCount { count, n }.into());
    }
    if let Some(i) = mass.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(BlockTriError::NonFinite { row: i, col: i, value: mass[i] });
    }
    Ok(())
}

/// Where `W 1 = 0` (a Laplacian), the constant vector is the eigenvector of 0, known
/// exactly: returned M-normalised, to be locked (every Krylov vector kept M-orthogonal
/// to it) so that its theta = 1 / -sigma, by far the largest, does not set the
/// round-off of the others. Empty where `W 1 != 0`.
fn locked_constant(w: SparseColMatRef<'_, usize, f64>, mass: &[f64]) -> Vec<f64> {
    let n = w.nrows();
    let w_norm = one_norm(w);
    let null_constant = product(w, &vec![1.0; n]).iter().all(|x| x.abs() <= 1e-12 * w_norm);
    if null_constant {
        vec![1.0 / mass.iter().sum::<f64>().sqrt(); n]
    } else {
        Vec::new()
    }
}

/// The block Lanczos process on `T = (W - sigma M)^-1 M`, M-orthogonal: the basis V
/// (columns `0..len` in use, with room for the residual block) and `H = V^T M T V`
/// from the Gram-Schmidt coefficients.
struct Lanczos<'a> {
    factor: &'a DirectSolver,
    mass: &'a [f64],
    /// The locked vectors: the M-normalised constant where `W 1 = 0`, else none.
    locked: Vec<&'a [f64]>,
    basis: Mat<f64>,
    h: Mat<f64>,
    len: usize,
    /// The block size.
    p: usize,
    /// The basis size at which a cycle stops.
    m: usize,
    /// Solves with the factor so far.
    solves: usize,
    random: Box<dyn FnMut() -> f64>,
}

/// The Ritz pairs of one cycle: `theta` and `y` of the projection, the columns by
/// decreasing theta (the lowest lambda first) and each pair's coupling to the residual
/// block.
struct Ritz {
    theta: Vec<f64>,
    y: Mat<f64>,
    order: Vec<usize>,
    coupling: Mat<f64>,
}

impl Ritz {
    /// The residual in `T` of Ritz pair `c`, `|R E^T y_c|`.
    fn residual(&self, c: usize) -> f64 {
        (0..self.coupling.nrows()).map(|i| self.coupling[(i, c)].powi(2)).sum::<f64>().sqrt()
    }
}

impl<'a> Lanczos<'a> {
    /// The first block: a fixed pseudo-random start (xorshift), M-orthonormalised
    /// against the locked vector.
    fn new(factor: &'a DirectSolver, mass: &'a [f64], locked: &'a [f64], m: usize, p: usize) -> Self {
        let n = mass.len();
        let mut random: Box<dyn FnMut() -> f64> = Box::new(xorshift());
        let mut basis = Mat::<f64>::zeros(n, m + p);
        let start = Mat::<f64>::from_fn(n, p, |_, _| random());
        let locked: Vec<&[f64]> = if locked.is_empty() { Vec::new() } else { vec![locked] };
        let (_, _, q) = orthonormalise_block(basis.subcols(0, 0), &locked, mass, start, &mut random);
        basis.subcols_mut(0, p).copy_from(&q);
        Self { factor, mass, locked, basis, h: Mat::zeros(m, m), len: p, p, m, solves: 0, random }
    }

    /// Block Lanczos steps until the basis is full: `T V_j = V C + Q R`, the last Q
    /// (M-orthogonal to the whole basis) the residual block of `T V = V H + Q R E^T`.
    /// Returns that last `R`. `after_block` hears the solves so far after each block and
    /// may stop the process.
    fn fill(
        &mut self,
        after_block: &mut dyn FnMut(usize) -> Result<(), BlockTriError>,
    ) -> Result<Mat<f64>, BlockTriError> {
        let p = self.p;
        loop {
            let block = self.len - p;
            let tv = apply_block(self.factor, self.mass, self.basis.subcols(block, p))?;
            self.solves += p;
            after_block(self.solves)?;
            let (c, r, q) =
                orthonormalise_block(self.basis.subcols(0, self.len), &self.locked, self.mass, tv, &mut self.random);
            self.h.submatrix_mut(0, block, self.len, p).copy_from(&c);
            self.basis.subcols_mut(self.len, p).copy_from(&q);
            if self.len + p > self.m {
                return Ok(r);
            }
            self.h.submatrix_mut(self.len, block, p, p).copy_from(&r);
            self.len += p;
        }
    }

    /// Rayleigh-Ritz on the symmetrised projection; a Ritz pair's residual in T is
    /// `|R E^T y|`, `E^T y` the last block's rows of y.
    fn rayleigh_ritz(&self, residual_coupling: &Mat<f64>) -> Result<Ritz, BlockTriError> {
        let (len, h) = (self.len, &self.h);
        let hs = Mat::<f64>::from_fn(len, len, |i, j| 0.5 * (h[(i, j)] + h[(j, i)]));
        let evd = hs.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Kernel {
            step: "the Rayleigh-Ritz eigen decomposition",
            reason: format!("{e:?}"),
        })?;
        let theta: Vec<f64> = (0..len).map(|c| evd.S().column_vector()[c]).collect();
        let y = evd.U().to_owned();
        let coupling = residual_coupling * y.subrows(len - self.p, self.p);
        Ok(Ritz { theta, y, order: (0..len).rev().collect(), coupling })
    }

    /// Thick restart: the best `keep` Ritz vectors, then the residual block, H an
    /// arrowhead: `diag(theta)` bordered by `R E^T y`.
    fn thick_restart(&mut self, ritz: &Ritz, keep: usize) {
        let (p, len) = (self.p, self.len);
        self.h.fill(0.0);
        for (i, &c) in ritz.order[..keep].iter().enumerate() {
            self.h[(i, i)] = ritz.theta[c];
            for r in 0..p {
                self.h[(keep + r, i)] = ritz.coupling[(r, c)];
                self.h[(i, keep + r)] = ritz.coupling[(r, c)];
            }
        }
        let residual_block = self.basis.subcols(len, p).to_owned();
        let chosen = Mat::<f64>::from_fn(len, keep, |i, c| ritz.y[(i, ritz.order[c])]);
        restart_in_place(&mut self.basis, chosen.as_ref());
        self.basis.subcols_mut(keep, p).copy_from(&residual_block);
        self.len = keep + p;
    }

    /// The best `wider` Ritz vectors in place of the basis, the locked vector after
    /// them; and the solves made.
    fn into_ritz_vectors(self, ritz: &Ritz, wider: usize) -> (Mat<f64>, usize) {
        let chosen = Mat::<f64>::from_fn(self.len, wider, |i, c| ritz.y[(i, ritz.order[c])]);
        let mut basis = self.basis;
        restart_in_place(&mut basis, chosen.as_ref());
        if let Some(locked) = self.locked.first() {
            basis.col_as_slice_mut(wider).copy_from_slice(locked);
        }
        basis.truncate(basis.nrows(), wider + self.locked.len());
        (basis, self.solves)
    }
}

/// Vectors per Lanczos block: one sparse solve of 4 columns costs about 1.4 of one
/// column (the factor is read once), and the two halves of a block are solved side by
/// side; the Gram-Schmidt sweeps become matrix products.
const BLOCK: usize = 8;

/// `T X = A^-1 M X`, the columns solved in two halves side by side (each solve is
/// sequential) in place in the result. The split is fixed, so the result does not
/// depend on the thread count.
fn apply_block(factor: &DirectSolver, mass: &[f64], x: MatRef<'_, f64>) -> Result<Mat<f64>, BlockTriError> {
    let (n, p) = x.shape();
    let mut y = Mat::<f64>::from_fn(n, p, |i, j| mass[i] * x[(i, j)]);
    let (first, second) = y.as_mut().split_at_col_mut(p.div_ceil(2));
    let factor = factor.factor();
    rayon::join(|| factor.solve_in_place(first), || factor.solve_in_place(second));
    Ok(y)
}

/// Splits the block `w` along the `M`-orthonormal `basis` and across it:
/// `w = V C + Q R` with `Q` `M`-orthonormal and `M`-orthogonal to `V` and to `locked`;
/// returns `(C, R, Q)`. Block classical Gram-Schmidt twice (matrix products), then `Q`
/// from the eigendecomposition of the block's Gram matrix `G = U D U^T`
/// (`Q = W U D^-1/2`, `R = D^1/2 U^T`), all of it twice. A direction whose norm falls
/// below `1e-14` of the block's largest is an invariant subspace: it is replaced by a
/// fresh random one, its row of `R` zero.
pub(crate) fn orthonormalise_block(
    basis: MatRef<'_, f64>,
    locked: &[&[f64]],
    mass: &[f64],
    mut w: Mat<f64>,
    random: &mut impl FnMut() -> f64,
) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    let mut scratch = Mat::<f64>::zeros(w.nrows(), w.ncols());
    let (c, r) = orthonormalise_in_place(basis, locked, mass, w.as_mut(), scratch.as_mut(), random);
    (c, r, w)
}

/// Column `j` of `m`, whose rows are contiguous (every block here is a range of the
/// columns of an owned matrix).
fn column_mut<'a>(m: &'a mut MatMut<'_, f64>, j: usize) -> &'a mut [f64] {
    m.as_mut().col_mut(j).try_as_col_major_mut().expect("a block with contiguous rows").as_slice_mut()
}

/// [`orthonormalise_block`] with `w` turned into `Q` in place, `scratch` (of `w`'s
/// shape) its work space: `M W`, then `W U` (a block of LOBPCG's on 2 M rows is 250 MB,
/// mapped and faulted anew at each allocation); returns `(C, R)`.
pub(crate) fn orthonormalise_in_place(
    basis: MatRef<'_, f64>,
    locked: &[&[f64]],
    mass: &[f64],
    mut w: MatMut<'_, f64>,
    mut scratch: MatMut<'_, f64>,
    random: &mut impl FnMut() -> f64,
) -> (Mat<f64>, Mat<f64>) {
    let p = w.ncols();
    let len = basis.ncols();
    let mut c = Mat::<f64>::zeros(len, p);
    let mut r = Mat::<f64>::identity(p, p);
    let weigh = |scratch: &mut MatMut<'_, f64>, w: MatRef<'_, f64>| {
        for j in 0..p {
            let (out, col) = (column_mut(scratch, j), w.col(j));
            out.iter_mut().zip(col.iter()).zip(mass).for_each(|((o, x), m)| *o = m * x);
        }
    };
    let mut redo = false;
    for round in 0..2 {
        // Twice is enough against V; the second round's sweep only where the block was
        // ill-conditioned or a direction replaced (each amplifies what is left along V).
        let passes = if round == 0 { 2 } else { usize::from(redo) };
        for _pass in 0..passes {
            for j in 0..p {
                project_out(locked, mass, column_mut(&mut w, j));
            }
            if len > 0 {
                weigh(&mut scratch, w.as_ref());
                let d = basis.transpose() * scratch.as_ref();
                matmul(w.as_mut(), Accum::Add, basis, &d, -1.0, get_global_parallelism());
                c = &c + &d * &r;
            }
        }
        weigh(&mut scratch, w.as_ref());
        let g = w.as_ref().transpose() * scratch.as_ref();
        let g = Mat::<f64>::from_fn(p, p, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
        let Ok(evd) = g.self_adjoint_eigen(Side::Lower) else {
            // Not finite: no direction is kept.
            for j in 0..p {
                column_mut(&mut w, j).iter_mut().for_each(|q| *q = random());
            }
            return (c, Mat::zeros(p, p));
        };
        let (d, u) = (evd.S().column_vector(), evd.U());
        let largest = (0..p).map(|i| d[i]).fold(0.0, f64::max).sqrt();
        let smallest = (0..p).map(|i| d[i]).fold(f64::INFINITY, f64::min).max(0.0).sqrt();
        redo = smallest < 1e-3 * largest;
        matmul(scratch.as_mut(), Accum::Replace, w.as_ref(), u, 1.0, get_global_parallelism());
        let mut s = Mat::<f64>::zeros(p, p);
        for i in 0..p {
            let norm = d[i].max(0.0).sqrt();
            if norm > 1e-14 * largest {
                let wu = scratch.as_ref().col(i);
                column_mut(&mut w, i).iter_mut().zip(wu.iter()).for_each(|(q, x)| *q = x / norm);
                for j in 0..p {
                    s[(i, j)] = norm * u[(j, i)];
                }
            } else {
                column_mut(&mut w, i).iter_mut().for_each(|q| *q = random());
            }
        }
        r = &s * &r;
    }
    (c, r)
}

/// `A = W - sigma M`: `W`'s pattern with every diagonal entry present.
fn shifted(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    sigma: f64,
) -> Result<SparseColMat<usize, f64>, BlockTriError> {
    let n = w.nrows();
    let (col_ptr, row_idx, val) = (w.col_ptr(), w.row_idx(), w.val());
    let has_diagonal = |j: usize| row_idx[col_ptr[j]..col_ptr[j + 1]].contains(&j);
    if (0..n).all(has_diagonal) {
        // The common case: the same arrays, the diagonal shifted (no triplets to sort).
        let mut values = val[..col_ptr[n]].to_vec();
        for j in 0..n {
            let p = (col_ptr[j]..col_ptr[j + 1]).find(|&p| row_idx[p] == j).unwrap_or(col_ptr[j]);
            values[p] -= sigma * mass[j];
        }
        let symbolic = faer::sparse::SymbolicSparseColMat::new_unsorted_checked(
            n,
            n,
            col_ptr[..=n].to_vec(),
            None,
            row_idx[..col_ptr[n]].to_vec(),
        );
        return Ok(SparseColMat::new(symbolic, values));
    }
    let mut t = Vec::with_capacity(val.len() + n);
    for j in 0..n {
        for p in col_ptr[j]..col_ptr[j + 1] {
            t.push(Triplet::new(row_idx[p], j, val[p]));
        }
        t.push(Triplet::new(j, j, -sigma * mass[j]));
    }
    SparseColMat::try_new_from_triplets(n, n, &t)
        .map_err(|e| BlockTriError::Kernel { step: "the shifted matrix", reason: format!("{e:?}") })
}

/// `|W|_1`, the largest column sum of `|W_ij|`: the scale of the residuals.
fn one_norm(w: SparseColMatRef<'_, usize, f64>) -> f64 {
    let (col_ptr, val) = (w.col_ptr(), w.val());
    (0..w.ncols()).map(|j| val[col_ptr[j]..col_ptr[j + 1]].iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// `W v` for a symmetric `W` stored by columns: `(W v)_i = sum over column i of W_ji v_j`.
fn product(w: SparseColMatRef<'_, usize, f64>, v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; w.nrows()];
    product_into(w, v, &mut out);
    out
}

/// [`product`] into `out`.
fn product_into(w: SparseColMatRef<'_, usize, f64>, v: &[f64], out: &mut [f64]) {
    let (col_ptr, row_idx, val) = (w.col_ptr(), w.row_idx(), w.val());
    out.par_iter_mut()
        .enumerate()
        .for_each(|(i, o)| *o = (col_ptr[i]..col_ptr[i + 1]).map(|p| val[p] * v[row_idx[p]]).sum());
}

/// `V[:, ..keep] <- V[:, ..m] Y` (`Y` of `m x keep`) in place, chunk by chunk of rows
/// (a chunk's rows of the product depend on its rows of `V` only): no second copy of
/// the basis. Each chunk's product is sequential, so the result does not depend on the
/// thread count.
fn restart_in_place(basis: &mut Mat<f64>, y: MatRef<'_, f64>) {
    let (m, keep) = y.shape();
    basis.as_mut().par_row_chunks_mut(1024).for_each(|rows| {
        let mut product = Mat::<f64>::zeros(rows.nrows(), keep);
        matmul(product.as_mut(), Accum::Replace, rows.as_ref().subcols(0, m), y, 1.0, faer::Par::Seq);
        rows.subcols_mut(0, keep).copy_from(&product);
    });
}

/// Makes the columns of `y` `M`-orthonormal, spanning the same space, in place: with
/// `Z = M^1/2 Y` (each column first normalised), Cholesky QR twice (`G = Z^T Z = L L^T`,
/// `Z <- Z L^-T`, the second pass taking the first's round-off from `cond(G) eps` to
/// `eps`), then `Y = M^-1/2 Z`.
fn m_orthonormalise(y: &mut Mat<f64>, mass: &[f64]) -> Result<(), BlockTriError> {
    let k = y.ncols();
    let root: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    for j in 0..k {
        let col = y.col_as_slice_mut(j);
        col.iter_mut().zip(&root).for_each(|(v, r)| *v *= r);
        let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
        col.iter_mut().for_each(|v| *v /= norm);
    }
    for _ in 0..2 {
        let g = y.transpose() * &*y;
        let llt = g.llt(Side::Lower).map_err(|e| BlockTriError::Kernel {
            step: "the polish's Cholesky QR (a dependent span)",
            reason: format!("{e:?}"),
        })?;
        llt.L().solve_lower_triangular_in_place(y.as_mut().transpose_mut());
    }
    for j in 0..k {
        y.col_as_slice_mut(j).iter_mut().zip(&root).for_each(|(v, r)| *v /= r);
    }
    Ok(())
}

/// One step of subspace iteration on the Ritz vectors `x` (`X <- T X`, M-orthonormalised,
/// then Rayleigh-Ritz with `W` on their span): it removes from every pair the
/// components of the unwanted eigenvectors by `theta_next / theta_i`, and the Lanczos
/// vectors' round-off relative to the largest `theta` (a second step changed no
/// residual on horse-gallop's 100 pairs). Then the pairs, ascending, with
/// their residuals and the constant one flagged. Dense products throughout (BLAS 3).
/// `solves` counts the applications of `T` before it.
#[allow(clippy::too_many_arguments)]
fn polish(
    w: SparseColMatRef<'_, usize, f64>,
    mass: &[f64],
    factor: &DirectSolver,
    x: Mat<f64>,
    count: usize,
    sigma: f64,
    restarts: usize,
    solves: usize,
) -> Result<EigenPairs, BlockTriError> {
    let k = x.ncols();
    let mut y = apply_block(factor, mass, x.as_ref())?;
    drop(x);
    m_orthonormalise(&mut y, mass)?;
    let wy = columns_product(w, &y);
    let g = y.transpose() * &wy;
    drop(wy);
    let g = Mat::<f64>::from_fn(k, k, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
    let evd = g.self_adjoint_eigen(Side::Lower).map_err(|e| BlockTriError::Kernel {
        step: "the polish's Rayleigh-Ritz eigen decomposition",
        reason: format!("{e:?}"),
    })?;
    let (s, u) = (evd.S().column_vector(), evd.U());
    let x = &y * u;
    drop(y);
    let mut values: Vec<f64> = (0..k).map(|c| s[c]).collect();
    // The lowest `count` (Rayleigh-Ritz gives them ascending).
    let x = x.subcols(0, count).to_owned();
    values.truncate(count);
    // One column's W x at a time.
    let (residuals, constant) = residuals_and_constant(&x, &values, mass, one_norm(w), |v| product(w, v));
    // The polish applied T once to each of its `k` columns.
    Ok(EigenPairs {
        values,
        vectors: x,
        residuals,
        constant,
        shift: sigma,
        method: EigenMethod::ShiftInvertLanczos,
        restarts,
        solves: solves + k,
    })
}

/// Each pair's `|W phi - lambda M phi| / (|W|_1 |phi| + |lambda| |M phi|)`, `W phi` from
/// `apply`, and the index of the pair whose vector is constant (if any).
pub(crate) fn residuals_and_constant(
    x: &Mat<f64>,
    values: &[f64],
    mass: &[f64],
    w_norm: f64,
    apply: impl Fn(&[f64]) -> Vec<f64>,
) -> (Vec<f64>, Option<usize>) {
    let residuals = (0..values.len())
        .map(|j| {
            let (v, lambda) = (x.col_as_slice(j), values[j]);
            let r = apply(v).into_iter().zip(v).zip(mass).map(|((wv, x), m)| wv - lambda * (m * x));
            relative_residual(r, v, mass, lambda, w_norm)
        })
        .collect();
    let total_mass: f64 = mass.iter().sum();
    let constant = (0..values.len()).position(|j| {
        let along: f64 = x.col_as_slice(j).iter().zip(mass).map(|(a, m)| a * m).sum();
        (along.abs() / total_mass.sqrt() - 1.0).abs() < 1e-8
    });
    (residuals, constant)
}

/// `|r| / (|W|_1 |x| + |lambda| |M x|)` (Euclidean norms): the residual
/// `r = W x - lambda M x` of a pair relative to the sizes of its terms, as both
/// eigensolvers report it and LOBPCG's tolerance bounds it.
pub(crate) fn relative_residual(
    r: impl IntoIterator<Item = f64>,
    x: &[f64],
    mass: &[f64],
    lambda: f64,
    w_norm: f64,
) -> f64 {
    let (mut r2, mut x2, mut b2) = (0.0, 0.0, 0.0);
    for ((ri, xi), m) in r.into_iter().zip(x).zip(mass) {
        let mx = m * xi;
        r2 += ri * ri;
        x2 += xi * xi;
        b2 += mx * mx;
    }
    r2.sqrt() / (w_norm * x2.sqrt() + lambda.abs() * b2.sqrt()).max(f64::MIN_POSITIVE)
}

/// The fixed pseudo-random stream of the start vectors (xorshift, uniform in `[-0.5, 0.5)`).
pub(crate) fn xorshift() -> impl FnMut() -> f64 {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// `W Y`, column by column (each product parallel over rows).
fn columns_product(w: SparseColMatRef<'_, usize, f64>, y: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(y.nrows(), y.ncols());
    for j in 0..y.ncols() {
        product_into(w, y.col_as_slice(j), out.col_as_slice_mut(j));
    }
    out
}
