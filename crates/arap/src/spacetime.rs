//! Step 2 of an edit: spacetime ARAP in 4D on the 3D+t stiffness (paper section 5.3,
//! docs/conventions.md, "Editing").

use crate::anderson::{Anderson, Difference, Window};
use crate::edit::{Acceleration, ConstraintMode};
use crate::footprint::RunBuffers;
use crate::held::HeldVertices;
use crate::rotation::{fit_rotations4, StoredRotation};
use crate::systems::{frame_pattern, hard_systems, soft_system, soft_tolerance, System, SystemPolicy, INNER_FLOOR};
use crate::vector_unit::{vector_unit, Kernel};
use crate::weights::SpokeWeights;
use crate::{ArapError, Timings};
use nalgebra::{Matrix4, Vector3, Vector4};
use rayon::prelude::*;
use spacetime_blocktri::faer::{Mat, MatMut};
use spacetime_blocktri::{CholeskySymbolic, Factorisation, Ordering, PcgOptions, SolverChoice, SolverMethod};
use spacetime_dec::{SpacetimeOperator, Weighting};
use spacetime_geometry::Compact;
use spacetime_geometry::{Metric, Sequence};
use std::ops::{ControlFlow, Range};
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};
use std::sync::Mutex;
use std::time::Instant;

/// Options of the 4D iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpacetimeOptions {
    /// Absolute alpha of the metric `Diag(alpha, 1, 1, 1)`.
    pub alpha: f64,
    /// Space-time weights.
    pub weighting: Weighting,
    /// Hard (eliminated) or soft (penalised) constraints.
    pub constraints: ConstraintMode,
    /// Soft penalty `lambda`; default 100 times the mean diagonal of `W`.
    pub lambda: Option<f64>,
    /// Anderson acceleration or plain iterations.
    pub acceleration: Acceleration,
    /// Anderson window.
    pub anderson_window: usize,
    /// Absolute stop tolerance on the largest 4D vertex displacement per iteration.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Linear solver.
    pub solver: SolverChoice,
    /// Anchor the first and last window frames at their input positions.
    pub anchor_ends: bool,
}

/// Why an iteration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The stop rule was met by a real step.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// A step moved nothing because its inexact linear solve did no work (its
    /// residual was already at the solver's floor): the iterate is not a solution
    /// to the tolerance asked for, and further steps cannot improve it.
    Stalled,
}

/// What the 4D iteration produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SpacetimeResult {
    /// The x, y, z of every window frame (each vertex kept in its frame).
    pub frames: Vec<Vec<Vector3<f64>>>,
    /// The 4D solution `p'`, one point per window vertex (frame-major): the warm start
    /// of a next [`SpacetimeProblem::run_from`].
    pub solution: Vec<Vector4<f64>>,
    /// Energy after the initial guess, then after each iteration.
    pub energy: Vec<f64>,
    /// Largest 4D displacement of each iteration.
    pub max_displacement: Vec<f64>,
    /// Iterations performed.
    pub iterations: usize,
    /// Whether the stop rule was met before the limit.
    pub converged: bool,
    /// Why the iteration stopped.
    pub stop_reason: StopReason,
    /// Largest `|t' - t^k|` at the end.
    pub max_time_drift: f64,
    /// Conjugate-gradient iterations of each global step (0 for direct solves).
    pub linear_iterations: Vec<usize>,
    /// Global solves that PCG could not finish (a breakdown at its rounding floor, or
    /// its iteration limit), done again by sparse Cholesky; their steps count 0 CG
    /// iterations.
    pub direct_fallbacks: usize,
    /// The vertex-frames the global step solves for ([`SpacetimeProblem::unknowns`]).
    pub unknowns: usize,
    /// Which linear solver ran.
    pub solver: SolverMethod,
    /// Soft penalty used (soft mode).
    pub lambda: Option<f64>,
    /// Seconds per phase.
    pub timings: Timings,
}

/// The 4D problem on a window, set up once.
pub struct SpacetimeProblem {
    /// The spokes' weights, from the stiffness `W` (which is not kept).
    w: SpokeWeights,
    rest: Vec<Vector4<f64>>,
    /// The held vertices and their targets `t`.
    held: HeldVertices,
    penalty: Option<f64>,
    systems: Vec<System>,
    /// Where each window vertex is solved for: `(system, row)`, or [`NOT_SOLVED`].
    slots: Vec<(u32, u32)>,
    /// Each system's right-hand sides and iterate, kept from one global step to the
    /// next (a step that finds them taken, by another at the same time, makes its own).
    buffers: Mutex<Vec<(Mat<f64>, Mat<f64>)>>,
    /// Global solves that PCG could not finish and sparse Cholesky did
    /// ([`PcgOrDirect`]), over the problem's life.
    direct_fallbacks: AtomicUsize,
    n_frames: usize,
    sqrt_alpha: f64,
    /// `t^k` of each window frame.
    frame_times: Vec<f64>,
    v: usize,
    /// Whether the conjugate-gradient tolerance sits at its floor, above what the
    /// outer tolerance needs (a step that then moves nothing is a stall).
    inner_floor_binds: bool,
    /// Whether [`Self::run`] keeps its rotations in single precision.
    single_rotations: bool,
}

/// The slot of a vertex that no system solves for (held, or outside every system).
const NOT_SOLVED: (u32, u32) = (u32::MAX, u32::MAX);

/// Rows per task where a system's right-hand side and iterate are filled.
const GLOBAL_ROWS: usize = 4096;

/// Rows per task of the local step (a multiple of the four lanes of its rotation fits).
const LOCAL_CHUNK: usize = 256;

/// One spoke of a vertex `a`: `(w_ab, p_a - p_b at rest, p'_a - p'_b)`.
type Spoke = (f64, Vector4<f64>, Vector4<f64>);

/// `S_a = sum_b w_ab (p_a - p_b)(p'_a - p'_b)^T` from vertex `a`'s spokes, and
/// `Q_a = sum_b w_ab (|p_a - p_b|^2 + |p'_a - p'_b|^2)`: with them vertex `a`'s energy at
/// any rotation is `Q_a - 2 tr(R_a S_a)` ([`vertex_energy`]).
#[inline(always)]
fn covariance(spokes: impl Iterator<Item = Spoke>) -> (Matrix4<f64>, f64) {
    let (mut s, mut q) = (Matrix4::zeros(), 0.0);
    for (w, dr, dp) in spokes {
        s += (w * dr) * dp.transpose();
        q += w * (dr.norm_squared() + dp.norm_squared());
    }
    (s, q)
}

