//! Descriptive statistics of a sequence: spatial edge lengths and per-slab motion.

use crate::Sequence;

/// Minimum, maximum and mean of a set of non-negative values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean.
    pub mean: f64,
}

impl Summary {
    /// Summary of `values` (all zeros for an empty set).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let (mut min, mut max, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for v in values {
            min = min.min(v);
            max = max.max(v);
            sum += v;
            n += 1;
        }
        if n == 0 {
            return Self { min: 0.0, max: 0.0, mean: 0.0 };
        }
        Self { min, max, mean: sum / n as f64 }
    }
}

impl Sequence {
    /// Euclidean lengths of the spatial edges of frame `k`, in edge order.
    pub fn edge_lengths(&self, k: usize) -> impl Iterator<Item = f64> + '_ {
        let x = self.frame(k);
        self.surface().edges().iter().map(move |&[i, j]| (x[j] - x[i]).norm())
    }

    /// Spatial edge lengths over every frame.
    pub fn edge_length_summary(&self) -> Summary {
        Summary::of((0..self.n_frames()).flat_map(|k| self.edge_lengths(k)))
    }

    /// Mean spatial edge length over all edges of all frames (the spec's relative-alpha
    /// length scale).
    pub fn mean_edge_length(&self) -> f64 {
        self.edge_length_summary().mean
    }

    /// Vertex displacements `|x_i^{k+1} - x_i^k|` across slab `k`, over used vertices.
    pub fn slab_motion(&self, k: usize) -> Summary {
        let (a, b) = (self.frame(k), self.frame(k + 1));
        let s = self.surface();
        Summary::of((0..self.n_vertices()).filter(|&i| !s.vertex_faces(i).is_empty()).map(|i| (b[i] - a[i]).norm()))
    }
}

#[cfg(test)]
mod tests {
    use crate::fixtures;

    #[test]
    fn bar_edges_and_motion() {
        let bar = fixtures::bar(3);
        let s = bar.edge_length_summary();
        // Ring spacing 10/42, side 1, side diagonals sqrt(1 + (10/42)^2), cap diagonals sqrt(2).
        assert!((s.min - 10.0 / 42.0).abs() < 1e-15, "{}", s.min);
        assert!((s.max - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(bar.slab_motion(0).max, 0.0);
        let bend = fixtures::bending_bar(3);
        assert!(bend.slab_motion(1).max > 1.0 && bend.slab_motion(1).min == 0.0);
    }
}
