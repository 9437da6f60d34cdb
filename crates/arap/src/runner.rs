//! A whole edit: step 1 on the key frame, step 2 over the window, and the report.

use crate::anderson::Window;
use crate::edit::{check_reach, length, Acceleration, KeyframeMethod, ResolvedEdit, WeightsKind};
use crate::keyframe::{Arap, KeyframeEditor, PreparedKeyframe, SrArap, StaticOptions, StaticResult};
use crate::spacetime::{SpacetimeOptions, SpacetimeProblem, StopReason};
use crate::ArapError;
use crate::Timings;
use nalgebra::Vector3;
use serde::Serialize;
use spacetime_blocktri::{BlockTriError, SolverMethod};
use spacetime_geometry::{bounding_box, Metric, Sequence};
use spacetime_topology::Renumbering;
use std::ops::ControlFlow;
use std::time::Instant;

/// The report of an edit (the fields of docs/editing.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EditReport {
    /// Iterations of step 2 (per-frame: the largest count of any frame).
    pub iterations: usize,
    /// Whether the stop rule was met by a real step.
    pub converged: bool,
    /// Why the iteration stopped (`converged`, `max-iterations`, `stalled`).
    pub stop_reason: StopReason,
    /// Energy per iteration, the initial guess first.
    pub energy: Vec<f64>,
    /// Largest vertex displacement per iteration.
    pub max_displacement: Vec<f64>,
    /// Largest `|t' - t^k|`.
    pub max_time_drift: f64,
    /// The absolute alpha used.
    pub alpha: f64,
    /// `anderson` or `none`.
    pub acceleration: Acceleration,
    /// The weights.
    pub weights: WeightsKind,
    /// `hard` or `soft`.
    pub constraints: crate::edit::ConstraintMode,
    /// Soft penalty, if soft.
    pub lambda: Option<f64>,
    /// The linear solver of step 2.
    pub solver: SolverMethod,
    /// Conjugate-gradient iterations per global step.
    pub linear_iterations: Vec<usize>,
    /// Global solves that PCG could not finish, done again by sparse Cholesky.
    pub direct_fallbacks: usize,
    /// Vertex-frames the 4D global step solves for: the window's less those held
    /// (with hard constraints), all of them (soft); 0 for the per-frame baseline.
    pub unknowns: usize,
    /// Step-1 editor.
    pub keyframe_method: KeyframeMethod,
    /// Step-1 iterations.
    pub keyframe_iterations: usize,
    /// Step-1 energy per iteration.
    pub keyframe_energy: Vec<f64>,
    /// The absolute stop tolerance.
    pub tolerance: f64,
    /// Key frame, window.
    pub keyframe: usize,
    /// `[k0, k1]`.
    pub window: [usize; 2],
    /// Seconds per phase.
    pub timings: Timings,
}

/// An edited sequence and its report.
#[derive(Debug, Clone)]
pub struct EditOutcome {
    /// Every frame of the output (frames outside the window are the input's, bit for bit).
    pub frames: Vec<Vec<Vector3<f64>>>,
    /// The report.
    pub report: EditReport,
}

fn editor(method: KeyframeMethod) -> Box<dyn KeyframeEditor> {
    match method {
        KeyframeMethod::Arap => Box::new(Arap),
        KeyframeMethod::SrArap => Box::new(SrArap::default()),
    }
}

/// A run's progress callback: `progress(iteration, max)` as each iteration starts, and
/// with the final count at the end. `ControlFlow::Break` stops the run there, which
/// then returns [`ArapError::Stopped`] (the Python package stops on Ctrl-C this way).
pub type Progress<'a> = dyn FnMut(usize, usize) -> ControlFlow<()> + 'a;

/// No progress to report, and no stop: `run_edit(&seq, &edit, &mut quiet)`.
pub fn quiet(_iteration: usize, _max: usize) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// Runs `edit` on `seq`. `progress(iteration, max)` is called as the iterations go
/// ([`Progress`]; [`quiet`] for none). One [`Editor::prepare`] and one
/// [`Editor::solve_with_progress`] at the edit's targets.
///
/// Every position and every number of the report is finite, or the edit is an error
/// ([`ArapError::NonFinite`]).
pub fn run_edit(seq: &Sequence, edit: &ResolvedEdit, progress: &mut Progress<'_>) -> Result<EditOutcome, ArapError> {
    let targets: Vec<Vector3<f64>> = edit.handles.iter().map(|h| h.1).collect();
    // The targets are known before the set-up: step 1 runs beside it.
    let mut editor = Editor::prepare_unexplained(seq, edit, true).map_err(|e| explain_solve(e, seq, edit))?;
    // One solve: nothing to continue, so Anderson's window is not kept past it (on the
    // 2 M vertex-frame case it would stay while the result is formed, at the peak).
    editor.keep_window = false;
    editor.solve_with_progress(&targets, progress)
}

