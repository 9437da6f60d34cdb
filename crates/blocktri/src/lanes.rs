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
//!
//! [`Precision::Single`] keeps instead the unit lower factor `Λ` of `L = Λ diag(l_jj)`
//! (`λ_ij = l_ij / l_jj`, unchanged when the matrix is scaled) in single precision,
//! for preconditioners: solves stream `L` from memory, and 4-byte values instead of 8
//! are faster solves. The arithmetic stays double: `Λ w = b` forward, then
//! `x_j = (w_j / l_jj) / l_jj - sum_i λ_ij x_i` backward. That is exactly
//! `(L~ L~^T)^-1` for the rounded factor `L~ = Λ~ diag(l_jj)`: symmetric positive
//! definite whatever the rounding, so conjugate gradients stay valid.

use crate::cholesky::FactorParts;
use crate::matrix::{column_slices_mut, has_sliced_columns};
use crate::CholeskyFactor;
use faer::MatMut;
use std::sync::Arc;

/// Right-hand-side columns solved side by side.
pub const LANES: usize = 4;

/// One row of [`LANES`] interleaved right-hand sides.
pub type Lane = [f64; LANES];

/// How [`InterleavedCholesky`] keeps the strictly lower entries of `L`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// `l_ij` in double precision: faer's solve, bit for bit.
    Double,
    /// `λ_ij = l_ij / l_jj` in single precision: the exact inverse of a nearby
    /// symmetric positive definite matrix (for preconditioners). A factor with an entry
    /// above single precision's range is kept double; entries below its normal range
    /// become zero (still a unit lower factor).
    Single,
}

/// The strictly lower entries, by column.
#[derive(Debug, Clone)]
enum Entries {
    Double(Vec<f64>),
    Single(Vec<f32>),
}

/// Their row indices: 16 bits where the factor has at most 65,536 rows (every frame
/// of the meshes here: two bytes less per entry streamed), else 32.
#[derive(Debug, Clone, PartialEq, Eq)]
enum RowIndices {
    Narrow(Vec<u16>),
    Wide(Vec<u32>),
}

/// A stored row index.
trait RowIndex: Copy {
    fn get(self) -> usize;
}

impl RowIndex for u16 {
    #[inline(always)]
    fn get(self) -> usize {
        usize::from(self)
    }
}

impl RowIndex for u32 {
    #[inline(always)]
    fn get(self) -> usize {
        self as usize
    }
}

/// A row index type of the copy being built: `u16` or `u32`.
trait Narrowed: Sized {
    /// `i`, where it fits.
    fn narrowed(i: usize) -> Option<Self>;
    /// The indices, stored.
    fn indices(rows: Vec<Self>) -> RowIndices;
}

impl Narrowed for u16 {
    #[inline(always)]
    fn narrowed(i: usize) -> Option<Self> {
        u16::try_from(i).ok()
    }

    fn indices(rows: Vec<Self>) -> RowIndices {
        RowIndices::Narrow(rows)
    }
}

impl Narrowed for u32 {
    #[inline(always)]
    fn narrowed(i: usize) -> Option<Self> {
        u32::try_from(i).ok()
    }

    fn indices(rows: Vec<Self>) -> RowIndices {
        RowIndices::Wide(rows)
    }
}

/// The interleaved copy of a factor as it is built, column after column.
struct Building<I, V> {
    rows: Vec<I>,
    values: Vec<V>,
    col_ptr: Vec<u32>,
    inv_diag: Vec<f64>,
}

impl<I: Narrowed, V: Stored> Building<I, V> {
    /// Column `j` of `L`: its diagonal entry and the entries below it, explicit zeros
    /// left out; `None` where an index, entry or count does not fit.
    #[inline(always)]
    fn push_column(&mut self, diagonal: f64, below: impl Iterator<Item = (usize, f64)>) -> Option<()> {
        let d = diagonal.recip();
        for (i, l) in below.filter(|&(_, l)| l != 0.0) {
            self.rows.push(I::narrowed(i)?);
            self.values.push(V::store(l, d)?);
        }
        self.inv_diag.push(d);
        self.col_ptr.push(u32::try_from(self.rows.len()).ok()?);
        Some(())
    }
}

