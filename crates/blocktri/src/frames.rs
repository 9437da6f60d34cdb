//! Preconditioners from exact per-frame (per-block) factorisations: block-Jacobi and
//! block symmetric Gauss-Seidel over frames.

use crate::pcg::{apply_corrected_in_a_copy, finish_blocks, Correction, Finish};
use crate::{
    memory, BlockTriError, BlockTridiagonal, CholeskyFactor, CholeskySymbolic, Factorisation, InterleavedCholesky,
    Ordering, Precision, Preconditioner, ShapeError,
};
use faer::reborrow::{IntoConst, Reborrow, ReborrowMut};
use faer::{ColRef, MatMut, MatRef};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};
use std::sync::Arc;

/// Sparse Cholesky factors of every diagonal block `L^(k)`, computed once, in
/// parallel over blocks. Blocks with one pattern share one symbolic analysis.
/// Each is factorised simplicial or supernodal as faer's flop-ratio rule chooses
/// (supernodal halves the 10,242-vertex frames' factorisation) and kept interleaved
/// for the solves ([`InterleavedCholesky`]: four columns per pass over the factor), in
/// [`Precision::Single`] (with 16-bit row indices where a frame allows): the frame
/// solves stream the factors from memory, and half the bytes per entry made the PCG
/// solves about a fifth faster with the same iterations. Each frame solve is then the
/// exact inverse of a symmetric positive definite matrix within single precision's
/// rounding of the frame block, so the preconditioners stay symmetric positive
/// definite (docs/solvers.md).
#[derive(Debug, Clone)]
pub struct FrameFactors {
    block_size: usize,
    off_diagonal: Vec<Arc<[f64]>>,
    factors: Vec<FrameFactor>,
}

#[derive(Debug, Clone)]
enum FrameFactor {
    Interleaved(InterleavedCholesky),
    /// A factor too large for 32-bit indices.
    Faer(CholeskyFactor),
}

impl FrameFactors {
    /// Factorises every diagonal block, ordered by [`Ordering::LeastFill`]: a frame
    /// solve streams its factor, so fewer entries are faster solves.
    pub fn new(a: &BlockTridiagonal) -> Result<Self, BlockTriError> {
        Self::with_ordering(a, &Ordering::LeastFill)
    }

    /// Factorises every diagonal block with the given ordering.
    pub fn with_ordering(a: &BlockTridiagonal, ordering: &Ordering) -> Result<Self, BlockTriError> {
        if *ordering == Ordering::LeastFill {
            return Self::least_fill(a);
        }
        let first = CholeskySymbolic::analyse(a.diagonal_block(0).symbolic(), ordering, Factorisation::Auto)?;
        Self::with_symbolic(a, &first, ordering)
    }

    /// [`Ordering::LeastFill`] with the wait for METIS put to use: AMD's analysis takes a
    /// fifth of METIS's time, so while METIS runs, the frames are factorised in AMD's
    /// order one after another. If AMD fills less they are kept and the rest follow in
    /// parallel; if not, they are dropped. On 2 threads: horse-gallop's frames keep AMD
    /// with 4-5 of 19 done by then (set-up 13-15 ms sooner); the ellipsoid's keep nested
    /// dissection, 2-3 dropped.
    fn least_fill(a: &BlockTridiagonal) -> Result<Self, BlockTriError> {
        let pattern = a.diagonal_block(0).symbolic();
        let nd_done = AtomicBool::new(false);
        let (nd, amd) = rayon::join(
            || {
                let nd = CholeskySymbolic::analyse(pattern, &Ordering::NestedDissection, Factorisation::Auto);
                nd_done.store(true, AtomicOrdering::Release);
                nd
            },
            || {
                let amd = CholeskySymbolic::analyse(pattern, &Ordering::Amd, Factorisation::Auto)?;
                let mut early = Vec::new();
                while early.len() < a.num_blocks() && !nd_done.load(AtomicOrdering::Acquire) {
                    // A frame that fails ends the early run; its error is the one to report
                    // if AMD is kept (the lowest failing frame, as the frames run in order).
                    let factor = factor_frame(a, early.len(), &amd, &Ordering::LeastFill);
                    let failed = factor.is_err();
                    early.push(factor);
                    if failed {
                        break;
                    }
                }
                Ok::<_, BlockTriError>((amd, early))
            },
        );
        let (nd, (amd, early)) = (nd?, amd?);
        if !amd.fills_less_than(&nd) {
            drop(early);
            return Self::with_symbolic(a, &nd, &Ordering::LeastFill);
        }
        Self::ensure_room(&amd, a.num_blocks())?;
        let mut factors = early.into_iter().collect::<Result<Vec<_>, _>>()?;
        let rest = (factors.len()..a.num_blocks())
            .into_par_iter()
            .map(|k| factor_frame(a, k, &amd, &Ordering::LeastFill))
            .collect::<Result<Vec<_>, _>>()?;
        factors.extend(rest);
        Ok(Self::from_parts(a, factors))
    }