/// A prepared edit: libigl's `arap_precomputation` / `arap_solve` split, in 4D.
/// [`Editor::prepare`] does once what does not depend on where the handles go (the
/// window's operator, the constraint split, the factorisations and preconditioners);
/// [`Editor::solve`] runs steps 1 and 2 for new handle targets, each warm-started from
/// the previous results (extrapolated along the handles' last move, see `History`),
/// Anderson continuing from the previous solve's window of differences.
///
/// ```
/// use nalgebra::Vector3;
/// use spacetime_arap::{EditFile, Editor, ResolvedEdit};
/// let seq = spacetime_geometry::fixtures::bar(5);
/// let file = EditFile::from_json(
///     r#"{"keyframe": 4, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#,
/// ).unwrap();
/// let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).unwrap();
/// let mut editor = Editor::prepare(&seq, &edit).unwrap();
/// let start = seq.frame(4)[0];
/// for step in 1..=3 {
///     let target = start + Vector3::new(0.1 * step as f64, 0.0, 0.0);
///     let outcome = editor.solve(&[target]).unwrap();
///     assert!((outcome.frames[4][0] - target).norm() < 1e-9);
/// }
/// ```
pub struct Editor {
    /// The input, scaled by `2^-exponent` (exactly) where it is far from unit size, and
    /// renumbered by `order` where there is one.
    seq: Sequence,
    /// The edit on `seq` (scaled, renumbered), vertices of no face out of the region of
    /// interest.
    edit: ResolvedEdit,
    /// The vertex order the 4D edit works in, where the input's is not local
    /// ([`Renumbering::locality`], docs/editing.md "Vertex order"): results are
    /// given back in the input's.
    order: Option<Renumbering>,
    /// The input's scale exponent: `seq` is the input times `2^-exponent` ([`Editor::prepare`]).
    exponent: i32,
    alpha: f64,
    tolerance: f64,
    spacetime: Option<(SpacetimeProblem, SpacetimeOptions)>,
    /// Step 1, set up for the key frame with the handles at their input positions.
    key: Box<dyn PreparedKeyframe>,
    /// Step 1 already solved beside the set-up (for [`run_edit`], whose targets are the
    /// edit's own), for the first solve to take if its targets are the same.
    presolved: Option<Presolved>,
    /// The set-up's seconds (operator, factorisations), reported with every solve.
    setup: Timings,
    /// The last solves, from which the next one starts.
    history: History,
    /// The last 4D solve's Anderson window, which the next one continues from
    /// ([`SpacetimeProblem::run_continued`]).
    window: Option<Window>,
    /// Whether to keep `window` from one solve to the next (false for [`run_edit`]'s
    /// single solve).
    keep_window: bool,
}

/// Step 1 solved at [`Editor`]'s set-up: the (scaled) handle targets, the result and its
/// seconds.
struct Presolved {
    targets: Vec<Vector3<f64>>,
    key: StaticResult,
    seconds: f64,
}

/// One solve of an [`Editor`]: its (scaled) handle targets, key frame and 4D solution.
struct Solved {
    targets: Vec<Vector3<f64>>,
    key: Vec<Vector3<f64>>,
    solution: Option<Vec<nalgebra::Vector4<f64>>>,
}

/// A predicted start: the key frame and the 4D solution (`None`: the initial guess).
type Start = (Option<Vec<Vector3<f64>>>, Option<Vec<nalgebra::Vector4<f64>>>);

/// The last two solves of an [`Editor`] and the warm start they predict.
///
/// With solves `(t1, x1)` then `(t2, x2)` (handle targets, result), the start for
/// targets `t` is the secant step `x2 + c (x2 - x1)`, `c = <t - t2, t2 - t1> / |t2 - t1|^2`
/// (clamped to `[-2, 2]`): the result's change along the last move of the handles,
/// scaled to the new move's component along it. A drag in equal steps gives `c = 1`; a
/// move across the last one gives `c = 0`, the previous result.
#[derive(Default)]
struct History {
    last: Option<Solved>,
    before: Option<Solved>,
}

