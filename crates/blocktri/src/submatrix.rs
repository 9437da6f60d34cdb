//! Principal submatrices of a general symmetric sparse matrix: what a direct solver
//! factorises once fixed unknowns are eliminated. ([`crate::BlockTridiagonal::principal`]
//! does the same on the block structure.)

use crate::{BlockTriError, ShapeError};
use faer::sparse::{SparseColMat, Triplet};
use sprs::CsMatView;

/// `A[u, u] + diag(shift(u_j))`: the rows and columns `unknowns` (in this order) of the
/// symmetric CSR matrix `a`, with `shift(u_j)` added to diagonal entry `j` where given,
/// as a CSC matrix. `a` is read by rows, which are its columns as it is symmetric.
///
/// An unknown out of range, or one given twice, is a [`ShapeError`].
///
/// ```
/// use spacetime_blocktri::principal_submatrix;
/// let a = sprs::CsMat::new((3, 3), vec![0, 2, 5, 7], vec![0, 1, 0, 1, 2, 1, 2], vec![2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 2.0]);
/// let m = principal_submatrix(a.view(), &[2, 0], Some(&|u| u as f64))?;
/// assert_eq!(m.to_dense()[(0, 0)], 4.0); // a_22 + shift(2)
/// assert_eq!(m.to_dense()[(1, 1)], 2.0); // a_00 + shift(0)
/// assert_eq!(m.to_dense()[(0, 1)], 0.0); // a_20
/// # Ok::<(), spacetime_blocktri::BlockTriError>(())
/// ```
pub fn principal_submatrix(
    a: CsMatView<'_, f64>,
    unknowns: &[usize],
    shift: Option<&dyn Fn(usize) -> f64>,
) -> Result<SparseColMat<usize, f64>, BlockTriError> {
    let n = a.rows();
    if a.cols() != n {
        return Err(ShapeError::NotSquare { rows: n, cols: a.cols() }.into());
    }
    let mut index = vec![usize::MAX; n];
    for (j, &u) in unknowns.iter().enumerate() {
        match index.get_mut(u) {
            Some(slot) if *slot == usize::MAX => *slot = j,
            _ => return Err(ShapeError::Unknown { index: u, dim: n }.into()),
        }
    }
    let mut t = Vec::new();
    for (c, &u) in unknowns.iter().enumerate() {
        if let Some(row) = a.outer_view(u) {
            t.extend(row.iter().filter(|&(b, _)| index[b] != usize::MAX).map(|(b, &x)| Triplet::new(index[b], c, x)));
        }
        if let Some(s) = shift {
            t.push(Triplet::new(c, c, s(u)));
        }
    }
    let m = unknowns.len();
    SparseColMat::try_new_from_triplets(m, m, &t)
        .map_err(|e| BlockTriError::Kernel { step: "principal submatrix", reason: format!("{e:?}") })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 4 x 4 path Laplacian plus the identity, dense.
    fn path() -> (sprs::CsMat<f64>, [[f64; 4]; 4]) {
        let d = [[3.0, -1.0, 0.0, 0.0], [-1.0, 3.0, -1.0, 0.0], [0.0, -1.0, 3.0, -1.0], [0.0, 0.0, -1.0, 2.0]];
        let mut t = sprs::TriMat::new((4, 4));
        for (i, row) in d.iter().enumerate() {
            for (j, &x) in row.iter().enumerate() {
                if x != 0.0 {
                    t.add_triplet(i, j, x);
                }
            }
        }
        (t.to_csr(), d)
    }

    #[test]
    fn matches_the_dense_submatrix_in_the_order_given() {
        let (a, d) = path();
        let u = [3, 1, 2];
        let m = principal_submatrix(a.view(), &u, Some(&|i| 10.0 * i as f64)).unwrap().to_dense();
        for (r, &ur) in u.iter().enumerate() {
            for (c, &uc) in u.iter().enumerate() {
                let shift = if r == c { 10.0 * ur as f64 } else { 0.0 };
                assert_eq!(m[(r, c)], d[ur][uc] + shift, "({r}, {c})");
            }
        }
    }

    #[test]
    fn refuses_repeated_and_out_of_range_unknowns() {
        let (a, _) = path();
        for u in [&[0, 0][..], &[1, 4][..]] {
            let e = principal_submatrix(a.view(), u, None).unwrap_err();
            assert!(matches!(e, BlockTriError::Shape(ShapeError::Unknown { .. })), "{u:?}: {e}");
        }
    }
}
