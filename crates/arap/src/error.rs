use spacetime_blocktri::BlockTriError;
use spacetime_dec::DecError;
use spacetime_geometry::GeometryError;
use thiserror::Error;

/// Why an edit could not be carried out. Every check of the edit file happens before
/// any work starts, and names the field, frame or vertex at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ArapError {
    /// The edit file is not valid JSON or does not follow the schema.
    #[error("edit file: {0}")]
    Parse(String),
    /// A field of the edit refers to something that does not exist or contradicts another.
    #[error("edit file: {field}: {message}")]
    Invalid {
        /// The field at fault (`keyframe`, `window`, `handles[2].select`, ...).
        field: String,
        /// What is wrong, with the values involved.
        message: String,
    },
    /// Nothing constrains the deformation: the system would be singular.
    #[error(
        "nothing is constrained: give handles, a region of interest smaller than the mesh, or anchored window ends"
    )]
    Unconstrained,
    /// The operator could not be built on the window.
    #[error(transparent)]
    Operator(#[from] DecError),
    /// Invalid geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A linear solve failed.
    #[error("linear solve: {0}")]
    Solve(#[from] BlockTriError),
}

impl ArapError {
    /// Shorthand for [`ArapError::Invalid`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), message: message.into() }
    }
}
