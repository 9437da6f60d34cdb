use spacetime_blocktri::BlockTriError;
use spacetime_dec::DecError;
use spacetime_geometry::{Compact, GeometryError};
use thiserror::Error;

/// Why an edit could not be carried out. Every check of the edit file happens before
/// any work starts, and names the field, frame or vertex at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ArapError {
    /// The edit file is not valid JSON or does not follow the schema.
    #[error("edit file: {message}{}", if *line > 0 { format!(" at line {line} column {column}") } else { String::new() })]
    Parse {
        /// What is wrong (the parser's words, control characters escaped).
        message: String,
        /// The 1-based line where the parser stopped (0 where unknown).
        line: usize,
        /// The 1-based column there.
        column: usize,
    },
    /// A field of the edit refers to something that does not exist or contradicts another.
    #[error("edit file: {field}: {message}")]
    Invalid {
        /// The field at fault (`keyframe`, `window`, `handles[2].select`, ...).
        field: String,
        /// What is wrong, with the values involved.
        message: String,
    },
    /// Handle targets given to a prepared edit ([`crate::Editor::solve`]) that it cannot
    /// take: their count, a non-finite one, a move beyond the mesh's scale.
    #[error("targets: {message}")]
    Targets {
        /// What is wrong, with the values involved.
        message: String,
    },
    /// Nothing constrains the deformation: the system would be singular.
    #[error(
        "nothing is constrained: give handles, a region of interest smaller than the mesh, or anchored window ends"
    )]
    Unconstrained,
    /// A key-frame edge whose cotangent weight is not finite.
    #[error("key frame: edge ({}, {}) has a non-finite cotangent weight: a triangle next to it is degenerate", edge[0], edge[1])]
    DegenerateEdge {
        /// The edge's vertices.
        edge: [usize; 2],
    },
    /// The operator could not be built on the window.
    #[error(transparent)]
    Operator(#[from] DecError),
    /// Invalid geometry.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The iteration produced a value that is not finite (an edit far beyond the
    /// mesh's scale, or an ill-conditioned system): nothing is written.
    #[error("the edit produced {what} that is not finite ({where_}); nothing was written: check the edit's handles and alpha against the mesh's scale")]
    NonFinite {
        /// What, with its article: `an energy`, `a position`, ...
        what: &'static str,
        /// Where: the iteration, or the frame and vertex.
        where_: String,
    },
    /// A linear solve failed on a problem whose alpha is far from the sequence's own
    /// scale: the cause, in the edit's terms.
    #[error("linear solve: {source}; alpha = {} is {} times this sequence's natural alpha (alpha_relative 1 gives {}), so the {} couplings are below round-off: give alpha_relative, or an alpha nearer {}", Compact(*alpha), Compact(alpha / natural), Compact(*natural), if alpha > natural { "temporal" } else { "spatial" }, Compact(*natural))]
    AlphaOutOfScale {
        /// The solver's failure.
        source: BlockTriError,
        /// The absolute alpha used.
        alpha: f64,
        /// The alpha of `alpha_relative = 1`.
        natural: f64,
    },
    /// A linear solve failed.
    #[error("linear solve: {0}")]
    Solve(#[from] BlockTriError),
    /// The progress callback asked the run to stop ([`crate::Progress`]).
    #[error("the edit was stopped before it finished")]
    Stopped,
}

impl ArapError {
    /// Whether the error is about the edit file's content (its JSON or a field): its
    /// message begins `edit file:`, and a caller that read the file names it first.
    pub fn is_about_the_edit_file(&self) -> bool {
        matches!(self, ArapError::Parse { .. } | ArapError::Invalid { .. })
    }

    /// Whether the error is a refusal for want of memory, or a memory limit that is not
    /// a size (`SPACETIME_MEMORY_LIMIT`): about the machine, not the edit's content.
    pub fn is_about_memory(&self) -> bool {
        matches!(self, ArapError::Solve(BlockTriError::OutOfMemory { .. } | BlockTriError::MemoryLimit(_)))
    }
}

impl ArapError {
    /// Shorthand for [`ArapError::Invalid`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), message: message.into() }
    }
}
