//! The 3D+t operator: built once (GIL released), its matrices handed to numpy as CSR
//! parts without a further copy.

use crate::error::{message, to_py};
use crate::sequence::PySequence;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use spacetime_dec::{SpacetimeOperator, Weighting};
use spacetime_geometry::{Metric, Sequence};
use sprs::CsMat;

/// CSR parts `(data, indices, indptr)`: int32 indices where they fit (so that scipy
/// keeps the arrays as given), int64 otherwise.
pub type Csr<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>, Bound<'py, PyAny>);

/// Moves `m`'s buffers into numpy arrays (the values are not copied again).
pub fn csr_parts(py: Python<'_>, m: CsMat<f64>) -> PyResult<Csr<'_>> {
    let fits = m.rows().max(m.nnz()) < i32::MAX as usize;
    let (indptr, indices, data) = m.into_raw_storage();
    let data = data.into_pyarray(py);
    let index = |v: Vec<usize>| -> Bound<'_, PyAny> {
        if fits {
            v.into_iter().map(|i| i as i32).collect::<Vec<i32>>().into_pyarray(py).into_any()
        } else {
            v.into_iter().map(|i| i as i64).collect::<Vec<i64>>().into_pyarray(py).into_any()
        }
    };
    Ok((data, index(indices), index(indptr)))
}

fn weighting(weights: &str, beta: Option<f64>) -> PyResult<Weighting> {
    match (weights, beta) {
        ("dec", None) => Ok(Weighting::Dec),
        ("uniform", None) => Ok(Weighting::Uniform),
        ("gaussian-temporal", b) => Ok(Weighting::GaussianTemporal { beta: b.unwrap_or(1.0) }),
        ("dec" | "uniform", Some(_)) => Err(message("beta applies only to weights=\"gaussian-temporal\"")),
        (other, _) => {
            Err(message(format!("weights must be \"dec\", \"uniform\" or \"gaussian-temporal\", got {other:?}")))
        }
    }
}

/// The operator of one sequence under one metric.
#[pyclass(name = "_Operator", module = "spacetime._spacetime")]
pub struct PyOperator {
    op: SpacetimeOperator,
    seq: Sequence,
    context: Option<String>,
}

#[pymethods]
impl PyOperator {
    /// `_Operator(seq, alpha, alpha_relative, weights, beta)`: exactly one of `alpha`
    /// (absolute) and `alpha_relative`.
    #[new]
    #[pyo3(signature = (seq, alpha=None, alpha_relative=None, weights="dec", beta=None))]
    fn new(
        py: Python<'_>,
        seq: &PySequence,
        alpha: Option<f64>,
        alpha_relative: Option<f64>,
        weights: &str,
        beta: Option<f64>,
    ) -> PyResult<Self> {
        let weighting = weighting(weights, beta)?;
        let context = seq.context();
        let s = seq.seq.clone();
        let op = py.detach(|| {
            let metric = match (alpha, alpha_relative) {
                (Some(a), None) => Metric::new(a),
                (None, Some(a)) => Metric::relative(a, &s),
                _ => return Err(message("give exactly one of alpha and alpha_relative")),
            }
            .map_err(|e| to_py(&e, None))?;
            SpacetimeOperator::with_weighting(&s, metric, weighting).map_err(|e| to_py(&e, context.as_deref()))
        })?;
        Ok(Self { op, seq: s, context })
    }

    /// The absolute alpha.
    #[getter]
    fn alpha(&self) -> f64 {
        self.op.alpha()
    }

    /// `(K, V)`.
    #[getter]
    fn dims(&self) -> (usize, usize) {
        (self.seq.n_frames(), self.seq.n_vertices())
    }

    /// The stiffness `W` as CSR parts.
    fn stiffness<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        csr_parts(py, self.op.stiffness().clone())
    }

    /// The mass `M = *0` as a diagonal CSR matrix (the CLI's `--matrix mass`).
    fn mass<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let d = self.op.mass().to_vec();
        let n = d.len();
        csr_parts(py, CsMat::new((n, n), (0..=n).collect(), (0..n).collect(), d))
    }

    /// `Delta = M^-1/2 W M^-1/2` as CSR parts.
    fn laplacian<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let l = py.detach(|| self.op.laplacian()).map_err(|e| to_py(&e, self.context.as_deref()))?;
        csr_parts(py, l)
    }

    /// The zero-row-sum Laplacian (paper Eq. 7, 11) as CSR parts.
    fn laplacian_zero_row_sum<'py>(&self, py: Python<'py>) -> PyResult<Csr<'py>> {
        let l = py.detach(|| self.op.laplacian_zero_row_sum()).map_err(|e| to_py(&e, self.context.as_deref()))?;
        csr_parts(py, l)
    }

    /// Block `(k, l)` of the stiffness (`V x V`, zero unless `|k - l| <= 1` for the
    /// DEC weights) as CSR parts.
    fn block<'py>(&self, py: Python<'py>, k: usize, l: usize) -> PyResult<Csr<'py>> {
        let (kk, v) = (self.seq.n_frames(), self.seq.n_vertices());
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
        csr_parts(py, CsMat::new((v, v), indptr, indices, data))
    }

    /// Recomputes the values in place for new positions (same topology and frame
    /// count) and/or a new absolute alpha.
    #[pyo3(signature = (seq=None, alpha=None))]
    fn update(&mut self, py: Python<'_>, seq: Option<&PySequence>, alpha: Option<f64>) -> PyResult<()> {
        if let Some(s) = seq {
            if s.seq.surface() != self.seq.surface() || s.seq.n_frames() != self.seq.n_frames() {
                return Err(message("update: the sequence must have the operator's triangles and frame count"));
            }
            self.seq = s.seq.clone();
            self.context = s.context();
        }
        let alpha = alpha.unwrap_or(self.op.alpha());
        let (op, s, context) = (&mut self.op, &self.seq, self.context.as_deref());
        py.detach(|| {
            let metric = Metric::new(alpha).map_err(|e| to_py(&e, None))?;
            op.update(s, metric).map_err(|e| to_py(&e, context))
        })
    }
}