impl History {
    /// The secant coefficient `c` for `targets` (0 without two earlier solves).
    fn coefficient(&self, targets: &[Vector3<f64>]) -> f64 {
        let (Some(last), Some(before)) = (&self.last, &self.before) else { return 0.0 };
        let (mut along, mut norm2) = (0.0, 0.0);
        for ((t, t2), t1) in targets.iter().zip(&last.targets).zip(&before.targets) {
            along += (t - t2).dot(&(t2 - t1));
            norm2 += (t2 - t1).norm_squared();
        }
        let c = along / norm2;
        if c.is_finite() {
            c.clamp(-2.0, 2.0)
        } else {
            0.0
        }
    }

    /// The predicted key frame and 4D solution for `targets` (`None` before any solve).
    fn start(&self, targets: &[Vector3<f64>]) -> Start {
        let Some(last) = &self.last else { return (None, None) };
        let c = self.coefficient(targets);
        let before = self.before.as_ref().filter(|_| c != 0.0);
        let key = match before {
            Some(b) => last.key.iter().zip(&b.key).map(|(x2, x1)| x2 + c * (x2 - x1)).collect(),
            None => last.key.clone(),
        };
        let solution = match (&last.solution, before.and_then(|b| b.solution.as_ref())) {
            (Some(x2), Some(x1)) => Some(x2.iter().zip(x1).map(|(x2, x1)| x2 + c * (x2 - x1)).collect()),
            (x2, _) => x2.clone(),
        };
        (Some(key), solution)
    }

    fn push(&mut self, solved: Solved) {
        self.before = self.last.replace(solved);
    }
}

impl Editor {
    /// Everything of `edit` on `seq` that does not depend on the handle targets.
    ///
    /// ARAP is covariant under a similarity of spacetime (positions and times by s, the
    /// soft penalty by s, alpha kept): a sequence far from unit size is edited scaled to
    /// it by a power of two, exactly, and the results are scaled back, so that no product
    /// of coordinates underflows or overflows. (Scaling alpha by `s^2` instead, the
    /// times kept, overflowed for alphas beyond about `1e108` at the smallest scale.)
    pub fn prepare(seq: &Sequence, edit: &ResolvedEdit) -> Result<Self, ArapError> {
        Self::prepare_unexplained(seq, edit, false).map_err(|e| explain_solve(e, seq, edit))
    }

    /// [`Editor::prepare`]; with `solve_key`, step 1 is also solved at the edit's own
    /// targets, beside the 4D set-up (its sequential triangular solves fill the set-up's
    /// idle moments).
    ///
    /// A 4D edit runs in the vertex order of [`Renumbering::locality`] where that is
    /// closer than the input's. If the set-up fails in that order, it is run again in the
    /// input's, whose error (naming the input's vertices, edges and faces) is the one
    /// reported; a refusal for want of memory ([`ArapError::is_about_memory`]) is
    /// reported at once.
    fn prepare_unexplained(input: &Sequence, edit: &ResolvedEdit, solve_key: bool) -> Result<Self, ArapError> {
        match edit.spacetime_weighting().and_then(|_| Renumbering::locality(input.surface())) {
            // A refusal for want of memory names no vertex, and would come in any order.
            Some(order) => Self::prepare_in(input, edit, solve_key, Some(order)).or_else(|e| {
                if e.is_about_memory() {
                    Err(e)
                } else {
                    Self::prepare_in(input, edit, solve_key, None)
                }
            }),
            None => Self::prepare_in(input, edit, solve_key, None),
        }
    }