/// `sum_b w_ab |(p'_a - p'_b) - R_a (p_a - p_b)|^2` from [`covariance`]'s `S_a` and `Q_a`:
/// `|dp|^2 - 2 dp . R dr + |R dr|^2` per spoke, `|R dr| = |dr|` and
/// `sum_b w_ab dp . R dr = tr(R_a S_a)`. Near rest that is a difference of two nearly
/// equal sums, rounded to about `1e-16 Q_a`, which may fall below zero; the energy, a sum
/// of squares with positive weights (every weighting's `w_ab` is: the dec weights are
/// Hodge stars of barycentric dual areas), does not, so it is taken as zero there (which
/// is nearer the true value; a NaN stays NaN).
#[inline(always)]
fn vertex_energy(s: &Matrix4<f64>, q: f64, r: &Matrix4<f64>) -> f64 {
    let e = q - 2.0 * r.component_mul(&s.transpose()).sum();
    if e < 0.0 {
        0.0
    } else {
        e
    }
}

/// Every window vertex as `(sqrt(alpha) t^k, x, y, z)`, frame-major.
fn embedding(window: &Sequence, sqrt_alpha: f64) -> Vec<Vector4<f64>> {
    let v = window.n_vertices();
    (0..window.n_frames() * v)
        .map(|a| {
            let (k, i) = (a / v, a % v);
            let x = window.frame(k)[i];
            Vector4::new(sqrt_alpha * window.times()[k], x.x, x.y, x.z)
        })
        .collect()
}

/// How exactly the iteration works for an outer tolerance (relative to the key frame's
/// size).
struct IterationPrecision {
    /// The conjugate-gradient options of the global step. The inner tolerance follows
    /// the outer one, so that a tight edit is not stopped by the linear solver's
    /// floor: `1e-7` at ordinary tolerances, down to `1e-14`.
    pcg: PcgOptions,
    /// Whether that tolerance sits at its floor, above what the outer tolerance needs.
    floor_binds: bool,
    /// Whether the rotations are kept in single precision between the steps: where the
    /// relative tolerance is at least [`SINGLE_ROTATIONS_TOLERANCE`] (their rounding moves
    /// the fixed point by about `1e-7` relative).
    single_rotations: bool,
}

/// The loosest relative tolerance at which the rotations are kept in double precision.
const SINGLE_ROTATIONS_TOLERANCE: f64 = 1e-5;

/// The largest soft-constraint penalty, as a multiple of the stiffness's mean diagonal.
/// Beyond it a constrained row's rounding (`lambda` times `1e-16` of a coordinate)
/// outweighs the stiffness that the free rows are solved to, and the penalty is
/// nothing but the hard constraints it approaches.
const MAX_PENALTY_RATIO: f64 = 1e8;

fn iteration_precision(tolerance: f64, key_positions: &[Vector3<f64>]) -> IterationPrecision {
    let (lo, hi) = spacetime_geometry::bounding_box(key_positions);
    let relative_tolerance = tolerance / (hi - lo).norm();
    let inner = (1e-2 * relative_tolerance).clamp(INNER_FLOOR, 1e-7);
    let inner = if inner.is_finite() { inner } else { 1e-7 };
    IterationPrecision {
        pcg: PcgOptions { tolerance: inner, max_iterations: 2000, reduction: Some(1e-2) },
        floor_binds: !(inner <= 1e-2 * relative_tolerance),
        single_rotations: relative_tolerance >= SINGLE_ROTATIONS_TOLERANCE,
    }
}

impl SpacetimeProblem {
    /// Moves the key frame's constraint to `key_positions` (the matrices and their
    /// factorisations do not depend on where it is: only the right-hand side changes).
    pub fn set_key_positions(&mut self, key_positions: &[Vector3<f64>]) {
        self.held.move_key(key_positions);
    }

    /// Builds `W` on `window` and the constraint set: the key frame (`keyframe`, an
    /// index into the window) at `key_positions`, vertices outside the ROI at their
    /// input positions in every frame, and the end frames where anchored; then the
    /// global step's systems and their solvers.
    pub fn new(
        window: &Sequence,
        keyframe: usize,
        key_positions: &[Vector3<f64>],
        in_roi: &[bool],
        options: &SpacetimeOptions,
        timings: &mut Timings,
    ) -> Result<Self, ArapError> {
        let t0 = Instant::now();
        let (kw, v) = (window.n_frames(), window.n_vertices());
        let tridiagonal = options.weighting.bandwidth() == 1;
        let method = options
            .solver
            .method(tridiagonal)
            .ok_or_else(|| ArapError::invalid("solver", "pcg needs block-tridiagonal weights (dec or uniform)"))?;
        let use_pcg = method == SolverMethod::PcgBlockGaussSeidel;
        // The hard systems' frames share one analysis, of a pattern that the topology
        // fixes: it runs beside the operator's assembly (METIS's ordering is sequential).
        let frame_analysis = || {
            let analyse = use_pcg && options.constraints == ConstraintMode::Hard;
            analyse
                .then(|| frame_pattern(window.surface(), in_roi))
                .map(|pattern| CholeskySymbolic::analyse(pattern.as_ref(), &Ordering::LeastFill, Factorisation::Auto))
        };
        let metric = Metric::new(options.alpha)?;
        let (op, shared) =
            rayon::join(|| SpacetimeOperator::with_weighting(window, metric, options.weighting), frame_analysis);
        let (op, shared) = (op?, shared.transpose()?);
        // PCG's blocks straight from the operator's block view.
        let blocks = match (use_pcg, op.blocks()) {
            (true, Some(view)) => Some(view.to_blocks()),
            (true, None) => return Err(ArapError::invalid("solver", "pcg needs a block-tridiagonal stiffness")),
            (false, _) => None,
        };
        let w = op.into_stiffness();
        timings.operator += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let sqrt_alpha = options.alpha.sqrt();
        let rest = embedding(window, sqrt_alpha);
        let key = (keyframe, sqrt_alpha * window.times()[keyframe], key_positions);
        let held = HeldVertices::new(kw, v, key, in_roi, options.anchor_ends);
        let precision = iteration_precision(options.tolerance, key_positions);
        let policy = SystemPolicy { tridiagonal, pcg: precision.pcg };
        let mut inner_floor_binds = precision.floor_binds;
        let (systems, penalty) = match options.constraints {
            ConstraintMode::Soft => {
                let mean_diag =
                    (0..w.rows()).map(|a| w.get(a, a).copied().unwrap_or(0.0)).sum::<f64>() / w.rows() as f64;
                let lambda = options.lambda.unwrap_or(100.0 * mean_diag);
                if mean_diag > 0.0 && lambda > MAX_PENALTY_RATIO * mean_diag {
                    return Err(ArapError::invalid(
                        "lambda",
                        format!(
                            "{} is more than {} times the stiffness's mean diagonal ({}): its rounding would outweigh \
                             the stiffness; hard constraints (the default) are what a larger penalty approaches",
                            Compact(lambda),
                            Compact(MAX_PENALTY_RATIO),
                            Compact(mean_diag)
                        ),
                    ));
                }
                let (pcg, floor_binds) = soft_tolerance(policy.pcg, lambda, mean_diag);
                inner_floor_binds |= floor_binds;
                let policy = SystemPolicy { pcg, ..policy };
                (vec![soft_system(&w, blocks, &held, lambda, v, &policy)?], Some(lambda))
            }
            ConstraintMode::Hard => (hard_systems(&w, blocks, shared, &held, in_roi, kw, v, &policy)?, None),
        };
        let w = SpokeWeights::new(&w).ok_or_else(|| ArapError::invalid("window", "more than 2^32 vertex-frames"))?;
        timings.factorize += t1.elapsed().as_secs_f64();
        let mut slots = vec![NOT_SOLVED; kw * v];
        for (s, system) in systems.iter().enumerate() {
            for (j, &a) in system.unknowns.iter().enumerate() {
                // Below 2^32: a system's unknowns are indices of the window's vertices,
                // whose 4D coordinates are all in memory.
                slots[a] = (s as u32, j as u32);
            }
        }
        Ok(Self {
            w,
            rest,
            held,
            penalty,
            systems,
            slots,
            buffers: Mutex::new(Vec::new()),
            direct_fallbacks: AtomicUsize::new(0),
            n_frames: kw,
            sqrt_alpha,
            frame_times: window.times().to_vec(),
            v,
            inner_floor_binds,
            single_rotations: precision.single_rotations,
        })
    }