/// An entry type of the copy being built: `l_ij` as `f64`, or `λ_ij = l_ij / l_jj` as
/// `f32` (see [`Precision`]).
trait Stored: Sized {
    /// The stored form of `l` in a column whose diagonal's reciprocal is `d`; `None`
    /// where it is out of range.
    fn store(l: f64, d: f64) -> Option<Self>;
    /// The entries, stored.
    fn entries(values: Vec<Self>) -> Entries;
}

impl Stored for f64 {
    #[inline(always)]
    fn store(l: f64, _: f64) -> Option<Self> {
        Some(l)
    }

    fn entries(values: Vec<Self>) -> Entries {
        Entries::Double(values)
    }
}

impl Stored for f32 {
    #[inline(always)]
    fn store(l: f64, d: f64) -> Option<Self> {
        let lambda = (l * d) as f32;
        // Below f32's normal range (1.2e-38) an entry is flushed to zero: it changes
        // nothing that matters, and subnormal operands are slow.
        lambda.is_finite().then_some(if lambda.is_normal() { lambda } else { 0.0 })
    }

    fn entries(values: Vec<Self>) -> Entries {
        Entries::Single(values)
    }
}

/// A simplicial factor `P A P^T = L L^T` stored for interleaved solves: `L`'s strictly
/// lower entries by column (16- or 32-bit row indices, values as [`Precision`] says),
/// the reciprocals of its diagonal, and `P`. Where the entries lie, and `P`, can be
/// shared by the factors of one analysis ([`Self::share_structure`]).
#[derive(Debug, Clone)]
pub struct InterleavedCholesky {
    structure: Arc<Structure>,
    entries: Entries,
    inv_diag: Vec<f64>,
}

/// Where the strictly lower entries of `L` lie, and `P`.
#[derive(Debug, PartialEq, Eq)]
struct Structure {
    /// `perm[new] = old`.
    perm: Vec<u32>,
    col_ptr: Vec<u32>,
    rows: RowIndices,
}

impl InterleavedCholesky {
    /// The interleaved copy of a factor (simplicial or supernodal: a supernode's
    /// columns become sparse columns, its explicit zeros left out, which changes no
    /// bit of a solve with finite data), in double precision; `None` where its size or
    /// entry count does not fit 32-bit indices.
    pub fn from_factor(factor: &CholeskyFactor) -> Option<Self> {
        Self::with_precision(factor, Precision::Double)
    }

    /// [`Self::from_factor`] with the entries kept as `precision` says.
    pub fn with_precision(factor: &CholeskyFactor, precision: Precision) -> Option<Self> {
        let (parts, perm) = factor.parts()?;
        u32::try_from(perm.len()).ok()?;
        // In one pass, in the final index and value types; a single-precision copy with
        // an entry out of range gives way to a double one.
        let narrow = perm.len() <= 1 << 16;
        let single = || match narrow {
            true => Self::build::<u16, f32>(&parts, perm),
            false => Self::build::<u32, f32>(&parts, perm),
        };
        let double = || match narrow {
            true => Self::build::<u16, f64>(&parts, perm),
            false => Self::build::<u32, f64>(&parts, perm),
        };
        match precision {
            Precision::Single => single().or_else(double),
            Precision::Double => double(),
        }
    }

