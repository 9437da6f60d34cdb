//! The symbolic half: the sparsity pattern of the stiffness and the map from cells to
//! non-zeros, from the topology alone.

use spacetime_topology::SequenceComplex;

/// CSR pattern of a `KV x KV` space-time matrix with `V x V` frame blocks and temporal
/// couplings `(i, k) - (i, k +- d)` for `d = 1..=bandwidth`.
///
/// Row `(k, i)` holds, in increasing column order: `(k - d, i)` for `d = b_k..1`, then `i`
/// and its spatial neighbours in frame `k`, then `(k + d, i)` for `d = 1..`. With
/// `bandwidth = 1` (the 3D+t operator) `nnz = K (V + 2E) + 2 V (K - 1)` exactly.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pattern {
    pub(crate) n_frames: usize,
    pub(crate) n_vertices: usize,
    pub(crate) bandwidth: usize,
    pub(crate) indptr: Vec<usize>,
    /// Offset of the diagonal within the frame-local part of row `i`.
    pub(crate) local_diag: Vec<usize>,
    /// Offsets of edge `e = [i, j]` within the frame-local parts of rows `i` and `j`.
    pub(crate) local_edge: Vec<[usize; 2]>,
}

impl Pattern {
    /// The pattern of `complex` with temporal couplings up to `bandwidth` frames apart
    /// (clamped to `K - 1`).
    pub fn new(complex: &SequenceComplex, bandwidth: usize) -> Self {
        Self::with_indices(complex, bandwidth).0
    }

    /// [`Pattern::new`] and the column indices of its rows, which the matrix keeps: the
    /// pattern holds only the row pointers and the offsets (one copy of the indices).
    pub(crate) fn with_indices(complex: &SequenceComplex, bandwidth: usize) -> (Self, Vec<usize>) {
        let s = complex.surface();
        let (kk, v) = (complex.n_frames(), s.n_vertices());
        let bandwidth = bandwidth.min(kk - 1);
        let mut local_diag = vec![0; v];
        let mut local_edge = vec![[0; 2]; s.n_edges()];
        for i in 0..v {
            let ring = s.neighbours_with_edges(i);
            let below = ring.partition_point(|&(j, _)| j < i);
            local_diag[i] = below;
            for (p, &(j, e)) in ring.iter().enumerate() {
                let off = if p < below { p } else { p + 1 };
                local_edge[e][(i > j) as usize] = off;
            }
        }
        let mut indptr = Vec::with_capacity(kk * v + 1);
        let mut indices = Vec::with_capacity(kk * (v + 2 * s.n_edges()) + 2 * v * bandwidth * kk);
        indptr.push(0);
        for k in 0..kk {
            for (i, &below) in local_diag.iter().enumerate() {
                for d in (1..=bandwidth.min(k)).rev() {
                    indices.push((k - d) * v + i);
                }
                let ring = s.neighbours_with_edges(i);
                indices.extend(ring[..below].iter().map(|&(j, _)| k * v + j));
                indices.push(k * v + i);
                indices.extend(ring[below..].iter().map(|&(j, _)| k * v + j));
                for d in 1..=bandwidth.min(kk - 1 - k) {
                    indices.push((k + d) * v + i);
                }
                indptr.push(indices.len());
            }
        }
        (Self { n_frames: kk, n_vertices: v, bandwidth, indptr, local_diag, local_edge }, indices)
    }

    /// Number of structural non-zeros.
    pub fn nnz(&self) -> usize {
        self.indptr.last().copied().unwrap_or(0)
    }

    /// Temporal entries before the frame-local part of a frame-`k` row.
    pub(crate) fn back(&self, k: usize) -> usize {
        self.bandwidth.min(k)
    }

    /// Temporal entries after the frame-local part of a frame-`k` row.
    pub(crate) fn ahead(&self, k: usize) -> usize {
        self.bandwidth.min(self.n_frames - 1 - k)
    }
}
