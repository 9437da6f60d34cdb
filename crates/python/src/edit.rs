//! Spacetime ARAP editing from an edit file's JSON, as `spacetime edit` runs it.

use crate::error::{message, to_py};
use crate::sequence::PySequence;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::prelude::*;
use spacetime_arap::{run_edit, EditFile, ResolvedEdit};
use std::time::{Duration, Instant};

/// `edit(seq, text, path, progress) -> (frames, report_json)`: the edit file's JSON
/// `text` (or the file at `path`, read as the CLI reads it); `progress` prints the
/// iteration to standard error every half second.
#[pyfunction]
#[pyo3(signature = (seq, text=None, path=None, progress=false))]
pub fn edit<'py>(
    py: Python<'py>,
    seq: &PySequence,
    text: Option<String>,
    path: Option<std::path::PathBuf>,
    progress: bool,
) -> PyResult<(Bound<'py, PyArray3<f64>>, String)> {
    let s = &seq.seq;
    let (frames, report) = py.detach(|| {
        let (text, context) = match (text, &path) {
            (Some(t), None) => (t, None),
            (None, Some(p)) => {
                (spacetime_io::read_text(p).map_err(|e| to_py(&e, None))?, Some(p.display().to_string()))
            }
            _ => return Err(message("give the edit as a dict or as a path")),
        };
        let err = |e: &(dyn std::error::Error + 'static)| to_py(e, context.as_deref());
        let file = EditFile::from_json(&text).map_err(|e| err(&e))?;
        let resolved = ResolvedEdit::resolve(file, s.n_frames(), |k| s.frame(k).to_vec()).map_err(|e| err(&e))?;
        let started = Instant::now();
        let mut last = Instant::now();
        let mut report_progress = |i: usize, max: usize| {
            if progress && last.elapsed() > Duration::from_millis(500) {
                eprintln!("spacetime.edit: iteration {i} (limit {max}), {:.1} s", started.elapsed().as_secs_f64());
                last = Instant::now();
            }
        };
        let outcome = run_edit(s, &resolved, &mut report_progress).map_err(|e| to_py(&e, None))?;
        let report = serde_json::to_string(&outcome.report).map_err(|e| message(e.to_string()))?;
        Ok((outcome.frames, report))
    })?;
    let (k, v) = (frames.len(), s.n_vertices());
    let flat: Vec<f64> = frames.iter().flatten().flat_map(|p| [p.x, p.y, p.z]).collect();
    let array = Array3::from_shape_vec((k, v, 3), flat).map_err(|e| message(e.to_string()))?;
    Ok((array.into_pyarray(py), report))
}