    /// [`Self::prepare_unexplained`] in the vertex order `order` (the input's if `None`).
    fn prepare_in(
        input: &Sequence,
        edit: &ResolvedEdit,
        solve_key: bool,
        order: Option<Renumbering>,
    ) -> Result<Self, ArapError> {
        let exponent = spacetime_geometry::unit_scale_exponent(input.max_abs_coordinate());
        let f = 2f64.powi(-exponent);
        let mut edit = match &order {
            Some(order) => edit.renumbered(order),
            None => edit.clone(),
        };
        let scaled = match exponent {
            0 => None,
            _ => {
                for (_, t) in &mut edit.handles {
                    *t *= f;
                }
                edit.file.lambda = edit.file.lambda.map(|l| l * f);
                // One frame has no time step: its time enters nothing (and may be any).
                match input.n_frames() {
                    1 => Some(input.scaled_by_power_of_two(-exponent)),
                    _ => Some(
                        input
                            .scaled_in_space_and_time(-exponent)
                            .map_err(|e| time_step_out_of_range(input, &edit).unwrap_or(e))?,
                    ),
                }
            }
        };
        let seq = match (&order, scaled) {
            (Some(order), scaled) => scaled.as_ref().unwrap_or(input).renumbered(order)?,
            (None, Some(scaled)) => scaled,
            (None, None) => input.clone(),
        };
        // A vertex of no face has no edges and no mass: nothing determines where it
        // goes, so it keeps its input position (or its handle's target) in every frame.
        let surface = seq.surface();
        for (i, r) in edit.in_roi.iter_mut().enumerate() {
            *r &= !surface.vertex_faces(i).is_empty();
        }
        let (k0, kf) = (edit.k0, edit.keyframe);
        let window = window(&seq, &edit)?;
        let alpha = absolute_alpha(&edit, &window)?;
        let (lo, hi) = bounding_box(seq.frame(kf));
        let tolerance = edit.file.tolerance * (hi - lo).norm();
        let file = &edit.file;
        let key_in = seq.frame(kf);
        let options = edit.spacetime_weighting().map(|weighting| SpacetimeOptions {
            alpha,
            weighting,
            constraints: file.constraints,
            lambda: file.lambda,
            acceleration: file.acceleration,
            anderson_window: 6,
            tolerance,
            max_iterations: file.max_iterations,
            solver: file.solver,
            anchor_ends: file.anchor_window_ends,
        });
        // The key frame and the 4D systems are set up side by side (they share nothing);
        // `factorize` counts the wall time of both, less the operator's assembly.
        let t_setup = Instant::now();
        let mut setup = Timings::default();
        let static_options = StaticOptions { max_iterations: file.max_iterations, tolerance };
        let (key, spacetime) = rayon::join(
            || -> Result<_, ArapError> {
                let key =
                    editor(file.keyframe_method).prepare(seq.surface(), key_in, &key_targets(&edit, key_in, key_in))?;
                let presolved = solve_key
                    .then(|| {
                        let t = Instant::now();
                        let result = key.deform(key_in, &static_options)?;
                        let targets = edit.handles.iter().map(|h| h.1).collect();
                        Ok::<_, ArapError>(Presolved { targets, key: result, seconds: t.elapsed().as_secs_f64() })
                    })
                    .transpose()?;
                Ok((key, presolved))
            },
            || {
                options
                    .map(|options| {
                        // The key frame's constraint starts at its input; each solve moves it.
                        SpacetimeProblem::new(&window, kf - k0, key_in, &edit.in_roi, &options, &mut setup)
                            .map(|problem| (problem, options))
                    })
                    .transpose()
            },
        );
        let ((key, presolved), spacetime) = (key?, spacetime?);
        setup.factorize = t_setup.elapsed().as_secs_f64() - setup.operator;
        Ok(Self {
            seq,
            edit,
            order,
            exponent,
            alpha,
            tolerance,
            spacetime,
            key,
            presolved,
            setup,
            history: History::default(),
            window: None,
            keep_window: true,
        })
    }

    /// The handle vertices, in the order [`Editor::solve`] takes their targets.
    pub fn handle_vertices(&self) -> Vec<usize> {
        self.edit.handles.iter().map(|&(i, _)| self.order.as_ref().map_or(i, |order| order.old_id(i))).collect()
    }

    /// Steps 1 and 2 with the handles at `targets` (one key-frame position per handle,
    /// in [`Editor::handle_vertices`] order), warm-started from the previous solve.
    /// Targets are checked as an edit file's are: finite, and within
    /// [`MAX_HANDLE_MOVE`](crate::edit::MAX_HANDLE_MOVE) key-frame bounding-box diagonals
    /// of their vertex's input position; a refused solve changes nothing. A solve that
    /// fails on the way leaves no warm start behind: the next one starts cold.
    pub fn solve(&mut self, targets: &[Vector3<f64>]) -> Result<EditOutcome, ArapError> {
        self.solve_with_progress(targets, &mut quiet)
    }

