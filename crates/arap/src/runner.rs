//! A whole edit: step 1 on the key frame, step 2 over the window, and the report.

use crate::edit::{Acceleration, KeyframeMethod, ResolvedEdit, WeightsKind};
use crate::keyframe::{Arap, KeyframeEditor, SrArap, StaticOptions};
use crate::spacetime::{PhaseTimes, SpacetimeOptions, SpacetimeProblem, StopReason};
use crate::ArapError;
use nalgebra::Vector3;
use serde::Serialize;
use spacetime_dec::Weighting;
use spacetime_geometry::{bounding_box, Metric, Sequence};
use std::time::Instant;

/// Seconds per phase, as the report gives them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Reading the input (filled in by the caller).
    pub load: f64,
    /// Building the operator.
    pub operator: f64,
    /// Factorisations and preconditioner set-up.
    pub factorize: f64,
    /// Iterations (step 1 included).
    pub iterate: f64,
    /// Of `iterate`: step 1, the key-frame edit.
    pub keyframe: f64,
    /// Of `iterate`: step 2's local steps (4D rotations) and energy evaluations.
    pub local: f64,
    /// Of `iterate`: step 2's global steps (right-hand sides and linear solves).
    pub global: f64,
    /// Writing the output (filled in by the caller).
    pub write: f64,
}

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
    pub solver: String,
    /// Conjugate-gradient iterations per global step.
    pub linear_iterations: Vec<usize>,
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

/// Runs `edit` on `seq`. `progress(iteration, max)` is called as the iterations go.
///
/// Every position and every number of the report is finite, or the edit is an error
/// ([`ArapError::NonFinite`]).
pub fn run_edit(
    seq: &Sequence,
    edit: &ResolvedEdit,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EditOutcome, ArapError> {
    // ARAP is covariant under scaling (positions by s, absolute alpha by s^2, the
    // soft penalty by s): a sequence far from unit size is edited scaled to it by a
    // power of two, exactly, and the results scaled back, so that no product of
    // coordinates underflows or overflows.
    let exponent = spacetime_geometry::unit_scale_exponent(seq.max_abs_coordinate());
    let outcome = if exponent == 0 {
        run_edit_unchecked(seq, edit, progress).map_err(|e| explain_solve(e, seq, edit))?
    } else {
        let f = 2f64.powi(-exponent);
        let mut scaled = edit.clone();
        for (_, t) in &mut scaled.handles {
            *t *= f;
        }
        // The default alpha (1) is absolute, so it scales too.
        scaled.alpha = match (edit.alpha, edit.alpha_relative) {
            (Some(a), _) => Some(a * f * f),
            (None, Some(_)) => None,
            (None, None) => Some(DEFAULT_ALPHA * f * f),
        };
        scaled.file.alpha = scaled.alpha;
        scaled.file.lambda = edit.file.lambda.map(|l| l * f);
        let mut o = run_edit_unchecked(&seq.scaled_by_power_of_two(-exponent), &scaled, progress)
            .map_err(|e| explain_solve(e, seq, edit))?;
        let back = |values: &mut Vec<f64>, dimension: i32| {
            values.iter_mut().for_each(|x| *x *= 2f64.powi(dimension * exponent))
        };
        for frame in &mut o.frames {
            frame.iter_mut().for_each(|p| *p *= 2f64.powi(exponent));
        }
        let r = &mut o.report;
        // The 4D energy has the stiffness's one length dimension and a squared length;
        // the per-frame baseline reports static ARAP energies (scale-free weights).
        let energy_dimension = if r.solver == PER_FRAME_SOLVER { 2 } else { 3 };
        back(&mut r.energy, energy_dimension);
        back(&mut r.keyframe_energy, 2);
        back(&mut r.max_displacement, 1);
        r.tolerance *= 2f64.powi(exponent);
        r.lambda = r.lambda.map(|l| l * 2f64.powi(exponent));
        r.alpha *= 2f64.powi(2 * exponent);
        o
    };
    check_finite(&outcome)?;
    Ok(outcome)
}

/// A solve failure with the edit's alpha far (beyond `1e8` either way) from the
/// sequence's natural alpha becomes [`ArapError::AlphaOutOfScale`].
fn explain_solve(e: ArapError, seq: &Sequence, edit: &ResolvedEdit) -> ArapError {
    let ArapError::Solve(source) = e else { return e };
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
    if (1e-8..=1e8).contains(&(alpha / natural)) {
        return ArapError::Solve(source);
    }
    ArapError::AlphaOutOfScale { source, alpha, natural }
}

/// The edit's window of `seq`: frames `k0..=k1` with their times.
fn window(seq: &Sequence, edit: &ResolvedEdit) -> Result<Sequence, spacetime_geometry::GeometryError> {
    let frames = (edit.k0..=edit.k1).map(|k| seq.frame(k).to_vec()).collect();
    Sequence::new(seq.surface().clone(), frames)?.with_times(seq.times()[edit.k0..=edit.k1].to_vec())
}

/// The absolute alpha of an edit file that gives none.
const DEFAULT_ALPHA: f64 = 1.0;

/// The solver name of the per-frame baseline.
const PER_FRAME_SOLVER: &str = "cholesky-per-frame";

fn check_finite(o: &EditOutcome) -> Result<(), ArapError> {
    let r = &o.report;
    for (what, values) in
        [("energy", &r.energy), ("displacement", &r.max_displacement), ("key-frame energy", &r.keyframe_energy)]
    {
        if let Some(i) = values.iter().position(|x| !x.is_finite()) {
            return Err(ArapError::NonFinite { what, where_: format!("iteration {i}") });
        }
    }
    if !r.max_time_drift.is_finite() {
        return Err(ArapError::NonFinite { what: "time drift", where_: "at the end".into() });
    }
    for (k, frame) in o.frames.iter().enumerate() {
        if let Some(i) = frame.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(ArapError::NonFinite { what: "position", where_: format!("frame {k}, vertex {i}") });
        }
    }
    Ok(())
}

