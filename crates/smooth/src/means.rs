//! The implicit step where the time steps' stiffness outweighs the rest of a row beyond
//! what one solve of `A = c (M + h W)` resolves (short time steps at a small alpha):
//! the paths of the vertices so held ("stiff") as one position each and the deviations
//! from it (docs/smoothing.md, "Short time steps").
//!
//! `W = S + T`: `S` the spatial couplings (within a frame) and `T` the temporal ones
//! (a vertex with itself in other frames), each with the diagonal that makes its rows
//! sum to zero, so `T` annihilates every path held still. With `X = P z + Y`, `z` a
//! position per stiff vertex (repeated over the frames by `P`) and the other free
//! vertices' positions as they are, and `Y` the stiff paths' deviations from their
//! frame 0 (zero there and elsewhere), `A X = b` is the pair
//!
//! - `P^T A P z = P^T (b - B Y)`, `B = c (M + h S)`: each stiff vertex's rows summed
//!   over the frames, where `T`'s columns sum to zero, so no `T` of a stiff path
//!   enters (its rows keep `M` and `S` to their last digit); and
//! - `A_U Y_U = (b - B P z)_U`, `U` the stiff paths from frame 1 on (`T P z` is zero
//!   there),
//!
//! solved alternately until neither changes. `A_U`, pinned at the stiff paths' frame
//! 0, is dominated by `T`, and the two meet only through `B`: the alternation contracts
//! by about the time steps' stiffness over the rest, over the frames' count squared. A
//! single solve of `A` left each stiff path's mean to the mass and spatial stiffness,
//! lost in the rounding of `T` (relative error about `1e-14` times their ratio).

use crate::SmoothError;
use rayon::prelude::*;
use spacetime_blocktri::faer::sparse::{SparseColMat, Triplet};
use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{DirectSolver, Factorisation, Ordering, Solver};
use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::Vector3;
use sprs::CsMat;
use std::collections::HashMap;

/// The most alternations: at the ratios this step is taken for (beyond `1e12`) each
/// contracts the change by that ratio over the frames' count squared, and two or three
/// reach the rounding.
const MAX_ALTERNATIONS: usize = 50;

/// A row of [`SpatialPart`]: its diagonal and couplings.
type Row = (f64, Vec<(usize, f64)>);

/// The positions and the deviations' solver iterations.
type Solved = (Vec<Vector3<f64>>, usize);

/// `B = c (M + h S)` on the free unknowns, row by row: the diagonal and the spatial
/// couplings to free unknowns of the same frame (global ids).
struct SpatialPart {
    diagonal: Vec<f64>,
    couplings: Vec<Vec<(usize, f64)>>,
}

impl SpatialPart {
    /// `(B z)_g` for a global free unknown `g`, `z` given at global ids by `at`.
    fn apply(&self, g: usize, at: impl Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
        self.couplings[g].iter().fold(at(g) * self.diagonal[g], |s, &(col, w)| s + at(col) * w)
    }
}

/// Splits `W` into its spatial and temporal parts on the free unknowns (`free[i]`:
/// vertex `i` moves); `None` where `W` is not of that form: a row that does not sum to
/// zero, or a coupling of two vertices across frames.
fn spatial_part(op: &SpacetimeOperator, h: f64, c: f64, free: &[bool]) -> Option<SpatialPart> {
    let (w, v, mass) = (op.stiffness(), op.n_vertices(), op.mass());
    let n = mass.len();
    let rows: Vec<Option<Row>> = (0..n)
        .into_par_iter()
        .map(|r| {
            if !free[r % v] {
                return Some((0.0, Vec::new()));
            }
            let row = w.outer_view(r)?;
            let (mut spatial, mut sum, mut size, mut couplings) = (0.0, 0.0, 0.0, Vec::new());
            for (col, &x) in row.iter() {
                sum += x;
                size += x.abs();
                if col == r || col % v == r % v {
                    continue;
                }
                if col / v != r / v {
                    return None;
                }
                spatial -= x;
                if free[col % v] {
                    couplings.push((col, c * h * x));
                }
            }
            (sum.abs() <= 1e-10 * size).then_some((c * mass[r] + c * h * spatial, couplings))
        })
        .collect();
    let mut part = SpatialPart { diagonal: Vec::with_capacity(n), couplings: Vec::with_capacity(n) };
    for row in rows {
        let (d, c) = row?;
        part.diagonal.push(d);
        part.couplings.push(c);
    }
    Some(part)
}

