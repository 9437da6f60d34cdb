//! Geometry of a temporally coherent mesh sequence: positions of every frame, frame
//! times, and (with the metric `Diag(alpha, 1, 1, 1)`) the measures of the cells of the
//! 3D+t complex.
//!
//! ```
//! use spacetime_geometry::fixtures;
//! let bar = fixtures::bar(5);
//! assert_eq!(bar.n_frames(), 5);
//! assert_eq!(bar.n_vertices(), 172);
//! assert_eq!(bar.times(), &[0.0, 1.0, 2.0, 3.0, 4.0]);
//! ```

mod compact;
mod error;
pub mod fixtures;
mod measures;
mod mesh;
mod metric;
pub mod quadrature;
mod sequence;
mod stats;
pub mod swept;

pub use compact::Compact;
pub use error::GeometryError;
pub use measures::{unit_scale_exponent, Measures};
pub use mesh::Mesh;
pub use metric::Metric;
pub use nalgebra::Vector3;
pub use sequence::{bounding_box, Sequence, MAX_COORDINATE};
pub use spacetime_topology as topology;
pub use stats::Summary;
