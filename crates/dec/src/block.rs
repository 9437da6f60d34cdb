//! The block view of paper Eq. (8): diagonal blocks `L^(k)` (`V x V`, symmetric) and
//! diagonal off-blocks `D^(k)` coupling frames `k` and `k+1`, read in place.

use crate::pattern::Pattern;
use rayon::prelude::*;
use sprs::CsMat;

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

    /// `L^(k)` as a CSR matrix of its own (a copy of its rows, for solvers that want
    /// one; the rows are sorted, so no triplet sort is needed).
    pub fn diagonal_block(&self, k: usize) -> CsMat<f64> {
        let v = self.pattern.n_vertices;
        let mut indptr = Vec::with_capacity(v + 1);
        let (mut indices, mut data) = (Vec::new(), Vec::new());
        indptr.push(0);
        for i in 0..v {
            let (cols, vals) = self.diagonal_block_row(k, i);
            indices.extend(cols);
            data.extend_from_slice(vals);
            indptr.push(indices.len());
        }
        CsMat::new((v, v), indptr, indices, data)
    }

    /// The diagonal of `D^(k)` (a copy).
    pub fn off_diagonal(&self, k: usize) -> Vec<f64> {
        (0..self.pattern.n_vertices).map(|i| self.off_diagonal_entry(k, i)).collect()
    }

    /// Every `L^(k)` ([`Self::diagonal_block`]) and every diagonal of `D^(k)`, blocks
    /// in parallel: the parts a block-tridiagonal solver is built from.
    pub fn to_blocks(&self) -> (Vec<CsMat<f64>>, Vec<Vec<f64>>) {
        let k = self.num_blocks();
        let diagonal = (0..k).into_par_iter().map(|b| self.diagonal_block(b)).collect();
        let off = (0..k.saturating_sub(1)).into_par_iter().map(|b| self.off_diagonal(b)).collect();
        (diagonal, off)
    }
}
