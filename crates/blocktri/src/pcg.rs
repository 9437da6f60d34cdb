//! Preconditioned conjugate gradients on a block-tridiagonal matrix, several
//! right-hand sides at once.

use crate::matrix::{copy_unless_sliced, has_sliced_columns};
use crate::scaling::{exponent, largest_magnitude, scale_by_power_of_two};
use crate::solver::check_solve_shapes;
use crate::{dot4, BlockTriError, BlockTridiagonal, BreakdownCause, SolveInfo, Solver};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Mat, MatMut, MatRef};
use rayon::prelude::*;
use std::sync::Mutex;

/// `z = M^-1 r` for a symmetric positive definite preconditioner `M`.
pub trait Preconditioner: Send + Sync {
    /// Applies `M^-1` to every column of `r`.
    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>);

    /// Its name in errors ("block Gauss-Seidel").
    fn name(&self) -> &'static str {
        "custom"
    }

    /// `z = M^-1 (r - c)`, with `c` given by block rows of `block_size`:
    /// `correction(k, column, r_k, out)` writes rows `k block_size..(k + 1) block_size`
    /// of `r - c`'s column `column` to `out`, from those of `r` (`r_k`). The default
    /// forms `r - c` in a copy; a preconditioner that reads `r` block by block (the
    /// frame smoothers) corrects as it reads, and needs no copy.
    fn apply_corrected(&self, r: MatRef<'_, f64>, block_size: usize, correction: &Correction<'_>, z: MatMut<'_, f64>) {
        apply_corrected_in_a_copy(self, r, block_size, correction, z);
    }

    /// [`Self::apply_corrected`], then `finish(k, z_k)` on each block `k` of `block_size`
    /// rows of the result, returning what it returns in block order. The default calls
    /// `finish` after the application; a frame smoother calls it on each block as soon as
    /// the block's rows are final, while they are in cache.
    fn apply_corrected_finishing(
        &self,
        r: MatRef<'_, f64>,
        block_size: usize,
        correction: &Correction<'_>,
        finish: &Finish<'_>,
        mut z: MatMut<'_, f64>,
    ) -> Vec<Vec<f64>> {
        self.apply_corrected(r, block_size, correction, z.rb_mut());
        finish_blocks(z.rb(), block_size, finish)
    }

    /// [`Self::apply_and_dot`] with a block-wise constant part of `z` left to the caller:
    /// it writes `w` and returns `r^T z` and the shift `t` with `z = w + Z t`
    /// ([`BlockShift`]), which conjugate gradients add in the pass that forms their next
    /// direction instead of in a pass of its own. The default writes `z` itself (no
    /// shift).
    fn apply_deferring(&self, r: MatRef<'_, f64>, w: MatMut<'_, f64>) -> (Vec<f64>, Option<BlockShift>) {
        (self.apply_and_dot(r, w), None)
    }

    /// [`Self::apply`], returning `r_c^T z_c` for each column `c` as well (the
    /// recurrence of conjugate gradients needs it next). The default sums after the
    /// application, over fixed chunks added in order; a preconditioner whose last pass
    /// writes `z` block by block may sum there, while the rows are in cache. Either way
    /// the sums are the same on any number of threads.
    fn apply_and_dot(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>) -> Vec<f64> {
        self.apply(r, z.rb_mut());
        let copies = (copy_unless_sliced(r), copy_unless_sliced(z.rb()));
        let r = copies.0.as_ref().map_or(r, |m| m.as_ref());
        let z = copies.1.as_ref().map_or(z.rb(), |m| m.as_ref());
        (0..r.ncols()).map(|c| dot(column(r, c), column(z, c))).collect()
    }
}

/// [`Preconditioner::apply_corrected`]'s default, for the overrides to fall back on:
/// `r - c` formed in a copy, `c` by block rows, then `M^-1` applied to it.
pub(crate) fn apply_corrected_in_a_copy<M: Preconditioner + ?Sized>(
    m: &M,
    r: MatRef<'_, f64>,
    block_size: usize,
    correction: &Correction<'_>,
    z: MatMut<'_, f64>,
) {
    // `r` read in place where its columns are slices; the correction writes every row.
    let copy = copy_unless_sliced(r);
    let r = copy.as_ref().map_or(r, |m| m.as_ref());
    let mut corrected = Mat::<f64>::zeros(r.nrows(), r.ncols());
    let size = block_size.max(1);
    for c in 0..corrected.ncols() {
        let rows = corrected.col_as_slice_mut(c).chunks_mut(size);
        for (k, (out, r_k)) in rows.zip(column(r, c).chunks(size)).enumerate() {
            correction(k, c, r_k, out);
        }
    }
    m.apply(corrected.as_ref(), z);
}