    /// Vertex `a`'s spokes `(w_ab, p_a - p_b at rest, p'_a - p'_b)`, `b != a`, formed
    /// as they are read (by [`covariance`], and by the energy's pass where it has one):
    /// nothing is stored.
    #[inline(always)]
    fn spokes<'s>(&'s self, p: &'s [Vector4<f64>], a: usize) -> impl Iterator<Item = Spoke> + 's {
        self.w.row(a).map(move |(b, w_ab)| (w_ab, self.rest[a] - self.rest[b], p[a] - p[b]))
    }

    /// Vertex `a`'s term of the energy at rotation `ra`, summed over its spokes.
    #[inline(always)]
    fn spokes_energy(&self, p: &[Vector4<f64>], a: usize, ra: &Matrix4<f64>) -> f64 {
        let e: f64 = self.spokes(p, a).map(|(w, dr, dp)| w * (dp - ra * dr).norm_squared()).sum();
        e + self.penalty_energy(p, a)
    }

    /// Vertex `a`'s penalty term, `2 lambda |p'_a - t_a|^2` where `a` is constrained in
    /// soft mode, else zero.
    #[inline(always)]
    fn penalty_energy(&self, p: &[Vector4<f64>], a: usize) -> f64 {
        let Some(l) = self.penalty else { return 0.0 };
        self.held.target(a, &self.rest).map_or(0.0, |t| 2.0 * l * (p[a] - t).norm_squared())
    }

    /// The local step and the energy at its rotations. `R_a` is fitted to
    /// `S_a = sum_b w_ab (p_a - p_b)(p'_a - p'_b)^T` ([`fit_rotation4`](crate::fit_rotation4));
    /// the energy is `sum_a sum_b w_ab |(p'_a - p'_b) - R_a (p_a - p_b)|^2`, plus
    /// `2 lambda |p' - t|^2` over the constrained vertices in soft mode (the factor 2
    /// makes the spec's system `(W + lambda C) P' = B + lambda C T` the exact minimiser),
    /// summed over the spokes (a second pass over each chunk of rows, still in cache).
    pub fn local_step(&self, p: &[Vector4<f64>]) -> (Vec<Matrix4<f64>>, f64) {
        let mut rotations = Vec::new();
        let energy = self.local_step_into(p, &mut rotations);
        (rotations, energy)
    }

    /// [`Self::local_step`] into `rotations` (resized to one per row; its memory is
    /// reused from one iteration to the next), returning the energy. The energy is
    /// summed per chunk of rows and then over the chunks in order: the same bits on
    /// any number of threads. With `Matrix4<f32>`, the rotations are kept rounded to
    /// single precision (what [`Self::run`] keeps between its steps); the energy is that
    /// of the fitted rotations either way, and then comes from the covariance pass,
    /// `Q_a - 2 tr(R_a S_a)` with `Q_a = sum_b w_ab (|p_a - p_b|^2 + |p'_a - p'_b|^2)`
    /// (one pass over the rows instead of two). That form's rounding is about `1e-16` of
    /// `sum_b w_ab |p_a - p_b|^2`, not of the energy: far below what single-precision
    /// rotations move, but near a tight tolerance's fixed point it would swamp the energy
    /// decreases that Anderson's safeguard compares.
    pub fn local_step_into<R: StoredRotation>(&self, p: &[Vector4<f64>], rotations: &mut Vec<R>) -> f64 {
        rotations.resize(p.len(), R::identity());
        // Chunks of rows: their covariances are fitted together (`fit_rotations4`, four
        // lanes at a time), then their energies summed in row order.
        let energies: Vec<f64> = rotations
            .par_chunks_mut(LOCAL_CHUNK)
            .enumerate()
            .map_init(
                || (Vec::with_capacity(LOCAL_CHUNK), Vec::with_capacity(LOCAL_CHUNK), Vec::with_capacity(LOCAL_CHUNK)),
                |(covariances, squares, fitted), (c, rotations)| {
                    let rows = c * LOCAL_CHUNK..c * LOCAL_CHUNK + rotations.len();
                    // `Q_a` only where the energy is taken from it.
                    let squares_wanted = R::ENERGY_FROM_COVARIANCE.then_some(&mut *squares);
                    let kernel =
                        Covariances { problem: self, p, rows: rows.clone(), out: covariances, squares: squares_wanted };
                    vector_unit(kernel);
                    fitted.resize(rows.len(), Matrix4::zeros());
                    fit_rotations4(covariances, fitted);
                    for (stored, r) in rotations.iter_mut().zip(fitted.iter()) {
                        *stored = R::from_fit(r);
                    }
                    if !R::ENERGY_FROM_COVARIANCE {
                        return vector_unit(Energies { problem: self, p, rows, fitted });
                    }
                    let mut e = 0.0;
                    for (a, ((s, &q), r)) in rows.zip(covariances.iter().zip(squares.iter()).zip(fitted.iter())) {
                        e += vertex_energy(s, q, r) + self.penalty_energy(p, a);
                    }
                    e
                },
            )
            .collect();
        energies.iter().sum()
    }