    /// [`Editor::solve`], calling `progress(iteration, max)` as the iterations go; where
    /// it breaks, the solve stops there ([`ArapError::Stopped`], the next solve cold).
    pub fn solve_with_progress(
        &mut self,
        targets: &[Vector3<f64>],
        progress: &mut Progress<'_>,
    ) -> Result<EditOutcome, ArapError> {
        if targets.len() != self.edit.handles.len() {
            let message = format!("{} targets for {} handle vertices", targets.len(), self.edit.handles.len());
            return Err(ArapError::Targets { message });
        }
        if let Some(i) = targets.iter().position(|t| !t.iter().all(|c| c.is_finite())) {
            return Err(ArapError::Targets { message: format!("target {i} is not finite") });
        }
        let f = 2f64.powi(-self.exponent);
        // In the input's units and ids (the scaling by `f` is exact).
        let key_in = self.seq.frame(self.edit.keyframe);
        let (lo, hi) = bounding_box(key_in);
        let moves = self.handle_vertices().into_iter().zip(&self.edit.handles).zip(targets);
        check_reach(length(&(hi - lo)) / f, moves.map(|((v, &(h, _)), &t)| (v, key_in[h] / f, t)))
            .map_err(|message| ArapError::Targets { message: format!("a target {message}") })?;
        for (h, t) in self.edit.handles.iter_mut().zip(targets) {
            h.1 = t * f;
        }
        let outcome = self.solve_scaled(progress).map_err(|e| self.explain(e)).and_then(|mut o| {
            if let Some(order) = &self.order {
                for frame in &mut o.frames {
                    *frame = order.back(frame);
                }
            }
            if self.exponent != 0 {
                scale_back(&mut o, self.exponent);
            }
            check_finite(&o)?;
            Ok(o)
        });
        if outcome.is_err() {
            // What a failed solve left (its result in the history, its differences in
            // Anderson's window) would start the next one: it starts cold instead.
            self.history = History::default();
            self.window = None;
        }
        outcome
    }

    fn explain(&self, e: ArapError) -> ArapError {
        explain_solve(e, &self.seq, &self.edit)
    }

