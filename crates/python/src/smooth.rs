//! Implicit 3D+t smoothing and reproducible noise, as `spacetime smooth` and
//! `spacetime noise` run them.

use crate::error::{message, to_py};
use crate::operator::weighting;
use crate::sequence::{arrays, PySequence};
use numpy::PyArray3;
use pyo3::prelude::*;
use spacetime_smooth::{add_noise, smooth as smooth_sequence, Alpha, SmoothOptions, SolverChoice};

/// `smooth(seq, ...) -> (frames, report_json)`: `steps` implicit steps
/// `(M + h W) X' = M X`, `h = strength * mean_edge^2`.
#[pyfunction]
#[pyo3(signature = (seq, alpha=None, alpha_relative=None, strength=1.0, steps=1, fixed_frames=vec![],
    fixed_vertices=vec![], preserve_volume=false, weights="dec", beta=None, solver="auto"))]
#[allow(clippy::too_many_arguments)] // the Python signature, keyword arguments all
pub fn smooth<'py>(
    py: Python<'py>,
    seq: &PySequence,
    alpha: Option<f64>,
    alpha_relative: Option<f64>,
    strength: f64,
    steps: usize,
    fixed_frames: Vec<usize>,
    fixed_vertices: Vec<usize>,
    preserve_volume: bool,
    weights: &str,
    beta: Option<f64>,
    solver: &str,
) -> PyResult<(Bound<'py, PyArray3<f64>>, String)> {
    let alpha = match (alpha, alpha_relative) {
        (Some(a), None) => Alpha::Absolute(a),
        (None, Some(a)) => Alpha::Relative(a),
        _ => return Err(message("give exactly one of alpha and alpha_relative")),
    };
    let solver = match solver {
        "auto" => SolverChoice::Auto,
        "pcg" => SolverChoice::Pcg,
        "direct" => SolverChoice::Direct,
        other => return Err(message(format!("solver must be \"auto\", \"pcg\" or \"direct\", got {other:?}"))),
    };
    let options = SmoothOptions {
        alpha,
        strength,
        steps,
        fixed_frames,
        fixed_vertices,
        preserve_volume,
        weighting: weighting(weights, beta)?,
        solver,
    };
    let context = seq.context();
    let (out, report) = py.detach(|| smooth_sequence(&seq.seq, &options)).map_err(|e| to_py(&e, context.as_deref()))?;
    let report = serde_json::to_string(&report).map_err(|e| message(e.to_string()))?;
    Ok((arrays(py, &out)?.0, report))
}

/// `noise(seq, sigma, seed) -> frames`: i.i.d. Gaussian noise of `sigma` times the
/// bounding-box diagonal on every coordinate (ChaCha8 from `seed`).
#[pyfunction]
#[pyo3(signature = (seq, sigma, seed=1))]
pub fn noise<'py>(py: Python<'py>, seq: &PySequence, sigma: f64, seed: u64) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let noisy = py.detach(|| add_noise(&seq.seq, sigma, seed)).map_err(|e| to_py(&e, seq.context().as_deref()))?;
    Ok(arrays(py, &noisy)?.0)
}
