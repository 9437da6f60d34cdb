//! Why a smoothing could not be carried out; each names the option or value at fault.

use spacetime_blocktri::BlockTriError;
use spacetime_dec::DecError;
use spacetime_geometry::{Compact, GeometryError};
use thiserror::Error;

/// A smoothing error.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SmoothError {
    /// An option out of its range, or options that contradict each other.
    #[error("{option}: {message}")]
    Invalid {
        /// The option (`strength`, `fixed_frames`, ...).
        option: &'static str,
        /// What is wrong, with the value.
        message: String,
    },
    /// The operator could not be built.
    #[error(transparent)]
    Operator(#[from] DecError),
    /// Invalid geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A linear solve failed.
    #[error("linear solve: {0}")]
    Solve(#[from] BlockTriError),
    /// The frames as smoothed by the steps so far are degenerate: the operator cannot be
    /// rebuilt on them for the next step (the input was not).
    #[error(
        "after {done} of {steps} steps the smoothed frames are degenerate, not the input ({}): use fewer steps or \
         a lower strength",
        reason.to_string().trim_end_matches(": remove or repair the face")
    )]
    Degenerated {
        /// The steps taken.
        done: usize,
        /// The steps asked for.
        steps: usize,
        /// Why the operator cannot be built on the smoothed frames (shown without the
        /// advice to repair a face, which is for an input's).
        reason: DecError,
    },
    /// A result that is not finite.
    #[error("step {step} produced a position that is not finite (frame {frame}, vertex {vertex}); lower the strength")]
    NonFinite {
        /// The step.
        step: usize,
        /// The frame.
        frame: usize,
        /// The vertex.
        vertex: usize,
    },
}

impl SmoothError {
    pub(crate) fn invalid(option: &'static str, message: impl Into<String>) -> Self {
        Self::Invalid { option, message: message.into() }
    }

    pub(crate) fn positive(option: &'static str, value: f64) -> Self {
        Self::invalid(option, format!("must be positive and finite, got {}", Compact(value)))
    }
}