fn run_edit_unchecked(
    seq: &Sequence,
    edit: &ResolvedEdit,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EditOutcome, ArapError> {
    // A vertex of no face has no edges and no mass: nothing determines where it goes,
    // so it keeps its input position (or its handle's target) in every frame.
    let surface = seq.surface();
    let owned;
    let edit = if (0..seq.n_vertices()).any(|i| edit.in_roi[i] && surface.vertex_faces(i).is_empty()) {
        let mut e = edit.clone();
        for (i, r) in e.in_roi.iter_mut().enumerate() {
            *r &= !surface.vertex_faces(i).is_empty();
        }
        owned = e;
        &owned
    } else {
        edit
    };
    let file = &edit.file;
    let (k0, k1, kf) = (edit.k0, edit.k1, edit.keyframe);
    let window = window(seq, edit)?;
    let alpha = match (edit.alpha, edit.alpha_relative) {
        (Some(a), _) => a,
        (None, Some(a)) if k1 > k0 => Metric::relative(a, &window)?.alpha(),
        (None, Some(a)) => a,
        (None, None) => DEFAULT_ALPHA,
    };
    let key_in = seq.frame(kf);
    let (lo, hi) = bounding_box(key_in);
    let tolerance = file.tolerance * (hi - lo).norm();
    let mut timings = Timings::default();
    let targets_for = |frame: &[Vector3<f64>]| -> Vec<Option<Vector3<f64>>> {
        let mut t: Vec<Option<Vector3<f64>>> =
            (0..frame.len()).map(|i| if edit.in_roi[i] { None } else { Some(frame[i]) }).collect();
        for &(h, target) in &edit.handles {
            t[h] = Some(frame[h] + (target - key_in[h]));
        }
        t
    };
    let static_options = StaticOptions { max_iterations: file.max_iterations, tolerance };
    let t_key = Instant::now();
    let key_editor = editor(file.keyframe_method);
    let key = key_editor.deform(surface, key_in, &targets_for(key_in), key_in, &static_options)?;
    timings.keyframe = t_key.elapsed().as_secs_f64();
    timings.iterate += timings.keyframe;
    let mut frames: Vec<Vec<Vector3<f64>>> = (0..seq.n_frames()).map(|k| seq.frame(k).to_vec()).collect();
    let report_base = |iterations,
                       converged,
                       stop_reason,
                       energy,
                       max_displacement,
                       drift,
                       solver: String,
                       linear,
                       lambda,
                       timings| EditReport {
        iterations,
        converged,
        stop_reason,
        energy,
        max_displacement,
        max_time_drift: drift,
        alpha,
        acceleration: file.acceleration,
        weights: file.weights,
        constraints: file.constraints,
        lambda,
        solver,
        linear_iterations: linear,
        keyframe_method: file.keyframe_method,
        keyframe_iterations: key.iterations,
        keyframe_energy: key.energy.clone(),
        tolerance,
        keyframe: kf,
        window: [k0, k1],
        timings,
    };
    if file.weights == WeightsKind::PerFrame || k0 == k1 {
        // The no-propagation baseline: every window frame edited on its own.
        let t = Instant::now();
        let mut iterations = 0;
        let mut converged = key.iterations < file.max_iterations;
        for k in k0..=k1 {
            progress(k - k0, k1 - k0 + 1);
            if k == kf {
                frames[k] = key.positions.clone();
                continue;
            }
            let r = Arap.deform(surface, seq.frame(k), &targets_for(seq.frame(k)), seq.frame(k), &static_options)?;
            iterations = iterations.max(r.iterations);
            converged &= r.iterations < file.max_iterations;
            frames[k] = r.positions;
        }
        timings.iterate += t.elapsed().as_secs_f64();
        let stop = if converged { StopReason::Converged } else { StopReason::MaxIterations };
        let report = report_base(
            iterations,
            converged,
            stop,
            key.energy.clone(),
            vec![],
            0.0,
            PER_FRAME_SOLVER.into(),
            vec![],
            None,
            timings,
        );
        return Ok(EditOutcome { frames, report });
    }
    let weighting = match file.weights {
        WeightsKind::Dec => Weighting::Dec,
        WeightsKind::Uniform => Weighting::Uniform,
        WeightsKind::GaussianTemporal => Weighting::GaussianTemporal { beta: file.beta },
        WeightsKind::PerFrame => unreachable!("handled above"),
    };
    let options = SpacetimeOptions {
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
    };
    let mut times = PhaseTimes::default();
    let problem = SpacetimeProblem::new(&window, kf - k0, &key.positions, &edit.in_roi, &options, &mut times)?;
    progress(0, file.max_iterations);
    let result = problem.run(&options, &mut times)?;
    progress(result.iterations, file.max_iterations);
    timings.operator += times.operator;
    timings.factorize += times.factorize;
    timings.iterate += times.iterate;
    timings.local += times.local;
    timings.global += times.global;
    for (j, k) in (k0..=k1).enumerate() {
        frames[k] = if k == kf { key.positions.clone() } else { result.frames[j].clone() };
    }
    let report = report_base(
        result.iterations,
        result.converged,
        result.stop_reason,
        result.energy,
        result.max_displacement,
        result.max_time_drift,
        result.solver.into(),
        result.linear_iterations,
        result.lambda,
        timings,
    );
    Ok(EditOutcome { frames, report })
}
