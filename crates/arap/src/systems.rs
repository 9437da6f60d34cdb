//! The global step's linear systems, `(W + lambda C) P' = B + lambda C T`
//! (docs/conventions.md, "Editing"): which unknowns couple, the systems over them with
//! the held vertices eliminated (hard constraints) or penalised (soft), and how each is
//! solved: PCG with the two-level block Gauss-Seidel preconditioner on the frame blocks,
//! or sparse Cholesky (docs/solvers.md).

use crate::footprint;
use crate::held::HeldVertices;
use crate::ArapError;
use rayon::prelude::*;
use spacetime_blocktri::faer::sparse::SymbolicSparseColMat;
use spacetime_blocktri::{
    principal_submatrix, BlockGaussSeidel, BlockTridiagonal, CholeskySymbolic, DirectSolver, Factorisation,
    FrameFactors, Ordering, Pcg, PcgOptions, PcgOrDirect, Solver, SweepOrder, TwoLevel,
};
use sprs::CsMat;
use std::ops::Range;

/// One linear system of the global step: unknowns (4D vertex ids) and its solver.
pub(crate) struct System {
    /// The window's 4D vertex ids solved for, in the system's row order.
    pub(crate) unknowns: Vec<usize>,
    pub(crate) solver: Box<dyn Solver>,
    /// Whether the solver is PCG (with a direct fallback), not a factorisation.
    pub(crate) iterative: bool,
}

/// The tightest relative residual the global step's conjugate gradients are asked for.
pub(crate) const INNER_FLOOR: f64 = 1e-14;

/// How the global step's systems are solved.
#[derive(Clone, Copy)]
pub(crate) struct SystemPolicy {
    /// Whether the weights couple adjacent frames only.
    pub(crate) tridiagonal: bool,
    /// The PCG options.
    pub(crate) pcg: PcgOptions,
}

/// The conjugate-gradient options of the soft system `W + lambda C`, and whether its
/// tolerance sits at [`INNER_FLOOR`]. Its right-hand side `B + lambda C T` is
/// `lambda / w` times larger than the stiffness's `B` (`w` the mean diagonal), while the
/// free rows must still be solved to the stiffness's scale: a residual relative to
/// `|b|` would stop them a factor `lambda / w` early (at `lambda = 1e6`, no step at
/// all). So the tolerance is scaled by `w / (w + lambda)`, down to the floor.
pub(crate) fn soft_tolerance(mut pcg: PcgOptions, lambda: f64, mean_diag: f64) -> (PcgOptions, bool) {
    let scaled = pcg.tolerance * (mean_diag / (mean_diag + lambda));
    let scaled = if scaled.is_finite() { scaled } else { pcg.tolerance };
    pcg.tolerance = scaled.max(INNER_FLOOR);
    (pcg, scaled < INNER_FLOOR)
}

/// Soft constraints: one system over every vertex, `W + lambda C` (`C` the indicator of
/// the constrained vertices).
pub(crate) fn soft_system(
    w: &CsMat<f64>,
    blocks: Option<Blocks>,
    held: &HeldVertices,
    lambda: f64,
    v: usize,
    policy: &SystemPolicy,
) -> Result<System, ArapError> {
    let n = w.rows();
    let shift = |a: usize| if held.is_held(a) { lambda } else { 0.0 };
    let unknowns: Vec<usize> = (0..n).collect();
    let iterative = blocks.is_some();
    let solver: Box<dyn Solver> = if let Some((mut diagonal, off)) = blocks {
        for (k, block) in diagonal.iter_mut().enumerate() {
            for i in 0..v {
                // Every diagonal block stores its diagonal (the pattern's invariant).
                if let Some(d) = block.get_mut(i, i) {
                    *d += shift(k * v + i);
                }
            }
        }
        let a = BlockTridiagonal::from_symmetric_blocks(diagonal, off)?;
        let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack)?);
        Box::new(PcgOrDirect::new(Pcg::new(a, pre, policy.pcg)))
    } else {
        let m = principal_submatrix(w.view(), &unknowns, Some(&shift))?;
        Box::new(DirectSolver::new(&m, &Ordering::NestedDissection, Factorisation::Supernodal)?)
    };
    Ok(System { unknowns, solver, iterative })
}

/// The diagonal blocks (CSR) and off-diagonal diagonals of the stiffness
/// ([`spacetime_dec::BlockView::to_blocks`]).
pub(crate) type Blocks = (Vec<CsMat<f64>>, Vec<Vec<f64>>);

/// The frame ranges whose unknowns couple: with tridiagonal weights, runs of frames
/// between fully constrained frames; otherwise all frames at once (if any is free).
fn coupled_ranges(held: &HeldVertices, kw: usize, v: usize, tridiagonal: bool) -> Vec<Range<usize>> {
    let frame_free = |k: usize| (0..v).any(|i| !held.is_held(k * v + i));
    if !tridiagonal {
        return if (0..kw).any(frame_free) { std::iter::once(0..kw).collect() } else { Vec::new() };
    }
    let mut ranges = Vec::new();
    let mut k = 0;
    while k < kw {
        if frame_free(k) {
            let start = k;
            while k < kw && frame_free(k) {
                k += 1;
            }
            ranges.push(start..k);
        } else {
            k += 1;
        }
    }
    ranges
}

