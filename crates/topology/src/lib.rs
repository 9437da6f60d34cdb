//! The combinatorics of a temporally coherent mesh sequence (paper section 3.3).
//!
//! A sequence of `K` frames of one triangle mesh with `V` vertices, `E` edges and `F`
//! faces is a 3-dimensional CW complex (paper Property 3.2):
//!
//! | cells | count | index |
//! |---|---|---|
//! | vertices `(i, k)` | `K V` | `k V + i` (frame-major) |
//! | spatial edges | `K E` | `k E + e` |
//! | temporal edges `(i,k)-(i,k+1)` | `(K-1) V` | `K E + k V + i` |
//! | spatial triangles | `K F` | `k F + f` |
//! | temporal quadrilaterals | `(K-1) E` | `k E + e` |
//! | prisms | `(K-1) F` | `k F + f` |
//!
//! [`SurfaceTopology`] holds one frame's validated triangle list (edges, adjacency,
//! boundary, manifoldness); [`SequenceComplex`] lifts it to `K` frames and gives the
//! signed incidence `d0`. Nothing here knows a coordinate.
//!
//! ```
//! use spacetime_topology::{SurfaceTopology, SequenceComplex};
//! // A tetrahedron: V = 4, E = 6, F = 4.
//! let tet = SurfaceTopology::new(4, vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]).unwrap();
//! let seq = SequenceComplex::new(tet, 3).unwrap();
//! assert_eq!(seq.counts().temporal_edges, 2 * 4);
//! assert_eq!(seq.vertex(2, 1), 9);
//! assert_eq!(seq.counts().euler_characteristic(), 2);
//! ```

pub mod disjoint;
mod error;
mod incidence;
mod renumbering;
mod sequence;
mod summary;
mod surface;

pub use error::{listed_ids, TopologyError};
pub use renumbering::Renumbering;
pub use sequence::{CellCounts, SequenceComplex};
pub use summary::TopologySummary;
pub use surface::{Edge, SurfaceTopology, Triangle};
