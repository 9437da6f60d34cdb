//! The block view of paper Eq. (8): diagonal blocks `L^(k)` (`V x V`, symmetric) and
//! diagonal off-blocks `D^(k)` coupling frames `k` and `k+1`, read in place.

use crate::pattern::Pattern;
use sprs::{CsMat, TriMat};

/// A `KV x KV` matrix with the 3D+t pattern seen as `K x K` blocks, without copying.
#[derive(Debug, Clone, Copy)]
pub struct BlockView<'a> {
    matrix: &'a CsMat<f64>,
    pattern: &'a Pattern,
}

impl<'a> BlockView<'a> {
    /// The view of `matrix`, which must have `pattern`'s structure (the stiffness, or a
    /// Laplacian derived from it). `None` if the shapes or non-zero counts differ.
    pub fn new(matrix: &'a CsMat<f64>, pattern: &'a Pattern) -> Option<Self> {
        let n = pattern.n_frames * pattern.n_vertices;
        (matrix.shape() == (n, n) && matrix.nnz() == pattern.nnz() && matrix.is_csr() && pattern.bandwidth == 1)
            .then_some(Self { matrix, pattern })
    }

    /// `K`.
    pub fn num_blocks(&self) -> usize {
        self.pattern.n_frames
    }

    /// `V`.
    pub fn block_size(&self) -> usize {
        self.pattern.n_vertices
    }

    /// Row `i` of `L^(k)`: the frame-local columns (0-based within the frame) and values,
    /// borrowed from the matrix (the frame-local part of a row is contiguous).
    pub fn diagonal_block_row(&self, k: usize, i: usize) -> (impl Iterator<Item = usize> + 'a, &'a [f64]) {
        let v = self.pattern.n_vertices;
        let r = k * v + i;
        let (s, e) =
            (self.pattern.indptr[r] + self.pattern.back(k), self.pattern.indptr[r + 1] - self.pattern.ahead(k));
        let cols = self.matrix.indices()[s..e].iter().map(move |&c| c - k * v);
        (cols, &self.matrix.data()[s..e])
    }

    /// `D^(k)_ii`, the coupling of `(i, k)` and `(i, k+1)`, `k < K - 1`.
    pub fn off_diagonal_entry(&self, k: usize, i: usize) -> f64 {
        let r = k * self.pattern.n_vertices + i;
        self.matrix.data()[self.pattern.indptr[r + 1] - 1]
    }

    /// `L^(k)` as a matrix of its own (a copy, for solvers that want one).
    pub fn diagonal_block(&self, k: usize) -> CsMat<f64> {
        let v = self.pattern.n_vertices;
        let mut t = TriMat::new((v, v));
        for i in 0..v {
            let (cols, vals) = self.diagonal_block_row(k, i);
            for (c, &x) in cols.zip(vals) {
                t.add_triplet(i, c, x);
            }
        }
        t.to_csr()
    }

    /// The diagonal of `D^(k)` (a copy).
    pub fn off_diagonal(&self, k: usize) -> Vec<f64> {
        (0..self.pattern.n_vertices).map(|i| self.off_diagonal_entry(k, i)).collect()
    }
}