    /// The copy with row indices `I` and entries `V`; `None` where an index or the
    /// entry count does not fit, or an entry does not ([`Stored::store`]).
    fn build<I: Narrowed + RowIndex, V: Stored>(parts: &FactorParts<'_>, perm: &[usize]) -> Option<Self> {
        let n = perm.len();
        let bound = match parts {
            FactorParts::Simplicial { values, .. } => values.len(),
            FactorParts::Supernodal(llt) => llt.values().len(),
        };
        let mut copy = Building::<I, V> {
            rows: Vec::with_capacity(bound),
            values: Vec::with_capacity(bound),
            col_ptr: Vec::with_capacity(n + 1),
            inv_diag: Vec::with_capacity(n),
        };
        copy.col_ptr.push(0u32);
        match parts {
            FactorParts::Simplicial { col_ptr, row_idx, values } => {
                for j in 0..n {
                    let (start, end) = (col_ptr[j], col_ptr[j + 1]);
                    // faer stores each column's diagonal entry first.
                    if start == end || row_idx[start] != j {
                        return None;
                    }
                    copy.push_column(
                        values[start],
                        row_idx[start + 1..end].iter().copied().zip(values[start + 1..end].iter().copied()),
                    )?;
                }
            }
            FactorParts::Supernodal(llt) => {
                for s in 0..llt.symbolic().n_supernodes() {
                    let node = llt.supernode(s);
                    let (block, start, pattern) = (node.val(), node.start(), node.pattern());
                    let width = block.ncols();
                    for jj in 0..width {
                        // Column jj of the supernode, a slice (faer stores supernodes by
                        // columns): its diagonal block's part below the diagonal, then its
                        // rows in the supernode's pattern.
                        let column = block.col(jj).try_as_col_major()?.as_slice();
                        let inside = (start + jj + 1..start + width).zip(column[jj + 1..width].iter().copied());
                        let outside = pattern.iter().copied().zip(column[width..].iter().copied());
                        copy.push_column(column[jj], inside.chain(outside))?;
                    }
                }
            }
        }
        let Building { rows, values, col_ptr, inv_diag } = copy;
        // The solves index their lanes by these rows unchecked ([`Columns::row`]).
        if inv_diag.len() != n || rows.iter().any(|&i| i.get() >= n) {
            return None;
        }
        Some(Self {
            structure: Arc::new(Structure {
                perm: perm.iter().map(|&p| p as u32).collect(),
                col_ptr,
                rows: I::indices(rows),
            }),
            entries: V::entries(values),
            inv_diag,
        })
    }

    /// Takes `other`'s structure (row indices, column starts, permutation) in place of
    /// this factor's own where the two are equal, and says whether they are (the same
    /// allocation already counts). The frames of a sequence share one analysis, so
    /// their factors' structures are equal unless an entry cancels to an exact zero in
    /// one of them: shared, the row indices are in memory once and, while the frames'
    /// entries stream through, stay in cache (a third of the bytes of a
    /// single-precision solve).
    pub fn share_structure(&mut self, other: &Self) -> bool {
        if Arc::ptr_eq(&self.structure, &other.structure) {
            return true;
        }
        let equal = *self.structure == *other.structure;
        if equal {
            self.structure = Arc::clone(&other.structure);
        }
        equal
    }

    /// How the entries are kept ([`Precision::Single`] only where asked for and in
    /// range).
    pub fn precision(&self) -> Precision {
        match self.entries {
            Entries::Double(_) => Precision::Double,
            Entries::Single(_) => Precision::Single,
        }
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.inv_diag.len()
    }

