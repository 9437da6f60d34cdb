//! The symmetric block-tridiagonal matrix type.

use crate::sums::in_block_order;
use crate::{dot4, BlockTriError, ShapeError};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Mat, MatMut, MatRef};
use rayon::prelude::*;
use std::sync::Arc;

/// Relative tolerance of the symmetry check in [`BlockTridiagonal::from_csr`].
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// A symmetric block-tridiagonal matrix with diagonal off-diagonal blocks:
///
/// ```text
///     | L1  D1              |
///     | D1  L2  D2          |
/// A = |     D2  L3  ...     |      Lk: n x n sparse symmetric,
///     |         ... ... Dk-1|      Dk = diag(d_k): n x n diagonal.
///     |            Dk-1  LK |
/// ```
///
/// This is the structure of paper Property 4.1 (`L^(k)` and `D^(k)`). Rows and columns
/// are numbered block-major, `k * n + i`. Diagonal blocks are stored whole (both
/// triangles) in compressed sparse columns, a pattern stored once for each run of
/// consecutive blocks that have it (every frame of a mesh sequence has the same).
#[derive(Debug, Clone)]
pub struct BlockTridiagonal {
    block_size: usize,
    /// The diagonal blocks' patterns, consecutive equal ones one allocation.
    patterns: Vec<Arc<SymbolicSparseColMat<usize>>>,
    /// The diagonal blocks' values, in their patterns' order.
    values: Vec<Vec<f64>>,
    /// Shared with the preconditioners that read them (no copies).
    off_diagonal: Vec<Arc<[f64]>>,
}

