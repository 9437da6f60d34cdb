//! As-rigid-as-possible editing of mesh sequences (paper section 5, docs/conventions.md "Editing").
//!
//! An edit has two steps:
//!
//! 1. **Key frame** ([`KeyframeEditor`]): static ARAP ([`Arap`], Sorkine & Alexa 2007,
//!    spokes energy, cotangent weights) or SR-ARAP ([`SrArap`], Levi & Gotsman 2015).
//! 2. **Spacetime ARAP in 4D** ([`SpacetimeProblem`]): every window vertex embedded as
//!    `(sqrt(alpha) t, x, y, z)`, weights `w_ab = -W_ab` of the 3D+t stiffness, SO(4)
//!    rotations, the global step `W P' = B` set up once (constrained vertices
//!    eliminated, or penalised) and solved by frame-parallel PCG or sparse Cholesky.
//!
//! [`EditFile`] is the JSON edit file; [`ResolvedEdit::resolve`] checks it before any
//! work starts; [`run_edit`] runs it and returns the frames and the [`EditReport`].
//!
//! | concept (docs/editing.md, docs/conventions.md) | item |
//! |---|---|
//! | the edit file's schema, its checks | [`EditFile`], [`ResolvedEdit::resolve`] |
//! | prepare once, re-solve for new targets (libigl's precomputation / solve) | [`Editor`] |
//! | best rotation of a covariance, `R = V U^T` with the sign fix | [`fit_rotation3`], [`fit_rotation4`], [`fit_rotations4`] (four lanes at a time) |
//! | cotangent weights of the key frame | [`cotangent_weights`] |
//! | static ARAP / SR-ARAP on the key frame, prepared once for moving targets | [`Arap`], [`SrArap`], [`StaticProblem`], [`PreparedKeyframe`] |
//! | 4D embedding `(sqrt(alpha) t, x, y, z)`, local and global steps | [`SpacetimeProblem`] |
//! | Anderson acceleration with the energy safeguard | [`Anderson`] |
//! | the report: energies, displacements, stop reason, phase times | [`EditReport`], [`StopReason`], [`Timings`] |

// `!(x <= y)` is meant: NaN counts as failure. Index loops mirror the formulas.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

mod anderson;
pub mod edit;
mod error;
mod footprint;
mod held;
mod keyframe;
mod rotation;
mod runner;
mod shape;
mod spacetime;
mod systems;
mod timings;
mod vector_unit;
mod weights;

pub use anderson::{Anderson, Difference, Window};
pub use edit::{EditFile, ResolvedEdit};
pub use error::ArapError;
pub use keyframe::{
    cotangent_weights, Arap, KeyframeEditor, PreparedKeyframe, SrArap, StaticOptions, StaticProblem, StaticResult,
    Targets,
};
pub use rotation::StoredRotation;
pub use rotation::{fit_rotation3, fit_rotation4, fit_rotations4};
pub use runner::{quiet, run_edit, EditOutcome, EditReport, Editor, Progress};
pub use spacetime::{SpacetimeOptions, SpacetimeProblem, SpacetimeResult, StopReason};
pub use timings::Timings;
