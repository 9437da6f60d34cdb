//! Simplicial Cholesky solves with the right-hand sides interleaved: four columns side by
//! side in each row (`[f64; LANES]`), so one pass over `L` serves four columns and each
//! stored entry costs one four-wide multiply-add on contiguous memory.
//!
//! With `P A P^T = L L^T`, a solve is `x = P^T L^-T L^-1 P b`:
//!
//! - forward, `j = 0, 1, ...`: `y_j <- y_j / l_jj`, then `y_i <- y_i - l_ij y_j` below;
//! - backward, `j = n-1, ...`: `y_j <- (y_j - sum_i l_ij y_i) / l_jj`, the sum taken from
//!   the last stored entry of column `j` up,
//!
//! each division a product with `1 / l_jj`. That is the order of faer's simplicial
//! solve, so the result is bit for bit faer's (tested).

use crate::cholesky::FactorParts;
use crate::CholeskyFactor;

/// Right-hand-side columns solved side by side.
pub const LANES: usize = 4;

/// One row of [`LANES`] interleaved right-hand sides.
pub type Lane = [f64; LANES];

/// A simplicial factor `P A P^T = L L^T` stored for interleaved solves: `L`'s strictly
/// lower entries by column (32-bit row indices), the reciprocals of its diagonal, and
/// `P`.
#[derive(Debug, Clone)]
pub struct InterleavedCholesky {
    /// `perm[new] = old`.
    perm: Vec<u32>,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    values: Vec<f64>,
    inv_diag: Vec<f64>,
}

impl InterleavedCholesky {
    /// The interleaved copy of a factor (simplicial or supernodal: a supernode's
    /// columns become sparse columns, its explicit zeros left out, which changes no
    /// bit of a solve with finite data); `None` where its size or entry count does not
    /// fit 32-bit indices.
    pub fn from_factor(factor: &CholeskyFactor) -> Option<Self> {
        let (parts, perm) = factor.parts()?;
        let n = perm.len();
        u32::try_from(n).ok()?;
        let mut lanes = Self {
            perm: perm.iter().map(|&p| p as u32).collect(),
            col_ptr: Vec::with_capacity(n + 1),
            row_idx: Vec::new(),
            values: Vec::new(),
            inv_diag: Vec::with_capacity(n),
        };
        lanes.col_ptr.push(0);
        match parts {
            FactorParts::Simplicial { col_ptr, row_idx, values } => {
                for j in 0..n {
                    let (start, end) = (col_ptr[j], col_ptr[j + 1]);
                    // faer stores each column's diagonal entry first.
                    if start == end || row_idx[start] != j {
                        return None;
                    }
                    let below = (start + 1..end).map(|p| (row_idx[p], values[p]));
                    lanes.push_column(values[start], below)?;
                }
            }
            FactorParts::Supernodal(llt) => {
                for s in 0..llt.symbolic().n_supernodes() {
                    let node = llt.supernode(s);
                    let (block, start, pattern) = (node.val(), node.start(), node.pattern());
                    let width = block.ncols();
                    for jj in 0..width {
                        let inside = (jj + 1..width).map(|ii| (start + ii, block[(ii, jj)]));
                        let outside = pattern.iter().enumerate().map(|(q, &i)| (i, block[(width + q, jj)]));
                        lanes.push_column(block[(jj, jj)], inside.chain(outside))?;
                    }
                }
            }
        }
        (lanes.inv_diag.len() == n).then_some(lanes)
    }

    /// Appends column `j` of `L`: its diagonal entry and the entries below it.
    fn push_column(&mut self, diagonal: f64, below: impl Iterator<Item = (usize, f64)>) -> Option<()> {
        for (i, l) in below.filter(|&(_, l)| l != 0.0) {
            self.row_idx.push(u32::try_from(i).ok()?);
            self.values.push(l);
        }
        self.inv_diag.push(diagonal.recip());
        self.col_ptr.push(u32::try_from(self.row_idx.len()).ok()?);
        Some(())
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.inv_diag.len()
    }

    /// `perm[new] = old`: row `new` of the permuted system is row `old` of the original.
    pub fn permutation(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.perm.iter().map(|&p| p as usize)
    }

    /// Solves `L L^T y = y` in place, `y` in the permuted order (`y[new]`), every lane
    /// an independent right-hand side.
    ///
    /// # Panics
    ///
    /// If `y.len()` is not [`Self::dim`].
    pub fn solve_permuted(&self, y: &mut [Lane]) {
        assert_eq!(y.len(), self.dim(), "one lane row per unknown");
        // Compiled again for the widest vector unit the CPU has; without fused
        // multiply-adds (Rust never contracts), so the bits are the same on every CPU.
        pulp::Arch::new().dispatch(|| {
            self.forward(y);
            self.backward(y);
        });
    }

