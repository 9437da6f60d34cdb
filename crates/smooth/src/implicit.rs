//! The 3D+t implicit step `(M + h W) X' = M X`, repeated, with fixed unknowns and
//! volume preservation.

use crate::SmoothError;
use rayon::prelude::*;
use serde::Serialize;

use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{
    power_of_four_below, principal_submatrix, BlockGaussSeidel, BlockTridiagonal, DirectSolver, Factorisation,
    Ordering, Pcg, PcgOptions, PcgOrDirect, Solver, SolverChoice, SolverMethod, SweepOrder, TwoLevel,
};
use spacetime_dec::{BlockView, Pattern, SpacetimeOperator, Weighting, WeightingKind};
use spacetime_geometry::{Compact, Metric, Sequence, Vector3};
use sprs::CsMat;
use std::time::Instant;

/// How `alpha` is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Alpha {
    /// The absolute `alpha` of `Diag(alpha, 1, 1, 1)`.
    Absolute(f64),
    /// `a` in `alpha = a (mean edge length / mean time step)^2`, of the input.
    Relative(f64),
}

/// What to smooth, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothOptions {
    /// The metric's alpha.
    pub alpha: Alpha,
    /// `s` in `h = s * mean_edge^2` (mean spatial edge length of the input).
    pub strength: f64,
    /// Implicit steps, each on the operator of the previous step's positions (1 to 1000).
    pub steps: usize,
    /// Frames held at their input positions.
    pub fixed_frames: Vec<usize>,
    /// Vertices held at their input positions in every frame.
    pub fixed_vertices: Vec<usize>,
    /// After each step, rescale each frame about its centroid to its input volume
    /// (closed meshes only).
    pub preserve_volume: bool,
    /// Stiffness weights: the DEC operator, or a comparison weighting.
    pub weighting: Weighting,
    /// The linear solver.
    pub solver: SolverChoice,
}

impl SmoothOptions {
    /// One step of strength 1 under `alpha`, nothing fixed, DEC weights.
    pub fn new(alpha: Alpha) -> Self {
        Self {
            alpha,
            strength: 1.0,
            steps: 1,
            fixed_frames: Vec::new(),
            fixed_vertices: Vec::new(),
            preserve_volume: false,
            weighting: Weighting::Dec,
            solver: SolverChoice::Auto,
        }
    }
}

/// Seconds per phase.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SmoothTimings {
    /// Building the operator (every step).
    pub operator: f64,
    /// Setting up and running the linear solves.
    pub solve: f64,
    /// Everything.
    pub total: f64,
}

/// What a smoothing did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmoothReport {
    /// The absolute alpha used.
    pub alpha: f64,
    /// `h = strength * mean_edge_length^2`.
    pub h: f64,
    /// The strength `s`.
    pub strength: f64,
    /// The input's mean spatial edge length.
    pub mean_edge_length: f64,
    /// Steps taken.
    pub steps: usize,
    /// `pcg-block-gauss-seidel` or `cholesky-nested-dissection`.
    pub solver: SolverMethod,
    /// `dec`, `uniform` or `gaussian-temporal`.
    pub weights: WeightingKind,
    /// Conjugate-gradient iterations of each step (summed over its systems; 0 direct).
    pub linear_iterations: Vec<usize>,
    /// Systems that PCG could not solve to its tolerance (a breakdown at the rounding
    /// floor of a stiff step, or the iteration limit), solved again by sparse Cholesky.
    pub direct_fallbacks: usize,
    /// Steps solved as stiff segments of the paths and deviations from them, where a
    /// time step's stiffness outweighs the rest of its rows beyond `1e4`
    /// (docs/smoothing.md, "Short time steps").
    pub split_steps: usize,
    /// The fixed frames, sorted.
    pub fixed_frames: Vec<usize>,
    /// How many vertices were held in every frame (given, plus those of no face,
    /// which have no mass and cannot move).
    pub fixed_vertices: usize,
    /// Whether each frame was rescaled to its input volume.
    pub preserve_volume: bool,
    /// Seconds per phase.
    pub timings: SmoothTimings,
}

