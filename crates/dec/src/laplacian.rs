//! Hodge stars, mass, and the three Laplacians built from the stiffness
//! (docs/conventions.md, "Operators").

use crate::operator::SpacetimeOperator;
use crate::DecError;
use sprs::CsMat;

impl SpacetimeOperator {
    /// `*0 = diag(|*v|)`, the mass `M`, as its diagonal (frame-major).
    pub fn mass(&self) -> &[f64] {
        &self.measures().vertex_dual_volume
    }

    /// `*1 = diag(|*e| / |e|)` over all edges in global edge order (`K E` spatial, then
    /// `(K-1) V` temporal), the DEC weights whatever [`Self::weighting`] is.
    pub fn star1(&self) -> Vec<f64> {
        let m = self.measures();
        let spatial = (0..m.spatial_edge_length.len()).map(|j| m.spatial_star1(j));
        let temporal = (0..m.temporal_edge_length.len()).map(|j| m.temporal_star1(j));
        spatial.chain(temporal).collect()
    }

    /// Vertices of zero dual volume (no face uses them): the normalised Laplacians are
    /// not defined there.
    fn check_mass(&self) -> Result<(), DecError> {
        let v = self.n_vertices();
        let bad: Vec<usize> = self.mass()[..v].iter().enumerate().filter(|(_, &m)| m <= 0.0).map(|(i, _)| i).collect();
        if bad.is_empty() {
            Ok(())
        } else {
            Err(DecError::ZeroMass(bad))
        }
    }

    /// `D W D` for a diagonal `D = diag(s)`, in the stiffness's pattern.
    fn scaled(&self, s: &[f64]) -> CsMat<f64> {
        let w = self.stiffness();
        let mut out = w.clone();
        let (indptr, indices) = (w.indptr(), w.indices());
        let data = out.data_mut();
        for r in 0..w.rows() {
            for p in indptr.outer_inds_sz(r) {
                data[p] *= s[r] * s[indices[p]];
            }
        }
        out
    }

    /// The symmetrised Laplacian `Delta = M^{-1/2} W M^{-1/2}` (paper Definition 3.6,
    /// Eq. 6): same spectrum as `Delta_u`, null vector `M^{1/2} 1`; diagonal `W_ii / |*v_i|`.
    pub fn laplacian(&self) -> Result<CsMat<f64>, DecError> {
        self.check_mass()?;
        let s: Vec<f64> = self.mass().iter().map(|m| 1.0 / m.sqrt()).collect();
        let l = self.scaled(&s);
        crate::operator::check_csr_finite(&l, "Laplacian", self.n_vertices().max(1))?;
        Ok(l)
    }

    /// The zero-row-sum Laplacian of paper Eq. (7), (9)-(11): the off-diagonal entries of
    /// [`Self::laplacian`], the diagonal chosen so that every row sums to zero (it equals
    /// `Delta`'s only where neighbouring dual volumes are equal).
    pub fn laplacian_zero_row_sum(&self) -> Result<CsMat<f64>, DecError> {
        let mut l = self.laplacian()?;
        // Delta has the stiffness's pattern: read the structure from there.
        let (indptr, indices) = (self.stiffness().indptr(), self.stiffness().indices());
        let data = l.data_mut();
        for r in 0..self.stiffness().rows() {
            let range = indptr.outer_inds_sz(r);
            let mut sum = 0.0;
            let mut diag = None;
            for p in range {
                if indices[p] == r {
                    diag = Some(p);
                } else {
                    sum -= data[p];
                }
            }
            if let Some(p) = diag {
                data[p] = sum;
            }
        }
        Ok(l)
    }

    /// The unsymmetrised Laplacian `Delta_u = M^{-1} W` (paper Definition 3.3), as an
    /// operator (it is not symmetric, so it is applied rather than stored).
    pub fn laplacian_unsymmetrised(&self) -> Result<UnsymmetrisedLaplacian<'_>, DecError> {
        self.check_mass()?;
        Ok(UnsymmetrisedLaplacian { op: self })
    }
}

/// `Delta_u = M^{-1} W`, applied matrix-free.
#[derive(Debug, Clone, Copy)]
pub struct UnsymmetrisedLaplacian<'a> {
    op: &'a SpacetimeOperator,
}

impl UnsymmetrisedLaplacian<'_> {
    /// `y = M^{-1} W x`.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let w = self.op.stiffness();
        let m = self.op.mass();
        w.outer_iterator().enumerate().map(|(r, row)| row.dot(x) / m[r]).collect()
    }
}
