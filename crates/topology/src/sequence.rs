//! The CW complex of `K` frames of one surface (paper Property 3.2) and its index maps.

use crate::error::TopologyError;
use crate::surface::SurfaceTopology;

/// Cell counts of the 3D+t complex, by kind. Serialize behind the `serde` feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct CellCounts {
    /// `K V` vertices.
    pub vertices: usize,
    /// `K E` spatial edges.
    pub spatial_edges: usize,
    /// `(K-1) V` temporal edges.
    pub temporal_edges: usize,
    /// `K F` spatial triangles.
    pub triangles: usize,
    /// `(K-1) E` temporal quadrilaterals.
    pub temporal_quads: usize,
    /// `(K-1) F` prisms (the 3-cells).
    pub prisms: usize,
}

impl CellCounts {
    /// All edges: `K E + (K-1) V`, the rows of `d0`.
    pub fn edges(&self) -> usize {
        self.spatial_edges + self.temporal_edges
    }

    /// All 2-cells: `K F + (K-1) E`.
    pub fn two_cells(&self) -> usize {
        self.triangles + self.temporal_quads
    }

    /// `#0-cells - #1-cells + #2-cells - #3-cells`, which equals the surface's
    /// `V - E + F` for any `K` (the complex is the surface times an interval).
    pub fn euler_characteristic(&self) -> i64 {
        self.vertices as i64 - self.edges() as i64 + self.two_cells() as i64 - self.prisms as i64
    }
}

/// A temporally coherent mesh sequence as a 3-dimensional CW complex: `K` copies of one
/// [`SurfaceTopology`], consecutive copies joined by temporal edges, quadrilaterals and
/// prisms.
///
/// Global vertex ids are frame-major, `k V + i`; global edge ids put the `K E` spatial
/// edges first (`k E + e`) and then the `(K-1) V` temporal edges (`K E + k V + i`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SequenceComplex {
    surface: SurfaceTopology,
    frames: usize,
}

impl SequenceComplex {
    /// `frames` copies of `surface`; at least one frame.
    pub fn new(surface: SurfaceTopology, frames: usize) -> Result<Self, TopologyError> {
        if frames == 0 {
            return Err(TopologyError::TooFewFrames { required: 1, got: 0 });
        }
        Ok(Self { surface, frames })
    }

    /// The shared surface topology of every frame.
    pub fn surface(&self) -> &SurfaceTopology {
        &self.surface
    }

    /// Number of frames `K`.
    pub fn n_frames(&self) -> usize {
        self.frames
    }

    /// Number of slabs `K - 1` (a slab joins frames `k` and `k+1`).
    pub fn n_slabs(&self) -> usize {
        self.frames - 1
    }

    /// Vertices per frame `V`.
    pub fn n_vertices_per_frame(&self) -> usize {
        self.surface.n_vertices()
    }

    /// Cell counts by kind.
    pub fn counts(&self) -> CellCounts {
        let (k, v, e, f) = (self.frames, self.surface.n_vertices(), self.surface.n_edges(), self.surface.n_faces());
        CellCounts {
            vertices: k * v,
            spatial_edges: k * e,
            temporal_edges: (k - 1) * v,
            triangles: k * f,
            temporal_quads: (k - 1) * e,
            prisms: (k - 1) * f,
        }
    }

    /// Global id `k V + i` of vertex `i` at frame `k`.
    pub fn vertex(&self, k: usize, i: usize) -> usize {
        debug_assert!(k < self.frames && i < self.surface.n_vertices());
        k * self.surface.n_vertices() + i
    }

    /// `(k, i)` of global vertex `g`.
    pub fn vertex_frame(&self, g: usize) -> (usize, usize) {
        let v = self.surface.n_vertices();
        (g / v, g % v)
    }

    /// Global id `k E + e` of spatial edge `e` at frame `k`.
    pub fn spatial_edge(&self, k: usize, e: usize) -> usize {
        debug_assert!(k < self.frames && e < self.surface.n_edges());
        k * self.surface.n_edges() + e
    }

    /// Global id `K E + k V + i` of the temporal edge `(i,k)-(i,k+1)`.
    pub fn temporal_edge(&self, k: usize, i: usize) -> usize {
        debug_assert!(k + 1 < self.frames && i < self.surface.n_vertices());
        self.frames * self.surface.n_edges() + k * self.surface.n_vertices() + i
    }

    /// Global ids of the spatial boundary vertices of every frame (the surface's
    /// boundary, repeated). The boundary of the 3-complex also holds all of frames
    /// `0` and `K-1`.
    pub fn boundary_vertices(&self) -> Vec<usize> {
        let b = self.surface.boundary_vertices();
        (0..self.frames).flat_map(|k| b.iter().map(move |&i| self.vertex(k, i))).collect()
    }
}
