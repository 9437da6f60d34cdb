//! Whether a second sequence can be shown beside a first, vertex for vertex: the same
//! vertices, frames and triangles (a filmstrip's lower row, the viewer's second view).

use spacetime_geometry::Sequence;
use thiserror::Error;

/// Why a sequence cannot be compared with a first one.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CompareError {
    /// The compared sequence has another vertex, frame or face count.
    #[error(
        "the compared sequence has {got} {what}, the first {expected}; it needs the same triangles and frame count"
    )]
    Mismatch {
        /// `vertices`, `frames` or `faces`.
        what: &'static str,
        /// The compared sequence's.
        got: usize,
        /// The first sequence's.
        expected: usize,
    },
    /// The compared sequence's triangles differ from the first's.
    #[error("face {face} of the compared sequence has other vertices than the first's; it needs the same triangles")]
    OtherTriangles {
        /// The first face that differs (0-based).
        face: usize,
    },
}

/// `Ok` when `compared` has `first`'s vertex, frame and face counts and its triangles,
/// in order; else the first difference, counts before triangles.
///
/// ```
/// use spacetime_geometry::fixtures;
/// use spacetime_viz::{check_comparable, CompareError};
/// let (a, b) = (fixtures::bar(3), fixtures::bar(4));
/// assert_eq!(check_comparable(&a, &a), Ok(()));
/// assert_eq!(check_comparable(&a, &b), Err(CompareError::Mismatch { what: "frames", got: 4, expected: 3 }));
/// ```
pub fn check_comparable(first: &Sequence, compared: &Sequence) -> Result<(), CompareError> {
    let (fa, fb) = (first.surface().faces(), compared.surface().faces());
    let counts = [
        ("vertices", compared.n_vertices(), first.n_vertices()),
        ("frames", compared.n_frames(), first.n_frames()),
        ("faces", fb.len(), fa.len()),
    ];
    if let Some(&(what, got, expected)) = counts.iter().find(|(_, g, e)| g != e) {
        return Err(CompareError::Mismatch { what, got, expected });
    }
    match fa.iter().zip(fb).position(|(a, b)| a != b) {
        Some(face) => Err(CompareError::OtherTriangles { face }),
        None => Ok(()),
    }
}