/// The signed volume `sum_f x0 . (x1 x x2) / 6` of a closed frame `x`.
fn volume(faces: &[[usize; 3]], x: &[Vector3<f64>]) -> f64 {
    faces.iter().map(|t| x[t[0]].dot(&x[t[1]].cross(&x[t[2]])) / 6.0).sum()
}

/// The largest strength: `h W` then outweighs the mass `M` by `1e13` (the bar) to
/// `3e15` (horse-gallop's finest triangles) at the natural alpha, and beyond about
/// `1e16` `M + h W` is `h W` to rounding, singular on the constants.
const MAX_STRENGTH: f64 = 1e12;

/// Checks the options against `seq`; returns the fixed-frame and fixed-vertex masks.
fn validate(seq: &Sequence, o: &SmoothOptions) -> Result<(Vec<bool>, Vec<bool>), SmoothError> {
    let (k, v) = (seq.n_frames(), seq.n_vertices());
    if !(o.strength.is_finite() && o.strength > 0.0) {
        return Err(SmoothError::positive("strength", o.strength));
    }
    if o.strength > MAX_STRENGTH {
        return Err(SmoothError::invalid(
            "strength",
            format!(
                "must be at most {}, got {}: above it the mass term is lost in the rounding of h W",
                Compact(MAX_STRENGTH),
                Compact(o.strength)
            ),
        ));
    }
    if !(1..=1000).contains(&o.steps) {
        return Err(SmoothError::invalid("steps", format!("must be 1 to 1000, got {}", o.steps)));
    }
    match o.alpha {
        Alpha::Absolute(a) if !(a.is_finite() && a > 0.0) => return Err(SmoothError::positive("alpha", a)),
        Alpha::Relative(a) if !(a.is_finite() && a > 0.0) => return Err(SmoothError::positive("alpha_relative", a)),
        _ => {}
    }
    let mut fixed_frame = vec![false; k];
    for &f in &o.fixed_frames {
        if f >= k {
            return Err(SmoothError::invalid(
                "fixed_frames",
                format!("frame {f} does not exist (frames 0..{})", k - 1),
            ));
        }
        if std::mem::replace(&mut fixed_frame[f], true) {
            // As in an edit file's vertex lists: a repeat is likely a typo for another id.
            return Err(SmoothError::invalid("fixed_frames", format!("frame {f} is listed twice")));
        }
    }
    if fixed_frame.iter().all(|&f| f) {
        return Err(SmoothError::invalid("fixed_frames", "every frame is fixed: nothing would move"));
    }
    let surface = seq.surface();
    let mut fixed_vertex: Vec<bool> = (0..v).map(|i| surface.vertex_faces(i).is_empty()).collect();
    let mut listed = vec![false; v];
    for &i in &o.fixed_vertices {
        if i >= v {
            return Err(SmoothError::invalid("fixed_vertices", format!("vertex {i} does not exist ({v} vertices)")));
        }
        if std::mem::replace(&mut listed[i], true) {
            return Err(SmoothError::invalid("fixed_vertices", format!("vertex {i} is listed twice")));
        }
        fixed_vertex[i] = true;
    }
    if fixed_vertex.iter().all(|&f| f) {
        return Err(SmoothError::invalid("fixed_vertices", "every vertex is fixed: nothing would move"));
    }
    if o.preserve_volume {
        if !surface.summary().is_closed() {
            return Err(SmoothError::invalid("preserve_volume", "needs a closed mesh (this one has a boundary)"));
        }
        if !o.fixed_vertices.is_empty() {
            return Err(SmoothError::invalid(
                "preserve_volume",
                "rescales whole frames, which would move the fixed vertices: give one or the other",
            ));
        }
    }
    Ok((fixed_frame, fixed_vertex))
}

/// One linear system: its unknowns (global ids, in the solver's order) and solver.
struct System {
    unknowns: Vec<usize>,
    solver: Box<dyn Solver>,
}

