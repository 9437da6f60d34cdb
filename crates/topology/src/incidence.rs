//! The signed vertex-edge incidence `d0` of the complex (paper Eq. 1).

use crate::sequence::SequenceComplex;
use sprs::{CsMat, TriMat};

impl SequenceComplex {
    /// `d0`: one row per edge (global edge ids), one column per vertex (global vertex
    /// ids), `(d0 f)(a b) = f(b) - f(a)`: `-1` at the tail, `+1` at the head.
    ///
    /// Spatial edge `[i, j]` (`i < j`) runs from `i` to `j`; temporal edge
    /// `(i,k)-(i,k+1)` runs forward in time. The Laplacian does not depend on these
    /// orientations.
    pub fn d0(&self) -> CsMat<f64> {
        let c = self.counts();
        let mut t = TriMat::with_capacity((c.edges(), c.vertices), 2 * c.edges());
        let edges = self.surface().edges();
        for k in 0..self.n_frames() {
            for (e, &[i, j]) in edges.iter().enumerate() {
                let row = self.spatial_edge(k, e);
                t.add_triplet(row, self.vertex(k, i), -1.0);
                t.add_triplet(row, self.vertex(k, j), 1.0);
            }
        }
        for k in 0..self.n_slabs() {
            for i in 0..self.n_vertices_per_frame() {
                let row = self.temporal_edge(k, i);
                t.add_triplet(row, self.vertex(k, i), -1.0);
                t.add_triplet(row, self.vertex(k + 1, i), 1.0);
            }
        }
        t.to_csr()
    }
}

#[cfg(test)]
mod tests {
    use crate::{SequenceComplex, SurfaceTopology};

    #[test]
    fn d0_rows_are_tail_minus_head_and_kill_constants() {
        let s = SurfaceTopology::new(4, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]).unwrap();
        let seq = SequenceComplex::new(s, 3).unwrap();
        let d0 = seq.d0();
        assert_eq!(d0.shape(), (3 * 6 + 2 * 4, 12));
        assert_eq!(d0.nnz(), 2 * (3 * 6 + 2 * 4));
        for (r, row) in d0.outer_iterator().enumerate() {
            let vals: Vec<f64> = row.iter().map(|(_, &v)| v).collect();
            assert_eq!(vals.iter().sum::<f64>(), 0.0, "row {r}");
            assert_eq!(vals.len(), 2);
        }
        // Temporal edge (1, 1)-(1, 2): row K E + 1 V + 1 = 23, columns 5 and 9.
        let row = d0.outer_view(23).unwrap();
        assert_eq!(row.get(5), Some(&-1.0));
        assert_eq!(row.get(9), Some(&1.0));
    }
}