    /// `perm[new] = old`: row `new` of the permuted system is row `old` of the original.
    pub fn permutation(&self) -> impl ExactSizeIterator<Item = usize> + '_ {
        self.structure.perm.iter().map(|&p| p as usize)
    }

    /// Solves `A X = B` in place (`x` holds `B` on entry), any number of columns: each
    /// four gathered into the factor's order, solved together, and scattered back.
    ///
    /// # Panics
    ///
    /// If `x` does not have [`Self::dim`] rows.
    pub fn solve_in_place(&self, mut x: MatMut<'_, f64>) {
        assert_eq!(x.nrows(), self.dim(), "one row per unknown");
        if !has_sliced_columns(x.as_ref()) {
            let mut copy = x.to_owned();
            self.solve_in_place(copy.as_mut());
            x.copy_from(&copy);
            return;
        }
        // Filled by the gather, not zeroed first (a frame's is hundreds of kilobytes).
        let mut y: Vec<Lane> = Vec::with_capacity(self.dim());
        let mut all = column_slices_mut(x);
        for columns in all.chunks_mut(LANES) {
            let width = columns.len();
            y.clear();
            y.extend(
                self.structure
                    .perm
                    .iter()
                    .map(|&old| std::array::from_fn(|c| if c < width { columns[c][old as usize] } else { 0.0 })),
            );
            self.solve_permuted(&mut y);
            for (yi, &old) in y.iter().zip(&self.structure.perm) {
                for (c, column) in columns.iter_mut().enumerate() {
                    column[old as usize] = yi[c];
                }
            }
        }
    }

    /// Solves `L L^T y = y` in place, `y` in the permuted order (`y[new]`), every lane
    /// an independent right-hand side.
    ///
    /// # Panics
    ///
    /// If `y.len()` is not [`Self::dim`].
    pub fn solve_permuted(&self, y: &mut [Lane]) {
        assert_eq!(y.len(), self.dim(), "one lane row per unknown");
        pulp::Arch::new().dispatch(Solve { factor: self, y });
    }
}

/// The columns of a factor as the kernels read them.
struct Columns<'a, I, T> {
    col_ptr: &'a [u32],
    rows: &'a [I],
    values: &'a [T],
    inv_diag: &'a [f64],
}

