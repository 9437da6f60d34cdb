//! faer's sparse Cholesky with a chosen ordering and a symbolic/numeric split.

use crate::matrix::same_pattern;
use crate::{memory, nested_dissection, BlockTriError, Ordering, ShapeError};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use std::sync::Arc;

/// Supernodal or simplicial factorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Factorisation {
    /// faer's flop-ratio heuristic.
    Auto,
    /// Dense supernodes: the fast choice beyond about 10k unknowns (docs/solvers.md).
    #[default]
    Supernodal,
    /// Column by column.
    Simplicial,
}

/// The symbolic analysis of a sparse Cholesky factorisation (ordering, elimination
/// tree, structure of the factor): computed once per pattern and shared, for instance by
/// all the frames of a sequence, whose diagonal blocks have one pattern.
#[derive(Debug, Clone)]
pub struct CholeskySymbolic {
    inner: Arc<SymbolicCholesky<usize>>,
    /// The analysed pattern, as given (column counts and row order included).
    pattern: Arc<SymbolicSparseColMat<usize>>,
}

impl CholeskySymbolic {
    /// Analyses a symmetric pattern (both triangles or the lower one).
    pub fn analyse(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        ordering: &Ordering,
        method: Factorisation,
    ) -> Result<Self, BlockTriError> {
        if *ordering == Ordering::LeastFill {
            // The two analyses side by side (AMD takes a fifth of METIS's time).
            let (nd, amd) = rayon::join(
                || Self::analyse(pattern, &Ordering::NestedDissection, method),
                || Self::analyse(pattern, &Ordering::Amd, method),
            );
            let (nd, amd) = (nd?, amd?);
            return Ok(if amd.fills_less_than(&nd) { amd } else { nd });
        }
        let n = pattern.nrows();
        let perm: Option<(Vec<usize>, Vec<usize>)> = match ordering {
            Ordering::NestedDissection => Some(with_inverse(nested_dissection(pattern)?)?),
            Ordering::Custom(p) => Some(with_inverse(p.clone())?),
            // faer's unpermuted simplicial path mishandles a lower-triangle input
            // (0.24.4): the identity goes through the permuted path instead.
            Ordering::Natural => Some(with_inverse((0..n).collect())?),
            Ordering::Amd | Ordering::LeastFill => None,
        };
        if let Some((fwd, _)) = &perm {
            if fwd.len() != n {
                return Err(BlockTriError::Ordering(format!(
                    "a permutation of {} entries for {n} unknowns",
                    fwd.len()
                )));
            }
        }
        let perm_ref = perm.as_ref().map(|(f, i)| faer::perm::PermRef::new_checked(f, i, n));
        let ord = match (ordering, perm_ref) {
            (_, Some(p)) => SymmetricOrdering::Custom(p),
            (Ordering::Amd, None) => SymmetricOrdering::Amd,
            _ => SymmetricOrdering::Identity,
        };
        let threshold = match method {
            Factorisation::Auto => SupernodalThreshold::AUTO,
            Factorisation::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
            Factorisation::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
        };
        let params = CholeskySymbolicParams { supernodal_flop_ratio_threshold: threshold, ..Default::default() };
        let lower = lower_pattern(pattern);
        let inner = factorize_symbolic_cholesky(lower.as_ref(), Side::Lower, ord, params)
            .map_err(|e| BlockTriError::Ordering(format!("symbolic analysis failed: {e:?}")))?;
        let pattern = Arc::new(SymbolicSparseColMat::new_unsorted_checked(
            pattern.nrows(),
            pattern.ncols(),
            pattern.col_ptr().to_vec(),
            pattern.col_nnz().map(<[usize]>::to_vec),
            pattern.row_idx().to_vec(),
        ));
        Ok(Self { inner: Arc::new(inner), pattern })
    }

    /// Whether `pattern` is the one analysed (so [`Self::factorise`] applies to it).
    pub fn matches(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        same_pattern(pattern, self.pattern.as_ref().as_ref())
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.inner.nrows()
    }

    /// Stored entries of the factor `L` (for a supernodal factor, the dense supernode
    /// storage, as CHOLMOD counts it).
    pub fn factor_len(&self) -> usize {
        self.inner.len_val()
    }

