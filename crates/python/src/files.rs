//! Writing: frames (all or nothing, never over an input), glTF, filmstrips and the viewer.

use crate::error::{message, to_py, warn_caller};
use crate::sequence::PySequence;
use pyo3::prelude::*;
use spacetime_io::{write_atomic, write_frames, Format, FrameFormat, FrameWriteOptions, Inputs};
use std::path::PathBuf;

/// The inputs of `seq` (its files and directory, when it was read).
fn inputs(seq: &PySequence) -> Inputs {
    let mut inputs = Inputs::default();
    if let Some(s) = &seq.source {
        inputs.add_sequence(&s.path, &s.files, "sequence");
    }
    inputs
}

/// `write_sequence(seq, dir, format, names, force) -> paths`: every frame into `dir`,
/// all or nothing; `names` default to the files read (with `format`'s extension) or
/// `0000.<ext>, 0001.<ext>, ...`.
#[pyfunction]
#[pyo3(signature = (seq, dir, format="obj", names=None, force=false))]
pub fn write_sequence(
    py: Python<'_>,
    seq: &PySequence,
    dir: PathBuf,
    format: &str,
    names: Option<Vec<String>>,
    force: bool,
) -> PyResult<Vec<PathBuf>> {
    let Some(frame_format) = Format::from_extension(format).map(FrameFormat::keeping) else {
        return Err(message(format!("format must be \"obj\", \"ply\" or \"off\", got {format:?}")));
    };
    let ext = frame_format.read_as().extension();
    let names = match (names, &seq.source) {
        (Some(n), _) => n,
        (None, Some(s)) => spacetime_io::output_names(&s.files)
            .map_err(|e| to_py(&e, None))?
            .iter()
            .map(|n| {
                let stem = std::path::Path::new(n).file_stem().map(|s| s.to_string_lossy().into_owned());
                format!("{}.{ext}", stem.unwrap_or_default())
            })
            .collect(),
        (None, None) => (0..seq.seq.n_frames()).map(|k| format!("{k:04}.{ext}")).collect(),
    };
    if names.len() != seq.seq.n_frames() {
        return Err(message(format!("{} names for {} frames", names.len(), seq.seq.n_frames())));
    }
    let inputs = inputs(seq);
    let written = py
        .detach(|| {
            inputs.check_output_dir(&dir, &names, force)?;
            write_frames(&dir, &names, &seq.seq, frame_format, &FrameWriteOptions { force })
        })
        .map_err(|e| to_py(&e, None))?;
    if let Some(line) = force.then(|| spacetime_io::joining_frames(&dir, &names)).flatten() {
        warn_caller(py, line)?;
    }
    Ok(written)
}

/// `export_gltf(seq, path)`: glTF 2.0 binary, one morph target per frame.
#[pyfunction]
pub fn export_gltf(py: Python<'_>, seq: &PySequence, path: PathBuf) -> PyResult<()> {
    let inputs = inputs(seq);
    let context = seq.context();
    py.detach(|| {
        inputs.check_output_file(&path, &spacetime_viz::GLB_FORMAT, "a glTF export").map_err(|e| to_py(&e, None))?;
        let bytes = spacetime_viz::glb_bytes(&seq.seq).map_err(|e| to_py(&e, context.as_deref()))?;
        write_atomic(&path, &bytes).map_err(|e| to_py(&e, None))
    })
}

/// `render(seq, path, compare, columns, size)`: a filmstrip PNG, the compared sequence
/// (same triangles and frame count) below, coloured by its displacement.
#[pyfunction]
#[pyo3(signature = (seq, path, compare=None, columns=8, size=200))]
pub fn render(
    py: Python<'_>,
    seq: &PySequence,
    path: PathBuf,
    compare: Option<&PySequence>,
    columns: usize,
    size: u64,
) -> PyResult<()> {
    if !(1..=64).contains(&columns) {
        return Err(message(format!("columns must be 1 to 64, got {columns}")));
    }
    // Taken as the Python side's whole numbers (up to 2^64 - 1), so that a size beyond
    // u32 is refused as out of range (it was an OverflowError naming no argument).
    let size = match u32::try_from(size) {
        Ok(s) if (16..=4096).contains(&s) => s,
        _ => return Err(message(format!("size must be 16 to 4096 pixels, got {size}"))),
    };
    let mut inputs = inputs(seq);
    if let Some(c) = compare.and_then(|c| c.source.as_ref()) {
        inputs.add_sequence(&c.path, &c.files, "compared sequence");
    }
    let mut rows = vec![("input".to_string(), &seq.seq)];
    if let Some(c) = compare {
        spacetime_viz::check_comparable(&seq.seq, &c.seq).map_err(|e| message(format!("compare: {e}")))?;
        rows.push(("compare".to_string(), &c.seq));
    }
    py.detach(|| {
        inputs.check_output_file(&path, &spacetime_viz::PNG_FORMAT, "a filmstrip").map_err(|e| to_py(&e, None))?;
        let frames = spacetime_viz::spaced(seq.seq.n_frames(), columns);
        let img = spacetime_viz::comparison_strip(&rows, &frames, size);
        let bytes = spacetime_viz::png_bytes(&img).map_err(|e| to_py(&e, None))?;
        write_atomic(&path, &bytes).map_err(|e| to_py(&e, None))
    })
}

/// `view(seq, path, compare, color)`: the self-contained HTML viewer of `spacetime view`
/// (`compare`, same triangles and frame count, beside `seq`, coloured by its
/// displacement; `color` "displacement" or "none").
#[pyfunction]
#[pyo3(signature = (seq, path, compare=None, color="displacement"))]
pub fn view(
    py: Python<'_>,
    seq: &PySequence,
    path: PathBuf,
    compare: Option<&PySequence>,
    color: &str,
) -> PyResult<()> {
    let colour = match color {
        "displacement" => spacetime_viz::ViewerColour::Displacement,
        "none" => spacetime_viz::ViewerColour::None,
        other => return Err(message(format!("color must be \"displacement\" or \"none\", got {other:?}"))),
    };
    let mut inputs = inputs(seq);
    if let Some(c) = compare.and_then(|c| c.source.as_ref()) {
        inputs.add_sequence(&c.path, &c.files, "compared sequence");
    }
    let name = |s: &PySequence, fallback: &str| s.context().unwrap_or_else(|| fallback.to_string());
    let (a_name, b_name) = (name(seq, "sequence"), compare.map(|c| name(c, "compared")));
    py.detach(|| {
        inputs.check_output_file(&path, &spacetime_viz::HTML_FORMAT, "a viewer page").map_err(|e| to_py(&e, None))?;
        let a = spacetime_viz::ViewedSequence { sequence: &seq.seq, name: &a_name };
        let b =
            compare.zip(b_name.as_deref()).map(|(c, name)| spacetime_viz::ViewedSequence { sequence: &c.seq, name });
        let page = spacetime_viz::viewer_html(&a, b.as_ref(), colour, &a_name).map_err(|e| to_py(&e, None))?;
        write_atomic(&path, page.as_bytes()).map_err(|e| to_py(&e, None))
    })
}