/// A correction of a preconditioner's input by block rows ([`Preconditioner::apply_corrected`]):
/// `(block, column, the block's rows of r, the corrected rows written)`.
pub type Correction<'a> = dyn Fn(usize, usize, &[f64], &mut [f64]) + Sync + 'a;

/// What is computed from each block of a preconditioner's output once it is final
/// ([`Preconditioner::apply_corrected_finishing`]): `(block, its rows of every column)`.
pub type Finish<'a> = dyn Fn(usize, MatRef<'_, f64>) -> Vec<f64> + Sync + 'a;

/// [`Preconditioner::apply_corrected_finishing`]'s `finish` on each block of `z`, in
/// parallel, the results in block order.
pub(crate) fn finish_blocks(z: MatRef<'_, f64>, block_size: usize, finish: &Finish<'_>) -> Vec<Vec<f64>> {
    let size = block_size.max(1);
    (0..z.nrows().div_ceil(size))
        .into_par_iter()
        .map(|k| {
            let start = k * size;
            finish(k, z.subrows(start, size.min(z.nrows() - start)))
        })
        .collect()
}

/// A block-wise constant vector `Z t` per column, `Z` the indicator columns of blocks of
/// `block_size` rows: `shift[k][c]` on block `k`'s rows of column `c`. It is the part of
/// `z = M^-1 r` that [`Preconditioner::apply_deferring`] leaves to its caller.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockShift {
    /// Rows per block.
    pub block_size: usize,
    /// `t[k][c]`.
    pub shift: Vec<Vec<f64>>,
}

/// No preconditioning (plain conjugate gradients).
#[derive(Debug, Clone, Copy, Default)]
pub struct IdentityPreconditioner;

impl Preconditioner for IdentityPreconditioner {
    fn apply(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>) {
        z.copy_from(r);
    }

    fn name(&self) -> &'static str {
        "identity"
    }
}

/// Stop rule of [`Pcg`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PcgOptions {
    /// Relative residual `|b - A x| / |b|` to reach in every column.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Where set, a column also stops once its residual is this fraction of the warm
    /// start's, `|b - A x| <= reduction |b - A x_0|` (an inexact solve for an outer
    /// iteration, the forcing term of inexact Newton methods).
    pub reduction: Option<f64>,
}

impl Default for PcgOptions {
    fn default() -> Self {
        Self { tolerance: 1e-10, max_iterations: 1000, reduction: None }
    }
}

/// Preconditioned conjugate gradients (Hestenes-Stiefel) for a symmetric positive
/// definite block-tridiagonal matrix. Each column runs its own recurrence; the matrix
/// product and the preconditioner act on all unfinished columns together. The
/// recurrence residual is confirmed by a true residual `b - A x` before stopping.
pub struct Pcg<P> {
    matrix: BlockTridiagonal,
    preconditioner: P,
    options: PcgOptions,
    /// The iterates' buffers, kept from one solve to the next (a solve that finds them
    /// taken, by another solve at the same time, makes its own).
    workspace: Mutex<Workspace>,
}

/// The `n x cols` buffers of a solve: `r`, `p`, the work vector, and `x` where the
/// caller's iterate does not have sliced columns (it is iterated in place otherwise).
struct Workspace {
    x: Mat<f64>,
    r: Mat<f64>,
    p: Mat<f64>,
    work: Mat<f64>,
}

impl Default for Workspace {
    fn default() -> Self {
        let empty = || Mat::zeros(0, 0);
        Self { x: empty(), r: empty(), p: empty(), work: empty() }
    }
}