/// Solves `A X = b` as the stiff paths' positions and deviations (the module's docs):
/// `a` the assembled `A`, `b` its right-hand side at every global unknown, `x` the
/// current positions (kept at fixed vertices), `keep` the free vertices, `stiff` those
/// split, and `deviations` the solver of `A_U` over `unknowns` (`U`, in its order).
/// `Ok(None)` where `W` does not split or the alternation does not settle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    op: &SpacetimeOperator,
    h: f64,
    c: f64,
    a: &CsMat<f64>,
    b: &[Vector3<f64>],
    x: &[Vector3<f64>],
    keep: &[usize],
    stiff: &[bool],
    unknowns: &[usize],
    deviations: &dyn Solver,
) -> Result<Option<Solved>, SmoothError> {
    let v = op.n_vertices();
    let k = x.len() / v;
    let mut free = vec![false; v];
    for &i in keep {
        free[i] = true;
    }
    let Some(part) = spatial_part(op, h, c, &free) else { return Ok(None) };
    // The coarse unknowns `z`: one per stiff vertex, then every other free unknown.
    let mut coarse = vec![usize::MAX; x.len()];
    let mut count = 0;
    for &i in keep.iter().filter(|&&i| stiff[i]) {
        for f in 0..k {
            coarse[f * v + i] = count;
        }
        count += 1;
    }
    for g in (0..x.len()).filter(|&g| free[g % v] && !stiff[g % v]) {
        coarse[g] = count;
        count += 1;
    }
    // P^T A P: a stiff row's diagonal is B's, and its path's own couplings are left out.
    let mut sums: HashMap<(usize, usize), f64> = HashMap::new();
    for g in (0..x.len()).filter(|&g| free[g % v]) {
        let row = coarse[g];
        if stiff[g % v] {
            *sums.entry((row, row)).or_insert(0.0) += part.diagonal[g];
            for &(col, w) in &part.couplings[g] {
                *sums.entry((row, coarse[col])).or_insert(0.0) += w;
            }
        } else if let Some(entries) = a.outer_view(g) {
            for (col, &w) in entries.iter().filter(|&(col, _)| free[col % v]) {
                *sums.entry((row, coarse[col])).or_insert(0.0) += w;
            }
        }
    }
    let triplets: Vec<Triplet<usize, usize, f64>> = sums.into_iter().map(|((r, s), w)| Triplet::new(r, s, w)).collect();
    let reduced = SparseColMat::try_new_from_triplets(count, count, &triplets)
        .map_err(|e| SmoothError::invalid("system", format!("{e:?}")))?;
    let coarse_solver = DirectSolver::new(&reduced, &Ordering::NestedDissection, Factorisation::Supernodal)?;
    let mut y = vec![Vector3::zeros(); x.len()];
    let mut z = vec![Vector3::zeros(); count];
    let size = x.iter().fold(0.0, |s: f64, p| s.max(p.amax()));
    let mut iterations = 0;
    for _ in 0..MAX_ALTERNATIONS {
        let mut rhs = Mat::<f64>::zeros(count, 3);
        for g in (0..x.len()).filter(|&g| free[g % v]) {
            let r = b[g] - part.apply(g, |q| y[q]);
            for axis in 0..3 {
                rhs[(coarse[g], axis)] += r[axis];
            }
        }
        let (out, _) = coarse_solver.solve_new(rhs.as_ref())?;
        let next_z: Vec<Vector3<f64>> =
            (0..count).map(|j| Vector3::new(out[(j, 0)], out[(j, 1)], out[(j, 2)])).collect();
        let at_z = |q: usize| if free[q % v] { next_z[coarse[q]] } else { Vector3::zeros() };
        let rhs = Mat::<f64>::from_fn(unknowns.len(), 3, |j, axis| {
            let g = unknowns[j];
            b[g][axis] - part.apply(g, at_z)[axis]
        });
        let mut out = Mat::<f64>::from_fn(unknowns.len(), 3, |j, axis| y[unknowns[j]][axis]);
        iterations += deviations.solve(rhs.as_ref(), out.as_mut())?.iterations;
        let mut change: f64 = next_z.iter().zip(&z).fold(0.0, |s, (p, q)| s.max((p - q).amax()));
        for (j, &g) in unknowns.iter().enumerate() {
            let next = Vector3::new(out[(j, 0)], out[(j, 1)], out[(j, 2)]);
            change = change.max((next - y[g]).amax());
            y[g] = next;
        }
        z = next_z;
        if !change.is_finite() {
            return Ok(None);
        }
        if change <= 4.0 * f64::EPSILON * size {
            let mut next = x.to_vec();
            for g in (0..x.len()).filter(|&g| free[g % v]) {
                next[g] = z[coarse[g]] + y[g];
            }
            return Ok(Some((next, iterations)));
        }
    }
    Ok(None)
}