/// The systems of one step: runs of free frames (block-tridiagonal weights couple only
/// neighbours, so fixed frames split them), or all free unknowns at once.
fn systems(
    a: &CsMat<f64>,
    pattern: &Pattern,
    v: usize,
    fixed_frame: &[bool],
    keep: &[usize],
    tridiagonal: bool,
    use_pcg: bool,
) -> Result<Vec<System>, SmoothError> {
    let k = fixed_frame.len();
    // Block-tridiagonal weights: each run of free frames is its own system. Banded
    // weights couple across fixed frames: one system over every free frame.
    let mut runs: Vec<std::ops::Range<usize>> = Vec::new();
    let mut f = 0;
    while f < k {
        if tridiagonal && fixed_frame[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < k && (!tridiagonal || !fixed_frame[f]) {
            f += 1;
        }
        runs.push(start..f);
    }
    // PCG's blocks straight from the operator's block view of `a` (same pattern).
    let full = match (use_pcg, BlockView::new(a, pattern)) {
        (true, Some(view)) => {
            let (diagonal, off) = view.to_blocks();
            Some(BlockTridiagonal::from_symmetric_blocks(diagonal, off)?)
        }
        (true, None) => return Err(SmoothError::invalid("solver", "pcg needs a block-tridiagonal system")),
        (false, _) => None,
    };
    runs.into_par_iter()
        .map(|run| {
            let unknowns: Vec<usize> =
                run.clone().filter(|&f| !fixed_frame[f]).flat_map(|f| keep.iter().map(move |&i| f * v + i)).collect();
            let solver: Box<dyn Solver> = match &full {
                Some(full) => {
                    let sub = full.principal(run, keep)?;
                    let pre = TwoLevel::new(&sub, BlockGaussSeidel::new(&sub, SweepOrder::RedBlack)?);
                    let options = PcgOptions { tolerance: 1e-12, max_iterations: 5000, reduction: None };
                    Box::new(PcgOrDirect::new(Pcg::new(sub, pre, options)))
                }
                None => Box::new(DirectSolver::new(
                    &principal_submatrix(a.view(), &unknowns, None)?,
                    &Ordering::NestedDissection,
                    Factorisation::Supernodal,
                )?),
            };
            Ok(System { unknowns, solver })
        })
        .collect()
}

/// `c (M + h W)`, as `c M + (c h) W` (the stiffness's pattern, the mass on its
/// diagonal), with `c` the [`equilibration`] of `mass`.
fn system_matrix(op: &SpacetimeOperator, h: f64, c: f64) -> CsMat<f64> {
    let ch = c * h;
    let mut a = op.stiffness().map(|x| ch * x);
    for (r, m) in op.mass().iter().enumerate() {
        // Every row of the stiffness stores its diagonal (the pattern's invariant).
        if let Some(d) = a.get_mut(r, r) {
            *d += c * m;
        }
    }
    a
}

/// The power of four `c` that brings the largest mass into `[1, 4)`
/// ([`power_of_four_below`]). Both sides of `(M + h W) X' = M X` are multiplied by it:
/// on a sequence of extreme size the unscaled system leaves `f64`'s range (with a
/// relative alpha `M` grows as the cube of the size and `h W` as its fourth power, so
/// coordinates near 1e90 overflow `h W` and near 1e-90 underflow `M X`), and where
/// nothing over- or underflows a power of four changes no bit of the solution.
fn equilibration(mass: &[f64]) -> f64 {
    power_of_four_below(mass.iter().fold(0.0, |m: f64, &v| m.max(v)))
}

/// Smooths `seq` by `options.steps` implicit 3D+t steps `(M + h W) X' = M X`, `W` and
/// `M` the operator of the current positions, `h = s * mean_edge^2`; fixed frames and
/// vertices keep their input positions exactly (their couplings move to the
/// right-hand side). Vertices of no face have no mass and are held too.
pub fn smooth(seq: &Sequence, options: &SmoothOptions) -> Result<(Sequence, SmoothReport), SmoothError> {
    let started = Instant::now();
    let (fixed_frame, fixed_vertex) = validate(seq, options)?;
    let (k, v) = (seq.n_frames(), seq.n_vertices());
    let metric = match options.alpha {
        Alpha::Absolute(a) => Metric::new(a)?,
        Alpha::Relative(a) => Metric::relative(a, seq)?,
    };
    let mean_edge = seq.mean_edge_length();
    let h = step_size(options.strength, mean_edge)?;
    let tridiagonal = options.weighting.bandwidth() == 1;
    let method = options
        .solver
        .method(tridiagonal)
        .ok_or_else(|| SmoothError::invalid("solver", "pcg needs block-tridiagonal weights (dec or uniform)"))?;
    let use_pcg = method == SolverMethod::PcgBlockGaussSeidel;
    let held =
        Held { frame: &fixed_frame, vertex: &fixed_vertex, keep: (0..v).filter(|&i| !fixed_vertex[i]).collect() };
    let faces = seq.surface().faces();
    let volumes: Vec<f64> =
        if options.preserve_volume { (0..k).map(|f| volume(faces, seq.frame(f))).collect() } else { vec![] };
    let mut current = seq.clone();
    let mut timings = SmoothTimings::default();
    let mut linear_iterations = Vec::with_capacity(options.steps);
    let mut direct_fallbacks = 0;
    let mut split_steps = 0;
    for step in 0..options.steps {
        let t = Instant::now();
        let op = SpacetimeOperator::with_weighting(&current, metric, options.weighting).map_err(|e| match step {
            0 => SmoothError::from(e),
            done => SmoothError::Degenerated { done, steps: options.steps, reason: e },
        })?;
        timings.operator += t.elapsed().as_secs_f64();
        let t = Instant::now();
        // Where the time steps' stiffness outweighs the rest, the paths' stiff segments
        // apart from their deviations (a fixed frame pins the paths anyway).
        let pinned = fixed_frame.iter().any(|&f| f);
        let weights = if pinned { TimeWeights::default() } else { time_weights(&op, h) };
        let segment = if pinned { None } else { stiff_segments(&op, &weights.rest, &fixed_vertex) };
        let system = system_and_rhs(&op, h, current.positions(), &held);
        let split = match &segment {
            Some(segment) => split_step(&op, h, &system, current.positions(), &held, segment, tridiagonal, use_pcg)?,
            None => None,
        };
        // What is left to one solve (all of it, where the split did not settle) must
        // keep its digits.
        let solved_apart = split.as_ref().and(segment.as_ref());
        let left = |r: &usize| !fixed_vertex[r % v] && solved_apart.map_or(true, |s| s[*r] == crate::means::NONE);
        let ratios = &weights.ratio;
        if let Some(worst) = time_dominance(ratios, (0..ratios.len()).filter(left)) {
            if worst.1 > TIME_STIFFNESS_LIMIT {
                return Err(time_stiffness_error(&op, step, worst));
            }
        }
        if split.is_some() {
            split_steps += 1;
        }
        let (mut next, iterations, fallbacks) = match split {
            Some(solved) => solved,
            None => implicit_step(&op, &system, current.positions(), &held, tridiagonal, use_pcg)
                .map_err(|e| explain_singular(e, &op, h, step))?,
        };
        linear_iterations.push(iterations);
        direct_fallbacks += fallbacks;
        if let Some(g) = next.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(SmoothError::NonFinite { step, frame: g / v, vertex: g % v });
        }
        if options.preserve_volume {
            rescale_volumes(&mut next, &current, &volumes, (&fixed_frame, &fixed_vertex), step)?;
        }
        current.set_positions(next)?;
        timings.solve += t.elapsed().as_secs_f64();
    }
    timings.total = started.elapsed().as_secs_f64();
    let report = SmoothReport {
        alpha: metric.alpha(),
        h,
        strength: options.strength,
        mean_edge_length: mean_edge,
        steps: options.steps,
        solver: method,
        weights: options.weighting.kind(),
        linear_iterations,
        direct_fallbacks,
        split_steps,
        fixed_frames: (0..k).filter(|&f| fixed_frame[f]).collect(),
        fixed_vertices: fixed_vertex.iter().filter(|&&f| f).count(),
        preserve_volume: options.preserve_volume,
        timings,
    };
    Ok((current, report))
}

