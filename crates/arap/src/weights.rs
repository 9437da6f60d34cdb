//! The spoke weights of the 4D iteration, kept compactly.

use rayon::prelude::*;
use sprs::CsMat;

/// Rows per task where the weights are copied.
const ROWS: usize = 4096;

/// The ARAP weights of every window vertex's spokes, `w_ab = -W_ab` for `b != a`
/// (docs/conventions.md, "Editing": the weights are the negated off-diagonal
/// stiffness), by rows in the stiffness's order, with 32-bit neighbour indices: 12
/// bytes per spoke where the stiffness (its diagonal included, 64-bit indices) takes
/// 16 per entry. What the local and global steps read, once the systems are set up.
pub(crate) struct SpokeWeights {
    /// Row `a`'s spokes are `start[a]..start[a + 1]`.
    start: Vec<usize>,
    neighbours: Vec<u32>,
    weights: Vec<f64>,
}

impl SpokeWeights {
    /// The weights of `w`'s rows, or `None` where it has more than `u32::MAX` columns
    /// (no window held in memory has).
    pub(crate) fn new(w: &CsMat<f64>) -> Option<Self> {
        u32::try_from(w.cols()).ok()?;
        let rows = w.rows();
        let counts: Vec<usize> =
            (0..rows).into_par_iter().map(|a| row(w, a).0.iter().filter(|&&b| b != a).count()).collect();
        let mut start = Vec::with_capacity(rows + 1);
        start.push(0);
        for c in counts {
            start.push(start.last().copied().unwrap_or(0) + c);
        }
        let total = start[rows];
        let (mut neighbours, mut weights) = (vec![0u32; total], vec![0.0; total]);
        // Chunks of rows in parallel, each into its own range of the two arrays.
        let mut pieces: Vec<(std::ops::Range<usize>, &mut [u32], &mut [f64])> = Vec::new();
        let (mut n_rest, mut w_rest) = (neighbours.as_mut_slice(), weights.as_mut_slice());
        for first in (0..rows).step_by(ROWS) {
            let rows = first..(first + ROWS).min(rows);
            let len = start[rows.end] - start[rows.start];
            let (n, nr) = std::mem::take(&mut n_rest).split_at_mut(len);
            let (v, wr) = std::mem::take(&mut w_rest).split_at_mut(len);
            (n_rest, w_rest) = (nr, wr);
            pieces.push((rows, n, v));
        }
        pieces.into_par_iter().for_each(|(rows, n, v)| {
            let spokes = rows.flat_map(|a| {
                let (columns, entries) = row(w, a);
                columns.iter().zip(entries).filter(move |&(&b, _)| b != a)
            });
            for ((n, v), (&b, &entry)) in n.iter_mut().zip(v.iter_mut()).zip(spokes) {
                // Below u32::MAX: checked above.
                *n = b as u32;
                *v = -entry;
            }
        });
        Some(Self { start, neighbours, weights })
    }

    /// Vertex `a`'s spokes `(b, w_ab)`, in the stiffness's order.
    #[inline(always)]
    pub(crate) fn row(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.start[a]..self.start[a + 1];
        self.neighbours[range.clone()].iter().zip(&self.weights[range]).map(|(&b, &w)| (b as usize, w))
    }
}

/// Row `a` of `w`: its column indices and entries (none past its last row).
#[inline(always)]
fn row(w: &CsMat<f64>, a: usize) -> (&[usize], &[f64]) {
    w.outer_view(a).map_or((&[], &[]), |r| r.into_raw_storage())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each row's spokes are its off-diagonal entries negated, in order; a row without
    /// a diagonal entry or without entries at all is read as it is.
    #[test]
    fn the_spokes_are_the_negated_off_diagonal_entries() {
        let mut t = sprs::TriMat::new((5, 5));
        for (r, c, v) in
            [(0, 0, 3.0), (0, 2, -1.0), (0, 4, -2.0), (1, 3, -0.5), (3, 1, -0.5), (4, 4, 1.0), (4, 0, -2.0)]
        {
            t.add_triplet(r, c, v);
        }
        let w: CsMat<f64> = t.to_csr();
        let spokes = SpokeWeights::new(&w).unwrap();
        let rows: Vec<Vec<(usize, f64)>> = (0..5).map(|a| spokes.row(a).collect()).collect();
        assert_eq!(rows, vec![vec![(2, 1.0), (4, 2.0)], vec![(3, 0.5)], vec![], vec![(1, 0.5)], vec![(0, 2.0)]]);
    }
}
