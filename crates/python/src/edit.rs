//! Spacetime ARAP editing from an edit file's JSON, as `spacetime edit` runs it.

use crate::error::{message, to_py};
use crate::progress::ProgressLine;
use crate::sequence::PySequence;
use crate::signals::Signals;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::prelude::*;
use spacetime_arap::{run_edit, ArapError, EditFile, Editor, Progress, ResolvedEdit};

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
        let (resolved, context) = resolve(s, text, path)?;
        let mut line = ProgressLine::new("edit", progress);
        let report_progress = |i: usize, max: usize| line.show(|| format!("iteration {i} (limit {max})"));
        let outcome = until_a_signal(report_progress, |each| run_edit(s, &resolved, each))
            .map_err(|e| e.unwrap_or_else(|e| file_error(&e, context.as_deref())))?;
        let report = serde_json::to_string(&outcome.report).map_err(|e| message(e.to_string()))?;
        Ok::<_, PyErr>((outcome.frames, report))
    })?;
    Ok((frames_array(py, &frames, s.n_vertices())?, report))
}

/// `run(progress)`, stopped by a signal that Python has a handler for at the next
/// iteration ([`Signals`]): `progress` calls `report`, then checks for one. The signal's
/// exception is the error then (`Err(Ok(..))`), else the run's (`Err(Err(..))`).
fn until_a_signal<T>(
    mut report: impl FnMut(usize, usize),
    run: impl FnOnce(&mut Progress<'_>) -> Result<T, ArapError>,
) -> Result<T, Result<PyErr, ArapError>> {
    let mut signals = Signals::default();
    let outcome = run(&mut |i, max| {
        report(i, max);
        signals.check()
    });
    signals.outcome(outcome, |e| matches!(e, ArapError::Stopped))
}

/// An edit's error, named with the edit file (`path`) where it is about the file's
/// content, as the CLI names it.
fn file_error(e: &spacetime_arap::ArapError, path: Option<&str>) -> PyErr {
    to_py(e, path.filter(|_| e.is_about_the_edit_file()))
}

/// The edit file's JSON `text` (or the file at `path`, read as the CLI reads it),
/// resolved on `s`; and the path, for messages.
fn resolve(
    s: &spacetime_geometry::Sequence,
    text: Option<String>,
    path: Option<std::path::PathBuf>,
) -> PyResult<(ResolvedEdit, Option<String>)> {
    let (text, context) = match (text, &path) {
        (Some(t), None) => (t, None),
        (None, Some(p)) => (spacetime_io::read_text(p).map_err(|e| to_py(&e, None))?, Some(p.display().to_string())),
        _ => return Err(message("give the edit as a dict or as a path")),
    };
    let err = |e: &(dyn std::error::Error + 'static)| to_py(e, context.as_deref());
    let file = EditFile::from_json(&text).map_err(|e| match (&e, &context) {
        // A dict's JSON is ours: a line and column in it would point nowhere the caller
        // can look.
        (spacetime_arap::ArapError::Parse { message: m, .. }, None) => message(format!("edit file: {m}")),
        _ => err(&e),
    })?;
    let resolved = ResolvedEdit::resolve(file, s.n_frames(), |k| s.frame(k).to_vec()).map_err(|e| err(&e))?;
    Ok((resolved, context))
}

/// Frames as a `(K, V, 3)` array owning its buffer.
fn frames_array<'py>(
    py: Python<'py>,
    frames: &[Vec<nalgebra::Vector3<f64>>],
    v: usize,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let flat: Vec<f64> = frames.iter().flatten().flat_map(|p| [p.x, p.y, p.z]).collect();
    let array = Array3::from_shape_vec((frames.len(), v, 3), flat).map_err(|e| message(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

/// A prepared edit (`spacetime.Editor`): the set-up once, then `solve(targets)` per
/// handle move, warm-started from the previous solve.
#[pyclass(name = "_Editor", module = "spacetime._spacetime")]
pub struct PyEditor {
    editor: Editor,
    vertices: usize,
    context: Option<String>,
}

#[pymethods]
impl PyEditor {
    #[new]
    #[pyo3(signature = (seq, text=None, path=None))]
    fn new(py: Python<'_>, seq: &PySequence, text: Option<String>, path: Option<std::path::PathBuf>) -> PyResult<Self> {
        let s = &seq.seq;
        py.detach(|| {
            let (resolved, context) = resolve(s, text, path)?;
            let editor = Editor::prepare(s, &resolved).map_err(|e| file_error(&e, context.as_deref()))?;
            Ok(Self { editor, vertices: s.n_vertices(), context })
        })
    }

    /// The handle vertices, in the order `solve` takes their targets.
    #[getter]
    fn handles(&self) -> Vec<usize> {
        self.editor.handle_vertices()
    }

    /// `solve(targets) -> (frames, report_json)`: `targets` one key-frame position per
    /// handle vertex, `(H, 3)`.
    fn solve<'py>(&mut self, py: Python<'py>, targets: Vec<[f64; 3]>) -> PyResult<(Bound<'py, PyArray3<f64>>, String)> {
        let targets: Vec<nalgebra::Vector3<f64>> = targets.into_iter().map(nalgebra::Vector3::from).collect();
        let (editor, context) = (&mut self.editor, self.context.as_deref());
        let (frames, report) = py.detach(|| {
            let outcome = until_a_signal(|_, _| {}, |each| editor.solve_with_progress(&targets, each))
                .map_err(|e| e.unwrap_or_else(|e| file_error(&e, context)))?;
            let report = serde_json::to_string(&outcome.report).map_err(|e| message(e.to_string()))?;
            Ok::<_, PyErr>((outcome.frames, report))
        })?;
        Ok((frames_array(py, &frames, self.vertices)?, report))
    }
}