/// `h = strength * mean_edge^2`, refused where it is not a positive finite number.
fn step_size(strength: f64, mean_edge: f64) -> Result<f64, SmoothError> {
    let h = strength * mean_edge * mean_edge;
    if h.is_finite() && h > 0.0 {
        return Ok(h);
    }
    let message =
        format!("{} x mean edge length {} squared is not a usable step", Compact(strength), Compact(mean_edge));
    Err(SmoothError::invalid("strength", message))
}

/// Where `h W_ii` outweighs `M_ii` by more than this in a step whose factorisation
/// failed, `M + h W` is `h W` to rounding (double precision resolves 1 in about 1e16),
/// singular on the trajectories held constant.
const MASS_LOST: f64 = 1e15;

/// How far a time step's stiffness (a temporal link's weight) may outweigh the rest
/// of both its rows (`M_r / h` and the spatial weights) before the runs of paths it
/// joins are solved as stiff segments and deviations ([`stiff_segments`],
/// `crate::means`). One solve of `A` loses each such run's mean, which only the rest
/// determines, by about `1e-14` times the ratio (the still bar, whose exact step does
/// not depend on alpha: 2.3e-9 of its move at 1e-6 times its natural alpha, 2.7e-3 at
/// 1e-12, and 36.4 for 0.486 at 1e-16); the split keeps it to 1.3e-13 there. Stiffness
/// in space does not do this: at the natural alpha and the largest strength a real
/// capture's step keeps its mass-weighted mean to 1e-10 of its move (pcow-60 at
/// strength 1e6, `h W / M` 5.3e8, scipy's `spsolve` on the same matrices), since only
/// the constant is left to the mass there.
const SPLIT_RATIO: f64 = 1e4;