impl Workspace {
    /// Every buffer `n x cols` (contents unspecified), `x` only if `with_x`.
    fn fit(&mut self, n: usize, cols: usize, with_x: bool) {
        let x = with_x.then_some(&mut self.x);
        for m in [&mut self.r, &mut self.p, &mut self.work].into_iter().chain(x) {
            if (m.nrows(), m.ncols()) != (n, cols) {
                *m = Mat::zeros(n, cols);
            }
        }
    }
}

impl<P: Preconditioner> Pcg<P> {
    /// A solver for `matrix` with the given preconditioner.
    pub fn new(matrix: BlockTridiagonal, preconditioner: P, options: PcgOptions) -> Self {
        Self { matrix, preconditioner, options, workspace: Mutex::new(Workspace::default()) }
    }

    /// The matrix.
    pub fn matrix(&self) -> &BlockTridiagonal {
        &self.matrix
    }

    /// The preconditioner.
    pub fn preconditioner(&self) -> &P {
        &self.preconditioner
    }

    /// The stop rule.
    pub fn options(&self) -> PcgOptions {
        self.options
    }

    /// Changes the stop rule.
    pub fn set_options(&mut self, options: PcgOptions) {
        self.options = options;
    }
}

/// Rows per task of the vector operations, which run in parallel: sums are taken over
/// these fixed chunks and the partial sums added in order, so every result is the same
/// on any number of threads.
const CHUNK: usize = 4096;

/// The per-chunk partial sums, added in chunk order.
fn ordered_sum(partials: Vec<f64>) -> f64 {
    partials.into_iter().sum()
}

/// `a^T b`: per chunk in [`dot4`]'s four interleaved partial sums (four independent
/// chains of additions, where one chain was bound by the latency of each addition).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    ordered_sum(a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)).map(|(a, b)| dot4(a, b)).collect())
}

/// The squared norm of column `c`.
fn norm2(m: &Mat<f64>, c: usize) -> f64 {
    dot(m.col_as_slice(c), m.col_as_slice(c))
}

fn norm(m: &Mat<f64>, c: usize) -> f64 {
    norm2(m, c).sqrt()
}