    /// The vertex-frames the global step solves for, over all its systems: the
    /// window's vertex-frames less the held ones with hard constraints (the key frame,
    /// the anchored window ends, the vertices outside the region of interest), all of
    /// them with soft ones. The global step's work grows with this count, not with the
    /// window's size.
    pub fn unknowns(&self) -> usize {
        self.systems.iter().map(|s| s.unknowns.len()).sum()
    }

    /// The global step from rotations `r`, warm-started from `p`: for every unknown
    /// `a`, `b_a = sum_b w_ab (R_a + R_b) e_ab / 2` (`e_ab = p_a - p_b` at rest) plus the
    /// fixed neighbours' `w_ab p'_b`, as `R_a s_a / 2 + sum_b w_ab R_b e_ab / 2` with
    /// `s_a = sum_b w_ab e_ab` (rows in parallel); the independent
    /// systems are solved in parallel.
    pub fn global(&self, r: &[Matrix4<f64>], p: &[Vector4<f64>]) -> Result<(Vec<Vector4<f64>>, usize), ArapError> {
        let mut out = Vec::new();
        let linear = self.global_into(r, p, &mut out)?;
        Ok((out, linear))
    }

    /// [`Self::global`] into `out` (resized to one point per window vertex, its memory
    /// reused), returning the conjugate-gradient steps. The systems' right-hand sides
    /// and iterates are kept from one call to the next: on the 2 M vertex-frame case
    /// they are 250 MB, which allocated afresh at every step cost page faults.
    pub fn global_into<R: StoredRotation>(
        &self,
        r: &[R],
        p: &[Vector4<f64>],
        out: &mut Vec<Vector4<f64>>,
    ) -> Result<usize, ArapError> {
        let mut buffers = self.buffers.try_lock().map(|mut b| std::mem::take(&mut *b)).unwrap_or_default();
        buffers.resize_with(self.systems.len(), || (Mat::zeros(0, 0), Mat::zeros(0, 0)));
        let solved: Vec<Result<usize, ArapError>> = self
            .systems
            .par_iter()
            .zip(buffers.par_iter_mut())
            .map(|(system, (rhs, x))| {
                let m = system.unknowns.len();
                for buffer in [&mut *rhs, &mut *x] {
                    if (buffer.nrows(), buffer.ncols()) != (m, 4) {
                        *buffer = Mat::zeros(m, 4);
                    }
                }
                let (problem, chunks) = (self, || system.unknowns.par_chunks(GLOBAL_ROWS));
                rhs.as_mut()
                    .par_row_chunks_mut(GLOBAL_ROWS)
                    .zip(chunks())
                    .for_each(|(target, unknowns)| vector_unit(RhsRows { problem, r, unknowns, target }));
                x.as_mut().par_row_chunks_mut(GLOBAL_ROWS).zip(chunks()).for_each(|(mut target, unknowns)| {
                    for (j, &a) in unknowns.iter().enumerate() {
                        for c in 0..4 {
                            target[(j, c)] = p[a][c];
                        }
                    }
                });
                let info = system.solver.solve(rhs.as_ref(), x.as_mut())?;
                if info.direct_fallback {
                    self.direct_fallbacks.fetch_add(1, AtomicOrdering::Relaxed);
                }
                Ok(if system.iterative && !info.direct_fallback { info.iterations } else { 0 })
            })
            .collect();
        let linear = solved.into_iter().sum::<Result<usize, ArapError>>();
        if linear.is_ok() {
            out.resize(p.len(), Vector4::zeros());
            out.par_iter_mut().enumerate().for_each(|(a, o)| {
                *o = match self.slots[a] {
                    NOT_SOLVED => match (self.penalty, self.held.target(a, &self.rest)) {
                        (None, Some(t)) => t,
                        _ => p[a],
                    },
                    (s, j) => {
                        let (x, j) = (&buffers[s as usize].1, j as usize);
                        Vector4::new(x[(j, 0)], x[(j, 1)], x[(j, 2)], x[(j, 3)])
                    }
                };
            });
        }
        if let Ok(mut kept) = self.buffers.try_lock() {
            *kept = buffers;
        }
        linear
    }

    /// Row `a` of the global step's right-hand side (see [`Self::global`]), in one
    /// pass over the row: `s_a`, the neighbours' terms and the held neighbours' `w_ab
    /// t_b` (hard mode; `lambda t_a` for a held `a` in soft mode) side by side.
    #[inline(always)]
    fn rhs_row<R: StoredRotation>(&self, r: &[R], a: usize) -> Vector4<f64> {
        let (mut s_a, mut neighbours, mut held) = (Vector4::zeros(), Vector4::zeros(), Vector4::zeros());
        for (b, w_ab) in self.w.row(a) {
            let e_ab = self.rest[a] - self.rest[b];
            s_a += w_ab * e_ab;
            neighbours += (0.5 * w_ab) * r[b].times(&e_ab);
            if self.penalty.is_none() {
                if let Some(t) = self.held.target(b, &self.rest) {
                    held += w_ab * t;
                }
            }
        }
        if let Some(l) = self.penalty {
            held = self.held.target(a, &self.rest).map_or(Vector4::zeros(), |t| l * t);
        }
        0.5 * r[a].times(&s_a) + held + neighbours
    }

    /// Runs the iteration: initial guess by one global step with `R = I`, then
    /// local-global steps (Anderson-accelerated with an energy safeguard, or plain)
    /// until the largest displacement and its geometric-tail estimate
    /// `d_k rho / (1 - rho)`, `rho = d_k / d_(k-1)`, are both below the tolerance. At
    /// a relative tolerance of `1e-5` or looser the rotations and Anderson's differences
    /// are kept in single precision between the steps (half their memory and traffic;
    /// the fixed point moves by about `1e-7` relative, far inside the tolerance), else
    /// in double.
    pub fn run(&self, options: &SpacetimeOptions, timings: &mut Timings) -> Result<SpacetimeResult, ArapError> {
        self.run_from(None, options, timings, &mut |_| ControlFlow::Continue(()))
    }