/// The ratio ([`TimeWeights::ratio`]) beyond which a row left to one solve (the split did not
/// settle, or the row is in no stiff segment) is refused: its result would be the
/// rounding's.
const TIME_STIFFNESS_LIMIT: f64 = 1e12;

/// Per row of `W`, from one pass over it: how far the time steps' stiffness
/// outweighs the rest, and that rest as the stiff segments weigh it.
#[derive(Default)]
struct TimeWeights {
    /// `h T_r / (M_r + h |S_r|)`, `T_r` the temporal part of `W_rr` (its couplings to
    /// the same vertex in other frames, negated and summed) and `S_r` the rest of it,
    /// computed as `T_r / (M_r / h + |S_r|)` so that no product leaves `f64`'s range;
    /// NaN for a row of no stiffness.
    ratio: Vec<f64>,
    /// `M_r / h` plus the magnitudes of the row's spatial weights.
    rest: Vec<f64>,
}

/// [`TimeWeights`] of `op`'s rows at step size `h`.
fn time_weights(op: &SpacetimeOperator, h: f64) -> TimeWeights {
    let (w, v, mass) = (op.stiffness(), op.n_vertices(), op.mass());
    let (ratio, rest) = (0..mass.len())
        .into_par_iter()
        .map(|r| {
            let Some(row) = w.outer_view(r) else { return (f64::NAN, mass[r] / h) };
            let (mut temporal, mut spatial) = (0.0, 0.0);
            for (c, &x) in row.iter().filter(|&(c, _)| c != r) {
                match c % v == r % v {
                    true => temporal -= x,
                    false => spatial += x.abs(),
                }
            }
            let diagonal_rest = (row.get(r).copied().unwrap_or(0.0) - temporal).abs();
            (temporal / (mass[r] / h + diagonal_rest), mass[r] / h + spatial)
        })
        .unzip();
    TimeWeights { ratio, rest }
}

