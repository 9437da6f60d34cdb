//! The discrete 3D+t Laplace operator (Fernández Abrevaya et al. 2016, sections 3.4 and
//! 4.1), exactly as docs/conventions.md fixes it.
//!
//! With `d0` the signed incidence over spatial and temporal edges
//! ([`spacetime_topology::SequenceComplex::d0`]), `*0 = diag(|*v|)` and
//! `*1 = diag(|*e| / |e|)`:
//!
//! | name | matrix | method |
//! |---|---|---|
//! | stiffness | `W = d0^T *1 d0` | [`SpacetimeOperator::stiffness`] |
//! | mass | `M = *0` | [`SpacetimeOperator::mass`] |
//! | unsymmetrised Laplacian | `Delta_u = M^-1 W` (Def. 3.3) | [`SpacetimeOperator::laplacian_unsymmetrised`] |
//! | Laplacian | `Delta = M^-1/2 W M^-1/2` (Eq. 6) | [`SpacetimeOperator::laplacian`] |
//! | zero-row-sum Laplacian | Eq. (7), (9)-(11) | [`SpacetimeOperator::laplacian_zero_row_sum`] |
//!
//! Assembly follows paper 4.1 and faer's symbolic/numeric split: a [`Pattern`] from the
//! topology (exact preallocation, no triplet sorting), values written per frame in
//! parallel, refilled in place by [`SpacetimeOperator::update`].

mod block;
mod laplacian;
mod operator;
mod pattern;

pub use block::BlockView;
pub use laplacian::UnsymmetrisedLaplacian;
pub use operator::{SpacetimeOperator, Weighting, WeightingKind};
pub use pattern::Pattern;

use spacetime_geometry::GeometryError;
use thiserror::Error;

/// Why an operator could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecError {
    /// Invalid geometry (degenerate edge or face, bad alpha, ...).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The operator needs at least two frames.
    #[error("the 3D+t operator needs at least 2 frames, got {0}")]
    TooFewFrames(usize),
    /// Gaussian width must be positive.
    #[error("beta must be positive and finite, got {}", spacetime_geometry::Compact(*.0))]
    InvalidBeta(f64),
    /// A matrix entry is not a finite number (or a mass not positive): the sequence's
    /// size, motion or time steps are beyond what `f64` represents in this operator.
    #[error(
        "the {matrix} entry at row {row}, column {col} (frame {frame}, vertex {vertex}) is {}: this sequence's \
         size, motion or time steps are beyond the range the operator can represent; rescale the positions or times",
        spacetime_geometry::Compact(*value)
    )]
    NotFinite {
        /// `stiffness`, `mass`, `Laplacian`.
        matrix: &'static str,
        /// The row (frame-major `k V + i`).
        row: usize,
        /// The column.
        col: usize,
        /// The row's frame.
        frame: usize,
        /// The row's vertex.
        vertex: usize,
        /// The value.
        value: f64,
    },
    /// Vertices with zero dual volume (used by no face): the normalised Laplacians are
    /// undefined there.
    #[error("{} vertices belong to no face and have zero dual volume, so the normalised Laplacian is undefined (first: {:?}); remove them from the mesh", .0.len(), &.0[..(.0.len().min(10))])]
    ZeroMass(Vec<usize>),
}

impl SpacetimeOperator {
    /// The block view of the stiffness (paper Eq. 8); `None` for banded comparison
    /// weightings, which are not block tridiagonal.
    pub fn blocks(&self) -> Option<BlockView<'_>> {
        BlockView::new(self.stiffness(), self.pattern())
    }
}
