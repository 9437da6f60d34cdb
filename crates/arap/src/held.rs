//! Which window vertices the 4D iteration holds, and where.

use nalgebra::{Vector3, Vector4};

/// The held vertices of a window of `K` frames of `V` vertices (frame-major, `a =
/// k V + i`): every vertex of the key frame, at its target; vertices outside the ROI
/// and, where anchored, the end frames, at rest. One byte per vertex and the key
/// frame's targets, where a target per vertex would take 40 bytes each (80 MB on the
/// 2 M vertex-frame case).
pub(crate) struct HeldVertices {
    held: Vec<bool>,
    v: usize,
    /// The key frame, an index into the window.
    key: usize,
    /// Its embedded time `sqrt(alpha) t^k`.
    key_time: f64,
    /// Its vertices' targets, 4D.
    key_targets: Vec<Vector4<f64>>,
}

impl HeldVertices {
    /// The key frame `key` of a `kw`-frame window of `v` vertices held at `positions`
    /// (embedded at time `key_time`), the vertices outside the ROI and (`anchor_ends`,
    /// more than one frame) the end frames at rest.
    pub(crate) fn new(
        kw: usize,
        v: usize,
        (key, key_time, positions): (usize, f64, &[Vector3<f64>]),
        in_roi: &[bool],
        anchor_ends: bool,
    ) -> Self {
        let held = (0..kw * v)
            .map(|a| {
                let (k, i) = (a / v, a % v);
                let end = anchor_ends && kw > 1 && (k == 0 || k == kw - 1);
                k == key || end || !in_roi[i]
            })
            .collect();
        let mut held = Self { held, v, key, key_time, key_targets: Vec::new() };
        held.move_key(positions);
        held
    }

    /// Moves the key frame's targets to `positions`.
    pub(crate) fn move_key(&mut self, positions: &[Vector3<f64>]) {
        let t = self.key_time;
        self.key_targets = positions.iter().take(self.v).map(|x| Vector4::new(t, x.x, x.y, x.z)).collect();
    }

    /// Whether vertex `a` is held.
    pub(crate) fn is_held(&self, a: usize) -> bool {
        self.held[a]
    }

    /// Where vertex `a` is held (`rest` the window's 4D rest pose), `None` if it is free.
    #[inline(always)]
    pub(crate) fn target(&self, a: usize, rest: &[Vector4<f64>]) -> Option<Vector4<f64>> {
        if !self.held[a] {
            return None;
        }
        Some(if a / self.v == self.key { self.key_targets[a % self.v] } else { rest[a] })
    }
}