    #[inline(always)]
    fn column(&self, j: usize) -> (&[u32], &[f64]) {
        let range = self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize;
        (&self.row_idx[range.clone()], &self.values[range])
    }

    #[inline(always)]
    fn forward(&self, y: &mut [Lane]) {
        for j in 0..self.dim() {
            let d = self.inv_diag[j];
            let yj = y[j].map(|v| v * d);
            y[j] = yj;
            let (rows, values) = self.column(j);
            for (&i, &l) in rows.iter().zip(values) {
                let yi = &mut y[i as usize];
                for c in 0..LANES {
                    yi[c] -= l * yj[c];
                }
            }
        }
    }

    #[inline(always)]
    fn backward(&self, y: &mut [Lane]) {
        for j in (0..self.dim()).rev() {
            let (rows, values) = self.column(j);
            let mut acc = [0.0; LANES];
            for (&i, &l) in rows.iter().zip(values).rev() {
                let yi = &y[i as usize];
                for c in 0..LANES {
                    acc[c] += l * yi[c];
                }
            }
            let d = self.inv_diag[j];
            let yj = &mut y[j];
            for c in 0..LANES {
                yj[c] = (yj[c] - acc[c]) * d;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CholeskySymbolic, Factorisation, Ordering};
    use faer::sparse::{SparseColMat, Triplet};
    use faer::Mat;

    /// The 2D five-point Laplacian on an `m x m` grid plus `shift I`.
    fn grid(m: usize, shift: f64) -> SparseColMat<usize, f64> {
        let mut t = Vec::new();
        for i in 0..m {
            for j in 0..m {
                let a = i * m + j;
                t.push(Triplet::new(a, a, 4.0 + shift));
                for (di, dj) in [(1, 0), (0, 1)] {
                    if i + di < m && j + dj < m {
                        let b = (i + di) * m + j + dj;
                        t.push(Triplet::new(a, b, -1.0));
                        t.push(Triplet::new(b, a, -1.0));
                    }
                }
            }
        }
        SparseColMat::try_new_from_triplets(m * m, m * m, &t).unwrap()
    }

    #[test]
    fn interleaved_solves_are_faers_bit_for_bit_and_solve_the_system() {
        let a = grid(23, 0.01);
        let n = a.nrows();
        let symbolic =
            CholeskySymbolic::analyse(a.symbolic(), &Ordering::NestedDissection, Factorisation::Simplicial).unwrap();
        let factor = symbolic.factorise(a.as_ref()).unwrap();
        let lanes = InterleavedCholesky::from_factor(&factor).unwrap();
        let b = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 7 + c * 13) % 11) as f64 - 5.0);
        let mut x = b.clone();
        factor.solve_in_place(x.as_mut());
        let perm: Vec<usize> = lanes.permutation().collect();
        let mut y: Vec<Lane> = perm.iter().map(|&old| std::array::from_fn(|c| b[(old, c)])).collect();
        lanes.solve_permuted(&mut y);
        for (new, &old) in perm.iter().enumerate() {
            for c in 0..LANES {
                assert_eq!(y[new][c].to_bits(), x[(old, c)].to_bits(), "row {old}, column {c}");
            }
        }
        // Independently of faer's solve: A x = b to round-off.
        let ax = &a * &x;
        for c in 0..LANES {
            let r = (ax.col(c) - b.col(c)).norm_l2() / b.col(c).norm_l2();
            assert!(r < 1e-10, "column {c}: relative residual {r:e}");
        }
    }

    #[test]
    fn interleaved_copies_of_supernodal_factors_solve_as_faers_do() {
        let a = grid(31, 1e-3);
        let n = a.nrows();
        for ordering in [Ordering::NestedDissection, Ordering::Amd, Ordering::Natural] {
            let symbolic = CholeskySymbolic::analyse(a.symbolic(), &ordering, Factorisation::Supernodal).unwrap();
            assert!(symbolic.is_supernodal());
            let factor = symbolic.factorise(a.as_ref()).unwrap();
            let lanes = InterleavedCholesky::from_factor(&factor).unwrap();
            let b = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 5 + c * 3) % 13) as f64 - 6.0);
            let mut x = b.clone();
            factor.solve_in_place(x.as_mut());
            let perm: Vec<usize> = lanes.permutation().collect();
            let mut y: Vec<Lane> = perm.iter().map(|&old| std::array::from_fn(|c| b[(old, c)])).collect();
            lanes.solve_permuted(&mut y);
            let scale = x.norm_max();
            for (new, &old) in perm.iter().enumerate() {
                for c in 0..LANES {
                    let d = (y[new][c] - x[(old, c)]).abs();
                    assert!(d <= 1e-12 * scale, "{ordering:?}: row {old}, column {c}: {d:e}");
                }
            }
        }
    }
}