    /// Entries of the factor's lower trapezoid: for a supernodal factor, each
    /// supernode's `w (w + 1) / 2 + w r` (its `w` columns, `r` rows below them) without
    /// the strict upper triangle of its dense diagonal block that [`Self::factor_len`]
    /// stores; the count CHOLMOD's `L` reports (relaxation's explicit zeros included).
    pub fn factor_nnz(&self) -> usize {
        match self.inner.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => s.len_val(),
            SymbolicCholeskyRaw::Supernodal(s) => (0..s.n_supernodes())
                .map(|k| {
                    let w = s.supernode_end()[k] - s.supernode_begin()[k];
                    let r = s.col_ptr_for_row_idx()[k + 1] - s.col_ptr_for_row_idx()[k];
                    w * (w + 1) / 2 + w * r
                })
                .sum(),
        }
    }

    /// [`Ordering::LeastFill`]'s rule: whether this factor has fewer entries than
    /// `other`'s (a tie keeps `other`, nested dissection).
    pub(crate) fn fills_less_than(&self, other: &Self) -> bool {
        self.factor_nnz() < other.factor_nnz()
    }

    /// Whether the analysis chose (or was told) the supernodal variant.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// The bytes a numeric factorisation allocates: the factor's values and faer's
    /// workspace (what [`Self::factorise`] checks with [`memory::ensure`]).
    pub fn factorisation_bytes(&self) -> u64 {
        let params = Default::default();
        let scratch = self.inner.factorize_numeric_llt_scratch::<f64>(factorisation_parallelism(), params);
        memory::times(self.factor_len(), size_of::<f64>()).saturating_add(scratch.size_bytes() as u64)
    }

    /// Numeric factorisation of a matrix with the analysed pattern; refused up front
    /// ([`BlockTriError::OutOfMemory`]) where [`Self::factorisation_bytes`] is more than
    /// the memory available.
    pub fn factorise(&self, a: SparseColMatRef<'_, usize, f64>) -> Result<CholeskyFactor, BlockTriError> {
        memory::ensure(self.factorisation_bytes(), || {
            format!("the sparse Cholesky factor of {} unknowns ({} entries)", self.dim(), self.factor_len())
        })?;
        let mut factor = CholeskyFactor { symbolic: self.clone(), values: vec![0.0; self.factor_len()] };
        factor.refactorise(a)?;
        Ok(factor)
    }
}

/// The parallelism of one numeric factorisation: every thread of the current rayon
/// pool, unless the call already runs inside a rayon task (the frames of a block
/// preconditioner, factorised side by side), where it is sequential.
fn factorisation_parallelism() -> Par {
    match (rayon::current_thread_index(), rayon::current_num_threads()) {
        (None, threads) if threads > 1 => Par::rayon(threads),
        _ => Par::Seq,
    }
}

/// The `L` of `P A P^T = L L^T` as faer stores it.
pub(crate) enum FactorParts<'a> {
    /// By columns, the diagonal entry first in each.
    Simplicial { col_ptr: &'a [usize], row_idx: &'a [usize], values: &'a [f64] },
    /// Dense supernodes: each a column-major block of its columns, the diagonal block
    /// (lower triangle) on top of the rows of its pattern.
    Supernodal(SupernodalLltRef<'a, usize, f64>),
}

/// A numeric sparse Cholesky factor `P A P^T = L L^T`.
#[derive(Debug, Clone)]
pub struct CholeskyFactor {
    symbolic: CholeskySymbolic,
    values: Vec<f64>,
}

impl CholeskyFactor {
    /// Symbolic analysis and numeric factorisation in one call.
    pub fn new(a: SparseColMatRef<'_, usize, f64>, ordering: &Ordering) -> Result<Self, BlockTriError> {
        CholeskySymbolic::analyse(a.symbolic(), ordering, Factorisation::default())?.factorise(a)
    }

    /// Its symbolic part.
    pub fn symbolic(&self) -> &CholeskySymbolic {
        &self.symbolic
    }

    /// Numeric refactorisation in place, for new values on the same pattern.
    pub fn refactorise(&mut self, a: SparseColMatRef<'_, usize, f64>) -> Result<(), BlockTriError> {
        if !self.symbolic.matches(a.symbolic()) {
            return Err(ShapeError::PatternMismatch {
                rows: a.nrows(),
                cols: a.ncols(),
                entries: a.symbolic().compute_nnz(),
                dim: self.symbolic.dim(),
                analysed: self.symbolic.pattern.compute_nnz(),
            }
            .into());
        }
        let sym = &self.symbolic.inner;
        let lower = lower_triangle(a);
        let a = lower.as_ref();
        let params = Default::default();
        let par = factorisation_parallelism();
        let mut mem = MemBuffer::new(sym.factorize_numeric_llt_scratch::<f64>(par, params));
        sym.factorize_numeric_llt(
            &mut self.values,
            a,
            Side::Lower,
            LltRegularization::default(),
            par,
            MemStack::new(&mut mem),
            params,
        )
        .map_err(|_| BlockTriError::NotPositiveDefinite { block: None })?;
        if self.values.iter().any(|v| !v.is_finite()) {
            return Err(BlockTriError::NotPositiveDefinite { block: None });
        }
        Ok(())
    }

    /// The factor's `L` as stored, and `perm[new] = old`.
    pub(crate) fn parts(&self) -> Option<(FactorParts<'_>, &[usize])> {
        let perm = self.symbolic.inner.perm()?.arrays().0;
        let parts = match self.symbolic.inner.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                FactorParts::Simplicial { col_ptr: s.col_ptr(), row_idx: s.row_idx(), values: &self.values }
            }
            SymbolicCholeskyRaw::Supernodal(s) => FactorParts::Supernodal(SupernodalLltRef::new(s, &self.values)),
        };
        Some((parts, perm))
    }

    /// Solves `A X = B` in place (sequential: faer's parallel solve was slower here).
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let sym = &self.symbolic.inner;
        let llt = LltRef::new(sym, &self.values);
        let mut mem = MemBuffer::new(sym.solve_in_place_scratch::<f64>(rhs.ncols(), Par::Seq));
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut mem));
    }
}