    /// Factorises every diagonal block, reusing `symbolic` (an analysis of a block
    /// pattern, e.g. of another matrix's blocks: the symbolic/numeric split) for every
    /// block with that pattern and analysing the others with `ordering`.
    pub fn with_symbolic(
        a: &BlockTridiagonal,
        symbolic: &CholeskySymbolic,
        ordering: &Ordering,
    ) -> Result<Self, BlockTriError> {
        Self::ensure_room(symbolic, a.num_blocks())?;
        let factors = (0..a.num_blocks())
            .into_par_iter()
            .map(|k| factor_frame(a, k, symbolic, ordering))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::from_parts(a, factors))
    }

    /// Refuses ([`BlockTriError::OutOfMemory`]) the factors of `frames` blocks analysed
    /// as `symbolic` where they would not fit in the memory available: every frame's
    /// kept copy (at most 8 bytes an entry, its single-precision value and its row
    /// index, and 16 a row) and one double-precision factorisation in flight per thread.
    /// [`Self::with_symbolic`] checks its own blocks; a caller that builds several sets
    /// of factors at once can check all their frames together first.
    pub fn ensure_room(symbolic: &CholeskySymbolic, frames: usize) -> Result<(), BlockTriError> {
        let (n, entries) = (symbolic.dim(), symbolic.factor_nnz());
        let kept = memory::times(entries, 8).saturating_add(memory::times(n, 16));
        let in_flight = symbolic.factorisation_bytes().saturating_mul(rayon::current_num_threads() as u64);
        memory::ensure(kept.saturating_mul(frames as u64).saturating_add(in_flight), || {
            format!("the factors of {frames} frames of {n} unknowns (about {entries} entries each)")
        })
    }

    /// The factors, each interleaved one sharing the structure of the one before it
    /// where the two are equal ([`InterleavedCholesky::share_structure`]).
    fn from_parts(a: &BlockTridiagonal, mut factors: Vec<FrameFactor>) -> Self {
        for k in 1..factors.len() {
            let (before, after) = factors.split_at_mut(k);
            if let (FrameFactor::Interleaved(prev), FrameFactor::Interleaved(this)) = (&before[k - 1], &mut after[0]) {
                this.share_structure(prev);
            }
        }
        let off_diagonal = (0..a.num_blocks() - 1).map(|k| a.shared_off_diagonal(k)).collect();
        Self { block_size: a.block_size(), off_diagonal, factors }
    }

    /// Number of blocks.
    pub fn num_blocks(&self) -> usize {
        self.factors.len()
    }

    /// A frame smoother `m`'s corrected application, and with `finish` its blocks'
    /// results: by `run` (`m`'s own passes, which correct each frame's rows as they
    /// read them and finish each frame when it is final) where the correction's blocks
    /// are these frames; else as the trait's defaults do, `r - c` formed in a copy and
    /// then every block finished.
    #[allow(clippy::too_many_arguments)]
    fn corrected<M: Preconditioner>(
        &self,
        m: &M,
        r: MatRef<'_, f64>,
        block_size: usize,
        correction: &Correction<'_>,
        finish: Option<&Finish<'_>>,
        mut z: MatMut<'_, f64>,
        run: impl FnOnce(MatRef<'_, f64>, MatMut<'_, f64>, Option<&Correction<'_>>, Option<&Finish<'_>>) -> Vec<Vec<f64>>,
    ) -> Vec<Vec<f64>> {
        if block_size == self.block_size {
            return run(r, z, Some(correction), finish);
        }
        apply_corrected_in_a_copy(m, r, block_size, correction, z.rb_mut());
        finish.map_or_else(Vec::new, |f| finish_blocks(z.rb(), block_size, f))
    }

    /// For each block `k` in `blocks` (in parallel):
    /// `z_k = (L^(k))^-1 (r_k - D^(k-1) z_(k-1) - D^(k) z_(k+1))`, the neighbours'
    /// terms taken from `z` where `couple` says so. A coupled neighbour of a block in
    /// `blocks` must not be in `blocks` itself (each phase of the sweeps is so), which
    /// lets every block be written in place while its neighbours are read.
    /// With `finish`, each solved block's rows are then given to it, and its results
    /// returned with the block's index.
    #[allow(clippy::too_many_arguments)]
    fn solve_blocks(
        &self,
        blocks: &[usize],
        r: MatRef<'_, f64>,
        z: MatMut<'_, f64>,
        couple_prev: bool,
        couple_next: bool,
        correction: Option<&Correction<'_>>,
        finish: Option<&Finish<'_>>,
    ) -> Vec<(usize, Vec<f64>)> {
        let n = self.block_size;
        let k_count = self.num_blocks();
        let mut written = vec![false; k_count];
        for &k in blocks {
            written[k] = true;
        }
        // Disjoint row blocks of z: the written ones mutable, the others shared.
        let mut targets: Vec<(usize, MatMut<'_, f64>)> = Vec::with_capacity(blocks.len());
        let mut read: Vec<Option<MatRef<'_, f64>>> = Vec::with_capacity(k_count);
        let mut rest = z;
        for (k, &w) in written.iter().enumerate() {
            let rows = rest.nrows();
            let (head, tail) = rest.split_at_row_mut(n.min(rows));
            rest = tail;
            if w {
                read.push(None);
                targets.push((k, head));
            } else {
                read.push(Some(head.into_const()));
            }
        }
        // Invariant: a phase writes frames whose coupled neighbours it only reads (red-black
        // colours, or one frame at a time), so every neighbour asked for is a read one.
        let neighbour = |k: usize| read[k].expect("a coupled neighbour is not written in the same phase");
        let finished = targets.into_par_iter().filter_map(|(k, mut zk)| {
            let prev = (couple_prev && k > 0).then(|| (neighbour(k - 1), &*self.off_diagonal[k - 1]));
            let next = (couple_next && k + 1 < k_count).then(|| (neighbour(k + 1), &*self.off_diagonal[k]));
            let rk = r.subrows(k * n, n);
            for c in 0..zk.ncols() {
                let terms = [prev, next].map(|t| t.map(|(zn, d)| (zn.col(c), d)));
                let r_rows = rk.col(c);
                let copied: Vec<f64>;
                let r_rows = match r_rows.try_as_col_major() {
                    Some(rows) => rows.as_slice(),
                    None => {
                        copied = r_rows.iter().copied().collect();
                        &copied
                    }
                };
                let rhs = |rows: &mut [f64]| {
                    match correction {
                        Some(correct) => correct(k, c, r_rows, rows),
                        None => rows.copy_from_slice(r_rows),
                    }
                    subtract_couplings(rows, terms);
                };
                let mut column = zk.rb_mut().col_mut(c);
                match column.rb_mut().try_as_col_major_mut() {
                    Some(rows) => rhs(rows.as_slice_mut()),
                    None => {
                        let mut rows = vec![0.0; n];
                        rhs(&mut rows);
                        column.iter_mut().zip(rows).for_each(|(z, v)| *z = v);
                    }
                }
            }
            self.factors[k].solve_in_place(zk.rb_mut());
            finish.map(|f| (k, f(k, zk.rb())))
        });
        finished.collect()
    }
}

