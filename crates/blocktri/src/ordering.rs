//! Fill-reducing orderings for the sparse Cholesky factorisation.

use crate::BlockTriError;
use faer::sparse::SymbolicSparseColMatRef;

/// The fill-reducing ordering of a sparse Cholesky analysis ([`crate::CholeskySymbolic`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Ordering {
    /// METIS nested dissection (`METIS_NodeND`). On space-time product graphs it fills
    /// about three times less than AMD (docs/solvers.md).
    #[default]
    NestedDissection,
    /// faer's approximate minimum degree.
    Amd,
    /// No reordering.
    Natural,
    /// A given permutation: `perm[new] = old`.
    Custom(Vec<usize>),
}

/// METIS nested dissection of the graph of a symmetric sparse pattern (the diagonal
/// ignored). Returns `perm` with `perm[new] = old`, faer's forward permutation.
pub fn nested_dissection(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Vec<usize>, BlockTriError> {
    let n = pattern.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let mut xadj: Vec<i32> = Vec::with_capacity(n + 1);
    let mut adjncy: Vec<i32> = Vec::with_capacity(pattern.row_idx().len());
    xadj.push(0);
    for j in 0..n {
        for &i in &pattern.row_idx()[pattern.col_ptr()[j]..pattern.col_ptr()[j + 1]] {
            if i != j {
                adjncy.push(to_idx(i)?);
            }
        }
        xadj.push(to_idx(adjncy.len())?);
    }
    if adjncy.is_empty() {
        return Ok((0..n).collect());
    }
    let mut nvtxs = to_idx(n)?;
    let mut perm = vec![0i32; n];
    let mut iperm = vec![0i32; n];
    // METIS draws from one process-wide random stream, reseeded at each call: two calls
    // at once interleave their draws and give orderings (and so factors) that differ
    // from run to run. One call at a time keeps every ordering reproducible.
    static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = METIS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    // SAFETY: the arrays are a valid CSR graph of `n` vertices without self-loops, and
    // `perm`, `iperm` hold `n` entries; METIS reads `options = NULL` as its defaults.
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(BlockTriError::Ordering(format!("METIS_NodeND returned status {status}")));
    }
    Ok(perm.into_iter().map(|p| p as usize).collect())
}

fn to_idx(x: usize) -> Result<i32, BlockTriError> {
    i32::try_from(x).map_err(|_| BlockTriError::Ordering(format!("{x} exceeds METIS's 32-bit indices")))
}