/// The lower triangle (diagonal included) of a symmetric pattern: faer's factorisations
/// read one triangle, and some of its paths take a whole matrix for that triangle.
fn lower_pattern(a: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
    let (col_ptr, row_idx, _) = lower_parts(a, None);
    SymbolicSparseColMat::new_checked(a.nrows(), a.ncols(), col_ptr, None, row_idx)
}

fn lower_triangle(a: SparseColMatRef<'_, usize, f64>) -> SparseColMat<usize, f64> {
    let (col_ptr, row_idx, val) = lower_parts(a.symbolic(), Some(a.val()));
    SparseColMat::new(SymbolicSparseColMat::new_checked(a.nrows(), a.ncols(), col_ptr, None, row_idx), val)
}

fn lower_parts(a: SymbolicSparseColMatRef<'_, usize>, val: Option<&[f64]>) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let mut col_ptr = Vec::with_capacity(a.ncols() + 1);
    let mut row_idx = Vec::new();
    let mut values = Vec::new();
    col_ptr.push(0);
    for j in 0..a.ncols() {
        let mut entries: Vec<(usize, f64)> = a
            .col_range(j)
            .filter(|&p| a.row_idx()[p] >= j)
            .map(|p| (a.row_idx()[p], val.map_or(0.0, |v| v[p])))
            .collect();
        entries.sort_unstable_by_key(|e| e.0);
        for (r, v) in entries {
            let len = row_idx.len();
            if len > col_ptr[j] && row_idx[len - 1] == r {
                values[len - 1] += v; // a repeated entry: summed, as a CSC matrix means
            } else {
                row_idx.push(r);
                values.push(v);
            }
        }
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx, values)
}