/// One column of a frame solve's right-hand side, the neighbours' terms taken in one
/// pass over its rows: `z = (z - D^(k-1) z_(k-1)) - D^(k) z_(k+1)`, each term `(z_j, d)`
/// where given (`d` the diagonal of the coupling block), `z` holding `r_k` (corrected).
fn subtract_couplings(z: &mut [f64], terms: [Option<(ColRef<'_, f64>, &[f64])>; 2]) {
    fn slice<'a>(c: ColRef<'a, f64>) -> Option<&'a [f64]> {
        c.try_as_col_major().map(|c| c.as_slice())
    }
    let n = z.len();
    let neighbours: Option<Vec<(&[f64], &[f64])>> =
        terms.iter().flatten().map(|&(zj, d)| slice(zj).map(|zj| (&zj[..n], &d[..n]))).collect();
    match neighbours.as_deref() {
        Some([]) => {}
        Some([(a, da)]) => {
            for ((z, a), da) in z.iter_mut().zip(*a).zip(*da) {
                *z -= da * a;
            }
        }
        Some([(a, da), (b, db)]) => {
            for (((z, (a, da)), b), db) in z.iter_mut().zip(a.iter().zip(*da)).zip(*b).zip(*db) {
                *z = (*z - da * a) - db * b;
            }
        }
        // Rows apart in memory: entry by entry.
        _ => {
            for (i, z) in z.iter_mut().enumerate() {
                *z = terms.iter().flatten().fold(*z, |v, (zj, d)| v - d[i] * zj[i]);
            }
        }
    }
}