    /// [`Self::run`] from `start` (a previous solution, 4D, one point per window vertex:
    /// a warm start, the constrained vertices moved to their targets) in place of the
    /// initial guess; `None` is [`Self::run`]. `progress(i)` is called as iteration
    /// `i + 1` starts, and with the final count at the end; where it breaks, the run
    /// stops with [`ArapError::Stopped`].
    pub fn run_from(
        &self,
        start: Option<&[Vector4<f64>]>,
        options: &SpacetimeOptions,
        timings: &mut Timings,
        progress: &mut dyn FnMut(usize) -> ControlFlow<()>,
    ) -> Result<SpacetimeResult, ArapError> {
        self.iterate_kept(start, None, options, timings, progress)
    }

    /// [`Self::run_from`] continuing a previous run of this problem (with other key-frame
    /// positions or targets): Anderson starts from `window`, the previous run's window
    /// of differences ([`Anderson::new_map`]: the targets enter the map as a constant,
    /// so its differences still hold), and leaves its own there. The first step is then
    /// a mixed one, not a plain one; the energy safeguard still applies. A window of
    /// another precision or size, or `None`, starts afresh. Unlike [`Self::run_from`],
    /// which drops it before forming the result, the window is kept (its memory with it).
    pub fn run_continued(
        &self,
        start: Option<&[Vector4<f64>]>,
        window: &mut Option<Window>,
        options: &SpacetimeOptions,
        timings: &mut Timings,
        progress: &mut dyn FnMut(usize) -> ControlFlow<()>,
    ) -> Result<SpacetimeResult, ArapError> {
        self.iterate_kept(start, Some(window), options, timings, progress)
    }

    /// [`Self::iterate`] with the rotations kept in the precision the tolerance asks for
    /// (single at `1e-5` relative and looser, see [`Self::run`]).
    fn iterate_kept(
        &self,
        start: Option<&[Vector4<f64>]>,
        kept: Option<&mut Option<Window>>,
        options: &SpacetimeOptions,
        timings: &mut Timings,
        progress: &mut dyn FnMut(usize) -> ControlFlow<()>,
    ) -> Result<SpacetimeResult, ArapError> {
        if self.single_rotations {
            self.iterate::<Matrix4<f32>>(start, kept, options, timings, progress)
        } else {
            self.iterate::<Matrix4<f64>>(start, kept, options, timings, progress)
        }
    }

    /// [`Self::run_from`] with the rotations kept as `R` between the steps, and
    /// Anderson's window taken from and left in `kept` where given.
    fn iterate<R: StoredRotation>(
        &self,
        start: Option<&[Vector4<f64>]>,
        mut kept: Option<&mut Option<Window>>,
        options: &SpacetimeOptions,
        timings: &mut Timings,
        progress: &mut dyn FnMut(usize) -> ControlFlow<()>,
    ) -> Result<SpacetimeResult, ArapError> {
        let t0 = Instant::now();
        // Anderson's window as the previous run left it, where it has this run's size and
        // precision: that of the rotations kept (single at loose tolerances).
        let n = 4 * self.rest.len();
        let continued = kept
            .as_mut()
            .and_then(|w| w.take())
            .and_then(R::Scalar::unwrap)
            .filter(|a| a.window_size() == options.anderson_window && a.vector_len().map_or(true, |len| len == n));
        // What this run allocates is refused up front where it would not fit: the global
        // step's vectors are made by the first run and kept.
        let first_run = self.buffers.try_lock().is_ok_and(|b| b.is_empty());
        let buffers = RunBuffers {
            vertex_frames: self.rest.len(),
            rotation: size_of::<R>(),
            difference: size_of::<R::Scalar>(),
            anderson_window: match options.acceleration {
                Acceleration::Anderson if continued.is_none() => options.anderson_window,
                _ => 0,
            },
            unknowns: if first_run { self.systems.iter().map(|s| s.unknowns.len()).sum() } else { 0 },
            pcg: self.is_iterative(),
        };
        buffers.ensure_room((self.n_frames, self.v))?;
        let fallbacks_before = self.direct_fallbacks.load(AtomicOrdering::Relaxed);
        let (mut local, mut global) = (0.0, 0.0);
        // One buffer of rotations, overwritten by every local step (on the 2 M
        // vertex-frame case 250 MB in double precision, 125 MB in single): identities
        // for the first guess.
        let mut r: Vec<R> = Vec::new();
        let (mut x, first_linear) = timed(&mut global, || self.first_guess(start, &mut r))?;
        let mut log = IterationLog { linear_iterations: vec![first_linear], ..Default::default() };
        let mut e = timed(&mut local, || self.local_step_into(&x, &mut r));
        log.energy.push(e);
        // `g = G(x)`, and a spare iterate's buffer: every step writes into buffers
        // it reuses (each is 63 MB on the 2 M case).
        let (mut g, mut spare) = (Vec::new(), Vec::new());
        let li = timed(&mut global, || self.global_into(&r, &x, &mut g))?;
        log.linear_iterations.push(li);
        let iterative = self.is_iterative();
        let mut stop_reason = StopReason::MaxIterations;
        let mut anderson = continued.unwrap_or_else(|| Anderson::<R::Scalar>::new(options.anderson_window));
        anderson.new_map();
        let mut iterations = 0;
        while iterations < options.max_iterations {
            if progress(iterations).is_break() {
                return Err(ArapError::Stopped);
            }
            iterations += 1;
            // The candidate, in the spare buffer (which holds the previous iterate: the
            // swap below puts it there).
            match options.acceleration {
                Acceleration::Anderson => anderson_step(&mut anderson, &x, &g, &mut spare),
                Acceleration::None => spare.clone_from(&g),
            }
            // The rotations of x are used no more (the next global step takes the
            // candidate's): the candidate's overwrite them.
            let e_c = timed(&mut local, || {
                let e_c = self.local_step_into(&spare, &mut r);
                if options.acceleration == Acceleration::Anderson && !(e_c <= e) {
                    // Safeguard: the plain step never raises the energy.
                    anderson.reset();
                    spare.clone_from(&g);
                    return self.local_step_into(&spare, &mut r);
                }
                e_c
            });
            let d = spare.par_iter().zip(&x).map(|(a, b)| (a - b).norm()).reduce(|| 0.0, f64::max);
            // The candidate becomes x; the old x's buffer is the next spare.
            std::mem::swap(&mut x, &mut spare);
            e = e_c;
            log.energy.push(e);
            log.max_displacement.push(d);
            // A step that moved nothing after an inexact solve that did no work is a
            // stall at the solver's floor, not convergence.
            let last_linear = log.linear_iterations.last().copied().unwrap_or(0);
            if d == 0.0 && iterative && last_linear == 0 && self.inner_floor_binds {
                stop_reason = StopReason::Stalled;
                break;
            }
            if d < options.tolerance && (geometric_tail(&log.max_displacement) < options.tolerance || d == 0.0) {
                stop_reason = StopReason::Converged;
                break;
            }
            let li = timed(&mut global, || self.global_into(&r, &x, &mut g))?;
            log.linear_iterations.push(li);
        }
        // The run is done: a break now stops nothing.
        let _ = progress(iterations);
        timings.iterate += t0.elapsed().as_secs_f64();
        timings.local += local;
        timings.global += global;
        // The run's buffers go before the result's frames are formed (on the 2 M case
        // they are 600 MB, which would otherwise set the peak).
        match kept {
            Some(window) => *window = Some(R::Scalar::wrap(anderson)),
            None => drop(anderson),
        }
        drop((r, g, spare));
        log.direct_fallbacks = self.direct_fallbacks.load(AtomicOrdering::Relaxed) - fallbacks_before;
        Ok(self.result(x, log, iterations, stop_reason, *timings))
    }