/// Per row, the first row of its stiff segment, or [`crate::means::NONE`]: the runs of
/// each free vertex's path joined by temporal links whose weight exceeds
/// [`SPLIT_RATIO`] times the `rest` of both rows they join ([`TimeWeights::rest`]);
/// `None` where there is no such link.
fn stiff_segments(op: &SpacetimeOperator, rest: &[f64], held: &[bool]) -> Option<Vec<usize>> {
    use spacetime_topology::disjoint::{find, union};
    let (w, v) = (op.stiffness(), op.n_vertices());
    let n = rest.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut linked = false;
    for r in (0..n).filter(|&r| !held[r % v]) {
        let Some(row) = w.outer_view(r) else { continue };
        for (c, &x) in row.iter().filter(|&(c, _)| c > r && c % v == r % v) {
            if -x > SPLIT_RATIO * rest[r].max(rest[c]) {
                union(&mut parent, r, c);
                linked = true;
            }
        }
    }
    if !linked {
        return None;
    }
    let mut first = vec![crate::means::NONE; n];
    let mut size = vec![0usize; n];
    for r in 0..n {
        let root = find(&mut parent, r);
        first[root] = first[root].min(r);
        size[root] += 1;
    }
    Some(
        (0..n)
            .map(|r| {
                let root = find(&mut parent, r);
                if size[root] > 1 {
                    first[root]
                } else {
                    crate::means::NONE
                }
            })
            .collect(),
    )
}

/// The row of `ratios` (at `rows`) where the time steps' stiffness most outweighs the
/// rest, and by how much.
fn time_dominance(ratios: &[f64], rows: impl Iterator<Item = usize>) -> Option<(usize, f64)> {
    rows.map(|r| (r, ratios[r])).filter(|(_, x)| !x.is_nan()).max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Why a step whose time steps' stiffness outweighs the rest of row `worst.0` by
/// `worst.1` (beyond [`TIME_STIFFNESS_LIMIT`], with no frame fixed) is refused where
/// that row is left to one solve (in no stiff segment, or the split did not settle,
/// `crate::means`): its result would be the rounding's. Before 2026-12-25 only a step
/// whose factorisation failed was refused, and the still bar at 1e-16 times its
/// natural alpha moved 36.4 for 0.486, reported as smoothed.
fn time_stiffness_error(op: &SpacetimeOperator, step: usize, worst: (usize, f64)) -> SmoothError {
    let (row, ratio) = worst;
    let v = op.n_vertices();
    SmoothError::invalid(
        "alpha",
        format!(
            "step {step}: the time steps' stiffness outweighs the mass and the spatial stiffness {ratio:.1e} times \
             at frame {}, vertex {} (beyond {TIME_STIFFNESS_LIMIT:e}, where double precision loses each trajectory's \
             mean, so the step would be the rounding's); raise alpha (now {}: --alpha-relative 1 weighs the time \
             steps as the mesh's edges), lower the strength, or fix a frame",
            row / v,
            row % v,
            Compact(op.alpha())
        ),
    )
}

/// The row where `h W_rr / M_rr` is largest, and `log10` of that ratio (which may lie
/// beyond `f64`'s range: uniform weights at a small alpha).
fn stiffest_row(op: &SpacetimeOperator, h: f64) -> Option<(usize, f64)> {
    let w = op.stiffness();
    let ratio = |r: usize| w.get(r, r).map_or(f64::NEG_INFINITY, |&d| h.log10() + d.log10() - op.mass()[r].log10());
    (0..op.mass().len()).map(|r| (r, ratio(r))).max_by(|a, b| a.1.total_cmp(&b.1)).filter(|(_, x)| !x.is_nan())
}

/// `10^worst`, written with two digits (`2.1e14`), also beyond `f64`'s range.
fn written_ratio(worst: f64) -> String {
    match 10f64.powf(worst) {
        t if t.is_finite() => format!("{t:.1e}"),
        _ => format!("1e{worst:.0}"),
    }
}

/// `error`, or where it is a factorisation that found `M + h W` not positive definite
/// and the stiffness outweighs the mass beyond [`MASS_LOST`] in some row, what to
/// change: `M + h W` is then numerically `h W`, singular on the trajectories held
/// constant.
fn explain_singular(error: SmoothError, op: &SpacetimeOperator, h: f64, step: usize) -> SmoothError {
    use spacetime_blocktri::BlockTriError;
    let SmoothError::Solve(BlockTriError::NotPositiveDefinite { .. } | BlockTriError::SingularBlock { .. }) = error
    else {
        return error;
    };
    match stiffest_row(op, h) {
        Some((row, worst)) if worst > MASS_LOST.log10() => mass_lost(op, step, row, worst),
        _ => error,
    }
}

/// The error of a step whose stiffness outweighs the mass `10^worst` times at `row`.
fn mass_lost(op: &SpacetimeOperator, step: usize, row: usize, worst: f64) -> SmoothError {
    let times = written_ratio(worst);
    let v = op.n_vertices();
    SmoothError::invalid(
        "strength",
        format!(
            "step {step}: M + h W is numerically singular: h W outweighs the mass {} times at frame {}, vertex {} \
             (beyond {MASS_LOST:e}, where double precision loses the mass beside it, so each trajectory's mean is \
             lost); lower the strength, raise alpha (now {}: --alpha-relative 1 weighs the time steps as the mesh's \
             edges), or fix a frame",
            times,
            row / v,
            row % v,
            Compact(op.alpha())
        ),
    )
}

/// What a step holds: the fixed frames, the fixed vertices (of every frame), and the
/// vertices kept free.
struct Held<'a> {
    frame: &'a [bool],
    vertex: &'a [bool],
    keep: Vec<usize>,
}

