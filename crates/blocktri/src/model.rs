//! A model problem for benchmarks and examples: a thin 3D grid, the product of a
//! 2D grid in space and a path in time, as the 3D+t operator of a still surface is.

use crate::matrix::to_faer_triplets;
use crate::{BlockTriError, BlockTridiagonal};
use faer::sparse::SparseColMat;

/// `H (x) (A_2D + shift I) + P (x) (coupling I)`: K frames of the 5-point Laplacian of a
/// `side x side` grid plus `shift` on the diagonal, joined in time by `-coupling` (the
/// path Laplacian `P`, so frame k's diagonal also gains `coupling` per neighbour frame).
/// Symmetric positive definite for `shift > 0`.
pub fn grid_in_time(side: usize, frames: usize, coupling: f64, shift: f64) -> Result<BlockTridiagonal, BlockTriError> {
    let n = side * side;
    let id = |x: usize, y: usize| y * side + x;
    let block = |k: usize| {
        let neighbours = (k > 0) as usize + (k + 1 < frames) as usize;
        let mut t = Vec::with_capacity(5 * n);
        for y in 0..side {
            for x in 0..side {
                let i = id(x, y);
                let mut degree = 0.0;
                let mut link = |j: usize, t: &mut Vec<(usize, usize, f64)>| {
                    t.push((i, j, -1.0));
                    degree += 1.0;
                };
                if x > 0 {
                    link(id(x - 1, y), &mut t);
                }
                if x + 1 < side {
                    link(id(x + 1, y), &mut t);
                }
                if y > 0 {
                    link(id(x, y - 1), &mut t);
                }
                if y + 1 < side {
                    link(id(x, y + 1), &mut t);
                }
                t.push((i, i, degree + shift + coupling * neighbours as f64));
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &to_faer_triplets(&t))
            .map_err(|e| BlockTriError::Kernel { step: "the model problem's block", reason: format!("{e:?}") })
    };
    let diagonal = (0..frames).map(block).collect::<Result<Vec<_>, _>>()?;
    BlockTridiagonal::new(diagonal, vec![vec![-coupling; n]; frames.saturating_sub(1)])
}
