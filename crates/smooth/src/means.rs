//! The implicit step where the time steps' stiffness outweighs the rest of a row beyond
//! what one solve of `A = c (M + h W)` resolves (short time steps at a small alpha):
//! each run of a vertex's path so held (a "stiff segment") as one position and the
//! deviations from it (docs/smoothing.md, "Short time steps").
//!
//! `W = S + T_w + T_s`: `S` the spatial couplings (within a frame), `T_s` the temporal
//! links inside stiff segments and `T_w` the other temporal links, each with the
//! diagonal that makes its rows sum to zero, so `T_s` annihilates every segment held
//! still. With `X = P z + Y`, `z` a position per stiff segment (repeated over its
//! frames by `P`) and every other free unknown as it is, and `Y` the segments'
//! deviations from their first frame (zero there and elsewhere), `A X = b` is the pair
//!
//! - `P^T A P z = P^T (b - B Y)`, `B = c (M + h S + h T_w)`: each segment's rows
//!   summed, where the columns of `T_s` sum to zero, so no `T_s` enters (the rows keep
//!   `M`, `S` and `T_w` to their last digit); and
//! - `A_U Y_U = (b - B P z)_U`, `U` the segments' rows but their first (`T_s P z` is
//!   zero there),
//!
//! solved alternately until neither changes. `A_U`, pinned at each segment's first
//! frame, is dominated by `T_s`, and the two meet only through `B`: the alternation
//! contracts by about the segments' stiffness over the rest, over their length
//! squared. A single solve of `A` left each segment's mean to the rest, lost in the
//! rounding of `T_s` (relative error about `1e-14` times their ratio).

use crate::SmoothError;
use rayon::prelude::*;
use spacetime_blocktri::faer::sparse::{SparseColMat, Triplet};
use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{DirectSolver, Factorisation, Ordering, Solver};
use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::Vector3;
use sprs::CsMat;
use std::collections::HashMap;

/// The most alternations: at the ratios this step is taken for each contracts the
/// change by that ratio over the segments' length squared, and two or three reach the
/// rounding on the still bar.
const MAX_ALTERNATIONS: usize = 50;

/// Not in a stiff segment.
pub(crate) const NONE: usize = usize::MAX;

/// A row of [`SoftPart`]: its diagonal and couplings.
type Row = (f64, Vec<(usize, f64)>);

/// The positions and the deviations' solver iterations.
type Solved = (Vec<Vector3<f64>>, usize);

/// `B = c (M + h S + h T_w)` on the free unknowns, row by row: the diagonal and the
/// couplings to free unknowns (global ids) but those inside the row's stiff segment.
struct SoftPart {
    diagonal: Vec<f64>,
    couplings: Vec<Vec<(usize, f64)>>,
}

impl SoftPart {
    /// `(B z)_g` for a global free unknown `g`, `z` given at global ids by `at`.
    fn apply(&self, g: usize, at: impl Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
        self.couplings[g].iter().fold(at(g) * self.diagonal[g], |s, &(col, w)| s + at(col) * w)
    }
}

/// `B` of `W` on the free unknowns (`fixed[i]`: vertex `i` is held), `segment[g]` the
/// first row of `g`'s stiff segment or [`NONE`]; `None` where `W` is not of the form
/// split: a row that does not sum to zero, or a coupling of two vertices across frames.
fn soft_part(op: &SpacetimeOperator, h: f64, c: f64, fixed: &[bool], segment: &[usize]) -> Option<SoftPart> {
    let (w, v, mass) = (op.stiffness(), op.n_vertices(), op.mass());
    let n = mass.len();
    let rows: Vec<Option<Row>> = (0..n)
        .into_par_iter()
        .map(|r| {
            if fixed[r % v] {
                return Some((0.0, Vec::new()));
            }
            let row = w.outer_view(r)?;
            let (mut soft, mut sum, mut size, mut couplings) = (0.0, 0.0, 0.0, Vec::new());
            for (col, &x) in row.iter() {
                sum += x;
                size += x.abs();
                let temporal = col % v == r % v;
                if col == r || (temporal && segment[r] != NONE && segment[col] == segment[r]) {
                    continue;
                }
                if !temporal && col / v != r / v {
                    return None;
                }
                soft -= x;
                if !fixed[col % v] {
                    couplings.push((col, c * h * x));
                }
            }
            (sum.abs() <= 1e-10 * size).then_some((c * mass[r] + c * h * soft, couplings))
        })
        .collect();
    let mut part = SoftPart { diagonal: Vec::with_capacity(n), couplings: Vec::with_capacity(n) };
    for row in rows {
        let (d, c) = row?;
        part.diagonal.push(d);
        part.couplings.push(c);
    }
    Some(part)
}

/// Solves `A X = b` as stiff segments and deviations (the module's docs): `a` the
/// assembled `A`, `b` its right-hand side at every global unknown, `x` the current
/// positions (kept at fixed vertices), `fixed` the held vertices, `segment` each row's
/// segment (its first row, or [`NONE`]), and `deviations` the solver of `A_U` over
/// `unknowns` (`U`, in its order). `Ok(None)` where `W` does not split or the
/// alternation does not settle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    op: &SpacetimeOperator,
    h: f64,
    c: f64,
    a: &CsMat<f64>,
    b: &[Vector3<f64>],
    x: &[Vector3<f64>],
    fixed: &[bool],
    segment: &[usize],
    unknowns: &[usize],
    deviations: &dyn Solver,
) -> Result<Option<Solved>, SmoothError> {
    let v = op.n_vertices();
    let free = |g: usize| !fixed[g % v];
    let Some(part) = soft_part(op, h, c, fixed, segment) else { return Ok(None) };
    // The coarse unknowns `z`: one per stiff segment, one per other free unknown (a
    // segment's first row comes before its others).
    let mut coarse = vec![usize::MAX; x.len()];
    let mut count = 0;
    for g in (0..x.len()).filter(|&g| free(g)) {
        coarse[g] = match segment[g] {
            s if s == NONE || s == g => {
                count += 1;
                count - 1
            }
            s => coarse[s],
        };
    }
    // P^T A P: a segment row's diagonal and couplings are B's (its segment's own links
    // left out).
    let mut sums: HashMap<(usize, usize), f64> = HashMap::new();
    for g in (0..x.len()).filter(|&g| free(g)) {
        let row = coarse[g];
        if segment[g] != NONE {
            *sums.entry((row, row)).or_insert(0.0) += part.diagonal[g];
            for &(col, w) in &part.couplings[g] {
                *sums.entry((row, coarse[col])).or_insert(0.0) += w;
            }
        } else if let Some(entries) = a.outer_view(g) {
            for (col, &w) in entries.iter().filter(|&(col, _)| free(col)) {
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
        for g in (0..x.len()).filter(|&g| free(g)) {
            let r = b[g] - part.apply(g, |q| y[q]);
            for axis in 0..3 {
                rhs[(coarse[g], axis)] += r[axis];
            }
        }
        let (out, _) = coarse_solver.solve_new(rhs.as_ref())?;
        let next_z: Vec<Vector3<f64>> =
            (0..count).map(|j| Vector3::new(out[(j, 0)], out[(j, 1)], out[(j, 2)])).collect();
        let at_z = |q: usize| if free(q) { next_z[coarse[q]] } else { Vector3::zeros() };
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
            for g in (0..x.len()).filter(|&g| free(g)) {
                next[g] = z[coarse[g]] + y[g];
            }
            return Ok(Some((next, iterations)));
        }
    }
    Ok(None)
}