    /// Whether the global step runs PCG (else sparse Cholesky).
    fn is_iterative(&self) -> bool {
        self.systems.iter().any(|s| s.iterative)
    }

    /// The first iterate: the warm start with the constrained vertices at their targets,
    /// or the global step from the rest pose with identity rotations (in `r`, which
    /// then holds them).
    fn first_guess<R: StoredRotation>(
        &self,
        start: Option<&[Vector4<f64>]>,
        r: &mut Vec<R>,
    ) -> Result<(Vec<Vector4<f64>>, usize), ArapError> {
        match start {
            Some(p) if p.len() == self.rest.len() => {
                Ok((p.par_iter().enumerate().map(|(a, x)| self.held.target(a, &self.rest).unwrap_or(*x)).collect(), 0))
            }
            _ => {
                r.clear();
                r.resize(self.rest.len(), R::identity());
                let mut out = Vec::new();
                let linear = self.global_into(r, &self.rest, &mut out)?;
                Ok((out, linear))
            }
        }
    }

    /// The result of the final iterate `x`.
    fn result(
        &self,
        x: Vec<Vector4<f64>>,
        log: IterationLog,
        iterations: usize,
        stop_reason: StopReason,
        timings: Timings,
    ) -> SpacetimeResult {
        let v = self.v;
        let frames = (0..self.n_frames)
            .map(|k| (0..v).map(|i| x[k * v + i].fixed_rows::<3>(1).into_owned()).collect())
            .collect();
        let max_time_drift =
            (0..x.len()).map(|a| (x[a][0] / self.sqrt_alpha - self.frame_times[a / v]).abs()).fold(0.0, f64::max);
        SpacetimeResult {
            frames,
            solution: x,
            energy: log.energy,
            max_displacement: log.max_displacement,
            iterations,
            converged: stop_reason == StopReason::Converged,
            stop_reason,
            max_time_drift,
            linear_iterations: log.linear_iterations,
            direct_fallbacks: log.direct_fallbacks,
            unknowns: self.unknowns(),
            solver: if self.is_iterative() {
                SolverMethod::PcgBlockGaussSeidel
            } else {
                SolverMethod::CholeskyNestedDissection
            },
            lambda: self.penalty,
            timings,
        }
    }
}

/// The covariances `S_a` of `rows` into `out` (cleared first).
struct Covariances<'a> {
    problem: &'a SpacetimeProblem,
    p: &'a [Vector4<f64>],
    rows: Range<usize>,
    out: &'a mut Vec<Matrix4<f64>>,
    /// [`covariance`]'s `Q_a` of each row, where the energy is taken from them (else
    /// they are not formed).
    squares: Option<&'a mut Vec<f64>>,
}

impl Kernel for Covariances<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        self.out.clear();
        match self.squares {
            Some(squares) => {
                squares.clear();
                for a in self.rows {
                    let (s, q) = covariance(self.problem.spokes(self.p, a));
                    self.out.push(s);
                    squares.push(q);
                }
            }
            // `Q_a` unused: inlined, its sums are dropped as dead code.
            None => self.out.extend(self.rows.map(|a| covariance(self.problem.spokes(self.p, a)).0)),
        }
    }
}

/// The energy of `rows` at their fitted rotations, summed over the spokes in row order.
struct Energies<'a> {
    problem: &'a SpacetimeProblem,
    p: &'a [Vector4<f64>],
    rows: Range<usize>,
    fitted: &'a [Matrix4<f64>],
}

impl Kernel for Energies<'_> {
    type Output = f64;

    #[inline(always)]
    fn run(self) -> f64 {
        let mut e = 0.0;
        for (a, ra) in self.rows.zip(self.fitted) {
            e += self.problem.spokes_energy(self.p, a, ra);
        }
        e
    }
}

/// Rows of a system's right-hand side: row `j` of `target` is
/// [`SpacetimeProblem::rhs_row`] of `unknowns[j]`.
struct RhsRows<'a, R> {
    problem: &'a SpacetimeProblem,
    r: &'a [R],
    unknowns: &'a [usize],
    target: MatMut<'a, f64>,
}

impl<R: StoredRotation> Kernel for RhsRows<'_, R> {
    type Output = ();

    #[inline(always)]
    fn run(mut self) {
        for (j, &a) in self.unknowns.iter().enumerate() {
            let value = self.problem.rhs_row(self.r, a);
            for c in 0..4 {
                self.target[(j, c)] = value[c];
            }
        }
    }
}

/// `f()`, its seconds added to `seconds`.
fn timed<T>(seconds: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *seconds += t.elapsed().as_secs_f64();
    out
}

/// What each iteration of a run records.
#[derive(Default)]
struct IterationLog {
    energy: Vec<f64>,
    max_displacement: Vec<f64>,
    linear_iterations: Vec<usize>,
    direct_fallbacks: usize,
}

/// The distance still to go estimated from the last two displacements, `d rho / (1 - rho)`
/// with `rho = d_n / d_(n-1)` (a geometric tail); infinite before two steps or where
/// they do not shrink.
fn geometric_tail(displacements: &[f64]) -> f64 {
    match displacements {
        [.., before, d] => {
            let rho = d / before;
            if rho < 1.0 {
                d * rho / (1.0 - rho)
            } else {
                f64::INFINITY
            }
        }
        _ => f64::INFINITY,
    }
}