impl<I: RowIndex, T: Copy + Into<f64>> Columns<'_, I, T> {
    #[inline(always)]
    fn column(&self, j: usize) -> (&[I], &[T]) {
        let range = self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize;
        (&self.rows[range.clone()], &self.values[range])
    }

    /// Row `i` of `y`, unchecked: every stored row index is below the factor's
    /// dimension (checked when the copy is built), and the solves' `y` has one row per
    /// unknown ([`InterleavedCholesky::solve_permuted`] asserts it). The check per
    /// entry cost 13-17% of a frame solve's time (docs/solvers.md).
    #[inline(always)]
    fn row(y: &[Lane], i: I) -> &Lane {
        debug_assert!(i.get() < y.len());
        // SAFETY: `i < y.len()`, as above.
        unsafe { y.get_unchecked(i.get()) }
    }

    /// [`Self::row`], mutable.
    #[inline(always)]
    fn row_mut(y: &mut [Lane], i: I) -> &mut Lane {
        debug_assert!(i.get() < y.len());
        // SAFETY: `i < y.len()`, as in [`Self::row`].
        unsafe { y.get_unchecked_mut(i.get()) }
    }

    /// `y_i <- y_i - l_ij y_j` below the diagonal of column `j`.
    #[inline(always)]
    fn eliminate(&self, j: usize, yj: Lane, y: &mut [Lane]) {
        let (rows, values) = self.column(j);
        for (&i, &l) in rows.iter().zip(values) {
            let (l, yi) = (l.into(), Self::row_mut(y, i));
            for c in 0..LANES {
                yi[c] -= l * yj[c];
            }
        }
    }

    /// `sum_i l_ij y_i` over column `j`, from its last stored entry up.
    #[inline(always)]
    fn column_dot(&self, j: usize, y: &[Lane]) -> Lane {
        let (rows, values) = self.column(j);
        let mut acc = [0.0; LANES];
        for (&i, &l) in rows.iter().zip(values).rev() {
            let (l, yi): (f64, _) = (l.into(), Self::row(y, i));
            for c in 0..LANES {
                acc[c] += l * yi[c];
            }
        }
        acc
    }

    /// [`Self::column_dot`] in four partial sums, entries taken in turn from the last
    /// up and added `(s0 + s1) + (s2 + s3)`: four independent chains of additions
    /// instead of one (the latency of one addition per entry bounds a single chain).
    #[inline(always)]
    fn column_dot4(&self, j: usize, y: &[Lane]) -> Lane {
        let (rows, values) = self.column(j);
        let mut acc = [[0.0; LANES]; 4];
        let (rows4, values4) = (rows.rchunks_exact(4), values.rchunks_exact(4));
        let (rest_rows, rest_values) = (rows4.remainder(), values4.remainder());
        for (r, v) in rows4.zip(values4) {
            for q in 0..4 {
                // `rchunks` keep their own order: entry 3 of a chunk is the last.
                let (l, yi): (f64, _) = (v[3 - q].into(), Self::row(y, r[3 - q]));
                for c in 0..LANES {
                    acc[q][c] += l * yi[c];
                }
            }
        }
        for (q, (&i, &l)) in rest_rows.iter().zip(rest_values).rev().enumerate() {
            let (l, yi): (f64, _) = (l.into(), Self::row(y, i));
            for c in 0..LANES {
                acc[q][c] += l * yi[c];
            }
        }
        std::array::from_fn(|c| (acc[0][c] + acc[1][c]) + (acc[2][c] + acc[3][c]))
    }

    /// `L y = y` then `L^T y = y` in faer's order, `values` the `l_ij`.
    #[inline(always)]
    fn solve(&self, y: &mut [Lane]) {
        for j in 0..y.len() {
            let d = self.inv_diag[j];
            let yj = y[j].map(|v| v * d);
            y[j] = yj;
            self.eliminate(j, yj, y);
        }
        for j in (0..y.len()).rev() {
            let acc = self.column_dot(j, y);
            let d = self.inv_diag[j];
            let yj = &mut y[j];
            for c in 0..LANES {
                yj[c] = (yj[c] - acc[c]) * d;
            }
        }
    }

    /// `Λ w = y`, then `x_j = (w_j / l_jj) / l_jj - sum_i λ_ij x_i` for `j = n-1, ..., 0`,
    /// in place, `values` the `λ_ij`.
    #[inline(always)]
    fn solve_unit(&self, y: &mut [Lane]) {
        for j in 0..y.len() {
            self.eliminate(j, y[j], y);
        }
        for j in (0..y.len()).rev() {
            let acc = self.column_dot4(j, y);
            // Two products, not one with d^2, which could overflow where x does not.
            let d = self.inv_diag[j];
            let yj = &mut y[j];
            for c in 0..LANES {
                yj[c] = yj[c] * d * d - acc[c];
            }
        }
    }
}

/// One solve, compiled again for the widest vector unit the CPU has (AVX2 on x86-64
/// where present): pulp calls [`pulp::WithSimd::with_simd`] inside a function with
/// those target features, and everything below it is `#[inline(always)]` so that it
/// is compiled there (a closure is not inlined, and stays at the baseline SSE2). No
/// fused multiply-adds (Rust never contracts), so the bits are the same on every CPU.
struct Solve<'a> {
    factor: &'a InterleavedCholesky,
    y: &'a mut [Lane],
}

