//! Typed validation errors: each names the element a user must look at.

use thiserror::Error;

/// Why a triangle list or a sequence is not a valid complex.
///
/// Face and vertex ids are 0-based positions in the input.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TopologyError {
    /// A face refers to a vertex id `>= V`.
    #[error("face {face} refers to vertex {index}, but there are only {n_vertices} vertices")]
    FaceIndexOutOfRange {
        /// The face.
        face: usize,
        /// The offending vertex id.
        index: usize,
        /// The number of vertices.
        n_vertices: usize,
    },
    /// A face uses one vertex twice.
    #[error("face {face} repeats a vertex: {vertices:?}")]
    RepeatedVertex {
        /// The face.
        face: usize,
        /// Its vertex ids.
        vertices: [usize; 3],
    },
    /// Two faces have the same three vertices.
    #[error("faces {first} and {second} are duplicates (vertices {vertices:?})")]
    DuplicateFace {
        /// The first occurrence.
        first: usize,
        /// The repeated one.
        second: usize,
        /// Their vertex ids (sorted).
        vertices: [usize; 3],
    },
    /// An edge is shared by more than two faces.
    #[error("non-manifold edge ({}, {}): shared by {} faces {}", edge[0], edge[1], faces.len(), listed_ids(faces))]
    NonManifoldEdge {
        /// The edge's vertex ids.
        edge: [usize; 2],
        /// Every face that contains it.
        faces: Vec<usize>,
    },
    /// The faces around a vertex form more than one fan (two cones touching at a point).
    #[error("non-manifold vertex {vertex}: its faces form {fans} separate fans, not one")]
    NonManifoldVertex {
        /// The vertex.
        vertex: usize,
        /// How many fans its incident faces form.
        fans: usize,
    },
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    NoFaces,
    /// A sequence needs at least one frame.
    #[error("a sequence needs at least {required} frame(s), got {got}")]
    TooFewFrames {
        /// Frames required.
        required: usize,
        /// Frames given.
        got: usize,
    },
    /// A renumbering of another vertex count than the mesh's.
    #[error("a renumbering of {got} vertices for a mesh of {n_vertices}")]
    RenumberingSize {
        /// The renumbering's vertex count.
        got: usize,
        /// The mesh's.
        n_vertices: usize,
    },
}

/// `ids` as a list for an error, its first eight only where there are more (a hostile
/// file may put a million faces on one edge, or a million vertices in one polygon, and
/// an error is one line).
///
/// ```
/// use spacetime_topology::listed_ids;
/// assert_eq!(listed_ids(&[3, 1]), "[3, 1]");
/// assert_eq!(listed_ids(&(0..100).collect::<Vec<_>>()), "[0, 1, 2, 3, 4, 5, 6, 7] and 92 more");
/// ```
pub fn listed_ids(ids: &[usize]) -> String {
    match ids.len() {
        0..=8 => format!("{ids:?}"),
        n => format!("{:?} and {} more", &ids[..8], n - 8),
    }
}

impl TopologyError {
    /// The faces this error names, in the order it names them (none for an error about
    /// a vertex or the whole mesh), so that a reader can say where they stand in its file.
    ///
    /// ```
    /// use spacetime_topology::SurfaceTopology;
    /// let e = SurfaceTopology::new(3, vec![[0, 1, 2], [2, 1, 0]]).unwrap_err();
    /// assert_eq!(e.faces(), [0, 1]);
    /// ```
    pub fn faces(&self) -> Vec<usize> {
        match self {
            TopologyError::FaceIndexOutOfRange { face, .. } | TopologyError::RepeatedVertex { face, .. } => vec![*face],
            TopologyError::DuplicateFace { first, second, .. } => vec![*first, *second],
            TopologyError::NonManifoldEdge { faces, .. } => faces.clone(),
            _ => Vec::new(),
        }
    }

    /// The vertex this error is about, where it names one rather than faces.
    pub fn vertex(&self) -> Option<usize> {
        match self {
            TopologyError::NonManifoldVertex { vertex, .. } => Some(*vertex),
            _ => None,
        }
    }
}