/// `x += s p` and `r -= s q`; returns the new `|r|^2` (one pass over the four vectors,
/// the squares summed per chunk as [`dot4`] sums them).
fn update(x: &mut [f64], r: &mut [f64], p: &[f64], q: &[f64], s: f64) -> f64 {
    let chunks = x.par_chunks_mut(CHUNK).zip(r.par_chunks_mut(CHUNK)).zip(p.par_chunks(CHUNK).zip(q.par_chunks(CHUNK)));
    ordered_sum(
        chunks
            .map(|((x, r), (p, q))| {
                // Four partial sums by `i mod 4`, then the tail: `dot4(r, r)` of the new `r`.
                let mut acc = [0.0; 4];
                let whole = r.len() / 4 * 4;
                let (x4, r4) = (x[..whole].chunks_exact_mut(4), r[..whole].chunks_exact_mut(4));
                for ((x4, r4), (p4, q4)) in x4.zip(r4).zip(p[..whole].chunks_exact(4).zip(q[..whole].chunks_exact(4))) {
                    for l in 0..4 {
                        x4[l] += s * p4[l];
                        r4[l] -= s * q4[l];
                        acc[l] += r4[l] * r4[l];
                    }
                }
                let mut tail = 0.0;
                for i in whole..r.len() {
                    x[i] += s * p[i];
                    r[i] -= s * q[i];
                    tail += r[i] * r[i];
                }
                (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
            })
            .collect(),
    )
}

/// The next search direction of one column, `p = z + beta p` (`p = z` for the first,
/// `beta` `None`), where `z = w`, or `z = w + Z t` given `(block_size, t)`: the
/// preconditioner's shift added here ([`Preconditioner::apply_deferring`]), each entry
/// `z_i = w_i + t_k` exactly as a pass of its own would form it.
fn direction(p: &mut [f64], w: &[f64], beta: Option<f64>, shift: Option<(usize, &[f64])>) {
    let rows = |p: &mut [f64], w: &[f64], t: f64| match beta {
        Some(beta) => p.iter_mut().zip(w).for_each(|(pi, wi)| *pi = (wi + t) + beta * *pi),
        None => p.iter_mut().zip(w).for_each(|(pi, wi)| *pi = wi + t),
    };
    let unshifted = |p: &mut [f64], w: &[f64]| match beta {
        Some(beta) => p.iter_mut().zip(w).for_each(|(pi, wi)| *pi = wi + beta * *pi),
        None => p.copy_from_slice(w),
    };
    if let Some((n, t)) = shift {
        assert_eq!(t.len(), p.len().div_ceil(n.max(1)), "one shift per block");
    }
    match shift {
        Some((n, t)) if n > 0 => {
            p.par_chunks_mut(n).zip(w.par_chunks(n)).zip(t.par_iter()).for_each(|((p, w), &t)| rows(p, w, t))
        }
        _ => p.par_chunks_mut(CHUNK).zip(w.par_chunks(CHUNK)).for_each(|(p, w)| unshifted(p, w)),
    }
}

impl BlockShift {
    /// Column `c`'s shifts, one per block, with the block size.
    fn column(&self, c: usize) -> (usize, Vec<f64>) {
        (self.block_size, self.shift.iter().map(|t| t[c]).collect())
    }
}

/// A right-hand side whose largest entry lies within `2^±SAFE_EXPONENT` is solved as
/// it is: the squares that the norms sum, and the recurrence's products, stay far
/// inside `f64`'s range (`2^±1022`). Beyond, they may not (docs/solvers.md, "Extreme
/// scales").
const SAFE_EXPONENT: i32 = 400;

/// `e` such that `2^e max_i |b_i|` lies in `[1, 2)` where that largest entry is finite,
/// nonzero and outside `2^-SAFE_EXPONENT .. 2^SAFE_EXPONENT`; else 0 (no scaling).
/// `squares` is `b^T b`: where it lies within `2^±2 SAFE_EXPONENT` (so does the
/// largest entry, to within `sqrt(n)`) no pass over `b` is needed. The largest entry is
/// the same on any number of threads.
fn scale_shift(b: &[f64], squares: f64) -> i32 {
    let safe = 2f64.powi(2 * SAFE_EXPONENT);
    if (1.0 / safe..=safe).contains(&squares) {
        return 0;
    }
    let largest = largest_magnitude(b);
    let e = exponent(largest);
    match largest.is_finite() && largest > 0.0 && e.abs() > SAFE_EXPONENT {
        true => -e,
        false => 0,
    }
}

/// Column `c` of `m`, whose rows are contiguous ([`Run::new`] sees to it).
fn column<'m>(m: MatRef<'m, f64>, c: usize) -> &'m [f64] {
    m.col(c).try_as_col_major().expect("contiguous rows").as_slice()
}

/// Column `c` of `m`, whose rows are contiguous, mutable.
fn column_mut(m: MatMut<'_, f64>, c: usize) -> &mut [f64] {
    m.col_mut(c).try_as_col_major_mut().expect("contiguous rows").as_slice_mut()
}

/// Whether `r^T M^-1 r` lets the recurrence go on: finite and positive.
fn rz_breakdown(value: f64) -> Option<BreakdownCause> {
    if !value.is_finite() {
        Some(BreakdownCause::PreconditionerNotFinite)
    } else if value <= 0.0 {
        Some(BreakdownCause::PreconditionerIndefinite)
    } else {
        None
    }
}

/// The state of one multi-column PCG solve: the iterates, their recurrences and which
/// columns are still running.
struct Run<'a> {
    matrix: &'a BlockTridiagonal,
    /// The right-hand sides, each column one slice.
    b: MatRef<'a, f64>,
    /// The iterate, its columns slices (the caller's, or the workspace's copy).
    x: MatMut<'a, f64>,
    /// The recurrence residual, and its squared column norms.
    r: &'a mut Mat<f64>,
    rr: Vec<f64>,
    /// The search directions.
    p: &'a mut Mat<f64>,
    /// One buffer for three vectors, each dead before the next is written: `A p` in
    /// [`Run::step`], the true residual `b - A x` in [`Run::confirm`], `z = M^-1 r` in
    /// [`Run::next_direction`].
    work: &'a mut Mat<f64>,
    /// Whether `work` holds the true residual of the current `x`.
    true_r_current: bool,
    rz: Vec<f64>,
    b_norm: Vec<f64>,
    /// Per column, the residual norm to reach: `max(tol |b|, reduction |r_0|)`.
    target: Vec<f64>,
    active: Vec<bool>,
    /// The first breakdown, `(iteration, cause)`; its column stops with its last
    /// finite iterate.
    breakdown: Option<(usize, BreakdownCause)>,
}