/// Per-block results ([`Finish`]) given with their blocks' indices, in block order.
fn in_order(k_count: usize, results: impl IntoIterator<Item = (usize, Vec<f64>)>) -> Vec<Vec<f64>> {
    let mut ordered = vec![Vec::new(); k_count];
    for (k, result) in results {
        ordered[k] = result;
    }
    ordered
}

/// The factor of diagonal block `k`: with `symbolic` where the block has its pattern,
/// else with its own analysis in `ordering`; interleaved in single precision where it
/// can be.
fn factor_frame(
    a: &BlockTridiagonal,
    k: usize,
    symbolic: &CholeskySymbolic,
    ordering: &Ordering,
) -> Result<FrameFactor, BlockTriError> {
    let block = a.diagonal_block(k);
    // `factorise` compares the block's pattern with the analysed one.
    let factor = match symbolic.factorise(block) {
        Err(BlockTriError::Shape(ShapeError::PatternMismatch { .. })) => {
            CholeskySymbolic::analyse(block.symbolic(), ordering, Factorisation::Auto)?.factorise(block)
        }
        other => other,
    };
    let factor = factor.map_err(|e| match e {
        BlockTriError::NotPositiveDefinite { .. } => BlockTriError::NotPositiveDefinite { block: Some(k) },
        other => other,
    })?;
    Ok(match InterleavedCholesky::with_precision(&factor, Precision::Single) {
        Some(lanes) => FrameFactor::Interleaved(lanes),
        None => FrameFactor::Faer(factor),
    })
}

impl FrameFactor {
    /// Solves the frame's system in place.
    fn solve_in_place(&self, z: MatMut<'_, f64>) {
        match self {
            FrameFactor::Interleaved(lanes) => lanes.solve_in_place(z),
            FrameFactor::Faer(factor) => factor.solve_in_place(z),
        }
    }
}