fn with_inverse(fwd: Vec<usize>) -> Result<(Vec<usize>, Vec<usize>), BlockTriError> {
    let n = fwd.len();
    let mut inv = vec![usize::MAX; n];
    for (new, &old) in fwd.iter().enumerate() {
        if old >= n || inv[old] != usize::MAX {
            return Err(BlockTriError::Ordering(format!("not a permutation: {old} at position {new}")));
        }
        inv[old] = new;
    }
    Ok((fwd, inv))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `a` and `reference` give the same solution (to 1e-14 relative) with every ordering.
    fn assert_solves_alike(a: &SparseColMat<usize, f64>, reference: &SparseColMat<usize, f64>) {
        let b = faer::Mat::<f64>::from_fn(a.nrows(), 1, |i, _| i as f64 + 1.0);
        for order in [Ordering::NestedDissection, Ordering::Amd, Ordering::Natural] {
            let solve = |m: &SparseColMat<usize, f64>| {
                let mut x = b.clone();
                CholeskyFactor::new(m.as_ref(), &order).unwrap().solve_in_place(x.as_mut());
                x
            };
            let (x, expected) = (solve(a), solve(reference));
            assert!((&x - &expected).norm_l2() <= 1e-14 * expected.norm_l2(), "{order:?}");
        }
    }

    /// Rows given out of order within a column (faer's unsorted storage) are analysed,
    /// factorised and solved as the sorted matrix is.
    #[test]
    fn unsorted_rows_factorise_as_sorted_ones() {
        use faer::sparse::SymbolicSparseColMat;
        // [[4, -1, 0], [-1, 4, -1], [0, -1, 4]], the middle column's rows reversed.
        let sorted = SymbolicSparseColMat::new_checked(3, 3, vec![0, 2, 5, 7], None, vec![0, 1, 0, 1, 2, 1, 2]);
        let sorted = SparseColMat::new(sorted, vec![4.0, -1.0, -1.0, 4.0, -1.0, -1.0, 4.0]);
        let unsorted =
            SymbolicSparseColMat::new_unsorted_checked(3, 3, vec![0, 2, 5, 7], None, vec![0, 1, 2, 1, 0, 1, 2]);
        let unsorted = SparseColMat::new(unsorted, vec![4.0, -1.0, -1.0, 4.0, -1.0, -1.0, 4.0]);
        assert_solves_alike(&unsorted, &sorted);
    }

    /// A matrix with slack after its columns' entries (faer's `col_nnz`) is analysed and
    /// factorised as its entries only; a factorisation of a pattern other than the
    /// analysed one is an error, not a factor of something else.
    #[test]
    fn slack_is_never_read_and_another_pattern_is_refused() {
        use faer::sparse::{SymbolicSparseColMat, Triplet};
        // [[4, -1, 0], [-1, 4, -1], [0, -1, 4]], each column followed by a slot of garbage.
        let symbolic = SymbolicSparseColMat::new_checked(
            3,
            3,
            vec![0, 3, 7, 10],
            Some(vec![2, 3, 2]),
            vec![0, 1, 2, 0, 1, 2, 0, 1, 2, 0],
        );
        let values = vec![4.0, -1.0, 1e300, -1.0, 4.0, -1.0, f64::NAN, -1.0, 4.0, 5.0];
        let slack = SparseColMat::new(symbolic, values);
        let t: Vec<Triplet<usize, usize, f64>> = (0..3)
            .flat_map(|i| {
                [(i, i, 4.0)]
                    .into_iter()
                    .chain((i + 1 < 3).then_some([(i, i + 1, -1.0), (i + 1, i, -1.0)]).into_iter().flatten())
            })
            .map(|(i, j, v)| Triplet::new(i, j, v))
            .collect();
        let compact = SparseColMat::try_new_from_triplets(3, 3, &t).unwrap();
        assert_solves_alike(&slack, &compact);
        let analysed = CholeskySymbolic::analyse(compact.symbolic(), &Ordering::Amd, Factorisation::Auto).unwrap();
        let diagonal = SparseColMat::try_new_from_triplets(
            3,
            3,
            &[Triplet::new(0, 0, 1.0), Triplet::new(1, 1, 1.0), Triplet::new(2, 2, 1.0)],
        )
        .unwrap();
        let refused = |a: &SparseColMat<usize, f64>| {
            matches!(analysed.factorise(a.as_ref()), Err(BlockTriError::Shape(ShapeError::PatternMismatch { .. })))
        };
        assert!(refused(&diagonal));
        assert!(refused(&slack), "another stored pattern");
        assert!(analysed.factorise(compact.as_ref()).is_ok());
    }

    /// The supernodal count lies between the exact (simplicial) count of the same
    /// ordering and the dense supernode storage, which it is once the strict upper
    /// triangles are added back.
    #[test]
    fn factor_nnz_is_the_lower_trapezoid_of_the_supernodes() {
        let a = crate::model::grid_in_time(12, 9, 0.3, 0.1).unwrap().to_sparse();
        let order = Ordering::NestedDissection;
        let simplicial = CholeskySymbolic::analyse(a.symbolic(), &order, Factorisation::Simplicial).unwrap();
        let supernodal = CholeskySymbolic::analyse(a.symbolic(), &order, Factorisation::Supernodal).unwrap();
        assert_eq!(simplicial.factor_nnz(), simplicial.factor_len());
        assert!(
            simplicial.factor_nnz() <= supernodal.factor_nnz(),
            "{} {}",
            simplicial.factor_nnz(),
            supernodal.factor_nnz()
        );
        assert!(supernodal.factor_nnz() < supernodal.factor_len());
        let SymbolicCholeskyRaw::Supernodal(s) = supernodal.inner.raw() else { panic!("supernodal") };
        let upper: usize = (0..s.n_supernodes())
            .map(|k| {
                let w = s.supernode_end()[k] - s.supernode_begin()[k];
                w * (w - 1) / 2
            })
            .sum();
        assert_eq!(supernodal.factor_nnz() + upper, supernodal.factor_len());
    }
}