/// Hard constraints: one system per coupled frame range, the constrained vertices
/// eliminated, set up in parallel (with PCG, every frame block shares the ROI mesh
/// graph's pattern: one symbolic analysis serves them all).
#[allow(clippy::too_many_arguments)]
pub(crate) fn hard_systems(
    w: &CsMat<f64>,
    blocks: Option<Blocks>,
    shared: Option<CholeskySymbolic>,
    held: &HeldVertices,
    in_roi: &[bool],
    kw: usize,
    v: usize,
    policy: &SystemPolicy,
) -> Result<Vec<System>, ArapError> {
    let roi: Vec<usize> = (0..v).filter(|&i| in_roi[i]).collect();
    let ranges = coupled_ranges(held, kw, v, policy.tridiagonal);
    let full = blocks.map(|(diagonal, off)| BlockTridiagonal::from_symmetric_blocks(diagonal, off)).transpose()?;
    // Each range's matrix: the blocks themselves where the ROI is the whole mesh (no
    // copy: on the 2 M vertex-frame case they are 230 MB), else a principal submatrix.
    let matrices: Vec<Option<BlockTridiagonal>> = match full {
        Some(full) if roi.len() == v => full.split(&ranges)?.into_iter().map(Some).collect(),
        Some(full) => {
            ranges.iter().map(|range| full.principal(range.clone(), &roi).map(Some)).collect::<Result<_, _>>()?
        }
        None => ranges.iter().map(|_| None).collect(),
    };
    // The analysis of the frames' pattern, made beside the operator's assembly where it
    // is that of the first frame's block (it always is: `frame_pattern`), else here.
    let shared = match matrices.first() {
        Some(Some(first)) => {
            let pattern = first.diagonal_block(0).symbolic();
            match shared.filter(|s| s.matches(pattern)) {
                Some(shared) => Some(shared),
                None => Some(CholeskySymbolic::analyse(pattern, &Ordering::LeastFill, Factorisation::Auto)?),
            }
        }
        _ => None,
    };
    // Every system's frame factors together, before the first is made: each system
    // checks only its own, and they are made in parallel (soft constraints make one
    // system, whose factors check themselves).
    if let Some(symbolic) = &shared {
        footprint::ensure_room_for_factors((kw, v), symbolic, ranges.iter().map(Range::len).sum())?;
    }
    let built: Vec<Result<System, ArapError>> = ranges
        .into_par_iter()
        .zip(matrices)
        .map(|(range, matrix)| {
            let unknowns: Vec<usize> =
                range.clone().flat_map(|k| (0..v).map(move |i| k * v + i)).filter(|&a| !held.is_held(a)).collect();
            let iterative = matrix.is_some();
            let solver: Box<dyn Solver> = match (matrix, &shared) {
                (Some(a), Some(symbolic)) => {
                    let frames = FrameFactors::with_symbolic(&a, symbolic, &Ordering::LeastFill)?;
                    let pre = TwoLevel::new(&a, BlockGaussSeidel::from_factors(frames, SweepOrder::RedBlack));
                    Box::new(PcgOrDirect::new(Pcg::new(a, pre, policy.pcg)))
                }
                _ => {
                    let m = principal_submatrix(w.view(), &unknowns, None)?;
                    Box::new(DirectSolver::new(&m, &Ordering::NestedDissection, Factorisation::Supernodal)?)
                }
            };
            Ok(System { unknowns, solver, iterative })
        })
        .collect();
    built.into_iter().collect()
}

/// The pattern of a frame's diagonal block of the hard systems, from the topology: the
/// operator's frame block (each vertex and its neighbours, `spacetime_dec::Pattern`)
/// restricted to the region of interest and renumbered in its order, as
/// [`BlockTridiagonal::principal`] restricts it. Rows are sorted; symmetric, so its
/// rows are its columns.
pub(crate) fn frame_pattern(
    surface: &spacetime_topology::SurfaceTopology,
    in_roi: &[bool],
) -> SymbolicSparseColMat<usize> {
    let mut new_index = vec![usize::MAX; in_roi.len()];
    let roi: Vec<usize> = (0..in_roi.len()).filter(|&i| in_roi[i]).collect();
    for (new, &old) in roi.iter().enumerate() {
        new_index[old] = new;
    }
    let (mut col_ptr, mut row_idx) = (Vec::with_capacity(roi.len() + 1), Vec::new());
    col_ptr.push(0);
    for (j, &old) in roi.iter().enumerate() {
        let start = row_idx.len();
        row_idx.push(j);
        row_idx.extend(surface.neighbours(old).map(|b| new_index[b]).filter(|&i| i != usize::MAX));
        row_idx[start..].sort_unstable();
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(roi.len(), roi.len(), col_ptr, None, row_idx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacetime_dec::SpacetimeOperator;
    use spacetime_geometry::{fixtures, Metric};

    /// The frames' pattern that the topology gives is the pattern of the operator's
    /// frame blocks restricted to the region of interest, entry for entry (so the
    /// analysis made beside the assembly is the one used), here with a third of the
    /// vertices outside it.
    #[test]
    fn the_topologys_frame_pattern_is_the_operators() {
        let seq = fixtures::wobbling_sphere(4);
        let v = seq.n_vertices();
        let in_roi: Vec<bool> = (0..v).map(|i| i % 3 != 1).collect();
        let roi: Vec<usize> = (0..v).filter(|&i| in_roi[i]).collect();
        let op = SpacetimeOperator::new(&seq, Metric::new(0.5).unwrap()).unwrap();
        let (diagonal, off) = op.blocks().unwrap().to_blocks();
        let full = BlockTridiagonal::from_symmetric_blocks(diagonal, off).unwrap();
        for k in 0..seq.n_frames() {
            let block = full.principal(k..k + 1, &roi).unwrap();
            let from_operator = block.diagonal_block(0).symbolic();
            let from_topology = frame_pattern(seq.surface(), &in_roi);
            assert_eq!(from_topology.col_ptr(), from_operator.col_ptr(), "frame {k}");
            assert_eq!(from_topology.row_idx(), from_operator.row_idx(), "frame {k}");
        }
    }
}