/// Anderson acceleration on the flat coordinates of the iterates (read in place):
/// `previous_then_next` (resized) holds the previous iterate on entry, as
/// [`Anderson::step_into`] asks, and the next one on return.
fn anderson_step<T: crate::anderson::Difference>(
    anderson: &mut Anderson<T>,
    x: &[Vector4<f64>],
    g: &[Vector4<f64>],
    previous_then_next: &mut Vec<Vector4<f64>>,
) {
    previous_then_next.resize(g.len(), Vector4::zeros());
    anderson.step_into(bytemuck::cast_slice(x), bytemuck::cast_slice(g), bytemuck::cast_slice_mut(previous_then_next));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edit::SolverChoice;
    use spacetime_geometry::fixtures;

    /// The local step's and the global step's loops give the same bits on the widest
    /// vector unit (AVX2 here) as compiled for the baseline: covariances (with and
    /// without their `Q_a`), energies and right-hand-side rows of every vertex of a
    /// moved sphere.
    #[test]
    fn the_vector_unit_gives_the_baselines_bits() {
        use crate::vector_unit::baseline;
        let seq = fixtures::wobbling_sphere(6);
        let v = seq.n_vertices();
        let options = hard_pcg_options(1e-3);
        let problem =
            SpacetimeProblem::new(&seq, 3, &moved_key(&seq, 1.0), &vec![true; v], &options, &mut Timings::default())
                .unwrap();
        let mut next = fixtures::stream(11);
        let p: Vec<Vector4<f64>> = problem.rest.iter().map(|x| x + Vector4::from_fn(|_, _| 0.05 * next())).collect();
        let rows = 0..p.len();
        let (mut wide, mut narrow) = (Vec::new(), Vec::new());
        let (mut wide_q, mut narrow_q) = (Vec::new(), Vec::new());
        vector_unit(Covariances {
            problem: &problem,
            p: &p,
            rows: rows.clone(),
            out: &mut wide,
            squares: Some(&mut wide_q),
        });
        baseline(Covariances {
            problem: &problem,
            p: &p,
            rows: rows.clone(),
            out: &mut narrow,
            squares: Some(&mut narrow_q),
        });
        assert_eq!(wide, narrow);
        assert!(wide_q.iter().zip(&narrow_q).all(|(a, b)| a.to_bits() == b.to_bits()));
        // Without the `Q_a` (double precision), the same covariances.
        let mut alone = Vec::new();
        vector_unit(Covariances { problem: &problem, p: &p, rows: rows.clone(), out: &mut alone, squares: None });
        assert_eq!(alone, wide);
        let fitted: Vec<Matrix4<f64>> = wide.iter().map(crate::fit_rotation4).collect();
        let energy = |wide: bool| {
            let kernel = Energies { problem: &problem, p: &p, rows: rows.clone(), fitted: &fitted };
            if wide {
                vector_unit(kernel)
            } else {
                baseline(kernel)
            }
        };
        assert_eq!(energy(true).to_bits(), energy(false).to_bits());
        let stored: Vec<Matrix4<f32>> = fitted.iter().map(Matrix4::<f32>::from_fit).collect();
        let unknowns: Vec<usize> = problem.systems.iter().flat_map(|s| s.unknowns.iter().copied()).collect();
        let (mut wide, mut narrow) = (Mat::<f64>::zeros(unknowns.len(), 4), Mat::<f64>::zeros(unknowns.len(), 4));
        vector_unit(RhsRows { problem: &problem, r: &stored, unknowns: &unknowns, target: wide.as_mut() });
        baseline(RhsRows { problem: &problem, r: &stored, unknowns: &unknowns, target: narrow.as_mut() });
        assert!(wide.norm_l2() > 0.0);
        assert_eq!(wide, narrow);
    }

    /// The local step's energy from the covariances (`Q_a - 2 tr(R_a S_a)`, kept
    /// single-precision rotations) and from the spokes (double) are the spokes' energy
    /// summed directly here, `sum_a sum_b w_ab |dp - R_a dr|^2`, plus the soft penalty:
    /// at the rest positions (where the spokes' part vanishes), at moved ones, and at
    /// rotations other than the fitted ones.
    #[test]
    fn the_energy_from_the_covariances_is_the_spokes_energy() {
        let seq = fixtures::wobbling_sphere(6);
        let v = seq.n_vertices();
        for constraints in [ConstraintMode::Hard, ConstraintMode::Soft] {
            let options = SpacetimeOptions { constraints, ..hard_pcg_options(1e-3) };
            let problem = SpacetimeProblem::new(
                &seq,
                3,
                &moved_key(&seq, 1.0),
                &vec![true; v],
                &options,
                &mut Timings::default(),
            )
            .unwrap();
            let mut next = fixtures::stream(5);
            let moved: Vec<Vector4<f64>> =
                problem.rest.iter().map(|x| x + Vector4::from_fn(|_, _| 0.05 * next())).collect();
            let direct = |p: &[Vector4<f64>], r: &[Matrix4<f64>]| -> f64 {
                (0..p.len())
                    .map(|a| {
                        let spokes: f64 =
                            problem.spokes(p, a).map(|(w, dr, dp)| w * (dp - r[a] * dr).norm_squared()).sum();
                        spokes + problem.penalty_energy(p, a)
                    })
                    .sum()
            };
            // Both forms, at the same fitted rotations (the fit is double either way).
            let energies = |p: &[Vector4<f64>]| {
                let (r, from_spokes) = problem.local_step(p);
                let from_covariances = problem.local_step_into(p, &mut Vec::<Matrix4<f32>>::new());
                (r, from_spokes, from_covariances)
            };
            let scale: f64 = (0..v)
                .map(|a| problem.spokes(&problem.rest, a).map(|(w, dr, _)| w * dr.norm_squared()).sum::<f64>())
                .sum();
            // The spokes' part vanishes at rest; the soft penalty does not (the key moved).
            let (r, e, f) = energies(&problem.rest);
            let penalty: f64 = (0..problem.rest.len()).map(|a| problem.penalty_energy(&problem.rest, a)).sum();
            assert_eq!(penalty > 0.0, constraints == ConstraintMode::Soft);
            let d = direct(&problem.rest, &r);
            assert!([e, f, d].iter().all(|x| (x - penalty).abs() < 1e-12 * scale), "{e} {f} {d} {penalty}");
            let (r, e, f) = energies(&moved);
            let d = direct(&moved, &r);
            assert!(d > 1e-3 * scale && (e - d).abs() < 1e-14 * d, "{constraints:?}: {e} against {d}");
            assert!((f - d).abs() < 1e-12 * d, "{constraints:?}: {f} against {d}");
            // Any rotation: Q_a - 2 tr(R S_a) is the energy of that R, not only the best.
            let other: Vec<Matrix4<f64>> = r.iter().map(|r| r.transpose()).collect();
            let rows = 0..moved.len();
            let (mut s, mut q) = (Vec::new(), Vec::new());
            Covariances { problem: &problem, p: &moved, rows: rows.clone(), out: &mut s, squares: Some(&mut q) }.run();
            let from_covariances: f64 =
                rows.map(|a| vertex_energy(&s[a], q[a], &other[a]) + problem.penalty_energy(&moved, a)).sum();
            let d = direct(&moved, &other);
            assert!((from_covariances - d).abs() < 1e-12 * d, "{from_covariances} against {d}");
        }
    }

    /// At rest every vertex's energy is zero, and the covariance form `Q_a - 2 tr(R_a
    /// S_a)` is a difference of two equal sums: its rounding may not make the energy a
    /// user sees negative (it was `-3.8e-15` for a zero move of the bar).
    #[test]
    fn the_energy_at_rest_is_not_negative() {
        for seq in [fixtures::bar(5), fixtures::wobbling_sphere(6)] {
            let key = seq.frame(3).to_vec();
            let options = SpacetimeOptions { constraints: ConstraintMode::Hard, ..hard_pcg_options(1e-3) };
            let free = vec![true; seq.n_vertices()];
            let problem = SpacetimeProblem::new(&seq, 3, &key, &free, &options, &mut Timings::default()).unwrap();
            let e = problem.local_step_into(&problem.rest, &mut Vec::<Matrix4<f32>>::new());
            let scale: f64 = (0..problem.rest.len())
                .map(|a| problem.spokes(&problem.rest, a).map(|(w, dr, _)| w * dr.norm_squared()).sum::<f64>())
                .sum();
            assert!((0.0..1e-14 * scale).contains(&e), "{e} (scale {scale})");
        }
    }

    /// The key frame (frame 3) of `seq` with its first 40 vertices moved by
    /// `shift (0.1, 0.05, 0)`.
    fn moved_key(seq: &Sequence, shift: f64) -> Vec<Vector3<f64>> {
        let mut key = seq.frame(3).to_vec();
        for x in key.iter_mut().take(40) {
            *x += Vector3::new(0.1, 0.05, 0.0) * shift;
        }
        key
    }

    /// Hard constraints, PCG, Anderson, the ends anchored, alpha 0.5, at `tolerance`.
    fn hard_pcg_options(tolerance: f64) -> SpacetimeOptions {
        SpacetimeOptions {
            alpha: 0.5,
            weighting: Weighting::Dec,
            constraints: ConstraintMode::Hard,
            lambda: None,
            acceleration: Acceleration::Anderson,
            anderson_window: 6,
            tolerance,
            max_iterations: 500,
            solver: SolverChoice::Pcg,
            anchor_ends: true,
        }
    }

    /// The rotations kept in single precision move the result far less than the
    /// tolerance: the same edit run with single and double rotations ends within
    /// `1e-6` of the key frame's size and with energies `1e-8` apart (relative).
    #[test]
    fn single_precision_rotations_move_the_result_far_inside_the_tolerance() {
        let seq = fixtures::wobbling_sphere(6);
        let v = seq.n_vertices();
        let key = moved_key(&seq, 1.0);
        let options = hard_pcg_options(1e-4);
        let problem = SpacetimeProblem::new(&seq, 3, &key, &vec![true; v], &options, &mut Timings::default()).unwrap();
        assert!(problem.single_rotations);
        let single = problem
            .iterate::<Matrix4<f32>>(None, None, &options, &mut Timings::default(), &mut |_| ControlFlow::Continue(()))
            .unwrap();
        let double = problem
            .iterate::<Matrix4<f64>>(None, None, &options, &mut Timings::default(), &mut |_| ControlFlow::Continue(()))
            .unwrap();
        assert!(single.converged && double.converged);
        let (lo, hi) = spacetime_geometry::bounding_box(&key);
        let gap = single.solution.iter().zip(&double.solution).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(gap < 1e-6 * (hi - lo).norm(), "results {gap:e} apart");
        let (es, ed) = (single.energy.last().unwrap(), double.energy.last().unwrap());
        assert!((es - ed).abs() <= 1e-8 * ed, "energies {es} and {ed}");
    }

    /// A run continued after a move of the key frame (the previous run's Anderson
    /// window kept, its first step a mixed one) ends where a fresh run from the same
    /// start ends, to the tolerance: the window changes the path, not the fixed point.
    #[test]
    fn a_continued_run_ends_where_a_fresh_run_ends() {
        let seq = fixtures::wobbling_sphere(6);
        let v = seq.n_vertices();
        let moved = |shift: f64| moved_key(&seq, shift);
        let options = hard_pcg_options(1e-7);
        let timings = &mut Timings::default();
        let mut problem = SpacetimeProblem::new(&seq, 3, &moved(1.0), &vec![true; v], &options, timings).unwrap();
        let mut window = None;
        let first =
            problem.run_continued(None, &mut window, &options, timings, &mut |_| ControlFlow::Continue(())).unwrap();
        assert!(first.converged && window.is_some());
        for shift in [1.1, 1.3, 0.8] {
            problem.set_key_positions(&moved(shift));
            let fresh =
                problem.run_from(Some(&first.solution), &options, timings, &mut |_| ControlFlow::Continue(())).unwrap();
            let continued =
                problem
                    .run_continued(Some(&first.solution), &mut window, &options, timings, &mut |_| {
                        ControlFlow::Continue(())
                    })
                    .unwrap();
            assert!(fresh.converged && continued.converged, "shift {shift}");
            let gap = fresh.solution.iter().zip(&continued.solution).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            assert!(gap < 10.0 * options.tolerance, "shift {shift}: results {gap:e} apart");
            // Both moved the key frame's first vertex to its new target.
            let target = moved(shift)[0];
            let k = 3 * v;
            assert!((continued.solution[k].fixed_rows::<3>(1) - target).norm() < 1e-12, "shift {shift}");
        }
    }
}