/// Block-Jacobi over frames: `M = diag(L^(1), ..., L^(K))`, all blocks solved in
/// parallel. It weakens as the temporal coupling grows (small alpha).
#[derive(Debug, Clone)]
pub struct BlockJacobi {
    frames: FrameFactors,
}

impl BlockJacobi {
    /// Factorises the diagonal blocks of `a`.
    pub fn new(a: &BlockTridiagonal) -> Result<Self, BlockTriError> {
        Ok(Self { frames: FrameFactors::new(a)? })
    }

    /// Reuses existing per-frame factors.
    pub fn from_factors(frames: FrameFactors) -> Self {
        Self { frames }
    }
}

impl BlockJacobi {
    fn solve(
        &self,
        r: MatRef<'_, f64>,
        mut z: MatMut<'_, f64>,
        correction: Option<&Correction<'_>>,
        finish: Option<&Finish<'_>>,
    ) -> Vec<Vec<f64>> {
        let k_count = self.frames.num_blocks();
        let all: Vec<usize> = (0..k_count).collect();
        in_order(k_count, self.frames.solve_blocks(&all, r, z.as_mut(), false, false, correction, finish))
    }
}

impl Preconditioner for BlockJacobi {
    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
        self.solve(r, z, None, None);
    }

    fn apply_corrected(&self, r: MatRef<'_, f64>, block_size: usize, correction: &Correction<'_>, z: MatMut<'_, f64>) {
        self.frames.corrected(self, r, block_size, correction, None, z, |r, z, c, f| self.solve(r, z, c, f));
    }

    /// Each block finished as soon as it is solved.
    fn apply_corrected_finishing(
        &self,
        r: MatRef<'_, f64>,
        block_size: usize,
        correction: &Correction<'_>,
        finish: &Finish<'_>,
        z: MatMut<'_, f64>,
    ) -> Vec<Vec<f64>> {
        self.frames.corrected(self, r, block_size, correction, Some(finish), z, |r, z, c, f| self.solve(r, z, c, f))
    }

    fn name(&self) -> &'static str {
        "block Jacobi"
    }
}

/// The order of the block Gauss-Seidel sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SweepOrder {
    /// Even blocks, then odd blocks, then even blocks again: each phase parallel.
    #[default]
    RedBlack,
    /// Blocks 0, 1, ..., K-1 then back: sequential over blocks.
    Natural,
}

/// Block symmetric Gauss-Seidel over frames, `M = (D + L) D^-1 (D + L^T)` with `D`
/// the block diagonal and `L` the strictly block-lower part in the chosen order.
/// The most robust preconditioner on real motion (docs/solvers.md).
#[derive(Debug, Clone)]
pub struct BlockGaussSeidel {
    frames: FrameFactors,
    order: SweepOrder,
}

impl BlockGaussSeidel {
    /// Factorises the diagonal blocks of `a`.
    pub fn new(a: &BlockTridiagonal, order: SweepOrder) -> Result<Self, BlockTriError> {
        Ok(Self { frames: FrameFactors::new(a)?, order })
    }

    /// Reuses existing per-frame factors.
    pub fn from_factors(frames: FrameFactors, order: SweepOrder) -> Self {
        Self { frames, order }
    }
}

impl Preconditioner for BlockGaussSeidel {
    fn name(&self) -> &'static str {
        "block Gauss-Seidel"
    }

    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
        self.sweep(r, z, None, None);
    }

    fn apply_corrected(&self, r: MatRef<'_, f64>, block_size: usize, correction: &Correction<'_>, z: MatMut<'_, f64>) {
        self.frames.corrected(self, r, block_size, correction, None, z, |r, z, c, f| self.sweep(r, z, c, f));
    }

    /// Each block finished in the phase that writes it last: red-black's odd blocks in
    /// its second phase and its even blocks in the third; in natural order the last
    /// block in the forward sweep, the others in the backward one.
    fn apply_corrected_finishing(
        &self,
        r: MatRef<'_, f64>,
        block_size: usize,
        correction: &Correction<'_>,
        finish: &Finish<'_>,
        z: MatMut<'_, f64>,
    ) -> Vec<Vec<f64>> {
        self.frames.corrected(self, r, block_size, correction, Some(finish), z, |r, z, c, f| self.sweep(r, z, c, f))
    }
}

