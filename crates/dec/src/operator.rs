//! The numeric half: stiffness values for a pattern, from measures or comparison weights.

use crate::pattern::Pattern;
use crate::DecError;
use rayon::prelude::*;
use spacetime_geometry::{Measures, Metric, Sequence};
use sprs::CsMat;
use std::sync::Arc;

/// Edge weights of the space-time stiffness (docs/conventions.md, "Editing"; paper 5.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weighting {
    /// The 3D+t DEC weights `w = |*e| / |e|` (paper Eq. 20).
    Dec,
    /// Yang et al.: every spatial edge 1, every temporal edge `1 / alpha`.
    Uniform,
    /// Le Naour et al.: spatial edges 1; `(i,k)-(i,k+-d)`, `d = 1..ceil(3 beta)`, weight
    /// `exp(-d^2 / (2 beta^2)) / alpha` (block banded, not tridiagonal).
    GaussianTemporal {
        /// The Gaussian's width in frames.
        beta: f64,
    },
}

/// A [`Weighting`] by name, without its parameter: what a command line, an edit file
/// or a report names (`dec`, `uniform`, `gaussian-temporal`). Serde and clap derives
/// behind the `serde` and `clap` features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "kebab-case"))]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum WeightingKind {
    /// The 3D+t DEC weights `w = |*e| / |e|`.
    #[default]
    Dec,
    /// Every spatial edge 1, every temporal edge `1 / alpha` (Yang et al.).
    Uniform,
    /// Gaussian temporal weights of width beta frames (Le Naour et al.).
    GaussianTemporal,
}

impl WeightingKind {
    /// Every kind, in the order of its names.
    pub const ALL: [WeightingKind; 3] = [WeightingKind::Dec, WeightingKind::Uniform, WeightingKind::GaussianTemporal];

    /// Its name: `dec`, `uniform`, `gaussian-temporal`.
    pub fn name(self) -> &'static str {
        match self {
            WeightingKind::Dec => "dec",
            WeightingKind::Uniform => "uniform",
            WeightingKind::GaussianTemporal => "gaussian-temporal",
        }
    }

    /// The kind named `name`, `None` for any other string.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The weighting of this kind; `beta` (the Gaussian width in frames) is used by
    /// [`WeightingKind::GaussianTemporal`] only.
    pub fn with_beta(self, beta: f64) -> Weighting {
        match self {
            WeightingKind::Dec => Weighting::Dec,
            WeightingKind::Uniform => Weighting::Uniform,
            WeightingKind::GaussianTemporal => Weighting::GaussianTemporal { beta },
        }
    }

    /// The weighting of this kind with `beta` where one is given (default 1 frame), or
    /// `None` where a `beta` is given to a kind that has no width: it would be ignored,
    /// and the user meant something by it.
    ///
    /// ```
    /// use spacetime_dec::{Weighting, WeightingKind};
    /// assert_eq!(WeightingKind::GaussianTemporal.with_given_beta(None), Some(Weighting::GaussianTemporal { beta: 1.0 }));
    /// assert_eq!(WeightingKind::Dec.with_given_beta(None), Some(Weighting::Dec));
    /// assert_eq!(WeightingKind::Dec.with_given_beta(Some(2.0)), None);
    /// ```
    pub fn with_given_beta(self, beta: Option<f64>) -> Option<Weighting> {
        match (self, beta) {
            (WeightingKind::GaussianTemporal, b) => Some(self.with_beta(b.unwrap_or(1.0))),
            (_, Some(_)) => None,
            (_, None) => Some(self.with_beta(1.0)),
        }
    }
}

impl std::fmt::Display for WeightingKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Weighting {
    /// Its kind (the weighting without its parameter).
    pub fn kind(&self) -> WeightingKind {
        match self {
            Weighting::Dec => WeightingKind::Dec,
            Weighting::Uniform => WeightingKind::Uniform,
            Weighting::GaussianTemporal { .. } => WeightingKind::GaussianTemporal,
        }
    }

    /// Its name on the command line and in reports: `dec`, `uniform`, `gaussian-temporal`.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// How many frames apart the temporal couplings reach.
    pub fn bandwidth(&self) -> usize {
        match self {
            Weighting::Dec | Weighting::Uniform => 1,
            Weighting::GaussianTemporal { beta } => (3.0 * beta).ceil().max(1.0) as usize,
        }
    }
}