    fn solve_scaled(&mut self, progress: &mut Progress<'_>) -> Result<EditOutcome, ArapError> {
        let (seq, edit) = (&self.seq, &self.edit);
        let file = &edit.file;
        let (k0, k1, kf) = (edit.k0, edit.k1, edit.keyframe);
        let surface = seq.surface();
        let key_in = seq.frame(kf);
        let targets_for = |frame: &[Vector3<f64>]| key_targets(edit, key_in, frame);
        let static_options = StaticOptions { max_iterations: file.max_iterations, tolerance: self.tolerance };
        let mut timings = self.setup;
        let t_key = Instant::now();
        let targets: Vec<Vector3<f64>> = edit.handles.iter().map(|h| h.1).collect();
        let (warm_key, warm) = self.history.start(&targets);
        let key = match self.presolved.take().filter(|p| p.targets == targets && warm_key.is_none()) {
            // Solved at the set-up, from the same start (the input) to the same targets:
            // its seconds are within the set-up's.
            Some(presolved) => {
                timings.keyframe = presolved.seconds;
                presolved.key
            }
            None => {
                let start = warm_key.as_deref().unwrap_or(key_in);
                self.key.set_targets(&targets_for(key_in))?;
                let key = self.key.deform(start, &static_options)?;
                timings.keyframe = t_key.elapsed().as_secs_f64();
                timings.iterate += timings.keyframe;
                key
            }
        };
        let mut frames: Vec<Vec<Vector3<f64>>> = (0..seq.n_frames()).map(|k| seq.frame(k).to_vec()).collect();
        let base = ReportBase { edit, alpha: self.alpha, tolerance: self.tolerance, key: &key };
        let Some((problem, options)) = &mut self.spacetime else {
            // The no-propagation baseline: every window frame edited on its own.
            let t = Instant::now();
            let mut iterations = 0;
            let mut converged = key.iterations < file.max_iterations;
            for k in k0..=k1 {
                if progress(k - k0, k1 - k0 + 1).is_break() {
                    return Err(ArapError::Stopped);
                }
                if k == kf {
                    frames[k] = key.positions.clone();
                    continue;
                }
                let r =
                    Arap.deform(surface, seq.frame(k), &targets_for(seq.frame(k)), seq.frame(k), &static_options)?;
                iterations = iterations.max(r.iterations);
                converged &= r.iterations < file.max_iterations;
                frames[k] = r.positions;
            }
            timings.iterate += t.elapsed().as_secs_f64();
            let stop = if converged { StopReason::Converged } else { StopReason::MaxIterations };
            let report = base.report(Step2 {
                iterations,
                converged,
                stop_reason: stop,
                energy: key.energy.clone(),
                max_displacement: vec![],
                max_time_drift: 0.0,
                solver: SolverMethod::CholeskyPerFrame,
                linear_iterations: vec![],
                direct_fallbacks: 0,
                unknowns: 0,
                lambda: None,
                timings,
            });
            self.history.push(Solved { targets, key: key.positions, solution: None });
            return Ok(EditOutcome { frames, report });
        };
        problem.set_key_positions(&key.positions);
        let max = file.max_iterations;
        let mut each = |i: usize| progress(i, max);
        let result = if self.keep_window {
            problem.run_continued(warm.as_deref(), &mut self.window, options, &mut timings, &mut each)?
        } else {
            problem.run_from(warm.as_deref(), options, &mut timings, &mut each)?
        };
        for (j, k) in (k0..=k1).enumerate() {
            frames[k] = if k == kf { key.positions.clone() } else { result.frames[j].clone() };
        }
        let report = base.report(Step2 {
            iterations: result.iterations,
            converged: result.converged,
            stop_reason: result.stop_reason,
            energy: result.energy,
            max_displacement: result.max_displacement,
            max_time_drift: result.max_time_drift,
            solver: result.solver,
            linear_iterations: result.linear_iterations,
            direct_fallbacks: result.direct_fallbacks,
            unknowns: result.unknowns,
            lambda: result.lambda,
            timings,
        });
        self.history.push(Solved { targets, key: key.positions, solution: Some(result.solution) });
        Ok(EditOutcome { frames, report })
    }
}

/// The targets of a static edit of `frame` (the key frame, or a frame of the
/// no-propagation baseline), `key_in` the key frame's input: vertices outside the region
/// of interest stay where they are, the handles move by their key-frame translation.
fn key_targets(edit: &ResolvedEdit, key_in: &[Vector3<f64>], frame: &[Vector3<f64>]) -> Vec<Option<Vector3<f64>>> {
    let mut t: Vec<Option<Vector3<f64>>> =
        (0..frame.len()).map(|i| if edit.in_roi[i] { None } else { Some(frame[i]) }).collect();
    for &(h, target) in &edit.handles {
        t[h] = Some(frame[h] + (target - key_in[h]));
    }
    t
}

/// The report's fields that step 1 and the edit fix.
struct ReportBase<'a> {
    edit: &'a ResolvedEdit,
    alpha: f64,
    tolerance: f64,
    key: &'a crate::keyframe::StaticResult,
}

/// The report's fields that step 2 gives.
struct Step2 {
    iterations: usize,
    converged: bool,
    stop_reason: StopReason,
    energy: Vec<f64>,
    max_displacement: Vec<f64>,
    max_time_drift: f64,
    solver: SolverMethod,
    linear_iterations: Vec<usize>,
    direct_fallbacks: usize,
    unknowns: usize,
    lambda: Option<f64>,
    timings: Timings,
}

impl ReportBase<'_> {
    fn report(&self, s: Step2) -> EditReport {
        let file = &self.edit.file;
        EditReport {
            iterations: s.iterations,
            converged: s.converged,
            stop_reason: s.stop_reason,
            energy: s.energy,
            max_displacement: s.max_displacement,
            max_time_drift: s.max_time_drift,
            alpha: self.alpha,
            acceleration: file.acceleration,
            weights: file.weights,
            constraints: file.constraints,
            lambda: s.lambda,
            solver: s.solver,
            linear_iterations: s.linear_iterations,
            direct_fallbacks: s.direct_fallbacks,
            unknowns: s.unknowns,
            keyframe_method: file.keyframe_method,
            keyframe_iterations: self.key.iterations,
            keyframe_energy: self.key.energy.clone(),
            tolerance: self.tolerance,
            keyframe: self.edit.keyframe,
            window: [self.edit.k0, self.edit.k1],
            timings: s.timings,
        }
    }
}

