//! Sequences: read from files, or made from numpy arrays (the positions copied once
//! into Rust), and their `info`.

use crate::error::{message, to_py, warn_caller};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use spacetime_geometry::{Sequence, Vector3};
use spacetime_io::{
    read_sequence as read, Format, FrameTimes, LoadedSequence, Polygons, ReadOptions, SequenceInfo, SequenceSource,
};
use spacetime_topology::SurfaceTopology;
use std::path::PathBuf;

/// Where a sequence was read from: its files are inputs that no write may replace.
#[derive(Debug, Clone)]
pub struct Source {
    /// The path given.
    pub path: PathBuf,
    /// The frame files, in frame order.
    pub files: Vec<PathBuf>,
    /// The format of frame 0.
    pub format: Format,
}

impl Source {
    /// The frame files' names.
    pub fn file_names(&self) -> Vec<String> {
        spacetime_io::file_names(&self.files)
    }
}

/// A validated sequence held by Rust (the Python `Sequence` keeps its arrays beside it).
#[pyclass(name = "_Sequence", module = "spacetime._spacetime", frozen)]
pub struct PySequence {
    /// The sequence.
    pub seq: Sequence,
    /// Its files, when read.
    pub source: Option<Source>,
}

impl PySequence {
    /// The path read, for error context.
    pub fn context(&self) -> Option<String> {
        self.source.as_ref().map(|s| s.path.display().to_string())
    }
}

/// `(K, V, 3)`, `(F, 3)` and `(K,)` arrays owning the Rust buffers (no copy).
type Arrays<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<i64>>, Bound<'py, PyArray1<f64>>);

/// The positions of `seq` as a `(K, V, 3)` array, the faces `(F, 3)` and the times.
pub fn arrays<'py>(py: Python<'py>, seq: &Sequence) -> PyResult<Arrays<'py>> {
    let (k, v) = (seq.n_frames(), seq.n_vertices());
    let flat: Vec<f64> = seq.positions().iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let frames = Array3::from_shape_vec((k, v, 3), flat).map_err(|e| message(e.to_string()))?;
    let faces: Vec<i64> = seq.surface().faces().iter().flatten().map(|&i| i as i64).collect();
    let faces = Array2::from_shape_vec((seq.surface().faces().len(), 3), faces).map_err(|e| message(e.to_string()))?;
    Ok((frames.into_pyarray(py), faces.into_pyarray(py), Array1::from(seq.times().to_vec()).into_pyarray(py)))
}

/// Builds a sequence from C-contiguous arrays (checked by the caller's wrapper).
pub fn build(frames: &[f64], k: usize, v: usize, faces: &[i64], times: Option<&[f64]>) -> Result<Sequence, String> {
    let mut tris = Vec::with_capacity(faces.len() / 3);
    for (f, t) in faces.chunks_exact(3).enumerate() {
        let mut tri = [0usize; 3];
        for (c, &i) in t.iter().enumerate() {
            if i < 0 || i as u64 >= v as u64 {
                return Err(format!("faces[{f}] refers to vertex {i}, but frames has {v} vertices per frame"));
            }
            tri[c] = i as usize;
        }
        tris.push(tri);
    }
    let surface = SurfaceTopology::new(v, tris).map_err(|e| e.to_string())?;
    let points: Vec<Vec<Vector3<f64>>> = frames
        .chunks_exact(3 * v.max(1))
        .take(k)
        .map(|f| f.chunks_exact(3).map(|p| Vector3::new(p[0], p[1], p[2])).collect())
        .collect();
    let seq = Sequence::new(surface, points).map_err(|e| e.to_string())?;
    match times {
        Some(t) => seq.with_times(t.to_vec()).map_err(|e| e.to_string()),
        None => Ok(seq),
    }
}

#[pymethods]
impl PySequence {
    /// `_Sequence(frames, faces, times=None)`: `frames` `(K, V, 3)` float64 and `faces`
    /// `(F, 3)` int64, both C-contiguous; the positions are copied once into Rust.
    #[new]
    #[pyo3(signature = (frames, faces, times=None))]
    fn new(
        py: Python<'_>,
        frames: PyReadonlyArray3<'_, f64>,
        faces: PyReadonlyArray2<'_, i64>,
        times: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let shape = frames.shape().to_vec();
        let (k, v) = (shape[0], shape[1]);
        let frames = frames.as_slice().map_err(|_| message("frames must be C-contiguous"))?;
        let faces = faces.as_slice().map_err(|_| message("faces must be C-contiguous"))?;
        let times = match &times {
            Some(t) => Some(t.as_slice().map_err(|_| message("times must be C-contiguous"))?),
            None => None,
        };
        let seq = py.detach(|| build(frames, k, v, faces, times)).map_err(message)?;
        Ok(Self { seq, source: None })
    }

    /// The frame times, as a new `(K,)` array.
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.seq.times().to_vec()).into_pyarray(py)
    }

    /// `spacetime info --json` of this sequence, as JSON text.
    fn info_json(&self, py: Python<'_>) -> PyResult<String> {
        let info = py.detach(|| {
            let info = SequenceInfo::of(&self.seq);
            match &self.source {
                Some(s) => info.with_files(&s.path.display().to_string(), &s.files, s.format),
                None => info,
            }
        });
        serde_json::to_string_pretty(&info).map_err(|e| message(e.to_string()))
    }

    /// The frame file names when read from files, else `None`.
    fn file_names(&self) -> Option<Vec<String>> {
        self.source.as_ref().map(Source::file_names)
    }
}

/// `read_sequence(path, times, fps, triangulate) -> (_Sequence, frames, faces, times)`,
/// exactly as the CLI reads a sequence argument.
#[pyfunction]
#[pyo3(signature = (path, times=None, fps=None, triangulate=false))]
pub fn read_sequence<'py>(
    py: Python<'py>,
    path: PathBuf,
    times: Option<Vec<f64>>,
    fps: Option<f64>,
    triangulate: bool,
) -> PyResult<(PySequence, Arrays<'py>)> {
    let by_position = times.is_none();
    let loaded = py.detach(|| {
        if std::fs::symlink_metadata(&path).is_err() {
            return Err(message(format!("{}: no such file or directory", path.display())));
        }
        let times = match (times, fps) {
            (Some(_), Some(_)) => return Err(message("give times or fps, not both")),
            (Some(t), None) => FrameTimes::List(t),
            (None, Some(f)) => FrameTimes::FrameRate(f),
            (None, None) => FrameTimes::Indices,
        };
        let polygons = if triangulate { Polygons::FanTriangulate } else { Polygons::Refuse };
        read(&SequenceSource::from_path(&path), &ReadOptions { polygons, times }).map_err(|e| to_py(&e, None))
    })?;
    if let Some(line) = by_position.then(|| spacetime_io::numbering_gap(&loaded.files)).flatten() {
        warn_caller(py, format!("{}: {line}", path.display()))?;
    }
    let out = arrays(py, &loaded.sequence)?;
    let LoadedSequence { sequence, files, format } = loaded;
    Ok((PySequence { seq: sequence, source: Some(Source { path, files, format }) }, out))
}