/// The space-time operators of one sequence: the symbolic pattern (shared, from the
/// topology), the measures and the stiffness values.
///
/// [`SpacetimeOperator::update`] takes new positions or a new `alpha` and refills the
/// same pattern and buffers: nothing is reallocated, so an alpha sweep is cheap and a
/// factorisation can be refreshed numerically.
///
/// ```
/// use spacetime_dec::SpacetimeOperator;
/// use spacetime_geometry::{fixtures, Metric};
/// let bar = fixtures::bending_bar(4);
/// let mut op = SpacetimeOperator::new(&bar, Metric::new(1.0)?)?;
/// let (v, e, k) = (172, 510, 4);
/// assert_eq!(op.stiffness().nnz(), k * (v + 2 * e) + 2 * v * (k - 1));
/// op.update(&bar, Metric::new(10.0)?)?; // same pattern, new values
/// # Ok::<(), spacetime_dec::DecError>(())
/// ```
#[derive(Debug, Clone)]
pub struct SpacetimeOperator {
    pattern: Arc<Pattern>,
    weighting: Weighting,
    measures: Measures,
    stiffness: CsMat<f64>,
}

impl SpacetimeOperator {
    /// The DEC operator of `seq` under `metric`.
    pub fn new(seq: &Sequence, metric: Metric) -> Result<Self, DecError> {
        Self::with_weighting(seq, metric, Weighting::Dec)
    }

    /// The operator with the given stiffness weights (the mass is always the DEC `*0`).
    pub fn with_weighting(seq: &Sequence, metric: Metric, weighting: Weighting) -> Result<Self, DecError> {
        if seq.n_frames() < 2 {
            return Err(DecError::TooFewFrames(seq.n_frames()));
        }
        if let Weighting::GaussianTemporal { beta } = weighting {
            if !(beta.is_finite() && beta > 0.0) {
                return Err(DecError::InvalidBeta(beta));
            }
        }
        // The measures first: their scratch is freed before the matrix exists.
        let measures = Measures::new(seq, metric)?;
        let (pattern, indices) = Pattern::with_indices(seq.complex(), weighting.bandwidth());
        let pattern = Arc::new(pattern);
        let n = seq.n_frames() * seq.n_vertices();
        let data = vec![0.0; pattern.nnz()];
        let stiffness = CsMat::new((n, n), pattern.indptr.clone(), indices, data);
        let mut op = Self { pattern, weighting, measures, stiffness };
        op.fill(seq);
        op.check_finite(seq)?;
        Ok(op)
    }

    /// Every stiffness entry finite and every mass positive and finite, or the first
    /// that is not.
    fn check_finite(&self, seq: &Sequence) -> Result<(), DecError> {
        let v = self.measures.n_vertices().max(1);
        let at =
            |matrix, row, col, value| DecError::NotFinite { matrix, row, col, frame: row / v, vertex: row % v, value };
        // A vertex of some face has a positive, normal dual volume (one of no face has
        // none); an underflow to zero or a subnormal is out of range.
        let surface = seq.surface();
        let bad = |(row, m): &(usize, &f64)| {
            let used = !surface.vertex_faces(row % v).is_empty();
            !(m.is_finite() && if used { **m >= f64::MIN_POSITIVE } else { **m >= 0.0 })
        };
        if let Some((row, &value)) = self.mass().iter().enumerate().find(bad) {
            return Err(at("mass", row, row, value));
        }
        check_csr_finite(&self.stiffness, "stiffness", v)
    }

    /// Recomputes measures and stiffness values for new positions and/or a new metric,
    /// in place (same topology and frame count).
    pub fn update(&mut self, seq: &Sequence, metric: Metric) -> Result<(), DecError> {
        self.measures.update(seq, metric)?;
        self.fill(seq);
        self.check_finite(seq)
    }

