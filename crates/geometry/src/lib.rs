//! Geometry of a temporally coherent mesh sequence: positions of every frame, frame
//! times, and (with the metric `Diag(alpha, 1, 1, 1)`) the measures of the cells of the
//! 3D+t complex.
//!
//! | concept (docs/conventions.md) | item |
//! |---|---|
//! | `K` frames of `V` points, frame times `t^k` | [`Sequence`] |
//! | the metric `Diag(alpha, 1, 1, 1)`, relative alpha `a (mean edge / mean dt)^2` | [`Metric`] |
//! | 4D length of a moving point, `sqrt(alpha dt^2 + |d|^2)` | [`Metric::length`] |
//! | primal edge lengths, dual volumes `|*v|`, `|*e|` (paper section 3.3) | [`Measures`] |
//! | a moving segment's length, a moving triangle's area over a slab | [`swept`] |
//! | Gauss-Legendre with an a-priori error bound, for `int |P(b)| db` | [`quadrature`] |
//! | scaling to unit size by a power of two (exact) | [`unit_scale_exponent`], [`Sequence::scaled_by_power_of_two`] |
//! | generated sequences (bar, bending bar, cylinder, spheres) | [`fixtures`] |
//! | edge-length and motion statistics | [`Summary`] |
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
pub use measures::{check_time_steps_in_range, unit_scale_exponent, Measures};
pub use mesh::Mesh;
pub use metric::{Metric, OUT_OF_SCALE};
pub use nalgebra::Vector3;
pub use sequence::{bounding_box, Sequence, MAX_COORDINATE, MIN_SCALE};
pub use spacetime_topology as topology;
pub use stats::Summary;