impl BlockGaussSeidel {
    /// The sweeps of [`Preconditioner::apply`], `r`'s blocks corrected as they are read.
    /// With `finish`, each block's final rows are given to it, its results returned in
    /// block order.
    fn sweep(
        &self,
        r: MatRef<'_, f64>,
        mut z: MatMut<'_, f64>,
        correction: Option<&Correction<'_>>,
        finish: Option<&Finish<'_>>,
    ) -> Vec<Vec<f64>> {
        let k_count = self.frames.num_blocks();
        let f = &self.frames;
        let mut finished = Vec::with_capacity(if finish.is_some() { k_count } else { 0 });
        // Every block is written before any block reads it as a neighbour, except the
        // neighbours of the first phase, which are not coupled; so `z` needs no clearing.
        match self.order {
            SweepOrder::RedBlack => {
                let red: Vec<usize> = (0..k_count).step_by(2).collect();
                let black: Vec<usize> = (1..k_count).step_by(2).collect();
                f.solve_blocks(&red, r, z.as_mut(), false, false, correction, None);
                finished.extend(f.solve_blocks(&black, r, z.as_mut(), true, true, correction, finish));
                finished.extend(f.solve_blocks(&red, r, z.as_mut(), true, true, correction, finish));
            }
            SweepOrder::Natural => {
                // Forward: y_k = L_k^-1 (r_k - D_(k-1) y_(k-1)); the last block's is final.
                for k in 0..k_count {
                    let last = (k + 1 == k_count).then_some(finish).flatten();
                    finished.extend(f.solve_blocks(&[k], r, z.as_mut(), true, false, correction, last));
                }
                // Backward: x_k = L_k^-1 (r_k - D_(k-1) y_(k-1) - D_k x_(k+1)); block k-1
                // still holds y, block k+1 already holds x.
                for k in (0..k_count.saturating_sub(1)).rev() {
                    finished.extend(f.solve_blocks(&[k], r, z.as_mut(), true, true, correction, finish));
                }
            }
        }
        match finish {
            Some(_) => in_order(k_count, finished),
            None => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::subtract_couplings;
    use faer::Mat;

    /// `z = (z - d_a a) - d_b b` with none, one or both neighbours, from columns stored
    /// contiguously or with a row stride (entry by entry): each entry as the two
    /// separate passes `z -= d_a a`, `z -= d_b b` form it.
    #[test]
    fn the_couplings_are_subtracted_as_one_pass_after_another() {
        let n = 7;
        // Columns a, b: contiguous in `m`, with a row stride of 2 in `t`'s rows.
        let m = Mat::<f64>::from_fn(n, 2, |i, c| (i * 3 + c) as f64 * 0.37 - 1.1);
        let t = Mat::<f64>::from_fn(2, n, |c, i| m[(i, c)]);
        let z0: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.77).collect();
        let da: Vec<f64> = (0..n).map(|i| 0.5 + i as f64).collect();
        let db: Vec<f64> = (0..n).map(|i| 2.0 - 0.3 * i as f64).collect();
        for (a, b) in [(m.col(0), m.col(1)), (t.row(0).transpose(), t.row(1).transpose())] {
            for (with_a, with_b) in [(false, false), (true, false), (false, true), (true, true)] {
                let mut z = z0.clone();
                subtract_couplings(&mut z, [with_a.then_some((a, &da[..])), with_b.then_some((b, &db[..]))]);
                let mut want = z0.clone();
                for (on, x, d) in [(with_a, a, &da), (with_b, b, &db)] {
                    if on {
                        (0..n).for_each(|i| want[i] -= d[i] * x[i]);
                    }
                }
                assert_eq!(z, want, "neighbours {with_a} {with_b}");
            }
        }
    }
}