    fn fill(&mut self, seq: &Sequence) {
        let m = &self.measures;
        let (v, e) = (m.n_vertices(), m.n_edges());
        let alpha = m.alpha();
        let weighting = self.weighting;
        let spatial = |k: usize, edge: usize| match weighting {
            Weighting::Dec => m.spatial_star1(k * e + edge),
            _ => 1.0,
        };
        let temporal = |k: usize, i: usize, d: usize| match weighting {
            Weighting::Dec => m.temporal_star1(k * v + i),
            Weighting::Uniform => 1.0 / alpha,
            Weighting::GaussianTemporal { beta } => (-((d * d) as f64) / (2.0 * beta * beta)).exp() / alpha,
        };
        fill_values(&self.pattern, seq, &spatial, &temporal, self.stiffness.data_mut());
    }

    /// The stiffness (weak Laplacian) `W = d0^T *1 d0`: symmetric positive semidefinite,
    /// rows summing to zero; the ARAP system matrix. Frame-major CSR.
    pub fn stiffness(&self) -> &CsMat<f64> {
        &self.stiffness
    }

    /// The stiffness, the rest of the operator dropped (no copy of the matrix).
    pub fn into_stiffness(self) -> CsMat<f64> {
        self.stiffness
    }

    /// The measures the values were computed from.
    pub fn measures(&self) -> &Measures {
        &self.measures
    }

    /// The weighting of the stiffness.
    pub fn weighting(&self) -> Weighting {
        self.weighting
    }

    /// The symbolic pattern (shared by every refill).
    pub fn pattern(&self) -> &Pattern {
        &self.pattern
    }

    /// `alpha` of the current values.
    pub fn alpha(&self) -> f64 {
        self.measures.alpha()
    }

    /// `K`.
    pub fn n_frames(&self) -> usize {
        self.pattern.n_frames
    }

    /// `V`.
    pub fn n_vertices(&self) -> usize {
        self.pattern.n_vertices
    }
}

/// Writes the stiffness values of every frame's rows (frames in parallel; each value is
/// computed in a fixed order, so the bits do not depend on the thread count).
fn fill_values(
    p: &Pattern,
    seq: &Sequence,
    spatial: &(dyn Fn(usize, usize) -> f64 + Sync),
    temporal: &(dyn Fn(usize, usize, usize) -> f64 + Sync),
    data: &mut [f64],
) {
    let (kk, v) = (p.n_frames, p.n_vertices);
    let edges = seq.surface().edges();
    // Split the value array at frame boundaries: frame k owns rows kV..(k+1)V.
    let mut chunks = Vec::with_capacity(kk);
    let mut rest = data;
    for k in 0..kk {
        let len = p.indptr[(k + 1) * v] - p.indptr[k * v];
        let (head, tail) = rest.split_at_mut(len);
        chunks.push((k, head));
        rest = tail;
    }
    chunks.into_par_iter().for_each(|(k, chunk)| {
        let base = p.indptr[k * v];
        let back = p.back(k);
        let ahead = p.ahead(k);
        let row = |i: usize| p.indptr[k * v + i] - base;
        for (e, &[i, j]) in edges.iter().enumerate() {
            let w = -spatial(k, e);
            chunk[row(i) + back + p.local_edge[e][0]] = w;
            chunk[row(j) + back + p.local_edge[e][1]] = w;
        }
        for i in 0..v {
            let (start, end) = (row(i), p.indptr[k * v + i + 1] - base);
            for d in 1..=back {
                chunk[start + back - d] = -temporal(k - d, i, d);
            }
            for d in 1..=ahead {
                chunk[end - ahead + d - 1] = -temporal(k, i, d);
            }
            let diag = start + back + p.local_diag[i];
            let mut sum = 0.0;
            for (q, x) in chunk[start..end].iter().enumerate() {
                if start + q != diag {
                    sum -= x;
                }
            }
            chunk[diag] = sum;
        }
    });
}

/// The first entry of `m` that is not finite, as [`DecError::NotFinite`] (rows of `v`
/// vertices per frame).
pub(crate) fn check_csr_finite(m: &CsMat<f64>, matrix: &'static str, v: usize) -> Result<(), DecError> {
    if m.data().iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    for (row, vec) in m.outer_iterator().enumerate() {
        if let Some((col, &value)) = vec.iter().find(|(_, x)| !x.is_finite()) {
            return Err(DecError::NotFinite { matrix, row, col, frame: row / v, vertex: row % v, value });
        }
    }
    Ok(())
}