/// One implicit step `(M + h W) X' = M X` from positions `x` with the held unknowns
/// kept: the new positions, the conjugate-gradient iterations (summed over the
/// systems; 0 direct) and the systems solved again directly ([`PcgOrDirect`]): at
/// large strengths `M + h W` is dominated by `h W`, whose rounding floor (about
/// `1e-16 h |W| / |M|` of the residual) and the coarse level's (its tridiagonal
/// `Z^T A Z` as ill-conditioned) lie above the 1e-12 asked for, and the recurrence
/// breaks down there (on the bar from strength 300 on).
fn implicit_step(
    op: &SpacetimeOperator,
    system: &StepSystem,
    x: &[Vector3<f64>],
    held: &Held<'_>,
    tridiagonal: bool,
    use_pcg: bool,
) -> Result<Step, SmoothError> {
    let v = op.n_vertices();
    let (_, a, b) = system;
    let systems = systems(a, op.pattern(), v, held.frame, &held.keep, tridiagonal, use_pcg)?;
    let solved: Vec<Result<Solved, SmoothError>> = systems
        .par_iter()
        .map(|s| {
            let m = s.unknowns.len();
            let rhs = Mat::<f64>::from_fn(m, 3, |j, c| b[s.unknowns[j]][c]);
            let mut out = Mat::<f64>::from_fn(m, 3, |j, c| x[s.unknowns[j]][c]);
            let info = s.solver.solve(rhs.as_ref(), out.as_mut())?;
            Ok((out, if info.direct_fallback { 0 } else { info.iterations }, info.direct_fallback))
        })
        .collect();
    let mut next = x.to_vec();
    let (mut iterations, mut fallbacks) = (0, 0);
    for (s, r) in systems.iter().zip(solved) {
        let (out, its, fallback) = r?;
        iterations += its;
        fallbacks += usize::from(fallback);
        for (j, &g) in s.unknowns.iter().enumerate() {
            next[g] = Vector3::new(out[(j, 0)], out[(j, 1)], out[(j, 2)]);
        }
    }
    Ok((next, iterations, fallbacks))
}

/// A step's equilibration `c`, `A = c (M + h W)` and right-hand side ([`system_and_rhs`]).
type StepSystem = (f64, CsMat<f64>, Vec<Vector3<f64>>);

/// The equilibration `c`, `A = c (M + h W)` and the right-hand side `b = c M X - A Y`,
/// `Y` the positions at the fixed unknowns (zero elsewhere): the free rows' right-hand
/// side once the fixed unknowns are eliminated.
fn system_and_rhs(op: &SpacetimeOperator, h: f64, x: &[Vector3<f64>], held: &Held<'_>) -> StepSystem {
    let v = op.n_vertices();
    let mass = op.mass();
    let scale = equilibration(mass);
    let a = system_matrix(op, h, scale);
    let is_fixed = |g: usize| held.frame[g / v] || held.vertex[g % v];
    let y: Vec<Vector3<f64>> = (0..x.len()).map(|g| if is_fixed(g) { x[g] } else { Vector3::zeros() }).collect();
    let b: Vec<Vector3<f64>> = (0..x.len())
        .into_par_iter()
        .map(|r| {
            let mut s = x[r] * (scale * mass[r]);
            if let Some(row) = a.outer_view(r) {
                for (c, &w) in row.iter() {
                    s -= y[c] * w;
                }
            }
            s
        })
        .collect();
    (scale, a, b)
}

