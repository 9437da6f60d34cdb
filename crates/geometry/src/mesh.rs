//! A single static triangle mesh: topology and one position per vertex.

use crate::error::GeometryError;
use crate::sequence::{bounding_box, check_finite, check_scale};
use nalgebra::Vector3;
use spacetime_topology::SurfaceTopology;

/// A static triangle mesh (validated topology, finite positions).
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    surface: SurfaceTopology,
    positions: Vec<Vector3<f64>>,
}

impl Mesh {
    /// Checks that there is one finite position per vertex, in the supported range
    /// ([`MAX_COORDINATE`](crate::MAX_COORDINATE), [`MIN_SCALE`](crate::MIN_SCALE)).
    pub fn new(surface: SurfaceTopology, positions: Vec<Vector3<f64>>) -> Result<Self, GeometryError> {
        if positions.len() != surface.n_vertices() {
            return Err(GeometryError::VertexCount { frame: 0, got: positions.len(), expected: surface.n_vertices() });
        }
        check_finite(0, &positions)?;
        check_scale(std::iter::once(positions.as_slice()))?;
        Ok(Self { surface, positions })
    }

    /// The topology.
    pub fn surface(&self) -> &SurfaceTopology {
        &self.surface
    }

    /// The positions.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> (Vector3<f64>, Vector3<f64>) {
        bounding_box(&self.positions)
    }

    /// Splits into topology and positions.
    pub fn into_parts(self) -> (SurfaceTopology, Vec<Vector3<f64>>) {
        (self.surface, self.positions)
    }
}