impl BlockTridiagonal {
    /// Builds the matrix from its K diagonal blocks and the diagonals of its K-1
    /// off-diagonal blocks, after checking sizes, symmetry and finiteness.
    pub fn new(diagonal: Vec<SparseColMat<usize, f64>>, off_diagonal: Vec<Vec<f64>>) -> Result<Self, BlockTriError> {
        let k = diagonal.len();
        if k == 0 {
            return Err(ShapeError::NoBlocks.into());
        }
        if off_diagonal.len() + 1 != k {
            return Err(ShapeError::OffDiagonalCount { diagonal: k, got: off_diagonal.len() }.into());
        }
        let n = diagonal[0].nrows();
        for (b, block) in diagonal.iter().enumerate() {
            if block.nrows() != n || block.ncols() != n {
                return Err(ShapeError::DiagonalBlock {
                    block: b,
                    rows: block.nrows(),
                    cols: block.ncols(),
                    expected: n,
                }
                .into());
            }
        }
        let diagonal: Vec<SparseColMat<usize, f64>> = diagonal.into_iter().map(compact).collect();
        // The symmetry checks, blocks in parallel; the first failure in block order is
        // reported.
        let checks: Vec<Result<(), BlockTriError>> =
            diagonal.par_iter().enumerate().map(|(b, block)| check_block(block.as_ref(), b * n)).collect();
        checks.into_iter().collect::<Result<Vec<()>, _>>()?;
        for (b, d) in off_diagonal.iter().enumerate() {
            if d.len() != n {
                return Err(ShapeError::OffDiagonalBlock { block: b, len: d.len(), expected: n }.into());
            }
            if let Some((i, &value)) = d.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(BlockTriError::NonFinite { row: (b + 1) * n + i, col: b * n + i, value });
            }
        }
        let (patterns, values) = shared_patterns(diagonal);
        Ok(Self { block_size: n, patterns, values, off_diagonal: off_diagonal.into_iter().map(Arc::from).collect() })
    }

    /// [`Self::new`] from symmetric diagonal blocks given as CSR matrices (sprs), whose
    /// rows are then their columns: moved into CSC storage without a copy. The blocks
    /// are checked as [`Self::new`] checks them (square, one size, finite, symmetric);
    /// a CSC block is taken as it is stored.
    pub fn from_symmetric_blocks(
        diagonal: Vec<sprs::CsMat<f64>>,
        off_diagonal: Vec<Vec<f64>>,
    ) -> Result<Self, BlockTriError> {
        let blocks = diagonal
            .into_iter()
            .map(|block| {
                let (rows, cols) = block.shape();
                if rows != cols {
                    return Err(ShapeError::NotSquare { rows, cols }.into());
                }
                let (indptr, indices, data) = block.into_raw_storage();
                // sprs has checked the structure (sorted, distinct, in range): faer's
                // checks hold.
                let symbolic = SymbolicSparseColMat::new_checked(rows, cols, indptr, None, indices);
                Ok(SparseColMat::new(symbolic, data))
            })
            .collect::<Result<Vec<_>, BlockTriError>>()?;
        Self::new(blocks, off_diagonal)
    }

    /// Reads a symmetric sparse matrix (CSR or CSC) with diagonal blocks of size
    /// `block_size`, checking that every nonzero lies in a diagonal block or on the
    /// diagonal of a neighbouring off-diagonal block, and that the matrix is symmetric
    /// to [`SYMMETRY_TOLERANCE`] relative (the two triangles are then averaged).
    pub fn from_csr(a: sprs::CsMatView<'_, f64>, block_size: usize) -> Result<Self, BlockTriError> {
        let dim = a.rows();
        if a.cols() != dim {
            return Err(ShapeError::NotSquare { rows: a.rows(), cols: a.cols() }.into());
        }
        if block_size == 0 || dim % block_size != 0 {
            return Err(ShapeError::BlockSize { dim, block_size }.into());
        }
        let a = if a.is_csr() { a.to_owned() } else { a.to_csr() };
        let n = block_size;
        let k = dim / n;
        let entry = |r: usize, c: usize| -> Option<f64> {
            let row = a.outer_view(r)?;
            let idx = row.indices();
            idx.binary_search(&c).ok().map(|p| row.data()[p])
        };
        // Block rows in parallel: block row `kb` gives diagonal block `kb` and the
        // off-diagonal block to its right (the one to its left is the transpose of the
        // previous row's, which the symmetry check has compared entry by entry).
        // (diagonal block kb, diagonal of the off-diagonal block (kb, kb + 1))
        type BlockRow = (SparseColMat<usize, f64>, Vec<f64>);
        let rows: Vec<Result<BlockRow, BlockTriError>> = (0..k)
            .into_par_iter()
            .map(|kb| {
                // The block is symmetric (checked entry by entry below, and stored
                // symmetrised), so its CSR rows, already sorted, are its CSC columns.
                let (mut col_ptr, mut row_idx, mut values) = (Vec::with_capacity(n + 1), Vec::new(), Vec::new());
                col_ptr.push(0);
                let mut right = vec![0.0; n];
                for r in kb * n..(kb + 1) * n {
                    // Invariant: r < k n = the checked dimension, so the row exists.
                    let row = a.outer_view(r).expect("row in range");
                    for (c, &v) in row.iter() {
                        if !v.is_finite() {
                            return Err(BlockTriError::NonFinite { row: r, col: c, value: v });
                        }
                        let t = entry(c, r).unwrap_or(0.0);
                        let scale = v.abs().max(t.abs());
                        if (v - t).abs() > SYMMETRY_TOLERANCE * scale {
                            return Err(BlockTriError::NotSymmetric { row: r, col: c, value: v, transposed: t });
                        }
                        let value = 0.5 * (v + t);
                        let bc = c / n;
                        if bc == kb {
                            row_idx.push(c % n);
                            values.push(value);
                        } else if bc.abs_diff(kb) == 1 {
                            if r % n != c % n {
                                if v == 0.0 {
                                    continue;
                                }
                                return Err(BlockTriError::Structure {
                                    row: r,
                                    col: c,
                                    block_size,
                                    reason: "off-diagonal blocks must be diagonal",
                                });
                            }
                            if bc == kb + 1 {
                                right[r % n] = value;
                            }
                        } else if v != 0.0 {
                            return Err(BlockTriError::Structure {
                                row: r,
                                col: c,
                                block_size,
                                reason: "the entry lies outside the three central block diagonals",
                            });
                        }
                    }
                    col_ptr.push(row_idx.len());
                }
                let block = SparseColMat::new(SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx), values);
                Ok((block, right))
            })
            .collect();
        // The first error in row order, as a sequential scan would find it.
        let mut diagonal = Vec::with_capacity(k);
        let mut off = Vec::with_capacity(k.saturating_sub(1));
        for (kb, row) in rows.into_iter().enumerate() {
            let (block, right) = row?;
            diagonal.push(block);
            if kb + 1 < k {
                off.push(right);
            }
        }
        Self::new(diagonal, off)
    }

    /// Number of diagonal blocks, K.
    pub fn num_blocks(&self) -> usize {
        self.values.len()
    }

    /// Size of each block, n.
    pub fn block_size(&self) -> usize {
        self.block_size
    }

    /// Dimension of the whole matrix, K n.
    pub fn dim(&self) -> usize {
        self.block_size * self.values.len()
    }

    /// Diagonal block `L^(k)` (0-based), both triangles.
    pub fn diagonal_block(&self, k: usize) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(self.patterns[k].as_ref().as_ref(), &self.values[k])
    }

    /// The diagonal of the off-diagonal block `D^(k)`, coupling blocks `k` and `k + 1`.
    pub fn off_diagonal(&self, k: usize) -> &[f64] {
        &self.off_diagonal[k]
    }

    /// [`Self::off_diagonal`], shared (for a preconditioner that keeps it).
    pub(crate) fn shared_off_diagonal(&self, k: usize) -> Arc<[f64]> {
        Arc::clone(&self.off_diagonal[k])
    }

    /// Diagonal block `k` as a dense matrix.
    pub fn dense_diagonal_block(&self, k: usize) -> Mat<f64> {
        self.diagonal_block(k).to_dense()
    }

    /// `y = A x` for a block of right-hand sides, block rows in parallel. Each row of a
    /// diagonal block is read once for up to four columns at a time (the blocks are
    /// symmetric, so their CSC columns are its rows: a gather, no scatter); every
    /// column's terms are added in the order one column alone would add them.
    pub fn apply(&self, x: MatRef<'_, f64>, y: MatMut<'_, f64>) {
        self.product(x, y, None, false);
    }

    /// [`Self::apply`], returning `x_c^T y_c = x_c^T A x_c` for each column `c` as well:
    /// each block row's part summed as [`dot4`] sums it right after the block row is
    /// computed (its rows still in cache), the blocks' parts then added in block order,
    /// so the sums are the same on any number of threads. `y` is [`Self::apply`]'s, bit
    /// for bit.
    pub fn apply_and_dot(&self, x: MatRef<'_, f64>, y: MatMut<'_, f64>) -> Vec<f64> {
        self.product(x, y, None, true)
    }

    /// `r = b - A x`, in one pass (the same bits as [`Self::apply`] and a subtraction).
    ///
    /// # Panics
    ///
    /// Where the shapes of `b`, `x` and `r` differ or their rows are not [`Self::dim`].
    pub fn residual(&self, b: MatRef<'_, f64>, x: MatRef<'_, f64>, r: MatMut<'_, f64>) {
        assert_eq!((b.nrows(), b.ncols()), (x.nrows(), x.ncols()));
        self.product(x, r, Some(b), false);
    }

    /// `y = A x`, or `y = b - A x` where `b` is given; with `dots`, also each column's
    /// `x^T y` ([`Self::apply_and_dot`]), else no sums (an empty vector).
    fn product(&self, x: MatRef<'_, f64>, mut y: MatMut<'_, f64>, b: Option<MatRef<'_, f64>>, dots: bool) -> Vec<f64> {
        assert_eq!(x.nrows(), self.dim());
        assert_eq!(y.nrows(), self.dim());
        assert_eq!(x.ncols(), y.ncols());
        let n = self.block_size;
        let k_count = self.num_blocks();
        let x_copy = copy_unless_sliced(x);
        let x = x_copy.as_ref().map_or(x, |m| m.as_ref());
        let xs = column_slices(x);
        let b_copy = b.and_then(copy_unless_sliced);
        let bs = b.map(|b| column_slices(b_copy.as_ref().map_or(b, |m| m.as_ref())));
        let mut y_copy = (!has_sliced_columns(y.as_ref())).then(|| Mat::<f64>::zeros(y.nrows(), y.ncols()));
        let parts: Vec<Vec<f64>> = {
            let target = match y_copy.as_mut() {
                Some(m) => m.as_mut(),
                None => y.as_mut(),
            };
            let blocks = block_rows(column_slices_mut(target), n, k_count);
            let scratch = || (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            blocks
                .into_par_iter()
                .enumerate()
                .map_init(scratch, |(l4, l3, l2, l1), (k, mut ys)| {
                    let rows = k * n..(k + 1) * n;
                    let block = BlockRows {
                        block: self.diagonal_block(k),
                        prev: (k > 0).then(|| (&*self.off_diagonal[k - 1], (k - 1) * n)),
                        next: (k + 1 < k_count).then(|| (&*self.off_diagonal[k], (k + 1) * n)),
                        start: k * n,
                    };
                    let mut c = 0;
                    while c < ys.len() {
                        let lanes = (ys.len() - c).min(4);
                        let (x, y) = (&xs[c..c + lanes], &mut ys[c..c + lanes]);
                        let b: Option<Vec<&[f64]>> =
                            bs.as_ref().map(|bs| bs[c..c + lanes].iter().map(|b| &b[rows.clone()]).collect());
                        match lanes {
                            4 => block.product::<4>(x, y, b.as_deref(), l4),
                            3 => block.product::<3>(x, y, b.as_deref(), l3),
                            2 => block.product::<2>(x, y, b.as_deref(), l2),
                            _ => block.product::<1>(x, y, b.as_deref(), l1),
                        }
                        c += lanes;
                    }
                    match dots {
                        true => xs.iter().zip(&ys).map(|(x, y)| dot4(&x[rows.clone()], y)).collect(),
                        false => Vec::new(),
                    }
                })
                .collect()
        };
        if let Some(m) = y_copy {
            y.copy_from(&m);
        }
        in_block_order(parts, x.ncols())
    }

    /// The principal submatrix on blocks `frames` and, within each, the unknowns `keep`
    /// (sorted, distinct): what is left to solve for when the other unknowns are fixed
    /// (Dirichlet elimination; their couplings move to the right-hand side).
    pub fn principal(&self, frames: std::ops::Range<usize>, keep: &[usize]) -> Result<Self, BlockTriError> {
        let n = self.block_size;
        if frames.is_empty() || frames.end > self.num_blocks() {
            return Err(
                ShapeError::BlockRange { start: frames.start, end: frames.end, blocks: self.num_blocks() }.into()
            );
        }
        let mut new_index = vec![usize::MAX; n];
        for (new, &old) in keep.iter().enumerate() {
            if old >= n || new_index[old] != usize::MAX || (new > 0 && old <= keep[new - 1]) {
                return Err(ShapeError::KeptUnknowns { block_size: n }.into());
            }
            new_index[old] = new;
        }
        let m = keep.len();
        // Kept rows keep their order, so each kept column comes out sorted (where the
        // block's are), frames in parallel; a principal submatrix of a checked matrix is
        // symmetric and finite, so it is not checked again.
        let diagonal = frames
            .clone()
            .into_par_iter()
            .map(|k| {
                let block = self.diagonal_block(k);
                let (col_ptr, row_idx, val) = (block.col_ptr(), block.row_idx(), block.val());
                let mut ptr = Vec::with_capacity(m + 1);
                let mut entries: Vec<(usize, f64)> = Vec::with_capacity(val.len());
                ptr.push(0);
                for &j in keep {
                    let start = entries.len();
                    entries.extend(
                        (col_ptr[j]..col_ptr[j + 1])
                            .map(|p| (new_index[row_idx[p]], val[p]))
                            .filter(|&(i, _)| i != usize::MAX),
                    );
                    sort_and_merge(&mut entries, start);
                    ptr.push(entries.len());
                }
                let (rows, values): (Vec<usize>, Vec<f64>) = entries.into_iter().unzip();
                SparseColMat::new(SymbolicSparseColMat::new_checked(m, m, ptr, None, rows), values)
            })
            .collect();
        let off = frames.start..frames.end - 1;
        let off_diagonal = off.map(|k| keep.iter().map(|&i| self.off_diagonal[k][i]).collect()).collect();
        let (patterns, values) = shared_patterns(diagonal);
        Ok(Self { block_size: m, patterns, values, off_diagonal })
    }

    /// The matrix cut into the diagonal block ranges `ranges` (in increasing order, not
    /// overlapping), each the principal submatrix on its blocks with every unknown
    /// kept: [`Self::principal`] without a copy, the blocks moved (those outside every
    /// range, and the couplings between ranges, dropped).
    pub fn split(self, ranges: &[std::ops::Range<usize>]) -> Result<Vec<Self>, BlockTriError> {
        let blocks = self.num_blocks();
        let mut end = 0;
        for range in ranges {
            if range.is_empty() || range.start < end || range.end > blocks {
                return Err(ShapeError::BlockRange { start: range.start, end: range.end, blocks }.into());
            }
            end = range.end;
        }
        let n = self.block_size;
        let patterns = self.patterns;
        let mut values: Vec<Option<Vec<f64>>> = self.values.into_iter().map(Some).collect();
        let mut off_diagonal: Vec<Option<Arc<[f64]>>> = self.off_diagonal.into_iter().map(Some).collect();
        Ok(ranges
            .iter()
            .map(|range| Self {
                block_size: n,
                patterns: patterns[range.clone()].to_vec(),
                values: range.clone().filter_map(|k| values[k].take()).collect(),
                off_diagonal: (range.start..range.end - 1).filter_map(|k| off_diagonal[k].take()).collect(),
            })
            .collect())
    }

    /// The whole matrix as one sparse matrix (both triangles), for direct solvers.
    pub fn to_sparse(&self) -> SparseColMat<usize, f64> {
        let n = self.block_size;
        let k_count = self.num_blocks();
        let dim = self.dim();
        let mut col_ptr = Vec::with_capacity(dim + 1);
        let nnz: usize = self.values.iter().map(Vec::len).sum::<usize>() + 2 * n * (k_count - 1);
        let mut row_idx = Vec::with_capacity(nnz);
        let mut val = Vec::with_capacity(nnz);
        col_ptr.push(0);
        for k in 0..k_count {
            let block = self.diagonal_block(k);
            for j in 0..n {
                if k > 0 {
                    row_idx.push((k - 1) * n + j);
                    val.push(self.off_diagonal[k - 1][j]);
                }
                let range = block.col_ptr()[j]..block.col_ptr()[j + 1];
                let mut entries: Vec<(usize, f64)> =
                    range.map(|p| (block.row_idx()[p] + k * n, block.val()[p])).collect();
                entries.sort_unstable_by_key(|e| e.0);
                for (r, v) in entries {
                    row_idx.push(r);
                    val.push(v);
                }
                if k + 1 < k_count {
                    row_idx.push((k + 1) * n + j);
                    val.push(self.off_diagonal[k][j]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(dim, dim, col_ptr, None, row_idx);
        SparseColMat::new(symbolic, val)
    }

    /// The whole matrix as a dense matrix (small cases and tests only).
    pub fn to_dense(&self) -> Mat<f64> {
        self.to_sparse().to_dense()
    }
}

/// `block` with its columns' entries back to back. faer allows slack after each column's
/// entries (`col_nnz`); every pass here reads column `j` as `col_ptr[j]..col_ptr[j + 1]`,
/// so a block with slack is copied without it (a compact block is moved as it is).
fn compact(block: SparseColMat<usize, f64>) -> SparseColMat<usize, f64> {
    match block.symbolic().col_nnz() {
        None => block,
        Some(_) => without_slack(block.as_ref()),
    }
}

/// A copy of `block` with its columns' entries back to back (see [`compact`]).
pub(crate) fn without_slack(block: SparseColMatRef<'_, usize, f64>) -> SparseColMat<usize, f64> {
    let (rows, cols) = (block.nrows(), block.ncols());
    let mut col_ptr = Vec::with_capacity(cols + 1);
    let (mut row_idx, mut val) = (Vec::new(), Vec::new());
    col_ptr.push(0);
    for j in 0..cols {
        row_idx.extend_from_slice(block.symbolic().row_idx_of_col_raw(j));
        val.extend_from_slice(block.val_of_col(j));
        col_ptr.push(row_idx.len());
    }
    SparseColMat::new(SymbolicSparseColMat::new_unsorted_checked(rows, cols, col_ptr, None, row_idx), val)
}

/// The blocks' patterns and values apart, each block's pattern the allocation of the
/// block before it where the two are equal (so a sequence's frames share one).
fn shared_patterns(blocks: Vec<SparseColMat<usize, f64>>) -> (Vec<Arc<SymbolicSparseColMat<usize>>>, Vec<Vec<f64>>) {
    let mut patterns: Vec<Arc<SymbolicSparseColMat<usize>>> = Vec::with_capacity(blocks.len());
    let mut values = Vec::with_capacity(blocks.len());
    for block in blocks {
        let (pattern, val) = block.into_parts();
        let same = patterns.last().filter(|last| same_pattern(last.as_ref().as_ref(), pattern.as_ref()));
        let shared = same.map_or_else(|| Arc::new(pattern), Arc::clone);
        patterns.push(shared);
        values.push(val);
    }
    (patterns, values)
}

/// Whether two sparsity patterns are stored alike: the same shape, column starts, column
/// counts (`col_nnz`) and row indices.
pub(crate) fn same_pattern(a: SymbolicSparseColMatRef<'_, usize>, b: SymbolicSparseColMatRef<'_, usize>) -> bool {
    (a.nrows(), a.ncols()) == (b.nrows(), b.ncols())
        && a.col_ptr() == b.col_ptr()
        && a.col_nnz() == b.col_nnz()
        && a.row_idx() == b.row_idx()
}

/// Converts `(row, col, value)` triples to faer's triplet type.
pub(crate) fn to_faer_triplets(t: &[(usize, usize, f64)]) -> Vec<faer::sparse::Triplet<usize, usize, f64>> {
    t.iter().map(|&(r, c, v)| faer::sparse::Triplet::new(r, c, v)).collect()
}

/// Sorts the entries of one column, `entries[start..]`, by row and sums those of one row
/// (in the order given), as a matrix built from triplets would.
fn sort_and_merge(entries: &mut Vec<(usize, f64)>, start: usize) {
    if entries[start..].windows(2).all(|w| w[0].0 < w[1].0) {
        return;
    }
    entries[start..].sort_by_key(|e| e.0);
    let mut out = start;
    for q in start..entries.len() {
        if out > start && entries[out - 1].0 == entries[q].0 {
            entries[out - 1].1 += entries[q].1;
        } else {
            entries[out] = entries[q];
            out += 1;
        }
    }
    entries.truncate(out);
}

/// Checks a diagonal block for finite values and exact symmetry of its pattern and values.
fn check_block(block: SparseColMatRef<'_, usize, f64>, offset: usize) -> Result<(), BlockTriError> {
    let dense_lookup = |r: usize, c: usize| -> f64 {
        let range = block.col_ptr()[c]..block.col_ptr()[c + 1];
        // `+ 0.0`: an absent entry reads 0, not the empty sum's -0.
        range.into_iter().filter(|&p| block.row_idx()[p] == r).map(|p| block.val()[p]).sum::<f64>() + 0.0
    };
    for j in 0..block.ncols() {
        for p in block.col_ptr()[j]..block.col_ptr()[j + 1] {
            let (i, v) = (block.row_idx()[p], block.val()[p]);
            if !v.is_finite() {
                return Err(BlockTriError::NonFinite { row: offset + i, col: offset + j, value: v });
            }
            if i != j {
                let t = dense_lookup(j, i);
                if (v - t).abs() > SYMMETRY_TOLERANCE * v.abs().max(t.abs()) {
                    return Err(BlockTriError::NotSymmetric {
                        row: offset + i,
                        col: offset + j,
                        value: v,
                        transposed: t,
                    });
                }
            }
        }
    }
    Ok(())
}

/// Block row `k` of a [`BlockTridiagonal`]: its diagonal block, its couplings to the
/// neighbouring blocks (the diagonal and the first row of that block) and its first row.
struct BlockRows<'a> {
    block: SparseColMatRef<'a, usize, f64>,
    prev: Option<(&'a [f64], usize)>,
    next: Option<(&'a [f64], usize)>,
    start: usize,
}

impl<'a> BlockRows<'a> {
    /// `y_i = sum_j L_ij x_j + d_prev,i x_prev,i + d_next,i x_next,i` (or `b_i` minus
    /// it) over the block's rows, for `C` columns at once: `x` whole columns, `y` and
    /// `b` this block's rows of theirs. The terms of each column are added in this order
    /// from `-0.0` (as `Iterator::sum` adds), so the lanes give one column's bits.
    fn product<'x, const C: usize>(
        &self,
        x: &[&'x [f64]],
        y: &mut [&mut [f64]],
        b: Option<&[&[f64]]>,
        local: &mut Vec<[f64; C]>,
    ) {
        let n = self.block.nrows();
        let (col_ptr, row_idx, val) = (self.block.col_ptr(), self.block.row_idx(), self.block.val());
        // This block's rows of x, interleaved: one load per stored entry for all lanes.
        local.clear();
        local.extend((self.start..self.start + n).map(|i| std::array::from_fn(|c| x[c][i])));
        // The neighbours' rows of x, the outputs and `b`, as arrays of `n`-row slices
        // (their bounds known, the couplings two explicit terms).
        let neighbour = |(d, start): (&'a [f64], usize)| -> (&'a [f64], [&'x [f64]; C]) {
            (&d[..n], std::array::from_fn(|c| &x[c][start..start + n]))
        };
        let (prev, next) = (self.prev.map(neighbour), self.next.map(neighbour));
        let mut columns = y.iter_mut().map(|column| &mut column[..n]);
        let mut out: [&mut [f64]; C] = std::array::from_fn(|_| columns.next().expect("C output columns"));
        let b: Option<[&[f64]; C]> = b.map(|b| std::array::from_fn(|c| &b[c][..n]));
        for i in 0..n {
            let mut acc = [-0.0; C];
            let (start, end) = (col_ptr[i], col_ptr[i + 1]);
            for (&j, &a) in row_idx[start..end].iter().zip(&val[start..end]) {
                let xj = &local[j];
                for c in 0..C {
                    acc[c] += a * xj[c];
                }
            }
            add_coupling(&mut acc, &prev, i);
            add_coupling(&mut acc, &next, i);
            match &b {
                Some(b) => (0..C).for_each(|c| out[c][i] = b[c][i] - acc[c]),
                None => (0..C).for_each(|c| out[c][i] = acc[c]),
            }
        }
    }
}

/// `acc_c += d_i x_c,i` for a neighbouring block's coupling `(d, x)`, if there is one.
#[inline(always)]
fn add_coupling<const C: usize>(acc: &mut [f64; C], coupling: &Option<(&[f64], [&[f64]; C])>, i: usize) {
    if let Some((d, xs)) = coupling {
        let di = d[i];
        for c in 0..C {
            acc[c] += di * xs[c][i];
        }
    }
}

/// Whether every column of `m` is one slice (unit row stride).
pub(crate) fn has_sliced_columns(m: MatRef<'_, f64>) -> bool {
    (0..m.ncols()).all(|c| m.col(c).try_as_col_major().is_some())
}

/// A copy of `m` with sliced columns where its own are not, `None` where they are.
pub(crate) fn copy_unless_sliced(m: MatRef<'_, f64>) -> Option<Mat<f64>> {
    (!has_sliced_columns(m)).then(|| m.to_owned())
}

/// The columns of `m` as slices.
///
/// # Panics
///
/// Where a column is not one ([`has_sliced_columns`]; [`copy_unless_sliced`] gives one
/// that is).
pub(crate) fn column_slices(m: MatRef<'_, f64>) -> Vec<&[f64]> {
    m.col_iter().map(|c| c.try_as_col_major().expect("sliced columns").as_slice()).collect()
}

/// [`column_slices`], mutable.
pub(crate) fn column_slices_mut(m: MatMut<'_, f64>) -> Vec<&mut [f64]> {
    m.col_iter_mut().map(|c| c.try_as_col_major_mut().expect("sliced columns").as_slice_mut()).collect()
}

/// `columns` cut into `k_count` blocks of `n` rows: `[k][c]` is block row `k` of column
/// `c`, so that block rows can be written in parallel.
pub(crate) fn block_rows(columns: Vec<&mut [f64]>, n: usize, k_count: usize) -> Vec<Vec<&mut [f64]>> {
    let mut blocks: Vec<Vec<&mut [f64]>> = (0..k_count).map(|_| Vec::with_capacity(columns.len())).collect();
    for column in columns {
        for (k, chunk) in column.chunks_mut(n).enumerate() {
            blocks[k].push(chunk);
        }
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column given out of order and with a repeated row comes out sorted, the
    /// repeats summed; the entries before it are left alone.
    #[test]
    fn a_column_is_sorted_and_its_repeated_rows_summed() {
        let mut entries = vec![(0, 9.0), (4, 1.0), (1, 2.0), (4, 0.5), (2, 3.0)];
        sort_and_merge(&mut entries, 1);
        assert_eq!(entries, vec![(0, 9.0), (1, 2.0), (2, 3.0), (4, 1.5)]);
        let mut sorted = vec![(1, 1.0), (3, 2.0)];
        sort_and_merge(&mut sorted, 0);
        assert_eq!(sorted, vec![(1, 1.0), (3, 2.0)]);
    }

    /// A block with slack after its columns' entries (faer's `col_nnz`) is read as its
    /// entries only: whatever the slack holds is neither checked nor multiplied.
    #[test]
    fn slack_after_a_blocks_columns_is_never_read() {
        // [[2, -1], [-1, 2]], each column followed by one slot of garbage.
        let symbolic = SymbolicSparseColMat::new_checked(2, 2, vec![0, 3, 6], Some(vec![2, 2]), vec![0, 1, 1, 0, 1, 0]);
        let block = SparseColMat::new(symbolic, vec![2.0, -1.0, f64::NAN, -1.0, 2.0, 7.0]);
        let a = BlockTridiagonal::new(vec![block.clone(), block], vec![vec![-0.5; 2]]).unwrap();
        let x = Mat::<f64>::from_fn(4, 1, |i, _| i as f64 + 1.0);
        let mut y = Mat::<f64>::zeros(4, 1);
        a.apply(x.as_ref(), y.as_mut());
        // Rows: 2 - 2 - 1.5, -1 + 4 - 2, -0.5 + 6 - 4, -1 - 3 + 8.
        let expected = [-1.5, 1.0, 1.5, 4.0];
        for i in 0..4 {
            assert_eq!(y[(i, 0)], expected[i], "row {i}");
        }
        assert_eq!(a.to_dense()[(0, 1)], -1.0);
        assert_eq!(a.diagonal_block(1).symbolic().col_nnz(), None);
    }

    /// Consecutive blocks of one pattern share its storage, a block of another has its
    /// own, and every block reads back as it was given, through `new`, `principal` and
    /// `split`.
    #[test]
    fn equal_patterns_are_stored_once_and_every_block_reads_back() {
        use faer::sparse::Triplet;
        let block = |entries: &[(usize, usize, f64)]| {
            let t: Vec<_> = entries.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
            SparseColMat::<usize, f64>::try_new_from_triplets(3, 3, &t).unwrap()
        };
        let path = |d: f64| block(&[(0, 0, d), (1, 1, d), (2, 2, d), (0, 1, -1.0), (1, 0, -1.0)]);
        let full = block(&[(0, 0, 4.0), (1, 1, 4.0), (2, 2, 4.0), (1, 2, -1.0), (2, 1, -1.0)]);
        let blocks = vec![path(3.0), path(5.0), full.clone(), path(7.0)];
        let dense: Vec<Mat<f64>> = blocks.iter().map(|b| b.to_dense()).collect();
        let a = BlockTridiagonal::new(blocks, vec![vec![-0.5; 3]; 3]).unwrap();
        assert!(Arc::ptr_eq(&a.patterns[0], &a.patterns[1]));
        assert!(!Arc::ptr_eq(&a.patterns[1], &a.patterns[2]));
        assert!(!Arc::ptr_eq(&a.patterns[2], &a.patterns[3]));
        for (k, d) in dense.iter().enumerate() {
            assert_eq!(&a.dense_diagonal_block(k), d, "block {k}");
        }
        let sub = a.principal(0..2, &[0, 2]).unwrap();
        assert!(Arc::ptr_eq(&sub.patterns[0], &sub.patterns[1]));
        assert_eq!(sub.dense_diagonal_block(1)[(0, 0)], 5.0);
        assert_eq!(sub.dense_diagonal_block(1)[(1, 0)], 0.0);
        let parts = a.clone().split(&[0..2, 2..4]).unwrap();
        assert!(Arc::ptr_eq(&parts[0].patterns[1], &a.patterns[0]));
        assert_eq!(parts[1].dense_diagonal_block(0), dense[2]);
        assert_eq!(parts[1].dense_diagonal_block(1), dense[3]);
    }
}
