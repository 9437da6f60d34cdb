//! The 3D+t operator: built once (GIL released), its matrices handed to numpy as CSR
//! parts without a further copy.

use crate::error::{message, to_py};
use crate::progress::ProgressLine;
use crate::sequence::PySequence;
use crate::signals::Signals;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use spacetime_blocktri::BlockTriError;
use spacetime_dec::{SpacetimeOperator, Weighting, WeightingKind};
use spacetime_geometry::{Metric, Sequence};
use spacetime_spectrum::{operator_eigenpairs_by, EigenProgress, EigenSolver, SpectrumError};
use sprs::CsMat;

/// CSR parts `(data, indices, indptr)`: int32 indices where they fit (so that scipy
/// keeps the arrays as given), int64 otherwise.
pub type Csr<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>, Bound<'py, PyAny>);

/// `m`'s CSR parts as new numpy arrays: the values copied once, the indices narrowed
/// to int32 where they fit (so scipy keeps them as given): at most one copy of the
/// matrix beside the operator's own, and no larger transient.
pub fn csr_parts<'py>(py: Python<'py>, m: &CsMat<f64>) -> PyResult<Csr<'py>> {
    let fits = m.rows().max(m.nnz()) < i32::MAX as usize;
    let data = m.data().to_vec().into_pyarray(py);
    let index = |v: &[usize]| -> Bound<'py, PyAny> {
        if fits {
            v.iter().map(|&i| i as i32).collect::<Vec<i32>>().into_pyarray(py).into_any()
        } else {
            v.iter().map(|&i| i as i64).collect::<Vec<i64>>().into_pyarray(py).into_any()
        }
    };
    Ok((data, index(m.indices()), index(m.indptr().raw_storage())))
}

/// The weighting named `weights` (`beta`: the Gaussian width, default 1 frame).
pub fn weighting(weights: &str, beta: Option<f64>) -> PyResult<Weighting> {
    let kind = WeightingKind::from_name(weights).ok_or_else(|| {
        message(format!("weights must be \"dec\", \"uniform\" or \"gaussian-temporal\", got {weights:?}"))
    })?;
    kind.with_given_beta(beta).ok_or_else(|| message("beta applies only to weights=\"gaussian-temporal\""))
}

/// `(values, vectors, index of the constant pair)`.
pub type Eigs<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray2<f64>>, Option<usize>);

/// The operator of one sequence under one metric.
#[pyclass(name = "_Operator", module = "spacetime._spacetime")]
pub struct PyOperator {
    op: SpacetimeOperator,
    /// The sequence of the current values (held, not copied).
    seq: Py<PySequence>,
    context: Option<String>,
}

impl PyOperator {
    fn sequence(&self) -> &Sequence {
        &self.seq.get().seq
    }
}

#[pymethods]
impl PyOperator {
    /// `_Operator(seq, alpha, alpha_relative, weights, beta)`: exactly one of `alpha`
    /// (absolute) and `alpha_relative`.
    #[new]
    #[pyo3(signature = (seq, alpha=None, alpha_relative=None, weights="dec", beta=None))]
    fn new(
        py: Python<'_>,
        seq: Py<PySequence>,
        alpha: Option<f64>,
        alpha_relative: Option<f64>,
        weights: &str,
        beta: Option<f64>,
    ) -> PyResult<Self> {
        let weighting = weighting(weights, beta)?;
        let context = seq.get().context();
        let s = &seq.get().seq;
        let op = py.detach(|| {
            let metric = match (alpha, alpha_relative) {
                (Some(a), None) => Metric::new(a),
                (None, Some(a)) => Metric::relative(a, s),
                _ => return Err(message("give exactly one of alpha and alpha_relative")),
            }
            .map_err(|e| to_py(&e, None))?;
            SpacetimeOperator::with_weighting(s, metric, weighting).map_err(|e| to_py(&e, context.as_deref()))
        })?;
        Ok(Self { op, seq, context })
    }

    /// The absolute alpha.
    #[getter]
    fn alpha(&self) -> f64 {
        self.op.alpha()
    }

    /// `(K, V)`.
    #[getter]
    fn dims(&self) -> (usize, usize) {
        (self.sequence().n_frames(), self.sequence().n_vertices())
    }