impl pulp::WithSimd for Solve<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let (f, y) = (self.factor, self.y);
        let (col_ptr, inv_diag) = (f.structure.col_ptr.as_slice(), f.inv_diag.as_slice());
        match (&f.structure.rows, &f.entries) {
            (RowIndices::Narrow(rows), Entries::Double(values)) => Columns { col_ptr, rows, values, inv_diag }.solve(y),
            (RowIndices::Wide(rows), Entries::Double(values)) => Columns { col_ptr, rows, values, inv_diag }.solve(y),
            (RowIndices::Narrow(rows), Entries::Single(values)) => {
                Columns { col_ptr, rows, values, inv_diag }.solve_unit(y)
            }
            (RowIndices::Wide(rows), Entries::Single(values)) => {
                Columns { col_ptr, rows, values, inv_diag }.solve_unit(y)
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

    /// `x = S b` for the interleaved solve `S` of `lanes`.
    fn apply(lanes: &InterleavedCholesky, b: &Mat<f64>) -> Mat<f64> {
        let mut x = b.clone();
        lanes.solve_in_place(x.as_mut());
        x
    }

    /// `grid(m, 0.01)`, its simplicial factor in nested-dissection order, and the
    /// factor's interleaved double-precision copy.
    fn simplicial(m: usize) -> (SparseColMat<usize, f64>, CholeskyFactor, InterleavedCholesky) {
        let a = grid(m, 0.01);
        let symbolic =
            CholeskySymbolic::analyse(a.symbolic(), &Ordering::NestedDissection, Factorisation::Simplicial).unwrap();
        let factor = symbolic.factorise(a.as_ref()).unwrap();
        let lanes = InterleavedCholesky::from_factor(&factor).unwrap();
        (a, factor, lanes)
    }

    #[test]
    fn interleaved_solves_are_faers_bit_for_bit_and_solve_the_system() {
        let (a, factor, lanes) = simplicial(23);
        let n = a.nrows();
        assert!(matches!(lanes.structure.rows, RowIndices::Narrow(_)));
        let b = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 7 + c * 13) % 11) as f64 - 5.0);
        let mut x = b.clone();
        factor.solve_in_place(x.as_mut());
        let y = apply(&lanes, &b);
        for i in 0..n {
            for c in 0..LANES {
                assert_eq!(y[(i, c)].to_bits(), x[(i, c)].to_bits(), "row {i}, column {c}");
            }
        }
        // Independently of faer's solve: A x = b to round-off.
        let ax = &a * &x;
        for c in 0..LANES {
            let r = (ax.col(c) - b.col(c)).norm_l2() / b.col(c).norm_l2();
            assert!(r < 1e-10, "column {c}: relative residual {r:e}");
        }
    }

    /// Six columns (a group of four and one of two), stored by columns and as the
    /// transpose of a row-major matrix (no column a slice): faer's bits either way.
    #[test]
    fn any_column_count_and_layout_gives_faers_bits() {
        let (a, factor, lanes) = simplicial(17);
        let n = a.nrows();
        let b = Mat::<f64>::from_fn(n, 6, |i, c| ((i * 3 + c * 7) % 17) as f64 - 8.0);
        let mut x = b.clone();
        factor.solve_in_place(x.as_mut());
        let by_columns = apply(&lanes, &b);
        let mut rows_first = b.transpose().to_owned();
        lanes.solve_in_place(rows_first.as_mut().transpose_mut());
        assert!(rows_first.as_ref().transpose().col(0).try_as_col_major().is_none());
        for i in 0..n {
            for c in 0..6 {
                assert_eq!(by_columns[(i, c)].to_bits(), x[(i, c)].to_bits(), "row {i}, column {c}");
                assert_eq!(rows_first[(c, i)].to_bits(), x[(i, c)].to_bits(), "row {i}, column {c}, transposed");
            }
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
            let y = apply(&lanes, &b);
            let scale = x.norm_max();
            for i in 0..n {
                for c in 0..LANES {
                    let d = (y[(i, c)] - x[(i, c)]).abs();
                    assert!(d <= 1e-12 * scale, "{ordering:?}: row {i}, column {c}: {d:e}");
                }
            }
        }
    }

    /// Two factors of one analysis share a structure and each still solves its own
    /// system; a factor of another pattern keeps its own.
    #[test]
    fn factors_of_one_analysis_share_their_structure_and_keep_their_solves() {
        let (one, two) = (grid(9, 0.01), grid(9, 0.5));
        let symbolic =
            CholeskySymbolic::analyse(one.symbolic(), &Ordering::NestedDissection, Factorisation::Simplicial).unwrap();
        let copy = |a: &SparseColMat<usize, f64>| {
            InterleavedCholesky::with_precision(&symbolic.factorise(a.as_ref()).unwrap(), Precision::Single).unwrap()
        };
        let (first, mut second) = (copy(&one), copy(&two));
        let b = Mat::<f64>::from_fn(81, LANES, |i, c| ((i * 5 + c * 3) % 7) as f64 - 3.0);
        let before = apply(&second, &b);
        assert!(!Arc::ptr_eq(&first.structure, &second.structure));
        assert!(second.share_structure(&first));
        assert!(Arc::ptr_eq(&first.structure, &second.structure));
        assert_eq!(apply(&second, &b), before);
        let residual = (&two * &before - &b).norm_l2() / b.norm_l2();
        assert!(residual < 1e-5, "{residual:e}");
        // The grid without a coupling: one entry fewer in its factor.
        let mut t: Vec<Triplet<usize, usize, f64>> = Vec::new();
        for j in 0..81 {
            let (col, rows, vals) = (j, two.row_idx_of_col(j), two.val_of_col(j));
            for (i, &v) in rows.zip(vals) {
                if (i, col) != (1, 0) && (i, col) != (0, 1) {
                    t.push(Triplet::new(i, col, v));
                }
            }
        }
        let cut = SparseColMat::try_new_from_triplets(81, 81, &t).unwrap();
        let mut own = InterleavedCholesky::with_precision(
            &CholeskySymbolic::analyse(cut.symbolic(), &Ordering::NestedDissection, Factorisation::Simplicial)
                .unwrap()
                .factorise(cut.as_ref())
                .unwrap(),
            Precision::Single,
        )
        .unwrap();
        assert!(!own.share_structure(&first));
        assert!(!Arc::ptr_eq(&own.structure, &first.structure));
    }

    #[test]
    fn single_precision_solves_are_a_symmetric_positive_definite_inverse_near_the_exact_one() {
        // Condition about 8 / 0.01 = 800.
        let a = grid(23, 0.01);
        let n = a.nrows();
        for method in [Factorisation::Simplicial, Factorisation::Supernodal] {
            let symbolic = CholeskySymbolic::analyse(a.symbolic(), &Ordering::NestedDissection, method).unwrap();
            let factor = symbolic.factorise(a.as_ref()).unwrap();
            let lanes = InterleavedCholesky::with_precision(&factor, Precision::Single).unwrap();
            assert_eq!(lanes.precision(), Precision::Single);
            let b = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 7 + c * 13) % 11) as f64 - 5.0);
            let x = apply(&lanes, &b);
            // Near A^-1: single precision's rounding (6e-8) times a modest factor (3.8e-8
            // measured), far from double's 1e-15.
            let ax = &a * &x;
            for c in 0..LANES {
                let r = (ax.col(c) - b.col(c)).norm_l2() / b.col(c).norm_l2();
                assert!(r < 1e-6 && r > 0.0, "{method:?}, column {c}: relative residual {r:e}");
            }
            // Symmetric to double rounding, and positive: u^T S v = v^T S u, u^T S u > 0.
            let u = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 3 + c * 5) % 7) as f64 - 3.0);
            let su = apply(&lanes, &u);
            for c in 0..LANES {
                let (usb, bsu) = (u.col(c).transpose() * x.col(c), b.col(c).transpose() * su.col(c));
                assert!((usb - bsu).abs() <= 1e-12 * usb.abs().max(bsu.abs()), "{method:?}: {usb} against {bsu}");
                assert!(u.col(c).transpose() * su.col(c) > 0.0);
            }
        }
    }

    #[test]
    fn entries_out_of_single_range_keep_the_factor_double() {
        // l_11 = 1e-30, l_21 = 1e-20 / 1e-30 = 1e10, so λ_21 = 1e40 > f32::MAX.
        let t =
            [Triplet::new(0, 0, 1e-60), Triplet::new(1, 0, 1e-20), Triplet::new(0, 1, 1e-20), Triplet::new(1, 1, 2e20)];
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(2, 2, &t).unwrap();
        let symbolic = CholeskySymbolic::analyse(a.symbolic(), &Ordering::Natural, Factorisation::Simplicial).unwrap();
        let factor = symbolic.factorise(a.as_ref()).unwrap();
        let lanes = InterleavedCholesky::with_precision(&factor, Precision::Single).unwrap();
        assert_eq!(lanes.precision(), Precision::Double);
        let b = Mat::<f64>::from_fn(2, LANES, |i, c| (i + c) as f64 + 1.0);
        let x = apply(&lanes, &b);
        let mut exact = b.clone();
        factor.solve_in_place(exact.as_mut());
        for c in 0..LANES {
            for i in 0..2 {
                assert_eq!(x[(i, c)].to_bits(), exact[(i, c)].to_bits());
            }
        }
    }

    #[test]
    fn entries_below_single_range_become_zero() {
        // λ_21 = 1e-40, subnormal in f32.
        let t =
            [Triplet::new(0, 0, 1.0), Triplet::new(1, 0, 1e-40), Triplet::new(0, 1, 1e-40), Triplet::new(1, 1, 3.0)];
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(2, 2, &t).unwrap();
        let symbolic = CholeskySymbolic::analyse(a.symbolic(), &Ordering::Natural, Factorisation::Simplicial).unwrap();
        let lanes =
            InterleavedCholesky::with_precision(&symbolic.factorise(a.as_ref()).unwrap(), Precision::Single).unwrap();
        assert_eq!(lanes.precision(), Precision::Single);
        let Entries::Single(values) = &lanes.entries else { unreachable!() };
        assert_eq!(values, &[0.0]);
        // Then M = diag(1, 3 - 1e-80) = diag(1, 3): x = (b_1, b_2 / 3).
        let b = Mat::<f64>::from_fn(2, LANES, |i, c| (i + c) as f64 + 1.0);
        let x = apply(&lanes, &b);
        for c in 0..LANES {
            assert_eq!(x[(0, c)], b[(0, c)]);
            assert!((x[(1, c)] - b[(1, c)] / 3.0).abs() <= 1e-15 * b[(1, c)]);
        }
    }

    #[test]
    fn factors_of_more_than_65536_rows_keep_32_bit_indices_and_solve_alike() {
        // A path of 70,000 unknowns (eliminated from the far end): row indices up to
        // 69,999, beyond 16 bits.
        let n = 70_000;
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(i, i, 2.5));
            if i + 1 < n {
                t.push(Triplet::new(i, i + 1, -1.0));
                t.push(Triplet::new(i + 1, i, -1.0));
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
        let reversed = Ordering::Custom((0..n).rev().collect());
        let symbolic = CholeskySymbolic::analyse(a.symbolic(), &reversed, Factorisation::Simplicial).unwrap();
        let factor = symbolic.factorise(a.as_ref()).unwrap();
        let b = Mat::<f64>::from_fn(n, LANES, |i, c| ((i * 7 + c * 13) % 11) as f64 - 5.0);
        let mut exact = b.clone();
        factor.solve_in_place(exact.as_mut());
        let lanes = InterleavedCholesky::from_factor(&factor).unwrap();
        assert!(matches!(lanes.structure.rows, RowIndices::Wide(_)));
        let x = apply(&lanes, &b);
        for c in 0..LANES {
            for i in 0..n {
                assert_eq!(x[(i, c)].to_bits(), exact[(i, c)].to_bits(), "row {i}, column {c}");
            }
        }
        let single = InterleavedCholesky::with_precision(&factor, Precision::Single).unwrap();
        let xs = apply(&single, &b);
        let scale = exact.norm_max();
        for c in 0..LANES {
            for i in 0..n {
                assert!((xs[(i, c)] - exact[(i, c)]).abs() <= 1e-6 * scale, "row {i}, column {c}");
            }
        }
    }
}