impl<'a> Run<'a> {
    /// Starts from the warm start in `x` (whose columns are slices), `r`, `p` and
    /// `work` buffers of its shape: its residual, the targets, and zero right-hand sides
    /// solved at once (`x = 0`).
    fn new(
        matrix: &'a BlockTridiagonal,
        (b, b_norm): (MatRef<'a, f64>, Vec<f64>),
        x: MatMut<'a, f64>,
        options: &PcgOptions,
        [r, p, work]: [&'a mut Mat<f64>; 3],
    ) -> Self {
        let cols = b.ncols();
        let mut run = Run {
            matrix,
            x,
            r,
            rr: vec![0.0; cols],
            p,
            work,
            true_r_current: false,
            rz: vec![0.0; cols],
            target: Vec::new(),
            active: Vec::new(),
            breakdown: None,
            b,
            b_norm,
        };
        if (0..cols).all(|c| column(run.x.rb(), c).iter().all(|&v| v == 0.0)) {
            run.r.copy_from(run.b); // a cold start: A 0 = 0, no product
        } else {
            run.matrix.residual(run.b, run.x.rb(), run.r.as_mut());
        }
        run.rr = (0..cols).map(|c| norm2(run.r, c)).collect();
        let tol = options.tolerance;
        run.target = (0..cols)
            .map(|c| {
                let by_rhs = if run.b_norm[c] == 0.0 { tol } else { tol * run.b_norm[c] };
                by_rhs.max(options.reduction.map_or(0.0, |f| f * run.rr[c].sqrt()))
            })
            .collect();
        run.active = (0..cols).map(|c| !run.recurrence_done(c)).collect();
        for c in 0..cols {
            if run.b_norm[c] == 0.0 {
                column_mut(run.x.rb_mut(), c).fill(0.0);
                run.r.col_as_slice_mut(c).fill(0.0);
                run.rr[c] = 0.0;
                run.active[c] = false;
            }
        }
        run
    }

    fn cols(&self) -> usize {
        self.b.ncols()
    }

    fn any_active(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    fn done(&self, r: &Mat<f64>, c: usize) -> bool {
        norm(r, c) <= self.target[c]
    }

    /// Whether column `c`'s recurrence residual has reached its target.
    fn recurrence_done(&self, c: usize) -> bool {
        self.rr[c].sqrt() <= self.target[c]
    }

    /// Records a breakdown of column `c` (the first one is reported) and stops it.
    fn stop(&mut self, c: usize, iteration: usize, cause: BreakdownCause) {
        self.breakdown = self.breakdown.or(Some((iteration, cause)));
        self.active[c] = false;
    }

    /// `z = M^-1 r` and the first directions `p = z`.
    fn first_direction(&mut self, preconditioner: &impl Preconditioner) {
        let (rz, shift) = if self.any_active() {
            preconditioner.apply_deferring(self.r.as_ref(), self.work.as_mut())
        } else {
            self.work.fill(0.0); // a reused buffer: no earlier solve's values
            (vec![0.0; self.cols()], None)
        };
        self.rz = rz;
        self.true_r_current = false;
        for c in 0..self.cols() {
            let t = shift.as_ref().map(|s| s.column(c));
            direction(
                self.p.col_as_slice_mut(c),
                self.work.col_as_slice(c),
                None,
                t.as_ref().map(|(n, t)| (*n, &t[..])),
            );
        }
        for c in 0..self.cols() {
            if let Some(cause) = rz_breakdown(self.rz[c]).filter(|_| self.active[c]) {
                self.stop(c, 0, cause);
            }
        }
    }

    /// `x += a p`, `r -= a A p` with `a = r^T z / p^T A p`, for every running column.
    fn step(&mut self, iteration: usize) {
        self.true_r_current = false;
        let pap = self.matrix.apply_and_dot(self.p.as_ref(), self.work.as_mut());
        for (c, &pap) in pap.iter().enumerate() {
            if !self.active[c] {
                continue;
            }
            let step = self.rz[c] / pap;
            if !(pap > 0.0 && step.is_finite()) {
                self.stop(c, iteration, BreakdownCause::MatrixIndefinite);
                continue;
            }
            let (x, r) = (column_mut(self.x.rb_mut(), c), self.r.col_as_slice_mut(c));
            self.rr[c] = update(x, r, self.p.col_as_slice(c), self.work.col_as_slice(c), step);
        }
    }

    /// Stops the columns whose recurrence residual has converged, once the true
    /// residual confirms it (guards against drift).
    fn confirm(&mut self) {
        if !(0..self.cols()).any(|c| self.active[c] && self.recurrence_done(c)) {
            return;
        }
        self.matrix.residual(self.b, self.x.rb(), self.work.as_mut());
        self.true_r_current = true;
        for c in 0..self.cols() {
            if self.active[c] && self.recurrence_done(c) && self.done(self.work, c) {
                self.active[c] = false;
            }
        }
    }

    /// `z = M^-1 r`, `p = z + (r^T z / r_old^T z_old) p` for the running columns.
    fn next_direction(&mut self, preconditioner: &impl Preconditioner, iteration: usize) {
        let (rz, shift) = preconditioner.apply_deferring(self.r.as_ref(), self.work.as_mut());
        self.true_r_current = false;
        for (c, &rz_new) in rz.iter().enumerate() {
            if !self.active[c] {
                continue;
            }
            if let Some(cause) = rz_breakdown(rz_new) {
                self.stop(c, iteration, cause);
                continue;
            }
            let beta = rz_new / self.rz[c];
            self.rz[c] = rz_new;
            let t = shift.as_ref().map(|s| s.column(c));
            let t = t.as_ref().map(|(n, t)| (*n, &t[..]));
            direction(self.p.col_as_slice_mut(c), self.work.col_as_slice(c), Some(beta), t);
        }
    }

    /// The true residual of the final `x` (the last confirmation's, if `x` has not
    /// moved since) and the largest relative residual over the columns. `x` is finite
    /// (no non-finite step is taken), and so is its residual.
    fn finish(&mut self) -> f64 {
        if self.true_r_current {
            std::mem::swap(self.r, self.work);
        } else {
            self.matrix.residual(self.b, self.x.rb(), self.r.as_mut());
        }
        let rel = |c: usize| {
            let r = norm(self.r, c);
            if self.b_norm[c] == 0.0 {
                r
            } else {
                r / self.b_norm[c]
            }
        };
        (0..self.cols()).map(rel).fold(0.0, f64::max)
    }
}

impl<P: Preconditioner> Solver for Pcg<P> {
    fn dim(&self) -> usize {
        self.matrix.dim()
    }

    fn solve(&self, b: MatRef<'_, f64>, mut x_out: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        check_solve_shapes(self.dim(), b, &x_out)?;
        // Read in place where its columns are slices, else copied; a column of extreme
        // scale is solved scaled by a power of two (in a copy).
        let copy = copy_unless_sliced(b);
        let b = copy.as_ref().map_or(b, |m| m.as_ref());
        let squares: Vec<f64> = (0..b.ncols()).map(|c| dot(column(b, c), column(b, c))).collect();
        let shifts: Vec<i32> = squares.iter().enumerate().map(|(c, &sq)| scale_shift(column(b, c), sq)).collect();
        let scaled = shifts.iter().any(|&e| e != 0).then(|| {
            let mut m = b.to_owned();
            for (c, &e) in shifts.iter().enumerate() {
                scale_by_power_of_two(m.col_as_slice_mut(c), e);
            }
            m
        });
        let b = scaled.as_ref().map_or(b, |m| m.as_ref());
        let b_norm: Vec<f64> = (0..b.ncols())
            .map(|c| if shifts[c] == 0 { squares[c] } else { dot(column(b, c), column(b, c)) }.sqrt())
            .collect();
        // The kept buffers, or new ones where another solve holds them; `x_out` is
        // iterated in place where its columns are slices.
        let mut ws = self.workspace.try_lock().map(|mut w| std::mem::take(&mut *w)).unwrap_or_default();
        let in_place = has_sliced_columns(x_out.rb());
        ws.fit(b.nrows(), b.ncols(), !in_place);
        let Workspace { x: x_copy, r, p, work } = &mut ws;
        let mut x = if in_place {
            x_out.rb_mut()
        } else {
            x_copy.copy_from(x_out.rb());
            x_copy.as_mut()
        };
        for (c, &e) in shifts.iter().enumerate().filter(|(_, &e)| e != 0) {
            let x = column_mut(x.rb_mut(), c);
            scale_by_power_of_two(x, e);
            if x.iter().any(|v| !v.is_finite()) {
                x.fill(0.0); // a warm start too large for the scale: start cold
            }
        }
        let mut run = Run::new(&self.matrix, (b, b_norm), x, &self.options, [r, p, work]);
        run.first_direction(&self.preconditioner);
        let mut iterations = 0;
        while run.any_active() && iterations < self.options.max_iterations {
            iterations += 1;
            run.step(iterations);
            run.confirm();
            if !run.any_active() {
                break; // no preconditioner application after the last step
            }
            run.next_direction(&self.preconditioner, iterations);
        }
        let worst = run.finish();
        let (preconditioner, tolerance) = (self.preconditioner.name(), self.options.tolerance);
        let converged = (0..run.cols()).all(|c| run.done(run.r, c));
        let breakdown = run.breakdown;
        drop(run);
        let mut unscaled = Ok(());
        let mut x = if in_place { x_out.rb_mut() } else { ws.x.as_mut() };
        for (c, &e) in shifts.iter().enumerate().filter(|(_, &e)| e != 0) {
            let x = column_mut(x.rb_mut(), c);
            scale_by_power_of_two(x, -e);
            if let Some(row) = x.iter().position(|v| !v.is_finite()).filter(|_| unscaled.is_ok()) {
                // The solution itself lies beyond f64's range.
                unscaled = Err(BlockTriError::NonFinite { row, col: c, value: x[row] });
            }
        }
        if !in_place {
            x_out.copy_from(&ws.x);
        }
        if let Ok(mut kept) = self.workspace.try_lock() {
            *kept = ws;
        }
        unscaled?;
        if converged {
            return Ok(SolveInfo { iterations, relative_residual: Some(worst), direct_fallback: false });
        }
        Err(match breakdown {
            Some((iteration, cause)) => {
                BlockTriError::Breakdown { preconditioner, iteration, cause, residual: worst, tolerance }
            }
            None => BlockTriError::NotConverged { preconditioner, iterations, residual: worst, tolerance },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::grid_in_time;
    use crate::{BlockGaussSeidel, SweepOrder, TwoLevel};

    /// `update` moves `x` and `r` entry by entry and returns the new `|r|^2` summed as
    /// `dot` sums it (chunk by chunk in `dot4`'s order), on lengths around the chunks'
    /// and the partial sums' boundaries.
    #[test]
    fn the_fused_update_is_the_update_then_dot() {
        for n in [0, 3, 4, 9, CHUNK, 2 * CHUNK + 7] {
            let v = |seed: usize| -> Vec<f64> { (0..n).map(|i| ((i * 7 + seed) % 13) as f64 / 3.0 - 2.0).collect() };
            let (mut x, mut r, p, q, s) = (v(1), v(2), v(3), v(4), 0.37);
            let (mut x_ref, mut r_ref) = (x.clone(), r.clone());
            for i in 0..n {
                x_ref[i] += s * p[i];
                r_ref[i] -= s * q[i];
            }
            let rr = update(&mut x, &mut r, &p, &q, s);
            assert_eq!((x, r.clone()), (x_ref, r_ref));
            assert_eq!(rr.to_bits(), dot(&r, &r).to_bits(), "n = {n}");
            let by_chunks: f64 = r.chunks(CHUNK).map(|c| dot4(c, c)).sum();
            assert_eq!(rr.to_bits(), by_chunks.to_bits());
        }
    }

    /// Right-hand sides whose squared norms overflow or underflow (entries near 1e170
    /// and 1e-170, and 2^±1000, within `f64`'s range) give the unscaled solution,
    /// scaled, bit for bit: the solve is linear, and a power of two leaves every
    /// operation of the recurrence exact. Before they were solved scaled, the large ones
    /// stopped at once at their zero warm start (an infinite target) and the small ones
    /// returned zero (a zero norm, read as a zero right-hand side), all reported
    /// converged.
    #[test]
    fn right_hand_sides_of_extreme_scale_are_solved() {
        let a = grid_in_time(6, 5, 1.0, 1e-3).unwrap();
        let n = a.dim();
        let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
        let pcg = Pcg::new(a, pre, PcgOptions { tolerance: 1e-10, max_iterations: 500, reduction: None });
        let b = Mat::<f64>::from_fn(n, 2, |i, c| ((i * 7 + c * 5) % 11) as f64 - 5.0);
        let (reference, _) = pcg.solve_new(b.as_ref()).unwrap();
        for power in [565, -565, 1000, -1000] {
            let s = 2f64.powi(power);
            let (x, info) = pcg.solve_new((&b * faer::Scale(s)).as_ref()).unwrap();
            assert!(info.relative_residual.unwrap() <= 1e-10, "2^{power}: {info:?}");
            for c in 0..2 {
                for i in 0..n {
                    let (got, want) = (x[(i, c)] / s, reference[(i, c)]);
                    assert_eq!(got.to_bits(), want.to_bits(), "2^{power}, row {i}: {got} against {want}");
                }
            }
        }
    }

    /// The shift brings the largest entry into `[1, 2)`, and only outside the safe
    /// range.
    #[test]
    fn shifts() {
        let shift = |b: &[f64]| scale_shift(b, dot(b, b));
        for v in [1.0, -3.0, 2f64.powi(400), 2f64.powi(-400), 0.0] {
            assert_eq!(shift(&[0.5, v]), 0, "{v:e}");
        }
        for v in [2f64.powi(401) * 1.5, -1e-300, 5e-324, f64::MAX] {
            let mut b = vec![v * 0.25, v];
            let e = shift(&b);
            scale_by_power_of_two(&mut b, e);
            assert!((1.0..2.0).contains(&b[1].abs()), "{v:e} -> {}", b[1]);
        }
        assert_eq!(shift(&[f64::INFINITY, 1e300]), 0);
        // Within the range, and a square sum within it, nothing is read: the sum decides.
        assert_eq!(scale_shift(&[1e300], 1.0), 0);
    }

    /// A solver whose buffers were left by earlier solves of other shapes and values
    /// (4 columns, then 1, then 3 from a warm start, then a zero right-hand side) gives
    /// each solve the bits a solver fresh from `new` gives it.
    #[test]
    fn kept_buffers_change_no_solve() {
        let a = grid_in_time(6, 5, 1.0, 1e-3).unwrap();
        let n = a.dim();
        let pcg = || {
            let pre = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
            Pcg::new(a.clone(), pre, PcgOptions { tolerance: 1e-9, max_iterations: 500, reduction: None })
        };
        let reused = pcg();
        let rhs =
            |cols: usize, seed: usize| Mat::<f64>::from_fn(n, cols, |i, c| ((i * 7 + c * 5 + seed) % 11) as f64 - 5.0);
        let cases = [
            (rhs(4, 0), Mat::<f64>::zeros(n, 4)),
            (rhs(1, 3), Mat::<f64>::zeros(n, 1)),
            (rhs(3, 1), Mat::<f64>::from_fn(n, 3, |i, c| 0.1 * ((i + c) % 3) as f64)),
            (Mat::<f64>::zeros(n, 2), Mat::<f64>::from_fn(n, 2, |i, _| i as f64)),
        ];
        for (b, start) in &cases {
            let (mut kept, mut fresh) = (start.clone(), start.clone());
            let info = reused.solve(b.as_ref(), kept.as_mut()).unwrap();
            let fresh_info = pcg().solve(b.as_ref(), fresh.as_mut()).unwrap();
            assert_eq!(info, fresh_info);
            for c in 0..b.ncols() {
                for i in 0..n {
                    assert_eq!(kept[(i, c)].to_bits(), fresh[(i, c)].to_bits(), "row {i} column {c}");
                }
            }
        }
    }
}
