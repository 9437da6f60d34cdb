//! Typed geometry errors; each names the frame, vertex or value at fault.

use spacetime_topology::TopologyError;
use thiserror::Error;

/// Why positions, times or a metric are not valid.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    /// The triangle list is not a valid surface.
    #[error(transparent)]
    Topology(#[from] TopologyError),
    /// A frame has a different number of points than the topology's vertices.
    #[error("frame {frame} has {got} vertices, expected {expected}")]
    VertexCount {
        /// The frame.
        frame: usize,
        /// Its vertex count.
        got: usize,
        /// The expected count.
        expected: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("frame {frame}, vertex {vertex}: coordinate {axis} is {value}, not a finite number")]
    NonFiniteCoordinate {
        /// The frame.
        frame: usize,
        /// The vertex.
        vertex: usize,
        /// `x`, `y` or `z`.
        axis: char,
        /// The value.
        value: f64,
    },
    /// The number of frame times differs from the number of frames.
    #[error("{got} frame times given for {frames} frames")]
    TimeCount {
        /// Times given.
        got: usize,
        /// Frames.
        frames: usize,
    },
    /// Times must be finite and strictly increasing.
    #[error("frame times must be finite and strictly increasing: t[{index}] = {value} after t[{prev_index}] = {prev}", prev_index = index.wrapping_sub(1))]
    TimesNotIncreasing {
        /// Index of the offending time.
        index: usize,
        /// Its value.
        value: f64,
        /// The previous time (NaN for the first).
        prev: f64,
    },
    /// `alpha` must be positive and finite.
    #[error("alpha must be positive and finite, got {0}")]
    InvalidAlpha(f64),
    /// A spatial edge has zero length in some frame: its weight would be infinite.
    #[error("frame {frame}: edge {edge} (vertices {}, {}) has zero length", vertices[0], vertices[1])]
    DegenerateEdge {
        /// The frame.
        frame: usize,
        /// The edge id.
        edge: usize,
        /// Its vertex ids.
        vertices: [usize; 2],
    },
    /// A triangle has zero area (to working precision) in some frame.
    #[error("frame {frame}: face {face} (vertices {vertices:?}) has zero area")]
    DegenerateFace {
        /// The frame.
        frame: usize,
        /// The face id.
        face: usize,
        /// Its vertex ids.
        vertices: [usize; 3],
    },
    /// A frame rate must be positive and finite.
    #[error("the frame rate must be positive and finite, got {0}")]
    InvalidFrameRate(f64),
}
