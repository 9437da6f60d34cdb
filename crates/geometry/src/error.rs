//! Typed geometry errors; each names the frame, vertex or value at fault.

use crate::Compact;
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
    #[error("frame {frame}, vertex {vertex}: coordinate {axis} is {}, not a finite number", Compact(*value))]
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
    /// A computation over time steps (the 3D+t measures, relative alpha) got fewer
    /// frames than it needs.
    #[error("{what} needs at least {needed} frames (one time step), got {got}")]
    TooFewFrames {
        /// What needs them.
        what: &'static str,
        /// Frames given.
        got: usize,
        /// Frames needed.
        needed: usize,
    },
    /// Times must be finite and strictly increasing.
    #[error("{}", times_message(*index, *value, *prev))]
    TimesNotIncreasing {
        /// Index of the offending time.
        index: usize,
        /// Its value.
        value: f64,
        /// The previous time (NaN for the first).
        prev: f64,
    },
    /// `alpha` must be positive and finite.
    #[error("alpha must be positive and finite, got {}", Compact(*.0))]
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
    /// A triangle has zero area (to working precision) in some frame: the sine of its
    /// angle at its first vertex, `|u x w| / (|u| |w|)`, is at most `f64::EPSILON`.
    #[error("frame {frame}: face {face} (vertices {vertices:?}) has zero area to working precision (the sine of its angle at vertex {} is {}, at most 2.2e-16): remove or repair the face", vertices[0], Compact(*sine))]
    DegenerateFace {
        /// The frame.
        frame: usize,
        /// The face id.
        face: usize,
        /// Its vertex ids.
        vertices: [usize; 3],
        /// `|u x w| / (|u| |w|)` at the first vertex.
        sine: f64,
    },
    /// A frame rate must be positive and finite.
    #[error("the frame rate must be positive and finite, got {}", Compact(*.0))]
    InvalidFrameRate(f64),
    /// A frame rate so small that the last frame's time `(K - 1) / fps` overflows.
    #[error("the frame rate {} makes frame {frame}'s time {frame} / fps infinite; choose a larger rate or give the times", Compact(*fps))]
    FrameRateOverflow {
        /// The frame rate.
        fps: f64,
        /// The last frame, `K - 1`.
        frame: usize,
    },
    /// A coordinate beyond [`MAX_COORDINATE`](crate::MAX_COORDINATE) in magnitude.
    #[error("frame {frame}, vertex {vertex}: coordinate {axis} = {} is outside the supported range |{axis}| <= {}", Compact(*value), Compact(crate::MAX_COORDINATE))]
    CoordinateOutOfRange {
        /// The frame.
        frame: usize,
        /// The vertex.
        vertex: usize,
        /// `x`, `y` or `z`.
        axis: char,
        /// The value.
        value: f64,
    },
    /// A sequence (or mesh) whose largest coordinate magnitude is positive but below
    /// [`MIN_SCALE`](crate::MIN_SCALE).
    #[error(
        "its largest coordinate, {axis} = {} (frame {frame}, vertex {vertex}), is below the supported scale {}: \
         its volumes and energies (cubes of lengths) would leave f64's range; rescale the positions",
        Compact(*value), Compact(crate::MIN_SCALE)
    )]
    ScaleOutOfRange {
        /// The frame of the largest coordinate.
        frame: usize,
        /// Its vertex.
        vertex: usize,
        /// `x`, `y` or `z`.
        axis: char,
        /// The largest coordinate.
        value: f64,
    },
    /// A time step whose 4D length `sqrt(alpha) dt` is too short or too long for the
    /// sequence's size: the measures would underflow or overflow.
    #[error(
        "slab {slab} (t[{slab}] to t[{next}]): time step {} at alpha {} gives sqrt(alpha) dt = {}, outside {} .. {} \
         times the sequence's largest coordinate ({}), the range its measures can be computed in; rescale the times \
         or choose another alpha",
        Compact(*dt), Compact(*alpha), Compact(alpha.sqrt() * dt), Compact(*lo), Compact(*hi), Compact(*scale),
        next = slab + 1
    )]
    TimeStepOutOfRange {
        /// The slab `k` (frames `k`, `k+1`).
        slab: usize,
        /// `t^{k+1} - t^k`.
        dt: f64,
        /// The absolute alpha.
        alpha: f64,
        /// The largest coordinate magnitude.
        scale: f64,
        /// The smallest `sqrt(alpha) dt / scale` that works.
        lo: f64,
        /// The largest `sqrt(alpha) dt / scale` that works.
        hi: f64,
    },
    /// A relative alpha whose absolute value is not a positive normal number.
    #[error(
        "relative alpha {} gives alpha = {} ({} x (mean edge length {} / mean time step {})^2), which is not a \
         usable positive number; rescale the times or give --alpha",
        Compact(*relative), Compact(*alpha), Compact(*relative), Compact(*edge), Compact(*dt)
    )]
    RelativeAlphaOutOfRange {
        /// The relative alpha `a`.
        relative: f64,
        /// The absolute alpha it gives.
        alpha: f64,
        /// The mean spatial edge length.
        edge: f64,
        /// The mean time step.
        dt: f64,
    },
}

fn times_message(index: usize, value: f64, prev: f64) -> String {
    if !value.is_finite() {
        format!("frame times must be finite: t[{index}] = {}", Compact(value))
    } else {
        format!(
            "frame times must be strictly increasing: t[{index}] = {} after t[{}] = {}",
            Compact(value),
            index.wrapping_sub(1),
            Compact(prev)
        )
    }
}