    /// The stiffness `W` as CSR parts.
    fn stiffness<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        csr_parts(py, self.op.stiffness())
    }

    /// The mass `M = *0` as a diagonal CSR matrix (the CLI's `--matrix mass`).
    fn mass<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let d = self.op.mass().to_vec();
        let n = d.len();
        csr_parts(py, &CsMat::new((n, n), (0..=n).collect(), (0..n).collect(), d))
    }

    /// `Delta = M^-1/2 W M^-1/2` as CSR parts.
    fn laplacian<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let l = py.detach(|| self.op.laplacian()).map_err(|e| to_py(&e, self.context.as_deref()))?;
        csr_parts(py, &l)
    }

    /// The zero-row-sum Laplacian (paper Eq. 7, 11) as CSR parts.
    fn laplacian_zero_row_sum<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let l = py.detach(|| self.op.laplacian_zero_row_sum()).map_err(|e| to_py(&e, self.context.as_deref()))?;
        csr_parts(py, &l)
    }

    /// Block `(k, l)` of the stiffness (`V x V`, zero unless `|k - l| <= 1` for the
    /// DEC weights) as CSR parts.
    fn block<'py>(&self, py: Python<'py>, k: usize, l: usize) -> PyResult<Csr<'py>> {
        let (kk, v) = (self.sequence().n_frames(), self.sequence().n_vertices());
        if k >= kk || l >= kk {
            return Err(message(format!("block ({k}, {l}) does not exist: the sequence has {kk} frames")));
        }
        let w = self.op.stiffness();
        let mut indptr = vec![0usize];
        let (mut indices, mut data) = (Vec::new(), Vec::new());
        for row in k * v..(k + 1) * v {
            if let Some(r) = w.outer_view(row) {
                for (c, &x) in r.iter().filter(|(c, _)| (l * v..(l + 1) * v).contains(c)) {
                    indices.push(c - l * v);
                    data.push(x);
                }
            }
            indptr.push(indices.len());
        }
        csr_parts(py, &CsMat::new((v, v), indptr, indices, data))
    }

    /// `eigs(count, solver, progress) -> (values, vectors, constant)`: the lowest `count`
    /// eigenpairs of `W phi = lambda M phi` by `solver` (`auto`, `shift-invert` or
    /// `lobpcg`, as `spacetime spectrum --eigensolver`), values ascending, vectors
    /// `(K V, count)`, `M`-orthonormal; `progress` prints where the solver stands to
    /// standard error every half second. A signal Python has a handler for (Ctrl-C)
    /// stops it at its next block of solves or step.
    #[pyo3(signature = (count, solver="auto", progress=false))]
    fn eigs<'py>(&self, py: Python<'py>, count: usize, solver: &str, progress: bool) -> PyResult<Eigs<'py>> {
        let n = self.op.stiffness().rows();
        if count == 0 || count >= n {
            return Err(message(format!("k must be 1 to {}, got {count}", n.saturating_sub(1))));
        }
        let solver = match solver {
            "auto" => EigenSolver::Auto,
            "shift-invert" => EigenSolver::ShiftInvert,
            "lobpcg" => EigenSolver::Lobpcg,
            other => return Err(message(format!("solver must be 'auto', 'shift-invert' or 'lobpcg', got '{other}'"))),
        };
        let pairs = py
            .detach(|| {
                let mut signals = Signals::default();
                let mut line = ProgressLine::new("eigs", progress);
                let mut monitor = |p: &EigenProgress| {
                    line.show(|| p.to_string());
                    signals.check()
                };
                let outcome = operator_eigenpairs_by(&self.op, count, solver, &mut monitor);
                signals.outcome(outcome, |e| matches!(e, SpectrumError::Solver(BlockTriError::Stopped { .. })))
            })
            .map_err(|e| e.unwrap_or_else(|e| to_py(&e, self.context.as_deref())))?;
        let k = pairs.values.len();
        let (values, columns, constant) = (pairs.values, pairs.vectors, pairs.constant);
        let flat: Vec<f64> = (0..n).flat_map(|i| (0..k).map(move |j| (i, j))).map(|(i, j)| columns[(i, j)]).collect();
        drop(columns);
        let vectors = numpy::ndarray::Array2::from_shape_vec((n, k), flat).map_err(|e| message(e.to_string()))?;
        Ok((values.into_pyarray(py), vectors.into_pyarray(py), constant))
    }

    /// Recomputes the values in place for new positions (same topology and frame
    /// count) and/or a new absolute alpha.
    #[pyo3(signature = (seq=None, alpha=None))]
    fn update(&mut self, py: Python<'_>, seq: Option<Py<PySequence>>, alpha: Option<f64>) -> PyResult<()> {
        if let Some(s) = &seq {
            let (new, old) = (&s.get().seq, self.sequence());
            if new.surface() != old.surface() || new.n_frames() != old.n_frames() {
                return Err(message("update: the sequence must have the operator's triangles and frame count"));
            }
        }
        let target = seq.unwrap_or_else(|| self.seq.clone_ref(py));
        let alpha = alpha.unwrap_or(self.op.alpha());
        let context = target.get().context();
        let (op, s) = (&mut self.op, &target.get().seq);
        py.detach(|| {
            let metric = Metric::new(alpha).map_err(|e| to_py(&e, None))?;
            op.update(s, metric).map_err(|e| to_py(&e, context.as_deref()))
        })?;
        self.seq = target;
        self.context = context;
        Ok(())
    }
}
