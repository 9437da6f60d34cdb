//! The memory a 4D edit's largest allocations take, checked before they are made
//! (docs/editing.md, "Memory").
//!
//! Two checks, each counting what is allocated after it at its exact size, against what
//! is available at that moment: the frame factors of every hard system together, before
//! the first is made, and the buffers of the iterations, at the start of each run. Each
//! system's factors are also checked on their own as they are made, but the systems are
//! made in parallel, so an edit whose key frame splits it into two could pass both and
//! need twice the memory. Part of a figure may be met by memory the process freed
//! before and still holds, so near the limit an edit may be refused that would just fit.

use crate::ArapError;
use spacetime_blocktri::{memory, BlockTriError, CholeskySymbolic, FrameFactors};
use std::mem::size_of;

/// [`FrameFactors::ensure_room`] for the factors of `frames` frames analysed as
/// `symbolic`, the hard systems of an edit of `kw` frames of `v` vertices together, its
/// refusal naming the edit.
pub(crate) fn ensure_room_for_factors(
    (kw, v): (usize, usize),
    symbolic: &CholeskySymbolic,
    frames: usize,
) -> Result<(), ArapError> {
    FrameFactors::ensure_room(symbolic, frames).map_err(|e| match e {
        BlockTriError::OutOfMemory { what, needed, available, limited_by } => BlockTriError::OutOfMemory {
            what: format!("a 4D edit of {kw} frames of {v} vertices: {what}"),
            needed,
            available,
            limited_by,
        },
        other => other,
    })?;
    Ok(())
}

/// The buffers that a run of the 4D iteration allocates and holds together once
/// Anderson's window is full.
pub(crate) struct RunBuffers {
    /// The window's vertex-frames.
    pub vertex_frames: usize,
    /// The bytes of a stored rotation.
    pub rotation: usize,
    /// The bytes of a value of Anderson's differences.
    pub difference: usize,
    /// The pairs of differences of Anderson's window still to allocate (0 where the
    /// run continues a window, or runs without acceleration).
    pub anderson_window: usize,
    /// The unknowns of the global step's systems together, where their vectors are still
    /// to allocate (0 after the first run: they are kept).
    pub unknowns: usize,
    /// Whether the systems are solved by PCG (else by a sparse factor).
    pub pcg: bool,
}

impl RunBuffers {
    /// Their bytes. Per vertex-frame: its rotation, the iterate, its image `G(x)` and the
    /// spare iterate (4 doubles each), and Anderson's `2 m` differences (4 values each)
    /// with its copy of the iterate. Per unknown: the global step's right-hand side and
    /// iterate (4 columns of doubles each) and, with PCG, its residual, direction and
    /// work vector.
    pub(crate) fn bytes(&self) -> u64 {
        let point = 4 * size_of::<f64>();
        let anderson = match self.anderson_window {
            0 => 0,
            m => 2 * m * 4 * self.difference + point,
        };
        let per_vertex_frame = self.rotation + 3 * point + anderson;
        let per_unknown = 2 * point + if self.pcg { 3 * point } else { 0 };
        memory::times(self.vertex_frames, per_vertex_frame).saturating_add(memory::times(self.unknowns, per_unknown))
    }

    /// Refuses them where they would not fit in the memory available, for an edit of
    /// `kw` frames of `v` vertices.
    pub(crate) fn ensure_room(&self, (kw, v): (usize, usize)) -> Result<(), ArapError> {
        memory::ensure(self.bytes(), || {
            let anderson = match self.anderson_window {
                0 => String::new(),
                m => format!(", Anderson's window of {m}"),
            };
            let global = if self.unknowns > 0 { ", the global step's vectors" } else { "" };
            format!(
                "a 4D edit of {kw} frames of {v} vertices: the buffers of its iterations (rotations, \
                 iterates{anderson}{global})"
            )
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};

    /// The figure is the sizes of the buffers a run allocates, as Rust lays them out:
    /// iterates as `Vector4<f64>`, Anderson's differences as 4 values per vertex-frame.
    #[test]
    fn the_buffers_are_counted_at_their_types_sizes() {
        let (vf, u, m) = (1000, 700, 6);
        for (rotation, difference) in [(size_of::<Matrix4<f32>>(), 4), (size_of::<Matrix4<f64>>(), 8)] {
            let point = size_of::<Vector4<f64>>();
            let buffers =
                RunBuffers { vertex_frames: vf, rotation, difference, anderson_window: m, unknowns: u, pcg: true };
            let expected = vf * (rotation + 3 * point + 2 * m * 4 * difference + point) + u * 5 * point;
            assert_eq!(buffers.bytes(), expected as u64);
            let later = RunBuffers { anderson_window: 0, unknowns: 0, ..buffers };
            assert_eq!(later.bytes(), (vf * (rotation + 3 * point)) as u64);
            let direct = RunBuffers { anderson_window: 0, pcg: false, ..buffers };
            assert_eq!(direct.bytes(), (vf * (rotation + 3 * point) + u * 2 * point) as u64);
        }
    }
}