/// Positions, the report's lengths and its time drift back from the scaled edit: by
/// `2^exponent`.
fn scale_back(o: &mut EditOutcome, exponent: i32) {
    let back =
        |values: &mut Vec<f64>, dimension: i32| values.iter_mut().for_each(|x| *x *= 2f64.powi(dimension * exponent));
    for frame in &mut o.frames {
        frame.iter_mut().for_each(|p| *p *= 2f64.powi(exponent));
    }
    let r = &mut o.report;
    // The 4D energy has the stiffness's one length dimension and a squared length;
    // the per-frame baseline reports static ARAP energies (scale-free weights).
    let energy_dimension = if r.solver == SolverMethod::CholeskyPerFrame { 2 } else { 3 };
    back(&mut r.energy, energy_dimension);
    back(&mut r.keyframe_energy, 2);
    back(&mut r.max_displacement, 1);
    r.tolerance *= 2f64.powi(exponent);
    r.lambda = r.lambda.map(|l| l * 2f64.powi(exponent));
    r.max_time_drift *= 2f64.powi(exponent);
}

/// A solve failure with the edit's alpha far ([`Metric::is_out_of_scale`]) from the
/// sequence's natural alpha becomes [`ArapError::AlphaOutOfScale`]; a refusal for want
/// of memory, a memory limit that is not a size and a stop are not the alpha's doing.
fn explain_solve(e: ArapError, seq: &Sequence, edit: &ResolvedEdit) -> ArapError {
    let source = match e {
        e if e.is_about_memory() => return e,
        ArapError::Solve(BlockTriError::Stopped { .. }) => return e,
        ArapError::Solve(source) => source,
        _ => return e,
    };
    let natural = match window(seq, edit).and_then(|w| Metric::relative(1.0, &w)) {
        Ok(m) if edit.k1 > edit.k0 => m.alpha(),
        _ => return ArapError::Solve(source),
    };
    // A relative alpha is linear in the natural one (docs/operator.md).
    let alpha = match (edit.alpha, edit.alpha_relative) {
        (Some(a), _) => a,
        (None, Some(a)) => a * natural,
        (None, None) => DEFAULT_ALPHA,
    };
    if !Metric::is_out_of_scale(alpha, natural) {
        return ArapError::Solve(source);
    }
    ArapError::AlphaOutOfScale { source, alpha, natural }
}

/// Why the times of `seq` cannot be scaled with its positions: a time beyond `f64`'s
/// range at that scale is a time step out of range for the edit's alpha, or for any.
fn time_step_out_of_range(seq: &Sequence, edit: &ResolvedEdit) -> Option<spacetime_geometry::GeometryError> {
    let metric = window(seq, edit).and_then(|w| absolute_alpha(edit, &w)).and_then(Metric::new);
    metric.and_then(|m| spacetime_geometry::check_time_steps_in_range(seq, m)).err()
}

/// The absolute alpha of `edit` on its `window`: a relative alpha is taken there, except
/// on a window of one frame, which has no time step for it to be relative to (the
/// 4D step does not run there).
fn absolute_alpha(edit: &ResolvedEdit, window: &Sequence) -> Result<f64, spacetime_geometry::GeometryError> {
    Ok(match (edit.alpha, edit.alpha_relative) {
        (Some(a), _) => a,
        (None, Some(a)) if edit.k1 > edit.k0 => Metric::relative(a, window)?.alpha(),
        (None, Some(a)) => a,
        (None, None) => DEFAULT_ALPHA,
    })
}

/// The edit's window of `seq`: frames `k0..=k1` with their times.
fn window(seq: &Sequence, edit: &ResolvedEdit) -> Result<Sequence, spacetime_geometry::GeometryError> {
    let frames = (edit.k0..=edit.k1).map(|k| seq.frame(k).to_vec()).collect();
    Sequence::new(seq.surface().clone(), frames)?.with_times(seq.times()[edit.k0..=edit.k1].to_vec())
}

/// The absolute alpha of an edit file that gives none.
const DEFAULT_ALPHA: f64 = 1.0;

