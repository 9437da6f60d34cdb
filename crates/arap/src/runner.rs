//! A whole edit: step 1 on the key frame, step 2 over the window, and the report.

use crate::edit::{Acceleration, KeyframeMethod, ResolvedEdit, WeightsKind};
use crate::keyframe::{Arap, KeyframeEditor, SrArap, StaticOptions};
use crate::spacetime::{PhaseTimes, SpacetimeOptions, SpacetimeProblem};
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

/// The report of an edit (editing-spec.md's fields, and more).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EditReport {
    /// Iterations of step 2 (per-frame: the largest count of any frame).
    pub iterations: usize,
    /// Whether the stop rule was met.
    pub converged: bool,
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
pub fn run_edit(
    seq: &Sequence,
    edit: &ResolvedEdit,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EditOutcome, ArapError> {
    let file = &edit.file;
    let (k0, k1, kf) = (edit.k0, edit.k1, edit.keyframe);
    let surface = seq.surface();
    let frames_in: Vec<Vec<Vector3<f64>>> = (k0..=k1).map(|k| seq.frame(k).to_vec()).collect();
    let window = Sequence::new(surface.clone(), frames_in.clone())?.with_times(seq.times()[k0..=k1].to_vec())?;
    let alpha = match (edit.alpha, edit.alpha_relative) {
        (Some(a), _) => a,
        (None, Some(a)) if k1 > k0 => Metric::relative(a, &window)?.alpha(),
        (None, Some(a)) => a,
        (None, None) => 1.0,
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
    let report_base =
        |iterations, converged, energy, max_displacement, drift, solver: String, linear, lambda, timings| EditReport {
            iterations,
            converged,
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
        let report = report_base(
            iterations,
            converged,
            key.energy.clone(),
            vec![],
            0.0,
            "cholesky-per-frame".into(),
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