/// The step of [`implicit_step`] with no frame fixed, where the time steps' stiffness
/// outweighs the rest beyond [`SPLIT_RATIO`] along stiff segments of the paths
/// (`segment`, [`stiff_segments`]): solved as one position per segment and deviations
/// (`crate::means`). The deviations' system is that of the segments' rows but their
/// first: where every free vertex's path is one segment, that of frames `1..K` (as if
/// frame 0 were fixed, by PCG where it is chosen), otherwise its own sparse Cholesky.
/// `Ok(None)` where that does not settle.
#[allow(clippy::too_many_arguments)]
fn split_step(
    op: &SpacetimeOperator,
    h: f64,
    system: &StepSystem,
    x: &[Vector3<f64>],
    held: &Held<'_>,
    segment: &[usize],
    tridiagonal: bool,
    use_pcg: bool,
) -> Result<Option<Step>, SmoothError> {
    let v = op.n_vertices();
    let (scale, a, b) = system;
    let whole = (0..x.len()).all(|g| held.vertex[g % v] || segment[g] == g % v);
    let deviations = if whole {
        let mut pinned = held.frame.to_vec();
        pinned[0] = true;
        let mut systems = systems(a, op.pattern(), v, &pinned, &held.keep, tridiagonal, use_pcg)?;
        if systems.len() != 1 {
            return Ok(None);
        }
        systems.remove(0)
    } else {
        let unknowns: Vec<usize> =
            (0..x.len()).filter(|&g| segment[g] != crate::means::NONE && segment[g] != g).collect();
        let m = principal_submatrix(a.view(), &unknowns, None)?;
        let solver = DirectSolver::new(&m, &Ordering::NestedDissection, Factorisation::Supernodal)?;
        System { unknowns, solver: Box::new(solver) }
    };
    let solved = crate::means::solve(
        op,
        h,
        *scale,
        a,
        b,
        x,
        held.vertex,
        segment,
        &deviations.unknowns,
        deviations.solver.as_ref(),
    )?;
    Ok(solved.map(|(next, iterations)| (next, iterations, 0)))
}

/// A step's positions, its conjugate-gradient iterations, and its systems solved again
/// directly.
type Step = (Vec<Vector3<f64>>, usize, usize);

/// A system's solution, its conjugate-gradient iterations, and whether it was solved
/// again directly.
type Solved = (Mat<f64>, usize, bool);

/// Scales each free frame of `next` about its centroid (over vertices of some face) to
/// the input volume `volumes[k]`; `held`: the fixed frames and the vertices of no face.
fn rescale_volumes(
    next: &mut [Vector3<f64>],
    current: &Sequence,
    volumes: &[f64],
    held: (&[bool], &[bool]),
    step: usize,
) -> Result<(), SmoothError> {
    let (fixed_frame, unused) = held;
    let v = current.n_vertices();
    let faces = current.surface().faces();
    let used: Vec<usize> = (0..v).filter(|&i| !unused[i]).collect();
    for (f, frame) in next.chunks_mut(v).enumerate().filter(|(f, _)| !fixed_frame[*f]) {
        let now = volume(faces, frame);
        let ratio = volumes[f] / now;
        if !(ratio.is_finite() && ratio > 0.0) {
            return Err(SmoothError::invalid(
                "preserve_volume",
                format!("step {step}: frame {f}'s volume went from {} to {}", Compact(volumes[f]), Compact(now)),
            ));
        }
        let c = used.iter().map(|&i| frame[i]).sum::<Vector3<f64>>() / used.len() as f64;
        let s = ratio.cbrt();
        for &i in &used {
            frame[i] = c + (frame[i] - c) * s;
        }
    }
    Ok(())
}