fn check_finite(o: &EditOutcome) -> Result<(), ArapError> {
    let r = &o.report;
    for (what, values) in
        [("an energy", &r.energy), ("a displacement", &r.max_displacement), ("a key-frame energy", &r.keyframe_energy)]
    {
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(ArapError::NonFinite { what, where_: format!("iteration {i}") });
        }
    }
    if !r.max_time_drift.is_finite() {
        return Err(ArapError::NonFinite { what: "a time drift", where_: "at the end".into() });
    }
    for (k, frame) in o.frames.iter().enumerate() {
        if let Some(i) = frame.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(ArapError::NonFinite { what: "a position", where_: format!("frame {k}, vertex {i}") });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{History, Solved};
    use nalgebra::{Vector3, Vector4};

    fn solved(t: [f64; 3], x: f64) -> Solved {
        Solved {
            targets: vec![Vector3::from(t)],
            key: vec![Vector3::repeat(x)],
            solution: Some(vec![Vector4::repeat(x)]),
        }
    }

    /// A solve that fails on the way (here because the warm start its history gives is
    /// not finite, as a solve that failed after recording its result would leave it)
    /// leaves no warm start: the next solve starts cold and gives a fresh editor's result.
    #[test]
    fn a_failed_solve_leaves_a_cold_start() {
        use crate::{EditFile, Editor, ResolvedEdit};
        let seq = spacetime_geometry::fixtures::bar(5);
        let (bottom, top) = spacetime_geometry::fixtures::bar_end_rings();
        let roi: Vec<usize> = (0..seq.n_vertices()).filter(|i| !bottom.contains(i)).collect();
        let file = EditFile::from_json(&format!(
            r#"{{"keyframe": 4, "roi": {{"vertices": {roi:?}}},
                "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [1.0, 0.0, 0.0]}}]}}"#
        ))
        .unwrap();
        let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
        let targets = |dx: f64| -> Vec<Vector3<f64>> {
            edit.handles.iter().map(|&(i, _)| seq.frame(4)[i] + Vector3::new(dx, 0.0, 0.0)).collect()
        };
        let mut editor = Editor::prepare(&seq, &edit).unwrap();
        editor.solve(&targets(0.5)).unwrap();
        let last = editor.history.last.as_mut().unwrap();
        last.solution.as_mut().unwrap().fill(Vector4::repeat(f64::NAN));
        last.key.fill(Vector3::repeat(f64::NAN));
        assert!(editor.solve(&targets(0.7)).is_err(), "a NaN start fails");
        let after = editor.solve(&targets(0.7)).unwrap();
        let fresh = Editor::prepare(&seq, &edit).unwrap().solve(&targets(0.7)).unwrap();
        assert_eq!(after.frames, fresh.frames);
        assert_eq!(after.report.energy, fresh.report.energy);
    }

    #[test]
    fn the_start_is_the_secant_step_along_the_last_move() {
        let mut h = History::default();
        assert_eq!(h.start(&[Vector3::zeros()]), (None, None), "no solve yet: the initial guess");
        h.push(solved([0.0, 0.0, 0.0], 1.0));
        assert_eq!(h.coefficient(&[Vector3::x()]), 0.0, "one solve: its result");
        h.push(solved([1.0, 0.0, 0.0], 3.0));
        // An equal step on: c = 1, the result moved on by its last change (3 + (3 - 1)).
        let (key, x) = h.start(&[Vector3::new(2.0, 0.0, 0.0)]);
        assert_eq!(key.unwrap()[0], Vector3::repeat(5.0));
        assert_eq!(x.unwrap()[0], Vector4::repeat(5.0));
        // Half a step back, across, far on (clamped), and the same targets again.
        assert_eq!(h.coefficient(&[Vector3::new(0.5, 0.0, 0.0)]), -0.5);
        assert_eq!(h.coefficient(&[Vector3::new(1.0, 4.0, 0.0)]), 0.0);
        assert_eq!(h.coefficient(&[Vector3::new(9.0, 0.0, 0.0)]), 2.0);
        assert_eq!(h.coefficient(&[Vector3::x()]), 0.0);
        // Two solves at the same targets: no direction to extrapolate along.
        h.push(solved([1.0, 0.0, 0.0], 3.0));
        assert_eq!(h.coefficient(&[Vector3::new(2.0, 0.0, 0.0)]), 0.0);
    }
}
